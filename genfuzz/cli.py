"""The ``genfuzz`` command line.

Errors are one line on stderr, no traceback (``--debug`` shows it): exit code
2 for bad usage, 1 for failures, 130 when interrupted.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn, TextIO

from . import __version__
from .exceptions import ConfigError, DimensionError, GenfuzzError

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
    run.add_argument("robot", metavar="ROBOT", help="URDF file")
    run.add_argument(
        "--controller",
        default=None,
        help="comma-separated controllers (default: afismc,ctc)",
    )
    run.add_argument("--duration", type=_positive_float, default=None, help="simulated time [s]")
    run.add_argument("--dt", type=_positive_float, default=None, help="controller period [s]")
    run.add_argument("--out", type=Path, default=None, help="output folder")
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--debug", action="store_true", help=argparse.SUPPRESS)
    run.set_defaults(func=cmd_run)

    bench = sub.add_parser("bench", help="measure the performance figures on this machine")
    bench.add_argument("--quick", action="store_true", help="a subset that runs in seconds")
    bench.add_argument("--repeats", type=int, default=None, help="repeats per figure")
    bench.add_argument("--out", type=Path, default=None, help="write the figures as JSON")
    bench.add_argument("--debug", action="store_true", help=argparse.SUPPRESS)
    bench.set_defaults(func=cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("genfuzz: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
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


def cmd_run(args: argparse.Namespace) -> int:
    """``genfuzz run``."""
    from .robot import Robot
    from .runner import DEFAULT_CONTROLLERS, default_scenario, parse_controllers, run

    names = parse_controllers(args.controller or ",".join(DEFAULT_CONTROLLERS))
    robot = Robot.from_urdf(args.robot)
    scenario = default_scenario(robot)
    changes = {}
    if args.duration is not None:
        changes["duration"] = args.duration
    if args.dt is not None:
        changes["dt"] = args.dt
    if changes:
        scenario = scenario.with_(**changes)
    out = args.out or Path("genfuzz-out") / robot.name
    progress = None if args.quiet else ProgressBar(sys.stderr)
    report = run(robot, scenario, names, out, figures=not args.no_figures, progress=progress)
    print(format_table(report.summary))
    print(f"wrote {len(report.files)} files to {out}")
    for message in report.errors:
        print(f"genfuzz: error: {message}", file=sys.stderr)
    return EXIT_FAILURE if report.errors else EXIT_OK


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


def format_table(summary: dict) -> str:
    """The per-controller, per-joint table printed by ``genfuzz run``."""
    tail = summary["tail_s"]
    head = (
        f"{'controller':<14}{'joint':<14}{'rms e':>10}{'rms e tail':>12}{'max|e| tail':>13}"
        f"{'max|τ|':>10}{'wall':>8}"
    )
    units = f"{'':<28}{'[rad]':>10}{'[rad]':>12}{'[rad]':>13}{'[N·m]':>10}{'[s]':>8}"
    lines = [
        f"{summary['robot']['name']}: {summary['duration_s']:g} s at dt = "
        f"{summary['dt_s']:g} s, tail = last {tail:g} s",
        head,
        units,
    ]
    for name, m in summary["controllers"].items():
        for j, joint in enumerate(summary["robot"]["joint_names"]):
            wall = f"{m['wall_s']:8.2f}" if j == 0 else " " * 8
            lines.append(
                f"{name if j == 0 else '':<14}{joint:<14}{_num(m['rms_error'][j]):>10}"
                f"{_num(m['rms_error_tail'][j]):>12}{_num(m['max_abs_error_tail'][j]):>13}"
                f"{_num(m['max_abs_tau'][j], 1):>10}{wall}"
            )
        if m["diverged"]:
            lines.append(f"{'':<14}DIVERGED: {m['message']}")
    return "\n".join(lines)


def _num(x: float | None, digits: int = 4) -> str:
    if x is None or x != x:
        return "—"
    if digits == 1:
        return f"{x:.1f}"
    return f"{x:.4f}" if abs(x) >= 1e-3 else f"{x:.2e}"
