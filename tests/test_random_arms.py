"""The random arms of benchmarks/random_arms.py: plausible, rated for their payload."""

from __future__ import annotations

import importlib.util
import xml.etree.ElementTree as ET

import numpy as np

from genfuzz.robot import Robot
from tests.conftest import ROOT


def _module():
    spec = importlib.util.spec_from_file_location(
        "random_arms", ROOT / "benchmarks" / "random_arms.py"
    )
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_random_arms_load_and_hold_their_rated_payload(write_urdf) -> None:
    arms = _module()
    for seed in range(30):
        text = arms.random_arm(seed)
        assert text == arms.random_arm(seed)  # the seed decides everything
        axes = [j.find("axis").get("xyz") for j in ET.fromstring(text).iter("joint")]
        assert len(axes) == 3 + seed % 5
        assert not any(a == b == "0 0 1" for a, b in zip(axes, axes[1:]))  # no collinear pair
        robot = Robot.from_urdf(write_urdf(text, f"random{seed}.urdf"))
        assert robot.n == len(axes)
        loaded = robot.copy()
        loaded.add_point_mass(robot.n - 1, arms.PAYLOAD * robot.total_mass(), robot.tip_point())
        for q in (robot.home, robot.upper, robot.lower):  # static load within the limits
            z = np.zeros(robot.n)
            assert np.all(np.abs(loaded.inverse_dynamics(q, z, z)) < robot.effort_limit), seed
