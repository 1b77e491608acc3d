"""THE closed loop: plant, sensor, controller, actuator, recorder.

.. code-block:: text

    reference(t_k) ───────────┐
    plant.q, q̇ ─► sensor ─► y ─► controller.step ─► u ─► saturate ─► actuator ─► τ ─► plant
          └───────────── recorder (true and measured state, u, τ, telemetry) ◄──────┘

The plant is any :class:`~genfuzz.plants.Plant`
(:class:`~genfuzz.plants.PinocchioPlant` with the uncertainty by default);
the controller runs at its period ``dt`` and the torque is held over the
period (zero-order hold). Sensing and actuation default to ideal, and are
then skipped.
"""

from __future__ import annotations

import gc
import time as _time
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np
from numba import njit

from . import _checks, limits
from .controllers.controller import Controller, StepController, flatten_telemetry
from .exceptions import (
    ConfigError,
    ControllerError,
    DimensionError,
    DivergenceError,
    InterruptedRun,
)
from .plants import PLANTS, PinocchioPlant, Plant, make_plant
from .plants.pinocchio_plant import INTEGRATORS
from .reference import Reference
from .result import SimResult
from .robot import Robot
from .scenarios import Scenario
from .sensing import Actuation, Sensing
from .uncertainty import Uncertainty

__all__ = ["INTEGRATORS", "Observer", "Progress", "simulate", "simulate_scenario"]

#: Progress callback: fraction done in [0, 1].
Progress = Callable[[float], None]

#: Observer of every sample: t [s], q (n,) [rad] and q_des (n,) [rad] (e.g. a live viewer).
Observer = Callable[[float, np.ndarray, np.ndarray], None]

