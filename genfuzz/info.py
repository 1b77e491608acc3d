"""``genfuzz info``: what genfuzz sees in a robot and would build for it.

Nothing here allocates a rule base: rule counts and memory are computed from
the joint count (:mod:`genfuzz.fuzzy.structure`), so ``info`` answers at once
on a robot of any size. A robot too large for the paper's full structure gets
a joint selection suggested from its kinematic tree (:func:`suggest_joints`).
"""

from __future__ import annotations

import fnmatch
import os

import numpy as np

from .controllers import design
from .controllers.registry import default_controllers
from .exceptions import RobotError
from .fuzzy import DEFAULT_MEMORY_BUDGET
from .fuzzy import structure as fuzzy_structure
from .robot import Robot
from .scenarios import REALISTIC_ACTUATION, REALISTIC_SENSING, default_scenario
from .scenarios.named import ARM_DURATION

#: Sets per input of the default fuzzy systems (NEGATIVE, ZERO, POSITIVE).
SETS = 3
#: Most joints in a suggested selection (3^(2n)·n + 3^n·n² ≤ 1e8 up to n = 7).
SUGGESTED_MAX_JOINTS = 7


def _limit(x: float, unit: str) -> str:
    return "unspecified" if not np.isfinite(x) else f"{x:g} {unit}"


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            if unit == "TiB" and n >= 1e6:
                return f"{n:.2g} TiB"
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} TiB"


def _span(values: object) -> str:
    """``a`` or ``a–b``: the range of a gain over joints or entries."""
    arr = np.asarray(values, dtype=float)
    lo, hi = float(arr.min()), float(arr.max())
    return f"{lo:.3g}" if np.isclose(lo, hi) else f"{lo:.3g}–{hi:.3g}"


def _with_units(values: list[str], units: list[str]) -> str:
    """``"a, b rad"`` when the units agree, else ``"a rad, b m"``."""
    if len(set(units)) <= 1:
        return ", ".join(values) + (f" {units[0]}" if units else "")
    return ", ".join(f"{v} {u}" for v, u in zip(values, units))


def _count(n: int) -> str:
    """``4,782,969``; ``3.4e+30`` past twelve digits."""
    return f"{n:,}" if n < 10**12 else f"{float(n):.2g}"


def full_consequents(n: int, sets: int = SETS) -> tuple[int, int]:
    """Consequents of the full tensor-product F̂ and M̂ for ``n`` joints.

    F̂ has n outputs over sets^(2n) rules of (q, q̇); M̂ has n² outputs over
    sets^n rules of q.
    """
    return sets ** (2 * n) * n, sets**n * n * n


def fits_full(n: int, sets: int = SETS) -> bool:
    """Whether the paper's full structure of ``n`` joints is what ``"auto"`` would take."""
    return fuzzy_structure.build("auto", fuzzy_structure.chain_parents(n), sets=sets).name == (
        "full"
    )


def chains(robot: Robot) -> list[list[str]]:
    """The unbranched chains of ``robot``'s kinematic tree, in Pinocchio's order.

    A chain starts at a joint whose parent is the base or a branch point (a
    joint with more than one child) and goes on while each joint has exactly
    one child; mimic joints are looked through.
    """
    model = robot.model
    kept = {j.index: j.name for j in robot.joints}

    def parent(index: int) -> int:
        index = int(model.parents[index])
        while index and index not in kept:
            index = int(model.parents[index])
        return index

    children: dict[int, list[int]] = {}
    for index in kept:
        children.setdefault(parent(index), []).append(index)
    out: list[list[str]] = []
    for index in kept:
        up = parent(index)
        if up and len(children.get(up, [])) == 1:
            continue  # inside a chain
        chain = [index]
        while len(children.get(chain[-1], [])) == 1:
            chain.append(children[chain[-1]][0])
        out.append([kept[i] for i in chain])
    return out


def suggest_joints(robot: Robot) -> list[tuple[str, int]]:
    """``--joints`` selections of ``robot``'s arms and legs: (pattern, joint count).

    Each unbranched chain (:func:`chains`) of 2 to :data:`SUGGESTED_MAX_JOINTS`
    joints, named by its joints' common prefix (``"arm_left_*"``) when that
    pattern matches no other joint; a chain's trailing joints (a gripper) are
    dropped until it does; else its names, comma-separated, when short.
    """
    names = robot.joint_names
    out: list[tuple[str, int]] = []
    for chain in chains(robot):
        for k in range(min(len(chain), SUGGESTED_MAX_JOINTS), 1, -1):
            prefix = os.path.commonprefix(chain[:k])
            pattern = f"{prefix}*"
            if prefix and set(fnmatch.filter(names, pattern)) == set(chain[:k]):
                out.append((pattern, k))
                break
        else:
            listed = ",".join(chain)
            if 2 <= len(chain) <= SUGGESTED_MAX_JOINTS and len(listed) <= 80:
                out.append((listed, len(chain)))
    return out


