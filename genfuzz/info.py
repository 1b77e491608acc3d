"""``genfuzz info``: what genfuzz sees in a robot and would build for it."""

from __future__ import annotations

import numpy as np

from .controllers import AdaptiveFuzzyISMC
from .fuzzy.consequents import DENSE_LIMIT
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
    ctrl = AdaptiveFuzzyISMC.for_robot(robot, scenario.reference, scenario.duration)
    n = robot.n
    lines.append("")
    lines.append("fuzzy systems (three triangular sets per input: NEGATIVE, ZERO, POSITIVE):")
    for label, system, inputs in (
        (f"F̂: {n} systems f̂_i(q, q̇)", ctrl.f_hat, 2 * n),
        (f"M̂: {n}×{n} systems m̂_ij(q)", ctrl.m_hat, n),
    ):
        rules = system.rule_base.n_rules
        dense = rules * system.n_out * 8
        stored = "dense" if system.table.dense else "sparse (rules stored when first fired)"
        lines.append(
            f"  {label}: {inputs} inputs, {rules:,} rules, {system.rule_base.n_active:,} fire "
            f"per step; consequents {_bytes(dense)} if dense, {stored}"
        )
    u = ctrl.universes
    lines.append(
        "  universes q: "
        + ", ".join(f"[{a:.2f}, {b:.2f}]" for a, b in zip(u.q_lower, u.q_upper))
        + " rad"
    )
    lines.append("  universes q̇: " + ", ".join(f"±{b:.2f}" for b in u.dq_upper) + " rad/s")
    g = ctrl.gains
    lines.append(
        f"  gains: c = {np.asarray(g.c)[0]:g}, k = {np.asarray(g.k)[0]:g}, "
        f"Φ = {np.asarray(g.phi)[0]:g}, η = {np.asarray(g.eta)[0]:g}, γ_f = {g.gamma_f:.3g}, "
        f"γ_m = {g.gamma_m:.3g}, γ_ρ = {g.gamma_rho:g}, M_f = {g.bound_f:.3g}, "
        f"M_m = {g.bound_m:.3g} ({g.projection} projection), ρ dead zone {g.rho_deadzone:g}, "
        f"ρ_max = {g.rho_max:.3g}, κ = {g.phi_sampling:g}"
    )
    lines.append(f"  dense storage up to {DENSE_LIMIT:,} consequents")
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
