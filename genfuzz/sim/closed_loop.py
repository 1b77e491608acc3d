"""THE closed loop: the step's order, once, over the parts it is given.

.. code-block:: text

    clock: t_k and the reference there ─────────┐
    plant.q, q̇ ─► sensor ─► y ─► controller.step ─► u ─► saturation ─► actuator ─► τ ─► plant
          └──── recorder (t, true and measured state, u, τ, telemetry), parts.sample ◄──┘

:func:`run_loop` runs a :class:`Loop`: each part of it is an object (the
plant, the clock, the sensor, the actuator, the saturation, the guard, the
recorder, and the :class:`~genfuzz.sim.parts.Part` objects that watch the
samples). :func:`genfuzz.simulate` checks its arguments and assembles them.
"""

from __future__ import annotations

import gc
import itertools
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..controllers.controller import StepController
from ..exceptions import ControllerError, DimensionError, InterruptedRun, PlantStop
from ..plants import Plant
from ..result import SimResult
from ..sensing import Actuator, Sensor
from . import _kernels
from .parts import Part, PlantClock, RunawayGuard, Saturation, Ticks, diverged
from .recorder import Recorder, telemetry_writer


@dataclass
class Loop:
    """The parts of one closed-loop run (:func:`genfuzz.simulate` assembles them).

    Attributes:
        plant: The true arm, already reset to the initial state.
        controller: Anything with ``step(q, dq, q_des, dq_des, ddq_des, dt)``.
        clock: :class:`Ticks` (t_k = k·dt) or :class:`PlantClock` (a clocked
            plant's time), with the reference.
        dt: Controller period [s].
        sensor: What the controller sees of the true state; None: the true state.
        actuator: What the drives make of the command; None: the command.
        saturation: The torque limit.
        guard: The state check after each advance.
        recorder: The sample storage.
        parts: What watches the samples.

    """

    plant: Plant
    controller: StepController
    clock: Ticks | PlantClock
    dt: float
    sensor: Sensor | None
    actuator: Actuator | None
    saturation: Saturation
    guard: RunawayGuard
    recorder: Recorder
    parts: Sequence[Part] = ()


def run_loop(loop: Loop) -> SimResult:
    """Run ``loop`` to its end; the plant is closed, and its report kept, on every exit.

    Returns:
        The samples, with the plant's :meth:`~genfuzz.plants.Plant.report`.

    Raises:
        DivergenceError, ControllerError, InterruptedRun, PlantStop: Their
            ``result`` holds the samples before the failure.

    """
    plant, rec = loop.plant, loop.recorder
    try:
        for part in loop.parts:
            part.start(rec.capacity, loop.dt, rec.duration)
        result = _steps(loop)
    except BaseException as exc:
        plant.close()  # first: a robot plant stops the motion
        kept = getattr(exc, "result", None)
        if isinstance(kept, SimResult):
            kept.plant_report = dict(plant.report())
        for part in loop.parts:
            part.end()
        raise
    plant.close()
    result.plant_report = dict(plant.report())
    for part in loop.parts:
        part.end()
    return result


