"""Comparisons and their executors (genfuzz/compare.py, genfuzz/studies/executor.py)."""

from __future__ import annotations

import csv
import json

import pytest

from genfuzz import ConfigError
from genfuzz.compare import compare, make_jobs, markdown_table, summarize, write_outputs
from genfuzz.config import ConfigRobot, Study
from genfuzz.studies.executor import LocalProcessExecutor, SerialExecutor
from tests.conftest import TWOLINK

STUDY = Study(settings={"duration": 0.4}, controllers={"smc": {"k": 10.0}})


def jobs():
    return make_jobs([ConfigRobot(str(TWOLINK))], ["nominal", "friction"], ["ctc", "smc"], STUDY)


def strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def test_serial_and_process_executors_give_the_same_rows() -> None:
    seen = []
    serial = compare(jobs(), SerialExecutor(), lambda i, job, row: seen.append(i))
    parallel = compare(jobs(), LocalProcessExecutor(2))
    assert seen == [0, 1, 2, 3]
    assert strip(serial) == strip(parallel)
    assert [(r["scenario"], r["controller"]) for r in serial] == [
        ("nominal", "ctc"),
        ("nominal", "smc"),
        ("friction", "ctc"),
        ("friction", "smc"),
    ]
    assert serial[0]["robot"] == "twolink" and serial[0]["vs_ctc"] == 1.0
    assert len(serial[1]["rms_error_tail"]) == 2 and serial[1]["samples"] == 400


def test_executor_rejects_bad_worker_count() -> None:
    with pytest.raises(ConfigError, match="workers must be a positive integer, got 0"):
        LocalProcessExecutor(0)


def test_summarize_by_hand() -> None:
    m = {
        "rms_error_tail": [3.0, 4.0],
        "rms_error": [1.0, 1.0],
        "max_abs_error_tail": [0.5, 0.7],
        "rms_tau": [2.0, 0.0],
        "effort": [1.0, 2.0],
        "chattering": [0.5, 0.25],
        "settling_time": [1.0, None],
    }
    s = summarize(m)
    assert s["tail_rms_error"] == pytest.approx((12.5) ** 0.5)
    assert s["max_error_tail"] == 0.7 and s["rms_torque"] == pytest.approx(2**0.5)
    assert s["effort_total"] == 3.0 and s["chattering_total"] == 0.75
    assert s["settling_time_max"] is None


def test_outputs(tmp_path) -> None:
    rows = compare(jobs()[:2])
    files = write_outputs(rows, tmp_path, command="genfuzz compare x", markdown=tmp_path / "d/r.md")
    assert {f.name for f in files} == {
        "compare.json",
        "compare.csv",
        "compare.png",
        "compare.md",
        "r.md",
    }
    data = json.loads((tmp_path / "compare.json").read_text())
    assert [r["controller"] for r in data] == ["ctc", "smc"]
    assert {"robot", "scenario", "controller", "rms_error_tail", "chattering", "effort"} <= set(
        data[0]
    )
    with open(tmp_path / "compare.csv") as fh:
        table = list(csv.DictReader(fh))
    assert float(table[1]["rms_error_tail[1]"]) == pytest.approx(rows[1]["rms_error_tail"][1])
    md = (tmp_path / "compare.md").read_text()
    assert "genfuzz compare x" in md and markdown_table(rows) in md
    assert "![tail RMS error per controller](compare.png)" in md
    assert "](../compare.png)" in (tmp_path / "d/r.md").read_text()


def test_progress_display_without_a_terminal() -> None:
    import io

    from genfuzz.cli._progress import JobProgress

    stream = io.StringIO()
    show = JobProgress(stream, 2)
    row = {"robot": "twolink", "scenario": "payload", "controller": "smc", "wall_s": 1.25}
    show(0, None, row)
    show(1, None, {**row, "controller": "ctc"})
    assert stream.getvalue() == (
        "[1/2] twolink payload smc (1.2 s)\n[2/2] twolink payload ctc (1.2 s)\n"
    )


def test_compare_runs_the_realistic_scenario() -> None:
    """The realistic scenario's sensing reaches the loop: the same controller chatters more."""
    rows = compare(
        make_jobs([ConfigRobot(str(TWOLINK))], ["payload", "realistic"], ["ctc"], STUDY),
        SerialExecutor(),
    )
    assert [r["scenario"] for r in rows] == ["payload", "realistic"]
    assert rows[1]["chattering_total"] > rows[0]["chattering_total"]


def test_headers_carry_the_joints_units(tmp_path, write_urdf) -> None:
    from tests.conftest import chain_urdf

    rows = compare(jobs()[:1])
    head = markdown_table(rows).splitlines()[0]
    assert head.startswith(
        "| robot | scenario | controller | tail RMS e [rad] | ÷ ctc | tail max\\|e\\| [rad] | "
        "RMS τ [N·m] | ∫τ²dt [N²m²s] | TV(τ)/s [N·m/s] |"
    )
    slide = write_urdf(chain_urdf(["prismatic", "revolute"]))
    more = compare(make_jobs([ConfigRobot(str(slide))], ["nominal"], ["ctc"], STUDY))
    assert more[0]["joint_units"] == ["m", "rad"]
    head = markdown_table(rows + more).splitlines()[0]
    assert "tail RMS e [rad|m]" in head and "RMS τ [N·m|N]" in head and "[N²m²s|N²s]" in head
    write_outputs(rows + more, tmp_path, figure=False)
    with open(tmp_path / "compare.csv") as fh:
        table = list(csv.DictReader(fh))
    assert (table[0]["joint_units[0]"], table[0]["joint_units[1]"]) == ("rad", "rad")
    assert (table[1]["joint_units[0]"], table[1]["joint_units[1]"]) == ("m", "rad")
