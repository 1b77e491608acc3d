"""``genfuzz bench``: it runs and writes JSON of the right shape (no timed assertions)."""

from __future__ import annotations

import json

from genfuzz.bench import TARGETS, format_bench, run_bench
from genfuzz.cli import main


def test_quick_bench_report_shape() -> None:
    report = run_bench(quick=True)
    assert set(report) == {"machine", "quick", "figures", "step_vs_n", "latency"}
    assert {"cpu", "cores", "python", "numpy", "pinocchio", "numba"} <= set(report["machine"])
    names = [f["name"] for f in report["figures"]]
    assert names == ["paper_sim", "step_ur5", "step_panda"]
    for figure in report["figures"]:
        assert figure["min"] <= figure["median"] <= figure["max"]
        assert figure["target"] == TARGETS[figure["name"]][0]
        assert isinstance(figure["met"], bool)
    rows = report["step_vs_n"]
    assert [r["n"] for r in rows] == [1, 2, 3]
    assert all("dense_us" in r and r["ratio_dense"] > 0 for r in rows[:2])
    assert "growth" in rows[1]
    assert [r["structure"] for r in rows] == ["full"] * 3
    text = format_bench(report)
    assert "step cost and memory against n" in text and "step latency" in text
    (lat,) = report["latency"]
    assert lat["robot"] == "ur5" and lat["steps"] == 1000
    assert lat["median_us"] <= lat["p99_us"] <= lat["p999_us"] <= lat["max_us"]
    assert 0 <= lat["over_period"] <= lat["steps"]


def test_cli_bench_writes_json(tmp_path, capsys) -> None:
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["quick"] is True and len(data["figures"]) == 3
    assert "paper_sim" in capsys.readouterr().out


def test_cli_bench_rejects_bad_repeats(capsys) -> None:
    assert main(["bench", "--repeats", "0"]) == 2
    assert capsys.readouterr().err == "genfuzz: error: --repeats must be >= 1, got 0\n"
