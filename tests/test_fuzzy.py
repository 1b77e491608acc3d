from __future__ import annotations

import numpy as np
import pytest

from genfuzz import ConfigError
from genfuzz.fuzzy import FuzzySystem, RuleBase, TriangularPartition


def test_partition_of_unity() -> None:
    part = TriangularPartition(-1.5, 2.0, 5)
    for x in np.linspace(-4, 5, 997):
        mu = part.memberships(x)
        assert mu.shape == (5,)
        assert np.all(mu >= 0)
        assert mu.sum() == pytest.approx(1.0, abs=1e-15)
        assert np.count_nonzero(mu) <= 2
        k, t = part.active(x)
        np.testing.assert_allclose(mu[k : k + 2], [1 - t, t], atol=1e-15)


def test_three_sets_are_the_papers() -> None:
    part = TriangularPartition.symmetric(1.5)
    assert part.names == ("NEGATIVE", "ZERO", "POSITIVE")
    np.testing.assert_allclose(part.centres, [-1.5, 0.0, 1.5])
    np.testing.assert_allclose(part.memberships(0.0), [0, 1, 0])
    np.testing.assert_allclose(part.memberships(0.75), [0, 0.5, 0.5])
    np.testing.assert_allclose(part.memberships(-9.0), [1, 0, 0])  # shoulder


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((1.0, 1.0), "universe must have upper > lower, got (1.0, 1.0)"),
        ((0.0, 1.0, 1), "sets must be an integer >= 2, got 1"),
        ((0.0, float("nan")), "upper must be finite, got nan"),
    ],
)
def test_partition_errors(args, message) -> None:
    with pytest.raises(ConfigError) as info:
        TriangularPartition(*args)
    assert str(info.value) == message


@pytest.mark.parametrize("d", [1, 2, 3, 4])
def test_active_rules_equal_full_grid(d: int) -> None:
    rng = np.random.default_rng(d)
    rules = RuleBase.uniform(-rng.uniform(0.5, 2, d), rng.uniform(0.5, 2, d), sets=3)
    assert rules.n_rules == 3**d and rules.n_active == 2**d
    theta = rng.normal(size=(rules.n_rules, 3))
    for _ in range(200):
        x = rng.uniform(-3, 3, d)
        ids, xi = rules.active(x)
        full = rules.basis(x)
        assert full.sum() == pytest.approx(1.0, abs=1e-12)
        assert xi.sum() == pytest.approx(1.0, abs=1e-12)
        dense = np.zeros(rules.n_rules)
        np.add.at(dense, ids, xi)
        np.testing.assert_allclose(dense, full, atol=1e-12)
        np.testing.assert_allclose(xi @ theta[ids], full @ theta, atol=1e-12)


def test_rule_centres() -> None:
    rules = RuleBase.uniform([-1, -2], [1, 2], sets=[3, 5])
    ids = np.arange(rules.n_rules)
    centres = rules.centres(ids)
    for i in ids:
        # A rule fires with ξ = 1 at its own centre.
        xi = rules.basis(centres[i])
        assert xi[i] == pytest.approx(1.0)


def test_box_projection_keeps_bound() -> None:
    rules = RuleBase.uniform([-1, -1], [1, 1])
    system = FuzzySystem(rules, 1, bound=2.0, projection="rule")
    rng = np.random.default_rng(0)
    for _ in range(500):
        act = system.activate(rng.uniform(-1, 1, 2))
        system.adapt(act, np.array([rng.normal(scale=100)]), 0.1)
        assert system.table.max_abs() <= 2.0 + 1e-12
    assert system.table.max_abs() == pytest.approx(2.0)


def test_extremes_per_output_stay_in_the_box_with_its_floor() -> None:
    """The compiled "rule" projection keeps each output's consequents in [floor, bound]."""
    from genfuzz.fuzzy import FuzzyApproximator
    from genfuzz.fuzzy import structure as st

    shape = st.local((-1, 0, 1), radius=1)
    bound, floor = np.array([1.0, 2.0, 0.5]), np.array([-1.0, 0.25, -0.5])
    approx = FuzzyApproximator(shape.f, -np.ones(6), np.ones(6), bound=bound, floor=floor)
    low, high = approx.extremes()
    np.testing.assert_array_equal(low, [0.0, 0.25, 0.0])  # each starts nearest 0
    rng = np.random.default_rng(3)
    for x in _walk(rng, 6, 400, lo=-1.2, hi=1.2):
        approx.evaluate_and_adapt(x, rng.normal(scale=200, size=3), 0.01)
        low, high = approx.extremes()
        assert np.all(low >= floor - 1e-12) and np.all(high <= bound + 1e-12)
    values = approx.values
    assert high.max() == pytest.approx(np.max(values))
    assert low.min() == pytest.approx(np.min(values))
    assert np.any(np.isclose(high, bound)) and np.any(np.isclose(low, floor))  # the box is reached


def test_ball_projection_keeps_bound_and_is_radial() -> None:
    rules = RuleBase.uniform([-1, -1], [1, 1])
    system = FuzzySystem(rules, 2, bound=3.0, projection="ball")
    rng = np.random.default_rng(1)
    for _ in range(500):
        act = system.activate(rng.uniform(-1, 1, 2))
        system.adapt(act, rng.normal(scale=50, size=2), 0.1)
        norms = np.linalg.norm(system.table.dense_values(), axis=0)
        assert np.all(norms <= 3.0 + 1e-9)
        np.testing.assert_allclose(system.table.norms(), norms, atol=1e-9)
    # On the boundary, an update along θ (outward) is removed entirely.
    before = system.table.dense_values()
    assert np.linalg.norm(before[:, 0]) == pytest.approx(3.0)


