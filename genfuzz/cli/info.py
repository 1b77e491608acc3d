"""``genfuzz robots``, ``genfuzz info`` and ``genfuzz make-arm``: the robots."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ._args import EXIT_OK, add_lock, float_list, load_robot_arg, positive_int


def add_parsers(sub: Any) -> None:
    """Add ``robots``, ``info`` and ``make-arm`` to ``sub`` (``argparse`` subparsers)."""
    robots = sub.add_parser("robots", help="list the robots known by name")
    robots.set_defaults(func=cmd_robots)

    info = sub.add_parser("info", help="joints, fuzzy systems and default scenario of a robot")
    info.add_argument("robot", metavar="ROBOT", help="robot name or URDF file")
    add_lock(info)
    info.set_defaults(func=cmd_info)

    make_arm = sub.add_parser("make-arm", help="write a planar N-link arm URDF")
    make_arm.add_argument("n", metavar="N", type=positive_int, help="number of links")
    make_arm.add_argument("--out", type=Path, required=True, help="URDF file to write")
    make_arm.add_argument(
        "--lengths", type=float_list, default=[0.5], help="link lengths [m], comma-separated"
    )
    make_arm.add_argument(
        "--masses", type=float_list, default=[1.0], help="tip masses [kg], comma-separated"
    )
    make_arm.set_defaults(func=cmd_make_arm)


def cmd_robots(args: argparse.Namespace) -> int:
    """``genfuzz robots``."""
    from ..robots import CATALOGUE

    width = max(len(name) for name in CATALOGUE)
    for name in sorted(CATALOGUE):
        print(f"{name:<{width}}  {CATALOGUE[name].description}")
    return EXIT_OK


def cmd_info(args: argparse.Namespace) -> int:
    """``genfuzz info``."""
    from ..info import describe

    print(describe(load_robot_arg(args)))
    return EXIT_OK


def cmd_make_arm(args: argparse.Namespace) -> int:
    """``genfuzz make-arm``."""
    from ..robots import planar

    n = args.n
    lengths = args.lengths * n if len(args.lengths) == 1 else args.lengths
    masses = args.masses * n if len(args.masses) == 1 else args.masses
    path = planar(n, lengths, masses, path=args.out)
    print(f"wrote {path} ({n} links)")
    return EXIT_OK
