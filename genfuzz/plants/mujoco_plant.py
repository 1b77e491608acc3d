"""A second engine: MuJoCo on the same URDF (extra ``genfuzz[mujoco]``)."""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .. import _checks
from ..exceptions import ConfigError, MuJoCoNotFound, PlantError, PlantWarning
from ..robot import Robot
from ..uncertainty import Payload, Uncertainty
from . import _kernels
from .pinocchio_plant import joint_index, plant_drive, work_array
from .plant import Plant

#: Integrators of :class:`MuJoCoPlant` (MuJoCo's ``mjINT_*``).
MUJOCO_INTEGRATORS = ("rk4", "euler", "implicitfast")

#: Compiler options added to the URDF (``<robot><mujoco><compiler/>``).
COMPILER = {
    "discardvisual": "true",
    "balanceinertia": "true",
    "strippath": "true",
    "fusestatic": "true",
    "boundinertia": "1e-12",  # point masses (zero inertia) are bodies MuJoCo refuses
}


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError:
        raise MuJoCoNotFound() from None
    if mujoco.get_mju_user_warning() is not _engine_warning:
        mujoco.set_mju_user_warning(_engine_warning)  # its raw "WARNING:" lines, translated
    return mujoco


def _engine_warning(message: str) -> None:
    """MuJoCo's warning (printed raw on stdout by default) as a :class:`PlantWarning`."""
    warnings.warn(f"MuJoCo: {message.strip()}", PlantWarning, stacklevel=2)


