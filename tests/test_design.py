"""AdaptiveFuzzyISMC.for_robot: universes, bounds, gains and the model prior."""

from __future__ import annotations

import numpy as np
import pytest

from genfuzz import AdaptiveFuzzyISMC, Robot, Sinusoid
from genfuzz.controllers import design
from genfuzz.robots import load_robot
from genfuzz.scenarios import arm_reference
from tests.conftest import chain_urdf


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


def test_bounds_cover_the_nominal_model(twolink) -> None:
    ref = Sinusoid(amplitude=[1.0, 0.8], phase=[0.0, np.pi / 2])
    ctrl = AdaptiveFuzzyISMC.for_robot(twolink, ref, 2 * np.pi)
    u = ctrl.universes
    rng = np.random.default_rng(5)
    for _ in range(200):
        q = rng.uniform(u.q_lower, u.q_upper)
        dq = rng.uniform(u.dq_lower, u.dq_upper)
        assert np.max(np.abs(twolink.drift(q, dq))) < ctrl.gains.bound_f
        assert np.max(np.abs(twolink.mass_matrix(q))) < ctrl.gains.bound_m
    assert ctrl.gains.projection == "rule"
    assert ctrl.gains.gamma_f == pytest.approx(50 * ctrl.gains.bound_f / 40)


def test_overrides_are_applied_and_checked(twolink) -> None:
    ctrl = AdaptiveFuzzyISMC.for_robot(twolink, c=2.0, gamma_rho=1.0)
    np.testing.assert_allclose(ctrl.gains.c, 2.0)
    assert ctrl.gains.gamma_rho == 1.0
    from genfuzz import ConfigError

    with pytest.raises(ConfigError, match="unknown gain 'gama'"):
        AdaptiveFuzzyISMC.for_robot(twolink, gama=1.0)


def test_prior_equals_the_model_at_a_fresh_rules_centre() -> None:
    robot = load_robot("ur5")
    ctrl = AdaptiveFuzzyISMC.for_robot(robot, arm_reference(robot), 10.0, prior=True)
    assert ctrl.name == "afismc-prior"
    n = robot.n
    f_rules, m_rules = ctrl.f_hat.rule_base, ctrl.m_hat.rule_base
    # A rule centre: F̂ there is exactly the rule's consequent (ξ = 1 on it).
    ids = np.array([f_rules.n_rules // 2 + 7])
    x = f_rules.centres(ids)[0]
    np.testing.assert_allclose(ctrl.f_hat(x), robot.drift(x[:n], x[n:]), rtol=1e-12, atol=1e-9)
    q = m_rules.centres(np.array([m_rules.n_rules // 3]))[0]
    np.testing.assert_allclose(ctrl.m_hat(q), robot.mass_matrix(q).ravel(), atol=1e-12)
    # Only the rules that fired exist.
    assert ctrl.f_hat.table.n_stored == 2 ** (2 * n)
    assert ctrl.m_hat.table.n_stored == 2**n


def test_prior_is_lazy_and_reset_restores_it() -> None:
    robot = load_robot("panda")
    ctrl = AdaptiveFuzzyISMC.for_robot(robot, arm_reference(robot), 5.0, prior=True)
    assert ctrl.f_hat.table.n_stored == 0
    q, dq = robot.home, np.zeros(robot.n)
    tau = ctrl.step(q, dq, q, dq, np.zeros(robot.n), 1e-3)
    # At rest on the reference, τ ≈ G(q): F̂ ≈ −M⁻¹G, M̂ ≈ M interpolated.
    assert np.all(np.isfinite(tau))
    stored = ctrl.f_hat.table.n_stored
    assert stored == 2**14
    ctrl.reset()
    assert ctrl.f_hat.table.n_stored == 0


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
