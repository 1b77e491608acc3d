"""Watch an arm in the browser while it learns, then keep a replay of it.
======================================================================

Runs the fuzzy controller and computed torque on a robot (by name or URDF)
and writes a self-contained HTML replay of both, side by side. With
``--live`` it also starts a meshcat viewer on 127.0.0.1 and animates each run
in real time while it is computed (open the printed URL).

    python examples/see_it.py [--robot ur5] [--duration 10] [--live] [--html replay.html]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import genfuzz
import genfuzz.viz
from genfuzz.controllers.registry import CONTROLLERS
from genfuzz.robots import load_robot
from genfuzz.scenarios import default_scenario


def main(robot_name: str, duration: float, live: bool, html: Path) -> None:
    robot = load_robot(robot_name)
    scenario = default_scenario(robot).with_(duration=duration)
    robot = robot.with_gravity(scenario.gravity)
    viewer = genfuzz.viz.LiveViewer(robot) if live else None
    if viewer is not None:
        print(f"open {viewer.url}", flush=True)
    results = []
    for name in ("afismc", "ctc"):
        result = genfuzz.simulate(
            robot,
            CONTROLLERS[name](robot, scenario),
            scenario.reference,
            scenario.duration,
            dt=scenario.dt,
            q0=scenario.q0,
            uncertainty=scenario.uncertainty,
            torque_limit=scenario.torque_limit,
            observer=viewer.observer(name) if viewer else None,
            name=name,
        )
        m = genfuzz.compute_metrics(result, scenario.tail_s)
        print(f"{name:>8}: tail RMS error " + ", ".join(f"{x:.4f}" for x in m.rms_error_tail))
        results.append(result)
    print(f"wrote {genfuzz.viz.write_replay(robot, results, html)}")
    if viewer is not None:
        viewer.wait()  # until the browser has been shown every frame
        viewer.close()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="twolink", help="robot name or URDF file")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    parser.add_argument("--live", action="store_true", help="animate in the browser as it runs")
    parser.add_argument("--html", type=Path, default=Path("replay.html"), help="replay file")
    args = parser.parse_args()
    main(args.robot, args.duration, args.live, args.html)
