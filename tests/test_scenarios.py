"""Default and named scenarios (genfuzz/scenarios/)."""

from __future__ import annotations

import numpy as np
import pytest

from genfuzz import ConfigError, Drive, Robot, paper_scenario
from genfuzz.drive import typical_drive
from genfuzz.robots import load_robot
from genfuzz.scenarios import (
    SCENARIOS,
    arm_reference,
    arm_scenario,
    default_scenario,
    parse_scenarios,
    reference_torque,
    scenario_variant,
    tip_point,
)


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


def test_parse() -> None:
    assert parse_scenarios("all") == list(SCENARIOS)
    assert parse_scenarios("payload, friction") == ["payload", "friction"]


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            "wind",
            "unknown scenario 'wind'; scenarios: nominal, payload, friction, disturbance, "
            "realistic (or all)",
        ),
        ("", "--scenario names no scenario, got ''"),
        ("payload,payload", "--scenario names a scenario twice, got 'payload,payload'"),
    ],
)
def test_parse_errors(spec, message) -> None:
    with pytest.raises(ConfigError) as info:
        parse_scenarios(spec)
    assert str(info.value) == message


def test_variants_isolate_one_uncertainty(twolink: Robot) -> None:
    base = default_scenario(twolink)
    tau = reference_torque(twolink, base)
    ref = [base.reference(float(t)) for t in np.linspace(0, base.duration, 400)]
    peak = np.max([np.abs(twolink.inverse_dynamics(r.q, r.dq, r.ddq)) for r in ref], axis=0)
    np.testing.assert_allclose(tau, peak)
    nominal = scenario_variant(twolink, base, "nominal").uncertainty
    assert nominal.payloads == () and nominal.friction is None and nominal.disturbance is None
    payload = scenario_variant(twolink, base, "payload")
    assert payload.uncertainty.payloads == base.uncertainty.payloads
    assert payload.reference == base.reference and payload.duration == base.duration
    friction = scenario_variant(twolink, base, "friction").uncertainty.friction
    assert friction is not None
    np.testing.assert_allclose(friction.coulomb, 0.05 * tau)
    # peak reference speeds of Section 5: 1 and 0.8 rad/s
    np.testing.assert_allclose(friction.viscous * [1.0, 0.8], 0.05 * tau, rtol=1e-4)
    d = scenario_variant(twolink, base, "disturbance").uncertainty.disturbance
    assert d is not None
    np.testing.assert_allclose(d.amplitude, 0.1 * tau)
    assert scenario_variant(twolink, base, "disturbance").name == "disturbance"


def test_payload_needs_a_payload(twolink: Robot) -> None:
    base = scenario_variant(twolink, default_scenario(twolink), "nominal")
    with pytest.raises(ConfigError, match="scenario needs a base scenario with a payload"):
        scenario_variant(twolink, base, "payload")


def test_realistic_scenario(twolink) -> None:
    from genfuzz.scenarios import REALISTIC_ACTUATION, REALISTIC_SENSING

    base = paper_scenario()
    sc = scenario_variant(twolink, base, "realistic")
    assert sc.name == "realistic" and sc.uncertainty.payloads == base.uncertainty.payloads
    # The drive of a geared arm, which no controller is told of (issue 20, D23) ...
    drive = sc.uncertainty.drive
    assert drive is not None
    np.testing.assert_array_equal(drive.armature, typical_drive(twolink).armature)
    np.testing.assert_array_equal(drive.coulomb, typical_drive(twolink).coulomb)
    # ... and none beyond a drive the robot states.
    stated = twolink.with_drive(Drive(armature=0.1))
    assert scenario_variant(stated, base, "realistic").uncertainty.drive is None
    assert sc.sensing == REALISTIC_SENSING and sc.actuation == REALISTIC_ACTUATION
    assert REALISTIC_SENSING.counts_per_rev == 2**19 and REALISTIC_SENSING.velocity == "tracker"
    # 1 kHz: one sample measured late, one sample commanded late, 0.5 ms drive lag.
    assert (REALISTIC_SENSING.delay, REALISTIC_ACTUATION.delay) == (1, 1)
    assert REALISTIC_ACTUATION.time_constant == 0.5e-3


def test_typical_drive_is_sized_from_the_effort_limits() -> None:
    """Issue 20: the drive a geared arm typically has, from its effort limits (FR3's data)."""
    from genfuzz.drive import typical_drive

    panda = load_robot("panda")  # the FR3's limits: 87 N·m on joints 1–4, 12 on 5–7
    drive = typical_drive(panda)
    np.testing.assert_allclose(drive.armature, [0.196] * 4 + [0.073] * 3, atol=2e-3)
    np.testing.assert_allclose(drive.coulomb[:4], 1.137, rtol=0.02)
    np.testing.assert_allclose(drive.damping[:4], 0.21, rtol=0.02)


def test_a_gripper_s_fingers_do_not_carry_the_default_payload() -> None:
    """With the Panda's fingers kept, the payload rides on the hand and ctc no longer diverges.

    On panda_finger_joint1 (the last joint) the 2 kg pushed the light finger off
    by metres and computed torque diverged within 20 s.
    """
    from genfuzz import simulate_scenario
    from genfuzz.controllers.registry import CONTROLLERS

    robot = load_robot(str(load_robot("panda").urdf))
    scenario = default_scenario(robot, 20.0)
    assert robot.joint_names[scenario.uncertainty.payloads[0].joint] == "panda_joint7"
    result = simulate_scenario(robot, CONTROLLERS["ctc"](robot, scenario), scenario)
    assert not result.diverged
    assert np.max(np.abs(result.q[:, -1] - result.q_des[:, -1])) < 0.05  # the finger holds [m]
