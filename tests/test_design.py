"""AdaptiveFuzzyISMC.for_robot: universes, bounds, gains and the model prior."""

from __future__ import annotations

import numpy as np
import pytest

from genfuzz import AdaptiveFuzzyISMC, ConfigError, LoopModel, Robot, Sinusoid
from genfuzz.controllers import design
from genfuzz.controllers.gains import AFISMCGains
from genfuzz.robots import load_robot
from genfuzz.robots.planar import planar_urdf
from genfuzz.scenarios import arm_reference
from tests.conftest import LIFT_URDF, chain_urdf


def test_universes_cover_the_reference_with_margin() -> None:
    robot = load_robot("ur5")
    ref = arm_reference(robot)
    u = design.universes_for(robot, ref, 20.0)
    lo, hi = ref.bounds(20.0)
    assert np.all(u.q_lower < lo) and np.all(u.q_upper > hi)
    assert np.all(u.q_lower >= robot.lower) and np.all(u.q_upper <= robot.upper)
    dlo, dhi = ref.velocity_bounds(20.0)
    assert np.all(u.dq_upper > np.maximum(-dlo, dhi))
    assert np.all(u.dq_upper <= robot.velocity_limit)


def test_universes_are_clipped_to_limits(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(chain_urdf(["revolute", "revolute"])))  # limits ±3
    ref = Sinusoid(amplitude=[2.9, 0.1], offset=[0.0, 0.0])
    u = design.universes_for(robot, ref, 10.0)
    assert u.q_lower[0] == -3.0 and u.q_upper[0] == 3.0
    assert u.q_upper[1] < 1.0


def test_continuous_joint_universe_is_not_two_pi(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(chain_urdf(["continuous", "revolute"])))
    ref = Sinusoid(amplitude=[0.5, 0.5], offset=[1.0, 0.0])
    u = design.universes_for(robot, ref, 10.0)
    assert u.q_upper[0] - u.q_lower[0] < 2.0
    assert u.q_lower[0] == pytest.approx(0.2, abs=1e-4)
    assert u.q_upper[0] == pytest.approx(1.8, abs=1e-4)


@pytest.mark.parametrize("name", ["twolink", "ur10"])
def test_bounds_cover_the_model_with_a_payload_per_joint_and_entry(name: str) -> None:
    """D13: each f̂_i and m̂_ij has its own bound, covering the arm with and without a payload."""
    from genfuzz.controllers import design

    robot = load_robot(name)
    ref = Sinusoid(amplitude=[0.3] * robot.n, offset=robot.home, phase=np.arange(robot.n))
    ctrl = AdaptiveFuzzyISMC.for_robot(robot, ref, 2 * np.pi)
    g, u = ctrl.gains, ctrl.universes
    assert np.shape(g.bound_f) == (robot.n,) and np.shape(g.bound_m) == (robot.n, robot.n)
    rng = np.random.default_rng(5)
    for _ in range(200):
        q = rng.uniform(u.q_lower, u.q_upper)
        dq = rng.uniform(u.dq_lower, u.dq_upper)
        for model in design.design_models(robot):
            assert np.all(np.abs(model.drift(q, dq)) < g.bound_f)
            assert np.all(np.abs(model.mass_matrix(q)) < g.bound_m)
        # The diagonal floor sits below the true inertia: the true M̂ is admissible (D12).
        assert np.all(g.m_floor < np.diag(robot.mass_matrix(q)))
    assert g.projection == "rule"
    np.testing.assert_allclose(g.gamma_f, design.F_RATE * g.bound_f)
    off = ~np.eye(robot.n, dtype=bool)
    np.testing.assert_allclose(g.gamma_m[off], design.M_RATE * g.bound_m[off])
    # The diagonal: the drive-less bound's rate, and up to the room's (D23).
    room = 2.0 * design.unstated_drive(robot).armature
    rate = np.diag(g.gamma_m)
    assert np.all(rate >= design.M_RATE * (np.diag(g.bound_m) - room) * (1 - 1e-9))
    assert np.all(rate <= design.M_RATE * np.diag(g.bound_m) * (1 + 1e-9))
    # The wrist of a UR10 no longer shares the shoulder's bound (it diverged in 0.1).
    if name == "ur10":
        assert g.bound_m[5, 5] < g.bound_m[1, 1] / 50