# Status codes of the loop's compiled checks (PinocchioPlant's state check returns the same).
_OK, _SATURATED, _NOT_FINITE, _RUNAWAY = 0, 1, 2, 3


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
    plant: Plant | None = None,
    sensing: Sensing | None = None,
    actuation: Actuation | None = None,
) -> SimResult:
    """Run ``controller`` on the plant of ``robot`` along ``reference``.

    Each step k (t_k = k dt): the sensor reads the plant's true state, the
    controller gets that measurement and the reference at t_k, its command u
    is saturated at the torque limit and goes through the actuator, and the
    plant advances by dt with the resulting τ held.

    Args:
        robot: Nominal model: joint names, limits, and the default plant.
        controller: Anything with ``step(q, dq, q_des, dq_des, ddq_des, dt)``
            and ``reset()``; it is reset first.
        reference: Desired trajectory, with ``reference.n == robot.n``.
        duration: Simulated time [s], > 0.
        dt: Controller period [s], > 0 (1 kHz by default).
        substeps: Integration steps of the default plant per period.
        q0: Initial positions [rad], shape (n,); the reference's q_d(0) if None.
        dq0: Initial velocities [rad/s], shape (n,); zero if None.
        uncertainty: What the default plant has beyond the nominal model.
        torque_limit: Saturation [N·m]: None for none, ``"urdf"`` for the
            URDF effort limits, or a scalar / shape (n,) array.
        integrator: The default plant's, ``"rk4"`` (default) or ``"euler"``.
        runaway_velocity: |q̇| [rad/s] beyond which the run counts as
            diverged; 10× the velocity limit (at least 100) where the URDF
            gives one, else 1000.
        progress: Called with the fraction done, about 100 times.
        observer: Called with (t, q, q_des) at every sample (true q).
        name: Name of the run in the result; the controller's ``name``.
        record_every: Keep every k-th sample only (long runs); the result's
            ``dt`` is then the sample period k·dt.
        plant: The true arm; a :class:`~genfuzz.plants.PinocchioPlant` of
            ``robot`` with ``uncertainty``, ``integrator`` and ``substeps``
            if None (give those to your own plant instead).
        sensing: What the controller sees; ideal (the true state) if None.
        actuation: What the drives do with the command; ideal if None.

    Returns:
        The samples at the controller rate (with the measured state too when
        sensing is not ideal).

    Raises:
        DivergenceError: Non-finite or runaway state, or a non-finite
            torque; its ``result`` holds the samples before it.
        ControllerError: The controller returned something that is not a
            real vector of shape (n,); its ``result`` holds the samples before.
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
    if plant is None:
        plant = PinocchioPlant(robot, uncertainty, integrator, int(substeps))
    else:
        if not isinstance(plant, Plant):
            raise ConfigError("plant", plant, "must be a genfuzz.plants.Plant")
        if uncertainty is not None or integrator != "rk4" or substeps != 1:
            raise ConfigError(
                "plant",
                type(plant).__name__,
                "",
                message="uncertainty, integrator and substeps configure the default plant; "
                "give them to your plant instead",
            )
        if plant.n != n:
            raise ConfigError("plant", plant.n, f"must have {n} joints like the robot")
    limits.check_run(
        duration / dt, n, f"duration {duration:g} s / dt {dt:g} s"
    )  # before allocating
    steps = int(round(duration / dt))
    if steps < 1:
        raise ConfigError("duration", duration, f"must be at least one step of dt = {dt}")
    ref0 = reference(0.0)
    q = _checks.vector("q0", ref0.q if q0 is None else q0, n).copy()
    dq = _checks.vector("dq0", np.zeros(n) if dq0 is None else dq0, n).copy()
    sensor = None if sensing is None or sensing.ideal else sensing.sensor(robot, dt)
    actuator = None if actuation is None or actuation.ideal else actuation.actuator(n, dt)

    f64 = np.dtype(np.float64)
    plant.reset(q, dq)
    for attr in ("q", "dq"):
        value = getattr(plant, attr)
        if not (isinstance(value, np.ndarray) and value.dtype == f64 and value.shape == (n,)):
            raise ConfigError(
                f"plant.{attr}",
                value,
                "",
                message=f"{type(plant).__name__}.{attr} must be a float64 array of shape ({n},), "
                f"got {_describe(value)}",
            )
    if sensor is not None:
        sensor.reset(q, dq)
    controller.reset()
    label = str(name or getattr(controller, "name", type(controller).__name__))
    rec = _Recorder(steps, robot, label, dt, duration, int(record_every), sensor is not None)
    # The controller's telemetry, one flat row per recorded step (None: it has none).
    telemetry = getattr(controller, "telemetry", None)
    telemetry_row = getattr(controller, "telemetry_row", None)
    if getattr(type(controller), "telemetry", None) is Controller.telemetry or not callable(
        telemetry
    ):
        telemetry_row = None  # the base's: always empty
    elif telemetry_row is None:  # a step controller of the protocol: no row method of its own
        telemetry_row = partial(_flat_telemetry, telemetry)
    tel_rows: np.ndarray | None = None
    measured = rec.measured
    step = controller.step
    every = rec.every
    report_every = max(1, steps // 100)
    has_limit = limit is not None
    work = np.zeros((2, n))  # torque limit [N·m], saturated command [N·m]
    if has_limit:
        work[0] = limit
    tau_sat = work[1]
    shape = (n,)
    latency = rec.latency
    checked_advance = None
    if isinstance(plant, PinocchioPlant) and type(plant).advance is PinocchioPlant.advance:
        checked_advance = plant._advance
    clock = _time.perf_counter
    ndarray, data = np.ndarray, rec.data
    both = measured is not None and actuator is not None
    k = k0 = size = 0
    t = 0.0
    ref_q = ref_dq = ref_ddq = np.empty((0, n))
    collecting = gc.isenabled()
    gc.disable()  # no collection pause inside a step: the loop allocates no cycles
    try:
        for k in range(steps):
            t = k * dt
            j = k - k0
            if j == size:  # the next block of the reference, evaluated at once
                k0, j = k, 0
                ref_q, ref_dq, ref_ddq = _reference_block(reference, k, min(steps, k + _BLOCK), dt)
                size = ref_q.shape[0]
            q_des, dq_des, ddq_des = ref_q[j], ref_dq[j], ref_ddq[j]
            q, dq = plant.q, plant.dq
            if sensor is None:
                yq, ydq = q, dq
            else:
                yq, ydq = sensor.measure(q, dq)
            t0 = clock()
            tau_cmd = step(yq, ydq, q_des, dq_des, ddq_des, dt)
            latency[k] = clock() - t0
            if type(tau_cmd) is not ndarray or tau_cmd.dtype is not f64 or tau_cmd.shape != shape:
                tau_cmd = _torque(tau_cmd, n, label, t, rec, k)
            row = k if every == 1 else (k // every if k % every == 0 else -1)
            status = _post(data, row, q, dq, q_des, dq_des, tau_cmd, work, has_limit)
            if status == _NOT_FINITE:
                raise _diverged(
                    robot, t, tau_cmd, "controller returned a non-finite torque", rec, k
                )
            if status == _SATURATED:
                rec.saturated += 1
            tau = tau_sat
            if actuator is not None:
                tau = actuator.apply(tau_sat)
            if row >= 0:
                if both:  # the measured state and the applied torque in one pass
                    assert measured is not None
                    _record_real(measured, data, row, yq, ydq, tau)
                elif actuator is not None:
                    rec.tau[row] = tau
                elif measured is not None:
                    measured[0, row], measured[1, row] = yq, ydq
                if telemetry_row is not None:
                    if tel_rows is None:  # the layout of the first telemetry
                        assert telemetry is not None
                        tel_rows = rec.telemetry_rows(telemetry())
                    try:
                        telemetry_row(tel_rows[row])
                    except DimensionError as err:  # the samples so far are kept
                        raise _telemetry_changed(label, t, err, rec, k) from None
            if observer is not None:
                observer(t, q, q_des)
            if checked_advance is None:
                plant.advance(tau, dt)
                status = _check_state(plant.q, plant.dq, runaway)
            else:  # the plant's last stage checks the state it writes: one call less
                status = checked_advance(tau, dt, runaway)
            if status != _OK:
                q, dq = plant.q, plant.dq
                if status == _NOT_FINITE:
                    bad = np.flatnonzero(~(np.isfinite(q) & np.isfinite(dq)))
                    raise _diverged(robot, t + dt, bad, "state is not finite", rec, k + 1)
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
    finally:
        if collecting:
            gc.enable()
    return rec.result(steps)


def simulate_scenario(
    robot: Robot,
    controller: StepController,
    scenario: Scenario,
    *,
    plant: str | Plant | None = None,
    progress: Progress | None = None,
    observer: Observer | None = None,
    name: str | None = None,
    record_every: int = 1,
) -> SimResult:
    """:func:`simulate` with everything but the robot and controller from ``scenario``.

    Args:
        robot: Nominal model.
        controller: The controller.
        scenario: Reference, duration, initial state, uncertainty, sensing,
            actuation, torque limit; its gravity, when it sets one, applies
            to the plant (a copy of ``robot``; set it on ``robot`` too if a
            model-based controller uses it).
        plant: An engine name of :data:`~genfuzz.plants.PLANTS` (built with
            the scenario's uncertainty), a ready :class:`Plant` (used as it
            is), or None for ``"pinocchio"``.
        progress: As in :func:`simulate`.
        observer: As in :func:`simulate`.
        name: As in :func:`simulate`.
        record_every: As in :func:`simulate`.

    """
    robot = robot.with_gravity(scenario.gravity)
    uncertainty: Uncertainty | None = scenario.uncertainty
    if isinstance(plant, str):
        _checks.choice("plant", plant, PLANTS)
        plant = make_plant(plant, robot, scenario.uncertainty)
    if plant is not None:
        uncertainty = None
    return simulate(
        robot,
        controller,
        scenario.reference,
        scenario.duration,
        dt=scenario.dt,
        q0=scenario.q0,
        dq0=scenario.dq0,
        uncertainty=uncertainty,
        torque_limit=scenario.torque_limit,
        progress=progress,
        observer=observer,
        name=name,
        record_every=record_every,
        plant=plant,
        sensing=scenario.sensing,
        actuation=scenario.actuation,
    )


# --------------------------------------------------------------- reference
#: Steps of the reference evaluated at once (:meth:`Reference.sample`).
_BLOCK = 1024


def _reference_block(
    reference: Reference, k0: int, k1: int, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_d, q̇_d, q̈_d at t_k = k dt for k0 <= k < k1, each a float (k1 − k0, n) array."""
    sample = reference.sample(np.arange(k0, k1) * dt)
    return tuple(np.ascontiguousarray(a, dtype=float) for a in sample)  # type: ignore[return-value]


