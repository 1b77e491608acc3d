from __future__ import annotations

import pickle

import numpy as np
import pytest

from genfuzz import ConfigError, Robot, RobotError
from genfuzz.robot import Mimic
from tests.conftest import LIFT_URDF, TWOLINK, chain_urdf, paper_arm

L1, L2 = 1.0, 0.8


def test_twolink_matches_closed_form(twolink: Robot) -> None:
    rng = np.random.default_rng(42)
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, 2)
        dq = rng.uniform(-5, 5, 2)
        m, cdq, g = paper_arm(q, dq)
        np.testing.assert_allclose(twolink.mass_matrix(q), m, atol=1e-9, rtol=0)
        np.testing.assert_allclose(twolink.bias(q, dq), cdq + g, atol=1e-9, rtol=0)
        np.testing.assert_allclose(twolink.gravity(q), g, atol=1e-9, rtol=0)


def test_the_package_exports_each_public_name_once() -> None:
    import genfuzz.robot as package

    assert package.__all__ == sorted(package.__all__)
    for name in package.__all__:
        assert name.isupper() or getattr(package, name).__module__.startswith("genfuzz.robot.")


def test_a_robot_pickles(twolink: Robot) -> None:
    other = pickle.loads(pickle.dumps(twolink))
    q = np.array([0.3, -0.2])
    np.testing.assert_array_equal(other.mass_matrix(q), twolink.mass_matrix(q))
    assert other.joints == twolink.joints and other.home.tolist() == twolink.home.tolist()


def test_twolink_metadata(twolink: Robot) -> None:
    assert twolink.n == 2
    assert twolink.joint_names == ["joint1", "joint2"]
    assert twolink.name == "twolink"
    assert twolink.gravity_magnitude == pytest.approx(9.8)
    assert twolink.total_mass() == pytest.approx(2.0)
    np.testing.assert_allclose(twolink.effort_limit, [200.0, 100.0])
    assert [j.kind for j in twolink.joints] == ["revolute", "revolute"]


def test_default_gravity_is_pinocchios() -> None:
    assert Robot.from_urdf(TWOLINK).gravity_magnitude == pytest.approx(9.81)


def test_with_gravity_copies_only_to_change_it(twolink: Robot) -> None:
    assert twolink.with_gravity(None) is twolink
    assert twolink.with_gravity(9.8) is twolink
    moon = twolink.with_gravity(1.62)
    assert moon is not twolink
    assert moon.gravity_magnitude == pytest.approx(1.62)
    assert twolink.gravity_magnitude == pytest.approx(9.8)


def test_dynamics_solver_is_pinocchios_aba_without_mimic_joints(twolink: Robot) -> None:
    import pinocchio as pin

    assert twolink.dynamics_solver is pin.aba


def test_dynamics_are_consistent(twolink: Robot) -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        q, dq, tau = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2), rng.uniform(-20, 20, 2)
        m = twolink.mass_matrix(q)
        np.testing.assert_allclose(m, m.T, atol=0)
        ddq = twolink.forward_dynamics(q, dq, tau)
        np.testing.assert_allclose(m @ ddq + twolink.bias(q, dq), tau, atol=1e-9)
        np.testing.assert_allclose(twolink.inverse_dynamics(q, dq, ddq), tau, atol=1e-9)
        np.testing.assert_allclose(
            twolink.drift(q, dq), -np.linalg.solve(m, twolink.bias(q, dq)), atol=1e-9
        )


def test_copy_is_independent(twolink: Robot) -> None:
    other = twolink.copy()
    other.add_point_mass(1, 0.5, np.array([0.8, 0, 0]))
    q = np.array([0.3, -0.2])
    assert other.mass_matrix(q)[1, 1] == pytest.approx(1.5 * L2**2)
    assert twolink.mass_matrix(q)[1, 1] == pytest.approx(L2**2)


def test_continuous_joint_uses_one_angle(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(chain_urdf(["continuous", "revolute"])))
    assert robot.n == 2 and robot.model.nq == 3
    assert robot.joints[0].kind == "continuous"
    assert robot.lower[0] == -np.inf and robot.upper[0] == np.inf
    q = np.array([2.5, 0.4])
    np.testing.assert_allclose(robot.coordinates(robot.configuration(q)), q)
    # The same arm with a revolute first joint has the same dynamics.
    ref = Robot.from_urdf(write_urdf(chain_urdf(["revolute", "revolute"]), "ref.urdf"))
    dq = np.array([0.3, -1.0])
    np.testing.assert_allclose(robot.mass_matrix(q), ref.mass_matrix(q), atol=1e-12)
    np.testing.assert_allclose(robot.bias(q, dq), ref.bias(q, dq), atol=1e-12)


