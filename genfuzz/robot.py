r"""The one wrapper of Pinocchio: a fixed-base arm and its rigid-body dynamics.

.. math::

    M(q)\,\ddot q + C(q, \dot q)\,\dot q + G(q) = \tau \qquad (8)

The arm is described by a URDF. genfuzz works with one coordinate per velocity
degree of freedom: a continuous joint, which Pinocchio represents as
(cos θ, sin θ), is seen as its angle θ.

One arm out of a bigger robot: ``joints=`` keeps the joints matching
shell-style patterns and locks every other one (Pinocchio
``buildReducedModel``) at its home or neutral value; a ``<mimic>`` joint
follows its leader (Pinocchio's ``JointModelMimic``) and is no coordinate of
its own (docs/design.md, "One arm out of a bigger robot").
"""

from __future__ import annotations

import fnmatch
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from lxml import etree

from . import _checks
from .drive import Drive
from .exceptions import ConfigError, RobotError
from .urdf import captured_stderr, check_urdf_text, read_checked_urdf, urdfdom_error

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


@dataclass(frozen=True)
class Mimic:
    """A ``<mimic>`` joint: q = multiplier · q_leader + offset.

    Attributes:
        joint: The joint that follows.
        leader: The joint it follows.
        multiplier: Ratio to the leader's position.
        offset: Offset [rad or m].

    """

    joint: str
    leader: str
    multiplier: float = 1.0
    offset: float = 0.0


