"""Storage of rule consequents θ, allocated up front, and their projection."""

from __future__ import annotations

import numpy as np

from .. import _checks
from ..exceptions import ConfigError, DimensionError

#: How the bound on the consequents is enforced: per consequent or per system.
PROJECTIONS = ("rule", "ball")


class ConsequentTable:
    r"""The consequents Θ of ``n_out`` fuzzy systems over one rule base.

    Every rule has its row from the start, zero (the paper's "no prior
    knowledge"), so the step never creates anything: it reads and updates the
    2^d rows of the rules that fire. ``values`` may be a view into a larger
    block shared by the groups of a :class:`FuzzyApproximator` (which
    allocates and pre-touches that block once, within its memory budget).

    Layout: rule-major, ``values[rule, j]`` (the outputs of a rule are
    contiguous).

    The bound of the projection (46)–(49) is applied in discrete time as the
    Euclidean projection of θ + Δθ onto the admissible set:

    - ``"rule"``: a box, L_j ≤ θ_l,j ≤ M_j for every rule l and output j
      (clip; L_j = −M_j unless a floor is given, e.g. the diagonal of M̂,
      docs/deviations.md D12);
    - ``"ball"``: the paper's ball, ‖θ_j‖ ≤ M over all rules of output j
      (radial scaling when it would be left).

    Either way, the stored θ never leaves the bound.

    Args:
        n_rules: Number of rules of the rule base.
        n_out: Number of outputs (systems) sharing the rule base.
        bound: M > 0, one for all outputs or one per output, shape (n_out,).
        lower: L < M per output, shape (n_out,) (box only); −M if None.
        projection: ``"rule"`` or ``"ball"``.
        values: Storage of shape (n_rules, n_out), zero; allocated if None.
        sumsq: Storage of Σ_l θ_l,j², shape (n_out,); allocated if None.

    """

    def __init__(
        self,
        n_rules: int,
        n_out: int,
        bound: float | np.ndarray,
        projection: str = "rule",
        *,
        lower: np.ndarray | None = None,
        values: np.ndarray | None = None,
        sumsq: np.ndarray | None = None,
    ) -> None:
        self.n_rules = int(n_rules)
        self.n_out = int(n_out)
        self.bound = _checks.positive_vector("bound", bound, self.n_out)  # (n_out,)
        self.lower = -self.bound if lower is None else _checks.vector("lower", lower, self.n_out)
        if not np.all(self.lower < self.bound):
            raise ConfigError("lower", lower, "must be below the bound")
        self.projection = _checks.choice("projection", projection, PROJECTIONS)
        if values is None:
            values = np.zeros((self.n_rules, self.n_out))
        if values.shape != (self.n_rules, self.n_out):
            raise DimensionError("values", (self.n_rules, self.n_out), values.shape)
        self._values = values
        self._sumsq = np.zeros(self.n_out) if sumsq is None else sumsq
        self.reset()

    def reset(self) -> None:
        """Every consequent back to its start: 0, or the floor where it is above 0."""
        self._values[...] = self.start
        self.recount()

    @property
    def start(self) -> np.ndarray:
        """The initial consequent of each output: the admissible value nearest 0, (n_out,)."""
        return np.maximum(self.lower, 0.0) if self.projection == "rule" else np.zeros(self.n_out)

    @property
    def values_view(self) -> np.ndarray:
        """All consequents, shape (n_rules, n_out) (a view: writes go to the table)."""
        return self._values

    @property
    def nbytes(self) -> int:
        """Memory held by the consequents [bytes]."""
        return int(self._values.nbytes)

    def norms(self) -> np.ndarray:
        """‖θ_j‖ over all rules, per output, shape (n_out,)."""
        return np.sqrt(np.maximum(self._sumsq, 0.0))

    def max_abs(self) -> float:
        """Max |θ| over all consequents."""
        return float(np.max(np.abs(self._values), initial=0.0))

    def values(self, rows: np.ndarray) -> np.ndarray:
        """Consequents of ``rows``, shape (k, n_out) (a copy)."""
        return self._values[rows]

    def dense_values(self) -> np.ndarray:
        """All consequents as a (n_rules, n_out) array (a copy)."""
        return self._values.copy()

    def update(self, rows: np.ndarray, delta: np.ndarray) -> None:
        """θ_rows += delta, then project onto the bound.

        Args:
            rows: Distinct rule ids, shape (k,).
            delta: Increments, shape (k, n_out).

        """
        view = self._values
        old = view[rows]
        new = old + delta
        if self.projection == "rule":
            np.clip(new, self.lower, self.bound, out=new)
        view[rows] = new
        self._sumsq += np.einsum("ij,ij->j", new, new) - np.einsum("ij,ij->j", old, old)
        if self.projection == "ball" and np.any(self._sumsq > self.bound**2):
            self._project_ball()

    def recount(self) -> None:
        """Σθ² from the values (after they were written directly, e.g. loaded)."""
        self._sumsq[...] = np.einsum("ij,ij->j", self._values, self._values)

    def _project_ball(self) -> None:
        values = self._values
        sumsq = np.einsum("ij,ij->j", values, values)
        norms = np.sqrt(sumsq)
        over = norms > self.bound
        if np.any(over):
            scale = np.where(over, self.bound / np.where(over, norms, 1.0), 1.0)
            values *= scale
            sumsq = np.where(over, self.bound**2, sumsq)
        self._sumsq[...] = sumsq
