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

#: Initialiser of new consequents: rule ids (k,) → values (k, n_out).
Initialiser = Callable[[np.ndarray], np.ndarray]


class ConsequentTable:
    r"""The consequents Θ of ``n_out`` fuzzy systems over one rule base.

    Row ``r`` holds the ``n_out`` consequents of one rule; rows are made when
    their rule first fires (:meth:`rows`), filled by ``init`` (zero when not
    given: the paper's "no prior knowledge"). Small rule bases are stored
    densely; large ones (more than :data:`DENSE_LIMIT` consequents, e.g. the
    3^14 rules of a 7-joint F̂) keep only the rules visited, so memory grows
    with the region the arm explores, not with m^d.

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
        self.reset()

    def reset(self) -> None:
        """Forget every consequent (back to the initial state)."""
        if self.dense:
            self._values = np.zeros((self.n_rules, self.n_out))
            self._visited = np.zeros(self.n_rules, dtype=bool)
        else:
            self._values = np.zeros((1024, self.n_out))
            self._keys = np.empty(0, dtype=np.int64)  # sorted rule ids
            self._key_rows = np.empty(0, dtype=np.int64)  # row of each sorted id
        self._n_stored = 0
        self._sumsq = np.zeros(self.n_out)

    # ---------------------------------------------------------------- access
    @property
    def n_stored(self) -> int:
        """Number of rules that have fired at least once."""
        return self._n_stored

    @property
    def nbytes(self) -> int:
        """Memory held by the consequents and their index [bytes]."""
        extra = self._visited.nbytes if self.dense else self._keys.nbytes + self._key_rows.nbytes
        return int(self._values.nbytes + extra)

    def norms(self) -> np.ndarray:
        """‖θ_j‖ over the visited rules, per output, shape (n_out,)."""
        return np.sqrt(np.maximum(self._sumsq, 0.0))

    def max_abs(self) -> float:
        """Max |θ| over all stored consequents."""
        if self.dense:
            return float(np.max(np.abs(self._values), initial=0.0))
        return float(np.max(np.abs(self._values[: self._n_stored]), initial=0.0))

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
        pos = np.searchsorted(self._keys, ids)
        found = np.zeros(ids.shape, dtype=bool)
        inside = pos < self._keys.shape[0]
        found[inside] = self._keys[pos[inside]] == ids[inside]
        rows = np.empty(ids.shape, dtype=np.int64)
        rows[found] = self._key_rows[pos[found]]
        if not found.all():
            new = ids[~found]
            start = self._n_stored
            new_rows = np.arange(start, start + new.shape[0], dtype=np.int64)
            self._grow(start + new.shape[0])
            self._fill(new, new_rows)
            rows[~found] = new_rows
            keys = np.concatenate((self._keys, new))
            key_rows = np.concatenate((self._key_rows, new_rows))
            order = np.argsort(keys, kind="stable")
            self._keys, self._key_rows = keys[order], key_rows[order]
        return rows

    def values(self, rows: np.ndarray) -> np.ndarray:
        """Consequents of ``rows``, shape (k, n_out) (a copy)."""
        return self._values[rows]

    def dense_values(self) -> np.ndarray:
        """All consequents as a (n_rules, n_out) array; unvisited rules are 0.

        Allocates n_rules × n_out floats: meant for tests and small rule bases.
        """
        if self.dense:
            out = self._values.copy()
            out[~self._visited] = 0.0
            return out
        out = np.zeros((self.n_rules, self.n_out))
        out[self._keys] = self._values[self._key_rows]
        return out

    # ---------------------------------------------------------------- update
    def update(self, rows: np.ndarray, delta: np.ndarray) -> None:
        """θ_rows += delta, then project onto the bound.

        Args:
            rows: Rows from :meth:`rows`, shape (k,).
            delta: Increments, shape (k, n_out).

        """
        old = self._values[rows]
        new = old + delta
        if self.projection == "rule":
            np.clip(new, -self.bound, self.bound, out=new)
            self._values[rows] = new
            self._sumsq += np.einsum("ij,ij->j", new, new) - np.einsum("ij,ij->j", old, old)
            return
        self._values[rows] = new
        self._sumsq += np.einsum("ij,ij->j", new, new) - np.einsum("ij,ij->j", old, old)
        if np.any(self._sumsq > self.bound**2):
            self._project_ball()

    def _project_ball(self) -> None:
        stored = self._values if self.dense else self._values[: self._n_stored]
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
            self._values[rows] = 0.0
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
        self._values[rows] = values
        self._sumsq += np.einsum("ij,ij->j", values, values)
        if self.projection == "ball" and np.any(self._sumsq > self.bound**2):
            self._project_ball()

    def _grow(self, size: int) -> None:
        if size <= self._values.shape[0]:
            return
        capacity = self._values.shape[0]
        while capacity < size:
            capacity *= 2
        grown = np.zeros((capacity, self.n_out))
        grown[: self._n_stored] = self._values[: self._n_stored]
        self._values = grown
