"""The URDF's visual geometry as triangle meshes and primitives, per link.

Meshes are read with trimesh (STL, OBJ, DAE, …) into vertices and faces, so
the viewer never fetches a file: the same data serves the live page and the
self-contained replay. A mesh that cannot be found or read is drawn as a
primitive (a stick from the link to its children) with a :class:`VizWarning`,
and a robot without any visual is drawn entirely as sticks: the scene is
never empty.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from .._files import check_input_file, read_text
from ..exceptions import FileProblem, RobotError, VizWarning
from ..limits import MESH_MB, URDF_MB
from ..robot import Robot
from ..urdf import check_urdf_text

#: Colour of a visual that names none [r, g, b, a] in [0, 1].
DEFAULT_RGBA = (0.62, 0.66, 0.72, 1.0)


@dataclass(frozen=True)
class Shape:
    """One drawable piece of a link, in the link frame.

    Attributes:
        link: Name of the URDF link.
        origin: Link frame → shape frame, shape (4, 4).
        kind: ``"box"``, ``"cylinder"`` (axis z, as in URDF), ``"sphere"`` or
            ``"mesh"``.
        size: Box edges (x, y, z) [m]; cylinder (radius, length) [m]; sphere
            (radius,) [m]; empty for a mesh.
        rgba: Colour in [0, 1].
        vertices: Mesh vertices in the shape frame [m], shape (V, 3), float32.
        faces: Mesh triangles, shape (F, 3), uint32.

    """

    link: str
    origin: np.ndarray
    kind: str
    size: tuple[float, ...] = ()
    rgba: tuple[float, float, float, float] = DEFAULT_RGBA
    vertices: np.ndarray | None = field(default=None, repr=False)
    faces: np.ndarray | None = field(default=None, repr=False)


def robot_shapes(robot: Robot) -> list[Shape]:
    """Every visual of ``robot``'s URDF as shapes; primitives where meshes fail.

    Args:
        robot: A robot loaded from a URDF (``robot.urdf_text`` set).

    Returns:
        The shapes, in URDF order; never empty.

    Warns:
        VizWarning: For each mesh that is not found or cannot be read, and
            when the URDF has no visual at all.

    """
    text = robot.urdf_text
    source = robot.urdf if robot.urdf is not None else robot.name
    if text is None:
        if robot.urdf is None:
            return _sticks_for_model(robot)
        text = read_text(robot.urdf, URDF_MB, RobotError)
    root = check_urdf_text(text, source)
    materials = _materials(root)
    children = _child_offsets(root)
    scale = _length_scale(children)
    base_dir = Path(robot.urdf).resolve().parent if robot.urdf is not None else Path.cwd()
    shapes: list[Shape] = []
    for link in root.findall("link"):
        name = link.get("name", "")
        for visual in link.findall("visual"):
            origin = _origin(visual.find("origin"))
            rgba = _rgba(visual.find("material"), materials)
            geometry = visual.find("geometry")
            element = None if geometry is None else next(iter(geometry), None)
            if element is None:
                continue
            tag = element.tag
            if tag == "box":
                size = tuple(_floats(element.get("size"), 3, 0.1))
                shapes.append(Shape(name, origin, "box", size, rgba or DEFAULT_RGBA))
            elif tag == "cylinder":
                radius = float(element.get("radius", 0.05))
                length = float(element.get("length", 0.1))
                shapes.append(
                    Shape(name, origin, "cylinder", (radius, length), rgba or DEFAULT_RGBA)
                )
            elif tag == "sphere":
                radius = float(element.get("radius", 0.05))
                shapes.append(Shape(name, origin, "sphere", (radius,), rgba or DEFAULT_RGBA))
            elif tag == "mesh":
                uri = element.get("filename", "")
                mesh_scale = tuple(_floats(element.get("scale"), 3, 1.0))
                path, why = _resolve(uri, base_dir, robot.package_dirs)
                if path is not None:
                    try:  # the gate's kind and size (a FIFO would block the loader)
                        check_input_file(path, MESH_MB, FileProblem)
                    except FileProblem as exc:
                        path, why = None, exc.reason.replace("file is larger", "is larger")
                parts = _load_mesh(str(path), mesh_scale) if path is not None else None
                if not parts:
                    why = why or "cannot be read"
                    warnings.warn(
                        f"mesh {uri!r} of link {name!r} {why}; drawn as a primitive",
                        VizWarning,
                        stacklevel=2,
                    )
                    shapes.extend(_stick(name, children.get(name, []), scale, rgba))
                    continue
                for vertices, faces, own in parts:
                    color = own or rgba or DEFAULT_RGBA
                    shapes.append(Shape(name, origin, "mesh", (), color, vertices, faces))
    if not shapes:
        warnings.warn(
            f"{source}: no visual geometry; links drawn as primitives", VizWarning, stacklevel=2
        )
        for link in root.findall("link"):
            name = link.get("name", "")
            if children.get(name) or _has_parent(root, name):
                shapes.extend(_stick(name, children.get(name, []), scale, None))
    return shapes or _sticks_for_model(robot)


def resolve_mesh(uri: str, base_dir: Path, package_dirs: list[str]) -> Path | None:
    """The file of a URDF mesh ``filename``, or None if it cannot be used.

    ``package://pkg/rest`` is looked up as ``DIR/pkg/rest`` for each of
    ``package_dirs``, then beside any folder named ``pkg`` above the URDF;
    ``file://`` URIs and relative paths resolve from the URDF's folder. A path
    that leads (through ``..`` or a link) outside the URDF's folder and its
    package folders is refused: a URDF cannot make genfuzz read, or inline in
    a replay, any other file.
    """
    return _resolve(uri, base_dir, package_dirs)[0]


def _resolve(uri: str, base_dir: Path, package_dirs: list[str]) -> tuple[Path | None, str]:
    roots = [Path(d) for d in package_dirs]
    if uri.startswith("package://"):
        rest = uri[len("package://") :]
        package, _, relative = rest.partition("/")
        candidates = [(Path(d) / package / relative, Path(d)) for d in package_dirs]
        candidates += [(Path(d) / rest, Path(d)) for d in package_dirs]
        for parent in [base_dir, *base_dir.parents]:
            if parent.name == package:
                candidates.append((parent / relative, parent))
    else:
        path = Path(uri[len("file://") :] if uri.startswith("file://") else uri)
        candidates = [(path if path.is_absolute() else base_dir / path, base_dir)]
        roots.append(base_dir)
    outside = False
    for candidate, root in candidates:
        if candidate.is_file():
            if _inside(candidate, [root, *roots]):
                return candidate, ""
            outside = True
    return None, "is outside the URDF's folder and its package folders" if outside else "not found"


def _inside(path: Path, roots: list[Path]) -> bool:
    real = path.resolve()
    return any(real.is_relative_to(root.resolve()) for root in roots)


Parts = tuple[tuple[np.ndarray, np.ndarray, "tuple[float, float, float, float] | None"], ...]


@lru_cache(maxsize=64)
def _load_mesh(path: str, scale: tuple[float, ...]) -> Parts | None:
    """Triangles of a mesh file grouped by colour: ((vertices, faces, rgba), …)."""
    try:
        import trimesh

        loaded = trimesh.load(path)
    except Exception:  # any reader failure: the caller falls back to a primitive
        return None
    meshes = loaded.dump() if isinstance(loaded, trimesh.Scene) else [loaded]
    groups: dict[tuple[float, float, float, float] | None, list[tuple[np.ndarray, np.ndarray]]] = {}
    for mesh in meshes:
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            continue
        mesh.merge_vertices()  # DAE files repeat each vertex per face: 2-3× smaller
        groups.setdefault(_mesh_color(mesh), []).append((mesh.vertices, mesh.faces))
    parts = []
    for color, items in groups.items():
        offset = 0
        vs, fs = [], []
        for v, f in items:
            vs.append(np.asarray(v, dtype=float) * np.asarray(scale))
            fs.append(np.asarray(f) + offset)
            offset += len(v)
        parts.append(
            (
                np.concatenate(vs).astype(np.float32),
                np.concatenate(fs).astype(np.uint32),
                color,
            )
        )
    return tuple(parts) or None


def _mesh_color(mesh: object) -> tuple[float, float, float, float] | None:
    visual = getattr(mesh, "visual", None)
    material = getattr(visual, "material", None)
    color = getattr(material, "main_color", None)
    if color is None and getattr(visual, "kind", None) in ("face", "vertex"):
        colors = visual.face_colors if visual.kind == "face" else visual.vertex_colors  # type: ignore[union-attr]
        color = np.mean(np.asarray(colors, dtype=float), axis=0)
    if color is None:
        return None
    c = np.asarray(color, dtype=float)[:4] / 255.0
    return (float(c[0]), float(c[1]), float(c[2]), 1.0)


def _stick(
    link: str,
    offsets: list[np.ndarray],
    radius: float,
    rgba: tuple[float, float, float, float] | None,
) -> list[Shape]:
    """A sphere at the link origin and a cylinder to each child joint."""
    color = rgba or DEFAULT_RGBA
    shapes = [Shape(link, np.eye(4), "sphere", (1.3 * radius,), color)]
    for p in offsets:
        length = float(np.linalg.norm(p))
        if length < 1e-9:
            continue
        origin = _align_z(p / length)
        origin[:3, 3] = 0.5 * p
        shapes.append(Shape(link, origin, "cylinder", (radius, length), color))
    return shapes


def _sticks_for_model(robot: Robot) -> list[Shape]:
    """Sticks along the joints of a Pinocchio model that has no URDF text."""
    model = robot.model
    offsets: dict[int, list[np.ndarray]] = {}
    for j in range(1, model.njoints):
        offsets.setdefault(model.parents[j], []).append(
            np.array(model.jointPlacements[j].translation)
        )
    lengths = [float(np.linalg.norm(p)) for ps in offsets.values() for p in ps]
    radius = _radius_of(lengths)
    shapes: list[Shape] = []
    for frame in model.frames:
        if frame.name in {s.link for s in shapes}:
            continue
        if frame.type.name == "BODY":
            shapes.extend(_stick(frame.name, offsets.get(frame.parentJoint, []), radius, None))
    return shapes


def _align_z(direction: np.ndarray) -> np.ndarray:
    """A rotation (4, 4) taking +z onto the unit vector ``direction``."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, direction)
    c = float(np.dot(z, direction))
    out = np.eye(4)
    if np.linalg.norm(v) < 1e-12:
        if c < 0:
            out[:3, :3] = np.diag([1.0, -1.0, -1.0])
        return out
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    out[:3, :3] = np.eye(3) + vx + vx @ vx / (1.0 + c)
    return out


