"""Joint kinds, units and limits: what genfuzz reads of each joint of a Pinocchio model."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import RobotError

#: Joint kinds genfuzz controls.
JOINT_KINDS = ("revolute", "continuous", "prismatic")

_KIND_BY_SHORTNAME = {
    "JointModelRX": "revolute",
    "JointModelRY": "revolute",
    "JointModelRZ": "revolute",
    "JointModelRevoluteUnaligned": "revolute",
    "JointModelRUBX": "continuous",
    "JointModelRUBY": "continuous",
    "JointModelRUBZ": "continuous",
    "JointModelRevoluteUnboundedUnaligned": "continuous",
    "JointModelPX": "prismatic",
    "JointModelPY": "prismatic",
    "JointModelPZ": "prismatic",
    "JointModelPrismaticUnaligned": "prismatic",
}

_UNSUPPORTED = {
    "JointModelFreeFlyer": "floating",
    "JointModelPlanar": "planar",
    "JointModelSpherical": "spherical",
    "JointModelSphericalZYX": "spherical",
}


@dataclass(frozen=True)
class JointInfo:
    """One actuated joint of a :class:`Robot`.

    Attributes:
        name: Joint name in the URDF.
        kind: ``"revolute"``, ``"continuous"`` or ``"prismatic"``.
        index: Pinocchio joint index (1-based; 0 is the universe).
        link: Name of the link the joint moves.
        lower: Lower position limit [rad or m] (−inf when unbounded).
        upper: Upper position limit [rad or m] (+inf when unbounded).
        velocity: Velocity limit [rad/s or m/s] (inf when unspecified).
        effort: Effort limit [N·m or N] (inf when unspecified).

    """

    name: str
    kind: str
    index: int
    link: str
    lower: float
    upper: float
    velocity: float
    effort: float

    @property
    def unit(self) -> str:
        """Unit of position: ``"m"`` for a prismatic joint, else ``"rad"``."""
        return position_unit(self.kind)

    @property
    def velocity_unit(self) -> str:
        """Unit of velocity: ``"m/s"`` or ``"rad/s"``."""
        return f"{self.unit}/s"

    @property
    def effort_unit(self) -> str:
        """Unit of effort: ``"N"`` for a prismatic joint, else ``"N·m"``."""
        return effort_unit(self.unit)


def position_unit(kind: str) -> str:
    """Unit of position of a joint of ``kind``: ``"m"`` if prismatic, else ``"rad"``."""
    return "m" if kind == "prismatic" else "rad"


def effort_unit(unit: str) -> str:
    """Unit of effort of a joint whose position is in ``unit``: ``"N"`` or ``"N·m"``."""
    return "N" if unit == "m" else "N·m"


def unit_label(units: Sequence[str]) -> str:
    """One label for several joints' units: ``"rad"``, ``"m"``, or ``"rad|m"`` when mixed."""
    seen = list(dict.fromkeys(units)) or ["rad"]
    return "|".join(seen)


def neutral_position(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """0 where within [lower, upper], else mid-range [rad or m], shape of ``lower``."""
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    q = np.zeros(lo.shape)
    outside = (q < lo) | (q > hi)
    q[outside] = 0.5 * (lo[outside] + hi[outside])
    return q


def _joint_kind(model: pin.Model, jid: int) -> str:
    short = model.joints[jid].shortname()
    return _KIND_BY_SHORTNAME.get(short) or _UNSUPPORTED.get(short, short)


def _joint_limits(model: pin.Model, jid: int) -> tuple[float, float]:
    """Position limits [rad or m] of 1-DOF joint ``jid``; ±inf when unbounded."""
    if _joint_kind(model, jid) != "revolute" and _joint_kind(model, jid) != "prismatic":
        return -np.inf, np.inf
    iq = model.joints[jid].idx_q
    lower, upper = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
    return (lower, upper) if lower < upper else (-np.inf, np.inf)


def _joint_infos(model: pin.Model, source: str | Path) -> list[JointInfo]:
    infos: list[JointInfo] = []
    link_of_joint: dict[int, str] = {}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint not in link_of_joint:
            link_of_joint[frame.parentJoint] = frame.name
    for index in range(1, model.njoints):
        joint = model.joints[index]
        name = model.names[index]
        short = joint.shortname()
        if short == "JointModelMimic":
            continue  # follows its leader: no coordinate of its own
        if short in _UNSUPPORTED:
            raise RobotError(
                source,
                f"joint {name!r} is {_UNSUPPORTED[short]}: genfuzz controls fixed-base "
                "arms of revolute, continuous and prismatic joints",
            )
        kind = _KIND_BY_SHORTNAME.get(short)
        if kind is None:
            raise RobotError(source, f"joint {name!r} of Pinocchio type {short} is not supported")
        iq, iv = joint.idx_q, joint.idx_v
        if kind == "continuous":
            lower, upper = -np.inf, np.inf
        else:
            lower = float(model.lowerPositionLimit[iq])
            upper = float(model.upperPositionLimit[iq])
            if not lower < upper:
                lower, upper = -np.inf, np.inf
        infos.append(
            JointInfo(
                name=name,
                kind=kind,
                index=index,
                link=link_of_joint.get(index, name),
                lower=lower,
                upper=upper,
                velocity=_limit(model.velocityLimit[iv]),
                effort=_limit(model.effortLimit[iv]),
            )
        )
    return infos


def _limit(value: float) -> float:
    """A URDF limit of 0 (or absurdly large) means unspecified: inf."""
    value = float(value)
    return value if 0.0 < value < 1e30 else float("inf")
