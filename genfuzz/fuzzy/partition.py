"""Triangular fuzzy partitions of one input (the paper's Fig. 3)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _checks
from ..exceptions import ConfigError

#: Names of the sets of a three-set partition, as in the paper.
THREE_SET_NAMES = ("NEGATIVE", "ZERO", "POSITIVE")


@dataclass(frozen=True)
class TriangularPartition:
    r"""``sets`` triangular fuzzy sets uniformly covering ``[lower, upper]``.

    The centres are :math:`c_k = l + k h`, :math:`h = (u - l)/(m - 1)`. Set
    :math:`k` has membership

    .. math::

        \mu_k(x) = \max\!\left(0,\; 1 - \frac{|\operatorname{clip}(x, l, u) - c_k|}{h}\right)

    so the outer sets are shoulders (membership 1 beyond the universe) and for
    every x exactly one or two neighbouring sets fire, with memberships that
    sum to one (a partition of unity). That is what makes active-rule
    evaluation exact: the centre-average denominator of (4) is 1 and only
    2^d of the m^d rules of a d-input grid are non-zero at any point.

    Attributes:
        lower: Lower end of the universe of discourse (input units).
        upper: Upper end, > lower.
        sets: Number of sets m >= 2 (the paper uses 3: NEGATIVE, ZERO, POSITIVE).

    """

    lower: float
    upper: float
    sets: int = 3
    _width: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        lower = _checks.finite("lower", self.lower)
        upper = _checks.finite("upper", self.upper)
        if not upper > lower:
            raise ConfigError("universe", (lower, upper), "must have upper > lower")
        if isinstance(self.sets, bool) or not isinstance(self.sets, (int, np.integer)):
            raise ConfigError("sets", self.sets, "must be an integer >= 2")
        if self.sets < 2:
            raise ConfigError("sets", self.sets, "must be an integer >= 2")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "sets", int(self.sets))
        object.__setattr__(self, "_width", (upper - lower) / (self.sets - 1))

    @classmethod
    def symmetric(cls, half_width: float, sets: int = 3) -> TriangularPartition:
        """Partition of ``[-half_width, half_width]``."""
        h = _checks.positive("half_width", half_width)
        return cls(-h, h, sets)

    @property
    def centres(self) -> np.ndarray:
        """Set centres c_k, shape (m,)."""
        return np.linspace(self.lower, self.upper, self.sets)

    @property
    def width(self) -> float:
        """Distance h between neighbouring centres."""
        return self._width

    @property
    def names(self) -> tuple[str, ...]:
        """Linguistic names of the sets."""
        if self.sets == 3:
            return THREE_SET_NAMES
        return tuple(f"A{k}" for k in range(self.sets))

    def memberships(self, x: float) -> np.ndarray:
        """All memberships μ_k(x), shape (m,); they sum to 1.

        Built from :meth:`active` (the two firing sets get 1 − t and t), so
        the sum is 1 to rounding even on a narrow universe far from 0.
        """
        k, t = self.active(x)
        mu = np.zeros(self.sets)
        mu[k] = 1.0 - t
        mu[k + 1] = t
        return mu

    def active(self, x: float) -> tuple[int, float]:
        """The firing pair at ``x``: index k and weight t in [0, 1].

        Sets k and k + 1 fire with memberships 1 − t and t; all others are 0.
        """
        u = (min(max(x, self.lower), self.upper) - self.lower) / self._width
        k = min(int(u), self.sets - 2)
        return k, u - k