def test_prismatic_joint(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(chain_urdf(["prismatic", "revolute"])))
    assert [j.kind for j in robot.joints] == ["prismatic", "revolute"]


def test_arm_mass_leaves_out_what_only_slides(write_urdf) -> None:
    """A lift's carriage is not arm: the payload and the design scale with what turns."""
    lift = Robot.from_urdf(write_urdf(LIFT_URDF, "lift.urdf"))
    assert lift.total_mass() == pytest.approx(11.0)
    assert lift.arm_mass() == pytest.approx(3.0)  # the upper arm and the forearm
    gantry = Robot.from_urdf(write_urdf(chain_urdf(["prismatic", "prismatic"], [2.0, 1.0])))
    assert gantry.arm_mass() == pytest.approx(3.0)  # nothing turns: all of it
    arm = Robot.from_urdf(write_urdf(chain_urdf(["revolute", "prismatic"], [2.0, 1.0])))
    assert arm.arm_mass() == pytest.approx(3.0)  # the slide rides on a turning joint
    from genfuzz.scenarios import arm_scenario

    assert arm_scenario(lift, 10.0).uncertainty.payloads[0].masses[-1] == pytest.approx(0.36)
    from genfuzz.info import describe

    assert describe(lift).splitlines()[0] == (
        "robot lift: n = 3 joints, moving mass 11.00 kg"
        " (3.00 kg in the arm that carries the payload)"
    )
    assert "carries the payload" not in describe(arm).splitlines()[0]


def test_payload_rides_on_the_hand_not_a_finger(write_urdf) -> None:
    """A gripper's fingers do not carry what the hand holds: the payload site is the hand."""
    from genfuzz.robots import load_robot
    from tests.test_cli import TREE_URDF

    named = load_robot("panda")  # fingers locked
    fingers = load_robot(str(named.urdf))
    assert fingers.joint_names[-1] == "panda_finger_joint1"
    assert "panda_finger_joint2" in fingers.mimic
    joint, point = fingers.payload_site()
    assert fingers.joint_names[joint] == "panda_joint7"
    np.testing.assert_allclose(point, named.tip_point())  # the hand TCP, as with locked fingers
    baxter = load_robot("baxter")  # the last joint is the right gripper's finger
    assert baxter.joint_names[baxter.payload_site()[0]] == "right_w2"
    assert baxter.arm_mass() < 0.55 * baxter.total_mass()  # the right arm, not both
    for robot in (load_robot("so100"), load_robot("ur5")):  # one jaw, no gripper: the last joint
        joint, point = robot.payload_site()
        assert joint == robot.n - 1
        np.testing.assert_allclose(point, robot.tip_point())
    with pytest.raises(ConfigError, match=r"^joint must be in 0\.\.5, got 6$"):
        load_robot("ur5").tip_point(6)
    tree = Robot.from_urdf(write_urdf(TREE_URDF, "tree.urdf"))  # 'side' has a sibling arm
    assert tree.joint_names[tree.payload_site()[0]] == "side"


def test_lock_joint(write_urdf) -> None:
    path = write_urdf(chain_urdf(["revolute", "revolute", "revolute"]))
    robot = Robot.from_urdf(path, lock={"j2": 0.5})
    assert robot.n == 2 and robot.joint_names == ["j0", "j1"]
    assert robot.locked == {"j2": 0.5}
    with pytest.raises(RobotError, match="cannot lock unknown joint 'nope'; joints: j0, j1, j2"):
        Robot.from_urdf(path, lock={"nope": 0.0})


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            '<robot name="r"><link name="a"/><link name="b"/>'
            '<joint name="f" type="fixed"><parent link="a"/><child link="b"/></joint></robot>',
            "no movable joint (revolute, continuous or prismatic)",
        ),
        (
            '<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1"/>'
            '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
            '<joint name="free" type="floating"><parent link="a"/><child link="b"/></joint>'
            "</robot>",
            "joint 'free' is floating: genfuzz controls fixed-base arms of revolute, "
            "continuous and prismatic joints",
        ),
        (
            '<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1"/>'
            '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
            '<joint name="p" type="planar"><parent link="a"/><child link="b"/>'
            '<axis xyz="0 0 1"/></joint></robot>',
            "joint 'p' is planar: genfuzz controls fixed-base arms of revolute, "
            "continuous and prismatic joints",
        ),
    ],
)
def test_rejected_structures(write_urdf, text: str, message: str) -> None:
    path = write_urdf(text)
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path)
    assert str(info.value) == f"{path}: {message}"


