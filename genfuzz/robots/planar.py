"""Planar n-link arms made to order: the paper's arm generalised."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .. import _checks
from ..exceptions import ConfigError
from ..report.files import atomic_open

#: Gravity the default effort limits are sized for [m/s²].
GRAVITY = 9.81
#: Default effort limit over the horizontal arm's gravity torque.
EFFORT_MARGIN = 2.0
#: Payload the default effort limits allow for, as a fraction of the arm's mass.
PAYLOAD_ALLOWANCE = 0.25


def planar_urdf(
    n: int,
    lengths: float | Sequence[float] = 0.5,
    masses: float | Sequence[float] = 1.0,
    *,
    effort: float | Sequence[float] | None = None,
    velocity: float | Sequence[float] = 5.0,
    radius: float = 0.02,
    name: str | None = None,
) -> str:
    """URDF text of a planar n-link arm with point masses at the link tips.

    Like the paper's arm (robots/twolink.urdf): every joint turns about −y, so
    the arm moves in the x–z plane with gravity (−z) in it; q = 0 is
    horizontal; link i is a massless rod of ``lengths[i]`` with a point mass
    ``masses[i]`` at its tip. Written through yourdfpy's URDF model.

    Args:
        n: Number of links/joints, >= 1.
        lengths: Link lengths [m], scalar or shape (n,).
        masses: Tip masses [kg], scalar or shape (n,).
        effort: Effort limits [N·m], scalar or shape (n,); if None, twice the
            gravity torque of the arm held horizontal (its worst case) with a
            payload of 25 % of its mass at the tip, rounded up to 1 N·m.
        velocity: Velocity limits [rad/s], scalar or shape (n,).
        radius: Radius of the drawn rods [m].
        name: Robot name (``planar<n>`` by default).

    Raises:
        ConfigError: n < 1 or above :data:`genfuzz.limits.JOINTS`, or a
            non-positive length, mass or limit.

    """
    import yourdfpy as y

    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ConfigError("n", n, "must be an integer >= 1")
    from ..limits import JOINTS

    if n > JOINTS.value():
        raise ConfigError("n", n, "", message=f"{n} links exceed the {JOINTS.hint()}")
    ls = _checks.positive_vector("lengths", lengths, n)
    ms = _checks.positive_vector("masses", masses, n)
    if effort is None:
        with np.errstate(over="ignore", invalid="ignore"):  # checked just below
            tips = np.cumsum(ls)  # x of each tip when horizontal [m]
            base = np.concatenate(([0.0], tips[:-1]))  # x of each joint [m]
            loaded = ms.copy()
            loaded[-1] += PAYLOAD_ALLOWANCE * float(ms.sum())  # a payload at the tip
            gravity = [float(np.sum(loaded[i:] * (tips[i:] - base[i]))) * GRAVITY for i in range(n)]
            efforts = np.ceil(EFFORT_MARGIN * np.array(gravity))
        if not np.all(np.isfinite(efforts)) or not np.all(np.isfinite(tips)):
            raise ConfigError(
                "lengths",
                lengths,
                "",
                message="lengths and masses overflow: the arm's holding torque is not a finite "
                "number (give lengths [m] and masses [kg] of an arm)",
            )
    else:
        efforts = _checks.positive_vector("effort", effort, n)
    velocities = _checks.positive_vector("velocity", velocity, n)
    radius = _checks.positive("radius", radius)

    def origin(x: float) -> np.ndarray:
        t = np.eye(4)
        t[0, 3] = x
        return t

    def rod(length: float) -> np.ndarray:
        t = np.eye(4)
        t[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # cylinder axis z → x
        t[0, 3] = 0.5 * length
        return t

    steel = y.Material(name="steel", color=y.Color(rgba=np.array([0.55, 0.6, 0.68, 1.0])))
    orange = y.Material(name="orange", color=y.Color(rgba=np.array([0.95, 0.45, 0.1, 1.0])))
    links = [
        y.Link(
            name="base",
            visuals=[
                y.Visual(
                    origin=origin(0.0),
                    geometry=y.Geometry(box=y.Box(size=np.array([0.2, 0.2, 0.1]))),
                    material=steel,
                )
            ],
        )
    ]
    joints = []
    for i in range(n):
        links.append(
            y.Link(
                name=f"link{i + 1}",
                inertial=y.Inertial(
                    origin=origin(float(ls[i])), mass=float(ms[i]), inertia=np.zeros((3, 3))
                ),
                visuals=[
                    y.Visual(
                        origin=rod(float(ls[i])),
                        geometry=y.Geometry(
                            cylinder=y.Cylinder(radius=radius, length=float(ls[i]))
                        ),
                        material=steel,
                    ),
                    y.Visual(
                        origin=origin(float(ls[i])),
                        geometry=y.Geometry(sphere=y.Sphere(radius=2.5 * radius)),
                        material=orange,
                    ),
                ],
            )
        )
        joints.append(
            y.Joint(
                name=f"joint{i + 1}",
                type="revolute",
                parent="base" if i == 0 else f"link{i}",
                child=f"link{i + 1}",
                origin=origin(0.0 if i == 0 else float(ls[i - 1])),
                axis=np.array([0.0, -1.0, 0.0]),
                limit=y.Limit(
                    lower=-np.pi,
                    upper=np.pi,
                    effort=float(efforts[i]),
                    velocity=float(velocities[i]),
                ),
            )
        )
    links.append(y.Link(name="tool"))
    joints.append(
        y.Joint(
            name="tool_joint",
            type="fixed",
            parent=f"link{n}",
            child="tool",
            origin=origin(float(ls[-1])),
        )
    )
    robot = y.Robot(
        name=name or f"planar{n}", links=links, joints=joints, materials=[steel, orange]
    )
    urdf = y.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    text = urdf.write_xml_string()
    return text.decode("utf-8") if isinstance(text, bytes) else str(text)


def planar(
    n: int,
    lengths: float | Sequence[float] = 0.5,
    masses: float | Sequence[float] = 1.0,
    *,
    path: str | Path | None = None,
    **kwargs: object,
) -> Path:
    """Write a planar n-link arm URDF (see :func:`planar_urdf`) and return its path.

    Args:
        n: Number of joints.
        lengths: Link lengths [m].
        masses: Tip masses [kg].
        path: Where to write; ``planar<n>.urdf`` in the current folder if None.
        **kwargs: Passed to :func:`planar_urdf`.

    """
    text = planar_urdf(n, lengths, masses, **kwargs)  # type: ignore[arg-type]
    out = Path(path) if path is not None else Path(f"planar{n}.urdf")
    with atomic_open(out) as fh:
        fh.write(text)
    return out
