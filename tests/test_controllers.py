from __future__ import annotations

import numpy as np
import pytest

from genfuzz import (
    AdaptiveFuzzyISMC,
    AFISMCGains,
    ComputedTorque,
    ConfigError,
    Controller,
    DimensionError,
    StepController,
    Universes,
    paper_controller,
)
from genfuzz.controllers import _kernels


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"c": 0.0}, "c must be > 0, got 0.0"),
        ({"k": -1.0}, "k must be > 0, got -1.0"),
        ({"phi": [0.1, 0.0]}, "phi must be > 0, got [0.1, 0.0]"),
        ({"gamma_f": 0.0}, "gamma_f must be > 0, got 0.0"),
        ({"gamma_m": -0.5}, "gamma_m must be > 0, got -0.5"),
        ({"gamma_rho": float("nan")}, "gamma_rho must be finite, got nan"),
        ({"bound_f": 0}, "bound_f must be > 0, got 0"),
        ({"bound_m": -80.0}, "bound_m must be > 0, got -80.0"),
        ({"eta": -0.01}, "eta must be >= 0, got array([-0.01])"),
        ({"rho_max": 0.0}, "rho_max must be > 0 (inf for no bound), got 0.0"),
        ({"projection": "cube"}, "projection must be one of 'rule', 'ball', got 'cube'"),
        (
            {"m_law": "magic"},
            "m_law must be one of 'gradient', 'printed', 'printed-tau', got 'magic'",
        ),
    ],
)
def test_gains_are_validated(changes, message) -> None:
    with pytest.raises(ConfigError) as info:
        AFISMCGains(**changes)
    assert str(info.value) == message


def test_unknown_gain() -> None:
    with pytest.raises(ConfigError, match="unknown gain 'gamma'; gains: c, k, phi"):
        AFISMCGains().replace(gamma=1.0)


def test_per_joint_gains_must_match_n() -> None:
    with pytest.raises(DimensionError, match=r"c must have shape \(3,\), got \(2,\)"):
        AdaptiveFuzzyISMC(3, AFISMCGains(c=[1.0, 2.0]))


@pytest.mark.parametrize("dt", [0.0, -1e-3, float("nan"), float("inf"), "0.001"])
def test_dt_is_validated_each_step(dt) -> None:
    ctrl = paper_controller()
    z = np.zeros(2)
    with pytest.raises(ConfigError, match="dt must be a finite number > 0 and <= 1 s"):
        ctrl.step(z, z, z, z, z, dt)


def test_state_shapes_are_checked() -> None:
    ctrl = paper_controller()
    z = np.zeros(2)
    with pytest.raises(DimensionError) as info:
        ctrl.step(np.zeros(3), z, z, z, z, 1e-3)
    assert str(info.value) == "q must have shape (2,), got (3,)"


def test_protocol() -> None:
    assert isinstance(paper_controller(), StepController)
    assert isinstance(paper_controller(), Controller)


def test_paper_controller_configuration() -> None:
    ctrl = paper_controller()
    g = ctrl.gains
    np.testing.assert_allclose(g.c, [1.2, 0.8])
    np.testing.assert_allclose(g.k, [0.5, 0.5])
    np.testing.assert_array_equal(g.gamma_f, 50.0)
    np.testing.assert_array_equal(g.gamma_m, 0.5)
    assert g.gamma_rho == 0.1
    np.testing.assert_array_equal(g.bound_f, 40.0)
    np.testing.assert_array_equal(g.bound_m, 80.0)
    np.testing.assert_allclose(g.phi, 0.1)
    np.testing.assert_allclose(g.eta, 0.01)
    np.testing.assert_allclose(ctrl.rho, 0.2)
    assert g.projection == "ball"
    assert ctrl.structure.name == "full"  # the paper's: one system over every input
    assert [s.rule_base.n_rules for s in ctrl.f_hat.systems] == [81]
    assert [s.rule_base.n_rules for s in ctrl.m_hat.systems] == [9]
    assert ctrl.f_hat.n_outputs == 2 and ctrl.m_hat.n_outputs == 4
    # No prior knowledge: zero consequents, hence zero torque at the start.
    z = np.zeros(2)
    tau = ctrl.step(np.array([0.5, -0.5]), z, z, z, z, 1e-3)
    np.testing.assert_array_equal(tau, 0.0)


