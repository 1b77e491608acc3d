"""The catalogue's table on arms nobody tuned for: random spatial serial arms.

Each arm has 3–7 revolute joints whose axes are drawn from z, y and x
(never two z in a row: the links run along z, so they would turn about one
line, a degenerate arm),
links 0.08–0.45 m long with masses of 0.1–6 kg decreasing towards the tip,
limits of ±1.5–3 rad, and effort limits of 1.5 times a bound on the static
gravity torque of what each joint carries with a payload of 12 % of the
arm's mass (an arm rated for the default scenario's payload). The URDFs are written to
``--out`` and run through :func:`catalogue.print_table` (the same table,
thresholds and exit status as ``benchmarks/catalogue.py``).

    python benchmarks/random_arms.py [--arms 24] [--seed 0] [--duration 20] [--out DIR] [--lift]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import catalogue  # noqa: E402

AXES = {"z": "0 0 1", "y": "0 1 0", "x": "1 0 0"}
#: Payload the effort limits are rated for, as a share of the arm's mass (the
#: default scenario picks up 12 %).
PAYLOAD = 0.12


def random_arm(seed: int, lift: bool = False) -> str:
    """URDF text of random arm ``seed`` (3 + seed mod 5 joints).

    With ``lift``, the same arm with its first joint replaced by a vertical
    prismatic lift (limits ±0.2–0.4 m, effort 1.5 times the weight of the
    arm and its rated payload): a mobile manipulator's torso under the arm.
    """
    rng = np.random.default_rng(seed)
    n = 3 + seed % 5
    axes = list(rng.choice(list(AXES), size=n, p=[0.45, 0.45, 0.10]))
    for i in range(1, n):  # two z joints in a row turn about one line (links run along z)
        if axes[i] == axes[i - 1] == "z":
            axes[i] = str(rng.choice(["y", "x"], p=[0.8, 0.2]))
    lengths = rng.uniform(0.08, 0.45, n)
    masses = np.sort(rng.uniform(0.2, 6.0, n))[::-1] * rng.uniform(0.6, 1.0, n)
    name = f"lift{seed}" if lift else f"random{seed}"
    lines = ['<?xml version="1.0"?>', f'<robot name="{name}">', '  <link name="base"/>']
    for i in range(n):
        length, mass = lengths[i], masses[i]
        ixx, izz = mass * (length * length / 12 + 0.002), mass * 0.003
        lines.append(
            f'  <link name="l{i}"><inertial><origin xyz="0 0 {length / 2:.4f}"/>'
            f'<mass value="{mass:.4f}"/><inertia ixx="{ixx:.6f}" iyy="{ixx:.6f}" '
            f'izz="{izz:.6f}" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        )
        # A bound on its gravity torque with a rated payload of PAYLOAD of the arm's mass.
        carried = (masses[i:].sum() + PAYLOAD * masses.sum()) * 9.81 * lengths[i:].sum()
        effort = round(1.5 * carried, 1)
        limit = rng.uniform(1.5, 3.0)
        parent = "base" if i == 0 else f"l{i - 1}"
        if lift and i == 0:  # its own stream: the arm above is the same as without
            travel = np.random.default_rng([seed, 1]).uniform(0.2, 0.4)
            weight = (1.0 + PAYLOAD) * masses.sum() * 9.81
            lines.append(
                f'  <joint name="lift" type="prismatic"><parent link="base"/><child link="l0"/>'
                f'<origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="{-travel:.2f}" '
                f'upper="{travel:.2f}" effort="{round(1.5 * weight, 1)}" velocity="1"/></joint>'
            )
            continue
        lines.append(
            f'  <joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="0 0 {0.1 if i == 0 else lengths[i - 1]:.4f}"/>'
            f'<axis xyz="{AXES[axes[i]]}"/><limit lower="{-limit:.2f}" upper="{limit:.2f}" '
            f'effort="{effort}" velocity="3"/></joint>'
        )
    lines.append("</robot>")
    return "\n".join(lines)


def main() -> None:
    """Command line: write the arms, print the catalogue's table for them."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", type=int, default=24)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first arm")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--scenario", default=None, help="a named scenario, e.g. realistic")
    parser.add_argument("--out", type=Path, default=None, help="folder for the URDFs (temporary)")
    parser.add_argument(
        "--lift", action="store_true", help="each arm on a vertical prismatic lift (joint 0)"
    )
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="genfuzz-arms-"))
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for seed in range(args.seed, args.seed + args.arms):
        path = out / f"{'lift' if args.lift else 'random'}{seed}.urdf"
        path.write_text(random_arm(seed, args.lift))
        paths.append(str(path))
    sys.exit(0 if catalogue.print_table(paths, args.duration, args.scenario) else 1)


if __name__ == "__main__":
    main()
