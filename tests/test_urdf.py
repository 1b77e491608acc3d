"""genfuzz.urdf: what genfuzz accepts is exactly what urdfdom (Pinocchio) loads as written."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from genfuzz import RobotError
from genfuzz.robot import Robot
from genfuzz.urdf import captured_stderr, check_urdf_text, parse_number, urdfdom_error
from tests.conftest import ROOT, chain_urdf
from tests.error_inputs import INERTIAL, arm

#: Spellings of a number: each is judged by genfuzz and by urdfdom.
TOKENS = [
    "5",
    "5.0",
    " 5.0",
    "\t5",
    "+5",
    "-0",
    "5.",
    ".5",
    "+.5",
    "5.e3",
    "1e5",
    "1E+05",
    "0005",
    "  .5e-3",
    "1e-400",
    "5.0 ",
    " 5.0 ",
    "5\t",
    "1_0",
    "5 6",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "Infinity",
    "0x10",
    "0x1p3",
    "1e400",
    "5e",
    "5e+",
    "1,5",
    "5d0",
    "",
    "  ",
    ".",
    "-",
    "e5",
    "+-5",
    "- 5",
    "5e 3",
    "5f",
    "\u00a05",
    "\uff15",
    "٥",
]


def _urdfdom_mass(token: str) -> float | None:
    """The mass urdfdom loads for ``<mass value=TOKEN>``; None if it drops the inertial."""
    text = arm(inertial=INERTIAL.replace('value="1"', f'value="{token}"'))
    with captured_stderr() as captured:
        model = pin.buildModelFromXML(text)
    note = urdfdom_error("".join(captured))
    return None if note is not None else float(model.inertias[1].mass)


@pytest.mark.parametrize("token", TOKENS, ids=[repr(t) for t in TOKENS])
def test_numbers_are_read_as_urdfdom_reads_them(token) -> None:
    loaded = _urdfdom_mass(token)
    assert parse_number(token) == loaded
    text = arm(inertial=INERTIAL.replace('value="1"', f'value="{token}"'))
    if loaded is None:
        with pytest.raises(RobotError):
            check_urdf_text(text)
    elif loaded >= 0:
        check_urdf_text(text)


VECTORS = ["0.5 0 0", " 0.5 0 0 ", "0.5  0 0", "0.5 0", "0.5 0 0 0", "0.5 0 x", "0.5 0 nan"]


@pytest.mark.parametrize("xyz", VECTORS)
def test_vectors_are_split_as_urdfdom_splits_them(xyz) -> None:
    text = arm(inertial=INERTIAL.replace('xyz="0.5 0 0"', f'xyz="{xyz}"'))
    with captured_stderr() as captured:
        pin.buildModelFromXML(text)
    dropped = urdfdom_error("".join(captured)) is not None
    if dropped:
        with pytest.raises(RobotError):
            check_urdf_text(text)
    else:
        check_urdf_text(text)


def test_every_catalogue_robot_still_loads() -> None:
    from genfuzz.robots import CATALOGUE, load_robot

    for name in CATALOGUE:
        assert load_robot(name).n >= 1


def test_urdfdoms_notes_never_reach_the_terminal(tmp_path) -> None:
    path = tmp_path / "r.urdf"
    path.write_text(arm(inertial=INERTIAL.replace('xyz="0.5 0 0"', 'xyz="0.5 0 0\n"')))
    code = f"import sys\nfrom genfuzz.cli import main\nsys.exit(main(['info', {str(path)!r}]))\n"
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert proc.returncode == 1
    assert proc.stderr == (
        f"genfuzz: error: {path}: Pinocchio's URDF parser (urdfdom) refused part of it: "
        "Unable to parse component [0 ] to a double (while parsing a vector value)\n"
    )


def test_a_chain_over_the_joint_limit_is_refused_before_pinocchio(write_urdf, monkeypatch) -> None:
    path = write_urdf(chain_urdf(["revolute"] * 5000))
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path)
    assert str(info.value) == (
        f"{path}: 5000 joints exceed the limit of 2000 joints "
        "(set GENFUZZ_MAX_URDF_JOINTS to raise it)"
    )
    path = write_urdf(chain_urdf(["revolute"] * 12))
    monkeypatch.setenv("GENFUZZ_MAX_JOINTS", "10")
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path)
    assert str(info.value) == (
        f"{path}: 12 movable joints exceed the limit of 10 joints "
        "(set GENFUZZ_MAX_JOINTS to raise it)"
    )
    monkeypatch.setenv("GENFUZZ_MAX_JOINTS", "12")
    assert Robot.from_urdf(path).n == 12
    monkeypatch.setenv("GENFUZZ_MAX_JOINTS", "many")
    with pytest.raises(Exception) as info:
        Robot.from_urdf(path)
    assert str(info.value) == "GENFUZZ_MAX_JOINTS='many' must be a finite number > 0"


def test_a_large_file_is_refused_before_it_is_read(write_urdf, monkeypatch) -> None:
    path = write_urdf(arm() + " " * 3000)
    monkeypatch.setenv("GENFUZZ_MAX_URDF_MB", "0.002")
    opened = []
    real_open = open

    def spy(file, *args, **kwargs):  # type: ignore[no-untyped-def]
        opened.append(str(file))
        return real_open(file, *args, **kwargs)

    monkeypatch.setattr("builtins.open", spy)
    with pytest.raises(RobotError) as info:
        Robot.from_urdf(path)
    assert str(info.value) == (
        f"{path}: file is larger than the limit of 0.002 MB (set GENFUZZ_MAX_URDF_MB to raise it)"
    )
    assert str(path) not in opened


def test_a_fixed_link_with_a_noisy_inertia_is_not_judged(write_urdf) -> None:
    bad = INERTIAL.replace('izz="0.01"', 'izz="1"')  # breaks the triangle inequality
    text = arm().replace(
        '<link name="base"/>', f'<link name="base">{bad}</link>'
    )  # the root link: fixed, no part in the dynamics
    Robot.from_urdf(write_urdf(text))


def test_the_loaded_model_has_the_urdfs_mass(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(chain_urdf(["revolute", "prismatic"], masses=[2.0, 3.0])))
    assert robot.total_mass() == pytest.approx(5.0)
    assert np.all(np.isfinite(robot.mass_matrix(np.zeros(2))))
