"""genfuzz.drive: the drive's values, where it lives, and both plants applying it alike."""

from __future__ import annotations

from copy import deepcopy

import numpy as np
import pytest
import tomllib

from genfuzz import ConfigError, DimensionError, Drive, Uncertainty
from genfuzz.config import parse_study
from genfuzz.drive import parse_drive
from genfuzz.plants import MuJoCoPlant, PinocchioPlant
from genfuzz.robots import load_robot

ARMATURE = [0.4, 0.4, 0.3, 0.1, 0.1, 0.1]  # [kg·m²], a geared UR5's order of magnitude


def test_drive_values_are_checked_where_they_are_made() -> None:
    d = Drive(armature=0.1, damping=[0.0, 0.5], coulomb=0.0)
    assert d.armature == 0.1 and list(d.damping) == [0.0, 0.5] and not d.zero
    assert Drive().zero and Drive().describe() == "none"
    per = d.per_joint(2)
    assert list(per.armature) == [0.1, 0.1] and list(per.coulomb) == [0.0, 0.0]
    with pytest.raises(DimensionError, match=r"^drive damping must have shape \(3,\), got \(2,\)$"):
        d.per_joint(3)
    with pytest.raises(ConfigError, match=r"^drive armature must be >= 0, got -1$"):
        Drive(armature=-1)
    with pytest.raises(ConfigError, match=r"^drive coulomb must be a number >= 0 or a list"):
        Drive(coulomb=True)
    with pytest.raises(ConfigError, match=r"^drive damping must be finite"):
        Drive(damping=float("inf"))
    total = Drive(armature=0.1) + Drive(armature=[0.1, 0.2], coulomb=1.0)
    assert list(total.armature) == [0.2, pytest.approx(0.3)] and total.coulomb == 1.0
    assert np.allclose(
        Drive(damping=2.0, coulomb=1.0).torque(np.array([0.5, -1.0, 0.0])), [2, -3, 0]
    )
    with pytest.raises(ConfigError, match=r"^robot\.drive: unknown key 'inertia'; keys: armature"):
        parse_drive({"inertia": 1.0})


def test_a_stated_drive_is_in_the_robot_s_model() -> None:
    ur5 = load_robot("ur5")
    driven = load_robot("ur5", drive=Drive(armature=ARMATURE, damping=0.2, coulomb=1.5))
    q = ur5.home
    # CRBA, RNEA and ABA all carry diag(I_a): the nominal model of every controller has it.
    assert np.allclose(driven.mass_matrix(q) - ur5.mass_matrix(q), np.diag(ARMATURE), atol=1e-12)
    ddq = np.linspace(-1.0, 1.0, 6)
    extra = driven.inverse_dynamics(q, 0 * q, ddq) - ur5.inverse_dynamics(q, 0 * q, ddq)
    assert np.allclose(extra, np.array(ARMATURE) * ddq, atol=1e-12)
    assert np.allclose(
        driven.forward_dynamics(q, 0 * q, driven.inverse_dynamics(q, 0 * q, ddq)), ddq
    )
    assert ur5.drive.zero and np.all(ur5.model.armature == 0)  # the original is untouched
    for copy in (driven.copy(), driven.with_gravity(3.0)):
        assert np.allclose(copy.model.armature, ARMATURE) and list(copy.drive.coulomb) == [1.5] * 6


@pytest.mark.parametrize("where", ["stated", "unstated"])
def test_both_plants_integrate_the_drive_alike(where: str) -> None:
    ur5 = load_robot("ur5")
    drive = Drive(armature=ARMATURE, damping=0.5)
    robot, unc = (
        (ur5.with_drive(drive), None) if where == "stated" else (ur5, Uncertainty(drive=drive))
    )
    plants = [PinocchioPlant(robot, unc), MuJoCoPlant(robot, unc), PinocchioPlant(ur5)]
    q0 = ur5.home + 0.3
    for p in plants:
        p.reset(q0, np.zeros(6))
    for _ in range(1000):  # a free swing, 1 s at 1 kHz, RK4 in both engines
        for p in plants:
            p.advance(np.zeros(6), 1e-3)
    pin_, mj, bare = plants
    assert np.abs(pin_.q - mj.q).max() < 1e-9
    assert np.abs(pin_.q - bare.q).max() > 0.1  # the drive changes the swing


def test_the_plant_s_friction_is_the_drive_s_plus_the_uncertainty_s() -> None:
    ur5 = load_robot("ur5")
    stated = ur5.with_drive(Drive(damping=0.2, coulomb=1.0))
    plant = PinocchioPlant(stated, Uncertainty(drive=Drive(coulomb=0.5, armature=0.05)))
    assert np.allclose(plant.robot.model.armature, 0.05)
    q, dq, tau = ur5.home, np.array([1.0, -1.0, 0.5, 0.0, 2.0, -0.1]), np.zeros(6)
    friction = 0.2 * dq + 1.5 * np.sign(dq)
    expected = plant.robot.forward_dynamics(q, dq, tau - friction)
    assert np.allclose(plant.acceleration(0.0, q, dq, tau), expected)


