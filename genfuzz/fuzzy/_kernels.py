"""Compiled kernels of the fuzzy approximators (numba, cached on disk).

The plain numpy code of :mod:`genfuzz.fuzzy` is the reference; these kernels
compute the same numbers (tested equal to 1e-12) without Python overhead and
without allocating. They work on the packed arrays of
:meth:`FuzzyApproximator.kernel_state`, a tuple (see :data:`PACK_FIELDS`):

- per group g, padded to the largest group: input indices ``gin[g, :d_g]``,
  output indices ``gout[g, :k_g]``, the partitions' lower / upper ends and
  widths, set counts and rule-id strides, and the rule-id offsets of the 2^d
  corners of a cell ``goff[g, :2^d_g]`` (bit i of the corner: input i takes
  its upper set, the order of :meth:`RuleBase.active`);
- the consequents of every group in one flat float64 array, group g's block
  rule-major from ``gvstart[g]``: θ of rule r, output o at
  ``gvstart[g] + r k_g + o``;
- Σθ² per group and output from ``gsstart[g]`` (for the ball projection);
- scratch written by :func:`locate`: the base rule of each group's cell and
  the ξ of its corners, kept for the passes after it;
- the consequents of each group's current cell, gathered output-major into
  ``buf`` (:func:`enter`), which the passes stream over.

Every step touches 2^d_g × k_g consequents per group and nothing else: no
rule is ever created on the step (storage is allocated up front).
"""

from __future__ import annotations

import numba as nb
import numpy as np

_jit = nb.njit(cache=True, nogil=True)
# The sums over the firing rules may be reassociated (vectorised); no
# assumption about NaN or inf (bounds and gains may be inf).
_jit_sum = nb.njit(cache=True, nogil=True, fastmath={"reassoc", "contract", "nsz", "arcp"})

#: Projection codes, in the order of ``PROJECTIONS``.
RULE, BALL = 0, 1

#: Names of the fields of a packed approximator, in order.
PACK_FIELDS = (
    "gin", "gd", "gout", "gk", "glo", "ghi", "gw", "gsets", "gstride", "goff",
    "gvstart", "gsstart", "values", "sumsq", "cbase", "cxi", "t", "params", "cached", "buf",
    "ck", "cached_k", "obound", "ofloor",
)  # fmt: skip

#: Fields shared with the fuzzy systems (their own arrays); the others live in two
#: arenas, one int64 and one float64 (:func:`unpack`).
SHARED_FIELDS = (12, 13, 22, 23)


@nb.njit(cache=True, nogil=True, inline="always")
def _view(arena: np.ndarray, layout: np.ndarray, k: int) -> np.ndarray:  # pragma: no cover
    """Field k (1-D) of an arena: ``layout[k]`` = offset, length."""
    o = layout[k, 0]
    return arena[o : o + layout[k, 1]]


@nb.njit(cache=True, nogil=True, inline="always")
def _view2(arena: np.ndarray, layout: np.ndarray, k: int) -> np.ndarray:  # pragma: no cover
    """Field k (2-D, C order) of an arena: ``layout[k]`` = offset, rows, columns."""
    o, a, b = layout[k, 0], layout[k, 1], layout[k, 2]
    return arena[o : o + a * b].reshape((a, b))


@nb.njit(cache=True, nogil=True, inline="always")
def _view3(arena: np.ndarray, layout: np.ndarray, k: int) -> np.ndarray:  # pragma: no cover
    """Field k (3-D, C order) of an arena: ``layout[k]`` = offset and the three lengths."""
    o, a, b, c = layout[k, 0], layout[k, 1], layout[k, 2], layout[k, 3]
    return arena[o : o + a * b * c].reshape((a, b, c))


@nb.njit(cache=True, nogil=True, inline="always")
def unpack(c: tuple) -> tuple:  # type: ignore[type-arg] # pragma: no cover - compiled
    """The packed tuple (:data:`PACK_FIELDS`) of a compact one, as views (nothing copied).

    ``c`` = (int64 arena, float64 arena, layout (24, 4), values, sumsq, obound,
    ofloor), from ``FuzzyApproximator.kernel_arrays()``: 7 arrays cross the
    call instead of 24 (numba unboxes every array of every call, ~0.1 µs each).
    """
    ia, fa, lay = c[0], c[1], c[2]
    return (
        _view2(ia, lay, 0), _view(ia, lay, 1), _view2(ia, lay, 2), _view(ia, lay, 3),
        _view2(fa, lay, 4), _view2(fa, lay, 5), _view2(fa, lay, 6), _view2(ia, lay, 7),
        _view2(ia, lay, 8), _view2(ia, lay, 9), _view(ia, lay, 10), _view(ia, lay, 11),
        c[3], c[4], _view(ia, lay, 14), _view2(fa, lay, 15), _view(fa, lay, 16),
        _view(fa, lay, 17), _view(ia, lay, 18), _view3(fa, lay, 19), _view2(ia, lay, 20),
        _view2(ia, lay, 21), c[5], c[6],
    )  # fmt: skip