def test_sliding_surface_and_laws_one_step() -> None:
    """One step against a hand computation of (13), (39), (23), (26)–(28)."""
    ctrl = paper_controller()
    dt = 1e-3
    q, dq = np.array([0.4, -0.3]), np.array([0.1, 0.2])
    qd, dqd, ddqd = np.array([0.0, 0.8]), np.array([1.0, 0.0]), np.array([0.0, -0.8])
    ctrl.step(q, dq, qd, dqd, ddqd, dt)  # ∫e = 0 here; now ∫e = e dt
    e, de = q - qd, dq - dqd
    f_before = ctrl.f_hat(np.concatenate((q, dq))).copy()
    m_before = ctrl.m_hat(q).reshape(2, 2).copy()
    rho_before = ctrl.rho.copy()
    tau = ctrl.step(q, dq, qd, dqd, ddqd, dt)
    c, k = np.array([1.2, 0.8]), np.array([0.5, 0.5])
    s = c * e + de + k * e * dt
    np.testing.assert_allclose(ctrl.s, s, atol=1e-15)
    v = ddqd - c * de - k * e - (rho_before + 0.01) * np.clip(s / 0.1, -1, 1)
    a = v - f_before
    np.testing.assert_allclose(tau, m_before @ a, atol=1e-12)
    np.testing.assert_allclose(ctrl.rho, rho_before + dt * 0.1 * np.abs(s), atol=1e-15)
    # F̂ moved along +γ_f s ξ, M̂ along −γ_m s aᵀ ξ (ξ sums to 1 at the same x).
    np.testing.assert_allclose(
        ctrl.f_hat(np.concatenate((q, dq))) - f_before, dt * 50 * s * _xi_sq(ctrl.f_hat, q, dq)
    )
    dm = ctrl.m_hat(q).reshape(2, 2) - m_before
    assert np.sign(dm[0, 0]) == -np.sign(s[0] * a[0])


def _xi_sq(approx, q, dq):
    rules = approx.systems[0].rule_base
    _, xi = rules.active(np.concatenate((q, dq)))
    return float(xi @ xi)


def test_reset_restores_initial_state() -> None:
    ctrl = paper_controller()
    rng = np.random.default_rng(0)
    for _ in range(20):
        ctrl.step(
            rng.normal(size=2), rng.normal(size=2), np.zeros(2), np.zeros(2), np.zeros(2), 1e-2
        )
    ctrl.reset()
    np.testing.assert_allclose(ctrl.rho, 0.2)
    assert ctrl.f_hat.max_abs() == 0.0 and ctrl.m_hat.max_abs() == 0.0
    z = np.zeros(2)
    np.testing.assert_array_equal(ctrl.step(z + 0.5, z, z, z, z, 1e-3), 0.0)


def test_universes_must_match() -> None:
    with pytest.raises(ConfigError, match="universes must cover 3 joints"):
        AdaptiveFuzzyISMC(3, universes=Universes.symmetric(2, 1.0, 1.0))


def test_computed_torque_on_exact_model(twolink) -> None:
    ctrl = ComputedTorque(twolink, 50, 20)
    q, dq = np.array([0.3, -0.2]), np.array([0.1, 0.4])
    qd, dqd, ddqd = np.array([0.0, 0.5]), np.array([1.0, 0.0]), np.array([0.2, -0.1])
    tau = ctrl.step(q, dq, qd, dqd, ddqd, 1e-3)
    ddq = twolink.forward_dynamics(q, dq, tau)
    # Error dynamics ë + k_v ė + k_p e = 0 with e = q_d − q.
    e, de = qd - q, dqd - dq
    np.testing.assert_allclose(ddqd - ddq + 20 * de + 50 * e, 0.0, atol=1e-9)


