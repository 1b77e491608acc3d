"""The random arms of benchmarks/random_arms.py: plausible, rated for their payload."""

from __future__ import annotations

import importlib.util
import xml.etree.ElementTree as ET

import numpy as np
import pytest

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


@pytest.mark.parametrize("seed", [0, 6])
def test_a_random_arm_on_a_lift_is_tracked(write_urdf, seed: int) -> None:
    """D19: the arm above a vertical lift within the catalogue's thresholds, payload included.

    0.2's rules left lift0 at 0.056 rad (afismc) and lift6 at 0.039 (afismc-prior).
    """
    from genfuzz import simulate_scenario
    from genfuzz.controllers.registry import CONTROLLERS
    from genfuzz.metrics import compute_metrics
    from genfuzz.scenarios import default_scenario

    arms = _module()
    robot = Robot.from_urdf(write_urdf(arms.random_arm(seed, lift=True), f"lift{seed}.urdf"))
    assert robot.joints[0].kind == "prismatic" and robot.n == 3 + seed % 5
    scenario = default_scenario(robot, 20.0)
    for name, limit in (("afismc", 0.03), ("afismc-prior", 0.01)):
        result = simulate_scenario(robot, CONTROLLERS[name](robot, scenario), scenario)
        tail = compute_metrics(result, 20.0 * scenario.tail_fraction).rms_error_tail
        assert not result.diverged and max(tail) < limit, (name, tail)
