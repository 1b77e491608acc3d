"""A controller of your own on genfuzz's ``step`` protocol.
========================================================

Subclass :class:`genfuzz.Controller` and implement ``compute``: the base
checks the inputs and hands you the tracking error e = q − q_d, its
derivative and its integral. Here: a model-free PID with gravity-free
feedforward, run on the paper's arm and compared with the fuzzy controller.

    python examples/custom_controller.py [--duration 20]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import genfuzz

ROBOT = Path(__file__).resolve().parents[1] / "robots" / "twolink.urdf"


class PID(genfuzz.Controller):
    """τ = −K_p e − K_d ė − K_i ∫e, knowing nothing of the arm."""

    name = "pid"

    def __init__(self, n: int, kp: float = 400.0, kd: float = 60.0, ki: float = 200.0) -> None:
        super().__init__(n)
        self.kp, self.kd, self.ki = kp, kd, ki

    def compute(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        ddq_des: np.ndarray,
        err: genfuzz.TrackingError,
        dt: float,
    ) -> np.ndarray:
        return -self.kp * err.e - self.kd * err.de - self.ki * err.ie


def main(duration: float) -> None:
    scenario = genfuzz.paper_scenario().with_(duration=duration)
    robot = genfuzz.Robot.from_urdf(ROBOT, gravity=scenario.gravity)
    for controller in (PID(robot.n), genfuzz.paper_controller()):
        result = genfuzz.simulate_scenario(robot, controller, scenario)
        m = genfuzz.compute_metrics(result, scenario.tail_s)
        print(
            f"{controller.name:>8}: tail RMS error "
            + ", ".join(f"{x:.4f}" for x in m.rms_error_tail)
            + f" rad, max |τ| {max(m.max_abs_tau):.1f} N·m"
        )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    main(parser.parse_args().duration)
