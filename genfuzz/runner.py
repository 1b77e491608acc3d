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

from . import __version__, _checks, limits
from ._process import die_with_parent
from .controllers import (
    AdaptiveFuzzyISMC,
    ComputedTorque,
    Controller,
    PDGravity,
    SlidingMode,
    SlotineLi,
)
from .exceptions import ConfigError, DivergenceError, InterruptedRun, StateFileError
from .metrics import compute_metrics, step_latency
from .paper import PAPER_KP, PAPER_KV, paper_computed_torque, paper_controller
from .report import (
    adaptation_figure,
    error_comparison_figure,
    tracking_figure,
    write_csv,
)
from .report.figures import preload as preload_figures
from .report.folder import check_output_folder, output_lock, safe_folder_name, staged_folder
from .report.summary import RobotSummary, Summary
from .result import SimResult
from .robot import Robot
from .scenario import Scenario
from .scenarios import is_paper_arm, is_paper_scenario
from .sim import Observer, Progress, simulate_scenario

#: Builds a controller for a robot and scenario; keyword arguments override
#: its gains (unknown ones raise :class:`ConfigError`).
ControllerFactory = Callable[..., Controller]


def _afismc(robot: Robot, scenario: Scenario, **gains: Any) -> Controller:
    if is_paper_scenario(robot, scenario):
        return paper_controller(**gains)
    return AdaptiveFuzzyISMC.for_robot(robot, scenario.reference, scenario.duration, **gains)


def _afismc_prior(robot: Robot, scenario: Scenario, **gains: Any) -> Controller:
    return AdaptiveFuzzyISMC.for_robot(
        robot, scenario.reference, scenario.duration, prior=True, **gains
    )


def _ctc(robot: Robot, scenario: Scenario, **gains: Any) -> Controller:
    if not gains:
        return paper_computed_torque(robot)
    _checks.known_gains(gains, ("kp", "kv"))
    return ComputedTorque(robot, gains.get("kp", PAPER_KP), gains.get("kv", PAPER_KV))


def _pdg(robot: Robot, scenario: Scenario, **gains: Any) -> Controller:
    return PDGravity.for_robot(robot, **gains)


def _smc(robot: Robot, scenario: Scenario, **gains: Any) -> Controller:
    return SlidingMode.for_robot(robot, **gains)


def _slotine_li(robot: Robot, scenario: Scenario, **gains: Any) -> Controller:
    return SlotineLi.for_robot(robot, **gains)


#: Controllers by name, as ``--controller`` takes them (``all`` runs every one).
CONTROLLERS: dict[str, ControllerFactory] = {
    "afismc": _afismc,
    "afismc-prior": _afismc_prior,
    "ctc": _ctc,
    "pdg": _pdg,
    "smc": _smc,
    "slotine-li": _slotine_li,
}

#: Controllers run when none are named: for the paper's arm, and for any other.
PAPER_CONTROLLERS = ("afismc", "ctc")
DEFAULT_CONTROLLERS = ("afismc", "afismc-prior", "ctc")


def default_controllers(robot: Robot) -> tuple[str, ...]:
    """The controllers ``genfuzz run`` uses when ``--controller`` is not given."""
    return PAPER_CONTROLLERS if is_paper_arm(robot) else DEFAULT_CONTROLLERS


def parse_controllers(spec: str | Sequence[str]) -> list[str]:
    """Controller names from ``"a,b"`` or a list, checked against :data:`CONTROLLERS`."""
    names = [s.strip() for s in spec.split(",")] if isinstance(spec, str) else list(spec)
    names = [s for s in names if s]
    if names == ["all"]:
        return list(CONTROLLERS)
    if not names:
        raise ConfigError("--controller", spec, "names no controller")
    for name in names:
        if name not in CONTROLLERS:
            raise ConfigError(
                "--controller",
                name,
                "is unknown",
                message=f"unknown controller {name!r}; controllers: "
                f"{', '.join(CONTROLLERS)} (or all)",
            )
    if len(set(names)) != len(names):
        raise ConfigError("--controller", spec, "names a controller twice")
    return names