def test_computed_torque_gains_validated(twolink) -> None:
    with pytest.raises(ConfigError, match="kp must be > 0"):
        ComputedTorque(twolink, kp=0.0)


def test_computed_torque_with_the_printed_sign_is_unstable(twolink) -> None:
    """Deviation D2: the paper's e = q − q_d in the law makes the loop unstable."""
    from genfuzz import DivergenceError, paper_scenario, simulate

    class PrintedSign(ComputedTorque):
        def compute(self, q, dq, ddq_des, err, dt):
            return self.robot.inverse_dynamics(q, dq, ddq_des + self.kv * err.de + self.kp * err.e)

    sc = paper_scenario(payload=False)
    with pytest.raises(DivergenceError):
        simulate(twolink, PrintedSign(twolink), sc.reference, 5.0, q0=sc.q0)


@pytest.mark.parametrize("fast", [True, False])
def test_rho_dead_zone_and_cap(fast: bool) -> None:
    z = np.zeros(2)
    e_small, e_big = np.array([0.01, 0.0]), np.array([1.0, 0.0])  # s = c e at rest
    gains = paper_controller().gains.replace(rho_deadzone=0.1, rho_max=0.25)
    ctrl = AdaptiveFuzzyISMC(2, gains, paper_controller().universes, fast=fast)
    ctrl.step(e_small, z, z, z, z, 1e-3)  # |s| = 0.012 < δ: no growth
    np.testing.assert_allclose(ctrl.rho, 0.2)
    for _ in range(5):
        ctrl.step(e_big, z, z, z, z, 1.0)  # |s| > δ: grows, up to ρ_max
    np.testing.assert_allclose(ctrl.rho, [0.25, 0.2])
    with pytest.raises(ConfigError, match="rho_deadzone must be >= 0, got -1.0"):
        AFISMCGains(rho_deadzone=-1.0)


class _Nominal:
    """A smooth stand-in nominal model (F₀, M₀) for the prior path."""

    def drift(self, q, dq):
        return -np.sin(q) - 0.1 * dq

    def mass_matrix(self, q):
        return 2.0 * np.eye(len(q)) + 0.1 * np.outer(np.cos(q), np.cos(q))


@pytest.mark.parametrize(
    ("n", "changes", "structure", "prior"),
    [
        (1, {}, "full", False),
        (2, {"projection": "ball", "bound_f": 3.0, "bound_m": 2.0}, "full", False),
        (2, {"projection": "ball", "bound_f": 3.0, "bound_m": 2.0}, "full", True),
        (3, {"bound_f": 0.5, "rho_max": 0.3}, "local", True),
        (4, {"projection": "ball", "bound_f": 1.0}, "local", False),
        (2, {"rho_deadzone": 0.8, "rho_max": 2.0}, "full", False),
        (2, {"phi_sampling": 0.4, "gamma_rho": 50.0}, "full", True),
        (2, {"phi_sampling": 0.4, "layer_inertia": 0.3, "gamma_rho": 50.0}, "full", False),
        (3, {"phi_sampling": 0.3, "layer_inertia": [0.1, 2.0, 0.0], "rho0": 4.0}, "local", True),
        (2, {"phi_sampling": 0.4, "ring_decay": 0.2, "rho0": 3.0}, "full", False),
        (3, {"learning_lag": [5.0, 0.0, 20.0], "phi_sampling": 0.3}, "full", True),
        (2, {"learning_lag": 8.0, "layer_inertia": 0.3, "phi_sampling": 0.4}, "full", False),
        (2, {"ring_decay": 0.05, "noisy_rate": [0.3, 1.0], "noisy_lag": 6.0}, "full", True),
        (2, {"m_law": "printed"}, "full", False),
        (2, {"m_law": "printed-tau"}, "full", False),
    ],
)
def test_fast_step_equals_reference(n, changes, structure, prior) -> None:
    """The compiled step against ``compute_reference``, on random states, to 1e-12."""
    gains = AFISMCGains(**changes)
    universes = Universes.symmetric(n, 1.0, 1.5)
    kw = {"structure": structure, "nominal": _Nominal() if prior else None}
    fast = AdaptiveFuzzyISMC(n, gains, universes, **kw)
    ref = AdaptiveFuzzyISMC(n, gains, universes, **kw, fast=False)
    assert fast.structure.name == structure
    rng = np.random.default_rng(n)
    q = rng.uniform(-1, 1, n)
    for k in range(300):
        q = q + rng.normal(scale=0.1, size=n)
        args = (q, rng.normal(size=n), rng.normal(size=n), rng.normal(size=n), rng.normal(size=n))
        tau_fast = fast.step(*args, 1e-2)
        tau_ref = ref.step(*args, 1e-2)
        np.testing.assert_allclose(tau_fast, tau_ref, atol=1e-12, rtol=1e-12)
    np.testing.assert_allclose(fast.s, ref.s, atol=1e-12)
    np.testing.assert_allclose(fast.rho, ref.rho, atol=1e-12)
    for a, b in ((fast.f_hat, ref.f_hat), (fast.m_hat, ref.m_hat)):
        np.testing.assert_allclose(a.values, b.values, atol=1e-12)
    for key, value in fast.telemetry().items():
        np.testing.assert_allclose(value, ref.telemetry()[key], atol=1e-10)


