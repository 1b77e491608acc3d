"""``genfuzz info``: what genfuzz sees in a robot and would build for it."""

from __future__ import annotations

import numpy as np

from .controllers import design
from .fuzzy import DEFAULT_MEMORY_BUDGET
from .fuzzy import structure as fuzzy_structure
from .robot import Robot
from .runner import default_controllers
from .scenarios import REALISTIC_ACTUATION, REALISTIC_SENSING, default_scenario


def _limit(x: float, unit: str) -> str:
    return "unspecified" if not np.isfinite(x) else f"{x:g} {unit}"


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} TiB"


def _span(values: object) -> str:
    """``a`` or ``a–b``: the range of a gain over joints or entries."""
    arr = np.asarray(values, dtype=float)
    lo, hi = float(arr.min()), float(arr.max())
    return f"{lo:.3g}" if np.isclose(lo, hi) else f"{lo:.3g}–{hi:.3g}"


def describe(robot: Robot) -> str:
    """A text report: joints, fuzzy systems, default scenario and controllers."""
    lines = [f"robot {robot.name}: n = {robot.n} joints, moving mass {robot.total_mass():.2f} kg"]
    if robot.urdf is not None:
        lines.append(f"urdf {robot.urdf}")
    if robot.locked:
        lines.append("locked " + ", ".join(f"{k} = {v:g}" for k, v in robot.locked.items()))
    lines.append("")
    lines.append(
        f"{'joint':<22}{'type':<12}{'lower':>10}{'upper':>10}{'velocity':>16}{'effort':>16}"
    )
    for j in robot.joints:
        unit = "m/s" if j.kind == "prismatic" else "rad/s"
        eff = "N" if j.kind == "prismatic" else "N·m"
        lines.append(
            f"{j.name:<22}{j.kind:<12}{j.lower:>10.3g}{j.upper:>10.3g}"
            f"{_limit(j.velocity, unit):>16}{_limit(j.effort, eff):>16}"
        )
    scenario = default_scenario(robot)
    # What for_robot would build, counted without allocating any consequent.
    structure = fuzzy_structure.build(
        "auto", design.joint_parents(robot), source=f"{robot.name}: afismc"
    )
    universes = design.universes_for(robot, scenario.reference, scenario.duration)
    gains = design.gains_for(robot, universes).for_joints(robot.n)  # afismc's
    lines.append("")
    lines.append("fuzzy systems (three triangular sets per input: NEGATIVE, ZERO, POSITIVE):")
    lines.extend("  " + line for line in structure.describe())
    u = universes
    lines.append(
        "  universes q: "
        + ", ".join(f"[{a:.2f}, {b:.2f}]" for a, b in zip(u.q_lower, u.q_upper))
        + " rad"
    )
    lines.append("  universes q̇: " + ", ".join(f"±{b:.2f}" for b in u.dq_upper) + " rad/s")
    g = gains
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
    lines.append("")
    lines.append(
        f"default scenario {scenario.name!r}: {scenario.duration:g} s at dt = {scenario.dt:g} s"
    )
    ref0 = scenario.reference
    amp = getattr(ref0, "amplitude", None)
    if amp is not None:
        lines.append(
            "  reference: sinusoids, amplitude " + ", ".join(f"{a:.2f}" for a in amp) + " rad"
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
