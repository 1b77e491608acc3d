"""Study files (genfuzz/config.py)."""

from __future__ import annotations

import numpy as np
import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from genfuzz import ConfigError, Robot, Sinusoid
from genfuzz.config import ConfigRobot, load_study, parse_study
from genfuzz.controllers.registry import CONTROLLERS
from tests.conftest import TWOLINK

STUDY = f"""
robot = "{TWOLINK}"
duration = 2.0
dt = 0.002
tail_fraction = 0.5
gravity = 9.8
torque_limit = "urdf"
q0 = [0.1, -0.1]
tolerance = 0.02

[reference]
amplitude = [0.5, 0.4]
omega = 2.0
phase = [0.0, 1.5]

[uncertainty]
payload = [{{ joint = "joint2", times = [0, 1], masses = [0, 0.5], point = [0.8, 0, 0] }}]
friction = {{ viscous = 0.5, coulomb = [0.2, 0.1] }}
disturbance = {{ amplitude = 1.0 }}

[controllers.slotine-li]
gamma = 1.0
[controllers.ctc]
kp = 40
"""


def test_full_study(tmp_path, twolink: Robot) -> None:
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    study = load_study(path)
    assert study.robots == (ConfigRobot(str(TWOLINK)),)
    assert list(study.controllers) == ["slotine-li", "ctc"]
    scenario = study.scenario(twolink, None)
    assert scenario.name == "custom" and scenario.duration == 2.0 and scenario.dt == 0.002
    assert scenario.tail_s == 1.0 and scenario.gravity == 9.8 and scenario.torque_limit == "urdf"
    assert isinstance(scenario.reference, Sinusoid)
    np.testing.assert_array_equal(scenario.reference.omega, [2.0, 2.0])
    u = scenario.uncertainty
    assert u.payloads[0].joint == "joint2" and u.payloads[0].mass(1.0) == 0.5
    np.testing.assert_array_equal(u.friction.coulomb, [0.2, 0.1])
    np.testing.assert_array_equal(u.disturbance.amplitude, [1.0])
    built = study.build_controllers(twolink, scenario, ["ctc", "slotine-li"])
    np.testing.assert_array_equal(built["ctc"].kp, [40.0, 40.0])
    assert built["slotine-li"].gamma == 1.0
    assert study.tolerance == 0.02


def test_relative_urdf_paths_resolve_against_the_file(tmp_path) -> None:
    study = parse_study({"robot": ["a/b.urdf", "ur5"]}, base_dir=tmp_path)
    assert [r.source for r in study.robots] == [str(tmp_path / "a/b.urdf"), "ur5"]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "durration = 3",
            "unknown key 'durration'; keys: robot, scenario, duration, dt, "
            "tail_fraction, gravity, torque_limit, q0, dq0, tolerance, reference, uncertainty, "
            "sensing, actuation, controllers",
        ),
        ("duration = -1", "duration must be > 0, got -1"),
        ('dt = "fast"', "dt must be a number, got 'fast'"),
        (
            'scenario = "wind"',
            "scenario: unknown scenario 'wind'; scenarios: nominal, payload, "
            "friction, disturbance, realistic (or all)",
        ),
        (
            'torque_limit = "max"',
            "torque_limit must be 'urdf', 'none', a number or a list, got 'max'",
        ),
        ("[reference]\nomega = 1", "reference.amplitude is missing"),
        (
            "[reference]\namplitude = [1, 2]\nphase = [0, 1, 2]",
            "reference.phase must have shape (2,), got (3,)",
        ),
        (
            "[reference]\namplitude = 1\nspeed = 1",
            "unknown key 'reference.speed'; keys: amplitude, omega, phase, offset, ramp",
        ),
        ('scenario = "payload"\n[uncertainty]', "uncertainty cannot be combined with scenario"),
        (
            "[uncertainty]\nwind = 1",
            "unknown key 'uncertainty.wind'; keys: payload, friction, disturbance",
        ),
        (
            "[[uncertainty.payload]]\njoint = 0\ntimes = [0, 2, 1]\nmasses = [0, 1, 1]",
            "uncertainty.payload[0].times must be strictly increasing, got [0, 2, 1]",
        ),
        (
            "[[uncertainty.payload]]\njoint = 0\ntimes = [0, 1]",
            "uncertainty.payload[0].masses is missing",
        ),
        (
            'robot = {path = "x.urdf"}',
            "unknown key 'robot.path'; keys: source, lock, joints, drive",
        ),
        ('robot = {source = "ur5", lock = {a = "x"}}', "robot.lock.a must be a number, got 'x'"),
        (
            'robot = {source = "ur5", joints = "wrist_*"}',
            "robot.joints must be a list of joint name patterns, got 'wrist_*'",
        ),
        (
            '[[robot]]\nsource = "ur5"\njoints = []',
            "robot[0].joints must be a list of joint name patterns, got []",
        ),
        (
            "[controllers.pid]",
            "controllers.pid: unknown controller 'pid'; controllers: " + ", ".join(CONTROLLERS),
        ),
    ],
)
def test_bad_study_one_line_naming_the_key(text, message) -> None:
    with pytest.raises(ConfigError) as info:
        parse_study(tomllib.loads(text), source="study.toml")
    assert str(info.value) == f"study.toml: {message}"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[controllers.pdg]\nkq = 1", "controllers.pdg: unknown gain 'kq'; gains: kp, kd"),
        ("[controllers.ctc]\nkp = -1", "controllers.ctc: kp must be > 0, got -1"),
        ("[controllers.smc]\nk = [1, 2, 3]", "controllers.smc: k must have shape (2,), got (3,)"),
        ("q0 = [1, 2, 3]", "q0 must have shape (2,), got (3,)"),
    ],
)
def test_bad_study_for_the_robot(text, message, twolink: Robot) -> None:
    study = parse_study(tomllib.loads(text), source="study.toml")
    with pytest.raises(ConfigError) as info:
        scenario = study.scenario(twolink, None)
        study.build_controllers(twolink, scenario, list(study.controllers))
    assert str(info.value) == f"study.toml: {message}"