def test_prior_is_the_nominal_model_plus_the_residual() -> None:
    """With θ = 0, afismc-prior's estimates are exactly the nominal model's (D11)."""
    n = 3
    ctrl = AdaptiveFuzzyISMC(n, universes=Universes.symmetric(n, 1.0, 1.0), nominal=_Nominal())
    q, dq = np.array([0.3, -0.2, 0.5]), np.array([0.1, 0.0, -0.4])
    qd = np.zeros(n)
    tau = ctrl.step(q, dq, qd, qd, qd, 1e-3)
    s = 1.0 * q + dq  # c = 1, ∫e = 0 at the first step
    v = -1.0 * dq - 0.5 * q - (0.2 + 0.01) * np.clip(s / 0.1, -1, 1)
    a = v - _Nominal().drift(q, dq)
    np.testing.assert_allclose(ctrl.last_a, a, atol=1e-12)
    np.testing.assert_allclose(tau, _Nominal().mass_matrix(q) @ a, atol=1e-12)


def test_non_finite_state_is_a_clear_error() -> None:
    z = np.zeros(2)
    for fast in (True, False):
        ctrl = AdaptiveFuzzyISMC(2, fast=fast)
        with pytest.raises(ConfigError) as info:
            ctrl.step(np.array([np.nan, 0.0]), z, z, z, z, 1e-3)
        assert str(info.value) == "q must be finite, got array([nan,  0.])"
        with pytest.raises(ConfigError, match="ddq_des must be finite"):
            ctrl.step(z, z, z, z, np.array([0.0, np.inf]), 1e-3)


@pytest.mark.parametrize("fast", [True, False])
def test_sampled_boundary_layer_widens_with_rho(fast: bool) -> None:
    """With φ_sampling = κ, Φ' = max(Φ, (ρ + η) dt / κ): the layer's gain is at most κ/dt."""
    base = paper_controller().gains.replace(rho0=5.0, eta=0.0, gamma_rho=1e-12)
    z = np.zeros(2)
    q = np.array([0.05, 0.0])  # s = c e = 0.06 at rest
    dt = 1e-2
    taus = {}
    for kappa in (0.0, 0.4):
        gains = base.replace(phi_sampling=kappa)
        ctrl = AdaptiveFuzzyISMC(2, gains, paper_controller().universes, fast=fast)
        ctrl.step(q, z, z, z, z, dt)
        taus[kappa] = ctrl.last_a.copy()
    s = 1.2 * 0.05
    # a = v' − F̂ with F̂ = 0: v'_1 = −c ė − k e − (ρ + η) sat(s/Φ').
    fixed = -0.5 * 0.05 - 5.0 * min(s / 0.1, 1.0)
    widened = -0.5 * 0.05 - 5.0 * (s / (5.0 * dt / 0.4))
    assert taus[0.0][0] == pytest.approx(fixed)
    assert taus[0.4][0] == pytest.approx(widened)


