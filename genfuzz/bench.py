"""``genfuzz bench``: the performance figures of issues 5 and 11, measured on this machine.

Each figure is timed over repeats after a warm-up (numba's on-disk cache is
loaded, or compiled once, in the warm-up, not in the repeats; the end-to-end
figure is a fresh process, so it does include loading the cache). Reported:
min, median and max, the target, and the machine. The step cost against n
is measured for the compiled step, the plain numpy reference (active rules)
and, for small n, the dense full-grid evaluation of the paper's formulas
(all m^d rules), with their ratios.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from .controllers import AdaptiveFuzzyISMC, Universes

#: Targets of issues 5 and 11: name → (target, unit, description).
TARGETS: dict[str, tuple[float, str, str]] = {
    "paper_sim": (2.5, "s", "paper scenario, afismc + ctc, 60 s at 1 kHz, one loop on Pinocchio"),
    "twolink_run": (5.0, "s", "genfuzz run robots/twolink.urdf, end to end (fresh process)"),
    "step_ur5": (50.0, "µs", "AdaptiveFuzzyISMC step, UR5 (n = 6)"),
    "step_panda": (150.0, "µs", "AdaptiveFuzzyISMC step, Panda (n = 7)"),
    "step_ur5_loop": (50.0, "µs", "afismc-prior step inside the closed loop, UR5, arm scenario"),
    "step_panda_loop": (150.0, "µs", "the same, Panda"),
    "realistic_ratio": (1.2, "×", "paper scenario afismc + ctc, realistic sensing / ideal"),
    "panda_rss": (200.0, "MB", "peak RSS, Panda, 10 s closed loop"),
}


def machine() -> dict[str, Any]:
    """CPU model, cores, Python and library versions."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions: dict[str, str | None] = {}
    for dist in ("numpy", "pin", "numba"):
        try:
            versions[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            versions[dist] = None
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": versions["numpy"],
        "pinocchio": versions["pin"],
        "numba": versions["numba"],
        "platform": platform.platform(),
        "load_average_1min": load,
    }


def _stats(values: list[float]) -> dict[str, float]:
    arr = np.asarray(values, dtype=float)
    return {
        "min": float(arr.min()),
        "median": float(np.median(arr)),
        "max": float(arr.max()),
        "repeats": int(arr.size),
    }


def _figure(name: str, values: list[float], note: str = "") -> dict[str, Any]:
    target, unit, what = TARGETS[name]
    out: dict[str, Any] = {"name": name, "what": what, "target": target, "unit": unit}
    out.update(_stats(values))
    out["met"] = bool(out["median"] <= target)
    out["note"] = note
    return out


# ---------------------------------------------------------------- robots
def example_robot(name: str) -> Any:
    """UR5 (n = 6) or Panda (n = 7, fingers locked) from the robot catalogue."""
    from .robots import load_robot

    return load_robot(name)


def controller_for(robot: Any, fast: bool = True) -> AdaptiveFuzzyISMC:
    """The fuzzy controller for ``robot`` (``for_robot`` when it exists)."""
    for_robot = getattr(AdaptiveFuzzyISMC, "for_robot", None)
    if for_robot is not None and fast:
        return for_robot(robot)  # type: ignore[no-any-return]
    n = robot.n
    return AdaptiveFuzzyISMC(n, universes=Universes.symmetric(n, 1.0, 1.0), fast=fast)


# ---------------------------------------------------------------- step cost
def _trajectory(n: int, k: int, dt: float) -> tuple[np.ndarray, ...]:
    """A smooth reference and a state near it at step k (each joint its own ω)."""
    t = k * dt
    w = 0.5 + 0.25 * np.arange(n)
    qd = 0.6 * np.sin(w * t)
    dqd = 0.6 * w * np.cos(w * t)
    ddqd = -0.6 * w * w * np.sin(w * t)
    return qd + 0.02 * np.cos(3 * t), dqd - 0.02, qd, dqd, ddqd


