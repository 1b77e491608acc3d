"""A loop the controller was not told of: designed with no sensing, run in ``realistic``.

Prints a Markdown table (docs/design.md and docs/deviations.md D24 quote it):
per arm, ``afismc-prior`` designed for the exact loop (no sensing given,
``LoopModel.ideal()``) and designed for ``realistic``, both run in the
``realistic`` loop: the total chattering as a multiple of computed torque's
on the same loop, and the worst joint's tail RMS error [rad]. ``--no-drive``
runs the loop alone (the plant without the drive no controller is told of).
Exits 1 if the design with no sensing chatters over 1.5× ctc's.

    python benchmarks/unknown_loop.py [--duration 20] [--robots ur5,panda,xarm7] [--no-drive]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

import numpy as np

from genfuzz.controllers.registry import CONTROLLERS
from genfuzz.exceptions import DivergenceError
from genfuzz.metrics import compute_metrics
from genfuzz.robots import load_robot
from genfuzz.scenarios import default_scenario, scenario_variant
from genfuzz.sim import simulate_scenario

#: Chattering at most this multiple of computed torque's on the same loop (issue 20).
CHATTER_RATIO = 1.5


def measure(name: str, duration: float, drive: bool) -> dict[str, tuple[float, float] | None]:
    """(chattering [N·m/s], worst tail [rad]) per design; None where it diverged."""
    robot = load_robot(name)
    ideal = default_scenario(robot, duration)
    real = scenario_variant(robot, ideal, "realistic")
    if not drive:
        real = real.with_(uncertainty=replace(real.uncertainty, drive=None))
    rows: dict[str, tuple[float, float] | None] = {}
    for label, controller, designed in (
        ("ctc", "ctc", real),
        ("not told", "afismc-prior", ideal),
        ("told", "afismc-prior", real),
    ):
        try:
            result = simulate_scenario(robot, CONTROLLERS[controller](robot, designed), real)
        except DivergenceError:
            rows[label] = None
            continue
        m = compute_metrics(result, tail_s=duration * real.tail_fraction)
        tail = max(np.inf if x is None else x for x in m.rms_error_tail)
        rows[label] = (float(np.sum(m.chattering)), float(tail))
    return rows


def main(argv: list[str] | None = None) -> int:
    """Print the table; 1 if a design with no sensing chatters over 1.5× ctc's or diverges."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--robots", default="ur5,panda,xarm7")
    parser.add_argument("--no-drive", action="store_true", help="the loop alone")
    args = parser.parse_args(argv)
    print("| arm | designed with no sensing | designed for `realistic` | ctc [N·m/s] |")
    print("|---|---|---|---|")
    failed = False
    for name in args.robots.split(","):
        rows = measure(name.strip(), args.duration, not args.no_drive)
        ctc = rows["ctc"]
        cells = []
        for label in ("not told", "told"):
            row = rows[label]
            if row is None or ctc is None:
                cells.append("diverged" if row is None else f"–, {row[1]:.4f}")
                failed |= label == "not told"
                continue
            ratio = row[0] / ctc[0]
            mark = " ✗" if ratio > CHATTER_RATIO else ""
            failed |= label == "not told" and ratio > CHATTER_RATIO
            cells.append(f"{ratio:.2f}×{mark}, {row[1]:.4f}")
        print(f"| {name} | {cells[0]} | {cells[1]} | {'–' if ctc is None else f'{ctc[0]:.1f}'} |")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