@pytest.mark.parametrize("fast", [True, False])
def test_layer_inertia_bounds_the_layer_by_what_m_hat_holds(fast: bool) -> None:
    """κ_i ≤ b_i / m̂_ii at each step (D15): the layer's torque gain, not its κ, is bounded."""
    base = paper_controller().gains.replace(
        rho0=5.0, eta=0.0, gamma_rho=1e-12, phi_sampling=0.4, projection="rule"
    )
    z = np.zeros(2)
    q = np.array([0.05, 0.0])  # s = c e = 0.06 at rest
    dt = 1e-2
    s = 1.2 * 0.05
    for floor, b, kappa in ((2.0, 0.2, 0.1), (0.1, 0.2, 0.4), (2.0, 0.0, 0.4)):
        gains = base.replace(m_floor=floor, layer_inertia=b)  # M̂'s diagonal starts at the floor
        ctrl = AdaptiveFuzzyISMC(2, gains, paper_controller().universes, fast=fast)
        ctrl.step(q, z, z, z, z, dt)
        widened = -0.5 * 0.05 - 5.0 * min(s / (5.0 * dt / kappa), 1.0)
        assert ctrl.last_a[0] == pytest.approx(widened), (floor, b)


@pytest.mark.parametrize("fast", [True, False])
def test_ring_guard_lowers_the_layer_where_s_alternates(fast: bool) -> None:
    """D18: s alternating sample to sample beyond Φ lowers κ for good; a smooth s leaves it."""
    gains = paper_controller().gains.replace(
        rho0=50.0, eta=0.0, gamma_rho=1e-12, phi_sampling=0.4, ring_decay=0.05, projection="rule"
    )
    z = np.zeros(2)
    guarded = AdaptiveFuzzyISMC(2, gains, paper_controller().universes, fast=fast)
    plain = AdaptiveFuzzyISMC(2, gains.replace(ring_decay=0.0), guarded.universes, fast=fast)
    inside = AdaptiveFuzzyISMC(2, gains, guarded.universes, fast=fast)
    de = np.array([0.0, 0.1])  # joint 1's q̇ is its q's derivative (D20 leaves it alone)
    for k in range(200):  # joint 0's error alternates, joint 1's grows smoothly
        e = np.array([0.2 * (-1) ** k, 1e-4 * k])  # s_0 = c e_0 = ±0.24, beyond Φ = 0.1
        guarded.step(e, de, z, z, z, 1e-3)
        plain.step(e, de, z, z, z, 1e-3)
        inside.step(0.05 * e, 0.05 * de, z, z, z, 1e-3)  # s_0 = ±0.012: inside the layer
    scale = guarded.layer_scale
    assert scale[0] == pytest.approx(_kernels.RING_FLOOR) and scale[1] == 1.0  # 0.95^180, floored
    assert np.all(plain.layer_scale == 1.0)
    assert np.all(inside.layer_scale == 1.0)  # a stable alternation inside Φ is left alone
    # The layer's robust term on joint 0 is what its lowered κ allows: Φ' = (ρ + η) dt / κ.
    robust = {id(c): c.last_a[0] + 0.5 * 0.2 * (-1) ** 199 for c in (guarded, plain)}
    assert abs(robust[id(guarded)]) < 0.25 * abs(robust[id(plain)])  # 0.24 / 1.25 of it
    assert guarded.last_a[1] == pytest.approx(plain.last_a[1])
    guarded.reset()
    assert np.all(guarded.layer_scale == 1.0)


