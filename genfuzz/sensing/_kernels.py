"""Compiled per-sample passes of the sensor and the actuator (one call each per step).

Few arguments: numba's call overhead grows with each, so the state and the
parameters of each live in one 2-D array (rows of shape (n,)).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Velocity modes of the sensor kernel.
MEASURED, DIFFERENCE, TRACKER = 0, 1, 2

#: Rows of the sensor's array: bias, σ_q, σ_q̇, quantum, estimator state x and v, then the
#: delay line of q_m (``depth`` rows) and of q̇_m (``depth`` rows).
BIAS, Q_STD, DQ_STD, QUANTUM, X, V, RING = 0, 1, 2, 3, 4, 5, 6

#: Rows of the actuator's array: the lag's output y, the largest change per sample, the
#: output, then the delay line (``depth`` rows).
Y, MAX_CHANGE, OUT, A_RING = 0, 1, 2, 3


@njit(cache=True)
def measure(
    P: np.ndarray,
    gains: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    noise: np.ndarray,
    k: int,
    mode: int,
    head: int,
    out: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """One sample: encoder q, estimated or measured q̇, through the delay line.

    q_m = δ · round((q + b + σ_q ν) / δ) (no rounding where δ is 0), ν =
    ``noise[k, :n]`` (``noise`` may have no rows when σ = 0); q̇ per
    ``mode``: measured (q̇ + σ_q̇ ν', ν' = ``noise[k, n:]``), the finite
    difference through a first-order low-pass (x: last q_m, v: filtered q̇,
    gains a = 1 − exp(−2π f_c dt)), or an α-β tracker (x, v its state; a = α,
    b = β). ``gains`` = (dt, a, b). The new sample enters the delay line at
    ``head``; ``out`` gets the oldest (q_m, q̇_m); returns the next head.
    """
    n = q.shape[0]
    depth = (P.shape[0] - RING) // 2
    dt, a, b = gains[0], gains[1], gains[2]
    noisy = noise.shape[0] > 0
    for i in range(n):
        qm = q[i] + P[BIAS, i]
        if noisy:
            qm += P[Q_STD, i] * noise[k, i]
        step = P[QUANTUM, i]
        if step > 0.0:
            qm = step * np.round(qm / step)
        if mode == MEASURED:
            vm = dq[i]
            if noisy:
                vm += P[DQ_STD, i] * noise[k, n + i]
        elif mode == DIFFERENCE:
            raw = (qm - P[X, i]) / dt
            P[X, i] = qm
            P[V, i] += a * (raw - P[V, i])
            vm = P[V, i]
        else:
            predicted = P[X, i] + dt * P[V, i]
            r = qm - predicted
            P[X, i] = predicted + a * r
            P[V, i] += (b / dt) * r
            vm = P[V, i]
        P[RING + head, i] = qm
        P[RING + depth + head, i] = vm
    head = (head + 1) % depth
    for i in range(n):
        out[0, i] = P[RING + head, i]
        out[1, i] = P[RING + depth + head, i]
    return head


@njit(cache=True)
def actuate(
    A: np.ndarray, u: np.ndarray, beta: float, head: int, limited: bool
) -> int:  # pragma: no cover
    """One sample of the drive: delay line, rate limit, first-order lag; returns the next head.

    The command ``u`` enters the delay line at ``head``; the oldest leaves
    it; its change is clipped to ±``A[MAX_CHANGE]`` (rate limit · dt) when
    ``limited``; the lag y ← y + β (u' − y) (β = 1 − exp(−dt/T), 1 for no
    lag) gives ``A[OUT]`` (= y).
    """
    depth = A.shape[0] - A_RING
    for i in range(u.shape[0]):
        A[A_RING + head, i] = u[i]
    head = (head + 1) % depth
    for i in range(u.shape[0]):
        target = A[A_RING + head, i]
        if limited:
            d = target - A[Y, i]
            if d > A[MAX_CHANGE, i]:
                target = A[Y, i] + A[MAX_CHANGE, i]
            elif d < -A[MAX_CHANGE, i]:
                target = A[Y, i] - A[MAX_CHANGE, i]
        A[Y, i] += beta * (target - A[Y, i])
        A[OUT, i] = A[Y, i]
    return head
