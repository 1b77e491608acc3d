"""Meshcat scene commands for a robot, its ghost, a path line and a label.

Commands are the dictionaries meshcat's viewer handles (``set_object``,
``set_transform``, ``set_property``, ``set_animation``), with numeric buffers
as numpy arrays. :mod:`.live` sends them to a meshcat server,
:mod:`.replay` writes them into a self-contained HTML file.
"""

from __future__ import annotations

import io
import uuid
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import VizError
from ..robot import Robot
from .visuals import Shape, robot_shapes

#: One viewer command.
Command = dict[str, Any]

#: Scene root of everything genfuzz draws.
ROOT = "/meshcat/genfuzz"

#: Colour and opacity of the ghost (the desired configuration).
GHOST_RGBA = (0.25, 0.75, 0.35, 0.3)

#: Colours of the end-effector paths, one per controller (cycled).
PATH_COLORS = (0xD62728, 0x1F77B4, 0xFF7F0E, 0x9467BD, 0x8C564B, 0x2CA02C)


class RobotDrawing:
    """A robot's shapes and the placements of its links for a configuration.

    Args:
        robot: The robot to draw (its URDF visuals; sticks where missing).
        ee_frame: Frame whose path is drawn; by default the last frame
            attached to the last joint (a tool frame where the URDF has one).

    Raises:
        VizError: ``ee_frame`` is not a frame of the robot.

    Attributes:
        shapes: What is drawn, per link.
        links: Links that carry shapes, in URDF order.
        moving: The subset of ``links`` that move with some joint.
        ee_frame: Name of the end-effector frame.

    """

    def __init__(self, robot: Robot, ee_frame: str | None = None) -> None:
        self.robot = robot
        self.shapes: list[Shape] = robot_shapes(robot)
        model = robot.model
        self._data = model.createData()
        self._frame: dict[str, int] = {}
        for shape in self.shapes:
            if shape.link not in self._frame and model.existFrame(shape.link, pin.BODY):
                self._frame[shape.link] = model.getFrameId(shape.link, pin.BODY)
        self.shapes = [s for s in self.shapes if s.link in self._frame]
        self.links = list(self._frame)
        self.moving = [
            name for name in self.links if model.frames[self._frame[name]].parentJoint > 0
        ]
        if ee_frame is None:
            last = max(j.index for j in robot.joints)
            self._ee = [i for i, f in enumerate(model.frames) if f.parentJoint == last][-1]
        elif model.existFrame(ee_frame, pin.BODY):
            self._ee = model.getFrameId(ee_frame, pin.BODY)
        else:
            names = [f.name for f in model.frames]
            if ee_frame not in names:
                raise VizError(f"{robot.name} has no frame {ee_frame!r}")
            self._ee = names.index(ee_frame)
        self.ee_frame = model.frames[self._ee].name
        self._corners: list[np.ndarray] | None = None

    def placements(self, q: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """World placement (4, 4) of each link and the end-effector position (3,) [m]."""
        model, data = self.robot.model, self._data
        pin.framesForwardKinematics(model, data, self.robot.configuration(np.asarray(q, float)))
        links = {name: data.oMf[fid].homogeneous.copy() for name, fid in self._frame.items()}
        return links, data.oMf[self._ee].translation.copy()

    def points(self, qs: np.ndarray) -> np.ndarray:
        """Origins of every link and the end effector for each row of ``qs``, shape (T, L+1, 3)."""
        out = np.empty((len(qs), len(self.links) + 1, 3))
        for k, q in enumerate(qs):
            links, ee = self.placements(q)
            out[k, :-1] = [m[:3, 3] for m in links.values()]
            out[k, -1] = ee
        return out

    def bounds(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Corners (lo, hi) (3,) [m] of a box holding every shape at each row of ``qs``."""
        if self._corners is None:
            self._corners = [shape.origin @ _local_corners(shape) for shape in self.shapes]
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for q in qs:
            links, ee = self.placements(q)
            for shape, corners in zip(self.shapes, self._corners):
                world = (links[shape.link] @ corners)[:3]
                lo, hi = np.minimum(lo, world.min(axis=1)), np.maximum(hi, world.max(axis=1))
            lo, hi = np.minimum(lo, ee), np.maximum(hi, ee)
        return lo, hi

    def reach(self) -> float:
        """Largest distance of a link origin or the end effector from the base at q = 0 [m]."""
        p = self.points(self.robot.neutral()[None, :])[0]
        return max(float(np.max(np.linalg.norm(p, axis=1))), 0.2)

    def objects(self, root: str, *, ghost: bool = False) -> list[Command]:
        """``set_object``/``set_transform`` commands drawing the robot under ``root``.

        Each link is the node ``root/<link>`` (placed by :meth:`poses`), each
        shape a child of it at its URDF origin. A ghost has every shape in
        one translucent colour.
        """
        commands: list[Command] = []
        for i, shape in enumerate(self.shapes):
            path = f"{root}/{shape.link}/{i}"
            material = _material(GHOST_RGBA if ghost else shape.rgba)
            if ghost:  # behind the robot where they coincide: no z-fighting
                material.update(polygonOffset=True, polygonOffsetFactor=2, polygonOffsetUnits=2)
            commands.append(set_object(path, _geometry(shape), material))
            commands.append(set_transform(path, shape.origin @ _intrinsic(shape)))
        return commands

    def poses(self, root: str, q: np.ndarray, links: Sequence[str] | None = None) -> list[Command]:
        """``set_transform`` commands placing the links under ``root`` at ``q``."""
        placed, _ = self.placements(q)
        return [set_transform(f"{root}/{name}", placed[name]) for name in (links or self.links)]


# --------------------------------------------------------------- commands
def set_object(path: str, geometry: dict[str, Any], material: dict[str, Any]) -> Command:
    """A ``set_object`` command of a mesh with one geometry and one material."""
    return _object_command(path, "Mesh", geometry, material)


def set_transform(path: str, matrix: np.ndarray) -> Command:
    """A ``set_transform`` command; ``matrix`` is (4, 4)."""
    return {
        "type": "set_transform",
        "path": path,
        "matrix": [float(x) for x in np.asarray(matrix, float).T.ravel()],
    }


def set_property(path: str, key: str, value: Any) -> Command:
    """A ``set_property`` command (``visible``, ``position``, …)."""
    return {"type": "set_property", "path": path, "property": key, "value": value}


def delete(path: str) -> Command:
    """A ``delete`` command."""
    return {"type": "delete", "path": path}


def line(path: str, points: np.ndarray, color: int, width: float = 2.0) -> Command:
    """A polyline through ``points`` (P, 3) [m]."""
    geometry = {
        "uuid": _uuid(),
        "type": "BufferGeometry",
        "data": {"attributes": {"position": _buffer(np.asarray(points, np.float32), 3)}},
    }
    material = {
        "uuid": _uuid(),
        "type": "LineBasicMaterial",
        "color": int(color),
        "linewidth": width,
        "transparent": False,
        "opacity": 1.0,
        "vertexColors": 0,
    }
    return _object_command(path, "Line", geometry, material)


def label(path: str, text: str, height: float, *, color: str = "#202020") -> Command:
    """A flat text label in the x-z plane, facing −y, ``height`` [m] tall."""
    png, aspect = _text_png(text, color)
    image = {"uuid": _uuid(), "url": "data:image/png;base64," + _b64(png)}
    texture = {"uuid": _uuid(), "image": image["uuid"], "wrap": [1001, 1001], "repeat": [1, 1]}
    geometry = {
        "uuid": _uuid(),
        "type": "PlaneGeometry",
        "width": height * aspect,
        "height": height,
    }
    material = {
        "uuid": _uuid(),
        "type": "MeshBasicMaterial",
        "color": 0xFFFFFF,
        "map": texture["uuid"],
        "transparent": True,
        "side": 2,
        "depthWrite": False,
    }
    command = _object_command(path, "Mesh", geometry, material)
    command["object"]["textures"] = [texture]
    command["object"]["images"] = [image]
    # PlaneGeometry lies in x-y facing +z: turn it to face −y (towards the camera).
    rotation = np.eye(4)
    rotation[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    command["object"]["object"]["matrix"] = [float(x) for x in rotation.T.ravel()]
    return command


def camera(centre: np.ndarray, offset: np.ndarray) -> list[Command]:
    """Commands framing the scene around ``centre`` [m], seen from ``offset`` [m].

    ``centre`` is moved to the origin, where meshcat's orbit camera looks.

    The grid follows the scene down (it stays at the robots' base, z = 0),
    and the axes at the origin are hidden.
    """
    centre, offset = np.asarray(centre, float), np.asarray(offset, float)
    shift = np.eye(4)
    shift[:3, 3] = -centre
    grid = np.eye(4)
    grid[2, 3] = -centre[2]
    grid[0, 3] = -centre[0] if abs(centre[0]) > 1.0 else 0.0
    # The camera's "rotated" frame has y up: world (x, y, z) is (x, z, -y) there.
    return [
        set_transform(ROOT, shift),
        set_transform("/Grid", grid),
        set_property("/Axes", "visible", False),
        set_property(
            "/Cameras/default/rotated/<object>", "position", [offset[0], offset[2], -offset[1]]
        ),
    ]


def animation(
    tracks: dict[str, tuple[np.ndarray, np.ndarray]], fps: float, *, play: bool = True
) -> Command:
    """A ``set_animation`` command: per node path, times [s] (K,) and poses (K, 4, 4)."""
    animations = []
    for path, (times, matrices) in tracks.items():
        frames = np.asarray(times, float) * fps
        position = matrices[:, :3, 3]
        quat = np.array([pin.Quaternion(m[:3, :3]).coeffs() for m in matrices])  # (x, y, z, w)
        animations.append(
            {
                "path": path,
                "clip": {
                    "fps": fps,
                    "name": "default",
                    "tracks": [
                        {
                            "name": ".position",
                            "type": "vector3",
                            "times": frames.astype(np.float32),
                            "values": position.astype(np.float32).ravel(),
                        },
                        {
                            "name": ".quaternion",
                            "type": "quaternion",
                            "times": frames.astype(np.float32),
                            "values": quat.astype(np.float32).ravel(),
                        },
                    ],
                },
            }
        )
    return {
        "type": "set_animation",
        "animations": animations,
        "options": {"play": play, "repetitions": 1},
    }


# ---------------------------------------------------------------- helpers
def _object_command(
    path: str, kind: str, geometry: dict[str, Any], material: dict[str, Any]
) -> Command:
    return {
        "type": "set_object",
        "path": path,
        "object": {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [geometry],
            "materials": [material],
            "object": {
                "uuid": _uuid(),
                "type": kind,
                "geometry": geometry["uuid"],
                "material": material["uuid"],
                "matrix": [float(x) for x in np.eye(4).ravel()],
            },
        },
    }


def _geometry(shape: Shape) -> dict[str, Any]:
    if shape.kind == "mesh":
        assert shape.vertices is not None and shape.faces is not None
        return {
            "uuid": _uuid(),
            "type": "BufferGeometry",
            "data": {
                "attributes": {"position": _buffer(shape.vertices, 3)},
                "index": _buffer(shape.faces.ravel(), 1),
            },
        }
    if shape.kind == "box":
        x, y, z = shape.size
        return {"uuid": _uuid(), "type": "BoxGeometry", "width": x, "height": y, "depth": z}
    if shape.kind == "cylinder":
        radius, length = shape.size
        return {
            "uuid": _uuid(),
            "type": "CylinderGeometry",
            "radiusTop": radius,
            "radiusBottom": radius,
            "height": length,
            "radialSegments": 32,
        }
    return {
        "uuid": _uuid(),
        "type": "SphereGeometry",
        "radius": shape.size[0],
        "widthSegments": 24,
        "heightSegments": 16,
    }


def _local_corners(shape: Shape) -> np.ndarray:
    """The 8 corners of a shape's bounding box in its own frame, homogeneous (4, 8)."""
    if shape.kind == "mesh":
        assert shape.vertices is not None
        lo, hi = shape.vertices.min(axis=0).astype(float), shape.vertices.max(axis=0).astype(float)
    else:
        if shape.kind == "box":
            half = 0.5 * np.asarray(shape.size, float)
        elif shape.kind == "cylinder":
            half = np.array([shape.size[0], shape.size[0], 0.5 * shape.size[1]])
        else:
            half = np.full(3, shape.size[0])
        lo, hi = -half, half
    corners = np.array(
        [[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    return corners.T


def _intrinsic(shape: Shape) -> np.ndarray:
    """three.js cylinders run along y, URDF cylinders along z."""
    out = np.eye(4)
    if shape.kind == "cylinder":
        out[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    return out


def _material(rgba: tuple[float, float, float, float]) -> dict[str, Any]:
    r, g, b, a = (float(np.clip(c, 0.0, 1.0)) for c in rgba)
    color = (int(round(255 * r)) << 16) | (int(round(255 * g)) << 8) | int(round(255 * b))
    return {
        "uuid": _uuid(),
        "type": "MeshPhongMaterial",
        "color": color,
        "reflectivity": 0.5,
        "side": 2,
        "transparent": a < 1.0,
        "opacity": a,
        "depthWrite": a >= 1.0,
        "vertexColors": 0,
    }


def _buffer(array: np.ndarray, item_size: int) -> dict[str, Any]:
    array = np.ascontiguousarray(array)
    kind = {np.dtype(np.float32): "Float32Array", np.dtype(np.uint32): "Uint32Array"}[array.dtype]
    return {"itemSize": item_size, "type": kind, "array": array.ravel(), "normalized": False}


def _uuid() -> str:
    return str(uuid.uuid4())


def _b64(data: bytes) -> str:
    import base64

    return base64.b64encode(data).decode("ascii")


def _text_png(text: str, color: str) -> tuple[bytes, float]:
    """``text`` drawn on a transparent PNG, and its width / height."""
    from matplotlib import font_manager
    from PIL import Image, ImageDraw, ImageFont

    size = 64
    font = ImageFont.truetype(font_manager.findfont("DejaVu Sans"), size)
    box = font.getbbox(text)
    width, height = int(box[2] - box[0]) + 24, int(size * 1.35)
    image = Image.new("RGBA", (width, height), (255, 255, 255, 0))
    draw = ImageDraw.Draw(image)
    draw.rounded_rectangle((0, 0, width - 1, height - 1), radius=14, fill=(255, 255, 255, 200))
    draw.text((12 - box[0], (height - size) // 2 - 4), text, font=font, fill=color)
    out = io.BytesIO()
    image.save(out, format="PNG")
    return out.getvalue(), width / height