@_jit
def locate(x: np.ndarray, pack: tuple) -> bool:  # type: ignore[type-arg]
    """Cell and ξ of every group at input ``x``; False if an input it reads is not finite.

    Same arithmetic as :meth:`TriangularPartition.active` and
    :meth:`RuleBase.active`. Writes ``cbase`` and ``cxi``, and makes ``buf``
    hold the consequents of each group's cell (:func:`enter`).
    """
    gin, gd, glo, ghi, gw = pack[0], pack[1], pack[4], pack[5], pack[6]
    gsets, gstride, cbase, cxi, t = pack[7], pack[8], pack[14], pack[15], pack[16]
    for g in range(gd.shape[0]):  # every input first: nothing changes if one is not finite
        for i in range(gd[g]):
            if not np.isfinite(x[gin[g, i]]):
                return False
    for g in range(gd.shape[0]):
        d = gd[g]
        base = 0
        for i in range(d):
            lo = glo[g, i]
            u = (min(max(x[gin[g, i]], lo), ghi[g, i]) - lo) / gw[g, i]
            k = min(int(u), gsets[g, i] - 2)
            t[i] = u - k
            pack[20][g, i] = k
            base += k * gstride[g, i]
        cbase[g] = base
        cxi[g, 0] = 1.0
        m = 1
        for i in range(d):
            ti = t[i]
            for c in range(m):
                v = cxi[g, c]
                cxi[g, c] = v * (1.0 - ti)
                cxi[g, c + m] = v * ti
            m *= 2
        enter(pack, g, base)
    return True


@_jit
def enter(pack: tuple, g: int, base: int) -> None:  # type: ignore[type-arg]
    """Make ``buf[g]`` hold the consequents of the cell at ``base`` (output-major).

    The consequents of the cell a group is in live in ``buf[g, o, c]`` (output
    o, corner c: contiguous, so the passes over them vectorise); the flat
    ``values`` hold every other rule. Leaving a cell writes its corners back
    first, so neighbouring cells, which share corners, always agree. A move to
    the neighbouring cell along one input (the usual change at 1 kHz) keeps
    the half of the corners both cells share in the buffer: 2^(d−1) k reads
    and writes of ``values``; any other change 2^d k; staying, nothing.
    """
    cached, ck, cached_k = pack[18], pack[20], pack[21]
    if cached[g] == base:
        return
    gd, gk, goff, gvstart, values, buf = pack[1], pack[3], pack[9], pack[10], pack[12], pack[19]
    d = gd[g]
    k = gk[g]
    start = gvstart[g]
    nc = 1 << d
    axis = -1
    if cached[g] >= 0:
        for i in range(d):
            step = ck[g, i] - cached_k[g, i]
            if step != 0:
                if axis >= 0 or abs(step) != 1:
                    axis = -2  # more than one input moved: the general path
                    break
                axis = i
    if axis >= 0:
        b = 1 << axis
        up = ck[g, axis] > cached_k[g, axis]
        old = cached[g]
        for c in range(nc):  # the old cell's own corners go back
            if ((c & b) == 0) == up:
                row = start + (old + goff[g, c]) * k
                for o in range(k):
                    values[row + o] = buf[g, o, c]
        for c in range(nc):  # the shared ones move within the buffer
            if (c & b) == 0:
                src, dst = (c | b, c) if up else (c, c | b)
                for o in range(k):
                    buf[g, o, dst] = buf[g, o, src]
        for c in range(nc):  # the new cell's own corners come in
            if ((c & b) != 0) == up:
                row = start + (base + goff[g, c]) * k
                for o in range(k):
                    buf[g, o, c] = values[row + o]
    else:
        if cached[g] >= 0:
            leave(pack, g)
        for c in range(nc):
            row = start + (base + goff[g, c]) * k
            for o in range(k):
                buf[g, o, c] = values[row + o]
    cached[g] = base
    for i in range(d):
        cached_k[g, i] = ck[g, i]


@_jit
def leave(pack: tuple, g: int) -> None:  # type: ignore[type-arg]
    """Write ``buf[g]`` back to ``values`` and forget the cell (no-op if none)."""
    cached = pack[18]
    base = cached[g]
    if base < 0:
        return
    gd, gk, goff, gvstart, values, buf = pack[1], pack[3], pack[9], pack[10], pack[12], pack[19]
    k = gk[g]
    start = gvstart[g]
    for c in range(1 << gd[g]):
        row = start + (base + goff[g, c]) * k
        for o in range(k):
            values[row + o] = buf[g, o, c]
    cached[g] = -1