class MuJoCoPlant(Plant):
    r"""The true arm in MuJoCo, loaded from the robot's URDF text.

    MuJoCo compiles the same URDF Pinocchio loaded (visuals stripped; with
    contacts off, every geometry dropped, so no mesh is needed). Joints the
    robot holds locked become fixed joints at their value. A torque acts on
    every controlled joint through ``qfrc_applied``. Joint limits and
    contacts are off unless asked for, and the extras (armature, damping,
    dry friction) are zero by default, so that the plant is the rigid-body
    model Pinocchio integrates; ``docs/architecture.md`` gives the measured
    agreement.

    The scenario's uncertainty applies as in :class:`PinocchioPlant`:
    payload masses (time-varying) are added to the body inertia in the
    compiled model; viscous friction F_v q̇ is MuJoCo's joint damping (in
    every stage); F_c sgn(q̇) (at the step's start) and τ_d (at its middle)
    are held over each MuJoCo step. The drive (:mod:`genfuzz.drive`: the
    robot's stated one plus the uncertainty's) is MuJoCo's: its armature
    ``dof_armature``, its viscous friction ``dof_damping`` and its Coulomb
    friction ``dof_frictionloss`` (MuJoCo's stick and slip, where Pinocchio's
    plant has F_c sgn(q̇)).

    Args:
        robot: Nominal model, with its URDF text.
        uncertainty: Payload, friction and disturbance.
        integrator: ``"rk4"`` (default), ``"euler"`` or ``"implicitfast"``.
        substeps: MuJoCo steps per :meth:`advance`, >= 1.
        armature: Rotor inertia added on each joint [kg·m²], scalar or (n,),
            on top of the drive's.
        damping: Viscous joint damping [N·m·s/rad], scalar or (n,), integrated
            implicitly by MuJoCo.
        frictionloss: Dry friction [N·m], scalar or (n,) (MuJoCo's
            constraint-based stick and slip).
        payload: Payload(s) on top of the uncertainty's, which the controller
            is not told about.
        contacts: Keep the collision geometry and let it collide (meshes are
            then resolved against the robot's package folders).
        limits: Enforce the URDF's joint position limits.

    Raises:
        MuJoCoNotFound: mujoco is not installed.
        PlantError: The robot has no URDF text, or MuJoCo cannot compile it.
        ConfigError: A bad option value.

    """

    def __init__(
        self,
        robot: Robot,
        uncertainty: Uncertainty | None = None,
        *,
        integrator: str = "rk4",
        substeps: int = 1,
        armature: Any = 0.0,
        damping: Any = 0.0,
        frictionloss: Any = 0.0,
        payload: Payload | Sequence[Payload] | None = None,
        contacts: bool = False,
        limits: bool = False,
    ) -> None:
        mujoco = _mujoco()
        self._mj = mujoco
        _checks.choice("integrator", integrator, MUJOCO_INTEGRATORS)
        if (
            isinstance(substeps, bool)
            or not isinstance(substeps, (int, np.integer))
            or substeps < 1
        ):
            raise ConfigError("substeps", substeps, "must be an integer >= 1")
        if robot.urdf_text is None:
            raise PlantError(
                robot.name, "MuJoCoPlant needs the robot's URDF text (load it with Robot.from_urdf)"
            )
        n = robot.n
        self.n = n
        self.joint_names = robot.joint_names
        self.robot = robot.copy()
        self.substeps = int(substeps)
        self.uncertainty = uncertainty or Uncertainty()
        extra = (
            ()
            if payload is None
            else (payload,)
            if isinstance(payload, Payload)
            else tuple(payload)
        )
        self.payloads = tuple(self.uncertainty.payloads) + extra
        self.contacts = bool(contacts)
        self.xml = mujoco_urdf(robot, contacts=self.contacts)
        try:
            model = mujoco.MjModel.from_xml_string(self.xml)
        except ValueError as exc:
            reason = "; ".join(line.strip() for line in str(exc).strip().splitlines())
            raise PlantError(robot.name, f"MuJoCo cannot load its URDF: {reason}") from None
        self.model = model
        self.data = mujoco.MjData(model)
        names = [model.joint(i).name for i in range(model.njnt)]
        missing = [j for j in self.joint_names if j not in names]
        if missing or model.njnt != n:
            raise PlantError(
                robot.name,
                f"MuJoCo's joints {names} are not the robot's {self.joint_names}",
            )
        ids = [names.index(j) for j in self.joint_names]
        self._qadr = np.array([model.jnt_qposadr[i] for i in ids])
        self._vadr = np.array([model.jnt_dofadr[i] for i in ids])
        self._body = [int(model.jnt_bodyid[i]) for i in ids]
        model.opt.gravity[:] = robot.model.gravity.linear
        model.opt.integrator = {
            "rk4": mujoco.mjtIntegrator.mjINT_RK4,
            "euler": mujoco.mjtIntegrator.mjINT_EULER,
            "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
        }[integrator]
        # The drive (the robot's stated one plus the uncertainty's) and the extras on top.
        self.drive = plant_drive(robot, self.uncertainty)
        model.dof_armature[self._vadr] = self.drive.armature + _checks.nonnegative_vector(
            "armature", armature, n
        )
        model.dof_damping[self._vadr] = self.drive.damping + _checks.nonnegative_vector(
            "damping", damping, n
        )
        model.dof_frictionloss[self._vadr] = self.drive.coulomb + _checks.nonnegative_vector(
            "frictionloss", frictionloss, n
        )
        if not limits:
            model.jnt_limited[:] = 0
        if not self.contacts:
            model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        # Payloads: the joint's body inertia, nominal (Pinocchio's, the same URDF) plus masses.
        self._payloads: list[tuple[int, Payload]] = []
        for p in self.payloads:
            j = joint_index(robot, p.joint)
            nominal = robot.model.inertias[robot.joints[j].index].mass
            if nominal + float(np.min(p.masses)) <= 0.0:
                raise ConfigError(
                    f"payload on joint {robot.joint_names[j]!r}",
                    float(np.min(p.masses)),
                    f"would leave the body without mass (nominal {nominal:g} kg)",
                )
            self._payloads.append((j, p))
        self._applied: tuple[float, ...] | None = None
        self._mode, self._W = work_array(n, self.uncertainty)
        # Viscous friction as MuJoCo's damping (a passive force, in every RK4 stage).
        model.dof_damping[self._vadr] += self._W[_kernels.VISCOUS]
        self._W[_kernels.VISCOUS] = 0.0
        fr = self.uncertainty.friction
        if fr is not None and not np.any(fr.coulomb):
            self._mode &= ~1
        # What MuJoCo derived from the model at compile, again with the armature set above:
        # dof_invweight0 scales the softness of the dry-friction constraint (without it,
        # 40× too soft on an FR3's wrist, whose armature is 38× its link's inertia).
        mujoco.mj_setConst(model, self.data)
        self._q = np.zeros(n)
        self._dq = np.zeros(n)
        self._t = 0.0

    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        """Back to t = 0 at ``q0`` [rad], ``dq0`` [rad/s], shapes (n,).

        Args:
            q0: Initial positions [rad or m], shape (n,).
            dq0: Initial velocities [rad/s or m/s], shape (n,).

        """
        mj, d = self._mj, self.data
        mj.mj_resetData(self.model, d)
        d.qpos[self._qadr] = _checks.vector("q0", q0, self.n)
        d.qvel[self._vadr] = _checks.vector("dq0", dq0, self.n)
        self._t = 0.0
        self._set_payloads(0.0)
        self._read()

    @property
    def q(self) -> np.ndarray:
        """True positions [rad], shape (n,)."""
        return self._q

    @property
    def dq(self) -> np.ndarray:
        """True velocities [rad/s], shape (n,)."""
        return self._dq

    @property
    def t(self) -> float:
        """Time since :meth:`reset` [s]."""
        return self._t

    def advance(self, tau: np.ndarray, dt: float) -> None:
        """``substeps`` MuJoCo steps over ``dt`` [s] with ``tau`` [N·m] (n,) on the joints.

        Args:
            tau: Joint torques [N·m or N], shape (n,).
            dt: Time step [s], > 0.

        """
        model, d, step = self.model, self.data, self._mj.mj_step
        h = dt / self.substeps
        if model.opt.timestep != h:
            model.opt.timestep = h
        tau = np.asarray(tau, dtype=float)
        t0 = self._t
        for i in range(self.substeps):
            t = t0 + i * h
            if self._payloads:
                self._set_payloads(t)
            if self._mode:
                d.qfrc_applied[self._vadr] = _kernels.joint_torque(
                    self._W, tau, d.qvel[self._vadr], t + 0.5 * h, self._mode
                )
            else:
                d.qfrc_applied[self._vadr] = tau
            step(model, d)
        self._t = t0 + dt
        self._read()

    def _read(self) -> None:
        self._q = self.data.qpos[self._qadr]  # fancy indexing: new arrays
        self._dq = self.data.qvel[self._vadr]

    def _set_payloads(self, t: float) -> None:
        masses = tuple(p.mass(t) for _, p in self._payloads)
        if masses == self._applied:
            return
        model = self.model
        bodies: dict[int, pin.Inertia] = {}
        for (j, p), m in zip(self._payloads, masses):
            index = self.robot.joints[j].index
            inertia = bodies.get(j, self.robot.model.inertias[index].copy())
            if m != 0.0:
                inertia = inertia + pin.Inertia(float(m), np.asarray(p.point), np.zeros((3, 3)))
            bodies[j] = inertia
        for j, inertia in bodies.items():
            b = self._body[j]
            mass, com, rot = principal(inertia)
            model.body_mass[b] = mass
            model.body_ipos[b] = com
            model.body_iquat[b] = rot[0]
            model.body_inertia[b] = rot[1]
        self._applied = masses


