"""Default scenarios: the paper's for its arm, and one for any arm.

The default for an arbitrary arm (:func:`arm_scenario`):

- **Reference**: per-joint sinusoids around the robot's home configuration,
  ω = 1 rad/s, phases 2πi/n (distinct, so the joints do not move in
  lockstep), starting at rest through a 2 s smooth ramp. Amplitude
  A_i = min(0.5 rad, 40 % of the distance from home to the nearer position
  limit, half the velocity limit / ω).
- **Payload**: a pick and place on the last link, as in the paper: a point
  mass of 12 % of the arm's moving mass (2.0 kg on a UR5 or a Panda) at the
  tip frame of the last joint, picked up between 25 % and 25 % + 0.5 s of the
  run and held to the end. No controller is told.
- **Torque saturation** at the URDF effort limits (joints whose URDF limit is
  0 or missing are unsaturated, see :class:`~genfuzz.robot.JointInfo`).
"""

from __future__ import annotations

import numpy as np

from .paper import paper_scenario
from .reference import Reference, Sinusoid
from .robot import Robot
from .scenario import Scenario
from .uncertainty import Payload, Uncertainty

#: Default duration of an arm scenario [s].
ARM_DURATION = 30.0
#: Payload as a fraction of the arm's moving mass.
PAYLOAD_FRACTION = 0.12
#: Largest reference amplitude [rad].
MAX_AMPLITUDE = 0.5
#: Reference angular frequency [rad/s].
OMEGA = 1.0
#: Smooth start [s].
RAMP = 2.0


def arm_reference(robot: Robot, omega: float = OMEGA, ramp: float = RAMP) -> Sinusoid:
    """Sinusoids around ``robot.home`` inside the position and velocity limits."""
    n = robot.n
    home = robot.home
    room = np.minimum(home - robot.lower, robot.upper - home)  # inf for continuous
    amplitude = np.minimum(MAX_AMPLITUDE, 0.4 * room)
    amplitude = np.minimum(amplitude, 0.5 * robot.velocity_limit / omega)
    amplitude = np.maximum(amplitude, 0.0)
    phase = 2.0 * np.pi * np.arange(n) / n
    return Sinusoid(amplitude=amplitude, omega=omega, phase=phase, offset=home, ramp=ramp)


def tip_point(robot: Robot) -> np.ndarray:
    """The tip of the last joint's body, in that joint's frame [m], shape (3,).

    The frame attached to the last joint farthest from it (e.g. a UR's
    ``tool0``, the Panda's hand TCP when its fingers are locked).
    """
    last = robot.joints[-1].index
    best = np.zeros(3)
    for frame in robot.model.frames:
        if frame.parentJoint == last:
            p = np.array(frame.placement.translation)
            if np.linalg.norm(p) > np.linalg.norm(best):
                best = p
    if not np.any(best):
        com = np.array(robot.model.inertias[last].lever)
        best = com
    return best


def pick_and_place_payload(robot: Robot, duration: float) -> Payload:
    """The default payload of :func:`arm_scenario`."""
    mass = round(PAYLOAD_FRACTION * robot.total_mass(), 2)
    t0 = 0.25 * duration
    return Payload(
        robot.n - 1, times=(0.0, t0, t0 + 0.5), masses=(0.0, 0.0, mass), point=tip_point(robot)
    )


def arm_scenario(
    robot: Robot,
    duration: float = ARM_DURATION,
    *,
    reference: Reference | None = None,
    payload: bool = True,
) -> Scenario:
    """The default scenario for any arm (see the module docstring)."""
    reference = reference or arm_reference(robot)
    ref0 = reference(0.0)
    return Scenario(
        name="arm",
        reference=reference,
        duration=duration,
        q0=ref0.q,
        dq0=ref0.dq,
        uncertainty=Uncertainty(
            payloads=(pick_and_place_payload(robot, duration),) if payload else ()
        ),
        dt=1e-3,
        tail_fraction=1.0 / 3.0,
        gravity=None,
        torque_limit="urdf",
    )


def is_paper_arm(robot: Robot) -> bool:
    """Whether ``robot`` is the paper's two-link arm (robots/twolink.urdf)."""
    return robot.name == "twolink" and robot.n == 2


def default_scenario(robot: Robot) -> Scenario:
    """Section 5 for the paper's arm; :func:`arm_scenario` for any other."""
    if is_paper_arm(robot):
        return paper_scenario()
    return arm_scenario(robot)


__all__ = [
    "arm_reference",
    "arm_scenario",
    "default_scenario",
    "is_paper_arm",
    "pick_and_place_payload",
    "tip_point",
]
