"""The table ``genfuzz run`` prints: per controller and joint, from a run's :class:`Summary`.

A number the summary does not hold (absent, NaN or infinite, as ``summary.json``
writes null) prints as —.
"""

from __future__ import annotations

import math

from ..robot import effort_unit, unit_label
from .summary import Summary


def format_table(summary: Summary) -> str:
    """The per-controller, per-joint table printed by ``genfuzz run``.

    Errors are in each joint's unit (rad, or m for a prismatic joint) and
    torques in N·m (or N); with both kinds of joint, a last column gives
    each row's units.
    """
    tail = summary.tail_s
    joints = summary.robot.joint_names
    joint_units = summary.robot.joint_units or ["rad"] * len(joints)
    mixed = len(set(joint_units)) > 1
    pos = unit_label(joint_units)
    eff = unit_label([effort_unit(u) for u in joint_units])
    cw = max([len("controller"), *(len(c) for c in summary.controllers)]) + 2
    jw = max([len("joint"), *(len(j) for j in joints)]) + 2
    head = (
        f"{'controller':<{cw}}{'joint':<{jw}}{'rms e':>10}{'rms e tail':>12}{'max|e| tail':>13}"
        f"{'max|τ|':>10}{'chatter':>12}{'peak rate':>13}{'wall':>8}" + ("  unit" if mixed else "")
    )
    rate = unit_label([f"{effort_unit(u)}/s" for u in joint_units])
    p, e, r = f"[{pos}]", f"[{eff}]", f"[{rate}]"
    units = f"{'':<{cw + jw}}{p:>10}{p:>12}{p:>13}{e:>10}{r:>12}{r:>13}{'[s]':>8}"
    lines = [
        f"{summary.robot.name}: {summary.duration_s:g} s at dt = "
        f"{summary.dt_s:g} s, tail = last {tail:.3g} s",
        *_loop_lines(summary),
        head,
        units,
    ]
    for name, m in summary.controllers.items():
        for j, joint in enumerate(joints):
            wall = f"{m['wall_s']:8.2f}" if j == 0 else ""
            unit = f"  {joint_units[j]}, {effort_unit(joint_units[j])}" if mixed else ""
            lines.append(
                f"{name if j == 0 else '':<{cw}}{joint:<{jw}}{_num(m['rms_error'][j]):>10}"
                f"{_num(m['rms_error_tail'][j]):>12}{_num(m['max_abs_error_tail'][j]):>13}"
                f"{_num(m['max_abs_tau'][j], 1):>10}{_rate(m.get('chattering'), j):>12}"
                f"{_rate(m.get('peak_torque_rate'), j):>13}"
                + (f"{wall:>8}{unit}" if mixed else wall)
            )
        if m.get("saturated_steps"):
            lines.append(f"{'':<{cw}}torque saturated on {m['saturated_steps']} steps")
        if m["diverged"]:
            lines.append(f"{'':<{cw}}DIVERGED: {m['message']}")
    return "\n".join(lines)


def _loop_lines(summary: Summary) -> list[str]:
    """The plant, sensing and actuation of a run, where they are not the defaults."""
    lines = []
    if summary.plant != "pinocchio":
        lines.append(f"plant: {summary.plant}")
    for key, text in (("sensing", summary.sensing), ("actuation", summary.actuation)):
        if text and not text.startswith("ideal"):
            lines.append(f"{key}: {text}")
    return lines


def _rate(values: list[float] | None, j: int) -> str:
    """A rate [N·m/s] of joint ``j`` with three significant figures (— if absent)."""
    if not values or values[j] is None or not math.isfinite(values[j]):
        return "—"
    x = float(values[j])
    return f"{x:.3g}" if x < 1e4 else f"{x:.2e}"


def _num(x: float | None, digits: int = 4) -> str:
    """``x`` with ``digits`` decimals, or in scientific notation when small (— if absent)."""
    if x is None or not math.isfinite(x):
        return "—"
    if digits == 1:
        return f"{x:.1f}"
    return f"{x:.4f}" if abs(x) >= 1e-3 else f"{x:.2e}"