def test_overrides_are_applied_and_checked(twolink) -> None:
    ctrl = AdaptiveFuzzyISMC.for_robot(twolink, c=2.0, gamma_rho=1.0)
    np.testing.assert_allclose(ctrl.gains.c, 2.0)
    assert ctrl.gains.gamma_rho == 1.0
    from genfuzz import ConfigError

    with pytest.raises(ConfigError, match="unknown gain 'gama'"):
        AdaptiveFuzzyISMC.for_robot(twolink, gama=1.0)


def test_prior_is_the_nominal_model_online() -> None:
    """afismc-prior starts from the nominal URDF model exactly, at any state (D11)."""
    robot = load_robot("ur5")
    ctrl = AdaptiveFuzzyISMC.for_robot(robot, arm_reference(robot), 10.0, prior=True)
    assert ctrl.name == "afismc-prior"
    rng = np.random.default_rng(0)
    q, dq = robot.home + rng.normal(scale=0.2, size=robot.n), rng.normal(size=robot.n)
    np.testing.assert_allclose(ctrl.nominal.drift(q, dq), robot.drift(q, dq), atol=1e-12)
    np.testing.assert_allclose(ctrl.nominal.mass_matrix(q), robot.mass_matrix(q), atol=1e-12)
    # With the tracking error zero, s = 0 and τ is the nominal inverse dynamics.
    z = np.zeros(robot.n)
    ddq = rng.normal(size=robot.n)
    ctrl = AdaptiveFuzzyISMC.for_robot(robot, arm_reference(robot), 10.0, prior=True, eta=0.0)
    ctrl.rho[:] = 0.0
    tau = ctrl.step(q, dq, q, dq, ddq, 1e-3)
    np.testing.assert_allclose(tau, robot.inverse_dynamics(q, dq, ddq), rtol=1e-9, atol=1e-9)
    assert ctrl.nominal.robot is not robot  # a private copy: the plant's changes never reach it
    del z


def _planar_robot(n: int, tmp_path):
    from genfuzz import Robot
    from genfuzz.robots.planar import planar

    return Robot.from_urdf(planar(n, path=tmp_path / f"arm{n}.urdf"))


def test_structure_is_chosen_from_the_joint_count(tmp_path) -> None:
    """Full (the paper's) up to 6 joints at the default budgets; local past it, polynomial."""

    sizes = {}
    for n in (2, 6, 7, 8, 12, 20):
        robot = _planar_robot(n, tmp_path)
        ctrl = AdaptiveFuzzyISMC.for_robot(robot)
        sizes[n] = ctrl.structure
        assert ctrl.structure.nbytes == ctrl.f_hat.nbytes + ctrl.m_hat.nbytes
    assert [sizes[n].name for n in (2, 6)] == ["full"] * 2
    assert [sizes[n].name for n in (7, 8, 12, 20)] == ["local"] * 4
    assert sizes[20].n_rules < 20 * sizes[12].n_rules  # no longer exponential in n
    assert sizes[20].nbytes < 2**30


def test_structure_over_the_budget_is_refused_before_allocating(tmp_path) -> None:
    from genfuzz.exceptions import MemoryBudgetError

    robot = _planar_robot(9, tmp_path)
    with pytest.raises(MemoryBudgetError) as info:
        AdaptiveFuzzyISMC.for_robot(robot, structure="full")
    assert str(info.value) == (
        f"{robot.name}: afismc: the full structure for n = 9 joints has 3.87e+08 rules "
        "(26.0 GiB of consequents), over the memory budget of 1.0 GiB; use structure "
        "'local' or 'auto' (--structure), raise the budget (--memory-budget), or control "
        "fewer joints (--joints)"
    )


