from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from genfuzz.cli import main
from genfuzz.controllers.registry import CONTROLLERS
from tests.conftest import ROOT, TWOLINK


def test_run_end_to_end(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    code = main(["run", str(TWOLINK), "--duration", "3", "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "afismc" in printed and "ctc" in printed and "rms e tail" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["robot"]["name"] == "twolink"
    assert summary["robot"]["n"] == 2
    assert summary["robot"]["joint_names"] == ["joint1", "joint2"]
    assert summary["robot"]["effort_limit"] == [200.0, 100.0]
    assert summary["duration_s"] == 3.0 and summary["dt_s"] == 0.001
    assert summary["tail_s"] == pytest.approx(1.0)
    for name in ("afismc", "ctc"):
        c = summary["controllers"][name]
        for key in ("rms_error", "rms_error_tail", "max_abs_error_tail", "max_abs_tau", "rms_tau"):
            assert len(c[key]) == 2
        assert c["diverged"] is False and c["wall_s"] > 0
        header = (out / f"{name}.csv").read_text().splitlines()[0]
        assert header.startswith("t,q[joint1],q[joint2],q_des[joint1]")
        assert len((out / f"{name}.csv").read_text().splitlines()) == 3001
        assert (out / f"tracking_{name}.png").stat().st_size > 10_000
        assert (out / f"adaptation_{name}.png").stat().st_size > 10_000
    assert (out / "errors.png").exists()
    assert "s[joint1]" in (out / "afismc.csv").read_text().splitlines()[0]


def test_run_one_controller_no_figures(tmp_path) -> None:
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                str(TWOLINK),
                "--controller",
                "ctc",
                "--duration",
                "0.5",
                "--no-figures",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["controllers"]) == ["ctc"]
    assert not list(out.glob("*.png"))


def run_cli(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's usage errors
        return int(exc.code)


@pytest.mark.parametrize(
    ("argv", "code", "message"),
    [
        (["run", "nope.urdf"], 1, "genfuzz: error: nope.urdf: file not found"),
        (
            ["run", str(TWOLINK), "--duration", "0"],
            2,
            "genfuzz: error: argument --duration: '0' must be a finite number > 0",
        ),
        (
            ["run", str(TWOLINK), "--dt", "-1"],
            2,
            "genfuzz: error: argument --dt: '-1' must be a finite number > 0",
        ),
        (
            ["run", str(TWOLINK), "--duration", "abc"],
            2,
            "genfuzz: error: argument --duration: 'abc' is not a number",
        ),
        (
            ["run", str(TWOLINK), "--controller", "pid"],
            2,
            "genfuzz: error: unknown controller 'pid'; controllers: "
            + ", ".join(CONTROLLERS)
            + " (or all)",
        ),
        (
            ["run", str(TWOLINK), "--lock", "joint1=abc"],
            2,
            "genfuzz: error: --lock: value of 'joint1' is not a number: 'abc'",
        ),
        (
            ["run", str(TWOLINK), "--lock", "=1"],
            2,
            "genfuzz: error: --lock: malformed entry '=1', expected JOINT or JOINT=VALUE",
        ),
        (
            ["run", str(TWOLINK), "--lock", "elbow"],
            1,
            f"genfuzz: error: {TWOLINK}: cannot lock unknown joint 'elbow'; joints: joint1, joint2",
        ),
        (
            ["run", str(TWOLINK), "--lock", "joint1=1,joint1=2"],
            2,
            "genfuzz: error: --lock: joint 'joint1' is given twice",
        ),
        (
            ["run", str(TWOLINK), "--joints", "joint1,,joint2"],
            2,
            "genfuzz: error: --joints: empty pattern in 'joint1,,joint2', "
            "expected PATTERN[,PATTERN...]",
        ),
        (
            ["run", str(TWOLINK), "--joints", "elbow*"],
            1,
            f"genfuzz: error: {TWOLINK}: joint pattern 'elbow*' matches no joint; "
            "joints: joint1, joint2",
        ),
        (
            ["run", str(TWOLINK), "--lock", "joint2=4"],
            1,
            f"genfuzz: error: {TWOLINK}: cannot lock joint 'joint2' at 4: "
            "outside its limits [-3.14159, 3.14159]",
        ),
        (
            ["run", "ur55"],
            1,
            "genfuzz: error: ur55: no such file or robot name; did you mean ur5, ur3, ur10? "
            "available robots: baxter, double_pendulum, finger_edu, kinova, panda, so100, so101, "
            "talos, tiago, twodof, twolink, ur10, ur3, ur5, xarm7, z1",
        ),
    ],
)
def test_errors_are_one_line(tmp_path, capsys, argv, code, message) -> None:
    assert run_cli([*argv, "--out", str(tmp_path / "o")]) == code
    err = capsys.readouterr().err
    assert err == message + "\n"
    assert not (tmp_path / "o").exists()


def test_console_script_runs() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "genfuzz", "run", "missing.urdf"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    assert proc.returncode == 1
    assert proc.stderr == "genfuzz: error: missing.urdf: file not found\n"


def test_robots_lists_names(capsys) -> None:
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "ur5" in out and "panda" in out and "twolink" in out


def test_info(capsys) -> None:
    assert main(["info", "panda"]) == 0
    out = capsys.readouterr().out
    assert "n = 7 joints" in out
    assert "structure local (r = 2): 192,672 rules, 1.5 MiB of consequents" in out
    assert "F̂(q, q̇): 7 system(s) over 6/8/10 inputs, 191,727 rules, 3,712 fire per step" in out
    assert "payload on panda_joint7" in out


def test_make_arm_then_run_it(tmp_path, capsys) -> None:
    urdf = tmp_path / "arm3.urdf"
    assert main(["make-arm", "3", "--out", str(urdf), "--lengths", "0.5,0.4,0.3"]) == 0
    out = tmp_path / "run"
    assert (
        main(["run", str(urdf), "--duration", "2", "--no-figures", "--quiet", "--out", str(out)])
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["robot"]["n"] == 3
    assert list(summary["controllers"]) == ["afismc", "afismc-prior", "ctc"]
    for c in summary["controllers"].values():
        assert c["diverged"] is False and "saturated_steps" in c


def test_a_long_chain_runs_without_afismc_and_says_why(tmp_path, capsys) -> None:
    """make-arm 12: afismc cannot hold it without a model (D17); the prior does."""
    urdf = tmp_path / "arm12.urdf"
    assert main(["make-arm", "12", "--out", str(urdf)]) == 0
    out = tmp_path / "run"
    argv = ["run", str(urdf), "--duration", "4", "--no-figures", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "note: planar12: afismc left out: without a model its sampled loop is unstable" in err
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["controllers"]) == ["afismc-prior", "ctc"]
    prior = summary["controllers"]["afismc-prior"]
    assert not prior["diverged"] and max(prior["rms_error_tail"]) < 0.02


def test_continuous_joint_urdf_runs_end_to_end(tmp_path, write_urdf) -> None:
    from tests.conftest import chain_urdf

    urdf = write_urdf(chain_urdf(["continuous", "revolute", "prismatic"]))
    out = tmp_path / "run"
    assert (
        main(["run", str(urdf), "--duration", "2", "--no-figures", "--quiet", "--out", str(out)])
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["robot"]["joint_names"] == ["j0", "j1", "j2"]
    assert all(not c["diverged"] for c in summary["controllers"].values())


def test_run_with_csv_reference(tmp_path) -> None:
    import numpy as np

    t = np.linspace(0, 3, 61)
    rows = "\n".join(f"{a},{0.3 * np.sin(a)},{0.2 * np.cos(a)}" for a in t)
    ref = tmp_path / "ref.csv"
    ref.write_text("t,joint1,joint2\n" + rows + "\n")
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                str(TWOLINK),
                "--reference",
                str(ref),
                "--controller",
                "ctc",
                "--no-figures",
                "--quiet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["duration_s"] == 3.0
    # Tracks the file's q_d (the arm scenario's payload leaves computed torque an error).
    assert max(summary["controllers"]["ctc"]["rms_error_tail"]) < 0.1
    assert summary["controllers"]["ctc"]["diverged"] is False


def test_csv_reference_with_wrong_joint_count(tmp_path, capsys) -> None:
    ref = tmp_path / "ref.csv"
    ref.write_text("t,a\n0,0\n1,1\n")
    assert (
        run_cli(["run", str(TWOLINK), "--reference", str(ref), "--out", str(tmp_path / "o")]) == 1
    )
    assert capsys.readouterr().err == (
        f"genfuzz: error: {ref}: has 1 joint columns, twolink has 2 joints (joint1, joint2)\n"
    )


def test_a_reference_beyond_the_effort_limits_is_refused_before_the_run(tmp_path, capsys) -> None:
    import numpy as np

    t = np.linspace(0, 2, 201)  # 3 rad at 10 rad/s: ~300 rad/s² needs far more than 200 N·m
    rows = "\n".join(f"{a},{3.0 * np.sin(10 * a)},{0.2 * np.cos(a)}" for a in t)
    ref = tmp_path / "ref.csv"
    ref.write_text("t,joint1,joint2\n" + rows + "\n")
    out = tmp_path / "o"
    argv = ["run", str(TWOLINK), "--reference", str(ref), "--out", str(out), "--quiet"]
    code = run_cli(argv)
    err = capsys.readouterr().err.splitlines()
    assert code == 2 and len(err) == 1
    assert err[0].startswith("genfuzz: error: twolink: the reference needs up to ")
    assert err[0].endswith(
        "on joint 'joint1' (limit 200 N·m): it cannot be tracked within the effort limits; "
        'choose another home or reference (or set torque_limit = "none" to run it unsaturated)'
    )
    assert not out.exists()  # refused before anything was written


def test_run_scenarios_and_config(tmp_path, capsys) -> None:
    study = tmp_path / "study.toml"
    study.write_text(f'robot = "{TWOLINK}"\nduration = 0.3\n[controllers.pdg]\nkp = 100\n')
    out = tmp_path / "run"
    argv = ["run", "--config", str(study), "--scenario", "nominal,friction", "--no-figures"]
    assert main([*argv, "--out", str(out)]) == 0
    assert (out / "study.toml").read_text() == study.read_text()
    for name in ("nominal", "friction"):
        summary = json.loads((out / name / "summary.json").read_text())
        assert summary["scenario"] == name and list(summary["controllers"]) == ["pdg"]
        assert summary["duration_s"] == 0.3


def test_compare_end_to_end(tmp_path, capsys) -> None:
    out = tmp_path / "cmp"
    argv = ["compare", str(TWOLINK), "--scenario", "payload", "--controller", "ctc,pdg"]
    assert main([*argv, "--duration", "0.3", "--jobs", "1", "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "| twolink | payload | pdg |" in printed
    rows = json.loads((out / "compare.json").read_text())
    assert [(r["robot"], r["scenario"], r["controller"]) for r in rows] == [
        ("twolink", "payload", "ctc"),
        ("twolink", "payload", "pdg"),
    ]
    assert (out / "compare.png").stat().st_size > 10_000
    assert "genfuzz compare" in (out / "compare.md").read_text()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["run", str(TWOLINK), "--scenario", "wind"],
            "genfuzz: error: unknown scenario 'wind'; scenarios: nominal, payload, friction, "
            "disturbance, realistic (or all)",
        ),
        (["run"], "genfuzz: error: run needs one robot: give ROBOT or robot in --config"),
        (["compare"], "genfuzz: error: compare needs a robot: ROBOT... or --config"),
        (
            ["compare", str(TWOLINK), "--jobs", "0"],
            "genfuzz: error: --jobs must be >= 1, got 0",
        ),
    ],
)
def test_compare_and_scenario_usage_errors(argv, message, capsys) -> None:
    assert run_cli(argv) == 2
    assert capsys.readouterr().err.strip() == message


def test_scenario_and_config_uncertainty_exclude_each_other(tmp_path, capsys) -> None:
    study = tmp_path / "study.toml"
    study.write_text("[uncertainty]\nfriction = { viscous = 1.0 }\n")
    argv = ["run", str(TWOLINK), "--config", str(study), "--scenario", "payload"]
    assert run_cli(argv) == 2
    assert capsys.readouterr().err == (
        "genfuzz: error: --scenario cannot be combined with [uncertainty] in --config\n"
    )
    study.write_text("duration = -2\n")
    assert run_cli(["run", str(TWOLINK), "--config", str(study)]) == 2
    assert capsys.readouterr().err == f"genfuzz: error: {study}: duration must be > 0, got -2\n"


def test_compare_from_config_with_a_diverging_controller(tmp_path, capsys) -> None:
    study = tmp_path / "study.toml"
    study.write_text(
        f'robot = ["{TWOLINK}"]\nduration = 1.0\nscenario = "nominal"\n'
        '[controllers.afismc]\nm_law = "printed"\n[controllers.ctc]\n'
    )
    out = tmp_path / "cmp"
    assert main(["compare", "--config", str(study), "--jobs", "1", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "genfuzz: error: twolink nominal afismc: diverged at t = " in err
    rows = json.loads((out / "compare.json").read_text())
    assert [(r["controller"], r["diverged"]) for r in rows] == [("afismc", True), ("ctc", False)]
    assert rows[0]["settling_time"] == [None, None] and rows[0]["vs_ctc"] is None
    assert (out / "study.toml").read_text() == study.read_text()
    assert "(diverged)" in (out / "compare.md").read_text()


def test_run_realistic_prints_the_loop_and_the_rates(tmp_path, capsys) -> None:
    out = tmp_path / "o"
    code = main(
        ["run", str(TWOLINK), "--scenario", "realistic", "--duration", "0.3", "--controller",
         "ctc", "--out", str(out), "--quiet", "--no-figures"]
    )  # fmt: skip
    assert code == 0
    text = capsys.readouterr().out
    assert "sensing: encoders 19-bit, 524288 counts/rev" in text
    assert "actuation: command delay 1 sample, drive lag 0.5 ms" in text
    assert "chatter" in text and "peak rate" in text and "[N·m/s]" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["plant"] == "pinocchio"
    assert summary["sensing"].startswith("encoders 19-bit")
    m = summary["controllers"]["ctc"]
    assert len(m["chattering"]) == 2 and len(m["peak_torque_rate"]) == 2
    header = (out / "ctc.csv").read_text().splitlines()[0]
    assert "dq_meas[joint1]" in header


def test_run_on_mujoco(tmp_path, capsys) -> None:
    pytest.importorskip("mujoco")
    code = main(
        ["run", "ur5", "--plant", "mujoco", "--duration", "0.2", "--controller", "ctc",
         "--out", str(tmp_path / "o"), "--quiet", "--no-figures"]
    )  # fmt: skip
    assert code == 0
    assert "plant: mujoco" in capsys.readouterr().out


def test_unknown_plant_is_a_usage_error(capsys) -> None:
    assert run_cli(["run", str(TWOLINK), "--plant", "bullet"]) == 2
    assert capsys.readouterr().err == (
        "genfuzz: error: argument --plant: invalid choice: 'bullet' "
        "(choose from 'pinocchio', 'mujoco', 'mujoco:KEY=VALUE,…', 'mujoco:franka', "
        "'franka:HOST')\n"
    )


def test_debug_is_one_option_of_genfuzz_and_shows_the_traceback(tmp_path) -> None:
    from genfuzz import RobotError

    with pytest.raises(RobotError):  # --debug before the command is kept
        main(["--debug", "run", str(tmp_path / "missing.urdf"), "--quiet"])
    with pytest.raises(SystemExit):  # declared once: not an option of the commands
        main(["run", str(tmp_path / "missing.urdf"), "--debug"])


def test_the_version_is_written_once() -> None:
    import importlib.metadata
    import re

    import genfuzz

    text = (ROOT / "pyproject.toml").read_text()
    assert 'dynamic = ["version"]' in text and not re.search(r'^version\s*=\s*"', text, re.M)
    try:
        assert importlib.metadata.version("genfuzz") == genfuzz.__version__
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - not installed
        pass


def test_the_paper_arm_ships_inside_the_package() -> None:
    import genfuzz
    from genfuzz.robots import load_robot

    robot = load_robot("twolink")
    assert robot.urdf is not None
    assert robot.urdf.resolve().is_relative_to(Path(genfuzz.__file__).resolve().parent)
    assert (ROOT / "robots" / "twolink.urdf").read_text() == robot.urdf.read_text()


def test_a_robot_name_never_chooses_where_the_output_goes(tmp_path, monkeypatch) -> None:
    text = TWOLINK.read_text()
    for name, folder in [("/abs/path", "abs_path"), ("../../x", "x"), ("..", "robot")]:
        work = tmp_path / folder
        (work / "a" / "b").mkdir(parents=True)
        urdf = work / "a" / "b" / "r.urdf"
        urdf.write_text(text.replace('<robot name="twolink">', f'<robot name="{name}">'))
        monkeypatch.chdir(work / "a" / "b")
        args = ["run", "r.urdf", "--controller", "ctc", "--duration", "0.01"]
        assert main([*args, "--quiet", "--no-figures"]) == 0
        assert sorted(p.name for p in (work / "a" / "b" / "genfuzz-out").iterdir()) == [folder]
        assert sorted(p.name for p in work.iterdir()) == ["a"]


#: A robot as URDFs come: joints listed child first, a prismatic joint, a
#: branch (two children of l1) and a mimic joint (finger = 0.5·elbow + 0.1).
TREE_URDF = (
    """<?xml version="1.0"?>
<robot name="tree">
  <joint name="finger" type="revolute"><parent link="l3"/><child link="l5"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="3"/>
    <mimic joint="elbow" multiplier="0.5" offset="0.1"/></joint>
  <joint name="side" type="revolute"><parent link="l1"/><child link="l4"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="20" velocity="3"/></joint>
  <joint name="elbow" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="40" velocity="3"/></joint>
  <joint name="shoulder" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="80" velocity="3"/></joint>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-0.3" upper="0.3" effort="200" velocity="0.5"/></joint>
"""
    + "".join(
        f'''  <link name="{name}"><inertial><origin xyz="{com}"/><mass value="{mass}"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
'''
        for name, com, mass in (
            ("l5", "0.05 0 0", 0.2),
            ("l4", "0.2 0 0", 0.8),
            ("l3", "0.15 0 0", 0.6),
            ("l2", "0.2 0 0", 1.0),
            ("l1", "0 0 0.05", 2.0),
        )
    )
    + """  <link name="base"/>
</robot>
"""
)


def _genfuzz(*argv: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "genfuzz", *argv],
        capture_output=True,
        text=True,
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        check=False,
        timeout=600,
    )


def test_tree_with_prismatic_and_mimic_joints_runs_end_to_end(tmp_path) -> None:
    (tmp_path / "tree.urdf").write_text(TREE_URDF)
    proc = _genfuzz("run", "tree.urdf", "--duration", "2", "--quiet", "--out", "o", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == (  # the home (tests/test_home.py), and nothing else
        "note: tree: home neutral (0, or mid-range): gravity and the 0.10 kg payload need up to "
        "23 % of the effort limit of joint 'slide' along the reference\n"
    )
    lines = proc.stdout.splitlines()
    assert lines[1].split()[-1] == "unit"  # mixed joints: a unit per row
    assert lines[2].split() == ["[m|rad]"] * 3 + ["[N|N·m]", "[N/s|N·m/s]", "[N/s|N·m/s]", "[s]"]
    slide = [line for line in lines if "slide" in line]
    assert len(slide) == 3 and all(line.endswith("m, N") for line in slide)
    elbow = [line for line in lines if "elbow" in line]
    assert len(elbow) == 3 and all(line.endswith("rad, N·m") for line in elbow)
    assert not any("finger" in line for line in lines)  # the mimic joint is not controlled
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    robot = summary["robot"]
    assert robot["joint_names"] == ["slide", "shoulder", "elbow", "side"]
    assert robot["joint_units"] == ["m", "rad", "rad", "rad"]
    assert robot["mimic"] == {"finger": ["elbow", 0.5, 0.1]}
    for c in summary["controllers"].values():
        assert c["diverged"] is False


def test_one_arm_of_a_tree_by_joints_and_lock(tmp_path) -> None:
    (tmp_path / "tree.urdf").write_text(TREE_URDF)
    proc = _genfuzz(
        "run", "tree.urdf", "--joints", "s*", "--lock", "slide=0.1", "--controller", "ctc",
        "--duration", "1", "--quiet", "--no-figures", "--out", "o", cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[2].split() == ["[rad]"] * 3 + ["[N·m]", "[N·m/s]", "[N·m/s]", "[s]"]
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["robot"]["joint_names"] == ["shoulder", "side"]
    assert summary["robot"]["locked"] == {"slide": 0.1, "elbow": 0.0, "finger": 0.1}


def test_info_with_joints(capsys) -> None:
    assert main(["info", "talos", "--joints", "arm_left_*"]) == 0
    out = capsys.readouterr().out
    assert "robot talos: n = 7 joints" in out and "locked (25) leg_left_1_joint = 0" in out
    assert "too big" not in out


def test_run_config_robot_with_joints(tmp_path, capsys) -> None:
    (tmp_path / "tree.urdf").write_text(TREE_URDF)
    study = tmp_path / "study.toml"
    study.write_text(
        'duration = 0.2\n[[robot]]\nsource = "tree.urdf"\njoints = ["shoulder", "side"]\n'
        "lock = { slide = -0.1 }\n"
    )
    out = tmp_path / "o"
    argv = ["run", "--config", str(study), "--controller", "ctc", "--quiet", "--no-figures"]
    assert main([*argv, "--out", str(out)]) == 0
    robot = json.loads((out / "summary.json").read_text())["robot"]
    assert robot["joint_names"] == ["shoulder", "side"]
    assert robot["locked"] == {"slide": -0.1, "elbow": 0.0, "finger": 0.1}
    # --joints on the command line replaces the file's, --lock adds to its locks.
    more = ["--joints", "side", "--lock", "elbow=0.2", "--out", str(tmp_path / "p")]
    assert main([*argv, *more]) == 0
    robot = json.loads((tmp_path / "p" / "summary.json").read_text())["robot"]
    assert robot["joint_names"] == ["side"]
    assert robot["locked"] == {"slide": -0.1, "shoulder": 0.0, "elbow": 0.2, "finger": 0.2}


def test_panda_with_its_fingers_runs(tmp_path) -> None:
    from genfuzz.robots import load_robot

    urdf = load_robot("panda").urdf
    argv = ["run", str(urdf), "--controller", "ctc", "--duration", "0.2", "--quiet"]
    assert main([*argv, "--no-figures", "--out", str(tmp_path / "o")]) == 0


def test_compare_with_joints_and_lock(tmp_path, capsys) -> None:
    (tmp_path / "tree.urdf").write_text(TREE_URDF)
    argv = ["compare", str(tmp_path / "tree.urdf"), "--joints", "shoulder,side"]
    argv += ["--lock", "slide=0.05", "--controller", "ctc", "--duration", "0.2", "--jobs", "1"]
    assert main([*argv, "--quiet", "--no-figures", "--out", str(tmp_path / "o")]) == 0
    row = json.loads((tmp_path / "o" / "compare.json").read_text())[0]
    assert row["joint_names"] == ["shoulder", "side"] and row["joint_units"] == ["rad", "rad"]
