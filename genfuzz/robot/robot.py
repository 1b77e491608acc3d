"""The one wrapper of Pinocchio: a fixed-base arm and its rigid-body dynamics (:class:`Robot`)."""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from .. import _checks
from ..drive import Drive
from ..exceptions import ConfigError, RobotError
from ..urdf import read_checked_urdf
from .joints import _joint_infos, neutral_position
from .mimic import Mimic, _Unmimicked, mass_matrix_by_rnea, solve_dynamics_pin
from .selection import select_joints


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
        urdf_text: The URDF's text, if it was read from a file or a string.
        home: Home configuration [rad or m], shape (n,): the catalogue's
            named one, else :meth:`neutral`.
        home_named: Whether ``home`` was named (:meth:`from_urdf`'s ``home``,
            as the catalogue gives it): the default scenario keeps a named
            home and chooses one for any other (:mod:`genfuzz.scenarios.home`).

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
        plain = [
            (model.joints[j.index].idx_q, model.joints[j.index].idx_v)
            for j in self.joints
            if j.kind != "continuous"
        ]
        # configuration()'s index arrays: q_pin[plain_q] = q[plain_v], cos/sin at cos_q.
        self._plain_q, self._plain_v = np.array(plain, dtype=int).reshape(-1, 2).T
        self._cos_q, self._cos_v = np.array(self._continuous, dtype=int).reshape(-1, 2).T
        self._mimic_model = any(
            model.joints[i].shortname() == "JointModelMimic" for i in range(1, model.njoints)
        )
        self._unmimicked: _Unmimicked | None = None
        _check_masses(self, source)
        self.home = self.neutral()
        self.home_named = False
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
        robot.home_named = home is not None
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
        """Set gravity to ``g`` [m/s²] along −z (the paper uses 9.8).

        Args:
            g: Gravity's magnitude [m/s²], >= 0.

        """
        g = _checks.nonnegative("gravity", g)
        self.model.gravity.linear = np.array([0.0, 0.0, -g])

    def with_gravity(self, g: float | None) -> Robot:
        """The robot under |g| = ``g`` [m/s²] along −z; a copy only if that changes it.

        The one place a scenario's gravity is applied: None, or the robot's own
        gravity, returns the robot itself.

        Args:
            g: Gravity's magnitude [m/s²], or None for the robot's own.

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
        """Pinocchio configuration (nq,) of genfuzz coordinates ``q`` (n,).

        Args:
            q: Joint positions [rad or m], shape (n,).

        """
        if not self._continuous:
            return q
        out = np.empty(self.model.nq)
        out[self._plain_q] = q[self._plain_v]
        out[self._cos_q] = np.cos(q[self._cos_v])
        out[self._cos_q + 1] = np.sin(q[self._cos_v])
        return out

    def coordinates(self, q_pin: np.ndarray) -> np.ndarray:
        """Genfuzz coordinates (n,) of a Pinocchio configuration (nq,).

        Args:
            q_pin: Pinocchio configuration, shape (nq,).

        """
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

        Args:
            q: Joint positions [rad or m], shape (n,).

        """
        if self._mimic_model:
            return _mass_matrix_by_rnea(self, q)
        m = pin.crba(self.model, self.data, self.configuration(q))  # its upper triangle
        lower, upper = _triangles(m.shape[0])
        out = m.copy()
        out[lower] = m[upper]  # 2.6 µs where np.triu twice took 13.5 (n = 7)
        return out

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """C(q, q̇) q̇ + G(q) by RNEA [N·m], shape (n,).

        Args:
            q: Joint positions [rad or m], shape (n,).
            dq: Joint velocities [rad/s or m/s], shape (n,).

        """
        return pin.nonLinearEffects(self.model, self.data, self.configuration(q), dq).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q) [N·m], shape (n,).

        Args:
            q: Joint positions [rad or m], shape (n,).

        """
        return pin.computeGeneralizedGravity(self.model, self.data, self.configuration(q)).copy()

    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """τ = M(q) q̈ + C(q, q̇) q̇ + G(q) by RNEA [N·m], shape (n,).

        Args:
            q: Joint positions [rad or m], shape (n,).
            dq: Joint velocities [rad/s or m/s], shape (n,).
            ddq: Joint accelerations [rad/s² or m/s²], shape (n,).

        """
        return pin.rnea(self.model, self.data, self.configuration(q), dq, ddq).copy()

    def forward_dynamics(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = M⁻¹(τ − C q̇ − G) by ABA [rad/s²], shape (n,); (10)–(11).

        With mimic joints (which Pinocchio 4.1's ABA does not support), by
        :meth:`mass_matrix`, RNEA and a Cholesky solve.

        Args:
            q: Joint positions [rad or m], shape (n,).
            dq: Joint velocities [rad/s or m/s], shape (n,).
            tau: Joint torques [N·m or N], shape (n,).

        """
        if self._mimic_model:
            return _solve_dynamics(self, q, dq, tau)
        return pin.aba(self.model, self.data, self.configuration(q), dq, tau).copy()

    @property
    def dynamics_solver(self) -> Callable[..., np.ndarray]:
        """``pin.aba``, or ``solve_dynamics_pin`` (same arguments) with mimic joints.

        For a plant that calls the forward dynamics on Pinocchio
        configurations itself: ``robot.dynamics_solver(model, data, q_pin, v, tau)``.
        """
        return solve_dynamics_pin if self._mimic_model else pin.aba

    def drift(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """F(q, q̇) = −M⁻¹(C q̇ + G), the unforced acceleration, shape (n,); (11).

        Args:
            q: Joint positions [rad or m], shape (n,).
            dq: Joint velocities [rad/s or m/s], shape (n,).

        """
        return self.forward_dynamics(q, dq, np.zeros(self.n))

    def torque_regressor(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Y(q, q̇, q̈) with RNEA(q, q̇, q̈) = Y π, shape (n, 10·n_bodies).

        ``pin.computeJointTorqueRegressor``; π is :meth:`dynamic_parameters`.

        With mimic joints (which Pinocchio 4.1's regressor does not support),
        Jᵀ Y_u(q_u, J q̇, J q̈) of the model with the mimic joints as joints of
        their own (q_u = J q + offsets): the same bodies, in the same order.

        Args:
            q: Joint positions [rad or m], shape (n,).
            dq: Joint velocities [rad/s or m/s], shape (n,).
            ddq: Joint accelerations [rad/s² or m/s²], shape (n,).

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

        Args:
            joint: Velocity index of the joint, 0 … n − 1; None for the last.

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

        Args:
            joint: Velocity index (0-based) of the joint whose body takes the mass.
            mass: Mass [kg]; negative removes mass, the body keeping a positive total.
            point: Where, in the joint's frame [m], shape (3,).

        """
        index = self.joints[joint].index
        inertia = self.model.inertias[index]
        added = pin.Inertia(float(mass), np.asarray(point, dtype=float), np.zeros((3, 3)))
        self.model.inertias[index] = inertia + added

    def __repr__(self) -> str:
        return f"Robot(name={self.name!r}, n={self.n}, joints={self.joint_names})"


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


@functools.lru_cache(maxsize=None)
def _triangles(n: int) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Indices of the strict lower triangle of an (n, n) matrix, and of its mirror above."""
    rows, cols = np.tril_indices(n, -1)
    return (rows, cols), (cols, rows)


def _mass_matrix_by_rnea(robot: Robot, q: np.ndarray) -> np.ndarray:
    """M(q) of genfuzz coordinates ``q`` (n,) by :func:`mass_matrix_by_rnea`, shape (n, n)."""
    return mass_matrix_by_rnea(robot.model, robot.data, robot.configuration(q))


def _solve_dynamics(robot: Robot, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """q̈ = M⁻¹(τ − C q̇ − G) by ``solve_dynamics_pin`` [rad/s² or m/s²], shape (n,)."""
    return solve_dynamics_pin(robot.model, robot.data, robot.configuration(q), dq, tau)
