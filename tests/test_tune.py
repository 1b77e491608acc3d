"""Gain tuning and gains files (genfuzz/studies/tune.py, genfuzz/studies/gains.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from genfuzz.cli import main
from genfuzz.config import Study
from genfuzz.exceptions import ConfigError
from genfuzz.studies.gains import load_gains, with_gains, write_gains
from genfuzz.studies.store import ROWS
from genfuzz.studies.tune import objective, scaled

TUNE = ["tune", "twolink", "--controller", "smc", "--trials", "3", "--samples", "2",
        "--holdout", "2", "--scheduler", "serial", "--quiet"]  # fmt: skip


SAMPLES = """\
duration = 1.0
[study]
seed = 1
[study.payload]
mass = { uniform = [0.0, 2.0] }
time = 0.2
[study.model_error]
mass = 0.2
"""


def test_tune_writes_gains_that_run_reads_and_resumes(tmp_path: Path, capsys) -> None:
    out = tmp_path / "tune"
    (tmp_path / "samples.toml").write_text(SAMPLES)
    tune = [*TUNE, "--config", str(tmp_path / "samples.toml"), "--out", str(out)]
    assert main(tune) == 0
    gains = load_gains(out / "gains.toml")
    assert set(gains) == {"smc"} and set(gains["smc"]) == {"lam", "k", "phi"}
    report = json.loads((out / "tune.json").read_text())
    trials = report["trials"]
    assert [t["number"] for t in trials] == [0, 1, 2]
    assert trials[0]["params"] == {"lam": 1.0, "k": 1.0, "phi": 1.0}  # trial 0: the defaults
    best = min(t["value"] for t in trials)
    assert best <= trials[0]["value"]
    assert report["gains"] == gains["smc"]
    assert report["holdout"]["samples"] == 2
    held = [json.loads(line) for line in (out / ROWS).read_text().splitlines()]
    assert sum(r["sample"] >= 1_000_000 for r in held) == 4  # 2 held out × (default, tuned)
    for name in ("tune_holdout.png", "tune_history.png"):
        assert (out / name).stat().st_size > 10_000
    assert "| default |" in (out / "tune.md").read_text()
    # run again: every trial and row is there, nothing is recomputed
    before = (out / ROWS).read_text()
    assert main(tune) == 0
    assert (out / ROWS).read_text() == before
    assert len(json.loads((out / "tune.json").read_text())["trials"]) == 3


def test_run_and_compare_take_gains_files(tmp_path: Path, capsys) -> None:
    gains = write_gains(tmp_path / "gains.toml", {"smc": {"k": 60.0, "phi": 0.02}})
    base = ["--controller", "smc", "--duration", "0.2", "--quiet", "--no-figures"]
    summaries = []
    for extra in ([], ["--gains", str(gains)]):
        out = tmp_path / f"run{len(extra)}"
        assert main(["run", "twolink", *base, "--out", str(out), *extra]) == 0
        summaries.append(json.loads((out / "summary.json").read_text())["controllers"]["smc"])
    assert summaries[0]["rms_tau"] != summaries[1]["rms_tau"]
    rows = []
    for extra in ([], ["--gains", str(gains)]):
        out = tmp_path / f"cmp{len(extra)}"
        assert main(["compare", "twolink", *base, "--jobs", "1", "--out", str(out), *extra]) == 0
        rows.append(json.loads((out / "compare.json").read_text())[0])
    assert rows[0]["rms_tau"] != rows[1]["rms_tau"]
    assert rows[1]["rms_tau"] == summaries[1]["rms_tau"]


def test_gains_files_round_trip(tmp_path: Path) -> None:
    path = write_gains(
        tmp_path / "g.toml", {"afismc": {"c": 2.5, "phi": [0.1, 0.2], "rho_max": float("inf")}},
        ["a comment"],
    )  # fmt: skip
    assert path.read_text().startswith("# a comment\n\n[controllers.afismc]\nc = 2.5\n")
    assert load_gains(path) == {"afismc": {"c": 2.5, "phi": [0.1, 0.2], "rho_max": float("inf")}}


def test_with_gains_keeps_the_controllers_that_run() -> None:
    study = Study(controllers={"ctc": {"kp": 50.0}})
    out = with_gains(study, {"ctc": {"kv": 20.0}, "smc": {"k": 3.0}}, ["ctc"])
    assert dict(out.controllers) == {"ctc": {"kp": 50.0, "kv": 20.0}}
    assert list(with_gains(Study(), {"smc": {"k": 3.0}}, ["afismc", "smc"]).controllers) == [
        "afismc",
        "smc",
    ]


def test_a_gains_file_holds_gains_only(tmp_path: Path) -> None:
    path = tmp_path / "g.toml"
    path.write_text('robot = "ur5"\n[controllers.ctc]\nkp = 1\n')
    with pytest.raises(ConfigError) as info:
        load_gains(path)
    assert str(info.value) == (
        f"{path}: a gains file holds only [controllers.NAME] tables, found 'robot'"
    )


def test_objective_penalises_chattering_above_the_defaults_only() -> None:
    base = {"p95": 0.1, "chattering": 100.0}
    assert objective({"p95": 0.05, "chattering": 80.0}, base) == 0.05
    assert objective({"p95": 0.05, "chattering": 100.0}, base) == 0.05
    # More chattering never scores better than the defaults (J = 0.1), however small the error.
    assert objective({"p95": 0.05, "chattering": 150.0}, base) == pytest.approx(0.1 + 0.1 * 0.5)
    assert objective({"p95": 0.001, "chattering": 101.0}, base) > objective(base, base)
    assert objective({"p95": 0.2, "chattering": 150.0}, base) == pytest.approx(0.2 + 0.1 * 0.5)
    assert objective({"p95": float("inf"), "chattering": 1.0}, base) == pytest.approx(10.0)
    assert scaled({"c": 2.0, "kd": [1.0, 3.0]}, {"c": 0.5, "kd": 2.0}) == {"c": 1.0, "kd": [2, 6]}
    per_entry = {"gamma_m": [[1.0, 2.0], [3.0, 4.0]]}  # afismc's γ_m is (n, n)
    assert scaled(per_entry, {"gamma_m": 0.5}) == {"gamma_m": [[0.5, 1.0], [1.5, 2.0]]}


def test_an_untunable_controller(capsys) -> None:
    code = main(["tune", "twolink", "--controller", "nope", "--scheduler", "serial"])
    assert code == 2
    assert capsys.readouterr().err.strip() == (
        "genfuzz: error: --controller: cannot tune 'nope'; tunable: afismc, afismc-prior, smc, "
        "ctc, slotine-li, pdg"
    )


def test_a_study_takes_gains_from_the_command_line_and_its_file(tmp_path: Path) -> None:
    from tests.test_studies import tiny

    study = tiny(tmp_path, samples=1)
    gains = write_gains(tmp_path / "gains.toml", {"smc": {"k": 40.0}})
    base = ["study", str(study), "--scheduler", "serial", "--quiet", "--no-figures"]
    rows = {}
    for name, extra in {"file": [], "cli": ["--gains", str(gains)]}.items():
        assert main([*base, "--out", str(tmp_path / name), *extra]) == 0
        rows[name] = {
            r["controller"]: r
            for r in map(json.loads, (tmp_path / name / ROWS).read_text().splitlines())
        }
    assert rows["file"]["ctc"] == {**rows["cli"]["ctc"], "wall_s": rows["file"]["ctc"]["wall_s"]}
    assert rows["file"]["smc"]["hash"] != rows["cli"]["smc"]["hash"]  # k = 15 → 40
    assert rows["file"]["smc"]["chattering"] != rows["cli"]["smc"]["chattering"]
    # [study] gains = "gains.toml" in the file does the same as --gains
    text = study.read_text().replace("seed = 3\n", 'seed = 3\ngains = "gains.toml"\n')
    study.write_text(text)
    assert main([*base, "--out", str(tmp_path / "inline")]) == 0
    inline = {
        r["controller"]: r
        for r in map(json.loads, (tmp_path / "inline" / ROWS).read_text().splitlines())
    }
    assert inline["smc"]["hash"] == rows["cli"]["smc"]["hash"]


def test_tune_afismc_with_per_entry_gains(tmp_path: Path) -> None:
    """afismc's γ_m is per entry, (n, n): scaled, written, reported and read back."""
    out = tmp_path / "tune"
    (tmp_path / "samples.toml").write_text(SAMPLES)
    tune = ["tune", "double_pendulum", "--controller", "afismc", "--trials", "2", "--samples",
            "1", "--holdout", "1", "--scheduler", "serial", "--quiet",
            "--config", str(tmp_path / "samples.toml"), "--out", str(out)]  # fmt: skip
    assert main(tune) == 0
    gains = load_gains(out / "gains.toml")["afismc"]
    gamma_m = gains["gamma_m"]
    assert len(gamma_m) == 2 and all(len(row) == 2 for row in gamma_m)
    assert "| gamma_m | [[" in (out / "tune.md").read_text()


def test_tune_takes_a_named_scenario() -> None:
    """Issue 20: ``genfuzz tune NAME --scenario realistic`` tunes on the real arm's loop."""
    from genfuzz.studies.tune import check_tune

    study = check_tune("twodof", "afismc-prior", None, 2, scenario="realistic")
    assert study.config.scenarios == ("realistic",)
    with pytest.raises(ConfigError, match="unknown scenario 'real'"):
        check_tune("twodof", "afismc-prior", None, 2, scenario="real")
