"""``genfuzz compare``: controllers × scenarios × robots, side by side."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError
from ._args import (
    EXIT_FAILURE,
    EXIT_OK,
    add_lock,
    command_line,
    copy_config,
    integer,
    load_study_arg,
    positive_float,
    scenario_names,
    with_selection,
)
from ._progress import JobProgress
from .study import add_gains_option, apply_gains


def add_parser(sub: Any) -> None:
    """Add ``compare`` to ``sub`` (``argparse`` subparsers)."""
    cmp = sub.add_parser("compare", help="controllers × scenarios × robots, side by side")
    cmp.add_argument("robots", metavar="ROBOT", nargs="*", help="URDF files or robot names")
    cmp.add_argument("--controller", default=None, help="comma-separated controllers, or all")
    cmp.add_argument("--scenario", default=None, help="comma-separated scenarios, or all")
    cmp.add_argument("--config", type=Path, default=None, help="study file (TOML)")
    cmp.add_argument("--duration", type=positive_float, default=None, help="simulated time [s]")
    cmp.add_argument("--dt", type=positive_float, default=None, help="controller period [s]")
    cmp.add_argument(
        "--jobs", type=integer, default=None, help="worker processes (default: all cores)"
    )
    add_lock(cmp)
    cmp.add_argument("--out", type=Path, default=Path("genfuzz-out/compare"), help="output folder")
    cmp.add_argument("--markdown", type=Path, default=None, help="also write the report here")
    cmp.add_argument("--no-figures", action="store_true", help="skip the bar chart")
    cmp.add_argument("--quiet", action="store_true", help="no progress display")
    add_gains_option(cmp)
    cmp.set_defaults(func=cmd_compare)


def cmd_compare(args: argparse.Namespace) -> int:
    """``genfuzz compare``."""
    from ..compare import _robot, check_jobs, compare, make_jobs, markdown_table, write_outputs
    from ..config import ConfigRobot
    from ..controllers.registry import CONTROLLERS, parse_controllers
    from ..report.folder import check_output_folder, output_lock, record_written
    from ..runner import check_run
    from ..studies.executor import LocalProcessExecutor, SerialExecutor

    study = load_study_arg(args)
    given = [ConfigRobot(r) for r in args.robots]
    robots = [with_selection(args, r) for r in given or study.robots]
    if not robots:
        raise ConfigError("ROBOT", 0, "", message="compare needs a robot: ROBOT... or --config")
    names = parse_controllers(args.controller or list(study.controllers) or list(CONTROLLERS))
    scenarios = scenario_names(args, study)
    study = apply_gains(args, study, names)
    jobs = make_jobs(robots, scenarios, names, study)
    check_compare_size(len(jobs))
    check_jobs(jobs)
    if args.jobs is not None and args.jobs < 1:
        raise ConfigError("--jobs", args.jobs, "must be >= 1")
    for spec, name in dict.fromkeys((j.robot, j.scenario) for j in jobs):
        robot = _robot(spec)  # loaded once by check_jobs
        check_run(robot, study.scenario(robot, name))  # before any worker allocates
    check_output_folder(args.out, marker="compare.json")
    executor = SerialExecutor() if args.jobs == 1 else LocalProcessExecutor(args.jobs)
    display = None if args.quiet else JobProgress(sys.stderr, len(jobs))
    rows = compare(jobs, executor, display)
    command = command_line(args)
    with output_lock(args.out):
        files = write_outputs(
            rows, args.out, command=command, figure=not args.no_figures, markdown=args.markdown
        )
        record_written(args.out, [f.name for f in files if Path(f).parent == args.out])
    copy_config(args, args.out)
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
    from .. import limits

    limits.check_count(limits.COMPARE_JOBS, jobs, "compare", f"a comparison of {jobs} runs exceeds")
