"""Compiled stage arithmetic of the Pinocchio plant's integrators (ABA stays ``pin.aba``).

Each function is one fused pass over the (n,) rows of the plant's work
array ``W`` between two calls of Pinocchio's ABA, so a plant step allocates
nothing but ABA's results. Few arguments: numba's call overhead grows with
each one.

Rows of ``W`` (each shape (n,)): :data:`Q`, :data:`V` (state), :data:`TAU`
(unused), then per RK4 stage s = 1..4 the stage's q, v and input torque u
(``STAGE + 3 (s − 1)`` + 0, 1, 2), the accelerations a1..a3, and the
uncertainty's parameters F_v, F_c, a, ω, φ.
"""

from __future__ import annotations

import numpy as np
from numba import njit

Q, V, TAU = 0, 1, 2
STAGE = 3  # q1 (unused), v1 (unused), u1, q2, v2, u2, q3, v3, u3, q4, v4, u4
ACC = STAGE + 12  # a1, a2, a3
VISCOUS, COULOMB, AMPLITUDE, OMEGA, PHASE = ACC + 3, ACC + 4, ACC + 5, ACC + 6, ACC + 7
ROWS = PHASE + 1


@njit(cache=True, inline="always")
def _input(W: np.ndarray, tau: np.ndarray, v_row: int, t: float, mode: int, out_row: int) -> None:
    """W[out_row] = τ − D(t, W[v_row]).

    D = F_v v + F_c sgn(v) (if mode & 1) + a sin(ωt + φ) (if mode & 2).
    """
    for i in range(W.shape[1]):
        u = tau[i]
        if mode & 1:
            vi = W[v_row, i]
            u -= W[VISCOUS, i] * vi
            if vi > 0.0:
                u -= W[COULOMB, i]
            elif vi < 0.0:
                u += W[COULOMB, i]
        if mode & 2:
            u -= W[AMPLITUDE, i] * np.sin(W[OMEGA, i] * t + W[PHASE, i])
        W[out_row, i] = u


@njit(cache=True)
def begin(W: np.ndarray, tau: np.ndarray, t: float, mode: int) -> None:  # pragma: no cover
    """Stage 1's input u1 = τ − D(t, v) (not needed when mode is 0: u1 = τ)."""
    _input(W, tau, V, t, mode, STAGE + 2)


@njit(cache=True)
def stage(
    W: np.ndarray, a: np.ndarray, s: int, h: float, t: float, mode: int, tau: np.ndarray
) -> None:  # pragma: no cover
    """After ABA of stage ``s`` (1..3) gave ``a``: stage s + 1's q, v and u at its time.

    q_{s+1} = q + c v_s, v_{s+1} = v + c a_s with c = h/2 (s = 1, 2) or h (s = 3);
    t is the step's start.
    """
    c = h if s == 3 else 0.5 * h
    v_s = V if s == 1 else STAGE + 3 * (s - 1) + 1
    out = STAGE + 3 * s
    for i in range(W.shape[1]):
        W[ACC + s - 1, i] = a[i]
        W[out, i] = W[Q, i] + c * W[v_s, i]
        W[out + 1, i] = W[V, i] + c * a[i]
    _input(W, tau, out + 1, t + c, mode, out + 2)


#: Codes of the state check (those of ``genfuzz.sim``'s loop).
OK, NOT_FINITE, RUNAWAY = 0, 2, 3


@njit(cache=True, inline="always")
def _check(W: np.ndarray, runaway: np.ndarray | None) -> int:
    """OK; RUNAWAY where some |W[V]| > runaway; NOT_FINITE where the state is not finite."""
    status = OK
    if runaway is not None:
        for i in range(W.shape[1]):
            if not (np.isfinite(W[Q, i]) and np.isfinite(W[V, i])):
                return NOT_FINITE
            if abs(W[V, i]) > runaway[i]:
                status = RUNAWAY
    return status


@njit(cache=True)
def finish(
    W: np.ndarray, a4: np.ndarray, h: float, runaway: np.ndarray | None = None
) -> int:  # pragma: no cover - compiled
    """The RK4 update of the state rows: q += h/6 Σ w_k v_k, v += h/6 Σ w_k a_k.

    Returns the new state's check against ``runaway`` (see :func:`_check`).
    """
    w = h / 6.0
    for i in range(W.shape[1]):
        W[Q, i] += w * (W[V, i] + 2.0 * W[STAGE + 4, i] + 2.0 * W[STAGE + 7, i] + W[STAGE + 10, i])
        W[V, i] += w * (W[ACC, i] + 2.0 * W[ACC + 1, i] + 2.0 * W[ACC + 2, i] + a4[i])
    return _check(W, runaway)


@njit(cache=True)
def euler(
    W: np.ndarray, a: np.ndarray, h: float, runaway: np.ndarray | None = None
) -> int:  # pragma: no cover - compiled
    """Semi-implicit Euler of the state rows: v += h a, then q += h v; then the check."""
    for i in range(W.shape[1]):
        W[V, i] += h * a[i]
        W[Q, i] += h * W[V, i]
    return _check(W, runaway)


@njit(cache=True)
def joint_torque(
    W: np.ndarray, tau: np.ndarray, v: np.ndarray, t: float, mode: int
) -> np.ndarray:  # pragma: no cover
    """τ − D(t, v) [N·m], a new (n,) array (for one-off evaluations)."""
    for i in range(W.shape[1]):
        W[STAGE + 1, i] = v[i]
    _input(W, tau, STAGE + 1, t, mode, STAGE + 2)
    return W[STAGE + 2].copy()