def _telemetry_changed(
    label: str, t: float, err: DimensionError, rec: _Recorder, k: int
) -> ControllerError:
    """The ControllerError of a telemetry that no longer fits its first layout."""
    result = rec.result(k)
    result.stopped_at = t
    exc = ControllerError(label, t, f"its telemetry changed shape ({err})", result)
    result.message = str(exc)
    return exc


# ------------------------------------------------------------------ checks
def _torque(value: Any, n: int, label: str, t: float, rec: _Recorder, k: int) -> np.ndarray:
    """The controller's output as a float (n,) array, or a ControllerError saying what it is."""
    what = None
    if value is None or isinstance(value, (str, bytes)):
        what = f"returned {type(value).__name__}, not a torque vector of shape ({n},)"
    else:
        arr = np.asarray(value)
        if arr.dtype.kind == "c":
            what = f"returned complex torques {arr.dtype}, not real numbers"
        elif arr.dtype.kind not in "iuf":
            what = f"returned values of type {arr.dtype}, not real numbers"
        elif arr.shape != (n,):
            what = f"returned a torque of shape {arr.shape}, expected ({n},)"
    if what is not None:
        result = rec.result(k)
        result.stopped_at = t
        exc = ControllerError(label, t, what, result)
        result.message = str(exc)
        raise exc
    return np.ascontiguousarray(arr, dtype=float)


