"""Storage of rule consequents θ, created when a rule first fires, and projection."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .. import _checks
from ..exceptions import ConfigError

#: How the bound on the consequents is enforced: per consequent or per system.
PROJECTIONS = ("rule", "ball")

#: Dense storage is used up to this many consequents (rules × outputs).
DENSE_LIMIT = 1 << 20

#: Initial row capacity of sparse storage (doubled as rules are visited).
_SPARSE_START = 1024

#: Largest fill of the sparse index's hash table before it is doubled.
_MAX_LOAD = 0.6

#: Initialiser of new consequents: rule ids (k,) → values (k, n_out).
Initialiser = Callable[[np.ndarray], np.ndarray]


class ConsequentTable:
    r"""The consequents Θ of ``n_out`` fuzzy systems over one rule base.

    Row ``r`` holds the ``n_out`` consequents of one rule; rows are made when
    their rule first fires (:meth:`rows`), filled by ``init`` (zero when not
    given: the paper's "no prior knowledge"). Small rule bases are stored
    densely; large ones (more than :data:`DENSE_LIMIT` consequents, e.g. the
    3^14 rules of a 7-joint F̂) keep only the rules visited, rows in the
    order rules first fire, indexed by an open-addressing hash table of rule
    id → row, so memory grows with the region the arm explores, not with m^d.

    Layout in memory: dense tables are rule-major (``values[rule, j]``: the
    corners of a cell are scattered over the grid, each rule's outputs are
    contiguous); sparse tables are output-major (``values[j, row]``): the
    rows of a cell are created together, in corner order, so the compiled
    kernels run over them as contiguous vectors, one output at a time.

    The bound of the projection (46)–(49) is applied in discrete time as the
    Euclidean projection of θ + Δθ onto the admissible set:

    - ``"rule"``: a box, |θ_l,j| ≤ M for every rule l and output j (clip);
    - ``"ball"``: the paper's ball, ‖θ_j‖ ≤ M over all (visited) rules of
      output j (radial scaling when it would be left).

    Either way, the stored θ never leaves the bound.

    Args:
        n_rules: Number of rules of the rule base.
        n_out: Number of outputs (systems) sharing the rule base.
        bound: M > 0.
        projection: ``"rule"`` or ``"ball"``.
        init: Initialiser of new rows; zeros when None.

    """

    def __init__(
        self,
        n_rules: int,
        n_out: int,
        bound: float,
        projection: str = "rule",
        init: Initialiser | None = None,
    ) -> None:
        self.n_rules = int(n_rules)
        self.n_out = int(n_out)
        self.bound = _checks.positive("bound", bound)
        self.projection = _checks.choice("projection", projection, PROJECTIONS)
        self.init = init
        self.dense = self.n_rules * self.n_out <= DENSE_LIMIT
        self.epoch = 0
        self.reset()

    def reset(self) -> None:
        """Forget every consequent (back to the initial state)."""
        if self.dense:
            self._values = np.zeros((self.n_rules, self.n_out))  # rule-major
            self._visited = np.zeros(self.n_rules, dtype=bool)
            self._row_ids = np.empty(0, dtype=np.int64)
            self._hkeys = self._hrows = np.empty(0, dtype=np.int64)
        else:
            self._values = np.zeros((self.n_out, _SPARSE_START))  # output-major
            self._visited = np.zeros(0, dtype=bool)
            self._row_ids = np.empty(_SPARSE_START, dtype=np.int64)  # rule id of each row
            # Open-addressing hash of rule id → row, kept at most 60 % full.
            self._hkeys = np.full(2 * _SPARSE_START, -1, dtype=np.int64)
            self._hrows = np.empty(2 * _SPARSE_START, dtype=np.int64)
        self._n_stored = 0
        self._sumsq = np.zeros(self.n_out)
        self.epoch += 1  # rows cached by a FuzzySystem are void

    # ---------------------------------------------------------------- access
    @property
    def _rows_view(self) -> np.ndarray:
        """The store as (capacity, n_out), whatever its layout (a view)."""
        return self._values if self.dense else self._values.T

    @property
    def _stored(self) -> np.ndarray:
        """The stored consequents as (rows, n_out) (a view)."""
        return self._values if self.dense else self._values[:, : self._n_stored].T

    @property
    def n_stored(self) -> int:
        """Number of rules that have fired at least once."""
        return self._n_stored

    @property
    def nbytes(self) -> int:
        """Memory held by the consequents and their index [bytes]."""
        extra = self._visited.nbytes + self._row_ids.nbytes + self._hkeys.nbytes
        return int(self._values.nbytes + extra + self._hrows.nbytes)

    def norms(self) -> np.ndarray:
        """‖θ_j‖ over the visited rules, per output, shape (n_out,)."""
        return np.sqrt(np.maximum(self._sumsq, 0.0))

    def max_abs(self) -> float:
        """Max |θ| over all stored consequents."""
        return float(np.max(np.abs(self._stored), initial=0.0))

    def rows(self, ids: np.ndarray) -> np.ndarray:
        """Row of each rule id, creating (and initialising) rows for new rules.

        Args:
            ids: Distinct rule ids, int64, shape (k,).

        Returns:
            Row indices into the value store, shape (k,).

        """
        if self.dense:
            new = ids[~self._visited[ids]]
            if new.size:
                self._visited[new] = True
                self._fill(new, new)
            return ids
        from . import _kernels

        rows = np.empty(ids.shape, dtype=np.int64)
        if _kernels.hash_lookup_many(self._hkeys, self._hrows, ids, rows):
            missing = rows < 0
            new = ids[missing]
            start = self._n_stored
            new_rows = np.arange(start, start + new.shape[0], dtype=np.int64)
            self._grow(start + new.shape[0])
            self._row_ids[new_rows] = new
            _kernels.hash_insert_many(self._hkeys, self._hrows, new, new_rows)
            self._fill(new, new_rows)
            rows[missing] = new_rows
        return rows

    def values(self, rows: np.ndarray) -> np.ndarray:
        """Consequents of ``rows``, shape (k, n_out) (a copy)."""
        return self._rows_view[rows]

    def dense_values(self) -> np.ndarray:
        """All consequents as a (n_rules, n_out) array; unvisited rules are 0.

        Allocates n_rules × n_out floats: meant for tests and small rule bases.
        """
        if self.dense:
            out = self._values.copy()
            out[~self._visited] = 0.0
            return out
        out = np.zeros((self.n_rules, self.n_out))
        n = self._n_stored
        out[self._row_ids[:n]] = self._stored
        return out

    # ---------------------------------------------------------------- update
    def update(self, rows: np.ndarray, delta: np.ndarray) -> None:
        """θ_rows += delta, then project onto the bound.

        Args:
            rows: Rows from :meth:`rows`, shape (k,).
            delta: Increments, shape (k, n_out).

        """
        view = self._rows_view
        old = view[rows]
        new = old + delta
        if self.projection == "rule":
            np.clip(new, -self.bound, self.bound, out=new)
            view[rows] = new
            self._sumsq += np.einsum("ij,ij->j", new, new) - np.einsum("ij,ij->j", old, old)
            return
        view[rows] = new
        self._sumsq += np.einsum("ij,ij->j", new, new) - np.einsum("ij,ij->j", old, old)
        if np.any(self._sumsq > self.bound**2):
            self._project_ball()

    def _project_ball(self) -> None:
        stored = self._stored
        sumsq = np.einsum("ij,ij->j", stored, stored)
        norms = np.sqrt(sumsq)
        over = norms > self.bound
        if np.any(over):
            scale = np.where(over, self.bound / np.where(over, norms, 1.0), 1.0)
            stored *= scale
            sumsq = np.where(over, self.bound**2, sumsq)
        self._sumsq = sumsq

    # --------------------------------------------------------------- helpers
    def _fill(self, ids: np.ndarray, rows: np.ndarray) -> None:
        self._n_stored += ids.shape[0]
        if self.init is None:
            self._rows_view[rows] = 0.0
            return
        values = np.asarray(self.init(ids), dtype=float)
        if values.shape != (ids.shape[0], self.n_out) or not np.all(np.isfinite(values)):
            raise ConfigError(
                "consequent initialiser",
                values.shape,
                f"must return finite values of shape ({ids.shape[0]}, {self.n_out})",
            )
        if self.projection == "rule":
            values = np.clip(values, -self.bound, self.bound)
        self._rows_view[rows] = values
        self._sumsq += np.einsum("ij,ij->j", values, values)
        if self.projection == "ball" and np.any(self._sumsq > self.bound**2):
            self._project_ball()

    def _grow(self, size: int) -> None:
        """Room for ``size`` rows: values grow by 1.5×, the hash stays ≤ 60 % full."""
        from . import _kernels

        n = self._n_stored
        capacity = self._values.shape[1]
        if size > capacity:
            while capacity < size:
                capacity += capacity // 2
            grown = np.zeros((self.n_out, capacity))
            grown[:, :n] = self._values[:, :n]
            self._values = grown
            row_ids = np.empty(capacity, dtype=np.int64)
            row_ids[:n] = self._row_ids[:n]
            self._row_ids = row_ids
        slots = self._hkeys.shape[0]
        if size > _MAX_LOAD * slots:
            while size > _MAX_LOAD * slots:
                slots *= 2
            self._hkeys = np.full(slots, -1, dtype=np.int64)
            self._hrows = np.empty(slots, dtype=np.int64)
            _kernels.hash_insert_many(
                self._hkeys, self._hrows, self._row_ids[:n], np.arange(n, dtype=np.int64)
            )