def test_prior_does_not_chatter_on_the_paper_arm(twolink) -> None:
    """The ρ dead zone of for_robot: no runaway ρ, no chattering torque (docs/design.md)."""
    from genfuzz import compute_metrics, paper_scenario, simulate_scenario

    sc = paper_scenario().with_(duration=20.0)
    ctrl = AdaptiveFuzzyISMC.for_robot(twolink, sc.reference, sc.duration, prior=True)
    assert ctrl.gains.rho_deadzone == pytest.approx(np.asarray(ctrl.gains.phi)[0])
    res = simulate_scenario(twolink, ctrl, sc)
    m = compute_metrics(res, sc.tail_s)
    assert max(m.chattering) < 200.0  # N·m/s; 8·10⁴ without the dead zone
    assert max(m.rms_error_tail) < 0.01


def test_prior_does_not_chatter_under_friction(twolink) -> None:
    """The sampled boundary layer of for_robot (docs/deviations.md D10)."""
    from genfuzz import compute_metrics, simulate_scenario
    from genfuzz.scenarios import default_scenario, scenario_variant

    sc = scenario_variant(twolink, default_scenario(twolink), "friction").with_(duration=20.0)
    ctrl = AdaptiveFuzzyISMC.for_robot(twolink, sc.reference, sc.duration, prior=True)
    assert ctrl.gains.phi_sampling == pytest.approx(0.4)
    m = compute_metrics(simulate_scenario(twolink, ctrl, sc), sc.tail_s)
    assert max(m.chattering) < 200.0  # N·m/s; 1.2·10⁵ with a fixed Φ
    assert max(m.rms_error_tail) < 0.01


def test_surface_places_the_sliding_loop() -> None:
    from genfuzz.scenarios import REALISTIC_SENSING
    from genfuzz.sensing import Sensing

    dt, kappa = 1e-3, np.array([0.4, 0.01])
    exact = Sensing().velocity_bandwidth(dt)
    assert exact == np.inf
    assert Sensing(dq_noise_std=1e-3).velocity_bandwidth(dt) == pytest.approx(np.pi / dt)
    bare = design.surface(kappa, exact, dt, prior=False)  # learning M̂ from its floor: p = 4
    assert np.all(bare.c == 8.0) and np.all(bare.k == 32.0) and np.all(bare.kappa == kappa)
    on_surface = np.roots([1.0, bare.c[0], bare.k[0]])  # ë + c ė + k e = 0
    assert sorted(on_surface, key=lambda z: z.imag) == pytest.approx([-4 - 4j, -4 + 4j])
    prior = design.surface(kappa, exact, dt, prior=True)  # p = 8 /s
    assert np.all(prior.c == 16.0) and np.all(prior.k == 128.0) and np.all(prior.kappa == kappa)
    for flag in (False, True):  # a noisy q̇: p = 8 and the layer's gain at most p
        noisy = design.surface(kappa, REALISTIC_SENSING.velocity_bandwidth(dt), dt, prior=flag)
        assert np.all(noisy.c == 16.0) and np.all(noisy.k == 128.0)
        assert noisy.kappa == pytest.approx([0.008, 0.008])
    five_hz = Sensing(velocity="difference", cutoff_hz=5.0).velocity_bandwidth(dt)
    slow = design.surface(kappa, five_hz, dt, prior=True)
    p = 2.0 * np.pi * 5.0 / 10.0  # a decade under a 5 Hz estimate
    assert slow.c == pytest.approx([2.0 * p] * 2) and slow.k == pytest.approx([2.0 * p * p] * 2)
    # Inside the layer (gain K = p): e''' + (c + K) e'' + (cK + k) e' + kK e = 0.
    c, k, K = slow.c[0], slow.k[0], slow.kappa[0] / dt
    assert K == pytest.approx(p)
    poles = sorted(np.roots([1.0, c + K, c * K + k, k * K]), key=lambda z: z.imag)
    assert poles == pytest.approx([-p * (1 + 1j), -p + 0j, -p * (1 - 1j)])