class Robot:
    """A fixed-base arm: Pinocchio model, data and joint metadata.

    Build one with :meth:`from_urdf`. All methods take and return arrays in
    genfuzz coordinates, shape (n,) with ``n`` the velocity DOF.

    Attributes:
        model: The Pinocchio model (treat as read-only).
        name: Robot name (the URDF's ``<robot name>`` unless given).
        urdf: Path of the URDF file, if loaded from one.
        joints: Per-joint metadata, in velocity order.
        locked: Joints removed from the model and the values they are held at
            [rad or m] (a continuous joint's angle; a floating or planar joint
            held at its neutral pose is not listed).
        mimic: Joints that follow a controlled joint, by name (not counted in
            ``n``; Pinocchio moves them with their leader).
        package_dirs: Folders where ``package://`` mesh URIs resolve.
        home: Home configuration [rad or m], shape (n,): the catalogue's
            named one, else :meth:`neutral`.

    """

    def __init__(
        self,
        model: pin.Model,
        *,
        name: str | None = None,
        urdf: str | Path | None = None,
        urdf_text: str | None = None,
        locked: Mapping[str, float] | None = None,
        mimic: Mapping[str, Mimic] | None = None,
        package_dirs: list[str] | None = None,
    ) -> None:
        source = urdf if urdf is not None else (name or model.name)
        self.model = model
        self.data = model.createData()
        self.name = name or model.name
        self.urdf = Path(urdf) if urdf is not None else None
        self.urdf_text = urdf_text
        self.locked = dict(locked or {})
        self.mimic = dict(mimic or {})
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
        self._mimic_model = any(
            model.joints[i].shortname() == "JointModelMimic" for i in range(1, model.njoints)
        )
        self._unmimicked: _Unmimicked | None = None
        _check_masses(self, source)
        self.home = self.neutral()
        self.drive = Drive().per_joint(self.n)

    # ------------------------------------------------------------------ build
    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        *,
        lock: Mapping[str, float] | None = None,
        joints: Sequence[str] | None = None,
        home: Mapping[str, float] | None = None,
        gravity: float | None = None,
        name: str | None = None,
        package_dirs: list[str] | None = None,
    ) -> Robot:
        """Load a fixed-base arm from a URDF file.

        Args:
            path: URDF file.
            lock: Joints to hold fixed, name → position [rad or m] (a
                continuous joint's angle); they leave the model (Pinocchio
                ``buildReducedModel``). Each value must lie within the joint's
                limits.
            joints: Joints to keep, as shell-style patterns (``"arm_left_*"``,
                :func:`fnmatch.fnmatchcase`); every other joint is locked at
                ``home`` (or its neutral value: 0 within the limits, else
                mid-range; a floating or planar joint at its neutral pose).
                All joints if None. A joint in ``lock`` is locked even if a
                pattern matches it.
            home: Named positions [rad or m]: the home of kept joints, and the
                value locked joints are held at when ``lock`` gives none.
            gravity: Magnitude of gravity along −z [m/s²]; Pinocchio's 9.81 if
                not given.
            name: Robot name; the URDF's ``<robot name>`` if not given.
            package_dirs: Folders where ``package://`` URIs resolve (kept for
                the viewer; dynamics do not need meshes).

        Raises:
            RobotError: The file is missing or invalid, the root is floating or
                planar, a joint is unsupported, a moving body has no mass, a
                pattern matches no joint, or a lock names an unknown joint, a
                mimic joint, or a value outside the limits.

        """
        text, root = read_checked_urdf(path)
        selection = select_joints(text, path, lock=lock, joints=joints, home=home, root=root)
        robot = cls(
            selection.model,
            name=name,
            urdf=path,
            urdf_text=text,
            locked=selection.locked,
            mimic=selection.mimic,
            package_dirs=package_dirs,
        )
        if selection.unmimicked is not None:
            robot._unmimicked = _Unmimicked(selection.unmimicked, robot)
        robot.home = robot.neutral()
        for joint, value in (home or {}).items():
            if joint in robot.joint_names:
                robot.home[robot.joint_names.index(joint)] = value
        robot.home = np.clip(robot.home, robot.lower, robot.upper)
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
        if self._unmimicked is not None:
            other._unmimicked = _Unmimicked(self._unmimicked.model, other)
        return other

    def with_drive(self, drive: Drive | None) -> Robot:
        """A copy whose joints carry ``drive``: rotor inertia and friction the URDF does not state.

        The armature I_a enters the copy's Pinocchio model (``model.armature``),
        so its CRBA, RNEA and ABA give M(q) + diag(I_a): a plant built on the
        copy and every controller that uses it as its nominal model have it.
        The friction is kept in :attr:`drive` for the plants (and a model-based
        controller) to apply; :meth:`forward_dynamics` does not include it.

        Args:
            drive: The drive, a scalar or one value per joint in each field
                (:class:`genfuzz.drive.Drive`); None or zero: none.

        Raises:
            DimensionError: A field gives a number of values other than 1 or n.
            ConfigError: A negative or non-finite value.

        """
        other = self.copy()
        other.drive = (drive or Drive()).per_joint(self.n)
        armature = other.model.armature.copy()
        for joint, value in zip(self.joints, other.drive.armature):
            armature[self.model.joints[joint.index].idx_v] = value
        other.model.armature = armature
        other.data = other.model.createData()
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
    def units(self) -> list[str]:
        """Unit of each joint's position, ``"rad"`` or ``"m"``, in velocity order."""
        return [j.unit for j in self.joints]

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

    def with_gravity(self, g: float | None) -> Robot:
        """The robot under |g| = ``g`` [m/s²] along −z; a copy only if that changes it.

        The one place a scenario's gravity is applied: None, or the robot's own
        gravity, returns the robot itself.
        """
        if g is None or self.gravity_magnitude == g:
            return self
        robot = self.copy()
        robot.set_gravity(g)
        return robot

    def total_mass(self) -> float:
        """Total mass of the moving bodies [kg]."""
        return float(sum(self.model.inertias[j].mass for j in range(1, self.model.njoints)))

    def arm_mass(self) -> float:
        """Mass of the arm that carries the payload [kg]: what its revolute joints turn.

        The bodies that a revolute or continuous joint on the chain of
        :meth:`payload_site` turns: what a payload rating scales with. Not the
        carriage of a prismatic lift or a gantry's axes under the arm (their
        mass only slides), nor another limb of a tree (Baxter's other arm).
        Mimic joints count as their leader's kind. With no turning joint on
        the chain (a gantry), all the moving mass (:meth:`total_mass`).
        """
        model = self.model
        kinds = {j.name: j.kind for j in self.joints}
        for follower, relation in self.mimic.items():
            kinds.setdefault(follower, kinds.get(relation.leader, "revolute"))
        site = self.joints[self.payload_site()[0]].index
        chain = {int(j) for j in model.supports[site]}
        turning = {
            j for j in chain if j > 0 and kinds.get(model.names[j], "prismatic") != "prismatic"
        }
        mass = sum(
            model.inertias[j].mass
            for j in range(1, model.njoints)
            if turning.intersection(int(k) for k in model.supports[j])
        )
        return float(mass) if mass > 0.0 else self.total_mass()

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
        """Joint-space inertia M(q) by CRBA, symmetric, shape (n, n).

        With mimic joints, column by column by RNEA: Pinocchio 4.1's CRBA
        couples the joints after a mimic joint wrongly (tests/test_robot.py).
        """
        if self._mimic_model:
            return _mass_matrix_by_rnea(self, q)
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
        """q̈ = M⁻¹(τ − C q̇ − G) by ABA [rad/s²], shape (n,); (10)–(11).

        With mimic joints (which Pinocchio 4.1's ABA does not support), by
        :meth:`mass_matrix`, RNEA and a Cholesky solve.
        """
        if self._mimic_model:
            return _solve_dynamics(self, q, dq, tau)
        return pin.aba(self.model, self.data, self.configuration(q), dq, tau).copy()

    @property
    def dynamics_solver(self) -> Callable[..., np.ndarray]:
        """``pin.aba``, or :func:`solve_dynamics_pin` (same arguments) with mimic joints.

        For a plant that calls the forward dynamics on Pinocchio
        configurations itself: ``robot.dynamics_solver(model, data, q_pin, v, tau)``.
        """
        return solve_dynamics_pin if self._mimic_model else pin.aba

    def drift(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """F(q, q̇) = −M⁻¹(C q̇ + G), the unforced acceleration, shape (n,); (11)."""
        return self.forward_dynamics(q, dq, np.zeros(self.n))

    def torque_regressor(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Y(q, q̇, q̈) with RNEA(q, q̇, q̈) = Y π, shape (n, 10·n_bodies).

        ``pin.computeJointTorqueRegressor``; π is :meth:`dynamic_parameters`.

        With mimic joints (which Pinocchio 4.1's regressor does not support),
        Jᵀ Y_u(q_u, J q̇, J q̈) of the model with the mimic joints as joints of
        their own (q_u = J q + offsets): the same bodies, in the same order.

        Raises:
            RobotError: The robot has mimic joints and was not loaded by
                :meth:`from_urdf`.

        """
        if self._mimic_model:
            if self._unmimicked is None:
                raise RobotError(
                    self.name,
                    "the torque regressor of a model with mimic joints needs Robot.from_urdf",
                )
            return self._unmimicked.regressor(q, dq, ddq)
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
        return neutral_position(self.lower, self.upper)

    def tip_point(self, joint: int | None = None) -> np.ndarray:
        """The tip of a joint's body, in that joint's frame [m], shape (3,).

        The frame attached to joint ``joint`` (velocity order; the last if
        None) farthest from it (e.g. a UR's ``tool0``, the Panda's hand TCP);
        the body's centre of mass if no frame is attached.

        Raises:
            ConfigError: ``joint`` is not in 0 … n − 1.

        """
        if joint is not None and not 0 <= joint < self.n:
            raise ConfigError("joint", joint, f"must be in 0..{self.n - 1}")
        last = self.joints[-1 if joint is None else joint].index
        best = np.zeros(3)
        for frame in self.model.frames:
            if frame.parentJoint == last:
                p = np.array(frame.placement.translation)
                if np.linalg.norm(p) > np.linalg.norm(best):
                    best = p
        if not np.any(best):
            best = np.array(self.model.inertias[last].lever)
        return best

    def payload_site(self) -> tuple[int, np.ndarray]:
        """Where a payload rides: a joint (velocity order) and a point in its frame [m].

        The tip of the last joint's body (:meth:`tip_point`), except where the
        last joint is a finger: two or more joints without joints below them
        (mimic followers included) on one body, a gripper's jaws. A finger's
        joint does not carry the weight of what the hand holds, and a light
        finger under a payload slides off whatever the controller does, so
        the payload rides on the hand: the tip of the joint that moves it
        (the Panda's hand TCP on panda_joint7 when its fingers are kept).
        """
        model = self.model
        last = self.joints[-1].index
        hand = int(model.parents[last])
        parents = [int(model.parents[j]) for j in range(model.njoints)]
        fingers = [j for j in range(1, model.njoints) if parents[j] == hand]
        if len(fingers) >= 2 and not any(parents[j] in fingers for j in range(1, model.njoints)):
            index_of = {j.index: k for k, j in enumerate(self.joints)}
            while hand > 0 and hand not in index_of:  # a joint genfuzz does not control
                hand = parents[hand]
            if hand > 0:
                return index_of[hand], self.tip_point(index_of[hand])
        return self.n - 1, self.tip_point()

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


def _build_model(text: str, root: etree._Element, source: str | Path) -> pin.Model:
    """Pinocchio's model of checked URDF text; any note of urdfdom's is a refusal.

    urdfdom writes its notes to stderr and goes on with part of the robot
    (a link without its ``<inertial>``); they are captured, never shown, and
    the first becomes the one line of the error. The loaded mass is then
    compared with the URDF's.
    """
    failure: Exception | None = None
    with captured_stderr() as captured:
        try:
            model = pin.buildModelFromXML(text)
        except (RuntimeError, ValueError) as exc:
            failure = exc
    note = urdfdom_error("".join(captured))
    if note is not None:
        raise RobotError(source, f"Pinocchio's URDF parser (urdfdom) refused part of it: {note}")
    if failure is not None:
        reason = str(failure).strip().splitlines()[0] if str(failure).strip() else "unknown"
        raise RobotError(source, f"Pinocchio cannot load it: {reason}")
    expected = 0.0
    for link in root.findall("link"):
        mass = link.find("inertial/mass")
        if mass is not None:
            expected += float(mass.get("value", "0"))
    loaded = float(sum(model.inertias[j].mass for j in range(model.njoints)))
    if abs(loaded - expected) > 1e-9 * max(abs(expected), 1.0):
        raise RobotError(
            source,
            f"Pinocchio loaded {loaded:g} kg of the URDF's {expected:g} kg (a link's "
            "<inertial> was dropped)",
        )
    return model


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


class _Unmimicked:
    """The model with mimic joints as joints of their own, and the map to it.

    q_u = J q + c (J: (nv_u, n), 1 at each joint, the multiplier at a mimic
    joint's leader; c: the offsets), so q̇_u = J q̇ and q̈_u = J q̈.
    """

    def __init__(self, model: pin.Model, robot: Robot) -> None:
        self.model = model
        self.data = model.createData()
        names = list(model.names)[1:]
        if names != list(robot.model.names)[1:]:
            raise RobotError(robot.name, "the mimic and unmimicked models differ")
        n_u = model.nv
        self.jac = np.zeros((n_u, robot.n))
        self.offset = np.zeros(n_u)
        self.kinds: list[tuple[int, int]] = []  # (idx_q, nq) per joint
        for i, name in enumerate(names, start=1):
            joint = model.joints[i]
            self.kinds.append((joint.idx_q, joint.nq))
            if name in robot.mimic:
                rel = robot.mimic[name]
                self.jac[joint.idx_v, robot.joint_names.index(rel.leader)] = rel.multiplier
                self.offset[joint.idx_v] = rel.offset
            else:
                self.jac[joint.idx_v, robot.joint_names.index(name)] = 1.0

    def regressor(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Jᵀ Y_u(q_u, J q̇, J q̈), shape (n, 10·n_bodies)."""
        angles = self.jac @ np.asarray(q, dtype=float) + self.offset  # (nv_u,)
        config = np.empty(self.model.nq)
        for v, (iq, nq) in enumerate(self.kinds):
            if nq == 2:
                config[iq : iq + 2] = np.cos(angles[v]), np.sin(angles[v])
            else:
                config[iq] = angles[v]
        y = pin.computeJointTorqueRegressor(
            self.model, self.data, config, self.jac @ dq, self.jac @ ddq
        )
        return self.jac.T @ y


def neutral_position(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """0 where within [lower, upper], else mid-range [rad or m], shape of ``lower``."""
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    q = np.zeros(lo.shape)
    outside = (q < lo) | (q > hi)
    q[outside] = 0.5 * (lo[outside] + hi[outside])
    return q


def mass_matrix_by_rnea(model: pin.Model, data: pin.Data, config: np.ndarray) -> np.ndarray:
    """M e_i = RNEA(q, 0, e_i) − G(q), column by column, symmetrised, shape (nv, nv).

    ``config`` is Pinocchio's configuration (nq,). For models with mimic
    joints, whose CRBA Pinocchio 4.1 gets wrong past a mimic joint.
    """
    zero = np.zeros(model.nv)
    g = pin.rnea(model, data, config, zero, zero).copy()
    m = np.column_stack([pin.rnea(model, data, config, zero, e) - g for e in np.eye(model.nv)])
    return 0.5 * (m + m.T)


def solve_dynamics_pin(
    model: pin.Model, data: pin.Data, config: np.ndarray, v: np.ndarray, tau: np.ndarray
) -> np.ndarray:
    """``pin.aba``'s q̈ = M⁻¹(τ − C q̇ − G) by RNEA and Cholesky, shape (nv,).

    The same arguments as ``pin.aba`` (``config`` (nq,), ``v`` and ``tau``
    (nv,)), for models with mimic joints, which ABA does not support.
    """
    m = mass_matrix_by_rnea(model, data, config)
    rhs = np.asarray(tau, dtype=float) - pin.nonLinearEffects(model, data, config, v)
    factor = np.linalg.cholesky(m)
    return np.linalg.solve(factor.T, np.linalg.solve(factor, rhs))


def _mass_matrix_by_rnea(robot: Robot, q: np.ndarray) -> np.ndarray:
    """M(q) of genfuzz coordinates ``q`` (n,) by :func:`mass_matrix_by_rnea`, shape (n, n)."""
    return mass_matrix_by_rnea(robot.model, robot.data, robot.configuration(q))


def _solve_dynamics(robot: Robot, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """q̈ = M⁻¹(τ − C q̇ − G) by :func:`solve_dynamics_pin` [rad/s² or m/s²], shape (n,)."""
    return solve_dynamics_pin(robot.model, robot.data, robot.configuration(q), dq, tau)


def mimic_relations(text: str, source: str | Path = "<string>") -> dict[str, Mimic]:
    """The ``<mimic>`` elements of movable joints in URDF ``text``, by follower name.

    Raises:
        RobotError: A ``<mimic>`` names no joint.

    """
    root = check_urdf_text(text, source)  # refuses a nameless <robot> too
    relations: dict[str, Mimic] = {}
    for joint in root.findall("joint"):
        elem = joint.find("mimic")
        if elem is None or joint.get("type") == "fixed":
            continue
        name = str(joint.get("name"))
        leader = elem.get("joint")
        if not leader:
            raise RobotError(source, f"the <mimic> of joint {name!r} names no joint")
        relations[name] = Mimic(
            name,
            leader,
            float(elem.get("multiplier", "1")),
            float(elem.get("offset", "0")),
        )
    return relations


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


def _kept(independent: list[str], patterns: Sequence[str], source: str | Path) -> set[str]:
    """The joints of ``independent`` matching any of ``patterns`` (fnmatch, case-sensitive)."""
    kept: set[str] = set()
    for pattern in patterns:
        matched = [j for j in independent if fnmatch.fnmatchcase(j, pattern)]
        if not matched:
            raise RobotError(
                source,
                f"joint pattern {pattern!r} matches no joint; joints: {', '.join(independent)}",
            )
        kept.update(matched)
    return kept


class Selection(NamedTuple):
    """What :func:`select_joints` builds."""

    model: pin.Model
    """The model of the kept joints (mimic joints following their leader)."""
    locked: dict[str, float]
    """Locked joints and their values [rad or m]."""
    mimic: dict[str, Mimic]
    """Mimic joints that follow a kept leader, by name."""
    unmimicked: pin.Model | None
    """With such joints: the same model with them as joints of their own."""


def select_joints(
    text: str,
    source: str | Path,
    *,
    lock: Mapping[str, float] | None = None,
    joints: Sequence[str] | None = None,
    home: Mapping[str, float] | None = None,
    root: etree._Element | None = None,
) -> Selection:
    """The model of checked URDF ``text`` keeping ``joints`` and locking the rest.

    A joint is locked when ``lock`` names it, or when ``joints`` is given and
    no pattern matches it; its value is ``lock``'s, else ``home``'s, else its
    neutral value (0 within the limits, else mid-range; a continuous joint at
    angle θ is (cos θ, sin θ); a floating or planar joint at its neutral pose).
    A ``<mimic>`` joint follows its leader: with the leader kept, Pinocchio
    moves it (``JointModelMimic``); with the leader locked, it is locked at
    multiplier · value + offset.

    Args:
        text: URDF text, already checked (:func:`genfuzz.urdf.read_urdf`).
        source: The file, for messages.
        lock: Joint name → position [rad or m].
        joints: Shell-style patterns of the joints to keep (a string is split
            at commas); all if None.
        home: Joint name → position [rad or m] for locked joints ``lock``
            does not give a value.
        root: ``text`` parsed (:func:`genfuzz.urdf.read_checked_urdf`); parsed
            and checked here if None.

    Returns:
        The reduced model, the locked joints with their values, the mimic
        joints that follow a kept leader, and (with such joints) the same
        model with them as joints of their own.

    Raises:
        RobotError: A pattern matches no joint; a lock names an unknown or a
            mimic joint, a value outside the joint's limits, or a value for a
            floating or planar joint; nothing is left to move; Pinocchio
            cannot model a mimic joint whose leader is kept.

    """
    if isinstance(joints, str):  # "arm_*,head_*", as on the command line
        joints = [pattern.strip() for pattern in joints.split(",")]
    relations = mimic_relations(text, source)
    full = _build_model(text, check_urdf_text(text, source) if root is None else root, source)
    names = list(full.names)[1:]
    orphans = {f: r for f, r in relations.items() if r.leader not in names}
    for follower, rel in relations.items():
        if follower in orphans:
            if joints is None:  # a selection holds it at its neutral value
                raise RobotError(
                    source,
                    f"joint {follower!r} mimics {rel.leader!r}, which is not a joint; "
                    "select the joints to control with --joints",
                )
            continue
        if rel.leader in relations:
            raise RobotError(
                source,
                f"joint {follower!r} mimics {rel.leader!r}, itself a mimic joint (not supported)",
            )
    independent = [j for j in names if j not in relations]
    lock = dict(lock or {})
    for joint, value in lock.items():
        _check_lock(full, joint, value, names, relations, source)
    kept = _kept(independent, joints, source) if joints is not None else set(independent)
    kept -= set(lock)
    if not independent:
        return Selection(full, {}, {}, None)  # Robot says: no movable joint
    if not kept:
        raise RobotError(source, "no movable joint left after locking")
    values: dict[str, float | None] = {}
    for joint in independent:
        if joint in kept:
            continue
        jid = full.getJointId(joint)
        if full.joints[jid].nv != 1:
            values[joint] = None  # floating, planar, spherical: neutral pose
        elif joint in lock:
            values[joint] = float(lock[joint])
        else:
            lower, upper = _joint_limits(full, jid)
            if home and joint in home:
                values[joint] = float(np.clip(home[joint], lower, upper))
            else:
                values[joint] = float(neutral_position(np.array([lower]), np.array([upper]))[0])
    followers = {f: r for f, r in relations.items() if r.leader in kept}
    for follower, rel in relations.items():
        if follower in orphans:
            lower, upper = _joint_limits(full, full.getJointId(follower))
            values[follower] = float(neutral_position(np.array([lower]), np.array([upper]))[0])
        elif follower not in followers:
            leader = values[rel.leader]
            values[follower] = None if leader is None else rel.multiplier * leader + rel.offset
    model = full
    if followers:
        try:
            model = pin.buildModelFromXML(
                _without_mimic(text, source, set(relations) - set(followers)), mimic=True
            )
        except (RuntimeError, ValueError) as exc:
            leaders = sorted({r.leader for r in followers.values()})
            them = "them" if len(leaders) > 1 else "it"
            raise RobotError(
                source,
                f"Pinocchio cannot model the mimic joints of {', '.join(map(repr, leaders))} "
                f"({str(exc).strip()}); lock {them} or leave {them} out of the joints",
            ) from None
    locked = {j: float(v) for j, v in values.items() if v is not None}
    reduced = _reduce(model, values, source)
    unmimicked = _reduce(full, values, source) if followers else None
    return Selection(reduced, locked, followers, unmimicked)


def _reduce(model: pin.Model, values: Mapping[str, float | None], source: str | Path) -> pin.Model:
    """``model`` with the joints of ``values`` locked there (None: the neutral pose)."""
    if not values:
        return model
    q_ref = pin.neutral(model)
    ids = []
    for joint, held in values.items():
        jid = model.getJointId(joint)
        ids.append(jid)
        if held is None:
            continue
        iq = model.joints[jid].idx_q
        if model.joints[jid].nq == 2:  # continuous: (cos θ, sin θ)
            q_ref[iq : iq + 2] = np.cos(held), np.sin(held)
        else:
            q_ref[iq] = held
    try:
        return pin.buildReducedModel(model, sorted(ids), q_ref)
    except (RuntimeError, ValueError) as exc:
        raise RobotError(source, f"Pinocchio cannot lock the joints: {str(exc).strip()}") from None


def _check_lock(
    model: pin.Model,
    joint: str,
    value: float,
    names: list[str],
    relations: Mapping[str, Mimic],
    source: str | Path,
) -> None:
    """Refuse a lock of an unknown or mimic joint, or at a value it cannot take."""
    if joint not in names:
        raise RobotError(source, f"cannot lock unknown joint {joint!r}; joints: {', '.join(names)}")
    if joint in relations:
        leader = relations[joint].leader
        raise RobotError(
            source, f"cannot lock joint {joint!r}: it mimics {leader!r}; lock {leader!r} instead"
        )
    try:
        value = _checks.finite(f"lock value of {joint}", value)
    except ConfigError as exc:
        raise RobotError(source, str(exc)) from None
    jid = model.getJointId(joint)
    if model.joints[jid].nv != 1:
        raise RobotError(
            source,
            f"cannot lock joint {joint!r} at a value: it is {_joint_kind(model, jid)} "
            "(left out of the joints, it is held at its neutral pose)",
        )
    lower, upper = _joint_limits(model, jid)
    if not lower <= value <= upper:
        raise RobotError(
            source,
            f"cannot lock joint {joint!r} at {value:g}: outside its limits [{lower:g}, {upper:g}]",
        )


def _without_mimic(text: str, source: str | Path, followers: set[str]) -> str:
    """URDF ``text`` with the ``<mimic>`` of ``followers`` removed (they load as joints)."""
    if not followers:
        return text
    root = check_urdf_text(text, source)
    for joint in root.findall("joint"):
        if joint.get("name") in followers:
            for elem in joint.findall("mimic"):
                joint.remove(elem)
    from lxml import etree

    return etree.tostring(root, encoding="unicode")
