"""The loop's compiled helpers: saturate and record a sample, check the state."""

from __future__ import annotations

import numpy as np
from numba import njit

#: Status codes of the loop's compiled checks (PinocchioPlant's state check returns the same).
OK, SATURATED, NOT_FINITE, RUNAWAY = 0, 1, 2, 3


@njit(cache=True)
def post(
    data: np.ndarray,
    row: int,
    q: np.ndarray,
    dq: np.ndarray,
    q_des: np.ndarray,
    dq_des: np.ndarray,
    tau_cmd: np.ndarray,
    work: np.ndarray,
    has_limit: bool,
) -> int:  # pragma: no cover - compiled
    """Saturate τ_cmd into work[1] (limit work[0]) and record sample ``row`` (if >= 0).

    ``data`` is the recorder's (6, T, n) array: q, q̇, q_d, q̇_d, τ, τ_cmd.
    Returns OK, SATURATED or NOT_FINITE (then nothing is recorded).
    """
    status = OK
    n = tau_cmd.shape[0]
    for i in range(n):
        u = tau_cmd[i]
        if not np.isfinite(u):
            return NOT_FINITE
        if has_limit:
            if u > work[0, i]:
                u = work[0, i]
                status = SATURATED
            elif u < -work[0, i]:
                u = -work[0, i]
                status = SATURATED
        work[1, i] = u
    if row >= 0:
        for i in range(n):
            data[0, row, i] = q[i]
            data[1, row, i] = dq[i]
            data[2, row, i] = q_des[i]
            data[3, row, i] = dq_des[i]
            data[4, row, i] = work[1, i]
            data[5, row, i] = tau_cmd[i]
    return status


@njit(cache=True)
def record_real(
    measured: np.ndarray,
    data: np.ndarray,
    row: int,
    q_meas: np.ndarray,
    dq_meas: np.ndarray,
    tau: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Sample ``row`` of the measured state (``measured`` (2, T, n)) and the applied τ (data[4])."""
    for i in range(tau.shape[0]):
        measured[0, row, i] = q_meas[i]
        measured[1, row, i] = dq_meas[i]
        data[4, row, i] = tau[i]


@njit(cache=True)
def check_state(q: np.ndarray, dq: np.ndarray, runaway: np.ndarray) -> int:  # pragma: no cover
    """NOT_FINITE, RUNAWAY (|q̇| > runaway) or OK."""
    status = OK
    for i in range(q.shape[0]):
        if not (np.isfinite(q[i]) and np.isfinite(dq[i])):
            return NOT_FINITE
        if abs(dq[i]) > runaway[i]:
            status = RUNAWAY
    return status
