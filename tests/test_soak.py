"""The one-hour soak (benchmarks/soak.py); slow: run with ``pytest -m slow``."""

from __future__ import annotations

import importlib.util

import pytest

from tests.conftest import ROOT


@pytest.mark.slow
def test_one_hour_of_the_paper_scenario() -> None:
    spec = importlib.util.spec_from_file_location("soak", ROOT / "benchmarks" / "soak.py")
    assert spec and spec.loader
    soak = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(soak)
    figures = soak.soak(hours=1.0)
    assert figures["finite"]
    assert figures["max_theta_f_norm"] <= figures["bound_f"] + 1e-9
    assert figures["max_theta_m_norm"] <= figures["bound_m"] + 1e-9
    assert figures["rss_mib_growth_after_10_percent"] < 20.0  # flat
    # Still tracking at the end of the hour.
    assert max(figures["max_abs_error_per_10_min"][-1]) < 0.1


@pytest.mark.parametrize("scenario", [None, "realistic"])
def test_soak_script_runs_briefly(tmp_path, scenario) -> None:
    spec = importlib.util.spec_from_file_location("soak", ROOT / "benchmarks" / "soak.py")
    assert spec and spec.loader
    soak = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(soak)
    figures = soak.soak(hours=2.0 / 3600.0, record_every=10, scenario_name=scenario)
    assert figures["finite"] and figures["steps"] == 2000
    assert figures["scenario"] == (scenario or "paper")
    assert figures["rho_window_s"] == 1.0 and len(figures["rho_change_in_window"]) == 2
    assert figures["sensing"].startswith("encoders" if scenario else "ideal")
