"""genfuzz.runner: several controllers, divergence, interruption, output folders."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from genfuzz import OutputError, paper_computed_torque, paper_controller, paper_scenario
from genfuzz.runner import run
from tests.conftest import ROOT, TWOLINK


def test_divergence_is_recorded_and_the_others_still_run(tmp_path, twolink) -> None:
    scenario = paper_scenario().with_(duration=2.0)
    controllers = {
        "printed": paper_controller(m_law="printed"),
        "ctc": paper_computed_torque(twolink),
    }
    report = run(twolink, scenario, controllers, tmp_path / "out", figures=False)
    assert len(report.errors) == 1 and report.errors[0].startswith("printed: diverged at t = ")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    bad, good = summary["controllers"]["printed"], summary["controllers"]["ctc"]
    assert bad["diverged"] is True and 0 < bad["stopped_at"] < 1.0
    assert bad["message"].startswith("diverged at t = ")
    assert good["diverged"] is False and good["samples"] == 2000
    rows = (tmp_path / "out" / "printed.csv").read_text().splitlines()
    assert len(rows) - 1 == bad["samples"] == round(bad["stopped_at"] / 1e-3)


def test_cli_exit_code_on_divergence(tmp_path, monkeypatch, capsys) -> None:
    from genfuzz import runner
    from genfuzz.cli import main

    monkeypatch.setitem(
        runner.CONTROLLERS, "afismc", lambda robot, sc: paper_controller(m_law="printed")
    )
    code = main(
        [
            "run",
            str(TWOLINK),
            "--duration",
            "2",
            "--quiet",
            "--no-figures",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert code == 1
    err = capsys.readouterr().err
    assert err.startswith("genfuzz: error: afismc: diverged at t = ")
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["controllers"]["afismc"]["diverged"] is True
    assert summary["controllers"]["ctc"]["diverged"] is False


def test_a_second_run_replaces_the_folder_whole(tmp_path, twolink) -> None:
    out = tmp_path / "out"
    scenario = paper_scenario().with_(duration=0.2)
    run(twolink, scenario, ["afismc", "ctc"], out, figures=True)
    assert (out / "afismc.csv").exists() and (out / "tracking_ctc.png").exists()
    report = run(twolink, scenario, ["ctc"], out, figures=False)
    assert sorted(p.name for p in out.iterdir()) == ["ctc.csv", "summary.json"]
    assert sorted(p.name for p in report.files) == ["ctc.csv", "summary.json"]
    # Nothing left beside it either.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_refuses_a_folder_that_is_not_a_run(tmp_path, twolink) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    with pytest.raises(OutputError) as info:
        run(twolink, paper_scenario().with_(duration=0.1), ["ctc"], out)
    assert str(info.value) == (
        f"{out}: exists and is not a genfuzz run folder (no summary.json); choose another --out"
    )
    assert (out / "thesis.tex").read_text() == "precious"


def _cpu_seconds(pid: int) -> float:
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_ctrl_c_writes_what_was_simulated_and_exits_130(tmp_path, twolink) -> None:
    # Compile (or load) the numba kernels here first, so that the child only loads them.
    run(twolink, paper_scenario().with_(duration=0.01), ["afismc", "ctc"], tmp_path / "warm")
    out = tmp_path / "o"
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "genfuzz",
            "run",
            str(TWOLINK),
            "--out",
            str(out),
            "--no-figures",
            "--quiet",
            "--controller",
            "afismc,ctc",
            "--duration",
            "3600",  # long enough to be interrupted whatever the speed
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    # Wait until it has spent enough CPU time to be simulating (past the imports).
    deadline = time.monotonic() + 120
    while _cpu_seconds(proc.pid) < 8.0 and time.monotonic() < deadline:
        assert proc.poll() is None
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert "genfuzz: interrupted at t = " in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True
    assert list(summary["controllers"]) == ["afismc"]  # ctc never started
    afismc = summary["controllers"]["afismc"]
    assert 0 < afismc["stopped_at"] < 3600.0
    data = np.loadtxt(out / "afismc.csv", delimiter=",", skiprows=1, ndmin=2)
    assert data.shape[0] == afismc["samples"] > 0


def test_run_files_are_readable_by_others(tmp_path, twolink) -> None:
    old = os.umask(0o022)
    try:
        run(twolink, paper_scenario().with_(duration=0.1), ["ctc"], tmp_path / "o", figures=False)
    finally:
        os.umask(old)
    for path in [tmp_path / "o", *(tmp_path / "o").iterdir()]:
        assert path.stat().st_mode & 0o044 == 0o044, path
