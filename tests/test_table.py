"""genfuzz.report.table: the run table, from the one typed Summary."""

from __future__ import annotations

import math

from genfuzz import paper_scenario
from genfuzz.report.summary import Summary, build_summary
from genfuzz.report.table import _num, _rate, format_table
from genfuzz.runner import run


def test_the_table_of_a_run_is_the_table_of_its_summary_json(tmp_path, twolink) -> None:
    report = run(
        twolink, paper_scenario().with_(duration=0.05), ["ctc"], tmp_path / "o", figures=False
    )
    assert isinstance(report.summary, Summary)
    table = format_table(report.summary)
    assert format_table(Summary.read(tmp_path / "o" / "summary.json")) == table
    lines = table.splitlines()
    assert lines[0] == "twolink: 0.05 s at dt = 0.001 s, tail = last 0.0167 s"
    assert lines[3].split()[:2] == ["ctc", "joint1"] and lines[4].split()[0] == "joint2"


def test_the_loop_is_named_where_it_is_not_the_default(twolink) -> None:
    from genfuzz.scenarios import scenario_variant

    scenario = scenario_variant(twolink, paper_scenario().with_(duration=0.05), "realistic")
    table = format_table(build_summary(twolink, scenario, [], plant="mujoco"))
    assert table.splitlines()[1:4] == [
        "plant: mujoco",
        f"sensing: {scenario.sensing.describe()}",
        f"actuation: {scenario.actuation.describe()}",
    ]


def test_a_number_the_summary_does_not_hold_is_a_dash() -> None:
    for missing in (None, math.nan, math.inf):
        assert _num(missing) == "—" and _rate([missing], 0) == "—"
    assert _num(0.12345) == "0.1235" and _num(1.5e-4) == "1.50e-04" and _num(56.62, 1) == "56.6"
    assert _rate([296.4], 0) == "296" and _rate([1.2e5], 0) == "1.20e+05"
