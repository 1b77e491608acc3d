"""Tracking and effort metrics of a :class:`~genfuzz.result.SimResult`."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from . import _checks
from .result import SimResult

#: Default tolerance band of :func:`settling_time` [rad].
DEFAULT_TOLERANCE = 0.05


@dataclass(frozen=True)
class Metrics:
    """Per-joint figures of one run; lists have one entry per joint.

    Attributes:
        rms_error: RMS of e = q − q_d over the whole run [rad].
        rms_error_tail: RMS of e over the tail [rad].
        max_abs_error: max |e| over the whole run [rad].
        max_abs_error_tail: max |e| over the tail [rad].
        max_abs_tau: max |τ| applied [N·m].
        rms_tau: RMS of τ [N·m].
        effort: Control effort ∫ τ² dt [N²·m²·s].
        chattering: Total variation of the applied τ per second, Σ_k |τ_{k+1} − τ_k| / T
            [N·m/s] (T the span of the samples): what shakes the arm.
        peak_torque_rate: max_k |τ_{k+1} − τ_k| / dt [N·m/s], the largest torque
            slew between two samples (with ``record_every`` > 1 the samples
            kept: a lower bound).
        settling_time: First time after which |e| stays within the tolerance
            [s] (None if it never does).
        tolerance: The band of ``settling_time`` [rad].
        tail_s: Length of the tail [s].
        saturated_steps: Steps where some torque was clipped to its limit.
        samples: Number of samples.

    """

    rms_error: list[float]
    rms_error_tail: list[float]
    max_abs_error: list[float]
    max_abs_error_tail: list[float]
    max_abs_tau: list[float]
    rms_tau: list[float]
    effort: list[float]
    chattering: list[float]
    peak_torque_rate: list[float]
    settling_time: list[float | None]
    tolerance: float
    tail_s: float
    saturated_steps: int
    samples: int

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-ready)."""
        return asdict(self)


def compute_metrics(
    result: SimResult, tail_s: float, tolerance: float = DEFAULT_TOLERANCE
) -> Metrics:
    """Metrics of ``result``; the tail is the last ``tail_s`` seconds of the duration.

    For a run that stopped early the tail is still measured against the
    asked-for duration, so it may hold few or no samples (then NaN). Samples
    unevenly spaced (a clocked plant that missed ticks) weigh the effort, the
    chattering and the torque rate by their recorded times.

    Args:
        result: The recorded run.
        tail_s: Length of the tail [s], > 0.
        tolerance: Settling band [rad or m], > 0: a joint has settled once |e| stays within it.

    """
    tail_s = _checks.positive("tail_s", tail_s)
    tolerance = _checks.positive("tolerance", tolerance)
    n, dt = result.n, result.dt
    e, tau = result.e, result.tau
    end = result.duration if result.duration > 0 else (result.t[-1] + dt if result.t.size else 0.0)
    tail = result.t >= end - tail_s - 1e-9 * max(end, 1.0)
    held = _held(result)  # [s] per sample where unevenly spaced, else None (dt each)
    span = result.t.size * dt if held is None else float(held.sum())
    if result.t.size >= 2:
        steps = np.abs(np.diff(tau, axis=0))  # (T − 1, n) [N·m]
        chattering = steps.sum(axis=0) / span
        peak_rate = steps.max(axis=0) / dt if held is None else (steps / held[:-1, None]).max(0)
    else:
        chattering = peak_rate = np.zeros(n)
    effort = (tau**2).sum(axis=0) * dt if held is None else (tau**2 * held[:, None]).sum(axis=0)
    return Metrics(
        rms_error=_rms(e),
        rms_error_tail=_rms(e[tail]),
        max_abs_error=_max_abs(e),
        max_abs_error_tail=_max_abs(e[tail]),
        max_abs_tau=_max_abs(tau),
        rms_tau=_rms(tau),
        effort=[float(x) for x in effort] if tau.size else [0.0] * n,
        chattering=[float(x) for x in chattering],
        peak_torque_rate=[float(x) for x in peak_rate],
        settling_time=settling_time(result, tolerance),
        tolerance=tolerance,
        tail_s=tail_s,
        saturated_steps=int(result.saturated_steps),
        samples=int(result.t.size),
    )


def _held(result: SimResult) -> np.ndarray | None:
    """How long each sample's torque was held [s], (T,), if the samples are unevenly spaced.

    t_{k+1} − t_k, and ``result.dt`` for the last; None when every gap is
    ``result.dt`` (the loop's own clock), so those runs weigh each sample dt.
    """
    t, dt = result.t, result.dt
    if t.size < 2:
        return None
    gaps = np.diff(t)
    if np.allclose(gaps, dt, rtol=1e-6, atol=0.0):
        return None
    return np.append(gaps, dt)


def settling_time(result: SimResult, tolerance: float) -> list[float | None]:
    """Per joint, the time to enter and stay inside |e| ≤ ``tolerance`` [s].

    The first sample time after which |e| stays ≤ ``tolerance`` to the end;
    None if the last sample is outside, or the run stopped early.
    """
    out: list[float | None] = []
    if result.t.size == 0:
        return [None] * result.n
    if not result.complete:  # stopped early: "until the end" is unknown
        return [None] * result.n
    outside = np.abs(result.e) > tolerance
    for j in range(result.n):
        idx = np.flatnonzero(outside[:, j])
        if idx.size == 0:
            out.append(float(result.t[0]))
        elif idx[-1] + 1 < result.t.size:
            out.append(float(result.t[idx[-1] + 1]))
        else:
            out.append(None)
    return out


def _rms(x: np.ndarray) -> list[float]:
    if x.shape[0] == 0:
        return [float("nan")] * x.shape[1]
    return [float(v) for v in np.sqrt(np.mean(x**2, axis=0))]


def _max_abs(x: np.ndarray) -> list[float]:
    if x.shape[0] == 0:
        return [float("nan")] * x.shape[1]
    return [float(v) for v in np.max(np.abs(x), axis=0)]


@dataclass(frozen=True)
class Latency:
    """Wall time of the controller's steps inside a closed loop, against its period.

    Attributes:
        median_us: Median step [µs].
        p99_us: 99th percentile [µs].
        p999_us: 99.9th percentile [µs].
        max_us: Longest step [µs].
        over_period: Steps that took longer than the period (a missed deadline
            on hardware).
        steps: Steps timed.
        period_s: The period [s].

    """

    median_us: float
    p99_us: float
    p999_us: float
    max_us: float
    over_period: int
    steps: int
    period_s: float

    def to_dict(self) -> dict[str, Any]:
        """The fields as a JSON-ready dict."""
        return asdict(self)


def step_latency(result: SimResult, period: float | None = None) -> Latency | None:
    """Step latency statistics of ``result`` (None if it timed no step).

    Args:
        result: A run of :func:`genfuzz.simulate`.
        period: The deadline [s]; the controller period ``result.dt /
            record_every`` is not known here, so the caller passes it (the
            scenario's dt); ``result.dt`` if None.

    """
    lat = result.step_latency
    if lat is None or lat.size == 0:
        return None
    period = float(result.dt if period is None else period)
    us = lat.astype(np.float64) * 1e6
    p50, p99, p999 = np.percentile(us, [50.0, 99.0, 99.9])
    return Latency(
        median_us=float(p50),
        p99_us=float(p99),
        p999_us=float(p999),
        max_us=float(us.max()),
        over_period=int(np.count_nonzero(lat > period)),
        steps=int(lat.size),
        period_s=period,
    )
