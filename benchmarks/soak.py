"""Soak: the paper's Section 5 for one simulated hour, checking it stays sane.

Prints and writes (JSON) the figures docs/soak.md quotes: parameters within
their bounds, no NaN, ρ flat over the last 30 minutes (the last half of a
shorter run), resident memory flat, the error over the run. Exits 1 if a
check fails.

    python benchmarks/soak.py [--hours 1.0] [--scenario realistic]
        [--out benchmarks/results/soak.json]

``--scenario realistic`` runs it as a real arm's loop would see it: the
``realistic`` scenario's encoders, velocity estimate, delays and drive lag
(genfuzz.scenarios.REALISTIC_SENSING, REALISTIC_ACTUATION), with the
controller ``genfuzz run`` builds for that loop (``afismc``: the paper's
gains are for exact q̇; docs/deviations.md D16).
"""

from __future__ import annotations

import argparse
import json
import resource
import time
from pathlib import Path

import numpy as np

import genfuzz

ROBOT = Path(__file__).resolve().parents[1] / "robots" / "twolink.urdf"


def rss_mib() -> float:
    """Current resident set size [MiB] (from /proc)."""
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * resource.getpagesize() / 2**20


#: ρ is flat when no ρ_i moved by more than this share of its value over the last 30 minutes.
RHO_DRIFT = 0.01

#: Resident memory is flat when it grew by less than this after the first 10 % [MiB].
RSS_GROWTH = 20.0


def soak(hours: float, record_every: int = 1000, scenario_name: str | None = None) -> dict:
    """Run Section 5 (or its variant ``scenario_name``) for ``hours`` hours; return the figures."""
    from genfuzz.scenarios import scenario_variant

    scenario = genfuzz.paper_scenario().with_(duration=3600.0 * hours)
    robot = genfuzz.Robot.from_urdf(ROBOT, gravity=scenario.gravity)
    if scenario_name:
        scenario = scenario_variant(robot, scenario, scenario_name)
    from genfuzz.controllers.registry import CONTROLLERS

    controller = CONTROLLERS["afismc"](robot, scenario)
    memory: list[tuple[float, float]] = []
    start, cpu_start = time.perf_counter(), time.process_time()
    # The "rule" projection bounds each consequent: its smallest and largest per output.
    approximators = (("f", controller.f_hat), ("m", controller.m_hat))
    low = {k: np.full(a.n_outputs, np.inf) for k, a in approximators}
    high = {k: np.full(v.shape, -np.inf) for k, v in low.items()}

    def progress(fraction: float) -> None:
        memory.append((fraction * scenario.duration, rss_mib()))
        for key, approx in (("f", controller.f_hat), ("m", controller.m_hat)):
            lo, hi = approx.extremes()
            low[key], high[key] = np.minimum(low[key], lo), np.maximum(high[key], hi)

    result = genfuzz.simulate_scenario(
        robot, controller, scenario, progress=progress, record_every=record_every
    )
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    tel = result.telemetry
    e = np.abs(result.e)
    minutes = result.t // 600.0  # per 10 minutes
    rss = np.array([m for _, m in memory])
    after_warmup = rss[len(rss) // 10 :]
    max_f = np.max(tel["theta_f_norm"], axis=0)  # (n,), per F̂ system
    max_m = np.max(tel["theta_m_norm"], axis=0)  # (n·n,), per M̂ entry
    bound_f, bound_m = controller.f_hat.bound, controller.m_hat.bound  # (n,), (n·n,)
    if controller.gains.projection == "ball":  # ‖θ_j‖ ≤ M_j
        within = bool(np.all(max_f <= bound_f + 1e-9) and np.all(max_m <= bound_m + 1e-9))
    else:  # every consequent of output j in [floor_j, bound_j]
        within = all(
            bool(np.all(low[k] >= a.floor - 1e-9) and np.all(high[k] <= a.bound + 1e-9))
            for k, a in (("f", controller.f_hat), ("m", controller.m_hat))
        )
    rho = tel["rho"]
    window = min(1800.0, scenario.duration / 2.0)  # [s]
    start = int(np.searchsorted(result.t, result.t[-1] - window))
    rho_change = np.abs(rho[-1] - rho[start])
    figures = {
        "scenario": scenario.name,
        "sensing": scenario.sensing.describe(),
        "actuation": scenario.actuation.describe(),
        "simulated_s": scenario.duration,
        "wall_s_per_simulated_minute": wall / (scenario.duration / 60.0),
        "cpu_s_per_simulated_minute": cpu / (scenario.duration / 60.0),
        "wall_s": wall,
        "steps": int(round(scenario.duration / scenario.dt)),
        "finite": bool(np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.tau))),
        "max_theta_f_norm": max_f.tolist(),
        "bound_f": bound_f.tolist(),
        "max_theta_m_norm": max_m.tolist(),
        "bound_m": bound_m.tolist(),
        "projection": controller.gains.projection,
        "theta_f_range": [low["f"].tolist(), high["f"].tolist()],
        "theta_m_range": [low["m"].tolist(), high["m"].tolist()],
        "theta_within_bounds": within,
        "final_rho": rho[-1].tolist(),
        "rho_window_s": window,
        "rho_change_in_window": rho_change.tolist(),
        "rho_relative_change_in_window": (rho_change / np.maximum(rho[-1], 1e-12)).tolist(),
        "max_abs_error_per_10_min": [
            np.max(e[minutes == m], axis=0).tolist() for m in np.unique(minutes)
        ],
        "rss_mib_first": float(rss[0]),
        "rss_mib_last": float(rss[-1]),
        "rss_mib_growth_after_10_percent": float(after_warmup.max() - after_warmup.min()),
    }
    return figures


def main() -> None:
    """Command line: print the figures, write them as JSON, exit 1 if a check fails."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--scenario", default=None, help="a variant of Section 5, e.g. realistic")
    parser.add_argument("--out", type=Path, default=Path("soak.json"))
    args = parser.parse_args()
    figures = soak(args.hours, scenario_name=args.scenario)
    checks = {
        "finite": figures["finite"],
        "theta within bounds": figures["theta_within_bounds"],
        "rho flat": max(figures["rho_relative_change_in_window"]) <= RHO_DRIFT,
        "rss flat": figures["rss_mib_growth_after_10_percent"] < RSS_GROWTH,
    }
    figures["checks"] = checks
    for key, value in figures.items():
        print(f"{key:>34}: {value}")
    args.out.write_text(json.dumps(figures, indent=2) + "\n")
    raise SystemExit(0 if all(checks.values()) else 1)


if __name__ == "__main__":
    main()
