"""genfuzz info (genfuzz.info): every example-robot-data URDF answered in ≤ 10 s and ≤ 2 GB.

One helper process imports genfuzz once, then forks a child per URDF: the
child caps its address space at 2 GB (``RLIMIT_AS``) and its time at 10 s
(``SIGALRM``), writes stdout and stderr to files (what Pinocchio or urdfdom
print from C++ included), and runs ``genfuzz info``.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from genfuzz import Robot
from genfuzz.info import chains, describe, fits_full, full_consequents, suggest_joints
from genfuzz.robots import load_robot
from tests.conftest import ROOT, chain_urdf

LIMIT_BYTES = 2 * 2**30
LIMIT_S = 10

SHARE = Path(
    str(importlib.metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share"))
)
URDFS_ROOT = SHARE / "example-robot-data" / "robots"
URDFS = sorted(URDFS_ROOT.rglob("*.urdf"))

HELPER = textwrap.dedent(
    """
    import json, os, resource, signal, sys, tempfile, time
    import genfuzz.info, genfuzz.robots  # imported once, before the forks
    from genfuzz.cli import main
    limit_bytes, limit_s = int(sys.argv[1]), int(sys.argv[2])
    for path in sys.argv[3:]:
        out, err = tempfile.TemporaryFile(), tempfile.TemporaryFile()
        start = time.perf_counter()
        pid = os.fork()
        if pid == 0:
            os.dup2(out.fileno(), 1)
            os.dup2(err.fileno(), 2)
            resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))
            signal.alarm(limit_s)
            try:
                code = main(["info", path])
            except BaseException:
                import traceback
                traceback.print_exc()
                code = 99
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
        _, status = os.waitpid(pid, 0)
        wall = time.perf_counter() - start
        out.seek(0)
        err.seek(0)
        print(json.dumps({
            "urdf": path,
            "code": os.waitstatus_to_exitcode(status),
            "wall": wall,
            "stdout": out.read().decode("utf-8", "replace"),
            "stderr": err.read().decode("utf-8", "replace"),
        }), flush=True)
    """
)


@pytest.fixture(scope="module")
def answers() -> dict[str, dict]:
    """``genfuzz info`` on every URDF, in two helper processes (one per core)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    halves = [URDFS[0::2], URDFS[1::2]]
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", HELPER, str(LIMIT_BYTES), str(LIMIT_S), *map(str, half)],
            stdout=subprocess.PIPE,
            env=env,
            text=True,
        )
        for half in halves
    ]
    rows = {}
    for proc in procs:
        out, _ = proc.communicate(timeout=LIMIT_S * len(URDFS))
        for line in out.splitlines():
            row = json.loads(line)
            rows[row["urdf"]] = row
    return rows


def test_there_are_urdfs_to_try() -> None:
    assert len(URDFS) >= 60


@pytest.mark.parametrize("urdf", URDFS, ids=lambda p: str(p.relative_to(URDFS_ROOT)))
def test_info_answers(answers, urdf: Path) -> None:
    row = answers[str(urdf)]
    assert row["wall"] <= LIMIT_S, row
    if row["code"] == 0:
        assert row["stdout"].startswith("robot "), row
        assert "fuzzy systems" in row["stdout"], row
        assert row["stderr"] == "", row
    else:
        assert row["code"] in (1, 2), row  # not killed (-9, -14) nor a traceback (99)
        assert row["stdout"] == "", row
        lines = row["stderr"].splitlines()
        assert len(lines) == 1 and lines[0].startswith("genfuzz: error: "), row
        assert "Traceback" not in row["stderr"]


def test_most_urdfs_are_described(answers) -> None:
    """Most are described; the rest are refused for a named defect of the file.

    14 of the 69 break a physics check (an inertia that breaks the triangle
    inequality, a joint that moves no inertia), name no robot, or have a mimic
    joint Pinocchio cannot model: each in one line (test_info_answers).
    """
    described = [r for r in answers.values() if r["code"] == 0]
    assert len(described) >= len(URDFS) - 15
    reasons = (
        "triangle inequality", "not positive definite", "has no name", "mimic", "floating",
        "no movable joint", "cannot", "inertia",
    )  # fmt: skip
    for row in answers.values():
        if row["code"] != 0:
            assert any(r in row["stderr"] for r in reasons), row["stderr"]


def test_big_robot_gets_a_selection(answers) -> None:
    out = answers[str(SHARE / "example-robot-data/robots/talos_data/robots/talos_reduced.urdf")]
    text = out["stdout"]
    assert "past the budgets of the paper's full tensor-product rule base: n = 32 joints" in text
    assert "--joints 'arm_left_*' (7 joints)" in text
    assert "--joints 'leg_right_*' (6 joints)" in text


def test_consequent_counts() -> None:
    assert full_consequents(2) == (81 * 2, 9 * 4)
    assert full_consequents(7) == (3**14 * 7, 3**7 * 49)
    assert fits_full(6) and not fits_full(7)  # the 1 kHz step budget (docs/design.md)


def test_suggestions_follow_the_tree() -> None:
    tiago = load_robot("tiago")
    assert ("arm_*", 7) in suggest_joints(tiago)
    assert ("head_*", 2) in suggest_joints(tiago)
    talos = load_robot("talos")
    found = dict(suggest_joints(talos))
    assert found["arm_left_*"] == 7  # the gripper joint dropped to find a prefix
    assert found["leg_left_*"] == 6 and found["torso_*"] == 2
    # Every suggestion loads, and has the joints it announces.
    for pattern, k in suggest_joints(talos):
        assert load_robot("talos", joints=pattern.split(",")).n == k


def test_chains_of_a_branched_tree(write_urdf) -> None:
    text = chain_urdf(["revolute"] * 3)
    extra = (
        '<link name="b1"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        '<joint name="k1" type="revolute"><parent link="l0"/><child link="b1"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>'
    )
    robot = Robot.from_urdf(write_urdf(text.replace("</robot>", extra + "</robot>")))
    assert chains(robot) == [["j0"], ["j1", "j2"], ["k1"]]


def test_describe_shows_units_and_mimic(write_urdf) -> None:
    text = chain_urdf(["revolute", "prismatic", "revolute"]).replace(
        '<joint name="j2" type="revolute">',
        '<joint name="j2" type="revolute"><mimic joint="j0" multiplier="0.5" offset="0.1"/>',
    )
    robot = Robot.from_urdf(write_urdf(text))
    text = describe(robot)
    assert "mimic j2 = 0.5·j0 + 0.1 (not controlled)" in text
    assert "robot chain: n = 2 joints" in text
    j1 = next(line for line in text.splitlines() if line.startswith("j1 "))
    assert j1.split()[1:4] == ["prismatic", "-3", "3"]
    assert "m" in j1.split() and "m/s" in j1 and "50 N" in j1 and "N·m" not in j1
    assert "universes q: [" in text and "] rad, [" in text and "] m" in text
