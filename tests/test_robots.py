"""The robot catalogue (genfuzz.robots): names, locks, homes, planar arms."""

from __future__ import annotations

import numpy as np
import pytest

from genfuzz import Robot, RobotError, UnknownRobotError
from genfuzz.robots import CATALOGUE, available_robots, load_robot, planar, planar_urdf
from tests.conftest import TWOLINK


def test_names_resolve_to_installed_urdfs() -> None:
    for name in available_robots():
        robot = load_robot(name)
        assert robot.name == name
        assert robot.urdf is not None and robot.urdf.is_file()
        assert np.all(robot.home >= robot.lower) and np.all(robot.home <= robot.upper)


def test_ur5_and_panda() -> None:
    ur5 = load_robot("ur5")
    assert ur5.n == 6 and ur5.joint_names[0] == "shoulder_pan_joint"
    np.testing.assert_allclose(ur5.effort_limit, [150, 150, 150, 28, 28, 28])
    panda = load_robot("panda")
    assert panda.n == 7  # fingers locked by default
    assert set(panda.locked) == {"panda_finger_joint1", "panda_finger_joint2"}
    np.testing.assert_allclose(panda.home[3], -2.35619)


def test_package_uris_resolve_to_meshes() -> None:
    import pinocchio as pin

    ur5 = load_robot("ur5")
    geom = pin.buildGeomFromUrdf(
        ur5.model, str(ur5.urdf), pin.VISUAL, package_dirs=ur5.package_dirs
    )
    assert geom.ngeoms > 0
    for obj in geom.geometryObjects:
        assert obj.meshPath == "" or obj.meshPath.startswith("/"), obj.meshPath


def test_extra_lock_on_a_named_robot() -> None:
    robot = load_robot("ur5", lock={"wrist_3_joint": 0.3})
    assert robot.n == 5 and "wrist_3_joint" not in robot.joint_names
    assert robot.locked == {"wrist_3_joint": 0.3}


def test_unknown_name_lists_close_matches() -> None:
    with pytest.raises(UnknownRobotError) as info:
        load_robot("ur6")
    assert info.value.close[:1] == ["ur5"] or "ur5" in info.value.close
    message = str(info.value)
    assert message.startswith("ur6: no such file or robot name; did you mean ")
    assert message.endswith("available robots: " + ", ".join(sorted(CATALOGUE)))


def test_path_is_loaded_as_a_file() -> None:
    robot = load_robot(str(TWOLINK))
    assert robot.name == "twolink" and robot.urdf == TWOLINK
    with pytest.raises(RobotError, match="missing.urdf: file not found"):
        load_robot("missing.urdf")


@pytest.mark.parametrize("n", range(1, 8))
def test_planar_arm(tmp_path, n: int) -> None:
    path = planar(n, 0.4, 1.5, path=tmp_path / f"p{n}.urdf")
    robot = Robot.from_urdf(path)
    assert robot.n == n and robot.name == f"planar{n}"
    assert robot.total_mass() == pytest.approx(1.5 * n)
    # Straight out horizontally, gravity torque at joint 1 is Σ m g x_i.
    g = robot.gravity(np.zeros(n))
    xs = 0.4 * np.arange(1, n + 1)
    assert g[0] == pytest.approx(1.5 * 9.81 * xs.sum())


def test_planar_two_link_is_the_papers_arm(tmp_path) -> None:
    paper = Robot.from_urdf(TWOLINK)
    robot = Robot.from_urdf(planar(2, [1.0, 0.8], 1.0, path=tmp_path / "p.urdf"))
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, dq = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2)
        np.testing.assert_allclose(robot.mass_matrix(q), paper.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(robot.bias(q, dq), paper.bias(q, dq), atol=1e-12)


def test_planar_arguments_are_checked() -> None:
    from genfuzz import ConfigError

    with pytest.raises(ConfigError, match="n must be an integer >= 1, got 0"):
        planar_urdf(0)
    with pytest.raises(ConfigError, match="lengths must be > 0"):
        planar_urdf(2, [1.0, -1.0])


def test_a_folder_named_like_a_robot_does_not_hide_it(tmp_path, monkeypatch) -> None:
    (tmp_path / "ur5").mkdir()
    monkeypatch.chdir(tmp_path)
    assert load_robot("ur5").n == 6


def test_top_level_api() -> None:
    import genfuzz

    assert genfuzz.load_robot is load_robot
    assert "panda" in genfuzz.available_robots()


def test_one_arm_out_of_talos_and_tiago() -> None:
    talos = load_robot("talos", joints=["arm_left_*"])
    assert talos.n == 7 and talos.joint_names[0] == "arm_left_1_joint"
    assert talos.locked["leg_left_4_joint"] == pytest.approx(0.859395)  # half-sitting home
    assert talos.locked["arm_right_4_joint"] == pytest.approx(-0.525366)
    np.testing.assert_allclose(talos.home[3], -0.525366)
    tiago = load_robot("tiago", joints=["arm_*"])
    assert tiago.n == 7 and tiago.joint_names == [f"arm_{i}_joint" for i in range(1, 8)]
    assert tiago.locked["torso_lift_joint"] == pytest.approx(0.15)
    assert tiago.locked["wheel_left_joint"] == 0.0  # continuous, locked at angle 0
    spun = load_robot("tiago", joints=["arm_*"], lock={"wheel_left_joint": 1.0})
    assert spun.locked["wheel_left_joint"] == 1.0


def test_panda_finger_mimic_is_locked_with_its_leader() -> None:
    panda = load_robot("panda", lock={"panda_finger_joint1": 0.02})
    assert panda.locked == {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}
    with pytest.raises(RobotError) as info:
        load_robot("panda", lock={"panda_finger_joint2": 0.0})
    assert str(info.value).endswith(
        "cannot lock joint 'panda_finger_joint2': it mimics 'panda_finger_joint1'; "
        "lock 'panda_finger_joint1' instead"
    )
    fingers = load_robot(load_robot("panda").urdf)  # the URDF as it is: fingers move
    assert fingers.n == 8 and list(fingers.mimic) == ["panda_finger_joint2"]
    assert fingers.units[-1] == "m"


def test_catalogue_arms_are_arms_and_whole_robots_need_a_selection() -> None:
    from genfuzz.info import SUGGESTED_MAX_JOINTS, fits_full

    big = {"baxter", "talos", "tiago"}  # whole robots: select an arm with joints=
    for name in available_robots():
        n = load_robot(name).n
        assert (n <= SUGGESTED_MAX_JOINTS) == (name not in big), name
        assert fits_full(n) == (n <= 6), name  # the paper's structure up to 6 joints


def test_a_selection_overrides_default_locks() -> None:
    panda = load_robot("panda", joints=["panda_*"])
    assert panda.n == 8 and panda.joint_names[-1] == "panda_finger_joint1"
    assert panda.locked == {}
    arm = load_robot("panda", joints=["panda_joint*"])
    assert arm.n == 7 and arm.locked == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    z1 = load_robot("z1", joints=["joint[1-5]"], lock={"joint6": 0.5})
    assert z1.locked == {"joint6": 0.5, "jointGripper": 0.0}
