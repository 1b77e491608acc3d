"""Run a scenario with several controllers and write the run's files.

This is what ``genfuzz run`` does, as a function: for each controller, a
closed-loop simulation; then ``summary.json``, one CSV per controller and the
figures in the output folder. A controller that diverges is recorded as such
(its samples up to then are kept and written) and the others still run.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from . import limits
from ._files import inside
from ._process import die_with_parent
from .controllers import Controller
from .controllers.registry import ADAPTIVE, CONTROLLERS, parse_controllers
from .exceptions import ConfigError, DivergenceError, InterruptedRun, PlantStop, StateFileError
from .metrics import step_latency
from .plants import FrankaPlant, Plant, franka_options, make_plant
from .report import (
    adaptation_figure,
    error_comparison_figure,
    tracking_figure,
    write_result_csv,
)
from .report.cycles import cycles_figure, write_cycles_csv
from .report.figures import preload as preload_figures
from .report.folder import (
    check_output_folder,
    output_lock,
    run_file_names,
    staged_folder,
    state_file,
)
from .report.summary import Summary, build_summary
from .result import SimResult
from .robot import Robot
from .scenarios import Scenario, check_feasible
from .sim import Observer, Progress, simulate_scenario


@dataclass
class RunReport:
    """What :func:`run` produced.

    Attributes:
        out: Output folder.
        results: One result per controller, in run order.
        summary: What ``summary.json`` holds.
        files: Paths written.
        errors: Messages of controllers that diverged, or whose plant stopped the run.
        interrupted: Whether Ctrl-C or SIGTERM stopped the run (what was simulated is
            written).
        warnings: One line per controller whose step ever took longer than the
            controller period (on hardware, a missed deadline).

    """

    out: Path
    results: list[SimResult]
    summary: Summary
    files: list[Path] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    interrupted: bool = False
    warnings: list[str] = field(default_factory=list)


def run(
    robot: Robot,
    scenario: Scenario,
    controllers: Sequence[str] | Mapping[str, Controller],
    out: str | Path,
    *,
    figures: bool = True,
    progress: Callable[[str], Progress | None] | None = None,
    observer: Callable[[str], Observer | None] | None = None,
    plant: str = "pinocchio",
    warm_start: str | Path | None = None,
    plant_options: Mapping[str, Any] | None = None,
) -> RunReport:
    """Run ``scenario`` on ``robot`` with each controller and write the files.

    Args:
        robot: Nominal model (the plant is a copy with the scenario's uncertainty).
        scenario: What to track, for how long, under what uncertainty.
        controllers: Names of :data:`~genfuzz.controllers.registry.CONTROLLERS`, or
            name → controller.
        out: Folder for ``summary.json``, ``<name>.csv`` and PNG figures.
        figures: Whether to draw the figures.
        progress: Given a controller name, returns a progress callback.
        observer: Given a controller name, returns an observer of its samples
            (``simulate``'s ``observer``), e.g. a live viewer's.
        plant: The engine, one of :data:`genfuzz.plants.PLANTS` (a fresh
            plant per controller), or ``franka:HOST`` (a robot: each
            controller's kernels are warmed before it connects, and its cycle
            figures are written as ``cycles_<name>.csv`` and ``.png``).
        plant_options: Keyword arguments of the plant (:func:`make_plant`).
        warm_start: An earlier run folder: every adaptive controller starts
            from the learned state it saved there (``<name>.state.npz``).

    Returns:
        The results, the summary and the files written; each adaptive
        controller's learned state is written as ``<name>.state.npz``
        (docs/state.md).

    Raises:
        StateFileError: ``warm_start`` lacks, or holds an unusable, state of
            an adaptive controller (checked before any run).

    """
    check_run(robot, scenario)
    robot = robot.with_gravity(scenario.gravity)
    factories: dict[str, Callable[[], Controller]]
    if isinstance(controllers, Mapping):
        factories = {name: partial(_given, c) for name, c in controllers.items()}
        adaptive = [name for name, c in controllers.items() if hasattr(c, "save")]
    else:
        names = parse_controllers(controllers)
        factories = {name: partial(CONTROLLERS[name], robot, scenario) for name in names}
        adaptive = [name for name in names if name in ADAPTIVE]
    out = Path(out)
    for name in factories:  # a name given by the caller becomes file names: keep them in `out`
        inside(out, f"{name}.csv")
    robot_plant = franka_options(plant) is not None
    names_ = run_file_names(list(factories), figures, adaptive, cycles=robot_plant)
    check_output_folder(out, names=names_)
    states = None
    if warm_start is not None:
        if not adaptive:
            raise ConfigError(
                "--warm-start",
                str(warm_start),
                "",
                message=f"--warm-start {warm_start}: no controller of this run learns "
                f"(only {', '.join(ADAPTIVE)} start from a learned state)",
            )
        states = {name: state_file(warm_start, name) for name in adaptive}
        for name, path in states.items():  # every file checked before any run
            if not path.is_file():
                raise StateFileError(
                    f"{path}: no learned state of {name!r} in {warm_start} (run it there first)"
                )
            factories[name]().load(path)  # type: ignore[attr-defined]  # identity, before any run
    # The figure workers start now and import matplotlib while the arm simulates; each
    # run's files are written by them while the next controller runs.
    jobs = 2 * len(factories) + 1 if figures else 0
    with output_lock(out), _figure_workers(jobs, observer is None) as pool:
        with staged_folder(out) as staging:
            return _run_locked(
                robot, scenario, factories, out, figures, progress, observer, plant, states,
                pool, staging, plant_options,
            )  # fmt: skip


def _given(controller: Controller) -> Controller:
    return controller


def latency_warnings() -> bool:
    """Whether runs warn about steps over the period (``GENFUZZ_LATENCY_WARNING=0``: not).

    On a shared or loaded machine the operating system's scheduling alone
    makes steps miss 1 ms; the test suite turns the warning off.
    """
    return os.environ.get("GENFUZZ_LATENCY_WARNING", "1").strip() != "0"


def _run_locked(
    robot: Robot,
    scenario: Scenario,
    factories: dict[str, Callable[[], Controller]],
    out: Path,
    figures: bool,
    progress: Callable[[str], Progress | None] | None,
    observer: Callable[[str], Observer | None] | None,
    plant: str = "pinocchio",
    states: dict[str, Path] | None = None,
    workers: ProcessPoolExecutor | None = None,
    staging: Path | None = None,
    plant_options: Mapping[str, Any] | None = None,
) -> RunReport:
    """The runs and their files; ``staging``, when given, is the (entered) staged folder.

    With ``workers`` and ``staging``, each run's CSV and figures are written by
    the workers as soon as it ends, while the next controller runs.
    """
    from .controllers import state as state_files

    results: list[SimResult] = []
    errors: list[str] = []
    warnings: list[str] = []
    learned: dict[str, bytes] = {}
    interrupted = False
    early: list[Future[Any]] = []  # files of finished runs, being written by the workers
    cycles: list[tuple[str, dict[str, Any]]] = []  # a robot's cycle figures per run
    for name, factory in factories.items():
        controller = factory()  # built just before its run: one learned state at a time
        if states is not None and name in states:
            controller.load(states[name])  # type: ignore[attr-defined]
        engine: str | Plant = plant
        if franka_options(plant) is not None:  # a robot: one connection per run
            engine = make_plant(plant, robot, None, **(plant_options or {}))
        try:
            result = run_one(
                robot,
                scenario,
                controller,
                name,
                progress=progress(name) if progress else None,
                observer=observer(name) if observer else None,
                plant=engine,
            )
        except InterruptedRun as exc:  # Ctrl-C or SIGTERM: keep what was simulated, run no more
            assert exc.result is not None
            result = exc.result
            interrupted = True
        if isinstance(engine, FrankaPlant):
            figures_: dict[str, Any] = {**engine.cycles(), "report": result.plant_report}
            sent = figures_["tau_sent"][: result.tau.shape[0]]
            result.tau[: sent.shape[0]] = sent  # τ is what the robot got (effort and rate limits)
            cycles.append((name, figures_))
        stopped = not result.diverged and not interrupted and result.stopped_at is not None
        if result.diverged or stopped:  # stopped: the plant stopped the run (PlantStop)
            errors.append(f"{name}: {result.message}")
        lat = step_latency(result, scenario.dt)
        if lat is not None and lat.over_period and latency_warnings():
            warnings.append(
                f"{name}: {lat.over_period} step(s) took longer than the {scenario.dt * 1e3:g} ms "
                f"period (longest {lat.max_us / 1e3:.2f} ms): on hardware this run would have "
                "missed deadlines"
            )
        if hasattr(controller, "save"):
            learned[name] = state_files.dumps(controller)  # type: ignore[arg-type]
        results.append(result)
        # Not beside a robot's loop: no worker's reply may wake a thread of this process.
        if workers is not None and staging is not None and not isinstance(engine, FrankaPlant):
            draw = figures and bool(results[0].t.size)
            early += _write_early(workers, staging, result, draw, robot.units)
        del controller
        if interrupted or stopped:  # a stopped plant (a robot in error) runs no more
            break
    summary = build_summary(robot, scenario, results, interrupted=interrupted, plant=plant)
    report = RunReport(
        out=out,
        results=results,
        summary=summary,
        errors=errors,
        interrupted=interrupted,
        warnings=warnings,
    )
    with nullcontext(staging) if staging is not None else staged_folder(out) as staging:
        jobs: list[tuple[Callable[..., Any], tuple[Any, ...]]] = []
        if figures and results and results[0].t.size:
            units = robot.units
            for result in results if not early else ():
                jobs.append(
                    (
                        tracking_figure,
                        (result, staging / f"tracking_{result.controller}.png", units),
                    )
                )
                jobs.append(
                    (
                        adaptation_figure,
                        (result, staging / f"adaptation_{result.controller}.png", units),
                    )
                )
            jobs.append((error_comparison_figure, (results, staging / "errors.png", units)))
        if figures:
            for name, figures_ in cycles:
                jobs.append((cycles_figure, (name, figures_, staging / f"cycles_{name}.png")))
        # Figures draw in forked workers while this process writes the data files (or
        # the workers wrote each run's already); not beside a live viewer (its threads),
        # nor on one core.
        with nullcontext(workers if len(jobs) >= 2 or early else None) as pool:
            if pool is not None:
                _release_workers(pool)
            pending = [pool.submit(fn, *args) for fn, args in jobs] if pool else []
            pending += early
            for result in results if not early else ():
                write_result_csv(staging / f"{result.controller}.csv", result)
            for name, blob in learned.items():
                state_file(staging, name).write_bytes(blob)
            for name, figures_ in cycles:
                write_cycles_csv(staging / f"cycles_{name}.csv", figures_)
            summary.write(staging / "summary.json")
            for future in pending:
                future.result()
            if pool is None:
                for fn, args in jobs:
                    fn(*args)
        names = sorted(p.name for p in staging.iterdir())
    report.files = [out / name for name in names]
    return report


def check_run(robot: Robot, scenario: Scenario) -> None:
    """The gate every run passes before anything is allocated or simulated.

    Its size (:func:`check_run_size`) and whether the effort limits can track
    its reference (:func:`genfuzz.scenarios.check_feasible`).

    Raises:
        ConfigError: The run is too long for the guards.
        InfeasibleReferenceError: The reference needs more than the effort limits.

    """
    check_run_size(robot.n, scenario)
    check_feasible(robot, scenario)


def check_run_size(n: int, scenario: Scenario) -> None:
    """Refuse, before anything is allocated, a run too long for the guards.

    Checks the step count ``duration / dt`` against :data:`genfuzz.limits.STEPS`
    and the memory of the recorded samples against :data:`genfuzz.limits.RUN_MB`
    (:func:`genfuzz.limits.check_run`).

    Raises:
        ConfigError: One line with the size, the limit and its variable.

    """
    steps = math.ceil(scenario.duration / scenario.dt - 1e-9)
    limits.check_run(steps, n, f"duration {scenario.duration:g} s / dt {scenario.dt:g} s")


@contextmanager
def _figure_workers(jobs: int, allowed: bool) -> Iterator[ProcessPoolExecutor | None]:
    """Two forked processes for drawing, or None where that would not pay or be safe."""
    if not allowed or jobs < 2 or (os.cpu_count() or 1) < 2:
        yield None
        return
    try:
        context = multiprocessing.get_context("fork")
    except ValueError:  # no fork on this platform
        yield None
        return
    # Ctrl-C is the parent's to handle (it cancels the work and keeps the old
    # folder); the workers die with it however it ends.
    pool = ProcessPoolExecutor(
        max_workers=2, mp_context=context, initializer=_figure_worker, initargs=(os.getpid(),)
    )
    try:
        pool.submit(int)  # forks both workers now (fork starts them all at the first job)
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _figure_worker(parent: int) -> None:
    """A figure worker's start: dies with ``parent``, imports matplotlib before any job.

    While the arm simulates, both workers keep to one core (the last one
    allowed), so that the loop, whose step latency the run records, has a
    core of its own; :func:`_release_workers` lets them use every core after.
    """
    die_with_parent(parent)
    cpus = sorted(_allowed_cpus())
    if len(cpus) >= 2:
        os.sched_setaffinity(0, {cpus[-1]})
    preload_figures()


def _allowed_cpus() -> set[int]:
    """The CPUs this process may run on (none known where affinity is not supported)."""
    if hasattr(os, "sched_getaffinity") and hasattr(os, "sched_setaffinity"):
        return os.sched_getaffinity(0)
    return set()


def _release_workers(pool: ProcessPoolExecutor) -> None:
    """The figure workers may use every core of this process again (the runs are over)."""
    cpus = _allowed_cpus()
    if len(cpus) < 2:
        return
    for pid in list(getattr(pool, "_processes", None) or ()):
        try:
            os.sched_setaffinity(pid, cpus)
        except OSError:  # gone, or not ours to change
            pass


def _write_early(
    pool: ProcessPoolExecutor, staging: Path, result: SimResult, draw: bool, units: Any
) -> list[Future[Any]]:
    """Submit the CSV of ``result`` and, with ``draw``, its two figures to the workers."""
    name = result.controller
    futures = [pool.submit(write_result_csv, staging / f"{name}.csv", result)]
    if draw:
        tracking = staging / f"tracking_{name}.png"
        futures.append(pool.submit(tracking_figure, result, tracking, units))
        futures.append(
            pool.submit(adaptation_figure, result, staging / f"adaptation_{name}.png", units)
        )
    return futures


def with_gravity(robot: Robot, scenario: Scenario) -> Robot:
    """``robot``, or a copy with the scenario's gravity if it sets one."""
    if scenario.gravity is None:
        return robot
    robot = robot.copy()
    robot.set_gravity(scenario.gravity)
    return robot


def run_one(
    robot: Robot,
    scenario: Scenario,
    controller: Controller,
    name: str,
    *,
    progress: Progress | None = None,
    observer: Observer | None = None,
    plant: str | Plant = "pinocchio",
) -> SimResult:
    """One closed-loop run of ``scenario`` on ``plant``; a divergence or a plant's stop is kept.

    A ready ``plant`` is closed at the end (a robot's motion ends, however the
    run does); a clocked one (a robot) runs after :func:`warm_up`.

    ``robot`` should carry the scenario's gravity (:meth:`Robot.with_gravity`) when
    ``controller`` uses its model. ``wall_s`` is the run's wall-clock time
    [s]; if it diverged, ``diverged`` is set and ``message`` says where; if the
    plant stopped it (:class:`~genfuzz.exceptions.PlantStop`), ``stopped_at``
    and ``message`` say when and why.

    Raises:
        InterruptedRun: Ctrl-C; its ``result`` holds what was simulated.

    """
    start = time.perf_counter()
    if isinstance(plant, Plant) and getattr(plant, "clocked", False):
        warm_up(robot, controller, scenario)  # compiled and warmed before the robot connects
    try:
        result = simulate_scenario(
            robot,
            controller,
            scenario,
            plant=plant,
            progress=progress,
            observer=observer,
            name=name,
        )
    except (DivergenceError, PlantStop) as exc:
        if exc.result is None:  # a PlantStop before the loop ran (from the plant's reset)
            raise
        result = exc.result
    finally:
        if isinstance(plant, Plant):
            plant.close()  # the loop closed it; again, for an exit before the loop
    result.wall_s = time.perf_counter() - start
    return result


def warm_up(robot: Robot, controller: Controller, scenario: Scenario, steps: int = 20) -> None:
    """Run ``controller`` (and the loop's kernels) a few steps on a simulated plant.

    Before a robot connects: what compiles or loads at a first call does so
    here, not in the robot's first cycles. The controller is reset by the run
    that follows (a loaded state comes back with it).
    """
    from .plants import PinocchioPlant
    from .sim import simulate

    class Plain(PinocchioPlant):  # the loop's path for any plant, not its Pinocchio shortcut
        def advance(self, tau: np.ndarray, dt: float) -> None:
            super().advance(tau, dt)

    simulate(
        robot,
        controller,
        scenario.reference,
        steps * scenario.dt,
        dt=scenario.dt,
        plant=Plain(robot),
        torque_limit=scenario.torque_limit,
    )