def test_surface_raises_a_light_joint_s_layer_with_a_noisy_velocity() -> None:
    """D22: q̇'s noise reaches τ through √M_ii K_i; a light joint may have K up to 4p."""
    from genfuzz.scenarios import REALISTIC_SENSING

    dt, kappa, inertia = 1e-3, np.full(3, 0.4), np.array([1.0, 0.25, 1e-4])
    noisy = design.surface(kappa, REALISTIC_SENSING.velocity_bandwidth(dt), dt, True, inertia)
    assert noisy.kappa == pytest.approx([0.008, 0.016, 0.032])  # p dt × (1, 2, capped at 4)
    exact = design.surface(kappa, np.inf, dt, True, inertia)
    assert np.all(exact.kappa == kappa)  # the exact loop is untouched


def test_for_robot_takes_the_loop_it_will_see() -> None:
    from genfuzz.scenarios import REALISTIC_SENSING
    from genfuzz.sensing import loop_model

    robot = load_robot("ur5")
    ref = arm_reference(robot)
    realistic = loop_model(REALISTIC_SENSING)
    exact = AdaptiveFuzzyISMC.for_robot(robot, ref, 10.0, prior=True)
    noisy = AdaptiveFuzzyISMC.for_robot(robot, ref, 10.0, prior=True, loop=realistic)
    assert np.all(exact.gains.c == 16.0) and np.all(exact.gains.phi_sampling == 0.4)
    assert np.all(noisy.gains.c == 16.0) and np.all(noisy.gains.k == 128.0)
    kappa = np.asarray(noisy.gains.phi_sampling)
    assert kappa[1] == pytest.approx(0.008)  # the heaviest joint (shoulder lift): p dt
    assert np.all(kappa >= 0.008 - 1e-15) and np.all(kappa <= 0.032 + 1e-15)  # light: ≤ 4p (D22)
    bare = AdaptiveFuzzyISMC.for_robot(robot, ref, 10.0, loop=realistic)
    assert np.all(bare.gains.phi_sampling <= 0.032 + 1e-15)  # the lower of D15 and D16, D22


def test_sampled_rate_bounds_one_step_of_the_m_law(write_urdf) -> None:
    dt = 1e-3
    rate = np.array([[2.0, 1.0], [1.0, 0.001]])
    a_bound, m_inv = np.array([100.0, 10.0]), np.array([5000.0, 10.0])
    gain = dt * dt * m_inv * (rate * a_bound[None, :] ** 2).sum(axis=1)  # row 0: 100.5, row 1: 0.1
    factor = design.sampled_rate(rate, a_bound, m_inv, dt, dt)
    cap = design.SAMPLED_RATE_GAIN
    assert cap < gain[0]
    assert factor == pytest.approx([cap / gain[0], 1.0])
    scaled = rate * factor[:, None]
    assert dt * dt * m_inv[0] * (scaled[0] * a_bound**2).sum() == pytest.approx(cap)
    # A loop lagging T = 5 dt allows (1/5)² of it: row 1 (g = 0.1) is scaled too.
    slow = design.sampled_rate(rate, a_bound, m_inv, dt, 5 * dt)
    assert slow == pytest.approx([cap / 25 / gain[0], min(1.0, cap / 25 / gain[1])])
    # On the catalogue's arms nothing changes; on a 16-link chain the rows are scaled to the cap.
    chain = Robot.from_urdf(write_urdf(planar_urdf(16)))
    for robot, changed in ((load_robot("ur5"), False), (chain, True)):
        ref = arm_reference(robot)
        u = design.universes_for(robot, ref, 10.0)
        b = design.model_bounds(robot, u)
        g = design.gains_for(robot, u, prior=True, loop=LoopModel(dt=dt, lag=dt))
        rate_m = np.asarray(g.gamma_m)
        a = np.maximum(2.0 * b.f_max, design.F_FLOOR)
        steps = dt * dt * b.m_inv_max * (rate_m * a[None, :] ** 2).sum(axis=1)
        assert np.all(steps <= cap * (1 + 1e-9))
        diag = np.diag(b.m_max)
        floor = design.M_FLOOR * np.sqrt(np.outer(diag, diag))
        unscaled = design.M_RATE * np.maximum(2.0 * b.m_res, floor)
        off = ~np.eye(robot.n, dtype=bool)  # the diagonal adds the room's rate (D23)
        assert np.allclose(rate_m[off], unscaled[off]) != changed


