"""Closed-loop simulation: a plant from the URDF, a controller, a reference.

The plant integrates the true dynamics (nominal model plus
:class:`~genfuzz.uncertainty.Uncertainty`) with fixed-step RK4 on ABA; the
controller runs at its own period ``dt`` and its torque is held over the
period (zero-order hold).
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from typing import Any

import numpy as np

from . import _checks
from .controllers.controller import StepController
from .exceptions import ConfigError, DivergenceError, InterruptedRun
from .reference import Reference
from .result import SimResult
from .robot import Robot
from .scenario import Scenario
from .uncertainty import Uncertainty

#: Plant integrators.
INTEGRATORS = ("rk4", "euler")

#: Progress callback: fraction done in [0, 1].
Progress = Callable[[float], None]

#: Observer of every sample: t [s], q (n,) [rad] and q_des (n,) [rad] (e.g. a live viewer).
Observer = Callable[[float, np.ndarray, np.ndarray], None]


class Plant:
    """The true arm: a private copy of the model with the uncertainty applied.

    Args:
        robot: Nominal model (not modified: the plant copies it).
        uncertainty: Payload, friction and disturbance.

    """

    def __init__(self, robot: Robot, uncertainty: Uncertainty | None = None) -> None:
        self.robot = robot.copy()
        self.uncertainty = uncertainty or Uncertainty()
        self.n = robot.n
        self._payloads = []
        for p in self.uncertainty.payloads:
            j = _joint_index(robot, p.joint)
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

    def set_time(self, t: float) -> None:
        """Apply the payload masses of time ``t`` [s] to the model."""
        if not self._payloads:
            return
        masses = tuple(p.mass(t) for _, _, p in self._payloads)
        if masses == self._applied:
            return
        model = self.robot.model
        for index, inertia in self._nominal.items():
            model.inertias[index] = inertia.copy()
        for (j, _, p), m in zip(self._payloads, masses):
            if m != 0.0:
                self.robot.add_point_mass(j, m, p.point)
        self._applied = masses

    def acceleration(self, t: float, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ of the true plant under torque ``tau`` [rad/s²], shape (n,)."""
        d = self.uncertainty.joint_torque(t, dq)
        return self.robot.forward_dynamics(q, dq, tau if d is None else tau - d)

    def payload_masses(self, t: float) -> np.ndarray:
        """Added payload mass of each payload at ``t`` [kg]."""
        return np.array([p.mass(t) for _, _, p in self._payloads])


