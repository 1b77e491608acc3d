"""Section 5 of the paper, closed loop."""

from __future__ import annotations

import numpy as np
import pytest

from genfuzz import (
    DivergenceError,
    compute_metrics,
    paper_computed_torque,
    paper_controller,
    paper_reference,
    paper_scenario,
    simulate,
    simulate_scenario,
)


@pytest.fixture(scope="module")
def paper_runs(twolink):
    sc = paper_scenario()
    runs = {}
    for ctrl in (paper_controller(), paper_computed_torque(twolink)):
        runs[ctrl.name] = simulate_scenario(twolink, ctrl, sc)
    return sc, runs


def _rms(e):
    return np.sqrt(np.mean(e**2, axis=0))


def test_fuzzy_controller_learns(paper_runs) -> None:
    sc, runs = paper_runs
    res = runs["afismc"]
    assert res.complete and not res.diverged
    early, late = _rms(res.e[res.t < 20]), _rms(res.e[res.t >= 40])
    assert np.all(late < early)
    m = compute_metrics(res, sc.tail_s)
    assert max(m.rms_error_tail) <= 0.05


def test_parameters_stay_within_bounds(paper_runs) -> None:
    _, runs = paper_runs
    tel = runs["afismc"].telemetry
    assert np.all(tel["theta_f_norm"] <= 40.0 + 1e-9)  # ball projection, M_f
    assert np.all(tel["theta_m_norm"] <= 80.0 + 1e-9)  # M_m
    assert np.all(np.diff(tel["rho"], axis=0) >= 0)  # ρ̇ = γ_ρ |s| ≥ 0


def test_computed_torque_keeps_a_steady_state_error(paper_runs) -> None:
    sc, runs = paper_runs
    ctc = compute_metrics(runs["ctc"], sc.tail_s)
    fuzzy = compute_metrics(runs["afismc"], sc.tail_s)
    # The payload change leaves computed torque with a persistent error...
    assert min(ctc.rms_error_tail) > 0.05
    # ... that the adaptive controller removes.
    assert all(f < c / 3 for f, c in zip(fuzzy.rms_error_tail, ctc.rms_error_tail))


def test_printed_m_law_with_u_equal_tau_never_moves(twolink) -> None:
    """Deviation D1: (27) with u_j = τ_j and θ_m(0) = 0 keeps τ = 0: the arm falls."""
    sc = paper_scenario()
    res = simulate(twolink, paper_controller(m_law="printed-tau"), sc.reference, 5.0, q0=sc.q0)
    assert np.all(res.tau == 0.0)
    assert np.all(res.telemetry["theta_m_norm"] == 0.0)
    assert np.max(np.abs(res.e)) > 2.0  # the arm falls


def test_printed_m_law_with_u_equal_a_diverges(twolink) -> None:
    """Deviation D1: (27) with u = a and the printed + sign diverges within a second."""
    sc = paper_scenario()
    with pytest.raises(DivergenceError) as info:
        simulate(
            twolink,
            paper_controller(m_law="printed"),
            sc.reference,
            10.0,
            q0=sc.q0,
            uncertainty=sc.uncertainty,
        )
    assert info.value.time < 1.0


def test_paper_reference() -> None:
    ref = paper_reference()
    t = 0.7
    sample = ref(t)
    np.testing.assert_allclose(sample.q, [np.sin(t), 0.8 * np.cos(t)])
    np.testing.assert_allclose(sample.dq, [np.cos(t), -0.8 * np.sin(t)])
    np.testing.assert_allclose(sample.ddq, [-np.sin(t), -0.8 * np.cos(t)])


def test_paper_payload_profile() -> None:
    p1, p2 = paper_scenario().uncertainty.payloads
    assert 1.0 + p1.mass(0.0) == 1.0 and 1.0 + p1.mass(60.0) == pytest.approx(2.2)
    assert 1.0 + p2.mass(0.0) == 1.0 and 1.0 + p2.mass(60.0) == pytest.approx(0.6)