def test_loop_model_adds_what_the_loop_delays() -> None:
    from genfuzz.scenarios import REALISTIC_ACTUATION, REALISTIC_SENSING
    from genfuzz.sensing import loop_model

    dt = 1e-3
    assert loop_model(None, None, dt) == LoopModel.ideal(dt)
    assert LoopModel.ideal(dt).lag == dt and LoopModel.ideal(dt).exact
    loop = loop_model(REALISTIC_SENSING, REALISTIC_ACTUATION, dt)
    # the sample, one measurement and one command delay, the 0.5 ms drive, 1/(2π 50 Hz)
    assert loop.lag == pytest.approx(3 * dt + 0.5e-3 + 1.0 / (2 * np.pi * 50.0))
    assert loop.velocity_bandwidth == pytest.approx(2 * np.pi * 50.0) and not loop.exact
    with pytest.raises(ConfigError, match=r"^lag must be at least the period dt = 0.001 s, got"):
        LoopModel(dt=dt, lag=0.5 * dt)
    with pytest.raises(ConfigError, match=r"^velocity_bandwidth must be > 0 \(inf: exact\)"):
        LoopModel(velocity_bandwidth=0.0)


def test_unmodelled_loop_names_the_chain(write_urdf) -> None:
    assert design.unmodelled_loop(load_robot("panda")) is None
    chain = Robot.from_urdf(write_urdf(planar_urdf(12)))
    note = design.unmodelled_loop(chain)
    assert note is not None and note.startswith(
        "afismc left out: without a model its sampled loop is unstable on this arm at dt = 0.001 s"
    )
    assert note.endswith("> 1); afismc-prior and ctc use the URDF's model")
    from genfuzz.controllers.registry import default_controllers

    assert default_controllers(chain) == ("afismc-prior", "ctc")
    assert default_controllers(load_robot("ur5")) == ("afismc", "afismc-prior", "ctc")
    # Two aligned wrist rolls make a light mode no diagonal (M⁻¹)_ii M_ii shows alone (0.65).
    tiago = load_robot("tiago", joints=["arm_*"])
    note = design.unmodelled_loop(tiago)
    assert note is not None and "the mode of joints 'arm_5_joint' and 'arm_7_joint'" in note
    assert default_controllers(tiago) == ("afismc-prior", "ctc")
    assert design.unmodelled_loop(load_robot("xarm7")) is None  # 0.93: it tracks


def test_bounds_see_the_gravity_a_lift_carries(write_urdf) -> None:
    """D19: above a vertical lift F_i holds no gravity; the bounds use |h_i| / M_ii too."""
    robot = Robot.from_urdf(write_urdf(LIFT_URDF, "lift.urdf"))
    z = np.zeros(robot.n)
    drift = robot.drift(robot.home, z)
    assert drift[0] == pytest.approx(-9.81) and np.abs(drift[1:]).max() < 1e-9
    local = np.abs(robot.gravity(robot.home)) / np.diag(robot.mass_matrix(robot.home))
    assert local[1:].min() > 20.0  # what the shoulder and elbow carry [rad/s²]
    ref = arm_reference(robot)
    for prior in (False, True):
        g = AdaptiveFuzzyISMC.for_robot(robot, ref, 2 * np.pi, prior=prior).gains
        assert np.all(g.rho_max[1:] > 1.5 * local[1:])
        if not prior:
            assert np.all(g.bound_f[1:] > 1.5 * local[1:])
            # per unit of the drive-less bound; the box may hold a drive's friction (D23)
            assert np.all(g.gamma_f[1:] > design.F_RATE * 1.5 * local[1:])
            assert np.all(g.gamma_f <= design.F_RATE * g.bound_f * (1 + 1e-9))
    # With the prior F̂ holds the payload's residual: its torque over the loaded inertia.
    nominal, loaded = design.design_models(robot)
    q = robot.home
    residual = np.abs(loaded.gravity(q) - nominal.gravity(q)) / np.diag(loaded.mass_matrix(q))
    g = AdaptiveFuzzyISMC.for_robot(robot, ref, 2 * np.pi, prior=True).gains
    assert np.all(g.bound_f[1:] > 1.5 * residual[1:])


