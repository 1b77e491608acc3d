"""``genfuzz run``: the arguments, a :class:`RunRequest`, :func:`~genfuzz.runner.run`, the table."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..exceptions import ConfigError, ReferenceFileError
from ._args import (
    EXIT_FAILURE,
    EXIT_OK,
    add_lock,
    add_plant,
    add_structure,
    copy_config,
    load_robot_arg,
    load_study_arg,
    positive_float,
    scenario_names,
    structure_gains,
    with_selection,
)
from ._progress import ProgressBar
from .study import add_gains_option, apply_gains

if TYPE_CHECKING:  # pragma: no cover
    from ..config import Study
    from ..robot import Robot
    from ..runner import RunReport
    from ..scenarios import Scenario
    from ..viz import LiveViewer


def add_parser(sub: Any) -> None:
    """Add ``run`` to ``sub`` (``argparse`` subparsers)."""
    run = sub.add_parser("run", help="simulate controllers on an arm and write the results")
    run.add_argument(
        "robot",
        metavar="ROBOT",
        nargs="?",
        help="robot name (see 'genfuzz robots') or URDF file (or robot in --config)",
    )
    run.add_argument(
        "--controller",
        default=None,
        help="comma-separated controllers, or all (default: afismc,ctc for the paper's arm, "
        "afismc,afismc-prior,ctc otherwise)",
    )
    run.add_argument(
        "--scenario",
        default=None,
        help="nominal, payload, friction, disturbance, realistic, comma-separated, or all "
        "(default: the robot's default scenario)",
    )
    add_plant(run)
    run.add_argument("--config", type=Path, default=None, help="study file (TOML)")
    run.add_argument("--duration", type=positive_float, default=None, help="simulated time [s]")
    run.add_argument("--dt", type=positive_float, default=None, help="controller period [s]")
    run.add_argument("--out", type=Path, default=None, help="output folder")
    add_lock(run)
    run.add_argument(
        "--reference", type=Path, default=None, help="CSV of t and q_d per joint to track"
    )
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument(
        "--warm-start",
        type=Path,
        default=None,
        metavar="RUN_DIR",
        help="start every adaptive controller from what it learned in an earlier run folder",
    )
    add_structure(run)
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument(
        "--viz", action="store_true", help="animate the run in the browser (meshcat, 127.0.0.1)"
    )
    run.add_argument(
        "--speed", type=positive_float, default=None, help="--viz playback speed (default 1)"
    )
    run.add_argument("--html", type=Path, default=None, help="write an HTML replay to this file")
    add_gains_option(run)
    run.set_defaults(func=cmd_run)


@dataclass(frozen=True)
class RunRequest:
    """What ``genfuzz run``'s arguments ask for, checked before anything is simulated.

    Attributes:
        robot: The nominal model.
        study: The study file with the options' gains, duration and period.
        controllers: Controller names, in run order.
        scenarios: Scenario names (None: the robot's default scenario).
        base: The scenario of ``--reference``, or None.
        out: The output folder (one subfolder per scenario when several).
        notes: What the defaults left out and why, one line each.
        plant_options: Options of the plant (a robot's: ``move``, asked for).

    """

    robot: Robot
    study: Study
    controllers: list[str]
    scenarios: list[str | None]
    base: Scenario | None
    out: Path
    notes: tuple[str, ...] = ()
    plant_options: dict[str, Any] = field(default_factory=dict)

    def scenario(self, name: str | None) -> Scenario:
        """The scenario ``name`` for this robot."""
        return self.study.scenario(self.robot, name, self.base)

    def folder(self, scenario: Scenario) -> Path:
        """Where the run of ``scenario`` is written."""
        return self.out / scenario.name if len(self.scenarios) > 1 else self.out


def cmd_run(args: argparse.Namespace) -> int:
    """``genfuzz run``."""
    from .._process import interrupted_exit_code
    from ..runner import check_run, run

    request = run_request(args)
    progress = None if args.quiet else ProgressBar(sys.stderr)
    viewer = _viewer(args, request.robot)
    failed = False
    scenarios = [request.scenario(name) for name in request.scenarios]
    try:
        for k, scenario in enumerate(scenarios):
            _announce(request.robot, scenario, first=k == 0, notes=request.notes)
            if k == 0:  # every scenario through the run's gate before the first runs
                for each in scenarios:
                    check_run(request.robot, each)
            report = run(
                request.robot,
                scenario,
                request.study.build_controllers(request.robot, scenario, request.controllers),
                request.folder(scenario),
                figures=not args.no_figures,
                progress=progress,
                observer=viewer.observer if viewer else None,
                plant=args.plant,
                warm_start=args.warm_start,
                plant_options=request.plant_options,
            )
            _print_report(args, request, scenario, report)
            failed = failed or bool(report.errors)
            if report.interrupted:
                copy_config(args, request.out)
                return interrupted_exit_code()
        copy_config(args, request.out)
        if viewer is not None:
            _play(viewer)
    finally:
        if viewer is not None:
            viewer.close()
    return EXIT_FAILURE if failed else EXIT_OK


def run_request(args: argparse.Namespace) -> RunRequest:
    """The :class:`RunRequest` of ``genfuzz run``'s arguments.

    Raises:
        ConfigError: No robot or several, unknown controllers or scenarios, ``--speed``
            without ``--viz``.
        ReferenceFileError: ``--reference`` has another joint count than the robot.

    """
    from ..controllers.registry import default_controllers_and_notes, parse_controllers
    from ..plants import franka_options, robot_conventions
    from ..report.folder import default_out

    study = load_study_arg(args)
    robot = _robot(args, study)
    notes: tuple[str, ...] = ()
    base = None
    if args.reference is not None:
        base = _reference_scenario(args.reference, robot, args.duration)
    scenarios = scenario_names(args, study)
    spec = args.controller or list(study.controllers)
    if not spec:  # a named scenario's loop may leave afismc out (design.lagged_loop)
        loops = [study.scenario(robot, name, base) for name in scenarios if name]
        defaults, notes = default_controllers_and_notes(robot, loops)
        spec = ",".join(defaults)
    names = parse_controllers(spec)
    study = structure_gains(args, apply_gains(args, study, names))
    plant_options: dict[str, Any] = {}
    if robot_conventions(args.plant):  # a Franka, or MuJoCo as one
        robot, plant_options = _franka(args, study, robot, base, len(names))
        notes += ("the nominal model has no gravity: the Franka compensates it itself",)
    if args.plant != "pinocchio" and franka_options(args.plant) is None:
        from ..plants import make_plant

        make_plant(args.plant, robot)  # mujoco installed, the URDF compiles: before any run
    out = args.out or default_out(robot)
    if args.speed is not None and not args.viz:
        raise ConfigError("--speed", args.speed, "needs --viz", message="--speed needs --viz")
    if args.html is not None:
        from ..viz import require_meshcat

        require_meshcat()  # before the simulation, not after it
    return RunRequest(robot, study, names, scenarios, base, out, notes, plant_options)


def _franka(
    args: argparse.Namespace, study: Study, robot: Robot, base: Scenario | None, runs: int
) -> tuple[Robot, dict[str, Any]]:
    """The gravity-free model and the options of ``--plant franka:HOST`` or ``mujoco:franka``.

    Refuses what does not apply to a robot (``--scenario``, the simulated
    uncertainty, sensing and actuation tables, gravity in the model, the live
    viewer), connects once (no robot at HOST, a robot in error: one line) and,
    where the robot is away from the reference's start or several
    controllers run, asks before moving it (``--yes``: without asking).
    ``mujoco:franka``, its simulation, has the same conventions and starts
    where the reference does.
    """
    import numpy as np

    from ..plants import FrankaPlant, franka_options, make_plant
    from ..plants.franka_plant import START_TOLERANCE, check_nominal

    robot_plant = franka_options(args.plant) is not None
    flag = "--plant franka" if robot_plant else "--plant mujoco:franka"
    given = [f"[{key}]" for key in ("uncertainty", "sensing", "actuation") if key in study.settings]
    if args.scenario or study.scenarios or given:
        what = "--scenario" if args.scenario or study.scenarios else " and ".join(given)
        raise ConfigError(
            "--plant",
            args.plant,
            "",
            message=f"{flag}: {what} does not apply to a robot (it brings its own "
            "uncertainty, sensing and actuation)",
        )
    if args.viz and robot_plant:
        raise ConfigError(
            "--viz",
            True,
            "",
            message="--viz with --plant franka: the live viewer would compete with the robot's "
            "1 kHz loop; write a replay with --html instead",
        )
    if study.settings.get("gravity"):
        check_nominal(robot.with_gravity(float(study.settings["gravity"])))
    robot = robot.with_gravity(0.0)
    if not robot_plant:
        return robot, {}
    scenario = study.scenario(robot, None, base)
    q0 = scenario.reference(0.0).q
    plant = make_plant(args.plant, robot)
    assert isinstance(plant, FrankaPlant)
    try:
        q = plant.read()
    finally:
        plant.close()
    j = int(np.argmax(np.abs(q - q0)))
    away = abs(q[j] - q0[j]) > START_TOLERANCE
    if not away and runs == 1:
        return robot, {"move": False}
    where = (
        f"the robot is {abs(q[j] - q0[j]):.3f} rad from the reference's start on joint "
        f"{robot.joint_names[j]!r}"
        if away
        else f"{runs} controllers run, each from the reference's start"
    )
    question = f"{where}: move it there with a joint-position motion before each run?"
    if not args.yes:
        if not sys.stdin.isatty():
            raise ConfigError(
                "--yes",
                False,
                "",
                message=f"--plant franka: {where}; no terminal to ask whether to move it "
                "there: give --yes",
            )
        answer = input(f"genfuzz: {question} [y/N] ").strip().lower()
        if answer not in ("y", "yes"):
            raise ConfigError("--yes", False, "", message="--plant franka: not moved, nothing run")
    return robot, {"move": True}


def _robot(args: argparse.Namespace, study: Study) -> Robot:
    """``ROBOT``, else the one robot of ``--config``."""
    if args.robot:
        return load_robot_arg(args)
    if len(study.robots) == 1:
        return with_selection(args, study.robots[0]).load()
    raise ConfigError(
        "ROBOT",
        len(study.robots),
        "",
        message="run needs one robot: give ROBOT or robot in --config"
        if not study.robots
        else f"run takes one robot, --config names {len(study.robots)} (use genfuzz compare)",
    )


def _reference_scenario(path: Path, robot: Robot, duration: float | None) -> Scenario:
    """The arm scenario tracking the CSV reference at ``path``."""
    from ..reference import CsvReference
    from ..scenarios import arm_scenario

    reference = CsvReference(path)
    if reference.n != robot.n:
        raise ReferenceFileError(
            path,
            f"has {reference.n} joint columns, {robot.name} has {robot.n} joints "
            f"({', '.join(robot.joint_names)})",
        )
    return arm_scenario(robot, duration or max(reference.t_end, 1.0), reference=reference)


def _viewer(args: argparse.Namespace, robot: Robot) -> LiveViewer | None:
    """The live viewer of ``--viz`` (its address printed), or None."""
    if not args.viz:
        return None
    from ..viz import LiveViewer

    viewer = LiveViewer(robot, speed=args.speed or 1.0)
    print(f"meshcat: {viewer.url}", flush=True)
    return viewer


def _announce(robot: Robot, scenario: Scenario, first: bool, notes: tuple[str, ...]) -> None:
    """Print what was adapted to the arm.

    The scenario's notes come first (the default scenario's first names the
    home), then, before the first scenario, ``notes`` (the controllers').
    """
    for line in scenario.notes + (notes if first else ()):
        print(f"note: {robot.name}: {line}", file=sys.stderr)
    if first:
        for joint in robot.joints:
            if joint.effort == float("inf") and scenario.torque_limit == "urdf":
                print(
                    f"note: joint {joint.name!r} has no effort limit in the URDF (0 or "
                    "missing): its torque is not saturated",
                    file=sys.stderr,
                )


def _print_report(
    args: argparse.Namespace, request: RunRequest, scenario: Scenario, report: RunReport
) -> None:
    """The table, the files written, the replay of ``--html``, errors and warnings."""
    from ..report.table import format_table

    where = request.folder(scenario)
    print(format_table(report.summary))
    print(f"wrote {len(report.files)} files to {where}")
    replayable = [r for r in report.results if r.t.size]
    html = args.html
    if html is not None and len(request.scenarios) > 1:
        html = html.with_name(f"{html.stem}_{scenario.name}{html.suffix}")
    if html is not None and replayable:
        from ..viz import write_replay

        print(f"wrote replay {write_replay(request.robot, replayable, html)}")
    elif html is not None:
        print(f"note: no sample to replay, {html} not written", file=sys.stderr)
    for message in report.errors:
        print(f"genfuzz: error: {message}", file=sys.stderr)
    for message in report.warnings:
        print(f"genfuzz: warning: {message}", file=sys.stderr)
    if report.interrupted:
        stopped = report.results[-1].stopped_at if report.results else 0.0
        print(
            f"genfuzz: interrupted at t = {stopped:.3f} s of "
            f"{report.results[-1].controller}; wrote what was simulated to {where}",
            file=sys.stderr,
        )


def _play(viewer: LiveViewer) -> None:
    """Keep the live viewer playing until Ctrl-C."""
    print("meshcat: playing (Ctrl-C to stop)", flush=True)
    try:
        viewer.wait()
    except KeyboardInterrupt:
        pass
