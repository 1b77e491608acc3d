"""Step cost and memory against the joint count: planar chains of n = 2 … 20 links.

For each n, ``genfuzz make-arm n`` (``genfuzz.robots.planar``), the structure
``auto`` picks, its rule count and consequent memory, and afismc-prior in the
closed loop of the default arm scenario: the step's median and p99 latency
(measured by the loop, ``SimResult.step_latency``) and the wall time of the
simulation. Prints a Markdown table (docs/performance.md quotes it).

    python benchmarks/joint_count.py [--duration 3] [--joints 2,4,…,20]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from genfuzz import Robot
from genfuzz.controllers.registry import CONTROLLERS
from genfuzz.robots.planar import planar
from genfuzz.scenarios import default_scenario
from genfuzz.sim import simulate_scenario


def measure(n: int, duration: float, folder: Path) -> dict:
    """One row: structure, rules, memory [MiB], step latency [µs], wall [s]."""
    robot = Robot.from_urdf(planar(n, path=folder / f"planar{n}.urdf"))
    scenario = default_scenario(robot, duration)
    start = time.perf_counter()
    ctrl = CONTROLLERS["afismc-prior"](robot, scenario)
    built = time.perf_counter() - start
    structure = ctrl.structure
    rules = structure.n_rules
    memory = structure.nbytes / 2**20
    start = time.perf_counter()
    result = simulate_scenario(robot, ctrl, scenario)
    wall = time.perf_counter() - start
    latency = np.asarray(result.step_latency, dtype=float) * 1e6  # [µs]
    tail = float(np.max(np.abs(result.e[-max(1, len(result.e) // 3) :])))
    return {
        "n": n,
        "structure": structure.label,
        "rules": rules,
        "memory_mib": memory,
        "build_s": built,
        "median_us": float(np.median(latency)),
        "p99_us": float(np.percentile(latency, 99)),
        "wall_s": wall,
        "tail_max_e": tail,
    }


def main() -> None:
    """Command line: print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--joints", default=",".join(str(n) for n in range(2, 21, 2)))
    args = parser.parse_args()
    print(
        "| n | structure | rules (F̂ + M̂) | consequents [MiB] | build [s] | step median [µs] "
        "| step p99 [µs] | simulation [s] | tail max\\|e\\| [rad] |"
    )
    print("|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for n in (int(x) for x in args.joints.split(",")):
            r = measure(n, args.duration, Path(tmp))
            print(
                f"| {r['n']} | {r['structure']} | {r['rules']:,} | {r['memory_mib']:.2f} | "
                f"{r['build_s']:.2f} | {r['median_us']:.0f} | {r['p99_us']:.0f} | "
                f"{r['wall_s']:.1f} | {r['tail_max_e']:.2g} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