@pytest.mark.parametrize("name", ["ur5", "panda", "xarm7"])
def test_a_loop_it_was_not_told_of_does_not_shake_the_arm(name: str) -> None:
    """Issue 20, D20: designed for the ideal loop, run in the real loop: ≤ 1.5× ctc's chatter.

    Without the noise cap the ratio was 3.9 (UR5), 3.1 (Panda), 6.6 (xArm7) over
    3 s. The loop only: with the typical drive too (which no design here is told of,
    ideal or realistic alike) Panda and xArm7 read 1.66 and 2.95 (docs/design.md).
    """
    from dataclasses import replace

    from genfuzz.controllers.registry import CONTROLLERS
    from genfuzz.metrics import compute_metrics
    from genfuzz.scenarios import default_scenario, scenario_variant
    from genfuzz.sim import simulate_scenario

    robot = load_robot(name)
    told = default_scenario(robot, 3.0)  # exact q and q̇: what the controller is designed for
    real = scenario_variant(robot, told, "realistic")
    real = real.with_(uncertainty=replace(real.uncertainty, drive=None))  # the loop alone
    chatter = {}
    for controller in ("afismc-prior", "ctc"):
        result = simulate_scenario(robot, CONTROLLERS[controller](robot, told), real)
        assert not result.diverged
        chatter[controller] = sum(compute_metrics(result, tail_s=1.0).chattering)
    assert chatter["afismc-prior"] <= 1.5 * chatter["ctc"]


def test_m_hat_learns_no_faster_than_the_layer_damps_over_the_lag() -> None:
    """D24: with the prior, in a loop that lags, M̂'s rows are slowed to the layer's damping.

    Designed for the exact loop, the same once q̇ is seen noisy, at the
    unknown loop's lag (4.6× ctc's chattering over 20 s without it).

    The double pendulum in ``realistic`` (its two joints share one light mode,
    (M⁻¹)_ii M_ii up to 9.5): without it M̂'s law and the arm rang at a few Hz
    from 1.6 s (0.2 rad, 12 N·m/s against ctc's 0.4), 2.83× ctc's chattering
    over 20 s; with it 1.21×.
    """
    from genfuzz.controllers.registry import CONTROLLERS
    from genfuzz.metrics import compute_metrics
    from genfuzz.scenarios import default_scenario, scenario_variant
    from genfuzz.sim import simulate_scenario

    robot = load_robot("double_pendulum")
    ideal = default_scenario(robot, 4.0)
    real = scenario_variant(robot, ideal, "realistic")
    lag = real.loop_model().lag
    gains = AdaptiveFuzzyISMC.for_robot(robot, prior=True, loop=real.loop_model()).gains
    coupling = design.model_bounds(robot, design.universes_for(robot, None, 0.0)).coupling
    np.testing.assert_allclose(gains.learning_lag, coupling * lag)
    assert design.UNKNOWN_LAG == pytest.approx(lag, rel=1e-3)  # a real arm's loop: realistic's
    assert np.all(gains.noisy_rate == 1.0) and np.all(gains.noisy_lag == 0.0)  # told: no guess
    for prior, loop in ((False, real.loop_model()), (True, ideal.loop_model())):
        other = AdaptiveFuzzyISMC.for_robot(robot, prior=prior, loop=loop).gains
        assert np.all(other.learning_lag == 0.0)  # without the prior, or in the exact loop: off
    untold = AdaptiveFuzzyISMC.for_robot(robot, prior=True, loop=ideal.loop_model()).gains
    np.testing.assert_allclose(untold.noisy_lag, coupling * design.UNKNOWN_LAG)
    chatter, tail = {}, {}
    for name, designed in (("told", real), ("not told", ideal), ("ctc", real)):
        controller = "ctc" if name == "ctc" else "afismc-prior"
        result = simulate_scenario(robot, CONTROLLERS[controller](robot, designed), real)
        m = compute_metrics(result, tail_s=1.0)
        chatter[name], tail[name] = sum(m.chattering), max(m.rms_error_tail)
    assert chatter["told"] <= 1.5 * chatter["ctc"] and tail["told"] < 0.005
    assert chatter["not told"] <= 1.5 * chatter["ctc"] and tail["not told"] < 0.005


