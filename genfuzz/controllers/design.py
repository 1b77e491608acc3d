"""How :meth:`AdaptiveFuzzyISMC.for_robot` derives its defaults from a robot.

The paper tunes its gains for 1 kg links. For an arbitrary arm genfuzz
derives, from the URDF and the reference (never from the plant's
uncertainty), each default as documented here and in docs/design.md:

- **Universes** cover where the arm will move: the reference's range over the
  run with a margin, clipped to the position limits (a continuous joint has
  none, and is never given ±2π); velocities the same against the velocity
  limits.
- **Bounds** per joint and per entry (docs/deviations.md D13): M_f,i twice
  the largest of |F_i| = |M⁻¹(Cq̇ + G)|_i and |h_i| / M_ii (h = Cq̇ + G:
  above a vertical lift F_i holds no gravity, D19), M_m,ij twice the largest |M_ij|, of
  the nominal model and of the same arm with a tip payload
  (:func:`design_models`) over samples of the universes, so the projection
  never cuts a consequent the loaded arm needs; with the prior, twice what
  the loaded arm differs from the nominal by. M̂'s diagonal has a floor of
  half the nominal min M_ii (D12).
- **A drive nobody states** (:func:`unstated_drive`, D23): the drive a
  geared arm of the URDF's effort limits typically has
  (:func:`genfuzz.drive.typical_drive`), unless the robot states one. M̂'s
  diagonal box gains twice its armature I_a (with the prior the residual's
  box is [−2 m_res, 2 m_res + R], R the share of 2 I_a its rate learns: a
  drive only adds inertia), and F̂'s
  bound and ρ_max cover the loaded arm with that drive (its friction over
  M_ii + I_a).
- **Learning rates** per drive-less bound: γ_f,i = 1.25 M_f,i (the paper's
  50/40), γ_m,ij = 0.05 M_m,ij (D13), and on M̂'s diagonal 0.05 · 2 I_a as
  far as one step of the law allows (:func:`room_rate`), whole in a loop
  that lags (D23; D24's online scale reads m̂_ii there with the prior).
- **Anti-windup** at the URDF effort limits, and the sampled layer's κ per
  joint without the prior (:func:`sampled_layer`, D15).
- **Surface and robust term** (:func:`surface`, D16): c = 2p, k = 2p²
  (on the surface ë + c ė + k e = ṡ: poles −p(1 ± j)), p = 8 /s with the
  prior, 4 /s without it (c dt bounds the unmodelled sampled loop,
  :func:`unmodelled_loop`; 0.2 had c = k = 8), Φ = 0.05, η = 0.1,
  γ_ρ = 20, ρ(0) = 0.2, ρ capped at M_f. ρ grows only while |s| > Φ (a
  dead zone, ``rho_deadzone = Φ``): inside the boundary layer the linear
  robust term does the work, and ρ does not drift up to where the sampled
  robust gain (ρ + η)/Φ makes τ chatter. Measured on the paper's arm with
  the prior (60 s): without the dead zone ρ → 55 rad/s² and the total
  variation of τ is 8·10⁴ N·m/s; with it, 12 N·m/s and 6·10⁻⁴ rad tail RMS.
  The boundary layer also widens with ρ at each step,
  Φ' = max(Φ, (ρ + η) dt / 0.4) (``phi_sampling = 0.4``): the layer's
  sampled gain (ρ + η)/Φ' stays at most 0.4/dt however large ρ grows
  (with friction on the paper's arm ρ still reaches 35–55 rad/s²;
  docs/deviations.md D10). A cap of ρ at 0.4 Φ/dt = 20 rad/s² instead also
  stops the chatter but leaves the UR5 and Panda without prior at 0.46 /
  0.98 rad: they need a large ρ while F̂ and M̂ learn. PAPER.md item 6 measured
  c = k = 5, γ_ρ = 20 on a UR5; on the Panda without prior, c = k = 5 and 6.5
  left joint 4 at 0.035 / 0.031 rad tail RMS over 20 s, c = k = 8 at 0.007
  (docs/design.md).
- **A noisy velocity** (:func:`surface`, docs/deviations.md D16): when
  q̇ is estimated or noisy, the sliding loop is placed instead at poles −p,
  −p(1 ± j) with p = min(8 /s, ω_v / 10): c = 2p, k = 2p², layer gain at
  most p (κ = p dt; up to 4p on a light joint, :data:`LIGHT_JOINT_GAIN`, D22).
  Its velocity gain c + p = 3p = 24 /s is that of the
  computed-torque baseline (k_v = 20) that sees the same noise.
- **A loop that lags** (T > dt), with the prior: M̂'s rows learn no faster
  than the layer damps over the lag (``learning_lag`` = T coupling_i;
  docs/deviations.md D24).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ..drive import Drive, typical_drive
from ..loop import LoopModel
from ..reference import Reference
from ..robot import Robot
from .gains import AFISMCGains, Universes

#: Relative margin added to each side of the reference's range.
Q_MARGIN = 0.3
#: Smallest margin on each side [rad].
Q_MARGIN_MIN = 0.1
#: Velocity universe: this factor times the largest |q̇_d| ...
DQ_FACTOR = 1.5
#: ... plus this [rad/s].
DQ_MIN = 0.3
#: κ of the sampled boundary layer: its gain (ρ + η)/Φ stays at most κ/dt.
PHI_SAMPLING = 0.4
#: Without the prior, κ_i ≤ KAPPA_LEARNING, and online ≤ KAPPA_BOX min M_ii / m̂_ii
#: (:func:`sampled_layer`, D15).
KAPPA_LEARNING = 0.1
KAPPA_BOX = 0.8
#: ... and ≤ COUPLING / coupling_i.
COUPLING = 1.0
#: Per-step decay of a ringing layer's κ with exact q̇ (D18): halved in 70 ms of ringing.
RING_DECAY = 0.01
#: T [s] a design that believes q̇ exact assumes once it sees q̇ noisy (D24): the lag
#: of a real arm's loop, ``realistic``'s (1 kHz, one sample of delay each way,
#: a 0.5 ms drive, q̇ by a 50 Hz filter: 6.68 ms).
UNKNOWN_LAG = 6.68e-3
#: Samples of the nominal model used to size the bounds.
BOUND_SAMPLES = 512


def universes_for(
    robot: Robot, reference: Reference | None, duration: float, sets: int = 3
) -> Universes:
    """Universes covering ``reference`` over ``duration`` s on ``robot``.

    Without a reference, ±0.5 rad around the robot's home and ±1 rad/s.
    """
    if reference is None:
        lo_q, hi_q = robot.home - 0.5, robot.home + 0.5
        lo_dq, hi_dq = -np.ones(robot.n), np.ones(robot.n)
    else:
        lo_q, hi_q = reference.bounds(duration)
        lo_dq, hi_dq = reference.velocity_bounds(duration)
    margin = np.maximum(Q_MARGIN * (hi_q - lo_q), Q_MARGIN_MIN)
    q_lower = np.maximum(lo_q - margin, robot.lower)
    q_upper = np.minimum(hi_q + margin, robot.upper)
    dq_half = DQ_FACTOR * np.maximum(np.abs(lo_dq), np.abs(hi_dq)) + DQ_MIN
    dq_half = np.minimum(dq_half, robot.velocity_limit)
    return Universes(q_lower, q_upper, -dq_half, dq_half, sets)


#: Learning rates per unit of bound: γ_f,i = F_RATE M_f,i, γ_m,ij = M_RATE M_m,ij [1/s].
F_RATE = 50.0 / 40.0
M_RATE = 0.05
#: Floor of a bound of F̂ [rad/s²].
F_FLOOR = 1.0
#: Floor of the bound of m̂_ij, relative to sqrt(max M_ii · max M_jj).
M_FLOOR = 0.05
#: Floor of M̂'s diagonal consequents, relative to the nominal min M_ii (D12).
M_FLOOR_DIAG = 0.5


#: Payload the bounds must cover: this fraction of the arm's moving mass at the tip
#: (:meth:`Robot.arm_mass`).
DESIGN_PAYLOAD = 0.25


def design_models(robot: Robot) -> list[Robot]:
    """The nominal model, and the same arm carrying :data:`DESIGN_PAYLOAD` at its tip.

    A payload changes F and M most on the last joints, whose own inertia is
    small: bounds sized on the nominal model alone would forbid the
    consequents the loaded arm needs (docs/design.md).
    """
    loaded = robot.copy()
    joint, point = robot.payload_site()
    loaded.add_point_mass(joint, DESIGN_PAYLOAD * robot.arm_mass(), point)
    return [robot, loaded]


#: The bounds leave room for this multiple of the drive a geared arm of the URDF's
#: effort limits typically has and nobody states (:func:`unstated_drive`, D23).
DRIVE_ROOM = 1.0


def unstated_drive(robot: Robot) -> Drive:
    """The drive M̂'s box and F̂'s bound leave room for, per joint (D23).

    :data:`DRIVE_ROOM` times :func:`genfuzz.drive.typical_drive` (armature,
    viscous and Coulomb friction from the URDF's effort limits); none where
    the robot states its drive (:meth:`Robot.with_drive`): that one is in the
    nominal model already.
    """
    if not robot.drive.zero:
        return Drive().per_joint(robot.n)
    typical = typical_drive(robot)
    return Drive(
        armature=DRIVE_ROOM * typical.armature,
        damping=DRIVE_ROOM * typical.damping,
        coulomb=DRIVE_ROOM * typical.coulomb,
    )


class ModelExtremes(NamedTuple):
    """Extremes of the nominal and the loaded model (:func:`design_models`) over samples."""

    f_max: np.ndarray
    """Per joint max of |F_i| and |h_i| / M_ii of either model [rad/s²], shape (n,) (D19)."""
    m_max: np.ndarray
    """Per entry max |M_ij| of either model [kg·m²], shape (n, n)."""
    m_min: np.ndarray
    """Per joint min M_ii of the nominal model [kg·m²], shape (n,)."""
    coupling: np.ndarray
    """Per joint max (M⁻¹)_ii M_ii of the nominal model (1: decoupled), shape (n,)."""
    f_res: np.ndarray
    """Per joint max of |F_i − F₀,i| and |h_i − h₀,i| / M_ii of the loaded arm: what
    it differs by, shape (n,) (D19)."""
    m_res: np.ndarray
    """Per entry max |M_ij − M₀,ij|, shape (n, n)."""
    m_inv_max: np.ndarray
    """Per joint max (M⁻¹)_ii of the nominal model [1/(kg·m²)], shape (n,)."""
    f_drive: np.ndarray
    """Per joint max of |F_i| and |h_i + D_i| / (M_ii + I_a,i) of the loaded arm with
    the drive nobody states (:func:`unstated_drive`: friction D, armature I_a)
    [rad/s²], shape (n,); 0 without one (D23)."""
    f_drive_res: np.ndarray
    """The same arm's |F_i − F₀,i| and |h_i + D_i − h₀,i| / (M_ii + I_a,i), shape (n,) (D23)."""
    armature: np.ndarray
    """Per joint I_a of the drive nobody states [kg·m²], shape (n,) (D23)."""


def model_bounds(robot: Robot, universes: Universes, seed: int = 0) -> ModelExtremes:
    """The :class:`ModelExtremes` over :data:`BOUND_SAMPLES` uniform samples of the universes.

    ``f_drive`` and ``f_drive_res`` are those of the loaded arm with the
    drive nobody states (:func:`unstated_drive`): its friction over
    M_ii + I_a, and the F it gives (D23).
    """
    rng = np.random.default_rng(seed)
    n = robot.n
    f_max, m_max, m_min = np.zeros(n), np.zeros((n, n)), np.full(n, np.inf)
    coupling, m_inv_max = np.ones(n), np.zeros(n)
    f_res, m_res = np.zeros(n), np.zeros((n, n))
    f_drive, f_drive_res = np.zeros(n), np.zeros(n)
    nominal, loaded = design_models(robot)
    drive = unstated_drive(robot)
    driven = None if drive.zero else loaded.with_drive(drive)
    for _ in range(BOUND_SAMPLES):
        q = rng.uniform(universes.q_lower, universes.q_upper)
        dq = rng.uniform(universes.dq_lower, universes.dq_upper)
        f0, m0 = nominal.drift(q, dq), nominal.mass_matrix(q)
        f1, m1 = loaded.drift(q, dq), loaded.mass_matrix(q)
        h0, h1 = nominal.bias(q, dq), loaded.bias(q, dq)
        d0, d1 = np.diag(m0), np.diag(m1)
        f_max = np.maximum(f_max, np.maximum(np.abs(f0), np.abs(f1)))
        f_max = np.maximum(f_max, np.maximum(np.abs(h0) / d0, np.abs(h1) / d1))  # D19
        m_max = np.maximum(m_max, np.maximum(np.abs(m0), np.abs(m1)))
        m_min = np.minimum(m_min, d0)
        inverse = _inverse_diagonal(nominal, q, m0)
        coupling = np.maximum(coupling, inverse * d0)
        m_inv_max = np.maximum(m_inv_max, inverse)
        f_res = np.maximum(f_res, np.maximum(np.abs(f1 - f0), np.abs(h1 - h0) / d1))
        m_res = np.maximum(m_res, np.abs(m1 - m0))
        if driven is not None:  # the drive's friction and inertia (D23)
            friction = drive.torque(dq)
            f2 = driven.forward_dynamics(q, dq, -friction)
            h2 = h1 + friction
            d2 = d1 + drive.armature
            f_drive = np.maximum(f_drive, np.maximum(np.abs(f2), np.abs(h2) / d2))
            f_drive_res = np.maximum(
                f_drive_res, np.maximum(np.abs(f2 - f0), np.abs(h2 - h0) / d2)
            )
    return ModelExtremes(
        f_max, m_max, m_min, coupling, f_res, m_res, m_inv_max,
        f_drive, f_drive_res, drive.armature.copy(),
    )  # fmt: skip


def _inverse_diagonal(robot: Robot, q: np.ndarray, m: np.ndarray) -> np.ndarray:
    """diag(M(q)⁻¹), shape (n,): Pinocchio's computeMinverse, else a Cholesky solve."""
    import pinocchio as pin

    try:
        return np.diag(pin.computeMinverse(robot.model, robot.data, robot.configuration(q))).copy()
    except (RuntimeError, ValueError):  # a model Pinocchio's algorithm does not support
        return np.diag(np.linalg.inv(m))


#: Pole p of the sliding loop [1/s] (D16).
POLE = 8.0
#: p without the prior and with exact q̇: c = 2p = 8 /s, which the sampled
#: loop of :func:`unmodelled_loop` bounds, and k = 2p² = 32 /s² (D16).
UNMODELLED_POLE = 4.0
#: With an estimated or noisy q̇, p is at most its bandwidth over this.
NOISY_BANDWIDTH_RATIO = 10.0


class Surface(NamedTuple):
    """Sliding surface (13) and the layer's largest sampled gain, per joint."""

    c: np.ndarray  #: c_i [1/s], shape (n,)
    k: np.ndarray  #: k_i [1/s²], shape (n,)
    kappa: np.ndarray  #: κ_i: the layer's gain (ρ + η)/Φ stays at most κ_i/dt, shape (n,)


#: With a noisy q̇, a light joint's layer gain may be up to this multiple of p (D22).
LIGHT_JOINT_GAIN = 4.0


def surface(
    kappa: np.ndarray,
    velocity_bandwidth: float,
    dt: float,
    prior: bool,
    inertia: np.ndarray | None = None,
) -> Surface:
    r"""The sliding loop of each joint (docs/deviations.md D16).

    Inside the boundary layer, with M̂ ≈ M, the error obeys
    :math:`\dddot e + (c + K)\ddot e + (cK + k)\dot e + kK e = 0` with K the
    layer's gain (ρ + η)/Φ. With c = 2p, k = 2p² and K = p the poles are −p
    and −p(1 ± j); a larger K (ρ's growth, up to the sampled bound κ/dt)
    only stiffens it. The loop is placed so, p = :data:`POLE` = 8 /s, with
    the prior (its M̂ starts at the nominal M) and whenever q̇ is estimated
    or noisy (ω_v finite); there p ≤ ω_v / :data:`NOISY_BANDWIDTH_RATIO` and
    K ≤ p, since q̇'s noise reaches τ through M̂ (c + K) = 3p M̂: the
    velocity gain of computed torque (k_v = 20 /s). Without the prior and
    with exact q̇, p = :data:`UNMODELLED_POLE` = 4 /s (c = 8, k = 32: on the
    surface, poles −4(1 ± j) instead of c = k = 8's −1.2 and −6.8): c dt
    is what the unmodelled sampled loop allows (:func:`unmodelled_loop`),
    and k = 2p² halved the worst joint's tail on every catalogue arm
    (xArm7 0.031 → 0.016 rad) at 1.0–1.4 times the chattering.

    Args:
        kappa: κ_i of the layer (:func:`sampled_layer`, or 0.4 with the prior), shape (n,).
        velocity_bandwidth: ω_v [rad/s] of the q̇ the controller sees
            (:attr:`genfuzz.loop.LoopModel.velocity_bandwidth`; inf: exact).
        dt: Controller period [s].
        prior: Whether M̂ starts at the nominal model (afismc-prior).
        inertia: Per joint largest M_ii [kg·m²], shape (n,): with a noisy q̇ a
            light joint's layer gain is p √(max M_jj / M_ii), at most
            :data:`LIGHT_JOINT_GAIN` p (D22); None: p on every joint.

    """
    kappa = np.asarray(kappa, dtype=float)
    noisy = bool(np.isfinite(velocity_bandwidth))
    if not (prior or noisy):  # c dt bounds the unmodelled sampled loop: c = 8 (p = 4)
        p = np.full(kappa.shape, UNMODELLED_POLE)
        return Surface(c=2.0 * p, k=2.0 * p * p, kappa=kappa)
    p = np.full(kappa.shape, POLE)
    if noisy:
        p = np.minimum(p, velocity_bandwidth / NOISY_BANDWIDTH_RATIO)
        light = np.ones(kappa.shape)
        if inertia is not None:  # q̇'s noise reaches τ through √M_ii K_i (D22)
            d = np.asarray(inertia, dtype=float)
            light = np.clip(np.sqrt(np.max(d) / np.maximum(d, 1e-300)), 1.0, LIGHT_JOINT_GAIN)
        kappa = np.minimum(kappa, p * dt * light)
    return Surface(c=2.0 * p, k=2.0 * p * p, kappa=kappa)


def gains_for(
    robot: Robot,
    universes: Universes,
    prior: bool = False,
    loop: LoopModel | None = None,
) -> AFISMCGains:
    """Default gains for ``robot`` (see the module docstring).

    Args:
        robot: The nominal model.
        universes: The fuzzy systems' universes.
        prior: Gains of afismc-prior.
        loop: The loop the controller will see: its period, its lag T
            (:func:`sampled_rate`) and the bandwidth ω_v of its q̇
            (:func:`surface`); the exact loop at 1 kHz if None.

    """
    loop = loop or LoopModel()
    dt, lag, velocity_bandwidth = loop.dt, float(loop.lag or loop.dt), loop.velocity_bandwidth
    f_max, m_max, m_min, coupling, f_res, m_res, m_inv_max, f_drive, f_drive_res, armature = (
        model_bounds(robot, universes)
    )
    phi = 0.05
    diag = np.diag(m_max)
    m_floor = M_FLOOR * np.sqrt(np.outer(diag, diag))
    model_f = np.maximum(2.0 * f_max, F_FLOOR)  # (n,)
    model_m = np.maximum(2.0 * m_max, m_floor)  # (n, n)
    bound_f, bound_m = model_f, model_m
    diag_floor = M_FLOOR_DIAG * m_min  # m̂_ii >= L_i (D12)
    room_f = np.maximum(2.0 * f_drive, F_FLOOR)
    if prior:  # the residual covers what the loaded arm differs by (D13)
        bound_f = np.maximum(2.0 * f_res, F_FLOOR)
        bound_m = np.maximum(2.0 * m_res, m_floor)
        diag_floor = -np.diag(bound_m)  # the room is above it: a drive only adds inertia
        room_f = np.maximum(2.0 * f_drive_res, F_FLOOR)
    # Rates per unit of the bounds without the drive (D13); ...
    rate_f = F_RATE * bound_f  # per unit of the residual's bound with the prior
    rate_m = M_RATE * bound_m  # with the prior, M̂'s law multiplies a: slow on a long chain
    a_bound = np.maximum(2.0 * f_max, F_FLOOR)
    rate_m = rate_m * sampled_rate(rate_m, a_bound, m_inv_max, dt, lag or dt)[:, None]
    # ... the boxes leave room for the drive nobody states, and M̂'s diagonal
    # learns it as fast as a step of its law allows (D23).
    room_m = 2.0 * armature  # (n,) [kg·m²]
    if lag > dt:  # a lagged loop: the whole room's rate (D23; D24 scales the prior's rows)
        extra = M_RATE * room_m
    else:
        extra = room_rate(M_RATE * room_m, rate_m, a_bound, m_inv_max, dt, lag or dt)
    rate_m[np.diag_indices(robot.n)] += extra
    if prior:  # only the room its rate learns: the prior's κ has no online bound (D23)
        room_m = extra / M_RATE
    bound_f = np.maximum(bound_f, room_f)
    bound_m = bound_m + np.diag(room_m)
    kappa = np.full(robot.n, PHI_SAMPLING)
    layer_inertia = np.zeros(robot.n)
    if not prior:
        kappa, layer_inertia = sampled_layer(m_min, coupling)
    sliding = surface(kappa, velocity_bandwidth, dt, prior, np.diag(m_max))
    # The ring guard wherever q̇ is exact (D18; with the prior too since D19):
    # with an estimated q̇, κ ≤ p dt and s alternates with the estimate's
    # quantisation, not with the layer.
    exact = not np.isfinite(velocity_bandwidth)
    ring_decay = RING_DECAY if exact else 0.0
    # With the prior, M̂'s rows no faster than the layer damps over the loop's
    # lag (D24); without it 1/m̂_ii overstates (M⁻¹)_ii while M̂ learns from its
    # floor. The exact loop (T = dt) as before.
    learning_lag = coupling * lag if (prior and lag > dt) else np.zeros(robot.n)
    # A design that believes q̇ exact holds, for the loop it was not told of
    # (D20 sees q̇ noisy), M̂'s rows as a real arm's loop would have them (D17, D24).
    noisy_rate, noisy_lag = np.ones(robot.n), np.zeros(robot.n)
    if exact:
        noisy_rate = sampled_rate(rate_m, a_bound, m_inv_max, dt, max(UNKNOWN_LAG, dt))
        if prior:
            noisy_lag = coupling * max(UNKNOWN_LAG, dt)
    return AFISMCGains(
        c=sliding.c,
        k=sliding.k,
        phi=phi,
        eta=0.1,
        gamma_f=rate_f,
        gamma_m=rate_m,
        gamma_rho=20.0,
        rho0=0.2,
        rho_deadzone=phi,
        phi_sampling=sliding.kappa,
        layer_inertia=layer_inertia,
        ring_decay=ring_decay,
        learning_lag=learning_lag,
        noisy_rate=np.maximum(noisy_rate, 1e-300),
        noisy_lag=noisy_lag,
        rho_max=np.maximum(2.0 * np.maximum(f_max, f_drive), F_FLOOR),
        bound_f=bound_f,
        bound_m=bound_m,
        m_floor=diag_floor,
        projection="rule",
        m_law="gradient",
    )


def sampled_layer(m_min: np.ndarray, coupling: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """κ_i of the sampled boundary layer without the prior, and its inertia b_i (D15).

    The layer's loop gain is κ (M⁻¹M̂)_ii. Online, κ_i ≤ b_i / m̂_ii with
    b_i = ``KAPPA_BOX`` min M_ii: what M̂ has learned, not the top of its
    box, bounds the layer's torque (the box allows m̂_ii 5–270 times min M_ii
    on the catalogue's shoulders: κ was 0.003–0.015 there, and the pan joints
    of the SO-ARMs missed 0.03 rad). Statically κ_i ≤ min(:data:`KAPPA_LEARNING`,
    1 / coupling_i): a coupled joint's inverse inertia exceeds 1/M_ii by up to
    the coupling factor, and M̂, learned from its floor, is not yet M
    (measured: 0.2 set off bursts on the TALOS and TIAGo wrists where their
    rolls line up, 0.1 none over 40 s).

    Args:
        m_min: Per joint min M_ii of the nominal model [kg·m²], shape (n,).
        coupling: Per joint max (M⁻¹)_ii M_ii, shape (n,).

    Returns:
        κ_i, shape (n,), and b_i [kg·m²], shape (n,).

    """
    kappa = np.minimum(KAPPA_LEARNING, COUPLING / np.maximum(coupling, 1.0))
    return kappa, KAPPA_BOX * np.asarray(m_min, dtype=float)


#: Largest worst-case gain g of one step of M̂'s law with no lag but the sample's
#: (:func:`sampled_rate`, D17); a loop lagging T allows (dt / T)² of it.
SAMPLED_RATE_GAIN = 3.0


def sampled_rate(
    rate_m: np.ndarray, a_bound: np.ndarray, m_inv_max: np.ndarray, dt: float, lag: float
) -> np.ndarray:
    r"""Factor per row of γ_m that bounds the gain of one step of M̂'s law (D17), shape (n,).

    One step of θ̇_mij = −γ_m,ij s_i a_j ξ changes τ_i by γ s_i Σ_j a_j² dt, so
    q̈_i by (M⁻¹)_ii times that and s_i, one step on, by
    :math:`g_i = dt^2 (M^{-1})_{ii} \sum_j \gamma_{m,ij} a_j^2` times s_i: with a
    at its bound (M_f = 2 max |F|) and (M⁻¹)_ii at its largest, a worst
    case. M̂'s law and the arm then ring at about √g_i / dt, which a loop
    lagging T holds while √g_i T / dt stays small: rows with
    g_i > :data:`SAMPLED_RATE_GAIN` (dt / T)² are scaled to it
    (:attr:`genfuzz.loop.LoopModel.lag`). Measured, exact loop: the catalogue's arms have
    g ≤ 7.5 (TIAGo's arm) and learn well; ``make-arm 20`` diverged in 0.05 s
    at g = 1 020 and held the arm at 306 and below. Realistic loop
    (T = 6.7 dt): afismc-prior diverged on SO-ARM100's gripper (g = 2.5),
    SO-ARM101's wrist (0.95) and TIAGo's wrist (4.7); a cap of 0.22 still
    lost SO-ARM100 (its rows couple through M⁻¹), 3 (dt/T)² = 0.067 holds all three.

    Args:
        rate_m: γ_m,ij, shape (n, n).
        a_bound: Bound of |a_j| [rad/s²], shape (n,).
        m_inv_max: max (M⁻¹)_ii [1/(kg·m²)], shape (n,).
        dt: Controller period [s].
        lag: T [s], :attr:`genfuzz.loop.LoopModel.lag` (dt: no lag but the sample's).

    """
    gain = step_gain(rate_m, a_bound, m_inv_max, dt)
    cap = SAMPLED_RATE_GAIN * (dt / max(lag, dt)) ** 2
    return np.minimum(1.0, cap / np.maximum(gain, 1e-300))


def step_gain(
    rate_m: np.ndarray, a_bound: np.ndarray, m_inv_max: np.ndarray, dt: float
) -> np.ndarray:
    r"""The step gain :math:`g_i = dt^2 (M^{-1})_{ii} \sum_j \gamma_{m,ij} a_j^2`, shape (n,) (D17).

    Its arguments are :func:`sampled_rate`'s.
    """
    return dt * dt * m_inv_max * (rate_m * a_bound[None, :] ** 2).sum(axis=1)


#: The room's rate raises a row's step gain g (:func:`step_gain`) to at most this,
#: whatever the loop (D23): 0.1 (dt / T)² at ``realistic``'s T = 6.7 dt.
ROOM_RATE_GAIN = 0.0022


def room_rate(
    rate: np.ndarray,
    rate_m: np.ndarray,
    a_bound: np.ndarray,
    m_inv_max: np.ndarray,
    dt: float,
    lag: float,
) -> np.ndarray:
    r"""The rate γ_room,i M̂'s diagonal adds to learn a drive nobody states, shape (n,) (D23).

    ``rate`` (M_RATE times the room, per joint) scaled so that the row's one
    step gain g_i (:func:`step_gain`, with the rates ``rate_m`` already there)
    rises to at most :data:`ROOM_RATE_GAIN` (dt / T)², and not at all where it
    is there already. A drive's rotor inertia can be hundreds of times a light
    wrist's (xArm7's joint 7: 670): at the full rate per unit of that box
    the step gain of a drive-less arm would reach the stability cap (g = 3)
    and M̂'s diagonal would wander over the room the drive leaves (measured
    in the ideal loop: TIAGo's arm 0.0027 → 0.0090 rad, SO-ARM101 diverged).

    Args:
        rate: γ_m,ii of the room alone [1/s], shape (n,).
        rate_m: γ_m,ij without it, shape (n, n).
        a_bound: Bound of |a_j| [rad/s²], shape (n,).
        m_inv_max: max (M⁻¹)_ii [1/(kg·m²)], shape (n,).
        dt: Controller period [s].
        lag: T [s] (dt: no lag but the sample's).

    """
    base = step_gain(rate_m, a_bound, m_inv_max, dt)
    extra = dt * dt * m_inv_max * rate * a_bound**2
    free = np.maximum(ROOM_RATE_GAIN - base, 0.0)
    return rate * np.minimum(1.0, free / np.maximum(extra, 1e-300))


#: Samples of the arm's configurations for :func:`unmodelled_loop`.
LOOP_SAMPLES = 64


def lightest_mode(robot: Robot, configurations: Sequence[np.ndarray]) -> tuple[float, list[str]]:
    """λ_max of D^{1/2} M⁻¹ D^{1/2} (D = diag M) over ``configurations``, and its main joints.

    The gain of the arm's lightest mode relative to its joints' own inertia
    (1: decoupled); inf where M is singular.
    """
    worst, mode = 0.0, np.zeros(robot.n)
    for q in configurations:
        m = robot.mass_matrix(q)
        d = np.sqrt(np.diag(m))
        try:
            inverse = np.linalg.inv(m)
        except np.linalg.LinAlgError:
            worst, mode = np.inf, np.ones(robot.n)
            break
        values, vectors = np.linalg.eigh(inverse * np.outer(d, d))
        if values[-1] > worst:
            worst, mode = float(values[-1]), vectors[:, -1]
    order = np.argsort(-np.abs(mode))
    return worst, [robot.joint_names[int(i)] for i in order[: min(2, robot.n)]]


def unmodelled_loop(robot: Robot, dt: float = 1e-3, c: float = 8.0) -> str | None:
    r"""Why ``afismc`` cannot hold this arm in sampled time, or None (D17).

    Without a model, M̂ starts diagonal at its floor and learns M's diagonal
    first: the c ė term then feeds the joint velocities back with the
    per-step gain matrix c dt M⁻¹ diag(M). Its largest eigenvalue λ_max
    (that of the symmetric D^{1/2} M⁻¹ D^{1/2}, D = diag(M); at least
    every joint's (M⁻¹)_ii M_ii, 1: decoupled) is the gain of the arm's
    lightest mode: a long chain, or two joints whose axes line up (a wrist
    roll–pitch–roll at zero pitch). Above 1 the loop overshoots in one step
    whatever M̂ learns. Measured: a 20-link planar chain (c dt λ up to 10²)
    diverged in 4 ms; the TIAGo arm (1.3: arm_5 and arm_7 line up at
    arm_6 = 0) bursts into chatter each time arm_6 crosses zero from 14 s on
    (40 s: 0.37 rad tail, 4.7·10³ N·m/s); the xArm7 (0.93) and every other
    catalogue arm (≤ 0.56) track over 40 s. Configurations: home and
    :data:`LOOP_SAMPLES` uniform samples of the limits (±π where a joint
    has none).

    Args:
        robot: The arm.
        dt: Controller period [s].
        c: Slope of the sliding surface [1/s].

    """
    rng = np.random.default_rng(0)
    lower = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    configurations = [robot.home] + [rng.uniform(lower, upper) for _ in range(LOOP_SAMPLES)]
    worst, joints = lightest_mode(robot, configurations)
    gain = c * dt * worst
    if gain <= 1.0:
        return None
    return (
        f"afismc left out: without a model its sampled loop is unstable on this arm at "
        f"dt = {dt:g} s (the mode of joints {' and '.join(repr(j) for j in joints)} has "
        f"λ_max(M⁻¹ diag M) = {worst:.3g}: c dt times it is {gain:.3g} > 1); "
        "afismc-prior and ctc use the URDF's model"
    )


#: Largest 3pTλ at which ``afismc`` was measured to hold a lagged loop (D21): the
#: catalogue's arms that track in ``realistic`` read ≤ 2.2 (z1 2.2, Panda 1.8), those
#: that miss or diverge ≥ 2.6 (TALOS arm 2.6, SO-ARM101 3.2, double pendulum 3.0,
#: SO-ARM100 3.9, xArm7 19).
LAG_FIGURE = 2.4
#: Samples of the reference for :func:`lagged_loop`.
LAG_SAMPLES = 200


def lagged_loop(
    robot: Robot, reference: Reference | None, duration: float, loop: LoopModel
) -> str | None:
    r"""Why ``afismc`` cannot hold this arm in this loop's lag, or None (D21).

    Without a model, M̂ is learned from a diagonal floor, and along the arm's
    lightest mode the velocity loop's gain is its designed 3p times λ, the
    largest eigenvalue of D^{1/2} M⁻¹ D^{1/2} (:func:`lightest_mode`); the
    torque answers T late (the loop's lag). Where the figure 3pTλ along the
    reference exceeds :data:`LAG_FIGURE` the loop loses its phase margin on
    that mode. p is the one :func:`surface` places for ``afismc`` in this
    loop. The exact loop (T = dt) is :func:`unmodelled_loop`'s, and this
    check leaves it alone.

    Args:
        robot: The arm.
        reference: What it will track (None: no check).
        duration: Time span of ``reference`` [s].
        loop: The loop the controller will see.

    """
    lag = float(loop.lag or loop.dt)
    if reference is None or lag <= loop.dt:
        return None
    p = (
        UNMODELLED_POLE
        if loop.exact_velocity
        else min(POLE, loop.velocity_bandwidth / NOISY_BANDWIDTH_RATIO)
    )
    ts = np.linspace(0.0, duration, LAG_SAMPLES)
    worst, joints = lightest_mode(robot, list(reference.sample(ts).q))
    figure = 3.0 * p * lag * worst
    if figure <= LAG_FIGURE:
        return None
    return (
        f"afismc left out: without a model its velocity loop (3p = {3.0 * p:g} /s) meets "
        f"this loop's lag (T = {1e3 * lag:.3g} ms) along the mode of joints "
        f"{' and '.join(repr(j) for j in joints)} (λ_max(M⁻¹ diag M) = {worst:.3g} on the "
        f"reference): 3pTλ = {figure:.3g} > {LAG_FIGURE:g}; afismc-prior and ctc use the "
        "URDF's model"
    )


def joint_parents(robot: Robot) -> tuple[int, ...]:
    """Parent of each joint in velocity order (−1: attached to the base), from the tree."""
    index_of = {j.index: k for k, j in enumerate(robot.joints)}
    parents = []
    for j in robot.joints:
        p = robot.model.parents[j.index]
        while p > 0 and p not in index_of:  # a joint genfuzz does not control
            p = robot.model.parents[p]
        parents.append(index_of.get(p, -1))
    return tuple(parents)


class NominalModel:
    r"""The nominal model of ``afismc-prior``, evaluated online (docs/deviations.md D11).

    .. math::

        F_0(q, \dot q) = -M_0^{-1}\left(C_0\dot q + G_0\right)

    by ABA and M₀(q) by CRBA on a private copy of the nominal URDF model,
    with the armature of the drive the robot states in M₀
    (:meth:`genfuzz.robot.Robot.with_drive`); its friction is fed forward
    by every controller alike (:meth:`~genfuzz.controllers.Controller.set_friction`,
    D25). What the fuzzy systems then correct.

    Args:
        robot: The nominal model (copied, never modified).

    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot.copy()
        self.n = robot.n

    def drift(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """F₀(q, q̇) [rad/s²], shape (n,)."""
        return self.robot.drift(q, dq)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M₀(q) [kg·m²], shape (n, n)."""
        return self.robot.mass_matrix(q)