@pytest.mark.parametrize("fast", [True, False])
def test_noise_cap_lowers_the_layer_where_dq_is_not_q_s_derivative(fast: bool) -> None:
    """D20: a q̇ that is not the derivative of q (counts through a filter) caps κ at p dt."""
    gains = paper_controller().gains.replace(phi_sampling=0.4, ring_decay=0.05, projection="rule")
    exact = AdaptiveFuzzyISMC(2, gains, paper_controller().universes, fast=fast)
    noisy = AdaptiveFuzzyISMC(2, gains, exact.universes, fast=fast)
    plain = AdaptiveFuzzyISMC(2, gains.replace(ring_decay=0.0), exact.universes, fast=fast)
    rng = np.random.default_rng(0)
    z = np.zeros(2)
    dt = 1e-3
    for k in range(400):
        t = k * dt
        q = np.array([0.3 * np.sin(t), 0.1 * t * t])  # held-torque samples: q̈ smooth
        dq = np.array([0.3 * np.cos(t), 0.2 * t])
        exact.step(q, dq, z, z, z, dt)
        quantum = 2.0 * np.pi / 2**19  # 19-bit counts, q̇ with the noise of a filter on them
        counts = quantum * np.round(q / quantum)
        noisy.step(counts, dq + 0.01 * rng.standard_normal(2), z, z, z, dt)
        plain.step(counts, dq + 0.01 * rng.standard_normal(2), z, z, z, dt)
    assert np.all(np.isinf(exact.noise_cap))  # the loop the design was told of: untouched
    assert noisy.noise_cap == pytest.approx(0.5 * np.asarray(gains.c) * dt)  # K ≤ p = c/2
    assert np.all(np.isinf(plain.noise_cap))  # 0 decay: off
    noisy.reset()
    assert np.all(np.isinf(noisy.noise_cap))


@pytest.mark.parametrize("fast", [True, False])
def test_learning_scale_slows_m_hat_where_its_loop_outruns_the_layer(fast: bool) -> None:
    """D24: ω_i² T = (h_i / m̂_ii) Σ_j γ_m,ij a_j² is kept ≤ 2 K_i, row by row; h_i = 0 is off."""
    universes = Universes.symmetric(2, 1.0, 1.5)
    gains = AFISMCGains(gamma_m=4.0, learning_lag=[0.5, 0.0], m_floor=1.0)
    ctrl = AdaptiveFuzzyISMC(2, gains, universes, fast=fast)
    plain = AdaptiveFuzzyISMC(2, gains.replace(learning_lag=0.0), universes, fast=fast)
    z = np.zeros(2)
    ddq = np.array([3.0, 3.0])  # a ≈ 3 rad/s², m̂_ii at its floor 1 kg·m²
    ctrl.step(z, z, z, z, ddq, 1e-3)
    plain.step(z, z, z, z, ddq, 1e-3)
    a = ctrl.last_a
    g = ctrl.gains  # per joint
    gain = (g.rho0 + g.eta) / g.phi  # K_i = (ρ + η)/Φ: no widening (κ = 0)
    omega2_t = 0.5 / 1.0 * 4.0 * (a @ a)  # h_0 / m̂_00 Σ_j γ_m a_j²
    assert omega2_t > _kernels.LAG_DAMPING * gain[0]  # over the room: slowed to it
    assert ctrl.learning_scale == pytest.approx(
        [_kernels.LAG_DAMPING * gain[0] / omega2_t, 1.0], rel=1e-9
    )
    assert np.all(plain.learning_scale == 1.0)
    ctrl.reset()
    assert np.all(ctrl.learning_scale == 1.0)


