"""The ``genfuzz`` command line: one module per command, each ``add_parser`` and ``cmd_*``.

Errors are one line on stderr, no traceback (``genfuzz --debug …`` shows it):
exit code 2 for bad usage, 1 for failures, 128 + the signal's number when
interrupted (130 for Ctrl-C, 143 for SIGTERM), after writing what was simulated.
"""

from __future__ import annotations

import argparse
import functools
import sys
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import NoReturn

from .._version import __version__
from ..exceptions import ConfigError, DimensionError, GenfuzzError
from . import bench, compare, info, replay, run, study
from ._args import EXIT_FAILURE, EXIT_USAGE

__all__ = ["build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        self.exit(EXIT_USAGE, f"genfuzz: error: {message}\n")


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
    run.add_parser(sub)
    compare.add_parser(sub)
    study.add_commands(sub)
    replay.add_parser(sub)
    info.add_parsers(sub)
    bench.add_parser(sub)
    return parser


@functools.lru_cache(maxsize=1)
def _parser() -> argparse.ArgumentParser:
    """:func:`build_parser`'s parser, built once per process (parsing does not change it)."""
    return build_parser()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    from .._process import interrupted_exit_code, sigterm_interrupts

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


@contextmanager
def _one_line_warnings() -> Iterator[None]:
    """Show genfuzz's viewer and plant warnings as ``genfuzz: warning: …`` lines."""
    from ..exceptions import PlantWarning, VizWarning

    original = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):  # type: ignore[no-untyped-def]
        if issubclass(category, (VizWarning, PlantWarning)):
            print(f"genfuzz: warning: {message}", file=sys.stderr)
        else:
            original(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield
