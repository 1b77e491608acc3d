"""Property-based tests (hypothesis) of the fuzzy core and the controllers."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from genfuzz import AdaptiveFuzzyISMC, ComputedTorque, Universes, paper_controller
from genfuzz.fuzzy import FuzzySystem, RuleBase, TriangularPartition

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
width = st.floats(min_value=1e-3, max_value=1e3, allow_nan=False)


@st.composite
def partitions(draw):
    lower = draw(st.floats(min_value=-1e3, max_value=1e3, allow_nan=False))
    upper = lower + draw(width)
    return TriangularPartition(lower, upper, draw(st.integers(min_value=2, max_value=7)))


@settings(max_examples=300, deadline=None)
@given(partitions(), finite)
def test_memberships_are_a_partition_of_unity(part, x) -> None:
    mu = part.memberships(x)
    assert np.all(mu >= 0) and np.all(mu <= 1)
    assert abs(mu.sum() - 1.0) < 1e-12
    k, t = part.active(x)
    assert 0 <= k <= part.sets - 2 and 0.0 <= t <= 1.0
    assert abs(mu[k] - (1 - t)) < 1e-12 and abs(mu[k + 1] - t) < 1e-12


@settings(max_examples=150, deadline=None)
@given(st.lists(partitions(), min_size=1, max_size=4), st.data())
def test_active_rules_equal_the_full_grid(parts, data) -> None:
    rules = RuleBase(tuple(parts))
    x = np.array([data.draw(finite) for _ in parts])
    ids, xi = rules.active(x)
    full = rules.basis(x)
    dense = np.zeros(rules.n_rules)
    np.add.at(dense, ids, xi)
    np.testing.assert_allclose(dense, full, atol=1e-12)
    assert abs(xi.sum() - 1.0) < 1e-12


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(["rule", "ball"]),
    st.floats(min_value=1e-3, max_value=1e3),
    st.lists(
        st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-1e4, 1e4), st.floats(1e-4, 1.0)),
        min_size=1,
        max_size=40,
    ),
)
def test_projection_never_exceeds_the_bound(projection, bound, updates) -> None:
    system = FuzzySystem(RuleBase.uniform([-1, -1], [1, 1]), 2, bound, projection)
    for x0, x1, gain, dt in updates:
        act = system.activate(np.array([x0, x1]))
        system.adapt(act, np.array([gain, -gain]), dt)
        values = system.table.dense_values()
        if projection == "rule":
            assert np.max(np.abs(values)) <= bound * (1 + 1e-12)
        else:
            assert np.all(np.linalg.norm(values, axis=0) <= bound * (1 + 1e-9))


state = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)


def _vec(n):
    return st.lists(state, min_size=n, max_size=n).map(np.array)


@settings(max_examples=80, deadline=None)
@given(_vec(2), _vec(2), _vec(2), _vec(2), _vec(2), st.floats(1e-5, 0.1))
def test_controllers_return_finite_torques(q, dq, qd, dqd, ddqd, dt) -> None:
    from genfuzz import Robot
    from tests.conftest import TWOLINK

    robot = _ROBOT.get("r") or _ROBOT.setdefault("r", Robot.from_urdf(TWOLINK))
    controllers = [
        paper_controller(),
        AdaptiveFuzzyISMC(2, universes=Universes.symmetric(2, 1.0, 1.0)),
        AdaptiveFuzzyISMC.for_robot(robot, prior=True),
        ComputedTorque(robot),
    ]
    for ctrl in controllers:
        for _ in range(3):
            tau = ctrl.step(q, dq, qd, dqd, ddqd, dt)
            assert tau.shape == (2,) and np.all(np.isfinite(tau))


_ROBOT: dict = {}