def test_a_loop_it_was_not_told_of_does_not_throw_a_light_arm() -> None:
    """D24: SO-ARM101 designed for the exact loop diverged in 0.19 s of ``realistic`` (M̂'s rate)."""
    from dataclasses import replace

    from genfuzz.controllers.registry import CONTROLLERS
    from genfuzz.scenarios import default_scenario, scenario_variant
    from genfuzz.sim import simulate_scenario

    robot = load_robot("so101")
    told = default_scenario(robot, 1.0)
    real = scenario_variant(robot, told, "realistic")
    real = real.with_(uncertainty=replace(real.uncertainty, drive=None))  # the loop alone
    ctrl = CONTROLLERS["afismc-prior"](robot, told)
    result = simulate_scenario(robot, ctrl, real)
    assert not result.diverged
    assert np.max(np.abs(result.e[-100:])) < 0.5  # the start's transient, held
    assert np.min(ctrl.learning_scale) < 1.0  # the unknown loop's rate took over


def test_lagged_loop_leaves_afismc_out_where_3ptl_is_over_the_figure() -> None:
    """D21: the velocity loop's gain against the loop's lag along the lightest mode."""
    from genfuzz.controllers.registry import default_controllers_and_notes
    from genfuzz.loop import LoopModel
    from genfuzz.scenarios import default_scenario, scenario_variant

    xarm = load_robot("xarm7")
    told = default_scenario(xarm, 20.0)
    real = scenario_variant(xarm, told, "realistic")
    note = design.lagged_loop(xarm, real.reference, 20.0, real.loop_model())
    assert note is not None and "3pTλ = 19 > 2.4" in note and "'joint3' and 'joint1'" in note
    assert design.lagged_loop(xarm, told.reference, 20.0, LoopModel.ideal()) is None  # T = dt
    assert default_controllers_and_notes(xarm, [real]) == (("afismc-prior", "ctc"), (note,))
    assert default_controllers_and_notes(xarm, [told])[0] == ("afismc", "afismc-prior", "ctc")
    panda = load_robot("panda")  # 3pTλ = 1.8: tracks in realistic (0.0077 rad)
    sc = scenario_variant(panda, default_scenario(panda, 20.0), "realistic")
    assert design.lagged_loop(panda, sc.reference, 20.0, sc.loop_model()) is None


