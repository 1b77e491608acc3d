"""The compiled ABA and RNEA of genfuzz._rbd against Pinocchio."""

from __future__ import annotations

import numpy as np
import pytest

from genfuzz import Robot, _rbd
from tests.conftest import chain_urdf


def _robots(twolink, write_urdf):
    chain = Robot.from_urdf(
        write_urdf(chain_urdf(["revolute", "prismatic", "continuous", "revolute"]))
    )
    return [twolink, chain]


def _args(robot):
    km = robot.kernel_model()
    keys = ("parent", "kind", "axis", "rot0", "pos0", "inertia", "armature", "gravity")
    return [km[k] for k in keys]


def test_aba_and_rnea_equal_pinocchio(twolink, write_urdf) -> None:
    rng = np.random.default_rng(0)
    for robot in _robots(twolink, write_urdf):
        n = robot.n
        args = _args(robot)
        mats, vecs, rots = _rbd.workspace(n)
        out = np.empty(n)
        for _ in range(30):
            q, dq, u = rng.normal(size=n), rng.normal(size=n), rng.normal(scale=3, size=n)
            _rbd.aba(*args, q, dq, u, mats, vecs, rots, out)
            np.testing.assert_allclose(out, robot.forward_dynamics(q, dq, u), atol=1e-10)
            _rbd.rnea(*args, q, dq, u, vecs, rots, out)
            np.testing.assert_allclose(out, robot.inverse_dynamics(q, dq, u), atol=1e-10)


def test_point_mass_inertia_equals_pinocchio(twolink) -> None:
    robot = twolink.copy()
    before = robot.kernel_model()["inertia"][1].copy()
    point = np.array([0.8, 0.1, -0.2])
    robot.add_point_mass(1, 0.7, point)
    _rbd.point_mass_inertia(0.7, point, before)
    np.testing.assert_allclose(before, robot.kernel_model()["inertia"][1], atol=1e-12)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_example_robots(name) -> None:
    from genfuzz.bench import example_robot

    robot = example_robot(name)
    args = _args(robot)
    n = robot.n
    mats, vecs, rots = _rbd.workspace(n)
    rng = np.random.default_rng(1)
    out = np.empty(n)
    q, dq, u = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
    _rbd.aba(*args, q, dq, u, mats, vecs, rots, out)
    np.testing.assert_allclose(out, robot.forward_dynamics(q, dq, u), atol=1e-9)


def test_one_joint_arm(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(chain_urdf(["revolute"])))
    args = _args(robot)
    mats, vecs, rots = _rbd.workspace(1)
    out = np.empty(1)
    q, dq, u = np.array([0.4]), np.array([-0.3]), np.array([2.0])
    _rbd.aba(*args, q, dq, u, mats, vecs, rots, out)
    np.testing.assert_allclose(out, robot.forward_dynamics(q, dq, u), atol=1e-12)