def _steps(loop: Loop) -> SimResult:
    """The steps, in order, until the clock says the run is over."""
    plant, rec, dt = loop.plant, loop.recorder, loop.dt
    n = len(rec.joint_names)
    step = loop.controller.step
    sensor, actuator = loop.sensor, loop.actuator
    at = loop.clock.at
    advance, runaway = loop.guard.advance(plant), loop.guard.runaway
    samplers = [part.sample for part in loop.parts]
    telemetry_row = telemetry_writer(loop.controller)
    telemetry = getattr(loop.controller, "telemetry", None)
    tel_rows = None
    limited, work, tau_sat = loop.saturation.limited, loop.saturation.work, loop.saturation.tau
    data, times, measured, latency = rec.data, rec.times, rec.measured, rec.latency
    capacity, every, clocked = rec.capacity, rec.every, loop.clock.clocked
    both = measured is not None and actuator is not None
    clock, f64, shape, ndarray = _time.perf_counter, np.dtype(np.float64), (n,), np.ndarray
    post, record_real = _kernels.post, _kernels.record_real  # locals: a lookup less per step
    OK, SATURATED, NOT_FINITE = _kernels.OK, _kernels.SATURATED, _kernels.NOT_FINITE
    k, t = 0, 0.0
    collecting = gc.isenabled()
    gc.disable()  # no collection pause inside a step: the loop allocates no cycles
    try:
        for k in itertools.count():
            now = at(k)  # 1. the time of this step and the reference there; None: the end
            if now is None:
                break
            t, q_des, dq_des, ddq_des = now
            if k == capacity:  # a clocked plant ticked more often than duration / dt
                capacity = rec.grow()
                data, times, measured, latency = rec.data, rec.times, rec.measured, rec.latency
                tel_rows = rec.telemetry_block
            q, dq = plant.q, plant.dq  # 2. the true state, 3. what the controller sees of it
            yq, ydq = (q, dq) if sensor is None else sensor.measure(q, dq)
            t0 = clock()  # 4. the controller's command, timed
            tau_cmd = step(yq, ydq, q_des, dq_des, ddq_des, dt)
            latency[k] = clock() - t0
            if type(tau_cmd) is not ndarray or tau_cmd.dtype is not f64 or tau_cmd.shape != shape:
                tau_cmd = _torque(tau_cmd, n, t, rec, k)
            # 5. saturation, and the sample recorded (every ``every``-th step)
            row = k if every == 1 else (k // every if k % every == 0 else -1)
            status = post(data, row, q, dq, q_des, dq_des, tau_cmd, work, limited)
            if status == NOT_FINITE:
                what = "controller returned a non-finite torque"
                raise diverged(rec.joint_names, t, tau_cmd, what, rec, k)
            if status == SATURATED:
                rec.saturated += 1
            tau = tau_sat if actuator is None else actuator.apply(tau_sat)  # 6. the drives
            if row >= 0:  # the rest of the sample: its time, measured state, applied τ, telemetry
                if clocked:  # the plant's time (else t_k = k·dt, made at the end)
                    times[row] = t
                if both:
                    assert measured is not None
                    record_real(measured, data, row, yq, ydq, tau)
                elif actuator is not None:
                    data[4, row] = tau
                elif measured is not None:
                    measured[0, row], measured[1, row] = yq, ydq
                if telemetry_row is not None:
                    if tel_rows is None:  # the layout of the first telemetry
                        assert telemetry is not None
                        tel_rows = rec.telemetry_rows(telemetry())
                    try:
                        telemetry_row(tel_rows[row])
                    except DimensionError as err:  # the samples so far are kept
                        raise _telemetry_changed(t, err, rec, k) from None
            for sample in samplers:  # 7. the parts that watch (viewer, progress, ...)
                sample(t, q, q_des)
            try:  # 8. the plant advances over dt with τ held, and its state is checked
                status = advance(tau, dt, runaway)
            except PlantStop as exc:
                raise _stopped(exc, t, rec, k + 1) from None
            if status != OK:
                later = float(plant.t) if loop.clock.clocked else t + dt
                raise loop.guard.diverged(plant, status, later, rec, k + 1)
    except KeyboardInterrupt:
        result = rec.result(k)
        result.stopped_at = t
        result.message = f"interrupted at t = {t:.3f} s"
        raise InterruptedRun(t, result) from None
    finally:
        if collecting:
            gc.enable()
    return rec.result(k)


def _stopped(exc: PlantStop, t: float, rec: Recorder, count: int) -> PlantStop:
    """``exc`` with the first ``count`` steps as its result, stopped at ``t`` [s]."""
    result = rec.result(count)
    result.stopped_at = t
    result.message = f"plant stopped at t = {t:.3f} s: {exc}"
    exc.result = result
    return exc


def _telemetry_changed(t: float, err: DimensionError, rec: Recorder, k: int) -> ControllerError:
    """The ControllerError of a telemetry that no longer fits its first layout."""
    result = rec.result(k)
    result.stopped_at = t
    exc = ControllerError(rec.label, t, f"its telemetry changed shape ({err})", result)
    result.message = str(exc)
    return exc


def _torque(value: Any, n: int, t: float, rec: Recorder, k: int) -> np.ndarray:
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
        exc = ControllerError(rec.label, t, what, result)
        result.message = str(exc)
        raise exc
    return np.ascontiguousarray(arr, dtype=float)
