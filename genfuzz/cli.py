"""The ``genfuzz`` command line.

Errors are one line on stderr, no traceback (``genfuzz --debug …`` shows it):
exit code 2 for bad usage, 1 for failures, 128 + the signal's number when
interrupted (130 for Ctrl-C, 143 for SIGTERM), after writing what was simulated.
"""

from __future__ import annotations

import argparse
import functools
import shlex
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, TextIO

from . import __version__
from .exceptions import ConfigError, DimensionError, GenfuzzError, ReferenceFileError
from .studies.cli import add_commands as add_study_commands
from .studies.cli import add_gains_option, apply_gains

if TYPE_CHECKING:  # pragma: no cover
    from .config import ConfigRobot, Study
    from .robot import Robot

EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        self.exit(EXIT_USAGE, f"genfuzz: error: {message}\n")


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be an integer >= 1")
    return value


def _float_list(text: str) -> list[float]:
    values = []
    for part in text.split(","):
        try:
            values.append(float(part))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{part!r} is not a number") from None
    return values


def parse_lock(text: str) -> dict[str, float]:
    """``JOINT[=VALUE],...`` → {joint: value}; a joint without value is locked at 0.

    Raises:
        ConfigError: Malformed entry or non-numeric value.

    """
    lock: dict[str, float] = {}
    for part in text.split(","):
        name, sep, value = part.strip().partition("=")
        name = name.strip()
        if not name or (sep and not value.strip()):
            raise ConfigError(
                "--lock",
                text,
                "is malformed",
                message=f"--lock: malformed entry {part!r}, expected JOINT or JOINT=VALUE",
            )
        try:
            number = float(value) if sep else 0.0
        except ValueError:
            raise ConfigError(
                "--lock",
                text,
                "is malformed",
                message=f"--lock: value of {name!r} is not a number: {value!r}",
            ) from None
        if number != number or abs(number) == float("inf"):
            raise ConfigError(
                "--lock", text, "is malformed", message=f"--lock: value of {name!r} is not finite"
            )
        if name in lock:
            raise ConfigError(
                "--lock", text, "is malformed", message=f"--lock: joint {name!r} is given twice"
            )
        lock[name] = number
    return lock


def parse_joints(text: str) -> list[str]:
    """``PATTERN[,PATTERN...]`` → patterns (shell-style globs) of the joints to keep.

    Raises:
        ConfigError: An empty pattern.

    """
    patterns = [part.strip() for part in text.split(",")]
    if not all(patterns):
        raise ConfigError(
            "--joints",
            text,
            "is malformed",
            message=f"--joints: empty pattern in {text!r}, expected PATTERN[,PATTERN...]",
        )
    return patterns


def _add_lock(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--lock",
        default=None,
        metavar="JOINT[=VALUE],...",
        help="hold joints fixed (value in rad or m, default 0); adds to a named robot's locks",
    )
    parser.add_argument(
        "--joints",
        default=None,
        metavar="PATTERN[,PATTERN...]",
        help="keep only these joints (shell-style patterns, e.g. 'arm_left_*'); "
        "the others are locked at home",
    )


def _add_plant(parser: argparse.ArgumentParser) -> None:
    from .plants import PLANTS

    parser.add_argument(
        "--plant",
        choices=PLANTS,
        default="pinocchio",
        help="the engine of the true arm (default pinocchio; mujoco needs genfuzz[mujoco])",
    )


def _add_structure(parser: argparse.ArgumentParser) -> None:
    from .fuzzy import STRUCTURES

    parser.add_argument(
        "--structure",
        choices=STRUCTURES,
        default=None,
        help="fuzzy structure of afismc and afismc-prior (default auto: the paper's full "
        "system where it fits the memory budget, else one per joint neighbourhood)",
    )
    parser.add_argument(
        "--memory-budget",
        type=_positive_float,
        default=None,
        metavar="MIB",
        help="largest consequent memory of one fuzzy controller [MiB] (default 1024)",
    )


