"""Adaptive fuzzy systems ŷ(x) = Θᵀ ξ(x) sharing one rule base."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .consequents import ConsequentTable, Initialiser
from .rule_base import RuleBase

#: Cells whose corner rows a sparse system remembers (each 2^d rows).
CELL_CACHE = 8


class Activation(NamedTuple):
    """The rules that fire at one input, from :meth:`FuzzySystem.activate`."""

    rows: np.ndarray
    """Rows of the firing rules in the consequent table, shape (2^d,)."""

    xi: np.ndarray
    """Their fuzzy basis values ξ_l(x), shape (2^d,), summing to 1."""


class FuzzySystem:
    r"""``n_out`` fuzzy systems with one rule base and adaptive consequents.

    .. math::

        \hat y_j(x \mid \theta_j) = \theta_j^\top \xi(x), \qquad j = 1, …, n_{out}
        \qquad (2)–(4), (24)–(25)

    The adaptive laws (26)–(27) all have the form
    :math:`\dot\theta_j = g_j\,\xi(x)` with a scalar gain signal
    :math:`g_j`; :meth:`adapt` integrates one step of it on the firing rules
    only (ξ is zero elsewhere, so this is exact) and projects onto the bound.

    Args:
        rule_base: The rules (inputs and their partitions).
        n_out: Number of outputs.
        bound: Consequent bound M (see :class:`ConsequentTable`).
        projection: ``"rule"`` (box) or ``"ball"`` (the paper's).
        init: Initialiser of a rule's consequents when it first fires.

    """

    def __init__(
        self,
        rule_base: RuleBase,
        n_out: int,
        bound: float,
        projection: str = "rule",
        init: Initialiser | None = None,
    ) -> None:
        self.rule_base = rule_base
        self.n_out = int(n_out)
        self.table = ConsequentTable(rule_base.n_rules, self.n_out, bound, projection, init)
        # Compiled path: the cell geometry, the corner table, the rows of the
        # last cell and scratch, all preallocated.
        parts = rule_base.partitions
        d = rule_base.d
        self._geom = np.array(
            [[p.lower for p in parts], [p.upper for p in parts], [p.width for p in parts]]
        ).reshape(3, d)
        self._igeom = np.array([[p.sets for p in parts], list(rule_base.strides)], dtype=np.int64)
        self._offsets = rule_base.corner_offsets()
        self._cell = np.full(1 + self._offsets.shape[0], -1, dtype=np.int64)
        self._runs = np.zeros(2 + self._offsets.shape[0], dtype=np.int64)
        k = 1 if self.table.dense else CELL_CACHE
        self._cache = np.full((k, self._cell.shape[0]), -1, dtype=np.int64)
        self._cache_runs = np.zeros((k, self._runs.shape[0]), dtype=np.int64)
        self._cell_epoch = -1
        self._t = np.empty(d)
        self._xi = np.empty(self._offsets.shape[0])
        self._y = np.empty(self.n_out)
        self._acc = np.empty(self.n_out)
        self._gain = np.empty(self.n_out)
        self._projection = 0 if projection == "rule" else 1

    def activate(self, x: np.ndarray) -> Activation:
        """Find the firing rules at ``x`` (shape (d,)), creating new ones."""
        ids, xi = self.rule_base.active(x)
        return Activation(self.table.rows(ids), xi)

    def output(self, act: Activation) -> np.ndarray:
        """ŷ = Θᵀ ξ at the activation's input, shape (n_out,)."""
        return act.xi @ self.table.values(act.rows)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """ŷ(x), shape (n_out,)."""
        return self.output(self.activate(x))

    def adapt(self, act: Activation, gain: np.ndarray, dt: float) -> None:
        """One explicit-Euler step of θ̇_j = gain_j ξ(x), then the projection.

        Args:
            act: Activation of the input the gain was computed at.
            gain: g_j, shape (n_out,).
            dt: Step [s].

        """
        self.table.update(act.rows, np.outer(act.xi * dt, gain))

    def evaluate_and_adapt(self, x: np.ndarray, gain: np.ndarray, dt: float) -> np.ndarray:
        """ŷ(x) at the current consequents, then one step of :meth:`adapt` at x.

        The same as ``act = activate(x); y = output(act); adapt(act, gain, dt)``
        in one compiled pass over the 2^d firing rules (rows of the last cell
        are cached, so within a cell no lookup is done).

        Args:
            x: Input, shape (d,).
            gain: g_j, shape (n_out,).
            dt: Step [s].

        Returns:
            ŷ(x) before the update, shape (n_out,) (a new array).

        """
        from . import _kernels

        x = np.asarray(x, dtype=float)
        if x.shape != (self.rule_base.d,) or not self.prepare(x):
            act = self.activate(x)  # the reference path raises what it raises
            y = self.output(act)
            self.adapt(act, gain, dt)
            return y
        table = self.table
        self._gain[:] = gain
        _kernels.adapt(
            self._cell, self._runs, self._xi, table._values, table.dense, self._gain, float(dt),
            table.bound, self._projection, table._sumsq, self.n_proj_rows, self._y, self._acc,
            True,
        )  # fmt: skip
        return self._y.copy()

    def prepare(self, x: np.ndarray) -> bool:
        """Locate the cell of ``x`` (shape (d,), float) for the compiled kernels.

        Creates the consequents of new rules (with the initialiser) through
        :meth:`ConsequentTable.rows`; afterwards ``self._cell`` holds the
        rows of the 2^d corners and ``self._xi`` their ξ. Returns False if x
        is not finite (nothing is changed then).
        """
        from . import _kernels

        self._check_epoch()
        while True:
            status = _kernels.locate_and_resolve(x, *self.kernel_cell_args())
            if status == 0:
                return True
            if status < 0:
                return False
            self.fill_cell(status - 1)

    def fill_cell(self, base: int) -> None:
        """Make the cell cache hold the rows of the cell at ``base`` (creating rules)."""
        from . import _kernels

        self._check_epoch()
        self._cell[0] = -1
        rows = self.table.rows(base + self._offsets)
        self._cell[1:] = rows
        _kernels.make_runs(self._cell, self._runs)
        self._cell[0] = base
        if not self.table.dense:
            _kernels.remember(self._cell, self._runs, self._cache, self._cache_runs)

    def _check_epoch(self) -> None:
        """Forget the cached cells if the table was reset."""
        if self._cell_epoch != self.table.epoch:
            self._cell[0] = -1
            self._cache[:, 0] = -1
            self._cell_epoch = self.table.epoch

    @property
    def n_proj_rows(self) -> int:
        """Rows the ball projection scans: all (dense) or the stored ones (sparse)."""
        table = self.table
        return table.n_rules if table.dense else table.n_stored

    def kernel_cell_args(self) -> tuple:
        """Arguments of ``_kernels.locate_and_resolve`` after x (internal)."""
        table = self.table
        return (
            self._geom, self._igeom, self._offsets, self._cell, self._runs, self._t, self._xi,
            table.dense, table._visited, table._hkeys, table._hrows, self._cache,
            self._cache_runs,
        )  # fmt: skip

    def kernel_state(self) -> tuple:
        """The system as the tuple the compiled controller kernels take (internal).

        Rebuilt after any Python-side change of the table (arrays may be
        replaced when the table grows or is reset).
        """
        table = self.table
        self._check_epoch()
        return (
            self._geom, self._igeom, self._offsets, self._cell, self._runs, self._t, self._xi,
            table.dense, table._visited, table._hkeys, table._hrows,
            table._values, table._sumsq, table.bound, self._projection, self.n_proj_rows,
            self._y, self._acc, self._gain, self._cache, self._cache_runs,
        )  # fmt: skip

    def reference_output(self, x: np.ndarray) -> np.ndarray:
        """ŷ(x) from the full m^d basis vector: the dense reference for tests."""
        return self.rule_base.basis(x) @ self.table.dense_values()

    def reset(self) -> None:
        """Forget all consequents."""
        self.table.reset()