@pytest.mark.parametrize("fast", [True, False])
def test_m_hat_takes_the_unknown_loop_s_rate_once_dq_is_seen_noisy(fast: bool) -> None:
    """D24: where D20 sees q̇ noisy, M̂'s row i is scaled by noisy_rate_i; exact q̇: untouched."""
    gains = paper_controller().gains.replace(
        phi_sampling=0.4, ring_decay=0.05, projection="rule", noisy_rate=[0.25, 1.0]
    )
    exact = AdaptiveFuzzyISMC(2, gains, paper_controller().universes, fast=fast)
    noisy = AdaptiveFuzzyISMC(2, gains, exact.universes, fast=fast)
    rng = np.random.default_rng(1)
    z = np.zeros(2)
    dt = 1e-3
    for k in range(100):
        t = k * dt
        q = np.array([0.3 * np.sin(t), 0.1 * t * t])
        dq = np.array([0.3 * np.cos(t), 0.2 * t])
        exact.step(q, dq, z, z, z, dt)
        noisy.step(q, dq + 0.01 * rng.standard_normal(2), z, z, z, dt)
    assert np.all(exact.learning_scale == 1.0)
    assert noisy.learning_scale == pytest.approx([0.25, 1.0])


@pytest.mark.parametrize("fast", [True, False])
def test_noise_cap_takes_a_semi_implicit_engine_s_exact_dq(fast: bool) -> None:
    """D25: q_k = q_k−1 + dt q̇_k (MuJoCo's implicitfast, franky-sim) is an exact q̇, not noise."""
    gains = paper_controller().gains.replace(phi_sampling=0.4, ring_decay=0.05, projection="rule")
    ctrl = AdaptiveFuzzyISMC(2, gains, paper_controller().universes, fast=fast)
    z = np.zeros(2)
    dt = 1e-3
    q, dq = np.zeros(2), np.zeros(2)
    for k in range(400):
        ddq = np.array([8.0 * np.sin(30.0 * k * dt), -5.0])  # |q̈| up to 8 rad/s²: ε_trap ≫ 1e-3
        dq = dq + dt * ddq
        q = q + dt * dq  # semi-implicit Euler: the new velocity moves q
        ctrl.step(q, dq, z, z, z, dt)
    assert np.all(np.isinf(ctrl.noise_cap))


def test_step_allocations_do_not_grow_with_the_rule_count() -> None:
    """Issue 14: after warm-up, 1 000 steps allocate the same, however many rules exist."""
    import tracemalloc

    def peak_and_net(sets: int) -> tuple[int, int, int]:
        n = 3
        ctrl = AdaptiveFuzzyISMC(n, universes=Universes.symmetric(n, 1.0, 1.0, sets=sets))
        rules = ctrl.structure.n_rules
        rng = np.random.default_rng(0)
        states = [rng.uniform(-1.2, 1.2, size=(5, n)) for _ in range(1100)]
        for k in range(100):  # warm-up: kernels loaded, cells visited
            ctrl.step(*states[k], 1e-3)
        tracemalloc.start()
        tracemalloc.reset_peak()
        before = tracemalloc.get_traced_memory()[0]
        for k in range(100, 1100):
            ctrl.step(*states[k], 1e-3)
        now, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        return rules, peak - before, now - before

    small = peak_and_net(3)  # 3^6 + 3^3 rules
    large = peak_and_net(9)  # 9^6 + 9^3 rules: 729 times as many
    assert large[0] > 500 * small[0]
    assert large[1] < 64 * 1024 and large[1] < 2 * small[1] + 4096  # peak: a few arrays
    assert abs(large[2]) < 4096 and abs(small[2]) < 4096  # nothing kept per step


def test_a_copied_controller_steps_like_the_original() -> None:
    import copy

    from genfuzz.paper import paper_controller

    ctrl = paper_controller()
    args = (np.array([0.3, -0.2]), np.array([0.1, 0.0]), np.zeros(2), np.zeros(2), np.zeros(2))
    ctrl.step(*args, 1e-3)
    twin = copy.deepcopy(ctrl)
    assert np.shares_memory(twin._hold, twin._work) and twin._ie_gate is twin._hold
    for _ in range(5):
        np.testing.assert_array_equal(ctrl.step(*args, 1e-3), twin.step(*args, 1e-3))
    twin.reset()
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.step(*args, 1e-3), twin.step(*args, 1e-3))
