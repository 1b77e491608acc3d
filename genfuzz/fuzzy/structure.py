r"""How the inputs and outputs of an approximator are grouped into fuzzy systems.

The paper's approximators are single tensor-product systems: each f̂_i is one
fuzzy system over all 2n inputs (q, q̇), each m̂_ij one over all n inputs q.
Their rule count grows as m^(2n) and m^n: 3^14 ≈ 4.8 M rules per f̂_i at
n = 7, 3^40 ≈ 1.2·10^19 at n = 20. A :class:`Structure` generalises this:
an approximator ŷ(x) is a sum of :class:`Group` systems, each over a subset
of the inputs and feeding a subset of the outputs,

.. math::

    \hat y_j(x) = \sum_{g \,:\, j \in O_g} \theta_{g,j}^\top \xi_g(x_{I_g})

With one group over every input and output this is exactly the paper's
system (2)–(4). The gradient of ½ sᵀs with respect to θ_g,j is still
s_j ξ_g, so the adaptive laws (26)–(27) apply group by group unchanged.

Named structures (:data:`STRUCTURES`), built from the joint count and the
kinematic tree (the parent of each joint), never from a robot model:

- ``"full"``: the paper's, one group over every input.
- ``"local"``: one group per joint i, over the joints of its neighbourhood in
  the kinematic tree (tree distance ≤ r): f̂_i over (q, q̇) of those joints,
  m̂_ij for j in the neighbourhood over their q; m̂_ij = 0 beyond it. Rules per
  group are m^(2|N_i|), so the count grows linearly in n for a fixed r.
- ``"auto"``: ``"full"`` while it fits the memory budget and the step budget
  (:data:`STEP_BUDGET` rule-output products per step: up to 6 joints), else
  ``"local"`` with the largest radius that fits both. docs/design.md gives
  the measurements.

Everything here is counted with Python integers before any array exists, so a
structure that would not fit is refused before it is allocated.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..exceptions import ConfigError, MemoryBudgetError

#: Structure names, as ``structure=`` and ``--structure`` take them.
STRUCTURES = ("auto", "full", "local")

#: Bytes per consequent (float64).
BYTES_PER_CONSEQUENT = 8

#: Default memory budget of one controller's consequents [bytes] (1 GiB).
DEFAULT_MEMORY_BUDGET = 1 << 30

#: Largest rule-output products evaluated per step that ``"auto"`` accepts:
#: the paper's full F̂ and M̂ of a 6-joint arm (2^12 · 6 + 2^6 · 36). The full
#: structure of a 7-joint arm (120 960) misses a 1 kHz deadline: a change of
#: cell moves 2^13 · 7 consequents through a 256 MB table, and on a Panda
#: p99.9 was 1.0–1.1 ms with 11–32 steps over 1 ms in 20 s, against
#: 0.40–0.45 ms and better tracking with ``"local"`` (r = 2); docs/design.md.
STEP_BUDGET = (1 << 12) * 6 + (1 << 6) * 36


@dataclass(frozen=True)
class Group:
    """One fuzzy system of a structure: which inputs it reads, which outputs it feeds.

    Attributes:
        inputs: Indices into the approximator's input vector, sorted, shape (d,).
        outputs: Indices into its output vector, sorted, shape (k,).

    """

    inputs: tuple[int, ...]
    outputs: tuple[int, ...]

    def n_rules(self, sets: int) -> int:
        """Rules of this group: sets^d (a Python int, never overflows)."""
        return int(sets) ** len(self.inputs)

    def n_active(self) -> int:
        """Rules that fire at any input: 2^d."""
        return 1 << len(self.inputs)


@dataclass(frozen=True)
class Approximation:
    """The groups of one approximator (F̂ or M̂) and its counts.

    Attributes:
        n_inputs: Length of the input vector.
        n_outputs: Length of the output vector.
        groups: The fuzzy systems, each output covered by at least one.
        sets: Triangular sets per input.

    """

    n_inputs: int
    n_outputs: int
    groups: tuple[Group, ...]
    sets: int = 3

    @property
    def n_rules(self) -> int:
        """Rules over all groups."""
        return sum(g.n_rules(self.sets) for g in self.groups)

    @property
    def n_consequents(self) -> int:
        """Stored consequents: Σ_g rules_g × outputs_g."""
        return sum(g.n_rules(self.sets) * len(g.outputs) for g in self.groups)

    @property
    def step_work(self) -> int:
        """Rule-output products evaluated per step: Σ_g 2^d_g × outputs_g."""
        return sum(g.n_active() * len(g.outputs) for g in self.groups)

    @property
    def nbytes(self) -> int:
        """Memory of the consequents [bytes]."""
        return self.n_consequents * BYTES_PER_CONSEQUENT


@dataclass(frozen=True)
class Structure:
    """The structure of F̂(q, q̇) and M̂(q) for an n-joint arm.

    Attributes:
        name: ``"full"`` or ``"local"``.
        n: Number of joints.
        f: F̂: inputs (q, q̇) of length 2n, outputs n.
        m: M̂: inputs q of length n, outputs n·n (row-major M̂_ij).
        radius: Tree distance of the neighbourhoods (``"local"``; None for ``"full"``).

    """

    name: str
    n: int
    f: Approximation
    m: Approximation
    radius: int | None = None

    @property
    def n_rules(self) -> int:
        """Rules of F̂ and M̂ together."""
        return self.f.n_rules + self.m.n_rules

    @property
    def nbytes(self) -> int:
        """Memory of all consequents [bytes]."""
        return self.f.nbytes + self.m.nbytes

    @property
    def step_work(self) -> int:
        """Rule-output products per step, F̂ and M̂."""
        return self.f.step_work + self.m.step_work

    @property
    def label(self) -> str:
        """``full`` or ``local (r = 2)``."""
        return self.name if self.radius is None else f"{self.name} (r = {self.radius})"

    def describe(self) -> list[str]:
        """Lines for ``genfuzz info``: groups, rules, firing rules and memory."""
        lines = [
            f"structure {self.label}: {self.n_rules:,} rules, "
            f"{_bytes(self.nbytes)} of consequents, {self.step_work:,} rule-outputs per step"
        ]
        for label, approx in (("F̂(q, q̇)", self.f), ("M̂(q)", self.m)):
            sizes = sorted({len(g.inputs) for g in approx.groups})
            lines.append(
                f"  {label}: {len(approx.groups)} system(s) over "
                f"{'/'.join(str(s) for s in sizes)} inputs, {approx.n_rules:,} rules, "
                f"{sum(g.n_active() for g in approx.groups):,} fire per step, "
                f"{_bytes(approx.nbytes)}"
            )
        return lines

    def check_budget(self, budget: int, source: str = "controller") -> None:
        """Refuse a structure whose consequents exceed ``budget`` bytes.

        Raises:
            MemoryBudgetError: It would not fit; the message names the joint
                count, the rule count and what to do.

        """
        if self.nbytes > budget:
            raise MemoryBudgetError(
                f"{source}: the {self.label} structure for n = {self.n} joints has "
                f"{self.n_rules:.3g} rules ({_bytes(self.nbytes)} of consequents), over the "
                f"memory budget of {_bytes(budget)}; use structure 'local' or 'auto' "
                "(--structure), raise the budget (--memory-budget), or control fewer "
                "joints (--joints)"
            )


def chain_parents(n: int) -> tuple[int, ...]:
    """Parents of a serial chain of n joints: (−1, 0, 1, …, n − 2)."""
    return tuple(range(-1, n - 1))


def full(n: int, sets: int = 3) -> Structure:
    """The paper's structure: one system over every input for F̂ and for M̂."""
    n = _joints(n)
    return Structure(
        "full",
        n,
        Approximation(2 * n, n, (Group(tuple(range(2 * n)), tuple(range(n))),), sets),
        Approximation(n, n * n, (Group(tuple(range(n)), tuple(range(n * n))),), sets),
    )