def test_massless_moving_body(write_urdf) -> None:
    text = chain_urdf(["revolute", "revolute"]).replace(
        """  <link name="l1">
    <inertial>
      <origin xyz="0.5 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>""",
        '  <link name="l1"/>',
    )
    path = write_urdf(text)
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path)
    assert str(info.value) == (
        f"{path}: joint 'j1' moves no mass: link 'l1' and the links after it are massless "
        "(a link without <inertial> loads as massless)"
    )


def test_no_inertia_about_axis(write_urdf) -> None:
    # A point mass on the joint axis: mass, but M(q) is singular.
    text = chain_urdf(["revolute"]).replace('<origin xyz="0.5 0 0"/>', '<origin xyz="0 0 0"/>')
    text = text.replace('ixx="0.01"', 'ixx="0"').replace('iyy="0.01"', 'iyy="0"')
    text = text.replace('izz="0.01"', 'izz="0"')
    path = write_urdf(text)
    with pytest.raises(RobotError, match="mass matrix M\\(q\\) is not positive definite"):
        Robot.from_urdf(path)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_non_finite_numbers(write_urdf, bad: str) -> None:
    path = write_urdf(
        chain_urdf(["revolute"]).replace('<mass value="1.0"/>', f'<mass value="{bad}"/>')
    )
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path)
    assert str(info.value).startswith(f"{path}: <mass value='{bad}'> on line ")
    assert str(info.value).endswith(" is not finite")


def test_missing_file(tmp_path) -> None:
    path = tmp_path / "nope.urdf"
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path)
    assert str(info.value) == f"{path}: file not found"


# ----------------------------------------------------- one arm of a bigger robot
MIMIC = '<mimic joint="{leader}" multiplier="{mult}" offset="{offset}"/>'


def _with_mimic(text: str, joint: str, leader: str, mult: float = 0.5, offset: float = 0.1):
    tag = f'<joint name="{joint}" type="revolute">'
    assert tag in text
    return text.replace(tag, tag + MIMIC.format(leader=leader, mult=mult, offset=offset))


def test_keep_list_with_globs_locks_the_rest_at_neutral(write_urdf) -> None:
    path = write_urdf(chain_urdf(["revolute"] * 4))
    robot = Robot.from_urdf(path, joints=["j[01]", "j3"])
    assert robot.joint_names == ["j0", "j1", "j3"]
    assert robot.locked == {"j2": 0.0}
    assert Robot.from_urdf(path, joints=["*"]).n == 4
    assert Robot.from_urdf(path, joints="j[01], j3").joint_names == ["j0", "j1", "j3"]


def test_pattern_matching_nothing_lists_the_joints(write_urdf) -> None:
    path = write_urdf(chain_urdf(["revolute"] * 3))
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path, joints=["j0", "arm_*"])
    assert str(info.value) == f"{path}: joint pattern 'arm_*' matches no joint; joints: j0, j1, j2"


def test_locked_joints_sit_at_home_then_lock_values(write_urdf) -> None:
    path = write_urdf(chain_urdf(["revolute"] * 3))
    robot = Robot.from_urdf(path, joints=["j0"], home={"j1": 0.7, "j2": 5.0, "j0": 0.2})
    assert robot.locked == {"j1": 0.7, "j2": 3.0}  # home clipped to the limits
    np.testing.assert_allclose(robot.home, [0.2])
    robot = Robot.from_urdf(path, joints=["j0", "j1"], lock={"j2": -0.4, "j1": 0.1})
    assert robot.joint_names == ["j0"]  # a lock wins over a pattern
    assert robot.locked == {"j1": 0.1, "j2": -0.4}


def test_locked_joint_is_held_at_its_value(write_urdf) -> None:
    path = write_urdf(chain_urdf(["revolute"] * 3))
    full = Robot.from_urdf(path)
    arm = Robot.from_urdf(path, joints=["j0", "j2"], lock={"j1": 0.6})
    for q in ([0.3, -0.5], [1.0, 0.2]):
        g_full = full.gravity(np.array([q[0], 0.6, q[1]]))
        np.testing.assert_allclose(arm.gravity(np.array(q)), g_full[[0, 2]], atol=1e-12)


def test_neutral_value_is_mid_range_when_zero_is_outside(write_urdf) -> None:
    text = chain_urdf(["revolute"] * 2).replace(
        '<limit lower="-3" upper="3" effort="50" velocity="5"/>',
        '<limit lower="0.5" upper="1.5" effort="50" velocity="5"/>',
        1,
    )
    assert Robot.from_urdf(write_urdf(text), joints=["j1"]).locked == {"j0": 1.0}