def step_times(
    step: Callable[..., Any], n: int, steps: int, warmup: int, dt: float = 1e-3
) -> list[float]:
    """Wall time [µs] of each call of ``step`` along a 1 kHz trajectory (warm-up dropped)."""
    times = []
    for k in range(warmup + steps):
        args = _trajectory(n, k, dt)
        t0 = time.perf_counter()
        step(*args, dt)
        if k >= warmup:
            times.append((time.perf_counter() - t0) * 1e6)
    return times


class DenseStep:
    """The paper's formulas on the full grid: ξ over all m^d rules (the comparison).

    F̂ = Θ_fᵀ ξ(q, q̇) with ξ of length 3^(2n), M̂ likewise over 3^n rules,
    the same law and updates as :class:`AdaptiveFuzzyISMC` (no projection:
    the cost, not the numbers, is what is compared).
    """

    def __init__(self, n: int) -> None:
        self.n = n
        u = Universes.symmetric(n, 1.0, 1.0)
        self.f_rules, self.m_rules = u.f_rule_base(), u.m_rule_base()
        self.theta_f = np.zeros((self.f_rules.n_rules, n))
        self.theta_m = np.zeros((self.m_rules.n_rules, n * n))
        self.ie = np.zeros(n)
        self.rho = np.full(n, 0.2)

    def __call__(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        qd: np.ndarray,
        dqd: np.ndarray,
        ddqd: np.ndarray,
        dt: float,
    ) -> np.ndarray:  # noqa: E501
        n = self.n
        e, de = q - qd, dq - dqd
        s = e + de + 0.5 * self.ie
        v = ddqd - de - 0.5 * e - (self.rho + 0.01) * np.clip(s / 0.1, -1, 1)
        xi_f = self.f_rules.basis(np.concatenate((q, dq)))
        xi_m = self.m_rules.basis(q)
        f_hat = xi_f @ self.theta_f
        m_hat = (xi_m @ self.theta_m).reshape(n, n)
        a = v - f_hat
        tau = m_hat @ a
        self.theta_f += np.outer(xi_f * dt, 50.0 * s)
        self.theta_m += np.outer(xi_m * dt, (-0.5 * np.outer(s, a)).ravel())
        self.rho += dt * 0.1 * np.abs(s)
        self.ie += e * dt
        return tau


def _f_pass_times(ctrl: AdaptiveFuzzyISMC, repeats: int) -> list[float]:
    """Wall time [µs] of the compiled F̂ evaluate-and-adapt pass alone (its firing rules)."""
    from .fuzzy import _kernels

    f = ctrl.f_hat
    pack = f.kernel_state()
    lo, hi = ctrl.universes.f_bounds()
    _kernels.locate(0.3 * lo + 0.7 * hi, pack)
    gain, y = np.full(ctrl.n, 1e-9), np.zeros(ctrl.n)
    _kernels.adapt(pack, gain, 1e-9, y, True)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _kernels.adapt(pack, gain, 1e-9, y, True)
        times.append((time.perf_counter() - t0) * 1e6)
    return times


