"""Section 5 of Ho, Wong & Rad (2007) through the Python API.
==========================================================

The two-link arm tracks q_d1 = sin t, q_d2 = 0.8 cos t under the
pick-and-place payload, with the paper's fuzzy controller and computed torque.

    python examples/paper_section5.py [--duration 60] [--out DIR]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import genfuzz
from genfuzz.report import error_comparison_figure

ROBOT = Path(__file__).resolve().parents[1] / "robots" / "twolink.urdf"


def main(duration: float, out: Path) -> None:
    scenario = genfuzz.paper_scenario().with_(duration=duration)
    robot = genfuzz.Robot.from_urdf(ROBOT, gravity=scenario.gravity)
    results = []
    for controller in (genfuzz.paper_controller(), genfuzz.paper_computed_torque(robot)):
        result = genfuzz.simulate_scenario(robot, controller, scenario)
        metrics = genfuzz.compute_metrics(result, scenario.tail_s)
        tail = ", ".join(f"{x:.4f}" for x in metrics.rms_error_tail)
        print(f"{controller.name:>8}: RMS error over the last {scenario.tail_s:g} s = [{tail}] rad")
        results.append(result)
    out.mkdir(parents=True, exist_ok=True)
    print("wrote", error_comparison_figure(results, out / "paper_section5_errors.png"))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--out", type=Path, default=Path("genfuzz-out/examples"))
    args = parser.parse_args()
    main(args.duration, args.out)