def neighbourhoods(parents: Sequence[int], radius: int) -> list[tuple[int, ...]]:
    """Joints within tree distance ``radius`` of each joint, sorted, one tuple per joint."""
    n = len(parents)
    adjacent: list[set[int]] = [set() for _ in range(n)]
    for j, p in enumerate(parents):
        if p >= 0:
            adjacent[j].add(p)
            adjacent[p].add(j)
    out = []
    for i in range(n):
        seen = {i}
        frontier = {i}
        for _ in range(radius):
            frontier = {k for j in frontier for k in adjacent[j]} - seen
            seen |= frontier
        out.append(tuple(sorted(seen)))
    return out


def local(parents: Sequence[int], radius: int = 1, sets: int = 3) -> Structure:
    """One system per joint over its tree neighbourhood (see the module docstring)."""
    parents = _parents(parents)
    n = len(parents)
    if isinstance(radius, bool) or not isinstance(radius, int) or radius < 0:
        raise ConfigError("radius", radius, "must be an integer >= 0")
    hoods = neighbourhoods(parents, radius)
    f_groups = tuple(Group(h + tuple(n + j for j in h), (i,)) for i, h in enumerate(hoods))
    m_groups = tuple(Group(h, tuple(i * n + j for j in h)) for i, h in enumerate(hoods))
    return Structure(
        "local",
        n,
        Approximation(2 * n, n, f_groups, sets),
        Approximation(n, n * n, m_groups, sets),
        radius=radius,
    )


