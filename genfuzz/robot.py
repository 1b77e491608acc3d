r"""The one wrapper of Pinocchio: a fixed-base arm and its rigid-body dynamics.

.. math::

    M(q)\,\ddot q + C(q, \dot q)\,\dot q + G(q) = \tau \qquad (8)

The arm is described by a URDF. genfuzz works with one coordinate per velocity
degree of freedom: a continuous joint, which Pinocchio represents as
(cos θ, sin θ), is seen as its angle θ.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import _checks
from .exceptions import ConfigError, RobotError
from .urdf import read_urdf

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


class Robot:
    """A fixed-base arm: Pinocchio model, data and joint metadata.

    Build one with :meth:`from_urdf`. All methods take and return arrays in
    genfuzz coordinates, shape (n,) with ``n`` the velocity DOF.

    Attributes:
        model: The Pinocchio model (treat as read-only).
        name: Robot name (the URDF's ``<robot name>`` unless given).
        urdf: Path of the URDF file, if loaded from one.
        joints: Per-joint metadata, in velocity order.
        locked: Joints removed from the model and the values they are held at.
        package_dirs: Folders where ``package://`` mesh URIs resolve.
        home: Home configuration [rad], shape (n,): the catalogue's named one,
            else :meth:`neutral`.

    """

    def __init__(
        self,
        model: pin.Model,
        *,
        name: str | None = None,
        urdf: str | Path | None = None,
        urdf_text: str | None = None,
        locked: Mapping[str, float] | None = None,
        package_dirs: list[str] | None = None,
    ) -> None:
        source = urdf if urdf is not None else (name or model.name)
        self.model = model
        self.data = model.createData()
        self.name = name or model.name
        self.urdf = Path(urdf) if urdf is not None else None
        self.urdf_text = urdf_text
        self.locked = dict(locked or {})
        self.package_dirs = list(package_dirs or [])
        self.joints = _joint_infos(model, source)
        if not self.joints:
            raise RobotError(source, "no movable joint (revolute, continuous or prismatic)")
        self.n = model.nv
        self._continuous = [
            (model.joints[j.index].idx_q, model.joints[j.index].idx_v)
            for j in self.joints
            if j.kind == "continuous"
        ]
        _check_masses(self, source)
        self.home = self.neutral()

    # ------------------------------------------------------------------ build
    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        *,
        lock: Mapping[str, float] | None = None,
        gravity: float | None = None,
        name: str | None = None,
        package_dirs: list[str] | None = None,
    ) -> Robot:
        """Load a fixed-base arm from a URDF file.

        Args:
            path: URDF file.
            lock: Joints to hold fixed, name → position [rad or m]; they leave
                the model (Pinocchio ``buildReducedModel``).
            gravity: Magnitude of gravity along −z [m/s²]; Pinocchio's 9.81 if
                not given.
            name: Robot name; the URDF's ``<robot name>`` if not given.
            package_dirs: Folders where ``package://`` URIs resolve (kept for
                the viewer; dynamics do not need meshes).

        Raises:
            RobotError: The file is missing or invalid, the root is floating or
                planar, a joint is unsupported, a moving body has no mass, or a
                lock names an unknown joint.

        """
        text = read_urdf(path)
        try:
            model = pin.buildModelFromXML(text)
        except (RuntimeError, ValueError) as exc:
            raise RobotError(path, f"Pinocchio cannot load it: {str(exc).strip()}") from None
        locked: dict[str, float] = {}
        if lock:
            model, locked = _lock_joints(model, lock, path)
        robot = cls(
            model,
            name=name,
            urdf=path,
            urdf_text=text,
            locked=locked,
            package_dirs=package_dirs,
        )
        if gravity is not None:
            robot.set_gravity(gravity)
        return robot

    def copy(self) -> Robot:
        """A deep copy with its own model and data (for a plant to modify)."""
        other = Robot.__new__(Robot)
        other.__dict__.update(self.__dict__)
        other.model = self.model.copy()
        other.data = other.model.createData()
        other.locked = dict(self.locked)
        return other

    # ------------------------------------------------------------ properties
    @property
    def joint_names(self) -> list[str]:
        """Names of the actuated joints, in velocity order."""
        return [j.name for j in self.joints]

    @property
    def lower(self) -> np.ndarray:
        """Lower position limits [rad or m], shape (n,)."""
        return np.array([j.lower for j in self.joints])

    @property
    def upper(self) -> np.ndarray:
        """Upper position limits [rad or m], shape (n,)."""
        return np.array([j.upper for j in self.joints])

    @property
    def velocity_limit(self) -> np.ndarray:
        """Velocity limits [rad/s or m/s], shape (n,); inf where unspecified."""
        return np.array([j.velocity for j in self.joints])

    @property
    def effort_limit(self) -> np.ndarray:
        """Effort limits [N·m or N], shape (n,); inf where unspecified."""
        return np.array([j.effort for j in self.joints])

    @property
    def gravity_magnitude(self) -> float:
        """|g| [m/s²]."""
        return float(np.linalg.norm(self.model.gravity.linear))

    def set_gravity(self, g: float) -> None:
        """Set gravity to ``g`` [m/s²] along −z (the paper uses 9.8)."""
        g = _checks.nonnegative("gravity", g)
        self.model.gravity.linear = np.array([0.0, 0.0, -g])

    def total_mass(self) -> float:
        """Total mass of the moving bodies [kg]."""
        return float(sum(self.model.inertias[j].mass for j in range(1, self.model.njoints)))

    # --------------------------------------------------------------- dynamics
    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq,) of genfuzz coordinates ``q`` (n,)."""
        if not self._continuous:
            return q
        out = np.empty(self.model.nq)
        for j in self.joints:
            joint = self.model.joints[j.index]
            if j.kind == "continuous":
                out[joint.idx_q] = np.cos(q[joint.idx_v])
                out[joint.idx_q + 1] = np.sin(q[joint.idx_v])
            else:
                out[joint.idx_q] = q[joint.idx_v]
        return out

    def coordinates(self, q_pin: np.ndarray) -> np.ndarray:
        """Genfuzz coordinates (n,) of a Pinocchio configuration (nq,)."""
        if not self._continuous:
            return np.array(q_pin, dtype=float)
        out = np.empty(self.n)
        for j in self.joints:
            joint = self.model.joints[j.index]
            if j.kind == "continuous":
                out[joint.idx_v] = np.arctan2(q_pin[joint.idx_q + 1], q_pin[joint.idx_q])
            else:
                out[joint.idx_v] = q_pin[joint.idx_q]
        return out

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) by CRBA, symmetric, shape (n, n)."""
        m = pin.crba(self.model, self.data, self.configuration(q))
        return np.triu(m) + np.triu(m, 1).T

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """C(q, q̇) q̇ + G(q) by RNEA [N·m], shape (n,)."""
        return pin.nonLinearEffects(self.model, self.data, self.configuration(q), dq).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q) [N·m], shape (n,)."""
        return pin.computeGeneralizedGravity(self.model, self.data, self.configuration(q)).copy()

    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """τ = M(q) q̈ + C(q, q̇) q̇ + G(q) by RNEA [N·m], shape (n,)."""
        return pin.rnea(self.model, self.data, self.configuration(q), dq, ddq).copy()

    def forward_dynamics(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = M⁻¹(τ − C q̇ − G) by ABA [rad/s²], shape (n,); (10)–(11)."""
        return pin.aba(self.model, self.data, self.configuration(q), dq, tau).copy()

    def drift(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """F(q, q̇) = −M⁻¹(C q̇ + G), the unforced acceleration, shape (n,); (11)."""
        return self.forward_dynamics(q, dq, np.zeros(self.n))

    def torque_regressor(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Y(q, q̇, q̈) with RNEA(q, q̇, q̈) = Y π, shape (n, 10·n_bodies).

        ``pin.computeJointTorqueRegressor``; π is :meth:`dynamic_parameters`.
        """
        return pin.computeJointTorqueRegressor(
            self.model, self.data, self.configuration(q), dq, ddq
        ).copy()

    def dynamic_parameters(self) -> np.ndarray:
        """π: per body [m, mc_x, mc_y, mc_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz], shape (10·nb,).

        Units per body: [kg], [kg·m] ×3, [kg·m²] ×6, in the joint frame, the
        order of :meth:`torque_regressor`'s columns.
        """
        return np.concatenate(
            [self.model.inertias[j].toDynamicParameters() for j in range(1, self.model.njoints)]
        )

    def neutral(self) -> np.ndarray:
        """A configuration inside the limits: 0 where allowed, else the middle."""
        lo, hi = self.lower, self.upper
        q = np.zeros(self.n)
        outside = (q < lo) | (q > hi)
        q[outside] = 0.5 * (lo[outside] + hi[outside])
        return q

    def tip_point(self) -> np.ndarray:
        """The tip of the last joint's body, in that joint's frame [m], shape (3,).

        The frame attached to the last joint farthest from it (e.g. a UR's
        ``tool0``, the Panda's hand TCP when its fingers are locked); the
        body's centre of mass if no frame is attached.
        """
        last = self.joints[-1].index
        best = np.zeros(3)
        for frame in self.model.frames:
            if frame.parentJoint == last:
                p = np.array(frame.placement.translation)
                if np.linalg.norm(p) > np.linalg.norm(best):
                    best = p
        if not np.any(best):
            best = np.array(self.model.inertias[last].lever)
        return best

    def add_point_mass(self, joint: int, mass: float, point: np.ndarray) -> None:
        """Add a point mass [kg] at ``point`` [m] (joint frame) to the body of ``joint``.

        ``joint`` is the velocity index (0-based). A negative mass removes mass
        from the body, as long as the body keeps a positive total.
        """
        index = self.joints[joint].index
        inertia = self.model.inertias[index]
        added = pin.Inertia(float(mass), np.asarray(point, dtype=float), np.zeros((3, 3)))
        self.model.inertias[index] = inertia + added

    def __repr__(self) -> str:
        return f"Robot(name={self.name!r}, n={self.n}, joints={self.joint_names})"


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


def _check_masses(robot: Robot, source: str | Path) -> None:
    model, data = robot.model, robot.data
    pin.computeSubtreeMasses(model, data)
    for j in robot.joints:
        if not data.mass[j.index] > 0.0:
            raise RobotError(
                source,
                f"joint {j.name!r} moves no mass: link {j.link!r} and the links after it "
                "are massless (a link without <inertial> loads as massless)",
            )
    rng = np.random.default_rng(0)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    for trial in range(4):
        q = robot.neutral() if trial == 0 else rng.uniform(lo, hi)
        m = robot.mass_matrix(q)
        scale = max(float(np.max(np.abs(np.diag(m)))), 1e-300)
        eig = np.linalg.eigvalsh(m)
        if not eig[0] > 1e-12 * scale:
            worst = int(np.argmin(np.diag(m)))
            raise RobotError(
                source,
                "mass matrix M(q) is not positive definite "
                f"(smallest eigenvalue {eig[0]:.3g}): joint {robot.joints[worst].name!r} "
                "moves no inertia about its axis",
            )


def _lock_joints(
    model: pin.Model, lock: Mapping[str, float], source: str | Path
) -> tuple[pin.Model, dict[str, float]]:
    q_ref = pin.neutral(model)
    ids: list[int] = []
    locked: dict[str, float] = {}
    names = list(model.names)[1:]
    for joint_name, value in lock.items():
        if not model.existJointName(joint_name):
            raise RobotError(
                source,
                f"cannot lock unknown joint {joint_name!r}; joints: {', '.join(names)}",
            )
        jid = model.getJointId(joint_name)
        joint = model.joints[jid]
        if joint.nq != 1:
            raise RobotError(source, f"cannot lock joint {joint_name!r}: only 1-DOF joints")
        try:
            value = _checks.finite(f"lock value of {joint_name}", value)
        except ConfigError as exc:
            raise RobotError(source, str(exc)) from None
        q_ref[joint.idx_q] = value
        ids.append(jid)
        locked[joint_name] = value
    if len(ids) == model.njoints - 1:
        raise RobotError(source, "no movable joint left after locking")
    reduced = pin.buildReducedModel(model, ids, q_ref)
    return reduced, locked
