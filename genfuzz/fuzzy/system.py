"""Adaptive fuzzy systems ŷ(x) = Θᵀ ξ(x) sharing one rule base."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .consequents import ConsequentTable
from .rule_base import RuleBase


class Activation(NamedTuple):
    """The rules that fire at one input, from :meth:`FuzzySystem.activate`."""

    rows: np.ndarray
    """Ids (rows) of the firing rules in the consequent table, shape (2^d,)."""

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

    This is the plain numpy reference; :class:`FuzzyApproximator` sums such
    systems and runs them compiled.

    Args:
        rule_base: The rules (inputs and their partitions).
        n_out: Number of outputs.
        bound: Consequent bound M (see :class:`ConsequentTable`).
        projection: ``"rule"`` (box) or ``"ball"`` (the paper's).
        lower: Floor of each output's consequents (box projection); −bound if None.
        values: Storage of the consequents, shape (n_rules, n_out); allocated if None.
        sumsq: Storage of Σθ² per output, shape (n_out,); allocated if None.

    """

    def __init__(
        self,
        rule_base: RuleBase,
        n_out: int,
        bound: float | np.ndarray,
        projection: str = "rule",
        *,
        lower: np.ndarray | None = None,
        values: np.ndarray | None = None,
        sumsq: np.ndarray | None = None,
    ) -> None:
        self.rule_base = rule_base
        self.n_out = int(n_out)
        self.table = ConsequentTable(
            rule_base.n_rules, self.n_out, bound, projection, lower=lower, values=values,
            sumsq=sumsq,
        )  # fmt: skip

    def activate(self, x: np.ndarray) -> Activation:
        """The firing rules at ``x`` (shape (d,)) and their ξ."""
        ids, xi = self.rule_base.active(x)
        return Activation(ids, xi)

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

    def reference_output(self, x: np.ndarray) -> np.ndarray:
        """ŷ(x) from the full m^d basis vector: the dense reference for tests."""
        return self.rule_base.basis(x) @ self.table.dense_values()

    def reset(self) -> None:
        """Forget all consequents."""
        self.table.reset()