def step_vs_n(ns: range, steps: int, dense_max: int, reference_max: int) -> list[dict[str, Any]]:
    """Step cost [µs] and memory for each n: compiled (``"auto"`` structure), reference, dense.

    The structure is the one ``for_robot`` picks for a serial chain of n joints
    at the default memory budget: the paper's full system up to 7 joints, one
    system per joint neighbourhood past it.
    """
    rows = []
    for n in ns:
        t0 = time.perf_counter()
        fast = AdaptiveFuzzyISMC(n, universes=Universes.symmetric(n, 1.0, 1.0), structure="auto")
        setup = time.perf_counter() - t0
        st = fast.structure
        row: dict[str, Any] = {
            "n": n,
            "structure": st.label,
            "rules": st.n_rules,
            "firing": st.step_work,
            "mib": st.nbytes / 2**20,
            "setup_s": setup,
        }
        row["fast_us"] = _stats(step_times(fast.step, n, steps, warmup=20))
        row["f_pass_us"] = _stats(_f_pass_times(fast, 200))
        del fast
        if n <= reference_max:
            ref = AdaptiveFuzzyISMC(n, universes=Universes.symmetric(n, 1.0, 1.0), fast=False)
            k = max(5, steps // (4 ** max(0, n - 3)))
            row["reference_us"] = _stats(step_times(ref.step, n, k, warmup=2))
            row["ratio_reference"] = row["reference_us"]["median"] / row["fast_us"]["median"]
        if n <= dense_max:
            dense = DenseStep(n)
            k = max(3, steps // (9 ** max(0, n - 2)))
            row["dense_us"] = _stats(step_times(dense, n, k, warmup=1))
            row["ratio_dense"] = row["dense_us"]["median"] / row["fast_us"]["median"]
        rows.append(row)
    for prev, row in zip(rows, rows[1:]):
        row["growth"] = row["fast_us"]["median"] / prev["fast_us"]["median"]
        row["f_pass_growth"] = row["f_pass_us"]["median"] / prev["f_pass_us"]["median"]
    return rows


# ---------------------------------------------------------------- whole runs
def paper_sim(
    duration: float, repeats: int, realistic: bool = False
) -> tuple[list[float], list[float]]:
    """Wall and CPU time [s] of the paper scenario with both controllers (after a warm-up).

    With ``realistic``, under the ``realistic`` scenario's sensing and actuation.
    """
    from .paper import paper_computed_torque, paper_controller, paper_scenario
    from .robot import Robot
    from .scenarios import REALISTIC_ACTUATION, REALISTIC_SENSING
    from .sim import simulate

    sc = paper_scenario()
    robot = Robot.from_urdf(_twolink_urdf(), gravity=sc.gravity)
    loop: dict[str, Any] = {}
    if realistic:
        loop = {"sensing": REALISTIC_SENSING, "actuation": REALISTIC_ACTUATION}

    def once(d: float) -> tuple[float, float]:
        t0, c0 = time.perf_counter(), time.process_time()
        for ctrl in (paper_controller(), paper_computed_torque(robot)):
            simulate(robot, ctrl, sc.reference, d, q0=sc.q0, uncertainty=sc.uncertainty, **loop)
        return time.perf_counter() - t0, time.process_time() - c0

    once(0.05)  # warm-up: numba cache
    runs = [once(duration) for _ in range(repeats)]
    return [w for w, _ in runs], [c for _, c in runs]


def realistic_ratio(duration: float, repeats: int) -> tuple[list[float], str]:
    """CPU time of :func:`paper_sim` with realistic sensing over without, per repeat (paired)."""
    ratios, ideal_cpu = [], []
    for _ in range(repeats):
        ideal = paper_sim(duration, 1)[1][0]
        real = paper_sim(duration, 1, realistic=True)[1][0]
        ratios.append(real / ideal)
        ideal_cpu.append(ideal)
    return ratios, f"{duration:g} s each, CPU time (ideal median {np.median(ideal_cpu):.3g} s)"


class _TimedStep:
    """A controller whose ``step`` and ``telemetry_row`` are timed [µs] (inside the closed loop)."""

    def __init__(self, controller: Any) -> None:
        self.controller = controller
        self.n = controller.n
        self.name = controller.name
        self.times: list[float] = []
        self.telemetry_times: list[float] = []
        has = getattr(controller, "telemetry", None) is not None
        self.telemetry: Callable[[], dict[str, np.ndarray]] | None = (
            controller.telemetry if has else None
        )

    def reset(self) -> None:
        self.controller.reset()
        self.times = []
        self.telemetry_times = []

    def step(self, *args: Any) -> np.ndarray:
        t0 = time.perf_counter()
        tau = self.controller.step(*args)
        self.times.append((time.perf_counter() - t0) * 1e6)
        return tau  # type: ignore[no-any-return]

    def telemetry_row(self, out: np.ndarray) -> None:
        t0 = time.perf_counter()
        self.controller.telemetry_row(out)
        self.telemetry_times.append((time.perf_counter() - t0) * 1e6)


def loop_breakdown(duration: float) -> list[dict[str, Any]]:
    """Where a step of the paper scenario's loop goes [µs, means], for afismc and ctc.

    The run's wall time per step, split into the controller's ``step``, its
    ``telemetry``, the reference, the plant (``PinocchioPlant.advance`` on
    the run's torques, timed apart) and the rest: the loop itself (checks,
    saturation, recording).
    """
    from .paper import paper_computed_torque, paper_controller, paper_scenario
    from .plants import PinocchioPlant
    from .robot import Robot
    from .sim import simulate
    from .sim.parts import Ticks

    sc = paper_scenario()
    robot = Robot.from_urdf(_twolink_urdf(), gravity=sc.gravity)
    rows = []
    makers = (("afismc", paper_controller), ("ctc", lambda: paper_computed_torque(robot)))
    for name, make in makers:
        simulate(robot, make(), sc.reference, 0.05, q0=sc.q0, uncertainty=sc.uncertainty)
        timed = _TimedStep(make())
        t0 = time.perf_counter()
        res = simulate(robot, timed, sc.reference, duration, q0=sc.q0, uncertainty=sc.uncertainty)  # type: ignore[arg-type]
        steps = res.t.size
        total = (time.perf_counter() - t0) / steps * 1e6
        t0 = time.perf_counter()
        clock = Ticks(sc.reference, steps, sc.dt)  # as the loop reads it: a block at a time
        for k in range(steps):
            clock.at(k)
        reference = (time.perf_counter() - t0) / steps * 1e6
        plant = PinocchioPlant(robot, sc.uncertainty)
        plant.reset(sc.q0, np.zeros(robot.n))
        t0 = time.perf_counter()
        for k in range(steps):
            plant.advance(res.tau[k], sc.dt)
        plant_us = (time.perf_counter() - t0) / steps * 1e6
        step = float(np.mean(timed.times))
        telemetry = float(np.mean(timed.telemetry_times)) if timed.telemetry_times else 0.0
        rows.append(
            {
                "controller": name,
                "total_us": total,
                "step_us": step,
                "telemetry_us": telemetry,
                "reference_us": reference,
                "plant_us": plant_us,
                "loop_us": total - step - telemetry - reference - plant_us,
            }
        )
    return rows


def loop_step_times(robot_name: str, duration: float) -> list[float]:
    """Step cost [µs] of ``afismc-prior`` inside the closed loop on the default arm scenario."""
    from .controllers.registry import CONTROLLERS
    from .scenarios import default_scenario
    from .sim import simulate_scenario

    robot = example_robot(robot_name)
    sc = default_scenario(robot).with_(duration=duration)
    timed = _TimedStep(CONTROLLERS["afismc-prior"](robot, sc))
    simulate_scenario(robot, timed, sc)  # type: ignore[arg-type]
    return timed.times


def loop_latency(
    robot_name: str, controller: str, duration: float, scenario: str | None = None
) -> dict[str, Any]:
    """Set-up time and step latency of ``controller`` inside the closed loop.

    The robot's default scenario over ``duration`` (or the named variant,
    e.g. ``"realistic"``), single process; the latency is the loop's own
    timing of each ``step`` (:func:`genfuzz.metrics.step_latency`).
    """
    from .controllers.registry import CONTROLLERS
    from .metrics import step_latency
    from .scenarios import default_scenario, scenario_variant
    from .sim import simulate_scenario

    robot = example_robot(robot_name)
    sc = default_scenario(robot).with_(duration=duration)
    if scenario is not None:
        sc = scenario_variant(robot, sc, scenario)
    t0 = time.perf_counter()
    ctrl = CONTROLLERS[controller](robot, sc)
    setup = time.perf_counter() - t0
    result = simulate_scenario(robot, ctrl, sc)
    lat = step_latency(result, sc.dt)
    assert lat is not None
    return {
        "robot": robot_name,
        "controller": controller,
        "scenario": scenario or sc.name,
        "duration_s": duration,
        "setup_s": setup,
        **lat.to_dict(),
    }


def _child_env() -> dict[str, str]:
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("MPLBACKEND", "Agg")
    return env


def _twolink_urdf() -> Path:
    """The paper's arm, as the package ships it (a wheel has no ``robots/``)."""
    from .robots.catalogue import OWN_ROBOTS

    return OWN_ROBOTS / "twolink.urdf"


def twolink_run(duration: float | None, repeats: int) -> list[float]:
    """Wall time [s] of ``python -m genfuzz run robots/twolink.urdf`` in a fresh process."""
    urdf = _twolink_urdf()
    times = []
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "genfuzz", "run", str(urdf), "--out", out, "--quiet"]
        if duration is not None:
            cmd += ["--duration", str(duration)]
        for _ in range(repeats + 1):  # the first fills numba's cache if needed
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, env=_child_env())
            times.append(time.perf_counter() - t0)
    return times[1:]


