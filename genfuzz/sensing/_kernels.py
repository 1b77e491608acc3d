"""Compiled per-sample passes of the sensor and the actuator (one call each per step)."""

from __future__ import annotations

import numpy as np
from numba import njit

#: Velocity modes of the sensor kernel.
MEASURED, DIFFERENCE, TRACKER = 0, 1, 2


@njit(cache=True)
def measure(
    q: np.ndarray,
    dq: np.ndarray,
    bias: np.ndarray,
    q_std: np.ndarray,
    dq_std: np.ndarray,
    step: np.ndarray,
    noise: np.ndarray,
    mode: int,
    dt: float,
    a: float,
    b: float,
    x: np.ndarray,
    v: np.ndarray,
    ring_q: np.ndarray,
    ring_dq: np.ndarray,
    head: int,
) -> tuple[np.ndarray, np.ndarray, int]:  # pragma: no cover - compiled
    """One sample: encoder q, estimated or measured q̇, through the delay line.

    q_m = step · round((q + bias + σ_q ν) / step) (no rounding where step is 0);
    q̇ per ``mode``: measured (q̇ + σ_q̇ ν'), finite difference low-passed
    (x: last q_m, v: filtered q̇, a = 1 − exp(−2π f_c dt)), or an α-β tracker
    (x, v: its state; a = α, b = β). The new sample enters the ring at
    ``head``; the output is the oldest (``len(ring) − 1`` samples ago).
    Returns new arrays (q_out, q̇_out) and the next head.
    """
    n = q.shape[0]
    depth = ring_q.shape[0]
    for i in range(n):
        qm = q[i] + bias[i] + q_std[i] * noise[i]
        if step[i] > 0.0:
            qm = step[i] * np.round(qm / step[i])
        if mode == MEASURED:
            vm = dq[i] + dq_std[i] * noise[n + i]
        elif mode == DIFFERENCE:
            raw = (qm - x[i]) / dt
            x[i] = qm
            v[i] += a * (raw - v[i])
            vm = v[i]
        else:
            predicted = x[i] + dt * v[i]
            r = qm - predicted
            x[i] = predicted + a * r
            v[i] += (b / dt) * r
            vm = v[i]
        ring_q[head, i] = qm
        ring_dq[head, i] = vm
    head = (head + 1) % depth
    return ring_q[head].copy(), ring_dq[head].copy(), head


@njit(cache=True)
def actuate(
    u: np.ndarray,
    ring: np.ndarray,
    head: int,
    y: np.ndarray,
    beta: float,
    max_change: np.ndarray,
    limited: bool,
    out: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """One sample of the drive: delay line, rate limit, first-order lag; returns the next head.

    The command ``u`` enters the ring at ``head``; the oldest leaves it; its
    change is clipped to ±``max_change`` (rate limit · dt) when ``limited``;
    the lag y ← y + β (u' − y) (β = 1 − exp(−dt/T), 1 for no lag) gives
    ``out`` (= y).
    """
    depth = ring.shape[0]
    for i in range(u.shape[0]):
        ring[head, i] = u[i]
    head = (head + 1) % depth
    for i in range(u.shape[0]):
        target = ring[head, i]
        if limited:
            d = target - y[i]
            if d > max_change[i]:
                target = y[i] + max_change[i]
            elif d < -max_change[i]:
                target = y[i] - max_change[i]
        y[i] += beta * (target - y[i])
        out[i] = y[i]
    return head
