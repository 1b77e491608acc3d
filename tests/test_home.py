"""The default scenario's home on any URDF (genfuzz/scenarios/home.py, docs/design.md)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from genfuzz import Robot
from genfuzz.cli import main
from genfuzz.exceptions import RobotError
from genfuzz.robots import load_robot
from genfuzz.robots.catalogue import example_robot_data_share
from genfuzz.scenarios import default_scenario, effort_shortfall
from genfuzz.scenarios.home import SAFE_SHARE, choose_home
from tests.conftest import chain_urdf

ROBOTS = example_robot_data_share() / "example-robot-data" / "robots"
TIAGO = ROBOTS / "tiago_description" / "robots" / "tiago.urdf"


def gravity_share(robot: Robot, scenario) -> np.ndarray:
    """max_t |G(q_d(t))| / τ_max per joint, the payload at its largest, over the whole run."""
    model = robot.copy()
    for p in scenario.uncertainty.payloads:
        model.add_point_mass(p.joint, float(np.max(p.masses)), p.point)
    peak = np.zeros(robot.n)
    for t in np.linspace(0.0, scenario.duration, 1500):
        peak = np.maximum(peak, np.abs(model.gravity(scenario.reference(float(t)).q)))
    return peak / robot.effort_limit


def weak_chain(write_urdf, effort: str) -> Robot:
    """A two-link planar arm (links along x at 0, axes horizontal) with ``effort`` N·m limits."""
    text = chain_urdf(["revolute", "revolute"]).replace('effort="50"', f'effort="{effort}"')
    return Robot.from_urdf(write_urdf(text, f"weak{effort}.urdf"))


def test_a_urdf_by_path_gets_a_home_it_can_hold() -> None:
    """TIAGo's arm by path: its zero needs 106 % of arm_2's limit; the home found, ≤ 70 %."""
    robot = load_robot(TIAGO, joints=["arm_*"])
    assert not robot.home_named
    start = time.perf_counter()
    home = choose_home(robot)
    assert time.perf_counter() - start < 5.0  # 0.3 s on an idle core
    assert home.source == "searched" and home.holds
    assert home.neutral_load > 1.0
    scenario = default_scenario(robot, 20.0)
    np.testing.assert_allclose(scenario.q0, home.q)
    lo, hi = scenario.reference.bounds(20.0)
    assert np.all(lo >= robot.lower) and np.all(hi <= robot.upper)
    share = gravity_share(robot, scenario)
    assert share.max() <= SAFE_SHARE
    assert share.max() == pytest.approx(home.load, abs=0.01)
    assert effort_shortfall(robot, scenario) is None
    assert scenario.notes[0] == home.describe(robot)
    assert scenario.notes[0].startswith("home searched (the neutral one needs 106 %): [0.69, ")
    np.testing.assert_array_equal(choose_home(robot).q, home.q)  # deterministic


def test_a_named_home_is_kept_and_a_neutral_one_that_holds() -> None:
    tiago = load_robot("tiago", joints=["arm_*"])
    home = choose_home(tiago)
    assert tiago.home_named and home.source == "named"
    np.testing.assert_array_equal(home.q, tiago.home)
    assert not home.holds and not home.refused  # 0.93 of arm_3's limit, kept as it is
    np.testing.assert_array_equal(default_scenario(tiago).q0, tiago.home)
    ur5 = load_robot(ROBOTS / "ur_description" / "urdf" / "ur5_robot.urdf")
    home = choose_home(ur5)
    assert home.source == "neutral" and home.holds
    np.testing.assert_array_equal(home.q, ur5.neutral())
    assert home.describe(ur5) == (
        "home neutral (0, or mid-range): gravity and the 2.04 kg payload need up to 50 % of the "
        "effort limit of joint 'shoulder_lift_joint' along the reference"
    )


def test_the_payload_shrinks_where_no_home_holds_it(write_urdf) -> None:
    robot = weak_chain(write_urdf, "7")
    scenario = default_scenario(robot, 20.0)
    assert scenario.notes[0] == (
        "home searched (the neutral one needs 244 %): [-1.75, 0.49]: gravity and a 0.09 kg "
        "payload (shrunk from 0.24 kg: no home holds it within 70 % of the effort limits) need "
        "up to 70 % of the effort limit of joint 'j0' along the reference"
    )
    assert float(np.max(scenario.uncertainty.payloads[0].masses)) == 0.09
    assert gravity_share(robot, scenario).max() <= SAFE_SHARE


def test_an_arm_that_cannot_hold_itself_is_refused_in_one_line(
    write_urdf, tmp_path, capsys
) -> None:
    robot = weak_chain(write_urdf, "4")
    reason = (
        "no home within the joint limits holds the arm within 70 % of its effort limits: "
        "without payload its gravity needs 116 % of the limit of joint 'j0' at best; give a "
        "home or a reference (--reference)"
    )
    with pytest.raises(RobotError) as info:
        default_scenario(robot)
    assert str(info.value) == f"{robot.urdf}: {reason}"
    out = tmp_path / "out"
    assert main(["run", str(robot.urdf), "--duration", "1", "--quiet", "--out", str(out)]) == 1
    assert capsys.readouterr().err == f"genfuzz: error: {robot.urdf}: {reason}\n"
    assert not out.exists()  # refused before the run
    assert main(["info", str(robot.urdf)]) == 0
    described = capsys.readouterr().out
    assert described.endswith(f"no default scenario (genfuzz run refuses): {reason}\n")


def test_the_runs_first_line_and_info_name_the_home(write_urdf, tmp_path, capsys) -> None:
    robot = weak_chain(write_urdf, "20")
    code = main(
        ["run", str(robot.urdf), "--duration", "0.2", "--quiet", "--controller", "ctc"]
        + ["--no-figures", "--out", str(tmp_path / "out")]
    )
    assert code == 0
    line = (
        "home searched (the neutral one needs 85 %): [-1.75, 0.46]: gravity and the 0.24 kg "
        "payload need up to 26 % of the effort limit of joint 'j0' along the reference"
    )
    assert capsys.readouterr().err.splitlines()[0] == f"note: chain: {line}"
    assert main(["info", str(robot.urdf)]) == 0
    assert f"\n  {line}\n" in capsys.readouterr().out


def test_tiago_by_path_is_tracked_from_its_home() -> None:
    """issue 20: ``genfuzz run .../tiago.urdf --joints 'arm_*' --duration 20`` at defaults.

    At the zero configuration the reference needed 43.6 N·m on arm_2 (39 N·m
    limit) and afismc-prior ended at 0.49 rad; from the searched home, 0.0062.
    """
    from genfuzz import simulate_scenario
    from genfuzz.controllers.registry import CONTROLLERS, default_controllers_and_notes
    from genfuzz.metrics import compute_metrics

    robot = load_robot(TIAGO, joints=["arm_*"])
    scenario = default_scenario(robot, 20.0)
    assert effort_shortfall(robot, scenario) is None
    names, notes = default_controllers_and_notes(robot)
    assert "afismc" not in names and notes[0].startswith("afismc left out: ")  # the design's reason
    result = simulate_scenario(robot, CONTROLLERS["afismc-prior"](robot, scenario), scenario)
    tail = compute_metrics(result, 20.0 * scenario.tail_fraction).rms_error_tail
    assert not result.diverged and max(tail) <= 0.01, tail
