from __future__ import annotations

import numpy as np
import pytest

from genfuzz import Robot, RobotError
from tests.conftest import TWOLINK, chain_urdf, paper_arm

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