def test_continuous_joint_locked_at_an_angle(write_urdf) -> None:
    path = write_urdf(chain_urdf(["continuous", "revolute"]))
    full = Robot.from_urdf(path)
    for theta in (0.0, 2.5, -1.2):
        arm = Robot.from_urdf(path, lock={"j0": theta})
        assert arm.locked == {"j0": theta} and arm.model.nq == 1
        for q1 in (0.3, -0.8):
            expected = full.gravity(np.array([theta, q1]))[1]
            assert arm.gravity(np.array([q1]))[0] == pytest.approx(expected, abs=1e-12)
    assert Robot.from_urdf(path, joints=["j1"]).locked == {"j0": 0.0}


def test_floating_root_is_held_at_its_neutral_pose(write_urdf) -> None:
    text = chain_urdf(["revolute", "revolute"]).replace(
        '<link name="base"/>',
        '<link name="world"/><link name="base"><inertial><mass value="3"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
        '<joint name="root" type="floating"><parent link="world"/><child link="base"/></joint>',
    )
    path = write_urdf(text)
    with pytest.raises(RobotError, match="joint 'root' is floating"):
        Robot.from_urdf(path)
    arm = Robot.from_urdf(path, joints=["j*"])
    assert arm.joint_names == ["j0", "j1"] and arm.locked == {}
    fixed = Robot.from_urdf(write_urdf(chain_urdf(["revolute", "revolute"]), "fixed.urdf"))
    q = np.array([0.4, -0.3])
    np.testing.assert_allclose(arm.mass_matrix(q), fixed.mass_matrix(q), atol=1e-12)
    np.testing.assert_allclose(arm.gravity(q), fixed.gravity(q), atol=1e-12)
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path, joints=["j*"], lock={"root": 0.0})
    assert str(info.value) == (
        f"{path}: cannot lock joint 'root' at a value: it is floating "
        "(left out of the joints, it is held at its neutral pose)"
    )


@pytest.mark.parametrize(
    ("lock", "message"),
    [
        ({"j1": 3.5}, "cannot lock joint 'j1' at 3.5: outside its limits [-3, 3]"),
        ({"j1": -3.01}, "cannot lock joint 'j1' at -3.01: outside its limits [-3, 3]"),
        ({"j1": float("nan")}, "lock value of j1 must be finite, got nan"),
    ],
)
def test_bad_lock_values(write_urdf, lock, message) -> None:
    path = write_urdf(chain_urdf(["revolute"] * 3))
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path, lock=lock)
    assert str(info.value) == f"{path}: {message}"


def test_joints_listed_child_first_load_in_tree_order(write_urdf) -> None:
    text = chain_urdf(["revolute", "prismatic", "revolute"])
    head, _, rest = text.partition("\n  <link")
    body = "\n  <link" + rest.removesuffix("</robot>")
    blocks = body.split("\n  <joint")
    reordered = head + "".join(reversed(["\n  <joint" + b for b in blocks[1:]])) + blocks[0]
    robot = Robot.from_urdf(write_urdf(reordered + "\n</robot>"))
    assert robot.joint_names == ["j0", "j1", "j2"]
    ref = Robot.from_urdf(write_urdf(text, "ref.urdf"))
    q = np.array([0.3, 0.1, -0.4])
    np.testing.assert_allclose(robot.mass_matrix(q), ref.mass_matrix(q), atol=1e-12)


def test_units_per_joint(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(chain_urdf(["revolute", "prismatic", "continuous"])))
    assert robot.units == ["rad", "m", "rad"]
    slide = robot.joints[1]
    assert (slide.unit, slide.velocity_unit, slide.effort_unit) == ("m", "m/s", "N")
    hinge = robot.joints[0]
    assert (hinge.unit, hinge.velocity_unit, hinge.effort_unit) == ("rad", "rad/s", "N·m")


def _unmimicked(robot_full: Robot, q: np.ndarray, leader: int, mult: float, offset: float):
    """Coordinates and Jacobian of the model with the mimic joint as a joint of its own."""
    q_full = np.insert(q, leader + 1, mult * q[leader] + offset)
    jac = np.insert(np.eye(q.size), leader + 1, 0.0, axis=0)
    jac[leader + 1, leader] = mult
    return q_full, jac