_RSS_SCRIPT = """
import resource, sys
from genfuzz.cli import main
code = main(["run", "panda", "--duration", sys.argv[1], "--out", sys.argv[2], "--quiet"])
print(code, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)
"""


def panda_rss(duration: float) -> tuple[float, str]:
    """Peak RSS [MB] of ``genfuzz run panda --duration <duration>`` in a fresh process."""
    with tempfile.TemporaryDirectory() as tmp:
        child = subprocess.run(
            [sys.executable, "-c", _RSS_SCRIPT, str(duration), str(Path(tmp) / "out")],
            capture_output=True,
            text=True,
            env=_child_env(),
        )
    code, rss = child.stderr.split()[-2:]
    return int(rss) / 1024.0, f"genfuzz run panda --duration {duration:g} (exit {code})"


# ---------------------------------------------------------------- the bench
def run_bench(quick: bool = False, repeats: int | None = None) -> dict[str, Any]:
    """Measure every figure; ``quick`` for a subset that runs in seconds (for tests)."""
    reps = repeats or (1 if quick else 5)
    figures = []
    sim_s = 1.0 if quick else 60.0
    note = "" if sim_s == 60.0 else f"{sim_s:g} s simulated, not 60 s"
    wall, cpu = paper_sim(sim_s, reps)
    cpu_note = f"CPU time median {np.median(cpu):.3g} s (wall is shared with other load)"
    figures.append(_figure("paper_sim", wall, (note + "; " if note else "") + cpu_note))
    if not quick:
        figures.append(_figure("twolink_run", twolink_run(None, min(reps, 3))))
        ratios, how = realistic_ratio(20.0, min(reps, 3))
        figures.append(_figure("realistic_ratio", ratios, how))
    for name, robot_name in (("step_ur5", "ur5"), ("step_panda", "panda")):
        robot = example_robot(robot_name)
        ctrl = controller_for(robot)
        times = step_times(ctrl.step, robot.n, 200 if quick else 5000, warmup=50)
        figures.append(_figure(name, times, "per step along a 1 kHz trajectory"))
    if not quick:
        for name, robot_name in (("step_ur5_loop", "ur5"), ("step_panda_loop", "panda")):
            times = loop_step_times(robot_name, 5.0)
            figures.append(_figure(name, times, "per step of a 5 s run (default arm scenario)"))
        rss, how = panda_rss(10.0)
        figures.append(_figure("panda_rss", [rss], how))
    ns = range(1, 4) if quick else range(1, 21)
    scaling = step_vs_n(
        ns, 100 if quick else 2000, dense_max=2 if quick else 3, reference_max=3 if quick else 7
    )
    breakdown = loop_breakdown(1.0 if quick else 10.0)
    latency = []
    cases = (
        [("ur5", "afismc", None)]
        if quick
        else [
            (r, c, sc)
            for sc in (None, "realistic")
            for r in ("ur5", "panda")
            for c in ("afismc", "afismc-prior")
        ]
    )
    for robot_name, controller, scenario in cases:
        latency.append(loop_latency(robot_name, controller, 1.0 if quick else 20.0, scenario))
    return {
        "machine": machine(),
        "quick": quick,
        "figures": figures,
        "loop_breakdown": breakdown,
        "step_vs_n": scaling,
        "latency": latency,
    }


