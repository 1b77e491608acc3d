"""Metrics against hand-computed values (genfuzz/metrics.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from genfuzz import ConfigError, SimResult, compute_metrics


def result(e: list[list[float]], tau: list[list[float]], **kw) -> SimResult:
    e_arr, tau_arr = np.array(e, dtype=float), np.array(tau, dtype=float)
    t = 0.5 * np.arange(len(e))  # dt = 0.5 s
    zeros = np.zeros_like(e_arr)
    return SimResult(
        controller="x",
        joint_names=["a", "b"],
        dt=0.5,
        t=t,
        q=e_arr,
        dq=zeros,
        q_des=zeros,
        dq_des=zeros,
        tau=tau_arr,
        tau_cmd=tau_arr,
        duration=0.5 * len(e),
        **kw,
    )


# 4 samples over 2 s; the tail (last 1 s) is samples 2 and 3.
E = [[0.2, -1.0], [-0.1, 0.5], [0.03, 0.0], [-0.04, 0.06]]
TAU = [[1.0, 0.0], [3.0, -2.0], [2.0, 2.0], [2.0, 0.0]]


def test_hand_computed_values() -> None:
    m = compute_metrics(result(E, TAU, saturated_steps=3), tail_s=1.0, tolerance=0.05)
    assert m.rms_error == pytest.approx(
        [math.sqrt((0.04 + 0.01 + 0.0009 + 0.0016) / 4), math.sqrt((1 + 0.25 + 0 + 0.0036) / 4)]
    )
    assert m.rms_error_tail == pytest.approx(
        [math.sqrt((0.0009 + 0.0016) / 2), math.sqrt(0.0036 / 2)]
    )
    assert m.max_abs_error == pytest.approx([0.2, 1.0])
    assert m.max_abs_error_tail == pytest.approx([0.04, 0.06])
    assert m.max_abs_tau == pytest.approx([3.0, 2.0])
    assert m.rms_tau == pytest.approx([math.sqrt(18 / 4), math.sqrt(8 / 4)])
    assert m.effort == pytest.approx([18 * 0.5, 8 * 0.5])  # Σ τ² dt [N²·m²·s]
    # total variation / duration: |2|+|1|+0 = 3 and 2+4+2 = 8 over 2 s
    assert m.chattering == pytest.approx([1.5, 4.0])
    # joint a: outside at samples 0, 1 → inside from t = 1.0; b: last sample outside
    assert m.settling_time == [1.0, None]
    assert m.saturated_steps == 3 and m.samples == 4
    assert m.tail_s == 1.0 and m.tolerance == 0.05


def test_settling_time_always_inside_and_stopped_early() -> None:
    small = [[0.0, 0.0]] * 3
    assert compute_metrics(result(small, small), 1.0).settling_time == [0.0, 0.0]
    stopped = result(small, small, stopped_at=1.5, diverged=True)
    assert compute_metrics(stopped, 1.0).settling_time == [None, None]


def test_empty_tail_is_nan() -> None:
    r = result(E[:1], TAU[:1], stopped_at=0.5)
    r.duration = 10.0
    m = compute_metrics(r, tail_s=1.0)
    assert all(math.isnan(x) for x in m.rms_error_tail)
    assert m.chattering == [0.0, 0.0]


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"tail_s": 0.0}, "tail_s must be > 0, got 0.0"),
        ({"tolerance": -1}, "tolerance must be > 0, got -1"),
    ],
)
def test_arguments_are_checked(kw, message) -> None:
    args = {"tail_s": 1.0, **kw}
    with pytest.raises(ConfigError) as info:
        compute_metrics(result(E, TAU), **args)
    assert str(info.value) == message


def test_chattering_and_peak_torque_rate() -> None:
    """TV(τ)/T and max |Δτ|/dt per joint (TAU's steps: |Δτ| = [2, 1, 0], [2, 4, 2])."""
    m = compute_metrics(result(E, TAU), tail_s=1.0)
    assert m.chattering == pytest.approx([3.0 / 2.0, 8.0 / 2.0])  # T = 4 samples · 0.5 s
    assert m.peak_torque_rate == pytest.approx([2.0 / 0.5, 4.0 / 0.5])
    assert m.to_dict()["peak_torque_rate"] == m.peak_torque_rate


def test_unevenly_spaced_samples_weigh_by_their_times() -> None:
    """A clocked plant that missed a tick: sample 1 held 1 s, the others dt = 0.5 s."""
    r = result(E, TAU)
    r.t = np.array([0.0, 0.5, 1.5, 2.0])
    m = compute_metrics(r, tail_s=1.0)
    assert m.effort == pytest.approx([1 * 0.5 + 9 * 1.0 + 4 * 0.5 + 4 * 0.5, 4 * 1.0 + 4 * 0.5])
    assert m.chattering == pytest.approx([3.0 / 2.5, 8.0 / 2.5])  # over 2.5 s
    assert m.peak_torque_rate == pytest.approx([2.0 / 0.5, 4.0 / 1.0])
