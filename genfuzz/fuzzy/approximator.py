r"""An approximator: the fuzzy systems of a structure, summed, with one block of storage."""

from __future__ import annotations

from collections.abc import Sequence

import numba as nb
import numpy as np

from .. import _checks
from ..exceptions import ConfigError, DimensionError
from . import _kernels
from .consequents import PROJECTIONS
from .partition import TriangularPartition
from .rule_base import RuleBase
from .structure import Approximation
from .system import Activation, FuzzySystem


class FuzzyApproximator:
    r"""ŷ(x) = Σ_g Θ_gᵀ ξ_g(x_{I_g}): the groups of an :class:`Approximation`.

    .. math::

        \hat y_j(x) = \sum_{g\,:\,j \in O_g} \theta_{g,j}^\top \xi_g(x_{I_g})
        \qquad (2)–(4), (24)–(25)

    One :class:`FuzzySystem` per group, each over the triangular partitions
    of its inputs. All consequents live in one float64 block allocated, and
    touched, here (the caller has checked it against its memory budget:
    :meth:`Structure.check_budget`), so no step ever allocates or creates a
    rule. :meth:`kernel_state` packs everything for the compiled kernels
    (``genfuzz.fuzzy._kernels``); :meth:`activate`, :meth:`output` and
    :meth:`adapt` are the numpy reference.

    Args:
        approximation: The groups (inputs → outputs) and the sets per input.
        lower: Lower end of each input's universe, shape (n_inputs,).
        upper: Upper end of each input's universe, shape (n_inputs,).
        bound: Consequent bound M > 0 of each output, a scalar or shape
            (n_outputs,) (per consequent, or per group output for the ball).
        projection: ``"rule"`` (box) or ``"ball"`` (the paper's).
        floor: Lower end of each output's box, shape (n_outputs,) (``"rule"``
            only); −bound if None. Consequents start at the admissible value
            nearest 0.

    """

    def __init__(
        self,
        approximation: Approximation,
        lower: Sequence[float] | np.ndarray,
        upper: Sequence[float] | np.ndarray,
        bound: float | np.ndarray,
        projection: str = "rule",
        floor: np.ndarray | None = None,
    ) -> None:
        self.approximation = approximation
        self.n_inputs = approximation.n_inputs
        self.n_outputs = approximation.n_outputs
        lo = _checks.vector("lower", lower, self.n_inputs)
        hi = _checks.vector("upper", upper, self.n_inputs)
        self.bound = _checks.positive_vector("bound", bound, self.n_outputs)  # (n_outputs,)
        self.projection = _checks.choice("projection", projection, PROJECTIONS)
        if floor is not None and self.projection != "rule":
            raise ConfigError("floor", floor, "needs the 'rule' (box) projection")
        self.floor = (
            -self.bound if floor is None else _checks.vector("floor", floor, self.n_outputs)
        )
        groups = approximation.groups  # an output no group feeds stays 0
        if not groups or any(
            min(g.inputs + g.outputs) < 0
            or max(g.inputs) >= self.n_inputs
            or max(g.outputs) >= self.n_outputs
            for g in groups
        ):
            raise ConfigError(
                "groups", len(groups), "must read existing inputs and feed existing outputs"
            )
        sets = approximation.sets
        parts = [TriangularPartition(a, b, sets) for a, b in zip(lo, hi)]
        # Every table zeroes its view below: each page is touched now, not on the step.
        self._values = np.empty(approximation.n_consequents)
        self._sumsq = np.zeros(sum(len(g.outputs) for g in groups))
        self._systems: list[FuzzySystem] = []
        v = s = 0
        for g in groups:
            rules = g.n_rules(sets)
            k = len(g.outputs)
            self._systems.append(
                FuzzySystem(
                    RuleBase(tuple(parts[i] for i in g.inputs)),
                    k,
                    self.bound[list(g.outputs)],
                    self.projection,
                    lower=self.floor[list(g.outputs)],
                    values=self._values[v : v + rules * k].reshape(rules, k),
                    sumsq=self._sumsq[s : s + k],
                )
            )
            v += rules * k
            s += k
        self._arrays = _compact(self._make_pack())
        self._pack = _views(self._arrays)
        #: The output each entry of the Σθ² array belongs to.
        self._sumsq_output = np.array([o for g in groups for o in g.outputs], dtype=np.int64)
        self._y = np.zeros(self.n_outputs)
        self.norms()  # its kernel compiled (or loaded from the cache) now, not on a step

    @property
    def systems(self) -> list[FuzzySystem]:
        """The fuzzy system of each group, up to date (after :meth:`flush`)."""
        self.flush()
        return self._systems

    # ------------------------------------------------------------ reference
    def activate(self, x: np.ndarray) -> list[Activation]:
        """The firing rules of every group at ``x`` (shape (n_inputs,))."""
        self.flush()
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_inputs,):
            raise DimensionError("x", (self.n_inputs,), x.shape)
        return [
            system.activate(x[list(g.inputs)])
            for system, g in zip(self._systems, self.approximation.groups)
        ]

    def output(self, acts: list[Activation]) -> np.ndarray:
        """ŷ at the activations' input, shape (n_outputs,)."""
        y = np.zeros(self.n_outputs)
        for system, g, act in zip(self._systems, self.approximation.groups, acts):
            y[list(g.outputs)] += system.output(act)
        return y

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """ŷ(x), shape (n_outputs,)."""
        return self.output(self.activate(x))

    def adapt(self, acts: list[Activation], gain: np.ndarray, dt: float) -> None:
        """One step of θ̇_g,j = gain_j ξ_g(x) for every group, then the projection.

        Args:
            acts: Activations of the input the gain was computed at.
            gain: g_j per output, shape (n_outputs,).
            dt: Step [s].

        """
        gain = np.asarray(gain, dtype=float)
        for system, g, act in zip(self._systems, self.approximation.groups, acts):
            system.adapt(act, gain[list(g.outputs)], dt)

    def reference_output(self, x: np.ndarray) -> np.ndarray:
        """ŷ(x) from each group's full m^d basis vector: the dense reference for tests."""
        self.flush()
        x = np.asarray(x, dtype=float)
        y = np.zeros(self.n_outputs)
        for system, g in zip(self._systems, self.approximation.groups):
            y[list(g.outputs)] += system.reference_output(x[list(g.inputs)])
        return y

    # ---------------------------------------------------------------- state
    @property
    def values(self) -> np.ndarray:
        """Every consequent, one flat block (a view: writes go to the systems)."""
        self.flush()
        return self._values

    def flush(self) -> None:
        """Write the compiled kernels' cell buffers back into the consequents."""
        if np.any(self._pack[18] >= 0):
            _kernels.flush(self._pack)

    def load_values(self, values: np.ndarray) -> None:
        """Replace every consequent (e.g. a saved state), then recount the norms."""
        values = np.asarray(values, dtype=float)
        if values.shape != self._values.shape:
            raise DimensionError("values", self._values.shape, values.shape)
        self._pack[18][...] = -1  # the cell buffers are void
        self._values[...] = values
        for system in self._systems:
            system.table.recount()

    @property
    def nbytes(self) -> int:
        """Memory of the consequents [bytes]."""
        return int(self._values.nbytes)

    def norms(self) -> np.ndarray:
        """‖θ_j‖ per output over every group and rule, shape (n_outputs,).

        From the sums of squares the passes keep (no pass over the consequents).
        """
        return _output_norms(self._sumsq, self._sumsq_output, self.n_outputs)

    def extremes(self) -> tuple[np.ndarray, np.ndarray]:
        """Smallest and largest consequent per output, each shape (n_outputs,).

        The "rule" projection keeps every consequent of output j in
        [floor_j, bound_j]; an output no group feeds reads 0.
        """
        self.flush()
        low, high = np.zeros(self.n_outputs), np.zeros(self.n_outputs)
        seen = np.zeros(self.n_outputs, dtype=bool)
        for g, system in zip(self.approximation.groups, self._systems):
            outputs = list(g.outputs)
            table = system.table.values_view  # (rules, k)
            lo, hi = table.min(axis=0), table.max(axis=0)
            low[outputs] = np.where(seen[outputs], np.minimum(low[outputs], lo), lo)
            high[outputs] = np.where(seen[outputs], np.maximum(high[outputs], hi), hi)
            seen[outputs] = True
        return low, high

    def max_abs(self) -> float:
        """Max |θ| over every consequent."""
        return float(np.max(np.abs(self.values), initial=0.0))

    def reset(self) -> None:
        """Every consequent back to its start (0, or its floor where that is above 0)."""
        self._pack[18][...] = -1
        for system in self._systems:
            system.table.reset()

    def kernel_state(self) -> tuple:  # type: ignore[type-arg]
        """The packed arrays of ``_kernels`` (fields ``_kernels.PACK_FIELDS``)."""
        return self._pack

    def kernel_arrays(self) -> tuple:  # type: ignore[type-arg]
        """The same state in 7 arrays (``_kernels.unpack`` gives the packed tuple, as views)."""
        return self._arrays

    def __getstate__(self) -> dict:  # type: ignore[type-arg]
        state = self.__dict__.copy()
        del state["_pack"]  # views of the arenas: rebuilt from them, not copied apart
        return state

    def __setstate__(self, state: dict) -> None:  # type: ignore[type-arg]
        self.__dict__.update(state)
        self._pack = _views(self._arrays)

    def _make_pack(self) -> tuple:  # type: ignore[type-arg]
        groups = self.approximation.groups
        count = len(groups)
        dmax = max(len(g.inputs) for g in groups)
        kmax = max(len(g.outputs) for g in groups)
        gin = np.zeros((count, dmax), dtype=np.int64)
        gout = np.zeros((count, kmax), dtype=np.int64)
        glo, ghi, gw = (np.ones((count, dmax)) for _ in range(3))
        gsets = np.full((count, dmax), 2, dtype=np.int64)
        gstride = np.zeros((count, dmax), dtype=np.int64)
        goff = np.zeros((count, 1 << dmax), dtype=np.int64)
        gvstart = np.zeros(count, dtype=np.int64)
        gsstart = np.zeros(count, dtype=np.int64)
        v = s = 0
        for i, (g, system) in enumerate(zip(groups, self._systems)):
            d = len(g.inputs)
            rb = system.rule_base
            gin[i, :d] = g.inputs
            gout[i, : len(g.outputs)] = g.outputs
            glo[i, :d] = [p.lower for p in rb.partitions]
            ghi[i, :d] = [p.upper for p in rb.partitions]
            gw[i, :d] = [p.width for p in rb.partitions]
            gsets[i, :d] = [p.sets for p in rb.partitions]
            gstride[i, :d] = rb.strides
            goff[i, : 1 << d] = rb.corner_offsets()
            gvstart[i], gsstart[i] = v, s
            v += rb.n_rules * len(g.outputs)
            s += len(g.outputs)
        params = np.array([0.0, float(PROJECTIONS.index(self.projection))])
        return (
            gin, np.array([len(g.inputs) for g in groups], dtype=np.int64), gout,
            np.array([len(g.outputs) for g in groups], dtype=np.int64), glo, ghi, gw, gsets,
            gstride, goff, gvstart, gsstart, self._values, self._sumsq,
            np.zeros(count, dtype=np.int64), np.zeros((count, 1 << dmax)), np.zeros(dmax),
            params, np.full(count, -1, dtype=np.int64), np.zeros((count, kmax, 1 << dmax)),
            np.zeros((count, dmax), dtype=np.int64), np.zeros((count, dmax), dtype=np.int64),
            self.bound, self.floor,
        )  # fmt: skip

    # ------------------------------------------------------------- compiled
    def evaluate_and_adapt(self, x: np.ndarray, gain: np.ndarray, dt: float) -> np.ndarray:
        """ŷ(x) at the current consequents, then one step of :meth:`adapt` at x (compiled).

        Args:
            x: Input, shape (n_inputs,), finite.
            gain: g_j, shape (n_outputs,).
            dt: Step [s].

        Returns:
            ŷ(x) before the update, shape (n_outputs,) (a new array).

        """
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_inputs,) or not _kernels.locate(x, self._pack):
            acts = self.activate(x)  # the reference path raises what it raises
            y = self.output(acts)
            self.adapt(acts, gain, dt)
            return y
        _kernels.adapt(self._pack, np.asarray(gain, dtype=float), float(dt), self._y, True)
        return self._y.copy()

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        """ŷ(x) (compiled), shape (n_outputs,) (a new array)."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_inputs,) or not _kernels.locate(x, self._pack):
            return self(x)
        _kernels.output(self._pack, self._y)
        return self._y.copy()


@nb.njit(cache=True, nogil=True)
def _output_norms(  # pragma: no cover
    sumsq: np.ndarray, output: np.ndarray, n_outputs: int
) -> np.ndarray:
    """√(Σ max(sumsq, 0)) per output: ``np.bincount(output, max(sumsq, 0))``, same order."""
    out = np.zeros(n_outputs)
    for i in range(sumsq.shape[0]):
        v = sumsq[i]
        if v < 0.0:  # np.maximum(v, 0): NaN stays NaN
            v = 0.0
        out[output[i]] += v
    for j in range(n_outputs):
        out[j] = np.sqrt(out[j])
    return out


def _compact(pack: tuple) -> tuple:  # type: ignore[type-arg]
    """The 7 arrays of ``_kernels.unpack``: the fields copied into two arenas and their layout."""
    shared = _kernels.SHARED_FIELDS
    layout = np.zeros((len(pack), 4), dtype=np.int64)
    sizes = {np.dtype(np.int64): 0, np.dtype(np.float64): 0}
    for k, a in enumerate(pack):
        if k not in shared:
            kind = np.dtype(np.float64 if k in _FLOAT_FIELDS else np.int64)
            assert a.dtype == kind and a.ndim == _NDIM[k] and a.flags.c_contiguous, k
            layout[k, 0] = sizes[a.dtype]
            layout[k, 1 : 1 + a.ndim] = a.shape
            sizes[a.dtype] += a.size
    ints = np.empty(sizes[np.dtype(np.int64)], dtype=np.int64)
    floats = np.empty(sizes[np.dtype(np.float64)])
    for k, a in enumerate(pack):
        if k not in shared:
            arena = ints if a.dtype == np.int64 else floats
            arena[layout[k, 0] : layout[k, 0] + a.size] = a.ravel()
    return (ints, floats, layout, *(pack[k] for k in shared))


def _views(arrays: tuple) -> tuple:  # type: ignore[type-arg]
    """The packed tuple of ``_kernels`` over the arenas of :func:`_compact` (the same memory)."""
    ints, floats, layout = arrays[:3]
    shared = dict(zip(_kernels.SHARED_FIELDS, arrays[3:]))
    pack = []
    for k in range(layout.shape[0]):
        if k in shared:
            pack.append(shared[k])
            continue
        arena = floats if k in _FLOAT_FIELDS else ints
        dims = tuple(int(d) for d in layout[k, 1 : 1 + _NDIM[k]])
        o = int(layout[k, 0])
        pack.append(arena[o : o + int(np.prod(dims))].reshape(dims))
    return tuple(pack)


#: Fields of the float64 arena (the others, not shared, are int64).
_FLOAT_FIELDS = (4, 5, 6, 15, 16, 17, 19)
#: Dimensions of each field, as ``_kernels.unpack`` views them.
_NDIM = (2, 1, 2, 1, 2, 2, 2, 2, 2, 2, 1, 1, 1, 1, 1, 2, 1, 1, 1, 3, 2, 2, 1, 1)
