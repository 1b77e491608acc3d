"""The catalogue at defaults: what ``genfuzz run NAME --duration D`` gives on every arm.

Prints a Markdown table (docs/design.md quotes it): per robot, the worst
joint's tail RMS error of each controller (Slotine–Li, the adaptive
baseline, beside genfuzz's defaults), the largest |τ| as a share of its
effort limit and the total chattering as a multiple of computed torque's on
the same loop, marking the issue's thresholds (afismc ≤ 0.03 rad,
afismc-prior ≤ 0.01 rad; in ``realistic``, chattering ≤ 1.5× ctc's: in the
ideal loop ctc's own chattering is next to none). A robot that is more than an arm runs with the
selection ``genfuzz robots`` suggests (:data:`ARMS`); ``--robots`` also takes
URDF paths. A controller ``genfuzz run`` leaves out of its defaults on an arm
(``registry.default_controllers_and_notes``) is not run: its cell says "left
out" and the note is printed under the table. Exits 1 if a run diverges or a
threshold is missed.

    python benchmarks/catalogue.py [--duration 20] [--scenario realistic] [--robots ur5,a.urdf]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from genfuzz.controllers.registry import CONTROLLERS, default_controllers_and_notes
from genfuzz.exceptions import DivergenceError
from genfuzz.metrics import compute_metrics
from genfuzz.robots import CATALOGUE, load_robot
from genfuzz.scenarios import default_scenario, scenario_variant
from genfuzz.sim import simulate_scenario

#: One arm out of the robots that are more than one (their ``genfuzz robots`` line).
ARMS = {"talos": ["arm_left_*"], "tiago": ["arm_*"], "baxter": ["left_[sew]*"]}

#: The issue's thresholds on the worst joint's tail RMS error [rad].
THRESHOLDS = {"afismc": 0.03, "afismc-prior": 0.01}

#: Chattering at most this multiple of computed torque's on the same loop (issue 20).
CHATTER_RATIO = 1.5

CONTROLLER_NAMES = ("afismc", "afismc-prior", "ctc", "slotine-li")
#: Baselines run whatever the defaults are.
BASELINES = ("slotine-li",)


def measure(
    name: str, duration: float, scenario_name: str | None
) -> tuple[dict[str, dict], tuple[str, ...]]:
    """Each controller's worst tail RMS [rad], its joint, max |τ|/limit and divergence.

    Also the notes of the controllers ``genfuzz run`` leaves out (their rows say so).
    """
    robot = load_robot(name, joints=ARMS.get(name))
    scenario = default_scenario(robot, duration)
    if scenario_name:
        scenario = scenario_variant(robot, scenario, scenario_name)
    defaults, notes = default_controllers_and_notes(robot, [scenario])
    rows: dict[str, dict] = {}
    for controller in CONTROLLER_NAMES:
        if controller not in defaults and controller not in BASELINES:
            rows[controller] = {"n": robot.n, "left_out": True, "torque_share": float("nan")}
            continue
        start = time.perf_counter()
        try:
            result = simulate_scenario(robot, CONTROLLERS[controller](robot, scenario), scenario)
        except DivergenceError:
            rows[controller] = {"n": robot.n, "diverged": True, "torque_share": float("nan")}
            continue
        m = compute_metrics(result, tail_s=duration * scenario.tail_fraction)
        tail = np.array([np.inf if x is None else x for x in m.rms_error_tail])
        worst = int(np.argmax(tail))
        rows[controller] = {
            "n": robot.n,
            "tail": float(tail[worst]),
            "joint": robot.joint_names[worst],
            "torque_share": float(np.max(np.array(m.max_abs_tau) / robot.effort_limit)),
            "diverged": bool(result.diverged),
            "chattering": float(np.sum(m.chattering)),
            "wall_s": time.perf_counter() - start,
        }
    return rows, notes


def main() -> None:
    """Command line: :func:`print_table`; exit 1 on a divergence or a missed threshold."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--scenario", default=None, help="a named scenario, e.g. realistic")
    parser.add_argument("--robots", default=",".join(n for n in CATALOGUE if n != "twolink"))
    args = parser.parse_args()
    sys.exit(0 if print_table(args.robots.split(","), args.duration, args.scenario) else 1)


def print_table(names: list[str], duration: float, scenario_name: str | None) -> bool:
    """Print the table for ``names`` (catalogue names or URDF paths); True if none missed."""
    print(
        "| robot | n | afismc | afismc-prior | ctc | slotine-li | max\\|τ\\|/limit (afismc, prior) "
        "| chattering / ctc's (afismc, prior) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    ok = True
    left_out = []
    for name in names:
        rows, notes = measure(name, duration, scenario_name)
        left_out += [f"{name}: {note}" for note in notes]
        cells = []
        for controller in CONTROLLER_NAMES:
            r = rows[controller]
            if r.get("left_out"):
                cells.append("left out")
                continue
            missed = r["diverged"] or r["tail"] > THRESHOLDS.get(controller, np.inf)
            if controller in BASELINES:  # what the others are measured against, no threshold
                missed = False
            ok &= not missed
            mark = " ✗" if missed else ""
            text = "diverged" if r["diverged"] else f"{r['tail']:.4f} ({r['joint']})"
            cells.append(text + mark)
        label = f"{name} `--joints '{ARMS[name][0]}'`" if name in ARMS else name
        shares = ", ".join(
            "–" if np.isnan(rows[c]["torque_share"]) else f"{rows[c]['torque_share']:.2f}"
            for c in ("afismc", "afismc-prior")
        )
        ratios = []
        for c in ("afismc", "afismc-prior"):
            r, base = rows[c], rows["ctc"]
            if "chattering" not in r or "chattering" not in base or base["chattering"] <= 0:
                ratios.append("–")
                continue
            ratio = r["chattering"] / base["chattering"]
            over = scenario_name == "realistic" and ratio > CHATTER_RATIO  # a real arm's loop
            ok &= not over
            ratios.append(f"{ratio:.2f}" + (" ✗" if over else ""))
        row = (
            f"| {label} | {rows['afismc']['n']} | "
            + " | ".join(cells)
            + f" | {shares} | {', '.join(ratios)} |"
        )
        print(row, flush=True)
    for note in left_out:
        print(f"\n{note}")
    return ok


if __name__ == "__main__":
    main()