@pytest.mark.parametrize("prior", [False, True])
def test_the_box_holds_m_and_a_drive_nobody_states(prior: bool) -> None:
    """D23: M̂'s box holds M + the typical armature, F̂'s bound the driven arm's F.

    UR5: the typical armature of a 28 N·m wrist (0.111 kg·m²) is 6.5 times
    wrist_3's link inertia; afismc-prior in ``realistic`` with it went 0.0037 →
    0.154 rad before the room (0.0059 with it).
    """
    from genfuzz.drive import typical_drive

    robot = load_robot("ur5")
    ref = arm_reference(robot)
    g = AdaptiveFuzzyISMC.for_robot(robot, ref, 2 * np.pi, prior=prior).gains
    u = design.universes_for(robot, ref, 2 * np.pi)
    drive = typical_drive(robot)
    room = design.unstated_drive(robot)
    np.testing.assert_allclose(room.armature, design.DRIVE_ROOM * drive.armature)
    _, loaded = design.design_models(robot)
    driven = loaded.with_drive(drive)
    rng = np.random.default_rng(3)
    for _ in range(100):
        q = rng.uniform(u.q_lower, u.q_upper)
        dq = rng.uniform(u.dq_lower, u.dq_upper)
        m = driven.mass_matrix(q)  # M + the payload's + diag(I_a)
        f = driven.forward_dynamics(q, dq, -drive.torque(dq))  # with the drive's friction
        if prior:  # what the fuzzy systems hold: the residual over the nominal model
            m, f = m - robot.mass_matrix(q), f - robot.drift(q, dq)
            assert np.all(np.diag(m) > g.m_floor)  # the residual's lower end: below
            # Only the room its rate learns (the test below): all of it on wrist_3.
            assert np.all(np.abs(m - np.diag(drive.armature)) < g.bound_m)
            assert m[5, 5] < g.bound_m[5, 5]
        else:  # the floor stays under the drive-less M: the plant may have no drive
            assert np.all(g.m_floor < np.diag(robot.mass_matrix(q)))
            assert np.all(np.abs(m) < g.bound_m)
        assert np.all(np.abs(f) < g.bound_f)
    assert g.bound_m[5, 5] > 2.0 * drive.armature[5] > 10.0 * robot.mass_matrix(robot.home)[5, 5]
    # A drive the robot states is in the nominal model: no room beyond it (the
    # same box without the prior, M + I_a either way; the prior's residual has none).
    stated = robot.with_drive(drive)
    assert design.unstated_drive(stated).zero
    told = AdaptiveFuzzyISMC.for_robot(stated, ref, 2 * np.pi, prior=prior).gains
    if prior:
        assert told.bound_m[5, 5] < 0.1 * g.bound_m[5, 5]
    else:
        assert told.bound_m[5, 5] == pytest.approx(g.bound_m[5, 5])


def test_a_negative_floor_needs_the_nominal_model() -> None:
    """D23: m_floor < 0 is the lower end of afismc-prior's residual, meaningless without it."""
    gains = AFISMCGains(m_floor=-0.1)
    with pytest.raises(ConfigError) as info:
        AdaptiveFuzzyISMC(2, gains)
    assert str(info.value) == (
        "m_floor must be >= 0 without a nominal model (D12), got [-0.1, -0.1]"
    )


def test_the_prior_leaves_only_the_room_its_rate_learns() -> None:
    """D23: where one step of M̂'s law is at its room's cap already, the prior's box has none.

    xArm7's joint 7 (M₇₇ ≈ 2.6·10⁻⁴ kg·m², typical armature 0.094): with the
    whole room and no rate to learn it, its residual drifted up into it and the
    ideal loop's tail went 0.0018 → 0.0028 rad. afismc keeps the whole room: its
    layer is bounded by what M̂ holds (D15).
    """
    from genfuzz.drive import Drive, typical_drive

    xarm = load_robot("xarm7")
    ref = arm_reference(xarm)
    bare = xarm.with_drive(Drive(armature=1e-12))  # a drive stated: no room
    armature = typical_drive(xarm).armature[6]
    prior = AdaptiveFuzzyISMC.for_robot(xarm, ref, 2 * np.pi, prior=True).gains
    told = AdaptiveFuzzyISMC.for_robot(bare, ref, 2 * np.pi, prior=True).gains
    assert prior.bound_m[6, 6] == pytest.approx(told.bound_m[6, 6], rel=1e-6)
    np.testing.assert_allclose(prior.gamma_m, told.gamma_m, rtol=1e-6)
    plain = AdaptiveFuzzyISMC.for_robot(xarm, ref, 2 * np.pi).gains
    assert plain.bound_m[6, 6] > 2.0 * armature
    # UR5's wrist_3 learns its room at the full rate, with the prior too.
    ur5 = load_robot("ur5")
    g = AdaptiveFuzzyISMC.for_robot(ur5, arm_reference(ur5), 2 * np.pi, prior=True).gains
    assert g.gamma_m[5, 5] == pytest.approx(design.M_RATE * g.bound_m[5, 5], rel=0.05)
