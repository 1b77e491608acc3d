"""The tensor-product rule base over d inputs, evaluated on the rules that fire."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import ConfigError, DimensionError
from .partition import TriangularPartition


@dataclass(frozen=True)
class RuleBase:
    r"""All rules "IF x_1 is A_1^{k_1} AND … AND x_d is A_d^{k_d}" of a grid.

    Singleton fuzzifier, product inference and centre-average defuzzifier give
    the fuzzy basis functions of (3)–(4):

    .. math::

        \xi_l(x) = \frac{\prod_{i=1}^{d} \mu_{A_i^{l}}(x_i)}
                        {\sum_{l'} \prod_{i=1}^{d} \mu_{A_i^{l'}}(x_i)}

    With triangular partitions of unity the denominator is 1 and only the
    2^d rules at the corners of the grid cell containing x are non-zero, so
    :meth:`active` returns just those (ids and ξ) in O(2^d) instead of the
    full m^d vector of :meth:`basis`. Rule ids are mixed-radix numbers,
    ``id = Σ_i k_i · stride_i`` with ``stride_0 = 1``.

    Attributes:
        partitions: One partition per input, shape (d,).

    """

    partitions: tuple[TriangularPartition, ...]
    strides: np.ndarray = field(init=False, repr=False)
    n_rules: int = field(init=False)

    def __post_init__(self) -> None:
        parts = tuple(self.partitions)
        if not parts:
            raise ConfigError("partitions", parts, "must hold at least one input")
        for p in parts:
            if not isinstance(p, TriangularPartition):
                raise ConfigError("partitions", p, "must be TriangularPartition objects")
        sizes = [p.sets for p in parts]
        n_rules = int(np.prod(np.array(sizes, dtype=object)))
        if n_rules >= 2**62:
            raise ConfigError(
                "partitions",
                len(parts),
                "",
                message=f"{len(parts)} inputs of {'/'.join(sorted({str(s) for s in sizes}))} "
                f"sets give {n_rules:.3g} rules, more than 2^62 rule ids; use fewer inputs "
                "per system (a 'local' structure)",
            )
        strides = np.cumprod([1] + sizes[:-1]).astype(np.int64)
        strides.setflags(write=False)
        object.__setattr__(self, "partitions", parts)
        object.__setattr__(self, "strides", strides)
        object.__setattr__(self, "n_rules", n_rules)

    @classmethod
    def uniform(
        cls, lower: Sequence[float], upper: Sequence[float], sets: int | Sequence[int] = 3
    ) -> RuleBase:
        """A rule base with partitions ``[lower_i, upper_i]`` of ``sets`` sets each."""
        lo = np.atleast_1d(np.asarray(lower, dtype=float))
        hi = np.atleast_1d(np.asarray(upper, dtype=float))
        m = np.broadcast_to(np.asarray(sets), lo.shape)
        if lo.shape != hi.shape:
            raise DimensionError("upper", lo.shape, hi.shape)
        return cls(tuple(TriangularPartition(a, b, int(k)) for a, b, k in zip(lo, hi, m)))

    @property
    def d(self) -> int:
        """Number of inputs."""
        return len(self.partitions)

    @property
    def n_active(self) -> int:
        """Number of rules that fire at any input: 2^d."""
        return 1 << self.d

    def active(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ids and basis values ξ_l(x) of the 2^d rules that can fire at ``x``.

        Args:
            x: Input, shape (d,).

        Returns:
            ``(ids, xi)``: int64 rule ids and their ξ, both shape (2^d,); ξ sums
            to 1 (a few corners may be 0 on a grid line).

        """
        if len(x) != self.d:
            raise DimensionError("x", (self.d,), np.shape(x))
        ids = np.zeros(1, dtype=np.int64)
        xi = np.ones(1)
        for i, part in enumerate(self.partitions):
            k, t = part.active(float(x[i]))
            base = ids + k * self.strides[i]
            ids = np.concatenate((base, base + self.strides[i]))
            xi = np.concatenate((xi * (1.0 - t), xi * t))
        return ids, xi

    def corner_offsets(self) -> np.ndarray:
        """Rule-id offsets of the 2^d corners of a cell from its lowest corner.

        Corner c takes the upper set of input i where bit i of c is set, so
        ``base + corner_offsets()`` are the ids :meth:`active` returns, in its
        order. int64, shape (2^d,).
        """
        offsets = np.zeros(1, dtype=np.int64)
        for stride in self.strides:
            offsets = np.concatenate((offsets, offsets + stride))
        return offsets

    def basis(self, x: np.ndarray) -> np.ndarray:
        """The full vector ξ(x) of (4), shape (n_rules,): the dense reference.

        Costs m^d; meant for tests and small d.
        """
        if len(x) != self.d:
            raise DimensionError("x", (self.d,), np.shape(x))
        xi = np.ones(1)
        for i, part in enumerate(self.partitions):
            xi = np.kron(part.memberships(float(x[i])), xi)
        return xi / xi.sum()

    def centres(self, ids: np.ndarray) -> np.ndarray:
        """Centres of rules ``ids`` in input space, shape (len(ids), d)."""
        ids = np.asarray(ids, dtype=np.int64)
        out = np.empty((ids.shape[0], self.d))
        rest = ids.copy()
        for i, part in enumerate(self.partitions):
            k = rest % part.sets
            rest //= part.sets
            out[:, i] = part.lower + k * part.width
        return out