def principal(inertia: pin.Inertia) -> tuple[float, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """MuJoCo's body inertia of a Pinocchio one: mass [kg], CoM [m], (quat (w, x, y, z), diag)."""
    values, vectors = np.linalg.eigh(np.asarray(inertia.inertia))
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] = -vectors[:, 0]
    quat = pin.Quaternion(vectors)
    wxyz = np.array([quat.w, quat.x, quat.y, quat.z])
    floor = 1e-10 * max(float(values.max()), 1.0)  # MuJoCo needs inertia > 0
    return float(inertia.mass), np.array(inertia.lever), (wxyz, np.maximum(values, floor))


def mujoco_urdf(robot: Robot, contacts: bool = False) -> str:
    """The robot's URDF text as MuJoCo should compile it.

    Visuals removed (and, without contacts, collisions too); locked and
    uncontrolled joints made fixed at their value (the joint's motion folded
    into its origin); ``<mujoco><compiler .../></mujoco>`` added
    (:data:`COMPILER`).
    """
    assert robot.urdf_text is not None
    root = ET.fromstring(robot.urdf_text)
    for link in root.iter("link"):
        for tag in ("visual",) if contacts else ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    controlled = set(robot.joint_names)
    for joint in root.iter("joint"):
        name, kind = joint.get("name"), joint.get("type")
        if kind in ("fixed", None) or name in controlled:
            continue
        _fix_joint(joint, float(robot.locked.get(str(name), 0.0)))
    for old in root.findall("mujoco"):
        root.remove(old)
    mj = ET.SubElement(root, "mujoco")
    options = dict(COMPILER)
    if contacts:
        options["strippath"] = "false"
        _resolve_meshes(root, robot)
    ET.SubElement(mj, "compiler", options)
    return ET.tostring(root, encoding="unicode")


def _fix_joint(joint: ET.Element, value: float) -> None:
    """Make ``joint`` fixed at ``value`` [rad or m]: origin ← origin · motion(value)."""
    origin = joint.find("origin")
    xyz = np.array(
        [float(x) for x in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
    )
    rpy = np.array(
        [float(x) for x in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
    )
    axis_el = joint.find("axis")
    axis = np.array(
        [
            float(x)
            for x in (axis_el.get("xyz", "1 0 0") if axis_el is not None else "1 0 0").split()
        ]
    )
    axis = axis / np.linalg.norm(axis)
    placement = pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)
    if joint.get("type") == "prismatic":
        motion = pin.SE3(np.eye(3), axis * value)
    else:
        motion = pin.SE3(pin.exp3(axis * value), np.zeros(3))
    fixed = placement * motion
    joint.set("type", "fixed")
    for tag in ("axis", "limit", "mimic", "dynamics", "safety_controller", "calibration"):
        for el in joint.findall(tag):
            joint.remove(el)
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    origin.set("xyz", " ".join(repr(float(x)) for x in fixed.translation))
    origin.set("rpy", " ".join(repr(float(x)) for x in pin.rpy.matrixToRpy(fixed.rotation)))


def _resolve_meshes(root: ET.Element, robot: Robot) -> None:
    """Absolute paths for the collision meshes (``package://`` and relative URIs)."""
    base = robot.urdf.parent if robot.urdf is not None else Path(".")
    for mesh in root.iter("mesh"):
        uri = mesh.get("filename", "")
        path: Path | None = None
        if uri.startswith("package://"):
            rel = uri[len("package://") :]
            for folder in robot.package_dirs:
                if (Path(folder) / rel).is_file():
                    path = Path(folder) / rel
                    break
        elif uri.startswith("file://"):
            path = Path(uri[len("file://") :])
        elif uri:
            path = base / uri
        if path is None or not path.is_file():
            raise PlantError(robot.name, f"mesh {uri!r} not found for MuJoCo's contacts")
        mesh.set("filename", str(path.resolve()))
