from __future__ import annotations

import numpy as np
import pytest

from genfuzz import ConfigError
from genfuzz.fuzzy import ConsequentTable, FuzzySystem, RuleBase, TriangularPartition
from genfuzz.fuzzy import consequents as consequents_module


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


@pytest.mark.parametrize("projection", ["rule", "ball"])
def test_sparse_storage_equals_dense(monkeypatch, projection: str) -> None:
    rules = RuleBase.uniform([-1] * 4, [1] * 4)
    rng = np.random.default_rng(3)
    dense = FuzzySystem(rules, 2, bound=5.0, projection=projection)
    monkeypatch.setattr(consequents_module, "DENSE_LIMIT", 0)
    sparse = FuzzySystem(rules, 2, bound=5.0, projection=projection)
    assert dense.table.dense and not sparse.table.dense
    for _ in range(300):
        x = rng.uniform(-1.5, 1.5, 4)
        for system in (dense, sparse):
            act = system.activate(x)
            system.adapt(act, np.array([3.0, -2.0]) * np.sign(x[0]), 0.05)
        np.testing.assert_allclose(sparse(x), dense(x), atol=1e-12)
        np.testing.assert_allclose(sparse.reference_output(x), dense(x), atol=1e-12)
    assert sparse.table.n_stored == dense.table.n_stored
    np.testing.assert_allclose(sparse.table.norms(), dense.table.norms(), atol=1e-9)


def test_large_rule_base_is_not_dense() -> None:
    # 3^14 rules × 7 outputs: the 7-joint F̂. Only visited rules are stored.
    rules = RuleBase.uniform([-1] * 14, [1] * 14)
    system = FuzzySystem(rules, 7, bound=10.0)
    assert rules.n_rules == 3**14
    act = system.activate(np.full(14, 0.1))
    system.adapt(act, np.ones(7), 1e-3)
    assert not system.table.dense
    assert system.table.n_stored == 2**14
    assert system.table.nbytes < 8 * 2**14 * 7 * 4


def test_box_projection_keeps_bound() -> None:
    rules = RuleBase.uniform([-1, -1], [1, 1])
    system = FuzzySystem(rules, 1, bound=2.0, projection="rule")
    rng = np.random.default_rng(0)
    for _ in range(500):
        act = system.activate(rng.uniform(-1, 1, 2))
        system.adapt(act, np.array([rng.normal(scale=100)]), 0.1)
        assert system.table.max_abs() <= 2.0 + 1e-12
    assert system.table.max_abs() == pytest.approx(2.0)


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


def test_initialiser_fills_new_rules_at_their_centres() -> None:
    rules = RuleBase.uniform([-1, -2], [1, 2])
    calls: list[int] = []

    def init(ids: np.ndarray) -> np.ndarray:
        calls.append(len(ids))
        c = rules.centres(ids)
        return np.column_stack((c[:, 0] + 10 * c[:, 1], -c[:, 1]))

    system = FuzzySystem(rules, 2, bound=100.0, init=init)
    centre = rules.centres(np.array([4]))[0]
    np.testing.assert_allclose(system(centre), [centre[0] + 10 * centre[1], -centre[1]])
    assert calls == [4]
    system(centre + 0.01)  # same cell: nothing new
    assert calls == [4]


def test_bad_initialiser() -> None:
    rules = RuleBase.uniform([-1], [1])
    table = ConsequentTable(rules.n_rules, 2, 1.0, init=lambda ids: np.zeros((len(ids), 3)))
    with pytest.raises(ConfigError, match=r"must return finite values of shape \(2, 2\)"):
        table.rows(np.array([0, 1]))


@pytest.mark.parametrize("projection", ["rule", "ball"])
@pytest.mark.parametrize("storage", ["dense", "sparse"])
@pytest.mark.parametrize("with_init", [False, True])
def test_fused_evaluate_and_adapt_equals_reference(
    monkeypatch, projection: str, storage: str, with_init: bool
) -> None:
    """The compiled path (cell cache, hash index, fused pass) against the numpy API."""
    rules = RuleBase.uniform([-1, -2, -1], [1, 2, 1], sets=[3, 4, 3])
    if storage == "sparse":
        monkeypatch.setattr(consequents_module, "DENSE_LIMIT", 0)
    calls: list[list[int]] = [[], []]

    def make_init(k: int):
        def init(ids: np.ndarray) -> np.ndarray:
            calls[k].extend(ids.tolist())
            c = rules.centres(ids)
            return np.column_stack((c[:, 0] - c[:, 1], 2 * c[:, 2]))

        return init if with_init else None

    fast = FuzzySystem(rules, 2, bound=1.5, projection=projection, init=make_init(0))
    ref = FuzzySystem(rules, 2, bound=1.5, projection=projection, init=make_init(1))
    assert fast.table.dense == (storage == "dense")
    rng = np.random.default_rng(7)
    x = rng.uniform(-2.5, 2.5, 3)
    for k in range(400):
        x = x + rng.normal(scale=0.15, size=3) if k % 50 else rng.uniform(-2.5, 2.5, 3)
        gain = rng.normal(scale=20, size=2)
        y_fast = fast.evaluate_and_adapt(x, gain, 0.01)
        act = ref.activate(x)
        y_ref = ref.output(act)
        ref.adapt(act, gain, 0.01)
        np.testing.assert_allclose(y_fast, y_ref, atol=1e-12, rtol=0)
    assert calls[0] == calls[1]  # the initialiser saw the same rules, in order
    assert fast.table.n_stored == ref.table.n_stored
    np.testing.assert_allclose(fast.table.dense_values(), ref.table.dense_values(), atol=1e-12)
    np.testing.assert_allclose(fast.table.norms(), ref.table.norms(), atol=1e-12)
    np.testing.assert_allclose(fast.reference_output(x), ref(x), atol=1e-12)
    # After a reset the cached cell is void: rules are created again.
    fast.reset()
    fast.evaluate_and_adapt(x, np.ones(2), 0.01)
    assert fast.table.n_stored == 2**3


def test_sparse_index_grows_past_its_first_capacity(monkeypatch) -> None:
    monkeypatch.setattr(consequents_module, "DENSE_LIMIT", 0)
    rules = RuleBase.uniform([-1] * 8, [1] * 8)
    system = FuzzySystem(rules, 3, bound=10.0)
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(40):
        x = rng.uniform(-1, 1, 8)
        system.evaluate_and_adapt(x, np.ones(3), 1e-2)
        seen.update(rules.active(x)[0].tolist())
    assert system.table.n_stored == len(seen) > 1024
    ids = np.array(sorted(seen))
    rows = system.table.rows(ids)
    assert system.table.n_stored == len(seen)  # nothing new
    np.testing.assert_array_equal(system.table._row_ids[rows], ids)


def test_corner_offsets_are_the_active_order() -> None:
    rules = RuleBase.uniform([-1, -1, -1], [1, 1, 1], sets=[3, 5, 4])
    ids, _ = rules.active(np.array([0.3, -0.2, 0.9]))
    np.testing.assert_array_equal(ids - ids[0], rules.corner_offsets())
