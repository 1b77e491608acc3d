"""Compiled kernels of the fuzzy systems (numba, cached on disk).

The plain numpy code of :mod:`genfuzz.fuzzy` is the reference; these kernels
compute the same numbers (tested equal to 1e-12) without Python overhead or
per-call allocation. Layout they work on:

- the firing cell of an input: ``base`` (the rule id of its lowest corner)
  and the 2^d corners ``base + offsets[c]``, with ``offsets`` precomputed in
  the order of :meth:`RuleBase.active` (bit i of c: input i takes its upper
  set);
- ``cell``: int64 array of 1 + 2^d entries, ``cell[0]`` the base of the cell
  whose consequent rows are ``cell[1:]`` (−1: none yet);
- consequents rule-major, ``values[row, j]``, shape (capacity, n_out);
- the sparse index: an open-addressing hash table (linear probing, power-of-two
  size) of rule id → row, ``hkeys`` (−1 marks an empty slot) and ``hrows``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

_jit = nb.njit(cache=True, nogil=True)
# The sums over the firing rules may be reassociated (vectorised); no
# assumption about NaN or inf (bounds and gains may be inf).
_jit_sum = nb.njit(cache=True, nogil=True, fastmath={"reassoc", "contract", "nsz", "arcp"})

#: Projection codes of the kernels, in the order of ``PROJECTIONS``.
RULE, BALL = 0, 1

_GOLDEN = np.int64(-7046029254386353131)  # 0x9E3779B97F4A7C15 as int64


@_jit
def _slot(key: int, mask: int) -> int:
    h = key * _GOLDEN  # wraps (Fibonacci hashing)
    return (h ^ (h >> 29)) & mask  # type: ignore[return-value]


@_jit
def hash_lookup(hkeys: np.ndarray, hrows: np.ndarray, key: int) -> int:
    """Row of rule ``key``, or −1 if it is not stored."""
    mask = hkeys.shape[0] - 1
    i = _slot(key, mask)
    while True:
        k = hkeys[i]
        if k == key:
            return hrows[i]
        if k == -1:
            return -1
        i = (i + 1) & mask


@_jit
def hash_lookup_many(hkeys: np.ndarray, hrows: np.ndarray, ids: np.ndarray, out: np.ndarray) -> int:
    """``out[i]`` = row of ``ids[i]`` or −1; returns how many are missing."""
    missing = 0
    for i in range(ids.shape[0]):
        r = hash_lookup(hkeys, hrows, ids[i])
        out[i] = r
        if r < 0:
            missing += 1
    return missing


@_jit
def hash_insert_many(
    hkeys: np.ndarray, hrows: np.ndarray, ids: np.ndarray, rows: np.ndarray
) -> None:
    """Insert rule ids (not yet stored) with their rows."""
    mask = hkeys.shape[0] - 1
    for n in range(ids.shape[0]):
        key = ids[n]
        i = _slot(key, mask)
        while hkeys[i] != -1:
            i = (i + 1) & mask
        hkeys[i] = key
        hrows[i] = rows[n]


@_jit
def locate(x: np.ndarray, geom: np.ndarray, igeom: np.ndarray, t: np.ndarray) -> int:
    """Base rule id of the cell of ``x`` and the weights t_i; −1 if x is not finite.

    ``geom`` rows: lower, upper, width (d,); ``igeom`` rows: sets, strides (d,).
    Same arithmetic as :meth:`TriangularPartition.active`.
    """
    base = 0
    for i in range(x.shape[0]):
        xi = x[i]
        if not np.isfinite(xi):
            return -1
        lo = geom[0, i]
        u = (min(max(xi, lo), geom[1, i]) - lo) / geom[2, i]
        k = min(int(u), igeom[0, i] - 2)
        t[i] = u - k
        base += k * igeom[1, i]
    return base


@_jit
def basis(t: np.ndarray, xi: np.ndarray) -> None:
    """ξ of the 2^d corners from the weights t, in the order of ``RuleBase.active``."""
    xi[0] = 1.0
    m = 1
    for i in range(t.shape[0]):
        ti = t[i]
        for c in range(m):
            v = xi[c]
            xi[c] = v * (1.0 - ti)
            xi[c + m] = v * ti
        m *= 2


@_jit
def resolve(
    base: int,
    offsets: np.ndarray,
    cell: np.ndarray,
    runs: np.ndarray,
    dense: bool,
    visited: np.ndarray,
    hkeys: np.ndarray,
    hrows: np.ndarray,
    cache: np.ndarray,
    cache_runs: np.ndarray,
) -> bool:
    """Make ``cell`` hold the rows of the cell at ``base``; False if a rule is new.

    Sparse tables keep the rows of the last cells in ``cache`` (K, 1 + 2^d)
    and ``cache_runs`` (K, 2^d + 2), so that coming back to a recent cell
    costs a copy, not 2^d hash lookups. A new rule must be created (and
    initialised) by ``ConsequentTable.rows`` in Python; then ``cell`` is
    filled there (``FuzzySystem.fill_cell``).
    """
    if cell[0] == base:
        return True
    nc = offsets.shape[0]
    if not dense:
        for k in range(cache.shape[0]):
            if cache[k, 0] == base:
                for c in range(nc + 1):
                    cell[c] = cache[k, c]
                for c in range(nc + 2):
                    runs[c] = cache_runs[k, c]
                return True
    cell[0] = -1
    for c in range(nc):
        rid = base + offsets[c]
        if dense:
            if not visited[rid]:
                return False
            row = rid
        else:
            row = hash_lookup(hkeys, hrows, rid)
            if row < 0:
                return False
        cell[1 + c] = row
    make_runs(cell, runs)
    cell[0] = base
    if not dense:
        remember(cell, runs, cache, cache_runs)
    return True


@_jit
def remember(cell: np.ndarray, runs: np.ndarray, cache: np.ndarray, cache_runs: np.ndarray) -> None:
    """Put the cell into the cache, replacing the oldest entry."""
    k_max = cache.shape[0]
    for k in range(k_max - 1, 0, -1):  # shift: entry 0 is the newest
        for c in range(cache.shape[1]):
            cache[k, c] = cache[k - 1, c]
        for c in range(cache_runs.shape[1]):
            cache_runs[k, c] = cache_runs[k - 1, c]
    for c in range(cache.shape[1]):
        cache[0, c] = cell[c]
    for c in range(cache_runs.shape[1]):
        cache_runs[0, c] = runs[c]


@_jit
def make_runs(cell: np.ndarray, runs: np.ndarray) -> None:
    """Split the corner rows ``cell[1:]`` into runs of consecutive rows.

    ``runs[0]`` = R, ``runs[1:R + 1]`` the first corner of each run and
    ``runs[R + 1]`` = 2^d; shape (2^d + 2,).
    """
    nc = cell.shape[0] - 1
    count = 0
    for c in range(nc):
        if c == 0 or cell[1 + c] != cell[c] + 1:
            count += 1
            runs[count] = c
    runs[0] = count
    runs[count + 1] = nc


@_jit_sum
def output(
    cell: np.ndarray,
    runs: np.ndarray,
    xi: np.ndarray,
    values: np.ndarray,
    dense: bool,
    y: np.ndarray,
) -> None:
    """Y = Θᵀ ξ over the corner rows ``cell[1:]``, shape (n_out,)."""
    if dense:  # rule-major values[row, j]
        n_out = values.shape[1]
        for j in range(n_out):
            y[j] = 0.0
        for c in range(xi.shape[0]):
            r = cell[1 + c]
            w = xi[c]
            for j in range(n_out):
                y[j] += w * values[r, j]
        return
    n_out = values.shape[0]  # output-major values[j, row], runs of rows
    flat = values.reshape(-1)
    cap = np.uint64(values.shape[1])
    for j in range(n_out):
        base = np.uint64(j) * cap
        acc = 0.0
        for k in range(runs[0]):
            c0, c1 = runs[1 + k], runs[2 + k]
            r0 = base + np.uint64(cell[1 + c0])  # unsigned: no wraparound, vectorised
            u0 = np.uint64(c0)
            for i in range(np.uint64(c1 - c0)):
                acc += xi[u0 + i] * flat[r0 + i]
        y[j] = acc


@_jit
def project_ball(
    values: np.ndarray, dense: bool, n_rows: int, bound: float, sumsq: np.ndarray
) -> None:
    """Scale every output j with ‖θ_j‖ > bound back onto the ball (rows < n_rows)."""
    n_out = sumsq.shape[0]
    for j in range(n_out):
        sumsq[j] = 0.0
    for r in range(n_rows):
        for j in range(n_out):
            v = values[r, j] if dense else values[j, r]
            sumsq[j] += v * v
    for j in range(n_out):
        norm = np.sqrt(sumsq[j])
        if norm > bound:
            scale = bound / norm
            for r in range(n_rows):
                if dense:
                    values[r, j] *= scale
                else:
                    values[j, r] *= scale
            sumsq[j] = bound * bound


@_jit_sum
def adapt(
    cell: np.ndarray,
    runs: np.ndarray,
    xi: np.ndarray,
    values: np.ndarray,
    dense: bool,
    gain: np.ndarray,
    dt: float,
    bound: float,
    projection: int,
    sumsq: np.ndarray,
    n_rows: int,
    y: np.ndarray,
    acc: np.ndarray,
    with_output: bool,
) -> None:
    """θ_r += (ξ_r dt) g, projected; with ``with_output``, also y = Θᵀξ before it.

    ``acc`` is scratch of shape (n_out,). One pass over the corner rows: the
    fused evaluate-and-adapt of F̂ (its gain γ_f s is known before F̂).
    """
    rule = projection == RULE
    if dense:  # rule-major values[row, j]
        n_out = values.shape[1]
        for j in range(n_out):
            acc[j] = 0.0
            if with_output:
                y[j] = 0.0
        for c in range(xi.shape[0]):
            r = cell[1 + c]
            w = xi[c]
            wd = w * dt
            if with_output:
                for j in range(n_out):
                    y[j] += w * values[r, j]
            for j in range(n_out):
                old = values[r, j]
                new = old + wd * gain[j]
                if rule:
                    new = min(max(new, -bound), bound)
                values[r, j] = new
                acc[j] += new * new - old * old
    else:  # output-major values[j, row]: contiguous runs of rows
        n_out = values.shape[0]
        flat = values.reshape(-1)
        cap = np.uint64(values.shape[1])
        for j in range(n_out):
            base = np.uint64(j) * cap
            g = gain[j]
            ya = 0.0
            aa = 0.0
            for k in range(runs[0]):
                c0, c1 = runs[1 + k], runs[2 + k]
                r0 = base + np.uint64(cell[1 + c0])  # unsigned: no wraparound, vectorised
                u0 = np.uint64(c0)
                if rule:
                    for i in range(np.uint64(c1 - c0)):
                        w = xi[u0 + i]
                        old = flat[r0 + i]
                        ya += w * old
                        new = min(max(old + (w * dt) * g, -bound), bound)
                        flat[r0 + i] = new
                        aa += new * new - old * old
                else:
                    for i in range(np.uint64(c1 - c0)):
                        w = xi[u0 + i]
                        old = flat[r0 + i]
                        ya += w * old
                        new = old + (w * dt) * g
                        flat[r0 + i] = new
                        aa += new * new - old * old
            if with_output:
                y[j] = ya
            acc[j] = aa
    over = False
    b2 = bound * bound
    for j in range(sumsq.shape[0]):
        sumsq[j] += acc[j]
        if sumsq[j] > b2:
            over = True
    if projection == BALL and over:
        project_ball(values, dense, n_rows, bound, sumsq)


@_jit
def locate_and_resolve(
    x: np.ndarray,
    geom: np.ndarray,
    igeom: np.ndarray,
    offsets: np.ndarray,
    cell: np.ndarray,
    runs: np.ndarray,
    t: np.ndarray,
    xi: np.ndarray,
    dense: bool,
    visited: np.ndarray,
    hkeys: np.ndarray,
    hrows: np.ndarray,
    cache: np.ndarray,
    cache_runs: np.ndarray,
) -> int:
    """Cell of ``x`` and its ξ, with the rows of its corners in ``cell``.

    Returns 0 if all its rules are stored, base + 1 (> 0) if the cell at
    ``base`` has a rule never fired (create it in Python), −1 if x is not finite.
    """
    base = locate(x, geom, igeom, t)
    if base < 0:
        return -1
    if not resolve(base, offsets, cell, runs, dense, visited, hkeys, hrows, cache, cache_runs):
        return base + 1
    basis(t, xi)
    return 0