@_jit
def flush(pack: tuple) -> None:  # type: ignore[type-arg]
    """Write every group's cell back: ``values`` then holds every consequent."""
    for g in range(pack[1].shape[0]):
        leave(pack, g)


@_jit_sum
def output(pack: tuple, y: np.ndarray) -> None:  # type: ignore[type-arg]
    """Y = Σ_g Θ_gᵀ ξ_g at the cells of :func:`locate`, shape (n_outputs,)."""
    gd, gout, gk, cxi, buf = pack[1], pack[2], pack[3], pack[15], pack[19]
    for j in range(y.shape[0]):
        y[j] = 0.0
    for g in range(gd.shape[0]):
        nc = 1 << gd[g]
        for o in range(gk[g]):
            acc = 0.0
            for c in range(nc):
                acc += cxi[g, c] * buf[g, o, c]
            y[gout[g, o]] += acc


@_jit
def norms_into(pack: tuple, out: np.ndarray) -> None:  # type: ignore[type-arg]
    """‖θ_j‖ per output into ``out`` (n_outputs,), from the sums of squares the passes keep."""
    gd, gout, gk, gsstart, sumsq = pack[1], pack[2], pack[3], pack[11], pack[13]
    for j in range(out.shape[0]):
        out[j] = 0.0
    for g in range(gd.shape[0]):
        for o in range(gk[g]):
            out[gout[g, o]] += max(sumsq[gsstart[g] + o], 0.0)
    for j in range(out.shape[0]):
        out[j] = np.sqrt(out[j])


@_jit_sum
def adapt(
    pack: tuple,  # type: ignore[type-arg]
    gain: np.ndarray,
    dt: float,
    y: np.ndarray,
    with_output: bool,
) -> None:
    """θ_g,o += ξ_g dt gain[out], projected; with ``with_output`` also y = Θᵀξ before it.

    One pass over the firing consequents of every group: the fused
    evaluate-and-adapt of F̂ (its gain γ_f s is known before F̂), or the
    update of M̂ after its output (gain −γ_m s aᵀ).
    """
    gd, gout, gk, gsstart = pack[1], pack[2], pack[3], pack[11]
    sumsq, cxi, params, buf, obound = pack[13], pack[15], pack[17], pack[19], pack[22]
    ofloor = pack[23]
    rule = params[1] == RULE
    if with_output:
        for j in range(y.shape[0]):
            y[j] = 0.0
    over = False
    for g in range(gd.shape[0]):
        nc = 1 << gd[g]
        for o in range(gk[g]):
            out = gout[g, o]
            bound = obound[out]
            floor = ofloor[out]
            wg = gain[out] * dt
            ya = 0.0
            aa = 0.0
            if rule:
                for c in range(nc):
                    w = cxi[g, c]
                    old = buf[g, o, c]
                    ya += w * old
                    new = min(max(old + w * wg, floor), bound)
                    buf[g, o, c] = new
                    aa += (new - old) * (new + old)
            else:
                for c in range(nc):
                    w = cxi[g, c]
                    old = buf[g, o, c]
                    ya += w * old
                    new = old + w * wg
                    buf[g, o, c] = new
                    aa += (new - old) * (new + old)
            if with_output:
                y[out] += ya
            s = sumsq[gsstart[g] + o] + aa
            sumsq[gsstart[g] + o] = s
            if s > bound * bound:
                over = True
    if over and not rule:
        project_ball(pack)


@_jit
def project_ball(pack: tuple) -> None:  # type: ignore[type-arg]
    """Scale every group output with ‖θ_g,o‖ > bound back onto the ball (all its rules)."""
    gd, gout, gk, gsets, gvstart, gsstart = pack[1], pack[2], pack[3], pack[7], pack[10], pack[11]
    values, sumsq, cached, obound = pack[12], pack[13], pack[18], pack[22]
    for g in range(gd.shape[0]):
        base = cached[g]
        leave(pack, g)
        k = gk[g]
        rules = 1
        for i in range(gd[g]):
            rules *= gsets[g, i]
        start = gvstart[g]
        for o in range(k):
            bound = obound[gout[g, o]]
            s = 0.0
            for r in range(rules):
                v = values[start + r * k + o]
                s += v * v
            norm = np.sqrt(s)
            if norm > bound:
                scale = bound / norm
                for r in range(rules):
                    values[start + r * k + o] *= scale
                s = bound * bound
            sumsq[gsstart[g] + o] = s
        if base >= 0:
            enter(pack, g, base)
