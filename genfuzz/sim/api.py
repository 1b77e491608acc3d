"""simulate() and simulate_scenario(): the arguments checked, the parts made, the loop run."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import _checks, limits
from ..controllers.controller import StepController
from ..exceptions import ConfigError
from ..plants import PinocchioPlant, Plant, check_plant, make_plant
from ..plants.pinocchio_plant import INTEGRATORS
from ..reference import Reference
from ..result import SimResult
from ..robot import Robot
from ..scenarios import Scenario
from ..sensing import Actuation, Sensing
from ..uncertainty import Uncertainty
from .closed_loop import Loop, run_loop
from .parts import (
    Observe,
    Observer,
    Part,
    PlantClock,
    Progress,
    ReportProgress,
    RunawayGuard,
    Saturation,
    Ticks,
)
from .recorder import Recorder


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
    parts: Sequence[Part] = (),
) -> SimResult:
    """Run ``controller`` on the plant of ``robot`` along ``reference``.

    Each step k (t_k = k dt, or the plant's own time if it is
    :attr:`~genfuzz.plants.Plant.clocked`): the sensor reads the plant's true
    state, the controller gets that measurement and the reference at t_k, its
    command u is saturated at the torque limit and goes through the
    actuator, the parts see the sample, and the plant advances by dt with the
    resulting τ held. The plant is closed on every exit.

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
        parts: More :class:`~genfuzz.sim.Part` objects that watch every
            sample (after ``progress`` and ``observer``, in order).

    Returns:
        The samples at the controller rate (with the measured state too when
        sensing is not ideal), and the plant's report.

    Raises:
        DivergenceError: Non-finite or runaway state, or a non-finite
            torque; its ``result`` holds the samples before it.
        ControllerError: The controller returned something that is not a
            real vector of shape (n,); its ``result`` holds the samples before.
        PlantStop: The plant stopped the run; its ``result`` holds the samples.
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
    saturation = Saturation.of(robot, torque_limit)
    guard = RunawayGuard.of(robot, runaway_velocity)
    if plant is None:
        plant = PinocchioPlant(robot, uncertainty, integrator, int(substeps))
    else:
        _check_plant(plant, n, uncertainty is not None or integrator != "rk4" or substeps != 1)
    limits.check_run(duration / dt, n, f"duration {duration:g} s / dt {dt:g} s")  # before any alloc
    steps = int(round(duration / dt))
    if steps < 1:
        raise ConfigError("duration", duration, f"must be at least one step of dt = {dt}")
    watchers: list[Part] = []
    if observer is not None:
        watchers.append(Observe(observer))
    if progress is not None:
        watchers.append(ReportProgress(progress))
    watchers += parts
    for part in watchers:
        if not isinstance(part, Part):
            raise ConfigError("parts", part, "must be genfuzz.sim.Part objects")
    ref0 = reference(0.0)
    q = _checks.vector("q0", ref0.q if q0 is None else q0, n).copy()
    dq = _checks.vector("dq0", np.zeros(n) if dq0 is None else dq0, n).copy()
    sensor = None if sensing is None or sensing.ideal else sensing.sensor(robot, dt)
    actuator = None if actuation is None or actuation.ideal else actuation.actuator(n, dt)
    clocked = bool(getattr(plant, "clocked", False))
    label = str(name or getattr(controller, "name", type(controller).__name__))
    capacity = math.ceil(duration / dt - 1e-9) + 1 if clocked else steps
    rec = Recorder(
        capacity,
        robot.joint_names,
        label,
        dt,
        duration,
        int(record_every),
        measured=sensor is not None,
        clocked=clocked,
    )
    loop = Loop(
        plant=plant,
        controller=controller,
        clock=PlantClock(plant, reference, duration) if clocked else Ticks(reference, steps, dt),
        dt=dt,
        sensor=sensor,
        actuator=actuator,
        saturation=saturation,
        guard=guard,
        recorder=rec,
        parts=tuple(watchers),
    )
    try:  # from the plant's reset on, it is closed on every exit
        plant.reset(q, dq)
        _check_state_arrays(plant, n)
        if sensor is not None:
            sensor.reset(q, dq)
        controller.reset()
    except BaseException:
        plant.close()
        raise
    return run_loop(loop)


def _check_plant(plant: Any, n: int, configures_default: bool) -> None:
    """Refuse what is no Plant, a Plant of another joint count, or options of the default one."""
    if not isinstance(plant, Plant):
        raise ConfigError("plant", plant, "must be a genfuzz.plants.Plant")
    if configures_default:
        raise ConfigError(
            "plant",
            type(plant).__name__,
            "",
            message="uncertainty, integrator and substeps configure the default plant; "
            "give them to your plant instead",
        )
    if plant.n != n:
        raise ConfigError("plant", plant.n, f"must have {n} joints like the robot")


def _check_state_arrays(plant: Plant, n: int) -> None:
    """Refuse a plant whose q or q̇ is not a float64 (n,) array (the loop's fast paths need it)."""
    f64 = np.dtype(np.float64)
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


def _describe(value: Any) -> str:
    """Type, dtype and shape of ``value``, for a message."""
    if isinstance(value, np.ndarray):
        return f"{value.dtype} array of shape {value.shape}"
    return type(value).__name__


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
    parts: Sequence[Part] = (),
) -> SimResult:
    """:func:`simulate` with everything but the robot and controller from ``scenario``.

    Args:
        robot: Nominal model.
        controller: The controller.
        scenario: Reference, duration, initial state, uncertainty, sensing,
            actuation, torque limit; its gravity, when it sets one, applies
            to the plant (a copy of ``robot``; set it on ``robot`` too if a
            model-based controller uses it).
        plant: A plant name of :func:`~genfuzz.plants.make_plant` (built with
            the scenario's uncertainty where it applies), a ready :class:`Plant` (used as it
            is), or None for ``"pinocchio"``.
        progress: As in :func:`simulate`.
        observer: As in :func:`simulate`.
        name: As in :func:`simulate`.
        record_every: As in :func:`simulate`.
        parts: As in :func:`simulate`.

    """
    robot = robot.with_gravity(scenario.gravity)
    uncertainty: Uncertainty | None = scenario.uncertainty
    if isinstance(plant, str):
        plant = make_plant(check_plant(plant), robot, scenario.uncertainty)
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
        parts=parts,
    )
