"""Soak: the paper's Section 5 for one simulated hour, checking it stays sane.

Prints and writes (JSON) the figures docs/soak.md quotes: parameters within
their bounds, no NaN, resident memory flat, the error over the run.

    python benchmarks/soak.py [--hours 1.0] [--out soak.json]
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


def soak(hours: float, record_every: int = 1000) -> dict:
    """Run Section 5 for ``hours`` simulated hours; return the figures."""
    scenario = genfuzz.paper_scenario().with_(duration=3600.0 * hours)
    robot = genfuzz.Robot.from_urdf(ROBOT, gravity=scenario.gravity)
    controller = genfuzz.paper_controller()
    memory: list[tuple[float, float]] = []
    start = time.perf_counter()

    def progress(fraction: float) -> None:
        memory.append((fraction * scenario.duration, rss_mib()))

    result = genfuzz.simulate(
        robot,
        controller,
        scenario.reference,
        scenario.duration,
        q0=scenario.q0,
        uncertainty=scenario.uncertainty,
        progress=progress,
        record_every=record_every,
    )
    wall = time.perf_counter() - start
    tel = result.telemetry
    e = np.abs(result.e)
    minutes = result.t // 600.0  # per 10 minutes
    rss = np.array([m for _, m in memory])
    after_warmup = rss[len(rss) // 10 :]
    figures = {
        "simulated_s": scenario.duration,
        "wall_s": wall,
        "steps": int(round(scenario.duration / scenario.dt)),
        "finite": bool(np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.tau))),
        "max_theta_f_norm": float(np.max(tel["theta_f_norm"])),
        "bound_f": controller.gains.bound_f,
        "max_theta_m_norm": float(np.max(tel["theta_m_norm"])),
        "bound_m": controller.gains.bound_m,
        "final_rho": tel["rho"][-1].tolist(),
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
    parser.add_argument("--out", type=Path, default=Path("soak.json"))
    args = parser.parse_args()
    figures = soak(args.hours)
    for key, value in figures.items():
        print(f"{key:>34}: {value}")
    args.out.write_text(json.dumps(figures, indent=2) + "\n")
    ok = (
        figures["finite"]
        and figures["max_theta_f_norm"] <= figures["bound_f"] + 1e-9
        and figures["max_theta_m_norm"] <= figures["bound_m"] + 1e-9
    )
    raise SystemExit(0 if ok else 1)


if __name__ == "__main__":
    main()