def _describe(value: Any) -> str:
    """Type, dtype and shape of ``value``, for a message."""
    if isinstance(value, np.ndarray):
        return f"{value.dtype} array of shape {value.shape}"
    return type(value).__name__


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


# ----------------------------------------------------- compiled loop helpers
@njit(cache=True)
def _post(
    data: np.ndarray,
    row: int,
    q: np.ndarray,
    dq: np.ndarray,
    q_des: np.ndarray,
    dq_des: np.ndarray,
    tau_cmd: np.ndarray,
    work: np.ndarray,
    has_limit: bool,
) -> int:  # pragma: no cover - compiled
    """Saturate τ_cmd into work[1] (limit work[0]) and record sample ``row`` (if >= 0).

    ``data`` is the recorder's (6, T, n) array: q, q̇, q_d, q̇_d, τ, τ_cmd.
    Returns _OK, _SATURATED or _NOT_FINITE (then nothing is recorded).
    """
    status = _OK
    n = tau_cmd.shape[0]
    for i in range(n):
        u = tau_cmd[i]
        if not np.isfinite(u):
            return _NOT_FINITE
        if has_limit:
            if u > work[0, i]:
                u = work[0, i]
                status = _SATURATED
            elif u < -work[0, i]:
                u = -work[0, i]
                status = _SATURATED
        work[1, i] = u
    if row >= 0:
        for i in range(n):
            data[0, row, i] = q[i]
            data[1, row, i] = dq[i]
            data[2, row, i] = q_des[i]
            data[3, row, i] = dq_des[i]
            data[4, row, i] = work[1, i]
            data[5, row, i] = tau_cmd[i]
    return status


