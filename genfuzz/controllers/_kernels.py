"""Compiled step of :class:`~genfuzz.controllers.AdaptiveFuzzyISMC` (numba, cached).

Same law and same order of operations as ``AdaptiveFuzzyISMC.compute_reference``
(equation numbers of Ho, Wong & Rad 2007); tested equal to it to 1e-12.
A fuzzy system is passed as the tuple of ``FuzzySystem.kernel_state()``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..fuzzy import _kernels as fk

_jit = nb.njit(cache=True, nogil=True)

#: Status codes of :func:`afismc_step`.
OK, F_NEW, M_NEW, NONFINITE = 0, 1, 2, -1

#: Codes of the M̂ laws, in the order of ``M_LAWS``.
GRADIENT, PRINTED, PRINTED_TAU = 0, 1, 2


# Fields of the tuple ``FuzzySystem.kernel_state()``.
_CELL, _RUNS, _XI, _DENSE, _VALUES, _SUMSQ, _BOUND, _PROJ, _NROWS, _Y, _ACC, _GAIN = (
    3,
    4,
    6,
    7,
    11,
    12,
    13,
    14,
    15,
    16,
    17,
    18,
)


@_jit
def _cell(x, fs):  # type: ignore[no-untyped-def]
    geom, igeom, offsets, cell, runs, t, xi, dense, visited, hkeys, hrows = fs[:11]
    return fk.locate_and_resolve(
        x, geom, igeom, offsets, cell, runs, t, xi, dense, visited, hkeys, hrows, fs[19], fs[20]
    )


@_jit
def _adapt(fs, gain, dt, with_output):  # type: ignore[no-untyped-def]
    fk.adapt(
        fs[_CELL], fs[_RUNS], fs[_XI], fs[_VALUES], fs[_DENSE], gain, dt, fs[_BOUND],
        fs[_PROJ], fs[_SUMSQ], fs[_NROWS], fs[_Y], fs[_ACC], with_output,
    )  # fmt: skip


@_jit
def afismc_step(
    q: np.ndarray,
    dq: np.ndarray,
    ddq_des: np.ndarray,
    e: np.ndarray,
    de: np.ndarray,
    ie: np.ndarray,
    gains: np.ndarray,
    rho: np.ndarray,
    scalars: np.ndarray,
    m_law: int,
    dt: float,
    x: np.ndarray,
    fs: tuple,
    ms: tuple,
    s: np.ndarray,
    a: np.ndarray,
    tau: np.ndarray,
) -> int:
    """One step of the law; writes s, a (= −F̂ + v'), tau, ρ and the consequents.

    Args:
        q: Measured positions [rad], shape (n,).
        dq: Measured velocities [rad/s], shape (n,).
        ddq_des: Desired accelerations [rad/s²], shape (n,).
        e: e = q − q_d [rad], shape (n,).
        de: ė [rad/s], shape (n,).
        ie: ∫e up to this instant [rad·s], shape (n,).
        gains: Rows c, k, Φ, η, shape (4, n).
        rho: ρ, shape (n,), updated in place.
        scalars: γ_f, γ_m, γ_ρ, ρ_max, ρ dead zone, κ of the sampled layer.
        m_law: GRADIENT, PRINTED or PRINTED_TAU.
        dt: Step [s].
        x: Scratch, shape (2n,).
        fs: F̂ as ``FuzzySystem.kernel_state()``.
        ms: M̂ as ``FuzzySystem.kernel_state()``.
        s: Output: the sliding variable (13), shape (n,).
        a: Output: a = −F̂ + v' [rad/s²], shape (n,).
        tau: Output: τ (23) [N·m], shape (n,).

    Returns:
        OK; F_NEW / M_NEW if the cell of F̂ / M̂ has a rule never fired (nothing
        changed: create it in Python and call again); NONFINITE if q or q̇ is
        not finite (nothing changed).

    """
    n = q.shape[0]
    for i in range(n):
        x[i] = q[i]
        x[n + i] = dq[i]
    # Locate both cells before changing anything.
    status = _cell(x, fs)
    if status != 0:
        return NONFINITE if status < 0 else F_NEW
    status = _cell(q, ms)
    if status != 0:
        return NONFINITE if status < 0 else M_NEW
    gamma_f, gamma_m, gamma_rho, rho_max = scalars[0], scalars[1], scalars[2], scalars[3]
    rho_deadzone, phi_sampling = scalars[4], scalars[5]
    fgain = fs[_GAIN]
    v = tau  # v' is kept in tau until τ is formed
    for i in range(n):
        c, k, phi, eta = gains[0, i], gains[1, i], gains[2, i], gains[3, i]
        si = c * e[i] + de[i] + k * ie[i]  # (13)
        if phi_sampling > 0.0:  # the layer's sampled gain (ρ + η)/Φ at most κ/dt
            phi = max(phi, (rho[i] + eta) * dt / phi_sampling)
        sat = min(max(si / phi, -1.0), 1.0)
        v[i] = ddq_des[i] - c * de[i] - k * e[i] - (rho[i] + eta) * sat  # (39)
        s[i] = si
        fgain[i] = gamma_f * si  # (26): θ̇_fi = γ_f s_i ξ
    # F̂(q, q̇) at the current θ_f, and its update (26) in the same pass.
    f_hat = fs[_Y]
    _adapt(fs, fgain, dt, True)
    m_hat = ms[_Y]
    fk.output(ms[_CELL], ms[_RUNS], ms[_XI], ms[_VALUES], ms[_DENSE], m_hat)  # M̂(q), (n·n,)
    for i in range(n):
        a[i] = v[i] - f_hat[i]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += m_hat[i * n + j] * a[j]
        tau[i] = acc  # (23): τ = M̂ (−F̂ + v')
    mgain = ms[_GAIN]
    for i in range(n):
        for j in range(n):
            if m_law == GRADIENT:  # θ̇_mij = −γ_m s_i a_j ξ (docs/deviations.md D1)
                mgain[i * n + j] = -gamma_m * (s[i] * a[j])
            elif m_law == PRINTED:
                mgain[i * n + j] = gamma_m * (s[i] * a[j])
            else:  # (27) read literally, u_j = τ_j
                mgain[i * n + j] = gamma_m * (s[i] * tau[j])
    _adapt(ms, mgain, dt, False)
    for i in range(n):
        growth = max(abs(s[i]) - rho_deadzone, 0.0)  # (28), with the optional dead zone
        rho[i] = min(rho[i] + dt * gamma_rho * growth, rho_max)
    return OK