@dataclass
class RunReport:
    """What :func:`run` produced.

    Attributes:
        out: Output folder.
        results: One result per controller, in run order.
        summary: The content of ``summary.json``.
        files: Paths written.
        errors: Messages of controllers that diverged.
        interrupted: Whether Ctrl-C or SIGTERM stopped the run (what was simulated is
            written).
        warnings: One line per controller whose step ever took longer than the
            controller period (on hardware, a missed deadline).

    """

    out: Path
    results: list[SimResult]
    summary: dict[str, Any]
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
) -> RunReport:
    """Run ``scenario`` on ``robot`` with each controller and write the files.

    Args:
        robot: Nominal model (the plant is a copy with the scenario's uncertainty).
        scenario: What to track, for how long, under what uncertainty.
        controllers: Names from :data:`CONTROLLERS`, or name → controller.
        out: Folder for ``summary.json``, ``<name>.csv`` and PNG figures.
        figures: Whether to draw the figures.
        progress: Given a controller name, returns a progress callback.
        observer: Given a controller name, returns an observer of its samples
            (``simulate``'s ``observer``), e.g. a live viewer's.
        plant: The engine, one of :data:`genfuzz.plants.PLANTS` (a fresh
            plant per controller).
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
    robot = with_gravity(robot, scenario)
    check_run_size(robot.n, scenario)
    factories: dict[str, Callable[[], Controller]]
    if isinstance(controllers, Mapping):
        factories = {name: partial(_given, c) for name, c in controllers.items()}
        adaptive = [name for name, c in controllers.items() if hasattr(c, "save")]
    else:
        names = parse_controllers(controllers)
        factories = {name: partial(CONTROLLERS[name], robot, scenario) for name in names}
        adaptive = [name for name in names if name in ADAPTIVE]
    out = Path(out)
    check_output_folder(out, names=run_file_names(list(factories), figures, adaptive))
    states = None
    if warm_start is not None:
        states = {name: state_file(warm_start, name) for name in adaptive}
        for name, path in states.items():  # every file checked before any run
            if not path.is_file():
                raise StateFileError(
                    f"{path}: no learned state of {name!r} in {warm_start} (run it there first)"
                )
    # The figure workers start now and import matplotlib while the arm simulates; each
    # run's files are written by them while the next controller runs.
    jobs = 2 * len(factories) + 1 if figures else 0
    with output_lock(out), _figure_workers(jobs, observer is None) as pool:
        with staged_folder(out) as staging:
            return _run_locked(
                robot, scenario, factories, out, figures, progress, observer, plant, states,
                pool, staging,
            )  # fmt: skip


def _given(controller: Controller) -> Controller:
    return controller


#: Controllers of :data:`CONTROLLERS` whose learned state a run folder keeps.
ADAPTIVE = ("afismc", "afismc-prior")


def latency_warnings() -> bool:
    """Whether runs warn about steps over the period (``GENFUZZ_LATENCY_WARNING=0``: not).

    On a shared or loaded machine the operating system's scheduling alone
    makes steps miss 1 ms; the test suite turns the warning off.
    """
    return os.environ.get("GENFUZZ_LATENCY_WARNING", "1").strip() != "0"


def state_file(folder: str | Path, name: str) -> Path:
    """Where a run folder keeps the learned state of controller ``name``."""
    return Path(folder) / f"{name}.state.npz"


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
    for name, factory in factories.items():
        controller = factory()  # built just before its run: one learned state at a time
        if states is not None and name in states:
            controller.load(states[name])  # type: ignore[attr-defined]
        try:
            result = run_one(
                robot,
                scenario,
                controller,
                name,
                progress=progress(name) if progress else None,
                observer=observer(name) if observer else None,
                plant=plant,
            )
        except InterruptedRun as exc:  # Ctrl-C or SIGTERM: keep what was simulated, run no more
            assert exc.result is not None
            result = exc.result
            interrupted = True
        if result.diverged:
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
        if workers is not None and staging is not None:
            draw = figures and bool(results[0].t.size)
            early += _write_early(workers, staging, result, draw, robot.units)
        del controller
        if interrupted:
            break
    summary = build_summary(robot, scenario, results, interrupted=interrupted, plant=plant)
    report = RunReport(
        out=out,
        results=results,
        summary=summary.to_json(),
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
        # Figures draw in forked workers while this process writes the data files (or
        # the workers wrote each run's already); not beside a live viewer (its threads),
        # nor on one core.
        with nullcontext(workers if len(jobs) >= 2 or early else None) as pool:
            if pool is not None:
                _release_workers(pool)
            pending = [pool.submit(fn, *args) for fn, args in jobs] if pool else []
            pending += early
            for result in results if not early else ():
                write_csv(staging / f"{result.controller}.csv", result)
            for name, blob in learned.items():
                state_file(staging, name).write_bytes(blob)
            summary.write(staging / "summary.json")
            for future in pending:
                future.result()
            if pool is None:
                for fn, args in jobs:
                    fn(*args)
        names = sorted(p.name for p in staging.iterdir())
    report.files = [out / name for name in names]
    return report


def run_file_names(
    controllers: Sequence[str], figures: bool = True, adaptive: Sequence[str] = ()
) -> list[str]:
    """The files a run of ``controllers`` writes into its folder (``adaptive``: their state)."""
    names = ["summary.json", *(f"{c}.csv" for c in controllers)]
    names += [state_file("", c).name for c in adaptive]
    if figures:
        names += [f"{kind}_{c}.png" for c in controllers for kind in ("tracking", "adaptation")]
        names.append("errors.png")
    return names


def default_out(robot: Robot) -> Path:
    """The output folder of ``genfuzz run`` without ``--out``: ``genfuzz-out/<robot>``.

    The robot's name comes from its URDF, so it is made a single harmless
    folder name (:func:`genfuzz.report.folder.safe_folder_name`): the input
    never chooses where the output goes.
    """
    return Path("genfuzz-out") / safe_folder_name(robot.name)


#: Values a run records per sample and joint (q, q̇, q_d, q̇_d, τ, τ_cmd and
#: telemetry), times two for the CSV's stacked copy.
_FLOATS_PER_SAMPLE_AND_JOINT = 2 * 12


def check_run_size(n: int, scenario: Scenario) -> None:
    """Refuse, before anything is allocated, a run too long for the guards.

    Checks the step count ``duration / dt`` against :data:`genfuzz.limits.STEPS`
    and the memory of the recorded samples against :data:`genfuzz.limits.RUN_MB`.

    Raises:
        ConfigError: One line with the size, the limit and its variable.

    """
    steps = math.ceil(scenario.duration / scenario.dt - 1e-9)
    what = f"duration {scenario.duration:g} s / dt {scenario.dt:g} s"
    if steps > limits.STEPS.value():
        raise ConfigError(
            "duration",
            scenario.duration,
            "",
            message=f"a run of {steps:.3g} steps ({what}) exceeds the {limits.STEPS.hint()}",
        )
    megabytes = steps * (1 + n * _FLOATS_PER_SAMPLE_AND_JOINT) * 8 / 1e6
    if megabytes > limits.RUN_MB.value():
        raise ConfigError(
            "duration",
            scenario.duration,
            "",
            message=f"a run of {steps:.3g} steps × {n} joints ({what}) would record "
            f"{megabytes:.4g} MB, over the {limits.RUN_MB.hint()}",
        )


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
    futures = [pool.submit(write_csv, staging / f"{name}.csv", result)]
    if draw:
        futures.append(pool.submit(tracking_figure, result, staging / f"tracking_{name}.png", units))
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
    plant: str = "pinocchio",
) -> SimResult:
    """One closed-loop run of ``scenario`` on ``plant``; a divergence is kept in the result.

    ``robot`` should carry the scenario's gravity (:func:`with_gravity`) when
    ``controller`` uses its model. ``wall_s`` is the run's wall-clock time
    [s]; if it diverged, ``diverged`` is set and ``message`` says where.

    Raises:
        InterruptedRun: Ctrl-C; its ``result`` holds what was simulated.

    """
    start = time.perf_counter()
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
    except DivergenceError as exc:
        assert exc.result is not None
        result = exc.result
    result.wall_s = time.perf_counter() - start
    return result


def make_summary(robot: Robot, scenario: Scenario, results: Sequence[SimResult]) -> dict[str, Any]:
    """The content of ``summary.json`` as a JSON object (:func:`build_summary`'s)."""
    return build_summary(robot, scenario, results).to_json()


def build_summary(
    robot: Robot,
    scenario: Scenario,
    results: Sequence[SimResult],
    *,
    interrupted: bool = False,
    plant: str = "pinocchio",
) -> Summary:
    """The :class:`~genfuzz.report.summary.Summary` of a run."""
    controllers: dict[str, Any] = {}
    for result in results:
        metrics = compute_metrics(result, scenario.tail_s).to_dict()
        metrics.update(
            diverged=result.diverged,
            stopped_at=result.stopped_at,
            message=result.message,
            wall_s=result.wall_s,
        )
        lat = step_latency(result, scenario.dt)
        if lat is not None:
            metrics["step_latency"] = lat.to_dict()
        if "theta_f_norm" in result.telemetry and result.t.size:
            metrics["final_rho"] = result.telemetry["rho"][-1].tolist()
            metrics["final_theta_f_norm"] = result.telemetry["theta_f_norm"][-1].tolist()
            metrics["final_theta_m_norm"] = result.telemetry["theta_m_norm"][-1].tolist()
        controllers[result.controller] = metrics
    return Summary(
        genfuzz_version=__version__,
        robot=RobotSummary(
            name=robot.name,
            urdf=str(robot.urdf) if robot.urdf else None,
            n=robot.n,
            joint_names=robot.joint_names,
            joint_units=robot.units,
            locked=dict(robot.locked),
            mimic={m.joint: [m.leader, m.multiplier, m.offset] for m in robot.mimic.values()},
            effort_limit=robot.effort_limit.tolist(),
            velocity_limit=robot.velocity_limit.tolist(),
            gravity=robot.gravity_magnitude,
        ),
        scenario=scenario.name,
        duration_s=scenario.duration,
        dt_s=scenario.dt,
        tail_s=scenario.tail_s,
        controllers=controllers,
        interrupted=interrupted,
        plant=plant,
        sensing=scenario.sensing.describe(),
        actuation=scenario.actuation.describe(),
    )
