"""Compiled step of :class:`~genfuzz.controllers.AdaptiveFuzzyISMC` (numba, cached).

Same law and same order of operations as ``AdaptiveFuzzyISMC.compute_reference``
(equation numbers of Ho, Wong & Rad 2007); tested equal to it to 1e-12.
The controller calls :func:`afismc_step`, which passes :func:`afismc_law` views of its
work array and of the approximators' arenas (``FuzzyApproximator.kernel_arrays()``).
The step reads and writes only the firing consequents and preallocated
scratch: it allocates nothing and creates no rule.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..fuzzy import _kernels as fk

_jit = nb.njit(cache=True, nogil=True)

#: Status codes of :func:`afismc_step`.
OK, NONFINITE = 0, -1

#: Codes of the M̂ laws, in the order of ``M_LAWS``.
GRADIENT, PRINTED, PRINTED_TAU = 0, 1, 2


#: The controller's own arrays (gains and scratch of :func:`afismc_law`), in the
#: order of its work array; their shapes are :func:`work_shapes`.
WORK_FIELDS = (
    "gains", "scalars", "rates", "rates_m", "x", "f0", "m0", "fgain", "mgain", "fy", "my",
    "hold", "ring", "s", "a", "tau", "fnorm", "mnorm",
)  # fmt: skip

#: Rows of the ``ring`` field: s and Δs of the last step, the average r of
#: sign(Δs_k) sign(Δs_k−1), the layer's scale, κ_i this step (:func:`layer_ring`),
#: the cap of κ_i where q̇ is noisy (inf: none yet), q and q̇ of the last step
#: (NaN before the first), the share ν of steps whose q̇ is not q's derivative
#: (:func:`layer_noise`), the layer's gain K_i this step and the scale of M̂'s row i
#: this step (:func:`learning_scale`).
RING_S, RING_DS, RING_R, RING_SCALE, RING_KAPPA = 0, 1, 2, 3, 4
RING_CAP, RING_Q, RING_DQ, RING_N, RING_GAIN, RING_LEARN = 5, 6, 7, 8, 9, 10
#: Rows of the ``ring`` field.
RING_ROWS = 11
#: Steps the average r spans (its weight 1/RING_STEPS per step).
RING_STEPS = 20.0
#: r below this: s alternates from one sample to the next, the layer rings.
RING_THRESHOLD = -0.5
#: Least scale the guard leaves a layer: a joint that alternates only as a
#: passenger of a neighbour's ringing keeps a tenth of its layer (D18).
RING_FLOOR = 0.1
#: |ε_i| / Φ_i above this: q̇_i is not the derivative of q_i this step (D20). With
#: Φ = 0.05 rad/s, 1e-3 rad/s: 7 times the largest |ε| of the ideal loop measured
#: (xArm7's wrist, 1.5e-4 under afismc), half the median of ``realistic``'s (3.8e-3).
NOISE_AMPLITUDE = 0.02
#: ν_i above this: q̇_i is noisy (a reversal under Coulomb friction, a wrap of a
#: continuous joint, are single steps).
NOISE_SHARE = 0.5
#: Share of the layer's gain K_i that M̂'s loop may take over the loop's lag:
#: ω_i² T ≤ LAG_DAMPING K_i (:func:`learning_scale`, D24).
LAG_DAMPING = 2.0


def work_shapes(n: int) -> tuple[tuple[int, ...], ...]:
    """Shape of each of :data:`WORK_FIELDS` for n joints (the layout :func:`afismc_step` reads)."""
    return (
        (4, n), (3,), (7, n), (n * n,), (2 * n,), (n,), (n, n), (n,), (n * n,), (n,), (n * n,),
        (n,), (RING_ROWS, n), (n,), (n,), (n,), (n,), (n * n,),
    )  # fmt: skip


@_jit
def afismc_step(
    q: np.ndarray,
    dq: np.ndarray,
    ddq_des: np.ndarray,
    e: np.ndarray,
    de: np.ndarray,
    ie: np.ndarray,
    rho: np.ndarray,
    limit: np.ndarray,
    work: np.ndarray,
    m_law: int,
    dt: float,
    fc: tuple,  # type: ignore[type-arg]
    mc: tuple,  # type: ignore[type-arg]
    prior: bool,
) -> int:  # pragma: no cover - compiled
    """:func:`afismc_law` on the controller's work array (:func:`work_shapes`) and compact packs.

    Few arrays cross the call (numba unboxes each one, ~0.1 µs): the
    controller's gains and scratch are views of ``work``, the approximators'
    packs views of their arenas (``FuzzyApproximator.kernel_arrays()``).
    """
    n = q.shape[0]
    nn = n * n
    o = 0
    gains = work[o : o + 4 * n].reshape((4, n))
    o += 4 * n
    scalars = work[o : o + 3]
    o += 3
    rates = work[o : o + 7 * n].reshape((7, n))
    o += 7 * n
    rates_m = work[o : o + nn]
    o += nn
    x = work[o : o + 2 * n]
    o += 2 * n
    f0 = work[o : o + n]
    o += n
    m0 = work[o : o + nn].reshape((n, n))
    o += nn
    fgain = work[o : o + n]
    o += n
    mgain = work[o : o + nn]
    o += nn
    f_hat = work[o : o + n]
    o += n
    m_hat = work[o : o + nn]
    o += nn
    hold = work[o : o + n]
    o += n
    ring = work[o : o + RING_ROWS * n].reshape((RING_ROWS, n))
    o += RING_ROWS * n
    s = work[o : o + n]
    o += n
    a = work[o : o + n]
    o += n
    tau = work[o : o + n]
    o += n
    fnorm = work[o : o + n]
    o += n
    mnorm = work[o : o + nn]
    fp, mp = fk.unpack(fc), fk.unpack(mc)
    status = afismc_law(
        q, dq, ddq_des, e, de, ie, gains, rho, scalars, rates, rates_m, m_law, dt, x,
        fp, mp, prior, f0, m0, fgain, mgain, f_hat, m_hat, limit, hold, ring, s, a, tau,
    )  # fmt: skip
    if status == OK:  # ‖θ‖ per output for the telemetry, while the packs are at hand
        fk.norms_into(fp, fnorm)
        fk.norms_into(mp, mnorm)
    return status


@_jit
def layer_kappa(rates: np.ndarray, m_hat: np.ndarray, i: int, n: int) -> float:
    """κ_i of the sampled layer this step: rates[2, i], and at most b_i / m̂_ii (D15).

    The layer's loop gain is κ (M⁻¹M̂)_ii: with b_i = 0.8 min M_ii it stays
    at most 0.8 (M⁻¹)_ii min M_ii however far M̂'s box lets m̂_ii go.
    """
    kappa = rates[2, i]
    b = rates[3, i]
    m_ii = m_hat[i * n + i]
    if b > 0.0 and m_ii > 0.0:
        kappa = min(kappa, b / m_ii)
    return kappa


@_jit
def layer_ring(ring: np.ndarray, i: int, si: float, width: float, decay: float) -> float:
    """The scale of joint i's layer this step: lowered while s_i alternates (D18).

    r_i averages sign(Δs_k) sign(Δs_k−1) over :data:`RING_STEPS` steps:
    about 1 while s moves smoothly, 0 for noise, −1 when s alternates from
    one sample to the next, the signature of a sampled loop whose gain
    exceeds 1. While r_i < :data:`RING_THRESHOLD` and |s_i| > ``width`` (the
    layer's own Φ_i: inside it a stable loop with a gain between 1 and 2
    alternates too, and decays) the scale drops by the factor 1 − ``decay``
    per step, down to :data:`RING_FLOOR`, and it never rises again (0: off).
    """
    if decay <= 0.0:
        return 1.0
    ds = si - ring[RING_S, i]
    last = ring[RING_DS, i]
    p = 0.0
    if ds * last > 0.0:
        p = 1.0
    elif ds * last < 0.0:
        p = -1.0
    ring[RING_R, i] += (p - ring[RING_R, i]) / RING_STEPS
    if ring[RING_R, i] < RING_THRESHOLD and abs(si) > width:
        ring[RING_SCALE, i] = max(ring[RING_SCALE, i] * (1.0 - decay), RING_FLOOR)
    ring[RING_S, i] = si
    ring[RING_DS, i] = ds
    return ring[RING_SCALE, i]


@_jit
def layer_noise(
    ring: np.ndarray,
    i: int,
    qi: float,
    dqi: float,
    kappa: float,
    width: float,
    decay: float,
    floor: float,
    dt: float,
) -> float:
    """κ_i this step, at most the cap that the noise of the q̇ seen has set (D20).

    With exact samples of q and q̇ under a torque held over the step (the
    loop the design was told of), q̈ is nearly constant within a step and
    the trapezoid ε_i = (q_k − q_k−1)/dt − (q̇_k + q̇_k−1)/2 is O(dt² q⃛): the
    q̇ seen is the derivative of the q seen, ringing or not. An engine that
    integrates semi-implicitly (q_k = q_k−1 + dt q̇_k: MuJoCo's Euler and
    implicitfast, franky-sim) makes the trapezoid ε_i = (q̇_k − q̇_k−1)/2,
    O(dt q̈), and its backward ε_i = (q_k − q_k−1)/dt − q̇_k zero: the
    smaller of the two is ε_i (D25). An estimated or
    noisy q̇ (encoder counts through a filter) breaks both by the quantum over
    dt. ν_i averages over :data:`RING_STEPS` steps whether |ε_i| exceeds
    :data:`NOISE_AMPLITUDE` ``width``; while ν_i > :data:`NOISE_SHARE` the
    cap drops by the factor 1 − ``decay`` per step, from κ down to ``floor``
    (the noisy-q̇ design's p dt, D16: the noise reaches τ through the layer's
    gain κ/dt), and it never rises again. 0 ``decay``: off.
    """
    cap = ring[RING_CAP, i]
    if decay <= 0.0:
        return kappa
    last_q, last_dq = ring[RING_Q, i], ring[RING_DQ, i]
    ring[RING_Q, i] = qi
    ring[RING_DQ, i] = dqi
    if last_q == last_q:  # not the first step (NaN)
        rate = (qi - last_q) / dt
        eps = min(abs(rate - 0.5 * (dqi + last_dq)), abs(rate - dqi))  # trapezoid, backward
        hit = 1.0 if eps > NOISE_AMPLITUDE * width else 0.0
        ring[RING_N, i] += (hit - ring[RING_N, i]) / RING_STEPS
        if ring[RING_N, i] > NOISE_SHARE:
            cap = max(min(cap, kappa) * (1.0 - decay), floor)
            ring[RING_CAP, i] = cap
    return min(kappa, cap)


@_jit
def learning_scale(
    rates: np.ndarray,
    rates_m: np.ndarray,
    m_hat: np.ndarray,
    a: np.ndarray,
    gain: float,
    noisy: bool,
    i: int,
) -> float:
    r"""The scale of M̂'s row i this step: its loop no faster than the layer damps (D24).

    One row of θ̇_mij = −γ_m,ij s_i a_j ξ and the arm make an oscillator,
    :math:`\ddot s_i \approx -\omega_i^2 s_i` with
    :math:`\omega_i^2 = (M^{-1})_{ii} \sum_j \gamma_{m,ij} a_j^2`, which the layer
    damps with its gain K_i = (ρ_i + η_i)/Φ_i. With the torque answering T late,
    the loop's damping is K_i − ω_i² T: the row is scaled so that
    ω_i² T ≤ :data:`LAG_DAMPING` K_i. (M⁻¹)_ii ≈ coupling_i / m̂_ii, and
    rates[4, i] = T coupling_i [s] (0: off, scale 1).

    Once ``noisy`` (the q̇_i seen is not q_i's derivative, :func:`layer_noise`:
    a loop the design was not told of), the row takes the unknown loop's
    scale rates[5, i] (D17's cap at its assumed lag) and lag rates[6, i]
    where it is longer.
    """
    lag = rates[4, i]
    rate = 1.0
    if noisy:
        lag = max(lag, rates[6, i])
        rate = rates[5, i]
    if lag <= 0.0:
        return rate
    m_ii = m_hat[i * a.shape[0] + i]
    w2 = 0.0
    for j in range(a.shape[0]):
        w2 += rates_m[i * a.shape[0] + j] * a[j] * a[j]
    if m_ii <= 0.0 or w2 <= 0.0:
        return rate
    w2 *= rate * lag / m_ii
    room = LAG_DAMPING * gain
    return rate if w2 <= room else rate * room / w2


@_jit
def afismc_law(
    q: np.ndarray,
    dq: np.ndarray,
    ddq_des: np.ndarray,
    e: np.ndarray,
    de: np.ndarray,
    ie: np.ndarray,
    gains: np.ndarray,
    rho: np.ndarray,
    scalars: np.ndarray,
    rates: np.ndarray,
    rates_m: np.ndarray,
    m_law: int,
    dt: float,
    x: np.ndarray,
    fp: tuple,  # type: ignore[type-arg]
    mp: tuple,  # type: ignore[type-arg]
    prior: bool,
    f0: np.ndarray,
    m0: np.ndarray,
    fgain: np.ndarray,
    mgain: np.ndarray,
    f_hat: np.ndarray,
    m_hat: np.ndarray,
    limit: np.ndarray,
    hold: np.ndarray,
    ring: np.ndarray,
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
        scalars: γ_ρ, ρ dead zone, the layer's ring decay (:func:`layer_ring`).
        rates: Rows γ_f,i, ρ_max,i, κ_i of the sampled layer, its inertia
            b_i [kg·m²] (κ_i ≤ b_i / m̂_ii at each step where b_i > 0) and the
            lag of M̂'s row T coupling_i [s], and the scale and lag of M̂'s row
            once q̇_i is seen noisy (:func:`learning_scale`), shape (7, n).
        rates_m: γ_m,ij row-major, shape (n·n,).
        m_law: GRADIENT, PRINTED or PRINTED_TAU.
        dt: Step [s].
        x: Scratch, shape (2n,).
        fp: F̂ as ``FuzzyApproximator.kernel_state()``.
        mp: M̂ as ``FuzzyApproximator.kernel_state()``.
        prior: Whether F̂ and M̂ add the nominal terms ``f0`` and ``m0``.
        f0: F₀(q, q̇) of the nominal model, shape (n,).
        m0: M₀(q) of the nominal model, shape (n, n).
        fgain: Scratch, shape (n,).
        mgain: Scratch, shape (n·n,).
        f_hat: Output: F̂(q, q̇), shape (n,).
        m_hat: Output: M̂(q) row-major, shape (n·n,).
        limit: Torque limits [N·m], shape (n,) (inf: none).
        hold: In: 1 where joint i adapts this step, 0 where its last torque
            was clipped; out: the same for the next step, shape (n,).
        ring: The layer's ring guard (:data:`RING_S` …), updated, shape (RING_ROWS, n).
        s: Output: the sliding variable (13), shape (n,).
        a: Output: a = −F̂ + v' [rad/s²], shape (n,).
        tau: Output: τ (23) [N·m], shape (n,).

    Returns:
        OK, or NONFINITE if q or q̇ is not finite (nothing changed).

    """
    n = q.shape[0]
    for i in range(n):
        x[i] = q[i]
        x[n + i] = dq[i]
    # Locate every cell before changing anything.
    if not fk.locate(x, fp) or not fk.locate(q, mp):
        return NONFINITE
    gamma_rho, rho_deadzone, ring_decay = scalars[0], scalars[1], scalars[2]
    fk.output(mp, m_hat)  # M̂(q) at the current θ_m, (n·n,)
    if prior:  # the fuzzy systems hold the residual over the nominal model (D11)
        for i in range(n):
            for j in range(n):
                m_hat[i * n + j] += m0[i, j]
    v = tau  # v' is kept in tau until τ is formed
    for i in range(n):
        c, k, phi, eta = gains[0, i], gains[1, i], gains[2, i], gains[3, i]
        si = c * e[i] + de[i] + k * ie[i]  # (13)
        kappa = layer_kappa(rates, m_hat, i, n) * layer_ring(ring, i, si, phi, ring_decay)
        kappa = layer_noise(
            ring, i, q[i], dq[i], kappa, phi, ring_decay, 0.5 * c * dt, dt
        )  # K ≤ p = c/2 (D20)
        ring[RING_KAPPA, i] = kappa
        if kappa > 0.0:  # the layer's sampled gain (ρ + η)/Φ at most κ/dt
            phi = max(phi, (rho[i] + eta) * dt / kappa)
        ring[RING_GAIN, i] = (rho[i] + eta) / phi  # K_i this step [1/s]
        sat = min(max(si / phi, -1.0), 1.0)
        v[i] = ddq_des[i] - c * de[i] - k * e[i] - (rho[i] + eta) * sat  # (39)
        s[i] = si
        fgain[i] = rates[0, i] * si * hold[i]  # (26): θ̇_fi = γ_f s_i ξ
    # F̂(q, q̇) at the current θ_f, and its update (26) in the same pass.
    fk.adapt(fp, fgain, dt, f_hat, True)
    if prior:
        for i in range(n):
            f_hat[i] += f0[i]
    for i in range(n):
        a[i] = v[i] - f_hat[i]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += m_hat[i * n + j] * a[j]
        tau[i] = acc  # (23): τ = M̂ (−F̂ + v')
    for i in range(n):
        noisy = ring[RING_CAP, i] < np.inf  # the loop is not the one the design was told of
        ring[RING_LEARN, i] = learning_scale(
            rates, rates_m, m_hat, a, ring[RING_GAIN, i], noisy, i
        )
    for i in range(n):
        for j in range(n):
            gamma_m = rates_m[i * n + j] * hold[i] * ring[RING_LEARN, i]
            if m_law == GRADIENT:  # θ̇_mij = −γ_m s_i a_j ξ (docs/deviations.md D1)
                mgain[i * n + j] = -gamma_m * (s[i] * a[j])
            elif m_law == PRINTED:
                mgain[i * n + j] = gamma_m * (s[i] * a[j])
            else:  # (27) read literally, u_j = τ_j
                mgain[i * n + j] = gamma_m * (s[i] * tau[j])
    fk.adapt(mp, mgain, dt, m_hat, False)
    for i in range(n):
        zone = rho_deadzone
        kappa = ring[RING_KAPPA, i]  # this step's κ_i
        if zone > 0.0 and kappa > 0.0:  # the dead zone is the layer, however wide (D8)
            zone = max(zone, (rho[i] + gains[3, i]) * dt / kappa)
        growth = max(abs(s[i]) - zone, 0.0)  # (28), with the optional dead zone
        rho[i] = min(rho[i] + dt * gamma_rho * growth * hold[i], rates[1, i])
        lim = limit[i]  # anti-windup (D15): clip, and hold joint i's laws next step
        if tau[i] > lim or tau[i] < -lim:
            tau[i] = min(max(tau[i], -lim), lim)
            hold[i] = 0.0
        else:
            hold[i] = 1.0
    return OK