def build(
    name: str,
    parents: Sequence[int],
    *,
    sets: int = 3,
    memory_budget: int | None = None,
    radius: int | None = None,
    step_budget: int = STEP_BUDGET,
    source: str = "controller",
) -> Structure:
    """The structure ``name`` for joints with these ``parents`` (−1: the base).

    ``"auto"`` takes ``"full"`` if it fits ``memory_budget`` and
    ``step_budget``, else ``"local"`` with the largest radius (≤ n) that
    fits both (at least 0: one joint per group). An explicit ``radius``
    fixes the radius of ``"local"``.

    Raises:
        ConfigError: Unknown name, bad parents or radius.
        MemoryBudgetError: The structure does not fit ``memory_budget``.

    """
    if name not in STRUCTURES:
        raise ConfigError(
            "structure",
            name,
            "is unknown",
            message=f"unknown structure {name!r}; structures: {', '.join(STRUCTURES)}",
        )
    parents = _parents(parents)
    n = len(parents)
    budget = DEFAULT_MEMORY_BUDGET if memory_budget is None else _budget(memory_budget)
    if name == "full":
        chosen = full(n, sets)
    elif name == "local" and radius is not None:
        chosen = local(parents, radius, sets)
    else:
        chosen = full(n, sets)
        if name == "local" or not _fits(chosen, budget, step_budget):
            chosen = local(parents, 0, sets)
            for r in range(1, n):
                candidate = local(parents, r, sets)
                if not _fits(candidate, budget, step_budget):
                    break
                chosen = candidate
                if candidate.f.groups[0].inputs == tuple(range(2 * n)):
                    break  # every neighbourhood is the whole arm
    chosen.check_budget(budget, source)
    return chosen


def _fits(structure: Structure, budget: int, step_budget: int) -> bool:
    return structure.nbytes <= budget and structure.step_work <= step_budget


def _joints(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError("n", n, "must be a positive integer")
    return n


def _parents(parents: Sequence[int]) -> tuple[int, ...]:
    out = tuple(int(p) for p in parents)
    if not out:
        raise ConfigError("parents", out, "must name at least one joint")
    for j, p in enumerate(out):
        if not -1 <= p < j:
            raise ConfigError(
                "parents", out, f"must list each joint after its parent (joint {j} has {p})"
            )
    return out


def _budget(value: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise ConfigError("memory_budget", value, "must be a positive number of bytes")
    return value


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if n < 1024 or unit == "EiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.3g} EiB"
