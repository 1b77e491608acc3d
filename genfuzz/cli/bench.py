"""``genfuzz bench``: the performance figures on this machine."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError
from ._args import EXIT_OK, integer


def add_parser(sub: Any) -> None:
    """Add ``bench`` to ``sub`` (``argparse`` subparsers)."""
    bench = sub.add_parser("bench", help="measure the performance figures on this machine")
    bench.add_argument("--quick", action="store_true", help="a subset that runs in seconds")
    bench.add_argument("--repeats", type=integer, default=None, help="repeats per figure")
    bench.add_argument("--out", type=Path, default=None, help="write the figures as JSON")
    bench.set_defaults(func=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    """``genfuzz bench``."""
    from ..bench import format_bench, run_bench, write_bench

    if args.repeats is not None and args.repeats < 1:
        raise ConfigError("--repeats", args.repeats, "must be >= 1")
    report = run_bench(quick=args.quick, repeats=args.repeats)
    print(format_bench(report))
    if args.out is not None:
        print(f"wrote {write_bench(args.out, report)}")
    return EXIT_OK