def describe(robot: Robot) -> str:
    """A text report: joints, fuzzy systems, default scenario and controllers."""
    total, arm = robot.total_mass(), robot.arm_mass()
    lines = [f"robot {robot.name}: n = {robot.n} joints, moving mass {total:.2f} kg"]
    if arm < total:  # a lift's carriage, another limb: the payload scales with the arm
        lines[0] += f" ({arm:.2f} kg in the arm that carries the payload)"
    if robot.urdf is not None:
        lines.append(f"urdf {robot.urdf}")
    if robot.locked:
        lines.append(
            f"locked ({len(robot.locked)}) "
            + ", ".join(f"{k} = {v:g}" for k, v in robot.locked.items())
        )
    if not robot.drive.zero:
        lines.append(f"drive (stated): {robot.drive.describe()}")
    for m in robot.mimic.values():
        offset = f" {'+' if m.offset >= 0 else '-'} {abs(m.offset):g}" if m.offset else ""
        lines.append(f"mimic {m.joint} = {m.multiplier:g}·{m.leader}{offset} (not controlled)")
    lines.append("")
    lines.append(
        f"{'joint':<22}{'type':<12}{'lower':>10}{'upper':>10}{'unit':>5}"
        f"{'velocity':>16}{'effort':>16}"
    )
    for j in robot.joints:
        lines.append(
            f"{j.name:<22}{j.kind:<12}{j.lower:>10.3g}{j.upper:>10.3g}{j.unit:>5}"
            f"{_limit(j.velocity, j.velocity_unit):>16}{_limit(j.effort, j.effort_unit):>16}"
        )
    try:
        scenario = default_scenario(robot)
    except RobotError as exc:  # no home holds the arm (genfuzz.scenarios.home)
        lines.append("")
        lines += _fuzzy_lines(robot, None, ARM_DURATION)
        lines.append("")
        lines.append(f"no default scenario (genfuzz run refuses): {exc.reason}")
        return "\n".join(lines)
    lines.append("")
    lines += _fuzzy_lines(robot, scenario.reference, scenario.duration)
    lines.append("")
    lines.append(
        f"default scenario {scenario.name!r}: {scenario.duration:g} s at dt = {scenario.dt:g} s"
    )
    lines.extend(f"  {note}" for note in scenario.notes)  # the first names the home
    ref0 = scenario.reference
    amp = getattr(ref0, "amplitude", None)
    if amp is not None:
        lines.append(
            "  reference: sinusoids, amplitude "
            + _with_units([f"{a:.2f}" for a in amp], robot.units)
        )
    for p in scenario.uncertainty.payloads:
        joint = p.joint if isinstance(p.joint, str) else robot.joint_names[int(p.joint)]
        lines.append(
            f"  payload on {joint}: {p.masses[-1]:+.2f} kg at {np.round(p.point, 3).tolist()} m "
            f"from t = {p.times[1] if p.times.size > 1 else p.times[0]:g} s"
        )
    lines.append(f"  torque limit: {scenario.torque_limit or 'none'}")
    lines.append(f"  controllers: {', '.join(default_controllers(robot))}")
    lines.append("scenario 'realistic' (--scenario realistic): the default, seen and driven as")
    lines.append(f"  on a real arm: sensing {REALISTIC_SENSING.describe()};")
    lines.append(f"  actuation {REALISTIC_ACTUATION.describe()}")
    return "\n".join(lines)


def _fuzzy_lines(robot: Robot, reference: object, duration: float) -> list[str]:
    """The fuzzy systems ``afismc`` would build, counted, never allocated."""
    n = robot.n
    lines = ["fuzzy systems (three triangular sets per input: NEGATIVE, ZERO, POSITIVE):"]
    structure = fuzzy_structure.build(
        "auto", design.joint_parents(robot), source=f"{robot.name}: afismc"
    )
    lines.extend("  " + line for line in structure.describe())
    if not fits_full(n):
        f_cons, m_cons = full_consequents(n)
        lines.append(
            f"  past the budgets of the paper's full tensor-product rule base: n = {n} joints need "
            f"3^{2 * n}·{n} + 3^{n}·{n}² = {_count(f_cons + m_cons)} consequents; "
            f"'auto' takes the {structure.label} structure (--structure)"
        )
        suggestions = suggest_joints(robot) if n > SUGGESTED_MAX_JOINTS else []
        if suggestions:
            lines.append(
                "  or control one arm or leg with --joints, e.g. "
                + ", ".join(f"--joints '{p}' ({k} joints)" for p, k in suggestions)
            )
    universes = design.universes_for(robot, reference, duration)  # type: ignore[arg-type]
    g = design.gains_for(robot, universes).for_joints(n)  # afismc's
    units = robot.units
    lines.append(
        "  universes q: "
        + _with_units(
            [f"[{a:.2f}, {b:.2f}]" for a, b in zip(universes.q_lower, universes.q_upper)], units
        )
    )
    lines.append(
        "  universes q̇: "
        + _with_units([f"±{b:.2f}" for b in universes.dq_upper], [f"{u}/s" for u in units])
    )
    lines.append(
        f"  gains: c = {_span(g.c)}, k = {_span(g.k)}, Φ = {_span(g.phi)}, η = {_span(g.eta)}, "
        f"γ_ρ = {g.gamma_rho:g}, ρ dead zone {g.rho_deadzone:g}, κ = {_span(g.phi_sampling)}"
    )
    lines.append(
        f"  per joint: M_f = {_span(g.bound_f)}, γ_f = {_span(g.gamma_f)}, "
        f"ρ_max = {_span(g.rho_max)}; per entry of M̂: M_m = {_span(g.bound_m)}, "
        f"γ_m = {_span(g.gamma_m)} ({g.projection} projection)"
    )
    lines.append(
        "  storage allocated before the run (no rule is created on the step); budget "
        f"{_bytes(DEFAULT_MEMORY_BUDGET)} (--memory-budget)"
    )
    return lines