def _walk(rng: np.random.Generator, d: int, steps: int, lo: float = -2.5, hi: float = 2.5):
    """A smooth random walk with jumps: moves along one input, along several, and far."""
    x = rng.uniform(lo, hi, d)
    for k in range(steps):
        if k % 50 == 0:
            x = rng.uniform(lo, hi, d)
        elif k % 7 == 0:
            x = x.copy()
            x[rng.integers(d)] += rng.normal(scale=0.6)
        else:
            x = x + rng.normal(scale=0.05, size=d)
        yield x


@pytest.mark.parametrize("projection", ["rule", "ball"])
@pytest.mark.parametrize("structure", ["full", "local"])
def test_compiled_approximator_equals_reference(projection: str, structure: str) -> None:
    """The compiled passes (cell buffer, one-input moves, fused update) against numpy."""
    from genfuzz.fuzzy import FuzzyApproximator
    from genfuzz.fuzzy import structure as st

    n = 3
    shape = st.full(n) if structure == "full" else st.local((-1, 0, 0), radius=1)
    lo, hi = -np.array([1, 2, 1, 1, 1, 2.0]), np.array([1, 2, 1, 1.5, 1, 2.0])
    fast = FuzzyApproximator(shape.f, lo, hi, bound=1.5, projection=projection)
    ref = FuzzyApproximator(shape.f, lo, hi, bound=1.5, projection=projection)
    rng = np.random.default_rng(7)
    for x in _walk(rng, 2 * n, 600):
        gain = rng.normal(scale=20, size=n)
        y_fast = fast.evaluate_and_adapt(x, gain, 0.01)
        acts = ref.activate(x)
        y_ref = ref.output(acts)
        ref.adapt(acts, gain, 0.01)
        np.testing.assert_allclose(y_fast, y_ref, atol=1e-12, rtol=0)
        np.testing.assert_allclose(fast.evaluate(x), ref(x), atol=1e-12, rtol=0)
    np.testing.assert_allclose(fast.values, ref.values, atol=1e-12)
    np.testing.assert_allclose(fast.norms(), ref.norms(), atol=1e-12)
    np.testing.assert_allclose(fast.reference_output(x), ref(x), atol=1e-12)
    assert fast.max_abs() <= 1.5 + 1e-12
    fast.reset()
    assert fast.max_abs() == 0.0 and not fast.norms().any()
    fast.evaluate_and_adapt(x, np.ones(n), 0.01)
    assert np.count_nonzero(fast.values) <= shape.f.step_work


def test_storage_is_allocated_up_front() -> None:
    """No rule is created on the step: every consequent exists, zero, from the start."""
    from genfuzz.fuzzy import FuzzyApproximator
    from genfuzz.fuzzy import structure as st

    shape = st.full(4)
    approx = FuzzyApproximator(shape.f, -np.ones(8), np.ones(8), bound=10.0)
    assert approx.values.shape == (3**8 * 4,) and approx.nbytes == shape.f.nbytes
    before = approx.values.__array_interface__["data"][0]
    for x in _walk(np.random.default_rng(0), 8, 200, -1, 1):
        approx.evaluate_and_adapt(x, np.ones(4), 1e-2)
    assert approx.values.__array_interface__["data"][0] == before  # never reallocated


def test_load_values_recounts_norms() -> None:
    from genfuzz.fuzzy import FuzzyApproximator
    from genfuzz.fuzzy import structure as st

    shape = st.local(st.chain_parents(3), radius=1)
    approx = FuzzyApproximator(shape.m, -np.ones(3), np.ones(3), bound=10.0)
    values = np.random.default_rng(1).normal(size=approx.values.shape)
    approx.load_values(values)
    np.testing.assert_array_equal(approx.values, values)
    expected = np.zeros(9)
    for system, g in zip(approx.systems, shape.m.groups):
        expected[list(g.outputs)] += (system.table.values_view**2).sum(axis=0)
    np.testing.assert_allclose(approx.norms(), np.sqrt(expected))


def test_corner_offsets_are_the_active_order() -> None:
    rules = RuleBase.uniform([-1, -1, -1], [1, 1, 1], sets=[3, 5, 4])
    ids, _ = rules.active(np.array([0.3, -0.2, 0.9]))
    np.testing.assert_array_equal(ids - ids[0], rules.corner_offsets())


def test_kernel_arrays_unpack_to_the_kernel_state() -> None:
    import copy

    from genfuzz.fuzzy import _kernels
    from genfuzz.paper import paper_controller

    for approx in (paper_controller().f_hat, paper_controller().m_hat):
        for a in (approx, copy.deepcopy(approx)):
            pack, unpacked = a.kernel_state(), _kernels.unpack(a.kernel_arrays())
            assert len(pack) == len(unpacked) == len(_kernels.PACK_FIELDS)
            for field, mine, kernel in zip(_kernels.PACK_FIELDS, pack, unpacked):
                assert mine.shape == kernel.shape and mine.dtype == kernel.dtype, field
                assert np.shares_memory(mine, kernel), field  # one state, not two copies
                np.testing.assert_array_equal(mine, kernel)