@njit(cache=True)
def _record_real(
    measured: np.ndarray,
    data: np.ndarray,
    row: int,
    q_meas: np.ndarray,
    dq_meas: np.ndarray,
    tau: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Sample ``row`` of the measured state (``measured`` (2, T, n)) and the applied τ (data[4])."""
    for i in range(tau.shape[0]):
        measured[0, row, i] = q_meas[i]
        measured[1, row, i] = dq_meas[i]
        data[4, row, i] = tau[i]


@njit(cache=True)
def _check_state(q: np.ndarray, dq: np.ndarray, runaway: np.ndarray) -> int:  # pragma: no cover
    """_NOT_FINITE, _RUNAWAY (|q̇| > runaway) or _OK."""
    status = _OK
    for i in range(q.shape[0]):
        if not (np.isfinite(q[i]) and np.isfinite(dq[i])):
            return _NOT_FINITE
        if abs(dq[i]) > runaway[i]:
            status = _RUNAWAY
    return status


def _flat_telemetry(telemetry: Callable[[], dict[str, np.ndarray]], out: np.ndarray) -> None:
    """``telemetry()`` into the row ``out`` (a controller with no ``telemetry_row``)."""
    flatten_telemetry(telemetry(), out)


def _committed(shape: tuple[int, ...], dtype: Any = np.float64) -> np.ndarray:
    """Zeros of ``shape``, every page written (resident now, not at its first sample)."""
    arr = np.empty(shape, dtype=dtype)
    arr.fill(0)
    return arr


class _Recorder:
    """Preallocated sample storage; ``result`` trims to what was stored."""

    def __init__(
        self,
        steps: int,
        robot: Robot,
        label: str,
        dt: float,
        duration: float,
        every: int = 1,
        measured: bool = False,
    ) -> None:
        self.every = every
        steps = -(-steps // every)  # samples kept
        shape = (steps, robot.n)
        # Buffers are written through at allocation (np.zeros leaves the pages to the first
        # write): the run's memory is committed up front, and resident memory stays flat.
        self.data = _committed((6, *shape))
        self.q, self.dq, self.q_des, self.dq_des, self.tau, self.tau_cmd = self.data
        self.measured = _committed((2, *shape)) if measured else None  # q, q̇ the controller got
        self._telemetry_layout: list[tuple[str, int]] = []
        self._telemetry_block = np.empty((0, 0))
        self.steps = steps
        self.joint_names = robot.joint_names
        self.label = label
        self.dt = dt
        self.duration = duration
        self.saturated = 0
        self.latency = _committed((steps * every,), np.float32)  # [s] per controller step
        self.start = _time.perf_counter()

    def telemetry_rows(self, first: dict[str, np.ndarray]) -> np.ndarray:
        """The (steps, Σ sizes) block of flat telemetry rows, laid out as ``first``."""
        self._telemetry_layout = [(key, int(np.size(value))) for key, value in first.items()]
        total = sum(size for _, size in self._telemetry_layout)
        self._telemetry_block = np.full((self.steps, total), np.nan)
        return self._telemetry_block

    def _telemetry(self, count: int) -> dict[str, np.ndarray]:
        """Name → (count, size) of the recorded rows."""
        out, o = {}, 0
        for key, size in self._telemetry_layout:
            out[key] = self._telemetry_block[:count, o : o + size].copy()
            o += size
        return out

    def result(self, steps_done: int) -> SimResult:
        count = -(-steps_done // self.every)
        return SimResult(
            controller=self.label,
            joint_names=list(self.joint_names),
            dt=self.dt * self.every,
            t=(np.arange(count) * self.every) * self.dt,
            q=self.q[:count].copy(),
            dq=self.dq[:count].copy(),
            q_des=self.q_des[:count].copy(),
            dq_des=self.dq_des[:count].copy(),
            tau=self.tau[:count].copy(),
            tau_cmd=self.tau_cmd[:count].copy(),
            telemetry=self._telemetry(count),
            duration=self.duration,
            wall_s=_time.perf_counter() - self.start,
            saturated_steps=self.saturated,
            q_meas=None if self.measured is None else self.measured[0, :count].copy(),
            dq_meas=None if self.measured is None else self.measured[1, :count].copy(),
            step_latency=self.latency[:steps_done].copy(),
        )