def simulate(
    robot: Robot,
    controller: StepController,
    reference: Reference,
    duration: float,
    *,
    dt: float = 1e-3,
    substeps: int = 1,
    q0: Any = None,
    dq0: Any = None,
    uncertainty: Uncertainty | None = None,
    torque_limit: Any = None,
    integrator: str = "rk4",
    runaway_velocity: float | None = None,
    progress: Progress | None = None,
    observer: Observer | None = None,
    name: str | None = None,
    record_every: int = 1,
    compiled: bool = True,
) -> SimResult:
    """Run ``controller`` on the plant of ``robot`` along ``reference``.

    Args:
        robot: Nominal model; the plant is a copy of it with ``uncertainty``.
        controller: Anything with ``step(q, dq, q_des, dq_des, ddq_des, dt)``
            and ``reset()``; it is reset first.
        reference: Desired trajectory, with ``reference.n == robot.n``.
        duration: Simulated time [s], > 0.
        dt: Controller period [s], > 0 (1 kHz by default).
        substeps: Plant integration steps per controller period (ZOH torque).
        q0: Initial positions [rad], shape (n,); the reference's q_d(0) if None.
        dq0: Initial velocities [rad/s], shape (n,); zero if None.
        uncertainty: What the plant has beyond the nominal model.
        torque_limit: Saturation [N·m]: None for none, ``"urdf"`` for the
            URDF effort limits, or a scalar / shape (n,) array.
        integrator: ``"rk4"`` (default) or ``"euler"`` (semi-implicit).
        runaway_velocity: |q̇| [rad/s] beyond which the run counts as
            diverged; 10× the velocity limit (at least 100) where the URDF
            gives one, else 1000.
        progress: Called with the fraction done, about 100 times.
        observer: Called with (t, q, q_des) at every sample, as recorded.
        name: Name of the run in the result; the controller's ``name``.
        record_every: Keep every k-th sample only (long runs); the result's
            ``dt`` is then the sample period k·dt.
        compiled: Run the loop as compiled code when the controller and the
            reference have a compiled counterpart (``genfuzz._fastsim``:
            :class:`AdaptiveFuzzyISMC`, :class:`ComputedTorque`,
            :class:`Sinusoid`, unmodified) and there is no ``observer``;
            False for the Python loop, the reference. Both give the same
            samples to rounding.

    Returns:
        The samples at the controller rate.

    Raises:
        DivergenceError: Non-finite or runaway state or torque; its
            ``result`` holds the samples before it.
        InterruptedRun: KeyboardInterrupt; its ``result`` holds the samples.
        ConfigError, DimensionError: Bad arguments.

    """
    n = robot.n
    duration = _checks.positive("duration", duration)
    dt = _checks.positive("dt", dt)
    for label_, value in (("substeps", substeps), ("record_every", record_every)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ConfigError(label_, value, "must be an integer >= 1")
    _checks.choice("integrator", integrator, INTEGRATORS)
    if reference.n != n:
        raise ConfigError("reference", reference.n, f"must have {n} joints like the robot")
    if getattr(controller, "n", n) != n:
        raise ConfigError("controller", controller.n, f"must have {n} joints like the robot")
    limit = _torque_limit(robot, torque_limit)
    runaway = _runaway(robot, runaway_velocity)
    plant = Plant(robot, uncertainty)

    steps = int(round(duration / dt))
    if steps < 1:
        raise ConfigError("duration", duration, f"must be at least one step of dt = {dt}")
    ref0 = reference(0.0)
    q = _checks.vector("q0", ref0.q if q0 is None else q0, n).copy()
    dq = _checks.vector("dq0", np.zeros(n) if dq0 is None else dq0, n).copy()

    controller.reset()
    label = str(name or getattr(controller, "name", type(controller).__name__))
    rec = _Recorder(steps, robot, label, dt, duration, int(record_every))
    telemetry = getattr(controller, "telemetry", None)
    h = dt / substeps
    step_fn = _rk4 if integrator == "rk4" else _euler
    report_every = max(1, steps // 100)
    kind = None
    if compiled and observer is None and _in_velocity_order(robot):
        kind = _compiled_kind(controller, reference, n)
    if kind is not None:
        return _run_compiled(
            kind, robot, plant, controller, reference, steps, dt, substeps, integrator,
            q, dq, limit, runaway, rec, progress, report_every,
        )  # fmt: skip
    k = 0
    t = 0.0
    try:
        for k in range(steps):
            t = k * dt
            ref = ref0 if k == 0 else reference(t)
            tau_cmd = np.asarray(controller.step(q, dq, ref.q, ref.dq, ref.ddq, dt), dtype=float)
            if tau_cmd.shape != (n,) or not np.all(np.isfinite(tau_cmd)):
                raise _diverged(
                    robot, t, tau_cmd, "controller returned a non-finite torque", rec, k
                )
            tau = tau_cmd
            if limit is not None:
                tau = np.clip(tau_cmd, -limit, limit)
                if np.any(tau != tau_cmd):
                    rec.saturated += 1
            rec.store(
                k,
                t,
                q,
                dq,
                ref.q,
                ref.dq,
                tau,
                tau_cmd,
                telemetry() if telemetry and k % rec.every == 0 else None,
            )
            if observer is not None:
                observer(t, q, ref.q)
            for i in range(substeps):
                ts = t + i * h
                plant.set_time(ts)
                q, dq = step_fn(plant, ts, q, dq, tau, h)
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
                bad = np.flatnonzero(~(np.isfinite(q) & np.isfinite(dq)))
                raise _diverged(robot, t + dt, bad, "state is not finite", rec, k + 1)
            if np.any(np.abs(dq) > runaway):
                bad = np.flatnonzero(np.abs(dq) > runaway)
                raise _diverged(
                    robot, t + dt, bad, f"|dq| exceeds {runaway[bad[0]]:g} rad/s", rec, k + 1
                )
            if progress is not None and (k + 1) % report_every == 0:
                progress((k + 1) / steps)
    except KeyboardInterrupt:
        result = rec.result(k)
        result.stopped_at = t
        result.message = f"interrupted at t = {t:.3f} s"
        raise InterruptedRun(t, result) from None
    return rec.result(steps)


def _compiled_kind(controller: StepController, reference: Reference, n: int) -> str | None:
    """``"afismc"`` or ``"ctc"`` if the run can be the compiled loop, else None."""
    from .controllers import AdaptiveFuzzyISMC, ComputedTorque
    from .reference import Sinusoid

    if type(reference) is not Sinusoid:
        return None
    robots = [getattr(controller, "robot", None)]
    if not all(_in_velocity_order(r) for r in robots if isinstance(r, Robot)):
        return None
    cls = type(controller)
    if isinstance(controller, AdaptiveFuzzyISMC) and False:  # kernels changed (0.2)
        methods = ("step", "compute", "compute_reference", "telemetry", "reset")
        if controller.fast and all(
            getattr(cls, m) is getattr(AdaptiveFuzzyISMC, m) for m in methods
        ):
            return "afismc"
    if isinstance(controller, ComputedTorque) and controller.robot.n == n:
        if all(getattr(cls, m) is getattr(ComputedTorque, m) for m in ("step", "compute", "reset")):
            return "ctc"
    return None


def _setup_compiled(
    kind: str,
    robot: Robot,
    plant: Plant,
    controller: Any,
    reference: Any,
    steps: int,
    dt: float,
    substeps: int,
    integrator: str,
    q: np.ndarray,
    dq: np.ndarray,
    limit: np.ndarray | None,
    runaway: np.ndarray,
    rec: _Recorder,
) -> tuple[Any, ...]:
    """Arrays of the compiled loop: (common arguments, the rest, τ_cmd, info)."""
    from . import _fastsim, _rbd

    n = robot.n
    km = plant.robot.kernel_model()
    pm = _fastsim.model_tuple(km)
    nominal = km["inertia"]
    inertia = nominal.copy()
    ws = _rbd.workspace(n)
    unc = plant.uncertainty
    fr, dist = unc.friction, unc.disturbance
    zeros = np.zeros(n)
    unc_arrays = (
        np.broadcast_to(fr.viscous, (n,)).astype(float) if fr else zeros,
        np.broadcast_to(fr.coulomb, (n,)).astype(float) if fr else zeros,
        np.broadcast_to(dist.amplitude, (n,)).astype(float) if dist else zeros,
        np.broadcast_to(dist.omega, (n,)).astype(float) if dist else zeros,
        np.broadcast_to(dist.phase, (n,)).astype(float) if dist else zeros,
        np.array([fr is not None, dist is not None]),
    )
    payloads = plant._payloads
    lengths = [p.times.shape[0] for _, _, p in payloads]
    pay = (
        np.array([j for j, _, _ in payloads], dtype=np.int64),
        np.concatenate(([0], np.cumsum(lengths))).astype(np.int64),
        np.concatenate([p.times for _, _, p in payloads] or [np.zeros(0)]).astype(float),
        np.concatenate([p.masses for _, _, p in payloads] or [np.zeros(0)]).astype(float),
        np.array([p.point for _, _, p in payloads], dtype=float).reshape(-1, 3),
        np.full(2 * len(payloads), np.nan),  # applied masses, then the new ones
        nominal,
    )
    sc = np.zeros((18, n))
    ref = np.array(
        [
            reference.amplitude,
            reference.omega,
            reference.phase,
            reference.offset,
            np.full(n, reference.ramp),
        ],
        dtype=float,
    )
    info = np.array([0, limit is not None, rec.every], dtype=np.int64)
    lim = np.zeros(n) if limit is None else np.asarray(limit, dtype=float)
    rec_arrays = (rec.t, rec.q, rec.dq, rec.q_des, rec.dq_des, rec.tau, rec.tau_cmd)
    ie = controller._ie
    ctrl: tuple[Any, ...]
    common = (dt, dt / substeps, substeps, integrator == "euler", q, dq, ie, ref, lim, runaway)
    if kind == "afismc":
        tel_names = ("s", "rho", "theta_f_norm", "theta_m_norm")
        for key, width in zip(tel_names, (n, n, n, n * n)):
            rec.telemetry[key] = np.full((rec.steps, width), np.nan)
        tel = tuple(rec.telemetry[key] for key in tel_names)
        ctrl = (
            controller._gains, controller.rho, controller._scalars, controller._m_law,
            controller._x, controller._s, controller._a, np.zeros(n),
        )  # fmt: skip
        tau_cmd = ctrl[-1]
    else:
        ckm = controller.robot.kernel_model()
        cm = (*_fastsim.model_tuple(ckm)[:5], ckm["inertia"], *_fastsim.model_tuple(ckm)[5:])
        tau_cmd = np.zeros(n)
        ctrl = (
            np.asarray(controller.kp, dtype=float), np.asarray(controller.kv, dtype=float),
            cm, _rbd.workspace(n), tau_cmd,
        )  # fmt: skip
    rest: tuple[Any, ...]
    if kind == "afismc":
        rest = (pm, inertia, ws, unc_arrays, pay, sc, ctrl, rec_arrays, tel, info)
    else:
        rest = (pm, inertia, ws, unc_arrays, pay, sc, ctrl, rec_arrays, info)
    return common, rest, tau_cmd, info


def _in_velocity_order(robot: Robot) -> bool:
    """Whether joint k of ``robot`` is Pinocchio's joint k + 1 (what the kernels assume)."""
    return all(robot.model.joints[j.index].idx_v == j.index - 1 for j in robot.joints)


def _run_compiled(
    kind: str,
    robot: Robot,
    plant: Plant,
    controller: Any,
    reference: Any,
    steps: int,
    dt: float,
    substeps: int,
    integrator: str,
    q: np.ndarray,
    dq: np.ndarray,
    limit: np.ndarray | None,
    runaway: np.ndarray,
    rec: _Recorder,
    progress: Progress | None,
    report_every: int,
) -> SimResult:
    """The loop of :func:`simulate` in ``genfuzz._fastsim`` (same samples)."""
    k = 0
    info = np.zeros(3, dtype=np.int64)  # saturated steps, limit on, record every (setup)
    try:  # Ctrl-C while loading the kernels is an interruption at t = 0 too
        from . import _fastsim

        status = _fastsim.DONE
        run = _setup_compiled(kind, robot, plant, controller, reference, steps, dt, substeps,
                              integrator, q, dq, limit, runaway, rec)  # fmt: skip
        common, rest, tau_cmd, info = run
        while k < steps:
            end = min(steps, (k // report_every + 1) * report_every)
            if kind == "afismc":
                status, k = _fastsim.run_afismc(  # type: ignore[call-arg]
                    k, end, *common, *rest[:-3],
                    controller.f_hat.kernel_state(), controller.m_hat.kernel_state(), *rest[-3:],
                )  # fmt: skip
            else:
                status, k = _fastsim.run_ctc(k, end, *common, *rest)
            if status == _fastsim.NEED_F:
                controller.f_hat.prepare(np.concatenate((q, dq)))
                continue
            if status == _fastsim.NEED_M:
                controller.m_hat.prepare(q.copy())
                continue
            if status != _fastsim.DONE:
                break
            if progress is not None and k % report_every == 0:
                progress(k / steps)
    except KeyboardInterrupt:
        rec.saturated = int(info[0])
        result = rec.result(k)
        result.stopped_at = k * dt
        result.message = f"interrupted at t = {k * dt:.3f} s"
        raise InterruptedRun(k * dt, result) from None
    finally:
        if kind == "afismc":
            controller.s = controller._s.copy()
            controller.last_a = controller._a.copy()
    rec.saturated = int(info[0])
    t = k * dt
    if status == _fastsim.BAD_TAU:
        raise _diverged(robot, t, tau_cmd, "controller returned a non-finite torque", rec, k)
    if status == _fastsim.BAD_STATE:
        bad = np.flatnonzero(~(np.isfinite(q) & np.isfinite(dq)))
        raise _diverged(robot, t + dt, bad, "state is not finite", rec, k + 1)
    if status == _fastsim.RUNAWAY:
        bad = np.flatnonzero(np.abs(dq) > runaway)
        raise _diverged(robot, t + dt, bad, f"|dq| exceeds {runaway[bad[0]]:g} rad/s", rec, k + 1)
    return rec.result(steps)


def simulate_scenario(
    robot: Robot,
    controller: StepController,
    scenario: Scenario,
    *,
    progress: Progress | None = None,
    observer: Observer | None = None,
    name: str | None = None,
) -> SimResult:
    """:func:`simulate` with everything but the robot and controller from ``scenario``.

    The scenario's gravity, when it sets one, applies to the plant (a copy of
    ``robot``); set it on ``robot`` too if a model-based controller uses it.
    """
    if scenario.gravity is not None and robot.gravity_magnitude != scenario.gravity:
        robot = robot.copy()
        robot.set_gravity(scenario.gravity)
    return simulate(
        robot,
        controller,
        scenario.reference,
        scenario.duration,
        dt=scenario.dt,
        q0=scenario.q0,
        dq0=scenario.dq0,
        uncertainty=scenario.uncertainty,
        torque_limit=scenario.torque_limit,
        progress=progress,
        observer=observer,
        name=name,
    )


def _rk4(
    plant: Plant, t: float, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    a1 = plant.acceleration(t, q, dq, tau)
    q2, v2 = q + 0.5 * h * dq, dq + 0.5 * h * a1
    a2 = plant.acceleration(t + 0.5 * h, q2, v2, tau)
    q3, v3 = q + 0.5 * h * v2, dq + 0.5 * h * a2
    a3 = plant.acceleration(t + 0.5 * h, q3, v3, tau)
    q4, v4 = q + h * v3, dq + h * a3
    a4 = plant.acceleration(t + h, q4, v4, tau)
    q_next = q + (h / 6.0) * (dq + 2.0 * v2 + 2.0 * v3 + v4)
    dq_next = dq + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_next, dq_next


def _euler(
    plant: Plant, t: float, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    dq_next = dq + h * plant.acceleration(t, q, dq, tau)
    return q + h * dq_next, dq_next


def _torque_limit(robot: Robot, torque_limit: Any) -> np.ndarray | None:
    if torque_limit is None:
        return None
    if isinstance(torque_limit, str):
        _checks.choice("torque_limit", torque_limit, ("urdf",))
        limit = robot.effort_limit
        return None if np.all(np.isinf(limit)) else limit
    return _checks.positive_vector("torque_limit", torque_limit, robot.n)


def _runaway(robot: Robot, runaway_velocity: float | None) -> np.ndarray:
    if runaway_velocity is not None:
        return np.full(robot.n, _checks.positive("runaway_velocity", runaway_velocity))
    v = robot.velocity_limit
    return np.where(np.isfinite(v), np.maximum(10.0 * v, 100.0), 1000.0)


def _joint_index(robot: Robot, joint: int | str) -> int:
    if isinstance(joint, str):
        if joint not in robot.joint_names:
            raise ConfigError(
                "payload joint", joint, f"is not a joint; joints: {', '.join(robot.joint_names)}"
            )
        return robot.joint_names.index(joint)
    if not 0 <= int(joint) < robot.n:
        raise ConfigError("payload joint", joint, f"must be in 0..{robot.n - 1}")
    return int(joint)


def _diverged(
    robot: Robot, t: float, bad: np.ndarray, what: str, rec: _Recorder, count: int
) -> DivergenceError:
    bad = np.asarray(bad)
    if bad.dtype.kind == "f":  # a torque vector: find the first bad joint
        flat = np.flatnonzero(~np.isfinite(bad)) if bad.shape == (robot.n,) else np.array([0])
        bad = flat if flat.size else np.array([0])
    joint = robot.joint_names[int(bad[0])]
    result = rec.result(count)
    exc = DivergenceError(t, joint, what, result)
    result.diverged = True
    result.stopped_at = t
    result.message = str(exc)
    return exc


class _Recorder:
    """Preallocated sample storage; ``result`` trims to what was stored."""

    def __init__(
        self, steps: int, robot: Robot, label: str, dt: float, duration: float, every: int = 1
    ) -> None:
        self.every = every
        steps = -(-steps // every)  # samples kept
        shape = (steps, robot.n)
        self.t = np.empty(steps)
        self.q, self.dq = np.empty(shape), np.empty(shape)
        self.q_des, self.dq_des = np.empty(shape), np.empty(shape)
        self.tau, self.tau_cmd = np.empty(shape), np.empty(shape)
        self.telemetry: dict[str, np.ndarray] = {}
        self.steps = steps
        self.joint_names = robot.joint_names
        self.label = label
        self.dt = dt
        self.duration = duration
        self.saturated = 0
        self.start = _time.perf_counter()

    def store(
        self,
        k: int,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        q_des: np.ndarray,
        dq_des: np.ndarray,
        tau: np.ndarray,
        tau_cmd: np.ndarray,
        telemetry: dict[str, np.ndarray] | None,
    ) -> None:
        if k % self.every:
            return
        k //= self.every
        self.t[k] = t
        self.q[k], self.dq[k] = q, dq
        self.q_des[k], self.dq_des[k] = q_des, dq_des
        self.tau[k], self.tau_cmd[k] = tau, tau_cmd
        if telemetry:
            for key, value in telemetry.items():
                arr = self.telemetry.get(key)
                if arr is None:
                    arr = self.telemetry[key] = np.full((self.steps, np.size(value)), np.nan)
                arr[k] = np.ravel(value)

    def result(self, steps_done: int) -> SimResult:
        count = -(-steps_done // self.every)
        return SimResult(
            controller=self.label,
            joint_names=list(self.joint_names),
            dt=self.dt * self.every,
            t=self.t[:count].copy(),
            q=self.q[:count].copy(),
            dq=self.dq[:count].copy(),
            q_des=self.q_des[:count].copy(),
            dq_des=self.dq_des[:count].copy(),
            tau=self.tau[:count].copy(),
            tau_cmd=self.tau_cmd[:count].copy(),
            telemetry={k: v[:count].copy() for k, v in self.telemetry.items()},
            duration=self.duration,
            wall_s=_time.perf_counter() - self.start,
            saturated_steps=self.saturated,
        )
