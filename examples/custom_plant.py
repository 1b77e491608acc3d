"""A plant of your own in genfuzz's closed loop: here, an arm with elastic joints.
===============================================================================

Subclass :class:`genfuzz.Plant` (``reset``, ``advance`` and the true state
``q``, ``dq``, ``t``) and give it to ``simulate(..., plant=...)``: the loop,
the sensing, the actuation and the recording are genfuzz's, the dynamics
yours. The same protocol fits a hardware driver (``advance`` sends the
torque, waits a period and reads the encoders) or another simulator.

The plant here is Spong's flexible-joint arm: each motor (rotor inertia B
behind the gearbox) drives its link through a torsion spring K,

    M(q) q̈ + C(q, q̇) q̇ + G(q) = τ_s,    B θ̈ + τ_s = τ,    τ_s = K (θ − q) + D (θ̇ − q̇),

the link side on Pinocchio's ABA, integrated by semi-implicit Euler with
substeps. The controllers are told nothing about the springs.

    python examples/custom_plant.py [--duration 20] [--stiffness 20000]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import genfuzz

ROBOT = Path(__file__).resolve().parents[1] / "robots" / "twolink.urdf"


class FlexibleJointPlant(genfuzz.Plant):
    """Links on Pinocchio, each driven by a rotor B [kg·m²] through a spring K [N·m/rad].

    The transmission's damping D [N·m·s/rad] gives the spring-rotor mode a
    damping ratio ``zeta``.
    """

    def __init__(
        self,
        robot: genfuzz.Robot,
        stiffness: float,
        rotor: float = 0.01,
        zeta: float = 0.2,
        substeps: int = 10,
    ) -> None:
        self.robot = robot
        self.n = robot.n
        self.joint_names = robot.joint_names
        self.k, self.b, self.substeps = stiffness, rotor, substeps
        self.d = 2.0 * zeta * np.sqrt(stiffness * rotor)

    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        g = self.robot.gravity(q0)
        self._q, self._dq = np.array(q0, float), np.array(dq0, float)
        self._theta = self._q + g / self.k  # springs wound to hold the arm still
        self._dtheta = self._dq.copy()
        self._t = 0.0

    def advance(self, tau: np.ndarray, dt: float) -> None:
        h = dt / self.substeps
        for _ in range(self.substeps):
            spring = self.k * (self._theta - self._q) + self.d * (self._dtheta - self._dq)  # [N·m]
            ddq = self.robot.forward_dynamics(self._q, self._dq, spring)
            ddtheta = (tau - spring) / self.b
            self._dq = self._dq + h * ddq
            self._q = self._q + h * self._dq
            self._dtheta = self._dtheta + h * ddtheta
            self._theta = self._theta + h * self._dtheta
        self._t += dt

    @property
    def q(self) -> np.ndarray:
        return self._q

    @property
    def dq(self) -> np.ndarray:
        return self._dq

    @property
    def t(self) -> float:
        return self._t


def main(duration: float, stiffness: float) -> None:
    scenario = genfuzz.paper_scenario(payload=False).with_(duration=duration)
    robot = genfuzz.Robot.from_urdf(ROBOT, gravity=scenario.gravity)
    controllers = (genfuzz.paper_controller(), genfuzz.paper_computed_torque(robot))
    for controller in controllers:
        for plant in (None, FlexibleJointPlant(robot, stiffness)):
            where = "rigid arm" if plant is None else f"elastic joints, K = {stiffness:g} N·m/rad"
            try:
                result = genfuzz.simulate_scenario(robot, controller, scenario, plant=plant)
            except genfuzz.DivergenceError as exc:
                print(f"{controller.name:>7} on the {where:<34}: {exc}")
                continue
            m = genfuzz.compute_metrics(result, scenario.tail_s)
            print(
                f"{controller.name:>7} on the {where:<34}: tail RMS "
                + ", ".join(f"{x:.4f}" for x in m.rms_error_tail)
                + f" rad, chattering {max(m.chattering):.0f} N·m/s"
            )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--stiffness", type=float, default=20000.0)
    args = parser.parse_args()
    main(args.duration, args.stiffness)