def format_bench(report: dict[str, Any]) -> str:
    """The report as text tables."""
    m = report["machine"]
    lines = [
        f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy {m['numpy']}, "
        f"pinocchio {m['pinocchio']}, numba {m['numba']} (load {m['load_average_1min']})",
        "",
        f"{'figure':<16}{'target':>10}{'min':>10}{'median':>10}{'max':>10}"
        f"  {'unit':<4} {'met':<4} note",
    ]
    for f in report["figures"]:
        lines.append(
            f"{f['name']:<16}{f['target']:>10.4g}{f['min']:>10.4g}{f['median']:>10.4g}"
            f"{f['max']:>10.4g}  {f['unit']:<4} {'yes' if f['met'] else 'NO':<4} {f['note']}"
        )
    lines += [
        "",
        "a step of the paper scenario's loop [µs, means]: the controller's step and telemetry,",
        "the reference, the plant (PinocchioPlant, RK4), and the loop itself",
        f"{'':<8}{'total':>8}{'step':>8}{'telem.':>8}{'ref.':>8}{'plant':>8}{'loop':>8}",
    ]
    for row in report.get("loop_breakdown", []):
        lines.append(
            f"{row['controller']:<8}"
            + "".join(
                f"{row[k]:>8.1f}"
                for k in (
                    "total_us",
                    "step_us",
                    "telemetry_us",
                    "reference_us",
                    "plant_us",
                    "loop_us",
                )
            )
        )
    lines += [
        "",
        "step cost and memory against n [µs, median] (structure 'auto' of a chain of n joints)",
        f"{'n':>2} {'structure':<14}{'rules':>12}{'firing':>9}{'MiB':>9}{'setup s':>9}"
        f"{'compiled':>10}{'growth':>8}{'F̂ pass':>9}{'growth':>8}{'numpy ref':>11}"
        f"{'ratio':>8}{'dense grid':>12}{'ratio':>9}",
    ]
    for row in report["step_vs_n"]:
        ref = row.get("reference_us", {}).get("median")
        dense = row.get("dense_us", {}).get("median")
        lines.append(
            f"{row['n']:>2} {row.get('structure', 'full'):<14}{row.get('rules', 0):>12,}"
            f"{row.get('firing', 0):>9,}{row.get('mib', 0.0):>9.1f}{row.get('setup_s', 0.0):>9.2f}"
            f"{row['fast_us']['median']:>10.1f}"
            f"{row.get('growth', float('nan')):>8.2f}"
            f"{row['f_pass_us']['median']:>9.2f}{row.get('f_pass_growth', float('nan')):>8.2f}"
            + (
                f"{ref:>11.1f}{row['ratio_reference']:>8.1f}"
                if ref is not None
                else f"{'—':>11}{'':>8}"
            )
            + (f"{dense:>12.1f}{row['ratio_dense']:>9.1f}" if dense is not None else f"{'—':>12}")
        )
    if report.get("latency"):
        lines += ["", *format_latency(report["latency"])]
    return "\n".join(lines)


def format_latency(rows: list[dict[str, Any]]) -> list[str]:
    """The step-latency table: one line per robot × controller × scenario."""
    lines = [
        "step latency inside the closed loop [µs] (period 1 ms)",
        f"{'robot':<7}{'controller':<14}{'scenario':<11}{'setup s':>8}{'median':>9}{'p99':>9}"
        f"{'p99.9':>9}{'max':>9}{'over':>6}{'steps':>8}",
    ]
    for r in rows:
        lines.append(
            f"{r['robot']:<7}{r['controller']:<14}{r['scenario']:<11}{r['setup_s']:>8.2f}"
            f"{r['median_us']:>9.1f}{r['p99_us']:>9.1f}{r['p999_us']:>9.1f}{r['max_us']:>9.0f}"
            f"{r['over_period']:>6}{r['steps']:>8}"
        )
    return lines


def write_bench(path: str | Path, report: dict[str, Any]) -> Path:
    """Write the report as JSON."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return path