def test_robot_drive_in_a_study_file() -> None:
    text = """
[robot]
source = "ur5"
[robot.drive]
armature = [0.4, 0.4, 0.3, 0.1, 0.1, 0.1]
damping = 0.2
coulomb = 1.5
"""
    robot = parse_study(tomllib.loads(text)).robots[0].load()
    assert np.allclose(robot.model.armature, ARMATURE) and np.all(robot.drive.damping == 0.2)
    short = parse_study(tomllib.loads(text.replace("[0.4, 0.4, 0.3, 0.1, 0.1, 0.1]", "[0.4, 0.4]")))
    with pytest.raises(ConfigError) as err:
        short.robots[0].load()
    assert str(err.value) == (
        "robot.drive.armature gives 2 values for the 6 joints of ur5 (shoulder_pan_joint, "
        "shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint): "
        "give one value, or one per joint"
    )
    with pytest.raises(ConfigError, match=r"robot\.drive\.armature: must be >= 0, got -1$"):
        parse_study(tomllib.loads(text.replace("[0.4, 0.4, 0.3, 0.1, 0.1, 0.1]", "-1")))
    with pytest.raises(ConfigError, match=r"robot\.drive\.damping must be a number, got 'x'$"):
        parse_study(tomllib.loads(text.replace("damping = 0.2", 'damping = "x"')))


def test_info_names_a_stated_drive() -> None:
    from genfuzz.info import describe

    robot = load_robot("ur5", drive=Drive(armature=ARMATURE, damping=0.2))
    assert "drive (stated): armature [0.4, 0.4, 0.3, 0.1, 0.1, 0.1], damping 0.2, coulomb 0\n" in (
        describe(robot)
    )
    assert "drive (stated)" not in describe(load_robot("ur5"))


def test_a_study_samples_the_plant_s_unstated_drive() -> None:
    from genfuzz.studies.sample import make_sample
    from genfuzz.studies.spec import parse_montecarlo

    text = """
robot = "twodof"
duration = 2.0
[study]
samples = 4
[study.drive]
armature = { uniform = [0.0, 0.05] }
coulomb = 0.2
"""
    study = parse_montecarlo(tomllib.loads(text))
    robot = load_robot("twodof")
    base = study.config.scenario(robot, None)
    drawn = [make_sample(study, robot, base, i) for i in range(4)]
    for s in drawn:
        d = s.scenario.uncertainty.drive
        assert d is not None and np.all(d.armature == s.params["drive.armature"])
        assert 0.0 <= s.params["drive.armature"] <= 0.05 and np.all(d.coulomb == 0.2)
        assert s.nominal.drive.zero  # no controller is told
        assert s.scenario.uncertainty.payloads == base.uncertainty.payloads
    assert len({s.params["drive.armature"] for s in drawn}) == 4
    # drive.scale multiplies the base scenario's own unstated drive.
    own = base.with_(uncertainty=Uncertainty(drive=Drive(armature=0.1, damping=0.3)))
    scaled = parse_montecarlo(tomllib.loads(text.replace("coulomb = 0.2", "scale = 2.0")))
    d = make_sample(scaled, robot, own, 0).scenario.uncertainty.drive
    assert d is not None and np.allclose(d.damping, 0.6)
    with pytest.raises(ConfigError, match=r"study\.drive\.damping: must be >= 0, can be -1$"):
        parse_montecarlo(tomllib.loads(text.replace("coulomb = 0.2", "damping = -1.0")))


def test_afismc_prior_s_nominal_model_has_the_stated_armature() -> None:
    from genfuzz.controllers.design import NominalModel

    drive = Drive(armature=ARMATURE, damping=0.21, coulomb=[1.1, 1.1, 1.1, 0.8, 0.4, 0.25])
    robot = load_robot("ur5", drive=drive)
    nominal = NominalModel(robot)
    q, dq = robot.home, np.array([0.5, -0.02, 0.0, 0.003, -1.0, 0.2])
    # the friction is fed forward by every controller instead (D25)
    assert np.allclose(nominal.drift(q, dq), robot.drift(q, dq))
    assert np.allclose(nominal.mass_matrix(q), load_robot("ur5").mass_matrix(q) + np.diag(ARMATURE))


@pytest.mark.parametrize("name", ["afismc", "afismc-prior", "ctc", "pdg", "smc", "slotine-li"])
def test_every_controller_feeds_the_stated_friction_forward(name: str) -> None:
    """D25: τ = τ_law + B q̇_d + F_c tanh(q̇_d / v_s), the same for every controller."""
    from genfuzz.controllers.controller import FRICTION_SLIP
    from genfuzz.controllers.registry import CONTROLLERS
    from genfuzz.scenarios import arm_scenario

    drive = Drive(armature=ARMATURE, damping=0.21, coulomb=[1.1, 1.1, 1.1, 0.8, 0.4, 0.25])
    robot = load_robot("ur5", drive=drive)
    scenario = arm_scenario(robot, 1.0)
    with_drive = CONTROLLERS[name](robot, scenario)
    bare = deepcopy(with_drive)
    bare.set_friction(None)
    assert with_drive.friction is not None and bare.friction is None
    assert np.allclose(with_drive.friction.coulomb, drive.coulomb)
    q, dq = robot.home + 0.01, np.array([0.5, -0.02, 0.0, 0.003, -1.0, 0.2])
    dq_des = np.array([0.4, 0.005, -0.3, 0.0, -0.9, 0.01])
    z = np.zeros(6)
    tau = with_drive.step(q, dq, robot.home, dq_des, z, 1e-3)
    expected = 0.21 * dq_des + np.array(drive.coulomb) * np.tanh(dq_des / FRICTION_SLIP)
    assert tau - bare.step(q, dq, robot.home, dq_des, z, 1e-3) == pytest.approx(expected)
    nothing = CONTROLLERS[name](load_robot("ur5"), scenario)  # nothing stated: nothing fed
    assert nothing.friction is None
