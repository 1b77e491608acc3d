from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from genfuzz import Robot

ROOT = Path(__file__).resolve().parents[1]

# The machines tests run on are shared: scheduling alone makes steps miss 1 ms,
# so runs do not warn about it here (tests/test_runner.py turns it back on).
os.environ["GENFUZZ_LATENCY_WARNING"] = "0"
TWOLINK = ROOT / "robots" / "twolink.urdf"


def loaded_after(imports: str, prefixes: tuple[str, ...]) -> list[str]:
    """The modules starting with ``prefixes`` that ``import IMPORTS`` loads in a new process."""
    import subprocess
    import sys

    loaded = f"sorted(m for m in sys.modules if m.startswith({prefixes!r}))"
    code = f"import sys, {imports}; print({loaded})"
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    return eval(proc.stdout)  # a printed list of names


def paper_arm(q, dq, m1=1.0, m2=1.0, l1=1.0, l2=0.8, g=9.8):
    """M(q), C(q, q̇)q̇ and G(q) of the paper's Section 5 arm in closed form (PAPER.md)."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    m = np.array(
        [
            [
                (m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2,
                m2 * l2**2 + m2 * l1 * l2 * c2,
            ],
            [m2 * l2**2 + m2 * l1 * l2 * c2, m2 * l2**2],
        ]
    )
    cdq = np.array(
        [-m2 * l1 * l2 * s2 * (dq[1] ** 2 + 2 * dq[0] * dq[1]), m2 * l1 * l2 * s2 * dq[0] ** 2]
    )
    grav = np.array(
        [
            m2 * l2 * g * np.cos(q[0] + q[1]) + (m1 + m2) * l1 * g * np.cos(q[0]),
            m2 * l2 * g * np.cos(q[0] + q[1]),
        ]
    )
    return m, cdq, grav


#: A two-link arm on a vertical prismatic lift whose 8 kg carriage only slides:
#: in these coordinates the arm's gravity is all in the lift's column of M
#: (F_i = 0 at rest for the shoulder and the elbow).
LIFT_URDF = """<?xml version="1.0"?>
<robot name="lift">
  <link name="base"/>
  <joint name="lift" type="prismatic"><parent link="base"/><child link="carriage"/>
    <axis xyz="0 0 1"/><limit lower="-0.3" upper="0.3" effort="300" velocity="0.5"/></joint>
  <link name="carriage"><inertial><origin xyz="0 0 0.1"/><mass value="8"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="carriage"/><child link="upper"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="80" velocity="3"/></joint>
  <link name="upper"><inertial><origin xyz="0.2 0 0"/><mass value="2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="40" velocity="3"/></joint>
  <link name="fore"><inertial><origin xyz="0.15 0 0"/><mass value="1"/>
    <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
</robot>
"""


@pytest.fixture(scope="session")
def twolink() -> Robot:
    return Robot.from_urdf(TWOLINK, gravity=9.8)


LINK = """
  <link name="{name}">
    <inertial>
      <origin xyz="{com} 0 0"/>
      <mass value="{mass}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>"""

JOINT = """
  <joint name="{name}" type="{kind}">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="{x} 0 0"/>
    <axis xyz="0 -1 0"/>
    {limit}
  </joint>"""


def chain_urdf(kinds: list[str], masses: list[float] | None = None, length: float = 0.5) -> str:
    """URDF text of a serial chain with the given joint types."""
    masses = masses or [1.0] * len(kinds)
    parts = ['<?xml version="1.0"?>\n<robot name="chain">', '  <link name="base"/>']
    for i, (kind, mass) in enumerate(zip(kinds, masses)):
        parts.append(LINK.format(name=f"l{i}", com=length, mass=mass))
        limit = (
            '<limit lower="-3" upper="3" effort="50" velocity="5"/>'
            if kind in ("revolute", "prismatic")
            else '<limit effort="50" velocity="5"/>'
        )
        parts.append(
            JOINT.format(
                name=f"j{i}",
                kind=kind,
                parent="base" if i == 0 else f"l{i - 1}",
                child=f"l{i}",
                x=0.0 if i == 0 else length,
                limit=limit,
            )
        )
    parts.append("</robot>")
    return "\n".join(parts)


@pytest.fixture
def write_urdf(tmp_path: Path):
    def write(text: str, name: str = "robot.urdf") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write
