"""The default plant: Pinocchio's ABA (C++) integrated by RK4 or Euler, with the uncertainty."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from ..drive import Drive
from ..exceptions import ConfigError
from ..robot import Robot
from ..uncertainty import Payload, Uncertainty
from . import _kernels
from .plant import Plant

#: Integrators of :class:`PinocchioPlant`.
INTEGRATORS = ("rk4", "euler")

_F64 = np.dtype(np.float64)


class PinocchioPlant(Plant):
    r"""The true arm on Pinocchio: the nominal model plus the uncertainty.

    .. math::

        \ddot q = \mathrm{ABA}(q, \dot q, \tau - D(t, \dot q)), \qquad
        D = F_v \dot q + F_c \operatorname{sgn}(\dot q) + \tau_d(t) \qquad (8)–(9)

    with the payload masses of time t added to the bodies, and the drive
    (:mod:`genfuzz.drive`: the robot's stated one plus the uncertainty's):
    its armature in the model's inertia (``model.armature``, in every ABA),
    its viscous and Coulomb friction in D. Each
    :meth:`advance` takes ``substeps`` fixed steps of RK4 (or semi-implicit
    Euler) on ``pin.aba``, the torque held; the payload is set at the start
    of each substep, D is evaluated at every stage.

    Args:
        robot: Nominal model (not modified: the plant copies it).
        uncertainty: Payload, friction, disturbance and an unstated drive
            (none by default).
        integrator: ``"rk4"`` or ``"euler"`` (semi-implicit).
        substeps: Integration steps per :meth:`advance`, >= 1.

    Raises:
        ConfigError: Unknown integrator, bad substeps, or a payload that
            names no joint or would leave its body without mass.

    """

    def __init__(
        self,
        robot: Robot,
        uncertainty: Uncertainty | None = None,
        integrator: str = "rk4",
        substeps: int = 1,
    ) -> None:
        _checks.choice("integrator", integrator, INTEGRATORS)
        if (
            isinstance(substeps, bool)
            or not isinstance(substeps, (int, np.integer))
            or substeps < 1
        ):
            raise ConfigError("substeps", substeps, "must be an integer >= 1")
        self.uncertainty = uncertainty or Uncertainty()
        #: The drive the plant's joints have: the robot's stated one plus the unstated one.
        self.drive = plant_drive(robot, self.uncertainty)
        self.robot = robot.with_drive(self.drive)  # its model.armature: in every ABA
        self.integrator = integrator
        self.substeps = int(substeps)
        self.n = robot.n
        self.joint_names = robot.joint_names
        self._payloads: list[tuple[int, int, Payload]] = []
        for p in self.uncertainty.payloads:
            j = joint_index(robot, p.joint)
            index = robot.joints[j].index
            nominal = robot.model.inertias[index].mass
            if nominal + float(np.min(p.masses)) <= 0.0:
                raise ConfigError(
                    f"payload on joint {robot.joint_names[j]!r}",
                    float(np.min(p.masses)),
                    f"would leave the body without mass (nominal {nominal:g} kg)",
                )
            self._payloads.append((j, index, p))
        self._nominal = {
            index: self.robot.model.inertias[index].copy() for _, index, _ in self._payloads
        }
        self._applied: tuple[float, ...] | None = None
        self._steady = (np.inf, -np.inf)  # [lo, hi): masses constant there (nothing yet)
        self._mode, self._W = work_array(self.n, self.uncertainty, self.drive)
        self._cfg = robot.configuration if robot._continuous else None
        W = self._W
        rows = tuple(W[_kernels.STAGE + 2 : _kernels.STAGE + 12])  # u1 .. u4: views, made once
        self._fast = (
            self.robot.model,
            self.robot.data,
            self._cfg,
            self._mode,
            W,
            W[_kernels.Q],
            W[_kernels.V],
            rows,
            self.robot.dynamics_solver,  # pin.aba (or with mimic joints, the constrained one)
            self.integrator == "euler",
            self.substeps,
        )
        self._q = np.zeros(self.n)
        self._dq = np.zeros(self.n)
        self._t = 0.0

    # ----------------------------------------------------------- protocol
    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        """Back to t = 0 at ``q0`` [rad], ``dq0`` [rad/s], shapes (n,).

        Args:
            q0: Initial positions [rad or m], shape (n,).
            dq0: Initial velocities [rad/s or m/s], shape (n,).

        """
        W = self._W
        W[_kernels.Q] = _checks.vector("q0", q0, self.n)
        W[_kernels.V] = _checks.vector("dq0", dq0, self.n)
        self._publish()
        self._t = 0.0
        self._steady = (np.inf, -np.inf)
        self.set_time(0.0)

    def _publish(self) -> None:
        state = self._W[:2].copy()  # fresh arrays: callers may keep them
        self._q, self._dq = state[0], state[1]

    @property
    def q(self) -> np.ndarray:
        """True positions [rad], shape (n,) (a new array after each :meth:`advance`)."""
        return self._q

    @property
    def dq(self) -> np.ndarray:
        """True velocities [rad/s], shape (n,) (a new array after each :meth:`advance`)."""
        return self._dq

    @property
    def t(self) -> float:
        """Time since :meth:`reset` [s]."""
        return self._t

    def advance(self, tau: np.ndarray, dt: float) -> None:
        """``substeps`` steps of the integrator over ``dt`` [s], ``tau`` [N·m] (n,) held.

        Args:
            tau: Joint torques [N·m or N], shape (n,).
            dt: Time step [s], > 0.

        """
        self._advance(tau, dt, None)

    def _advance(self, tau: np.ndarray, dt: float, runaway: np.ndarray | None) -> int:
        """:meth:`advance`; with ``runaway`` [rad/s] (n,), also the new state's check.

        Returns the check of :func:`_kernels.finish`: ``_kernels.OK`` (always when
        ``runaway`` is None), ``RUNAWAY`` (some |q̇| > runaway) or ``NOT_FINITE``.
        """
        if type(tau) is not np.ndarray or tau.dtype is not _F64:
            tau = np.ascontiguousarray(tau, dtype=float)
        model, data, cfg, mode, W, q, v, rows, aba, euler, substeps = self._fast
        u1, q2, v2, u2, q3, v3, u3, q4, v4, u4 = rows
        stage, finish = _kernels.stage, _kernels.finish
        h = dt / substeps
        t0 = self._t
        status = 0
        for i in range(substeps):
            t = t0 + i * h
            lo, hi = self._steady
            if not lo <= t < hi:
                self.set_time(t)
            if mode:
                _kernels.begin(W, tau, t, mode)
            else:
                u1 = tau
            if euler:
                status = _kernels.euler(
                    W, aba(model, data, q if cfg is None else cfg(q), v, u1), h, runaway
                )
            elif cfg is None:
                stage(W, aba(model, data, q, v, u1), 1, h, t, mode, tau)
                stage(W, aba(model, data, q2, v2, u2), 2, h, t, mode, tau)
                stage(W, aba(model, data, q3, v3, u3), 3, h, t, mode, tau)
                status = finish(W, aba(model, data, q4, v4, u4), h, runaway)
            else:
                stage(W, aba(model, data, cfg(q), v, u1), 1, h, t, mode, tau)
                stage(W, aba(model, data, cfg(q2), v2, u2), 2, h, t, mode, tau)
                stage(W, aba(model, data, cfg(q3), v3, u3), 3, h, t, mode, tau)
                status = finish(W, aba(model, data, cfg(q4), v4, u4), h, runaway)
        self._t = t0 + dt
        state = W[:2].copy()  # fresh arrays: callers may keep them
        self._q, self._dq = state
        return status  # type: ignore[no-any-return]

    # ------------------------------------------------------------ helpers
    def acceleration(self, t: float, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ of the true plant at ``t`` [s] under ``tau`` [N·m]: ABA(q, q̇, τ − D), (n,).

        Args:
            t: Time [s] (the payload's and the disturbance's).
            q: Joint positions [rad or m], shape (n,).
            dq: Joint velocities [rad/s or m/s], shape (n,).
            tau: Applied joint torques [N·m or N], shape (n,).

        """
        W = np.zeros_like(self._W)
        W[_kernels.VISCOUS :] = self._W[_kernels.VISCOUS :]
        tau, dq = np.asarray(tau, dtype=float), np.asarray(dq, dtype=float)
        u = _kernels.joint_torque(W, tau, dq, float(t), self._mode)
        return self.robot.forward_dynamics(q, dq, u)

    def set_time(self, t: float) -> None:
        """Apply the payload masses of time ``t`` [s] to the model.

        Args:
            t: Time [s].

        """
        if not self._payloads:
            self._steady = (-np.inf, np.inf)
            return
        masses = tuple(p.mass(t) for _, _, p in self._payloads)
        self._steady = _steady_window(t, [p for _, _, p in self._payloads])
        if masses == self._applied:
            return
        model = self.robot.model
        for index, inertia in self._nominal.items():
            model.inertias[index] = inertia.copy()
        for (j, _, p), m in zip(self._payloads, masses):
            if m != 0.0:
                self.robot.add_point_mass(j, m, p.point)
        self._applied = masses

    def payload_masses(self, t: float) -> np.ndarray:
        """Added payload mass of each payload at ``t`` [kg], shape (payloads,).

        Args:
            t: Time [s].

        """
        return np.array([p.mass(t) for _, _, p in self._payloads])


