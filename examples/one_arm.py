"""One arm out of a bigger robot: TALOS's left arm, the rest held at home.
=======================================================================

``joints=`` keeps the joints matching shell-style patterns and locks every
other one at the robot's home (TALOS: its "half_sitting" pose), so the
controller sees a 7-joint fixed-base arm. The same on the command line:
``genfuzz run talos --joints 'arm_left_*'``.

    python examples/one_arm.py [--duration 20]
"""

from __future__ import annotations

import argparse

import genfuzz
from genfuzz.scenarios import arm_scenario


def main(duration: float) -> None:
    robot = genfuzz.load_robot("talos", joints=["arm_left_*"])
    print(f"{robot.name}: n = {robot.n} ({', '.join(robot.joint_names)})")
    print(f"{len(robot.locked)} joints locked, e.g. leg_left_4_joint at "
          f"{robot.locked['leg_left_4_joint']:.3f} rad")  # fmt: skip
    scenario = arm_scenario(robot, duration)
    for controller in (
        genfuzz.paper_computed_torque(robot),  # what `genfuzz run` calls ctc
        genfuzz.AdaptiveFuzzyISMC.for_robot(robot, scenario.reference, duration, prior=True),
    ):
        result = genfuzz.simulate_scenario(robot, controller, scenario)
        m = genfuzz.compute_metrics(result, scenario.tail_s)
        print(
            f"{controller.name:>13}: worst tail RMS error {max(m.rms_error_tail):.4f} rad, "
            f"max |τ| {max(m.max_abs_tau):.1f} N·m"
        )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    main(parser.parse_args().duration)
