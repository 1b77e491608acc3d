"""genfuzz.report.summary: summary.json is one schema, written and read in one place."""

from __future__ import annotations

import json

import pytest

from genfuzz import paper_scenario
from genfuzz.exceptions import RunFolderError
from genfuzz.report.summary import Summary
from genfuzz.runner import run


@pytest.fixture(scope="module")
def written(tmp_path_factory, twolink):
    out = tmp_path_factory.mktemp("s") / "out"
    run(twolink, paper_scenario().with_(duration=0.05), ["ctc", "pdg"], out, figures=False)
    return out / "summary.json"


def test_what_the_runner_writes_reads_back_equal(written) -> None:
    data = json.loads(written.read_text())
    summary = Summary.read(written)
    assert summary.to_json() == data
    assert summary.robot.joint_names == ["joint1", "joint2"]
    assert list(summary.controllers) == ["ctc", "pdg"]


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda d: d.pop("robot"), "robot must be an object, got None"),
        (lambda d: d["robot"].update(n="two"), "robot.n must be an integer >= 1, got 'two'"),
        (
            lambda d: d["robot"].update(n=3),
            "robot.joint_names must be a list of 3 names, got ['joint1', 'joint2']",
        ),
        (lambda d: d.update(dt_s=0), "dt_s must be a finite number > 0, got 0"),
        (lambda d: d.update(controllers=[]), "controllers must be an object, got []"),
        (
            lambda d: d["controllers"]["ctc"].update(diverged="no"),
            "controllers.ctc.diverged must be true or false, got 'no'",
        ),
        (
            lambda d: d["controllers"]["ctc"].update(rms_error=[1]),
            "controllers.ctc.rms_error must be a list of 2 numbers, got [1]",
        ),
        (lambda d: d.update(interrupted=1), "interrupted must be true or false, got 1"),
    ],
)
def test_a_summary_of_the_wrong_shape_is_one_line(written, tmp_path, change, message) -> None:
    data = json.loads(written.read_text())
    change(data)
    path = tmp_path / "summary.json"
    path.write_text(json.dumps(data))
    with pytest.raises(RunFolderError) as info:
        Summary.read(path)
    assert str(info.value) == f"{path}: {message}"


@pytest.mark.parametrize(
    "text, message",
    [
        (b"[", "invalid JSON: Expecting value at byte 1"),
        (b"\xff", "not UTF-8 text (byte 0 is 0xff)"),
        (
            b"[" * 100000 + b"]" * 100000,
            "nested deeper than the limit of 64 levels (set GENFUZZ_MAX_DEPTH to raise it)",
        ),
        (b"7", "summary must be an object, got 7"),
    ],
)
def test_a_summary_that_is_not_json_is_one_line(tmp_path, text, message) -> None:
    path = tmp_path / "summary.json"
    path.write_bytes(text)
    with pytest.raises(RunFolderError) as info:
        Summary.read(path)
    assert str(info.value) == f"{path}: {message}"