def plant_drive(robot: Robot, uncertainty: Uncertainty | None) -> Drive:
    """The drive of the plant's joints: the robot's (stated) plus the uncertainty's, (n,) each."""
    drive = robot.drive.per_joint(robot.n)
    if uncertainty is not None and uncertainty.drive is not None:
        drive = drive + uncertainty.drive.per_joint(robot.n)
    return drive


def work_array(
    n: int, uncertainty: Uncertainty, drive: Drive | None = None
) -> tuple[int, np.ndarray]:
    """The kernels' mode (friction 1, disturbance 2) and work array, shape (ROWS, n).

    The friction rows hold the uncertainty's F_v, F_c plus the drive's B, F_c.
    """
    W = np.zeros((_kernels.ROWS, n))
    fr, dist = uncertainty.friction, uncertainty.disturbance
    if fr is not None:
        W[_kernels.VISCOUS] = np.broadcast_to(fr.viscous, (n,))
        W[_kernels.COULOMB] = np.broadcast_to(fr.coulomb, (n,))
    friction = fr is not None
    if drive is not None and (np.any(drive.damping) or np.any(drive.coulomb)):
        W[_kernels.VISCOUS] += np.broadcast_to(drive.damping, (n,))
        W[_kernels.COULOMB] += np.broadcast_to(drive.coulomb, (n,))
        friction = True
    if dist is not None:
        W[_kernels.AMPLITUDE] = np.broadcast_to(dist.amplitude, (n,))
        W[_kernels.OMEGA] = np.broadcast_to(dist.omega, (n,))
        W[_kernels.PHASE] = np.broadcast_to(dist.phase, (n,))
    return (1 if friction else 0) | (2 if dist is not None else 0), W