def test_mimic_joint_follows_its_leader(write_urdf) -> None:
    text = _with_mimic(chain_urdf(["revolute"] * 4), "j2", "j1")
    robot = Robot.from_urdf(write_urdf(text))
    assert robot.n == 3 and robot.joint_names == ["j0", "j1", "j3"]
    assert robot.mimic == {"j2": Mimic("j2", "j1", 0.5, 0.1)}
    full = Robot.from_urdf(write_urdf(chain_urdf(["revolute"] * 4), "full.urdf"))
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, dq, tau = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), rng.uniform(-5, 5, 3)
        q_full, jac = _unmimicked(full, q, 1, 0.5, 0.1)
        m = jac.T @ full.mass_matrix(q_full) @ jac
        np.testing.assert_allclose(robot.mass_matrix(q), m, atol=1e-12)
        b = jac.T @ full.bias(q_full, jac @ dq)
        np.testing.assert_allclose(robot.bias(q, dq), b, atol=1e-12)
        ddq = robot.forward_dynamics(q, dq, tau)
        np.testing.assert_allclose(m @ ddq + b, tau, atol=1e-10)
        config = robot.configuration(q)
        solve = robot.dynamics_solver
        np.testing.assert_allclose(solve(robot.model, robot.data, config, dq, tau), ddq)
        np.testing.assert_allclose(robot.inverse_dynamics(q, dq, ddq), tau, atol=1e-10)
    pi = robot.dynamic_parameters()
    for other in (robot, robot.copy(), pickle.loads(pickle.dumps(robot))):  # Dask workers
        y = other.torque_regressor(q, dq, ddq)
        np.testing.assert_allclose(y @ pi, robot.inverse_dynamics(q, dq, ddq), atol=1e-10)
    bare = Robot(robot.model)
    with pytest.raises(RobotError) as info:
        bare.torque_regressor(q, dq, ddq)
    assert str(info.value) == (
        "chain: the torque regressor of a model with mimic joints needs Robot.from_urdf"
    )


def test_mimic_joint_locked_with_its_leader(write_urdf) -> None:
    path = write_urdf(_with_mimic(chain_urdf(["revolute"] * 4), "j2", "j1"))
    robot = Robot.from_urdf(path, lock={"j1": 0.8})
    assert robot.joint_names == ["j0", "j3"] and robot.mimic == {}
    assert robot.locked == {"j1": 0.8, "j2": pytest.approx(0.5 * 0.8 + 0.1)}
    assert Robot.from_urdf(path, joints=["j0"]).locked == {
        "j1": 0.0,
        "j2": pytest.approx(0.1),
        "j3": 0.0,
    }
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path, lock={"j2": 0.0})
    assert str(info.value) == f"{path}: cannot lock joint 'j2': it mimics 'j1'; lock 'j1' instead"
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path, joints=["j2"])
    assert str(info.value) == f"{path}: joint pattern 'j2' matches no joint; joints: j0, j1, j3"


def test_mimic_pinocchio_cannot_model_is_refused(write_urdf) -> None:
    # The follower's branch comes first in the tree: Pinocchio 4.1 refuses it.
    text = (
        '<robot name="r"><link name="base"/>'
        + "".join(
            f'<link name="{k}"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>'
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
            "</link>"
            for k in ("a", "b", "c")
        )
        + '<joint name="ja" type="revolute"><parent link="base"/><child link="a"/>'
        '<axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="5"/>'
        '<mimic joint="jb"/></joint>'
        '<joint name="jb" type="revolute"><parent link="base"/><child link="b"/>'
        '<axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>'
        '<joint name="jc" type="revolute"><parent link="b"/><child link="c"/>'
        '<axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>'
        "</robot>"
    )
    path = write_urdf(text)
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path)
    assert str(info.value) == (
        f"{path}: Pinocchio cannot model the mimic joints of 'jb' (The parent joint of the "
        "mimic joint is not in the kinematic tree); lock it or leave it out of the joints"
    )
    robot = Robot.from_urdf(path, lock={"jb": 0.5})  # locked with its leader: exact
    assert robot.joint_names == ["jc"] and robot.locked == {"jb": 0.5, "ja": 0.5}


def test_mimic_of_a_missing_joint(write_urdf) -> None:
    path = write_urdf(_with_mimic(chain_urdf(["revolute"] * 3), "j2", "nope"))
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path)
    assert str(info.value) == (
        f"{path}: joint 'j2' mimics 'nope', which is not a joint; "
        "select the joints to control with --joints"
    )
    robot = Robot.from_urdf(path, joints=["j0", "j1"])
    assert robot.locked == {"j2": 0.0}


def test_robot_without_a_name(write_urdf) -> None:
    path = write_urdf(chain_urdf(["revolute"]).replace('<robot name="chain">', "<robot>"))
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path)
    assert str(info.value) == f"{path}: <robot> has no name (urdfdom refuses it)"