def test_unreadable_and_invalid_files(tmp_path) -> None:
    with pytest.raises(ConfigError) as info:
        load_study(tmp_path / "none.toml")
    assert str(info.value) == f"{tmp_path / 'none.toml'}: file not found"
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = \n")
    with pytest.raises(ConfigError, match=r"bad.toml: invalid TOML: Invalid value \(at line 1"):
        load_study(bad)


def test_example_study_parses_and_builds(twolink: Robot) -> None:
    from tests.conftest import ROOT

    study = load_study(ROOT / "examples" / "study.toml")
    assert study.robots[0].source == str(ROOT / "examples" / "../robots/twolink.urdf")
    assert study.scenarios == ("friction",)
    scenario = study.scenario(twolink, "friction")
    assert scenario.duration == 20.0 and scenario.uncertainty.friction is not None
    assert set(study.build_controllers(twolink, scenario, list(study.controllers))) == {
        "ctc",
        "smc",
        "slotine-li",
    }


def test_sensing_and_actuation_tables(twolink: Robot) -> None:
    from genfuzz import Actuation, Sensing

    text = """
scenario = "payload"
[sensing]
counts_per_rev = 131072
velocity = "difference"
cutoff_hz = 20.0
delay = 2
seed = 7
[actuation]
delay = 1
time_constant = 0.001
rate_limit = [5000.0, 2000.0]
"""
    study = parse_study(tomllib.loads(text), source="study.toml")
    sc = study.scenario(twolink, "payload")
    assert sc.sensing == Sensing(
        counts_per_rev=2**17, velocity="difference", cutoff_hz=20.0, delay=2, seed=7
    )
    assert sc.actuation.delay == 1 and sc.actuation.time_constant == 1e-3
    np.testing.assert_array_equal(sc.actuation.rate_limit, [5000.0, 2000.0])
    assert isinstance(sc.actuation, Actuation)


def test_the_file_s_sensing_wins_over_the_realistic_scenario(twolink: Robot) -> None:
    from genfuzz.scenarios import REALISTIC_ACTUATION

    study = parse_study(tomllib.loads('scenario = "realistic"\n[sensing]\ndelay = 3\n'))
    sc = study.scenario(twolink, "realistic")
    assert sc.sensing.delay == 3 and sc.sensing.counts_per_rev is None
    assert sc.actuation == REALISTIC_ACTUATION


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "[sensing]\nbits = 19\n",
            "unknown key 'sensing.bits'; keys: counts_per_rev, linear_resolution, q_noise_std, "
            "q_bias, velocity, dq_noise_std, cutoff_hz, delay, seed",
        ),
        ("[sensing]\ndelay = -1\n", "sensing.delay must be an integer >= 0, got -1"),
        ("[actuation]\ntime_constant = -1.0\n", "actuation.time_constant must be >= 0, got -1.0"),
        ("sensing = 3\n", "sensing must be a table, got 3"),
    ],
)
def test_bad_sensing_tables(text, message) -> None:
    with pytest.raises(ConfigError) as info:
        parse_study(tomllib.loads(text), source="study.toml")
    assert str(info.value) == f"study.toml: {message}"


def test_python_3_10_reads_study_files_with_tomli(tmp_path, monkeypatch) -> None:
    import sys

    path = tmp_path / "s.toml"
    path.write_text("duration = 2.0\n")
    monkeypatch.setitem(sys.modules, "tomllib", None)  # as on 3.10: no tomllib
    monkeypatch.setitem(sys.modules, "tomli", tomllib)  # the same parser, as a package
    assert load_study(path).settings["duration"] == 2.0


def test_the_command_lines_study_names_no_file(twolink: Robot) -> None:
    from genfuzz.config import Study

    study = Study(settings={"q0": np.zeros(3)})  # what --duration/--dt make: no file
    with pytest.raises(ConfigError) as info:
        study.scenario(twolink, None)
    assert str(info.value) == "q0 must have shape (2,), got (3,)"


@pytest.mark.parametrize(
    "text, message",
    [
        ('duration = "10"', "duration must be a number, got '10'"),
        ('q0 = ["0.1", 0]', "q0 must be a number, got '0.1'"),
        ('[reference]\namplitude = ["1"]', "reference.amplitude must be a number, got '1'"),
        ("gravity = true", "gravity must be a number, got True"),
    ],
)
def test_typed_values_are_not_converted(text, message) -> None:
    with pytest.raises(ConfigError) as info:
        parse_study(tomllib.loads(text), source="s.toml")
    assert str(info.value) == f"s.toml: {message}"


def test_robot_joints_and_locks() -> None:
    study = parse_study(
        tomllib.loads('[[robot]]\nsource = "ur5"\njoints = ["shoulder_*", "elbow_joint"]'),
        source="study.toml",
    )
    spec = study.robots[0]
    assert spec.joints == ("shoulder_*", "elbow_joint")
    assert spec.load().joint_names == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"]
    with pytest.raises(ConfigError) as info:
        ConfigRobot("ur5", (("elbow_joint", 0.0), ("elbow_joint", 1.0)))
    assert str(info.value) == "joint 'elbow_joint' is locked twice"
