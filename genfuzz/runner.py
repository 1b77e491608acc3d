"""Run a scenario with several controllers and write the run's files.

This is what ``genfuzz run`` does, as a function: for each controller, a
closed-loop simulation; then ``summary.json``, one CSV per controller and the
figures in the output folder. A controller that diverges is recorded as such
(its samples up to then are kept and written) and the others still run.
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import signal
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import __version__, _checks
from .controllers import (
    AdaptiveFuzzyISMC,
    ComputedTorque,
    Controller,
    PDGravity,
    SlidingMode,
    SlotineLi,
)
from .exceptions import ConfigError, DivergenceError, InterruptedRun, OutputError
from .metrics import compute_metrics
from .paper import PAPER_KP, PAPER_KV, paper_computed_torque, paper_controller
from .report import (
    adaptation_figure,
    error_comparison_figure,
    tracking_figure,
    write_csv,
    write_json,
)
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
        interrupted: Whether Ctrl-C stopped the run (what was simulated is written).

    """

    out: Path
    results: list[SimResult]
    summary: dict[str, Any]
    files: list[Path] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    interrupted: bool = False


def run(
    robot: Robot,
    scenario: Scenario,
    controllers: Sequence[str] | Mapping[str, Controller],
    out: str | Path,
    *,
    figures: bool = True,
    progress: Callable[[str], Progress | None] | None = None,
    observer: Callable[[str], Observer | None] | None = None,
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

    Returns:
        The results, the summary and the files written.

    """
    robot = with_gravity(robot, scenario)
    if isinstance(controllers, Mapping):
        built = dict(controllers)
    else:
        built = {
            name: CONTROLLERS[name](robot, scenario) for name in parse_controllers(controllers)
        }
    out = Path(out)
    check_output_folder(out)
    results: list[SimResult] = []
    errors: list[str] = []
    interrupted = False
    for name in list(built):
        controller = built.pop(name)  # freed after its run: one learned state at a time
        try:
            result = run_one(
                robot,
                scenario,
                controller,
                name,
                progress=progress(name) if progress else None,
                observer=observer(name) if observer else None,
            )
        except InterruptedRun as exc:  # Ctrl-C: keep what was simulated, run no more
            assert exc.result is not None
            result = exc.result
            interrupted = True
        if result.diverged:
            errors.append(f"{name}: {result.message}")
        results.append(result)
        del controller
        if interrupted:
            break
    summary = make_summary(robot, scenario, results)
    summary["interrupted"] = interrupted
    report = RunReport(
        out=out, results=results, summary=summary, errors=errors, interrupted=interrupted
    )
    with staged_folder(out) as staging:
        jobs: list[tuple[Callable[..., Any], tuple[Any, ...]]] = []
        if figures and results and results[0].t.size:
            units = robot.units
            for result in results:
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
        # Figures draw in forked workers while this process writes the data files;
        # not beside a live viewer (its threads), nor on one core.
        with _figure_workers(len(jobs), observer is None) as pool:
            pending = [pool.submit(fn, *args) for fn, args in jobs] if pool else []
            for result in results:
                write_csv(staging / f"{result.controller}.csv", result)
            write_json(staging / "summary.json", summary)
            for future in pending:
                future.result()
            if pool is None:
                for fn, args in jobs:
                    fn(*args)
        names = sorted(p.name for p in staging.iterdir())
    report.files = [out / name for name in names]
    return report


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
    pool = ProcessPoolExecutor(max_workers=2, mp_context=context, initializer=_quiet_worker)
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _quiet_worker() -> None:
    # Ctrl-C is the parent's to handle: it cancels the work and keeps the old folder.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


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
) -> SimResult:
    """One closed-loop run of ``scenario``; a divergence is kept in the result.

    ``robot`` should carry the scenario's gravity (:func:`with_gravity`) when
    ``controller`` uses its model. ``wall_s`` is the run's wall-clock time
    [s]; if it diverged, ``diverged`` is set and ``message`` says where.

    Raises:
        InterruptedRun: Ctrl-C; its ``result`` holds what was simulated.

    """
    start = time.perf_counter()
    try:
        result = simulate_scenario(
            robot, controller, scenario, progress=progress, observer=observer, name=name
        )
    except DivergenceError as exc:
        assert exc.result is not None
        result = exc.result
    result.wall_s = time.perf_counter() - start
    return result


def check_output_folder(out: Path) -> None:
    """Refuse an existing, non-empty folder that is not a genfuzz run folder.

    Raises:
        OutputError: ``out`` is a file, or a folder with other content.

    """
    if out.exists() and not out.is_dir():
        raise OutputError(out, "exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / "summary.json").exists():
        raise OutputError(
            out, "exists and is not a genfuzz run folder (no summary.json); choose another --out"
        )


@contextmanager
def staged_folder(out: Path) -> Iterator[Path]:
    """Write a run into a fresh folder beside ``out``, then swap it in whole.

    A second run into the same ``out`` never leaves a mix of old and new
    files: the old folder is replaced only once the new one is complete, and
    a failure while writing leaves the old one untouched.
    """
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))
    try:
        yield staging
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.replace(out, old / out.name)
        os.replace(staging, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(staging, out)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(out, 0o777 & ~umask)  # mkdtemp made it private


def make_summary(robot: Robot, scenario: Scenario, results: Sequence[SimResult]) -> dict[str, Any]:
    """The content of ``summary.json``."""
    controllers: dict[str, Any] = {}
    for result in results:
        metrics = compute_metrics(result, scenario.tail_s).to_dict()
        metrics.update(
            diverged=result.diverged,
            stopped_at=result.stopped_at,
            message=result.message,
            wall_s=result.wall_s,
        )
        if "theta_f_norm" in result.telemetry and result.t.size:
            metrics["final_rho"] = result.telemetry["rho"][-1].tolist()
            metrics["final_theta_f_norm"] = result.telemetry["theta_f_norm"][-1].tolist()
            metrics["final_theta_m_norm"] = result.telemetry["theta_m_norm"][-1].tolist()
        controllers[result.controller] = metrics
    return {
        "genfuzz_version": __version__,
        "robot": {
            "name": robot.name,
            "urdf": str(robot.urdf) if robot.urdf else None,
            "n": robot.n,
            "joint_names": robot.joint_names,
            "joint_units": robot.units,
            "locked": robot.locked,
            "mimic": {m.joint: [m.leader, m.multiplier, m.offset] for m in robot.mimic.values()},
            "effort_limit": robot.effort_limit.tolist(),
            "velocity_limit": robot.velocity_limit.tolist(),
            "gravity": robot.gravity_magnitude,
        },
        "scenario": scenario.name,
        "duration_s": scenario.duration,
        "dt_s": scenario.dt,
        "tail_s": scenario.tail_s,
        "controllers": controllers,
    }