def _steady_window(t: float, payloads: list[Payload]) -> tuple[float, float]:
    """The interval [lo, hi) around ``t`` [s] where no payload mass changes."""
    lo, hi = -np.inf, np.inf
    for p in payloads:
        times, masses = p.times, p.masses
        if t < times[0]:
            hi = min(hi, float(times[0]))
        elif t >= times[-1]:
            lo = max(lo, float(times[-1]))
        else:
            i = int(np.searchsorted(times, t, side="right")) - 1
            if masses[i] != masses[i + 1]:
                return (np.inf, -np.inf)  # changing: set at every substep
            lo, hi = max(lo, float(times[i])), min(hi, float(times[i + 1]))
    return (lo, hi)


def joint_index(robot: Robot, joint: Any) -> int:
    """Velocity index (0-based) of ``joint``, a name or an index of ``robot``.

    Raises:
        ConfigError: No such joint.

    """
    if isinstance(joint, str):
        if joint not in robot.joint_names:
            raise ConfigError(
                "payload joint", joint, f"is not a joint; joints: {', '.join(robot.joint_names)}"
            )
        return robot.joint_names.index(joint)
    if not 0 <= int(joint) < robot.n:
        raise ConfigError("payload joint", joint, f"must be in 0..{robot.n - 1}")
    return int(joint)
