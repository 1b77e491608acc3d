"""``genfuzz study`` and ``genfuzz tune``: their options and command functions.

:func:`add_commands` registers both on ``genfuzz``'s subcommand parser;
:func:`add_gains_option` and :func:`apply_gains` give ``run`` and ``compare``
their ``--gains FILE``.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any, TextIO

from ._args import EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_OK, command_line, integer, positive_int

if TYPE_CHECKING:  # pragma: no cover
    from ..config import Study


def add_commands(sub: Any) -> None:
    """Add ``study`` and ``tune`` to ``sub`` (``argparse`` subparsers)."""
    study = sub.add_parser("study", help="Monte Carlo study: controllers over sampled scenarios")
    study.add_argument("file", metavar="FILE", type=Path, help="study file (TOML with [study])")
    study.add_argument("--out", type=Path, required=True, help="study folder (rows.jsonl, …)")
    _add_scheduler(study)
    study.add_argument("--samples", type=positive_int, default=None, help="override the count")
    study.add_argument("--controller", default=None, help="comma-separated controllers")
    add_gains_option(study)
    study.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    study.add_argument("--quiet", action="store_true", help="no progress display")
    study.add_argument("--debug", action="store_true", help=argparse.SUPPRESS)
    study.set_defaults(func=cmd_study)

    tune = sub.add_parser("tune", help="tune a controller's gains on sampled scenarios (optuna)")
    tune.add_argument("robot", metavar="ROBOT", help="robot name or URDF file")
    tune.add_argument("--controller", required=True, help="the controller to tune")
    tune.add_argument("--trials", type=positive_int, default=40, help="optuna trials")
    tune.add_argument("--config", type=Path, default=None, help="study file of the samples")
    tune.add_argument(
        "--scenario", default=None, help="a named scenario the samples run in (e.g. realistic)"
    )
    tune.add_argument("--samples", type=positive_int, default=8, help="K samples per trial")
    tune.add_argument("--holdout", type=positive_int, default=40, help="held-out samples")
    tune.add_argument("--seed", type=integer, default=0, help="seed of the sampler (TPE)")
    tune.add_argument("--out", type=Path, default=None, help="folder (default genfuzz-out/tune-…)")
    _add_scheduler(tune)
    tune.add_argument("--quiet", action="store_true", help="no progress display")
    tune.add_argument("--debug", action="store_true", help=argparse.SUPPRESS)
    tune.set_defaults(func=cmd_tune)


def add_gains_option(parser: argparse.ArgumentParser) -> None:
    """``--gains FILE``: gains of ``genfuzz tune`` (or any [controllers.NAME] tables)."""
    parser.add_argument(
        "--gains", type=Path, default=None, help="gains file ([controllers.NAME] tables)"
    )


def apply_gains(args: argparse.Namespace, study: Study, names: Sequence[str]) -> Study:
    """``study`` with ``--gains`` over its gains for the controllers that run."""
    if getattr(args, "gains", None) is None:
        return study
    from ..studies.gains import load_gains, with_gains

    gains = load_gains(args.gains)
    for name in gains:
        if name not in names:
            print(f"note: --gains: {name} is not run, its gains are unused", file=sys.stderr)
    return with_gains(study, gains, names)


def _add_scheduler(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scheduler",
        default="local",
        help="local (a Dask LocalCluster, default), tcp://HOST:PORT (a running Dask "
        "scheduler), processes (a process pool) or serial",
    )
    parser.add_argument(
        "--workers", type=positive_int, default=None, help="local workers (default: all cores)"
    )


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt here, so it stops a study as Ctrl-C does."""

    def handler(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class RowProgress:
    """Progress of a study: a bar on a terminal, else a line every 5 % of the rows."""

    def __init__(self, stream: TextIO, label: str = "", width: int = 30) -> None:
        self.stream = stream
        self.label = label
        self.width = width
        self.tty = stream.isatty()
        self.start = time.perf_counter()
        self.last = -1

    def __call__(self, done: int, total: int, row: dict[str, Any]) -> None:
        elapsed = time.perf_counter() - self.start
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else 0.0
        what = f"{row['robot']} {row['controller']} #{row['sample']}"
        if self.tty:
            filled = int(self.width * done / total)
            bar = "#" * filled + "." * (self.width - filled)
            self.stream.write(
                f"\r{self.label}[{bar}] {done}/{total} {rate:5.2f} runs/s eta {eta:5.0f} s  "
                f"{what:<28.28}"
            )
            if done == total:
                self.stream.write("\n")
        else:
            step = max(1, total // 20)
            if done == total or done // step != self.last:
                self.last = done // step
                self.stream.write(
                    f"{self.label}[{done}/{total}] {what} ({rate:.2f} runs/s, eta {eta:.0f} s)\n"
                )
        self.stream.flush()


def cmd_study(args: argparse.Namespace) -> int:
    """``genfuzz study``."""
    from ..controllers.registry import parse_controllers
    from ..exceptions import ClusterError
    from ..studies.executor import check_scheduler, make_executor
    from ..studies.gains import load_gains
    from ..studies.spec import load_montecarlo
    from ..studies.study import check_study_folder, plan_study, run_study, study_files

    check_scheduler(args.scheduler)
    study = load_montecarlo(args.file)
    names = parse_controllers(args.controller) if args.controller else list(study.controllers)
    gains = {name: study.gains(name) for name in names}
    if study.gains_file:
        for name, g in load_gains(study.gains_file).items():
            if name in gains:
                gains[name].update(g)
    if args.gains is not None:
        for name, g in load_gains(args.gains).items():
            if name in gains:
                gains[name].update(g)
            else:
                print(f"note: --gains: {name} is not run, its gains are unused", file=sys.stderr)
    samples = range(args.samples if args.samples is not None else study.samples)
    plan = plan_study(study, controllers=names, samples=samples, gains=gains)
    check_study_folder(args.out, study_files(plan))
    progress = None if args.quiet else RowProgress(sys.stderr)
    with sigterm_as_interrupt():
        executor = make_executor(args.scheduler, args.workers)
        try:
            run = run_study(
                plan,
                args.out,
                executor,
                on_row=progress,
                figures=not args.no_figures,
                command=command_line(args),
                source_file=args.file,
            )
        except KeyboardInterrupt:
            _interrupted(args.out, len(plan.tasks))
            return EXIT_INTERRUPTED
        except ClusterError as exc:
            print(f"genfuzz: error: {exc}", file=sys.stderr)
            _interrupted(
                args.out,
                len(plan.tasks),
                "rerun the same command once the cluster is back (or with --scheduler local)",
            )
            return EXIT_FAILURE
        finally:
            executor.close()
    from ..studies.report import markdown_table

    print(markdown_table(run.stats))
    print(
        f"computed {run.computed} runs in {run.wall_s:.1f} s, reused {run.reused}; "
        f"wrote {len(run.files)} files to {args.out}"
    )
    return EXIT_OK


def _interrupted(out: Path, total: int, hint: str = "rerun the same command") -> None:
    from ..studies.store import ROWS, RowStore

    kept = len(RowStore(out)) if out.is_dir() else 0
    print(
        f"genfuzz: interrupted; {out / ROWS} keeps its finished rows ({kept} in the file, "
        f"{total} in this study): {hint} to compute only the missing ones",
        file=sys.stderr,
    )


def cmd_tune(args: argparse.Namespace) -> int:
    """``genfuzz tune``."""
    from ..studies.executor import check_scheduler, make_executor
    from ..studies.tune import check_tune, run_tune

    check_scheduler(args.scheduler)
    from ..report.folder import safe_folder_name

    default = safe_folder_name(f"tune-{Path(args.robot).stem}-{args.controller}")
    out = args.out or Path("genfuzz-out") / default
    check_tune(
        args.robot, args.controller, args.config, args.samples, args.seed, args.scenario
    )  # no cluster yet
    with sigterm_as_interrupt():
        executor = make_executor(args.scheduler, args.workers)
        try:
            report = run_tune(
                args.robot,
                args.controller,
                out,
                executor,
                trials=args.trials,
                samples=args.samples,
                holdout=args.holdout,
                seed=args.seed,
                config=args.config,
                progress=None if args.quiet else sys.stderr,
                command=command_line(args),
                scenario=args.scenario,
            )
        except KeyboardInterrupt:
            print(
                f"genfuzz: interrupted; {out} keeps the finished trials and rows: rerun the "
                "same command to continue",
                file=sys.stderr,
            )
            return EXIT_INTERRUPTED
        finally:
            executor.close()
    print(report.summary)
    print(f"wrote {report.gains_file} and {len(report.files)} files to {out}")
    return EXIT_OK
