"""``genfuzz replay``: the HTML replay of a finished run."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ._args import EXIT_OK


def add_parser(sub: Any) -> None:
    """Add ``replay`` to ``sub`` (``argparse`` subparsers)."""
    replay = sub.add_parser("replay", help="write the HTML replay of a finished run")
    replay.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="output folder of a run")
    replay.add_argument("--html", type=Path, required=True, help="HTML file to write")
    replay.set_defaults(func=cmd_replay)


def cmd_replay(args: argparse.Namespace) -> int:
    """``genfuzz replay``."""
    from ..viz import load_run, write_replay

    robot, results = load_run(args.run_dir)
    print(f"wrote replay {write_replay(robot, results, args.html)}")
    return EXIT_OK