def _structure_gains(args: argparse.Namespace, study: Study) -> Study:
    """``study`` with --structure and --memory-budget given to its fuzzy controllers."""
    from .controllers.registry import ADAPTIVE

    extra: dict[str, Any] = {}
    if getattr(args, "structure", None):
        extra["structure"] = args.structure
    if getattr(args, "memory_budget", None):
        extra["memory_budget"] = int(args.memory_budget * 2**20)
    if not extra:
        return study
    controllers = {name: dict(gains) for name, gains in study.controllers.items()}
    for name in ADAPTIVE:
        controllers.setdefault(name, {}).update(extra)
    return replace(study, controllers=controllers)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``genfuzz``."""
    parser = _Parser(
        prog="genfuzz",
        description="Robust adaptive fuzzy tracking control (Ho, Wong & Rad 2007) for any arm.",
    )
    parser.add_argument("--version", action="version", version=f"genfuzz {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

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
    _add_plant(run)
    run.add_argument("--config", type=Path, default=None, help="study file (TOML)")
    run.add_argument("--duration", type=_positive_float, default=None, help="simulated time [s]")
    run.add_argument("--dt", type=_positive_float, default=None, help="controller period [s]")
    run.add_argument("--out", type=Path, default=None, help="output folder")
    _add_lock(run)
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
    _add_structure(run)
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument(
        "--viz", action="store_true", help="animate the run in the browser (meshcat, 127.0.0.1)"
    )
    run.add_argument(
        "--speed", type=_positive_float, default=None, help="--viz playback speed (default 1)"
    )
    run.add_argument("--html", type=Path, default=None, help="write an HTML replay to this file")
    add_gains_option(run)
    run.set_defaults(func=cmd_run)

    cmp = sub.add_parser("compare", help="controllers × scenarios × robots, side by side")
    cmp.add_argument("robots", metavar="ROBOT", nargs="*", help="URDF files or robot names")
    cmp.add_argument("--controller", default=None, help="comma-separated controllers, or all")
    cmp.add_argument("--scenario", default=None, help="comma-separated scenarios, or all")
    cmp.add_argument("--config", type=Path, default=None, help="study file (TOML)")
    cmp.add_argument("--duration", type=_positive_float, default=None, help="simulated time [s]")
    cmp.add_argument("--dt", type=_positive_float, default=None, help="controller period [s]")
    cmp.add_argument("--jobs", type=int, default=None, help="worker processes (default: all cores)")
    _add_lock(cmp)
    cmp.add_argument("--out", type=Path, default=Path("genfuzz-out/compare"), help="output folder")
    cmp.add_argument("--markdown", type=Path, default=None, help="also write the report here")
    cmp.add_argument("--no-figures", action="store_true", help="skip the bar chart")
    cmp.add_argument("--quiet", action="store_true", help="no progress display")
    add_gains_option(cmp)
    cmp.set_defaults(func=cmd_compare)
    add_study_commands(sub)

    replay = sub.add_parser("replay", help="write the HTML replay of a finished run")
    replay.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="output folder of a run")
    replay.add_argument("--html", type=Path, required=True, help="HTML file to write")
    replay.set_defaults(func=cmd_replay)

    robots = sub.add_parser("robots", help="list the robots known by name")
    robots.set_defaults(func=cmd_robots)

    info = sub.add_parser("info", help="joints, fuzzy systems and default scenario of a robot")
    info.add_argument("robot", metavar="ROBOT", help="robot name or URDF file")
    _add_lock(info)
    info.set_defaults(func=cmd_info)

    make_arm = sub.add_parser("make-arm", help="write a planar N-link arm URDF")
    make_arm.add_argument("n", metavar="N", type=_positive_int, help="number of links")
    make_arm.add_argument("--out", type=Path, required=True, help="URDF file to write")
    make_arm.add_argument(
        "--lengths", type=_float_list, default=[0.5], help="link lengths [m], comma-separated"
    )
    make_arm.add_argument(
        "--masses", type=_float_list, default=[1.0], help="tip masses [kg], comma-separated"
    )
    make_arm.set_defaults(func=cmd_make_arm)

    bench = sub.add_parser("bench", help="measure the performance figures on this machine")
    bench.add_argument("--quick", action="store_true", help="a subset that runs in seconds")
    bench.add_argument("--repeats", type=int, default=None, help="repeats per figure")
    bench.add_argument("--out", type=Path, default=None, help="write the figures as JSON")
    bench.set_defaults(func=cmd_bench)
    return parser


@functools.lru_cache(maxsize=1)
def _parser() -> argparse.ArgumentParser:
    """:func:`build_parser`'s parser, built once per process (parsing does not change it)."""
    return build_parser()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    from ._process import interrupted_exit_code, sigterm_interrupts

    args = _parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        with sigterm_interrupts(), _one_line_warnings():
            return int(args.func(args))
    except KeyboardInterrupt:
        print("genfuzz: interrupted", file=sys.stderr)
        return interrupted_exit_code()
    except (ConfigError, DimensionError) as exc:
        if args.debug:
            raise
        print(f"genfuzz: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except GenfuzzError as exc:
        if args.debug:
            raise
        print(f"genfuzz: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except OSError as exc:
        if args.debug:
            raise
        print(f"genfuzz: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE


class ProgressBar:
    """A one-line progress bar on a terminal (nothing when not a terminal)."""

    def __init__(self, stream: TextIO, width: int = 30) -> None:
        self.stream = stream
        self.width = width
        self.tty = stream.isatty()

    def __call__(self, label: str) -> Callable[[float], None]:
        start = time.perf_counter()

        def update(fraction: float) -> None:
            if not self.tty:
                return
            done = int(self.width * fraction)
            bar = "#" * done + "." * (self.width - done)
            elapsed = time.perf_counter() - start
            self.stream.write(f"\r{label:>14} [{bar}] {100 * fraction:5.1f}% {elapsed:6.1f} s")
            if fraction >= 1.0:
                self.stream.write("\n")
            self.stream.flush()

        return update


def _load(args: argparse.Namespace) -> Robot:
    from .robots import load_robot

    lock = parse_lock(args.lock) if args.lock else None
    joints = parse_joints(args.joints) if args.joints is not None else None
    return load_robot(args.robot, lock=lock, joints=joints)


def _with_selection(args: argparse.Namespace, spec: ConfigRobot) -> ConfigRobot:
    """``spec`` with ``--joints`` replacing its joints and ``--lock`` added to its locks."""
    changes: dict[str, Any] = {}
    if args.joints is not None:
        changes["joints"] = tuple(parse_joints(args.joints))
    if args.lock:
        changes["lock"] = tuple({**dict(spec.lock), **parse_lock(args.lock)}.items())
    return replace(spec, **changes) if changes else spec


def _study(args: argparse.Namespace) -> Study:
    """The study of ``--config`` (or an empty one) with ``--duration``/``--dt`` applied."""
    from .config import Study, load_study

    study = load_study(args.config) if args.config else Study()
    changes = {k: getattr(args, k) for k in ("duration", "dt") if getattr(args, k) is not None}
    if changes:
        study = replace(study, settings={**study.settings, **changes})
    return study


def _scenario_names(args: argparse.Namespace, study: Study) -> list[str | None]:
    """``--scenario``'s names, else the study's, else [None] (the default scenario)."""
    from .scenarios import parse_scenarios

    if not args.scenario:
        return list(study.scenarios or [None])
    if "uncertainty" in study.settings:
        raise ConfigError(
            "--scenario",
            args.scenario,
            "",
            message="--scenario cannot be combined with [uncertainty] in --config",
        )
    return list(parse_scenarios(args.scenario))


def _copy_config(args: argparse.Namespace, out: Path) -> None:
    """The study file into ``out`` (never over a user's file of that name)."""
    from .report.folder import copy_into

    if args.config and copy_into(args.config, out) is None and not _same(args.config, out):
        print(f"note: {out / args.config.name} is not genfuzz's, left as it is", file=sys.stderr)


def _same(config: Path, out: Path) -> bool:
    try:
        return (out / config.name).samefile(config)
    except OSError:
        return False


def cmd_run(args: argparse.Namespace) -> int:
    """``genfuzz run``."""
    from ._process import interrupted_exit_code
    from .controllers.registry import default_controllers, parse_controllers
    from .reference import CsvReference
    from .report.folder import default_out
    from .report.table import format_table
    from .runner import check_run_size, run
    from .scenarios import Scenario, arm_scenario, effort_shortfall

    study = _study(args)
    if args.robot:
        robot = _load(args)
    elif len(study.robots) == 1:
        robot = _with_selection(args, study.robots[0]).load()
    else:
        raise ConfigError(
            "ROBOT",
            len(study.robots),
            "",
            message="run needs one robot: give ROBOT or robot in --config"
            if not study.robots
            else f"run takes one robot, --config names {len(study.robots)} (use genfuzz compare)",
        )
    names = parse_controllers(
        args.controller or list(study.controllers) or ",".join(default_controllers(robot))
    )
    study = _structure_gains(args, apply_gains(args, study, names))
    base: Scenario | None = None
    if args.reference is not None:
        reference = CsvReference(args.reference)
        if reference.n != robot.n:
            raise ReferenceFileError(
                args.reference,
                f"has {reference.n} joint columns, {robot.name} has {robot.n} joints "
                f"({', '.join(robot.joint_names)})",
            )
        base = arm_scenario(robot, args.duration or max(reference.t_end, 1.0), reference=reference)
    scenario_names = _scenario_names(args, study)
    if args.plant != "pinocchio":
        from .plants import make_plant

        make_plant(args.plant, robot)  # mujoco installed, the URDF compiles: before any run
    out = args.out or default_out(robot)
    progress = None if args.quiet else ProgressBar(sys.stderr)
    if args.speed is not None and not args.viz:
        raise ConfigError("--speed", args.speed, "needs --viz", message="--speed needs --viz")
    viewer = None
    if args.html is not None:
        from .viz import require_meshcat

        require_meshcat()  # before the simulation, not after it
    if args.viz:
        from .viz import LiveViewer

        viewer = LiveViewer(robot, speed=args.speed or 1.0)
        print(f"meshcat: {viewer.url}", flush=True)
    failed = False
    try:
        for k, scenario_name in enumerate(scenario_names):
            scenario = study.scenario(robot, scenario_name, base)
            check_run_size(robot.n, scenario)
            for line in scenario.notes:
                print(f"note: {robot.name}: {line}", file=sys.stderr)
            shortfall = effort_shortfall(robot, scenario)
            if shortfall is not None:
                print(f"genfuzz: warning: {shortfall}", file=sys.stderr)
            if k == 0:
                for joint in robot.joints:
                    if joint.effort == float("inf") and scenario.torque_limit == "urdf":
                        print(
                            f"note: joint {joint.name!r} has no effort limit in the URDF (0 or "
                            "missing): its torque is not saturated",
                            file=sys.stderr,
                        )
            built = study.build_controllers(robot, scenario, names)
            several = len(scenario_names) > 1
            where = out / scenario.name if several else out
            report = run(
                robot,
                scenario,
                built,
                where,
                figures=not args.no_figures,
                progress=progress,
                observer=viewer.observer if viewer else None,
                plant=args.plant,
                warm_start=args.warm_start,
            )
            print(format_table(report.summary))
            print(f"wrote {len(report.files)} files to {where}")
            replayable = [r for r in report.results if r.t.size]
            html = args.html
            if html is not None and several:
                html = html.with_name(f"{html.stem}_{scenario.name}{html.suffix}")
            if html is not None and replayable:
                from .viz import write_replay

                print(f"wrote replay {write_replay(robot, replayable, html)}")
            elif html is not None:
                print(f"note: no sample to replay, {html} not written", file=sys.stderr)
            for message in report.errors:
                print(f"genfuzz: error: {message}", file=sys.stderr)
            for message in report.warnings:
                print(f"genfuzz: warning: {message}", file=sys.stderr)
            failed = failed or bool(report.errors)
            if report.interrupted:
                stopped = report.results[-1].stopped_at if report.results else 0.0
                print(
                    f"genfuzz: interrupted at t = {stopped:.3f} s of "
                    f"{report.results[-1].controller}; wrote what was simulated to {where}",
                    file=sys.stderr,
                )
                _copy_config(args, out)
                return interrupted_exit_code()
        _copy_config(args, out)
        if viewer is not None:
            print("meshcat: playing (Ctrl-C to stop)", flush=True)
            try:
                viewer.wait()
            except KeyboardInterrupt:
                pass
    finally:
        if viewer is not None:
            viewer.close()
    return EXIT_FAILURE if failed else EXIT_OK


def cmd_compare(args: argparse.Namespace) -> int:
    """``genfuzz compare``."""
    from .compare import check_jobs, compare, make_jobs, write_outputs
    from .config import ConfigRobot
    from .controllers.registry import CONTROLLERS, parse_controllers
    from .studies.executor import LocalProcessExecutor, SerialExecutor

    study = _study(args)
    given = [ConfigRobot(r) for r in args.robots]
    robots = [_with_selection(args, r) for r in given or study.robots]
    if not robots:
        raise ConfigError("ROBOT", 0, "", message="compare needs a robot: ROBOT... or --config")
    names = parse_controllers(args.controller or list(study.controllers) or list(CONTROLLERS))
    scenarios = _scenario_names(args, study)
    study = apply_gains(args, study, names)
    jobs = make_jobs(robots, scenarios, names, study)
    check_compare_size(len(jobs))
    check_jobs(jobs)
    if args.jobs is not None and args.jobs < 1:
        raise ConfigError("--jobs", args.jobs, "must be >= 1")
    from .compare import _robot
    from .report.folder import check_output_folder, output_lock, record_written
    from .runner import check_run_size

    for spec, name in dict.fromkeys((j.robot, j.scenario) for j in jobs):
        robot = _robot(spec)  # loaded once by check_jobs
        check_run_size(robot.n, study.scenario(robot, name))  # before any worker allocates
    check_output_folder(args.out, marker="compare.json")
    executor = SerialExecutor() if args.jobs == 1 else LocalProcessExecutor(args.jobs)
    display = None if args.quiet else JobProgress(sys.stderr, len(jobs))
    rows = compare(jobs, executor, display)
    command = "genfuzz " + " ".join(shlex.quote(a) for a in (args.argv or []))
    with output_lock(args.out):
        files = write_outputs(
            rows, args.out, command=command, figure=not args.no_figures, markdown=args.markdown
        )
        record_written(args.out, [f.name for f in files if Path(f).parent == args.out])
    _copy_config(args, args.out)
    from .compare import markdown_table

    print(markdown_table(rows))
    print(f"wrote {len(files)} files to {args.out}")
    diverged = [r for r in rows if r["diverged"]]
    for r in diverged:
        print(
            f"genfuzz: error: {r['robot']} {r['scenario']} {r['controller']}: {r['message']}",
            file=sys.stderr,
        )
    return EXIT_FAILURE if diverged else EXIT_OK


def check_compare_size(jobs: int) -> None:
    """Refuse a comparison of more runs than :data:`genfuzz.limits.COMPARE_JOBS`."""
    from . import limits

    if jobs > limits.COMPARE_JOBS.value():
        raise ConfigError(
            "compare",
            jobs,
            "",
            message=f"a comparison of {jobs} runs exceeds the {limits.COMPARE_JOBS.hint()}",
        )


class JobProgress:
    """One progress display for a set of jobs: a bar on a terminal, else a line per job."""

    def __init__(self, stream: TextIO, total: int, width: int = 30) -> None:
        self.stream = stream
        self.total = total
        self.width = width
        self.count = 0
        self.tty = stream.isatty()
        self.start = time.perf_counter()

    def __call__(self, index: int, job: Any, row: dict) -> None:
        self.count += 1
        what = f"{row['robot']} {row['scenario']} {row['controller']}"
        elapsed = time.perf_counter() - self.start
        if self.tty:
            done = int(self.width * self.count / self.total)
            bar = "#" * done + "." * (self.width - done)
            self.stream.write(
                f"\r[{bar}] {self.count}/{self.total} {elapsed:6.1f} s  {what:<40.40}"
            )
            if self.count == self.total:
                self.stream.write("\n")
        else:
            self.stream.write(f"[{self.count}/{self.total}] {what} ({row['wall_s']:.1f} s)\n")
        self.stream.flush()


def cmd_replay(args: argparse.Namespace) -> int:
    """``genfuzz replay``."""
    from .viz import load_run, write_replay

    robot, results = load_run(args.run_dir)
    print(f"wrote replay {write_replay(robot, results, args.html)}")
    return EXIT_OK


@contextmanager
def _one_line_warnings() -> Iterator[None]:
    """Show genfuzz's viewer warnings as ``genfuzz: warning: …`` lines."""
    from .exceptions import VizWarning

    original = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):  # type: ignore[no-untyped-def]
        if issubclass(category, VizWarning):
            print(f"genfuzz: warning: {message}", file=sys.stderr)
        else:
            original(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


def cmd_robots(args: argparse.Namespace) -> int:
    """``genfuzz robots``."""
    from .robots import CATALOGUE

    width = max(len(name) for name in CATALOGUE)
    for name in sorted(CATALOGUE):
        print(f"{name:<{width}}  {CATALOGUE[name].description}")
    return EXIT_OK


def cmd_info(args: argparse.Namespace) -> int:
    """``genfuzz info``."""
    from .info import describe

    print(describe(_load(args)))
    return EXIT_OK


def cmd_make_arm(args: argparse.Namespace) -> int:
    """``genfuzz make-arm``."""
    from .robots import planar

    n = args.n
    lengths = args.lengths * n if len(args.lengths) == 1 else args.lengths
    masses = args.masses * n if len(args.masses) == 1 else args.masses
    path = planar(n, lengths, masses, path=args.out)
    print(f"wrote {path} ({n} links)")
    return EXIT_OK


def cmd_bench(args: argparse.Namespace) -> int:
    """``genfuzz bench``."""
    from .bench import format_bench, run_bench, write_bench

    if args.repeats is not None and args.repeats < 1:
        raise ConfigError("--repeats", args.repeats, "must be >= 1")
    report = run_bench(quick=args.quick, repeats=args.repeats)
    print(format_bench(report))
    if args.out is not None:
        print(f"wrote {write_bench(args.out, report)}")
    return EXIT_OK