def _child_offsets(root: object) -> dict[str, list[np.ndarray]]:
    out: dict[str, list[np.ndarray]] = {}
    for joint in root.findall("joint"):  # type: ignore[attr-defined]
        parent = joint.find("parent")
        if parent is None:
            continue
        origin = _origin(joint.find("origin"))
        out.setdefault(parent.get("link", ""), []).append(origin[:3, 3])
    return out


def _has_parent(root: object, link: str) -> bool:
    return any(
        j.find("child") is not None and j.find("child").get("link") == link
        for j in root.findall("joint")  # type: ignore[attr-defined]
    )


def _length_scale(children: dict[str, list[np.ndarray]]) -> float:
    return _radius_of([float(np.linalg.norm(p)) for ps in children.values() for p in ps])


def _radius_of(lengths: list[float]) -> float:
    lengths = [x for x in lengths if x > 1e-6]
    typical = float(np.median(lengths)) if lengths else 0.3
    return float(np.clip(0.08 * typical, 0.01, 0.05))


def _materials(root: object) -> dict[str, tuple[float, float, float, float]]:
    out = {}
    for material in root.findall("material"):  # type: ignore[attr-defined]
        color = material.find("color")
        if color is not None and material.get("name"):
            out[material.get("name")] = _color(color.get("rgba"))
    return out


def _rgba(
    material: object, named: dict[str, tuple[float, float, float, float]]
) -> tuple[float, float, float, float] | None:
    if material is None:
        return None
    color = material.find("color")  # type: ignore[attr-defined]
    if color is not None:
        return _color(color.get("rgba"))
    return named.get(material.get("name", ""))  # type: ignore[attr-defined]


def _color(text: str | None) -> tuple[float, float, float, float]:
    values = _floats(text, 4, 1.0)
    return (values[0], values[1], values[2], values[3])


def _floats(text: str | None, count: int, default: float) -> list[float]:
    values = [float(x) for x in (text or "").split()]
    if len(values) == 1 and count > 1:
        values = values * count
    return (values + [default] * count)[:count]


def _origin(element: object) -> np.ndarray:
    """The 4×4 transform of a URDF ``<origin xyz rpy>`` (identity when absent)."""
    out = np.eye(4)
    if element is None:
        return out
    xyz = _floats(element.get("xyz"), 3, 0.0)  # type: ignore[attr-defined]
    roll, pitch, yaw = _floats(element.get("rpy"), 3, 0.0)  # type: ignore[attr-defined]
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    out[:3, :3] = np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )
    out[:3, 3] = xyz
    return out
