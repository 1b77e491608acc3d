from __future__ import annotations

import numpy as np
import pytest

from genfuzz.robots import load_robot
from genfuzz.scenarios import arm_reference, arm_scenario, default_scenario, tip_point


@pytest.mark.parametrize("name", ["ur5", "panda", "kinova", "z1", "xarm7"])
def test_arm_reference_stays_inside_the_limits(name: str) -> None:
    robot = load_robot(name)
    ref = arm_reference(robot)
    lo, hi = ref.bounds(40.0)
    assert np.all(lo >= robot.lower) and np.all(hi <= robot.upper)
    dlo, dhi = ref.velocity_bounds(40.0)
    assert np.all(np.maximum(-dlo, dhi) <= robot.velocity_limit)
    np.testing.assert_allclose(ref(0.0).q, robot.home)
    np.testing.assert_allclose(ref(0.0).dq, 0.0)
    # Distinct phases: no two joints move in lockstep.
    assert len(set(np.round(ref.phase, 6))) == robot.n


def test_default_scenario_is_the_papers_for_twolink() -> None:
    assert default_scenario(load_robot("twolink")).name == "paper"
    assert default_scenario(load_robot("double_pendulum")).name == "arm"


def test_arm_scenario_payload_on_the_last_link() -> None:
    robot = load_robot("ur5")
    sc = arm_scenario(robot, 20.0)
    (payload,) = sc.uncertainty.payloads
    assert payload.joint == robot.n - 1
    assert payload.mass(0.0) == 0.0 and payload.mass(4.9) == 0.0
    assert payload.mass(20.0) == pytest.approx(2.04)
    np.testing.assert_allclose(payload.point, tip_point(robot))
    np.testing.assert_allclose(tip_point(robot), [0.0, 0.0823, 0.0])  # UR5 tool0
    assert sc.torque_limit == "urdf"
