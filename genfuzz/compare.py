"""Controllers × scenarios × robots, side by side: what ``genfuzz compare`` does.

Each (robot, scenario, controller) is one independent :class:`Job`, run by
:func:`run_job` through :func:`genfuzz.runner.simulate_scenario` and measured
by :func:`genfuzz.metrics.compute_metrics`; an :class:`~genfuzz.studies.executor.Executor`
spreads them over processes. The rows are written as ``compare.json``,
``compare.csv``, ``compare.md`` and ``compare.png``.
"""

from __future__ import annotations

import csv
import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ._version import __version__
from .config import ConfigRobot, Study
from .metrics import DEFAULT_TOLERANCE, compute_metrics
from .report import atomic_open, write_json
from .robot import Robot
from .runner import run_one
from .studies.executor import Executor, SerialExecutor

#: A row of ``compare.json``: robot, scenario, controller, then the metrics.
Row = dict[str, Any]

#: Columns of the Markdown table: key, header, digits (None: integer). Units
#: in braces are filled from the rows' joints (``_unit_names``).
TABLE_COLUMNS: tuple[tuple[str, str, int | None], ...] = (
    ("tail_rms_error", "tail RMS e [{e}]", 4),
    ("vs_ctc", "÷ ctc", 2),
    ("max_error_tail", "tail max\\|e\\| [{e}]", 4),
    ("rms_torque", "RMS τ [{tau}]", 1),
    ("effort_total", "∫τ²dt [{tau2}]", 0),
    ("chattering_total", "TV(τ)/s [{tau}/s]", 1),
    ("settling_time_max", "settle [s]", 2),
    ("saturated_steps", "sat. steps", None),
    ("wall_s", "wall [s]", 1),
)


@dataclass(frozen=True)
class Job:
    """One run of a comparison (picklable).

    Attributes:
        robot: The robot to load.
        scenario: Scenario name, or None for the robot's default.
        controller: Controller name (:data:`genfuzz.controllers.registry.CONTROLLERS`).
        study: Settings and gains shared by the comparison.

    """

    robot: ConfigRobot
    scenario: str | None
    controller: str
    study: Study


def make_jobs(
    robots: Sequence[ConfigRobot],
    scenarios: Sequence[str | None],
    controllers: Sequence[str],
    study: Study,
) -> list[Job]:
    """Every (robot, scenario, controller), in that nesting order."""
    return [Job(r, s, c, study) for r in robots for s in scenarios for c in controllers]


def check_jobs(jobs: Sequence[Job]) -> None:
    """Build each job's scenario and controller once, so bad settings fail before any run.

    Raises:
        ConfigError, DimensionError, RobotError: What the first bad job raises.

    """
    seen: set[tuple[ConfigRobot, str | None]] = set()
    for job in jobs:
        key = (job.robot, job.scenario)
        if key in seen:
            continue
        seen.add(key)
        robot = _robot(job.robot)
        scenario = job.study.scenario(robot, job.scenario)
        names = [j.controller for j in jobs if (j.robot, j.scenario) == key]
        job.study.build_controllers(robot, scenario, names)


@functools.lru_cache(maxsize=8)
def _robot(spec: ConfigRobot) -> Robot:
    return spec.load()


def run_job(job: Job) -> Row:
    """Simulate one job and return its row (per-joint metrics as lists)."""
    robot = _robot(job.robot)
    scenario = job.study.scenario(robot, job.scenario)
    controller = job.study.build_controllers(robot, scenario, [job.controller])[job.controller]
    result = run_one(robot.with_gravity(scenario.gravity), scenario, controller, job.controller)
    tolerance = job.study.tolerance or DEFAULT_TOLERANCE
    metrics = compute_metrics(result, scenario.tail_s, tolerance).to_dict()
    row: Row = {
        "robot": robot.name,
        "scenario": scenario.name,
        "controller": job.controller,
        "n": robot.n,
        "joint_names": robot.joint_names,
        "joint_units": robot.units,
        "duration_s": scenario.duration,
        "dt_s": scenario.dt,
    }
    row.update(metrics)
    row.update(summarize(metrics))
    row.update(
        diverged=result.diverged,
        stopped_at=result.stopped_at,
        message=result.message,
        wall_s=result.wall_s,
    )
    return row


def summarize(metrics: dict[str, Any]) -> dict[str, Any]:
    """Whole-arm figures of per-joint metrics.

    ``tail_rms_error`` and ``rms_torque`` are RMS over joints (and time);
    ``max_error_tail`` is the worst joint's; ``effort_total`` and
    ``chattering_total`` sum the joints; ``settling_time_max`` is the last
    joint to settle (None if one never does).
    """
    settle = metrics["settling_time"]
    return {
        "tail_rms_error": _rms(metrics["rms_error_tail"]),
        "rms_error_all": _rms(metrics["rms_error"]),
        "max_error_tail": _max(metrics["max_abs_error_tail"]),
        "rms_torque": _rms(metrics["rms_tau"]),
        "effort_total": float(sum(metrics["effort"])),
        "chattering_total": float(sum(metrics["chattering"])),
        "settling_time_max": None if any(x is None for x in settle) else max(settle),
    }


def compare(
    jobs: Sequence[Job],
    executor: Executor | None = None,
    done: Callable[[int, Job, Row], None] | None = None,
) -> list[Row]:
    """Run ``jobs`` (serially if no executor) and return their rows in job order.

    Each row also gets ``vs_ctc``: its tail RMS error over ``ctc``'s on the
    same robot and scenario (None when ``ctc`` did not run).
    """
    rows = (executor or SerialExecutor()).map(run_job, list(jobs), done)
    ctc = {
        (r["robot"], r["scenario"]): r["tail_rms_error"] for r in rows if r["controller"] == "ctc"
    }
    for r in rows:
        ref = ctc.get((r["robot"], r["scenario"]))
        value = r["tail_rms_error"]
        r["vs_ctc"] = value / ref if ref and value is not None and math.isfinite(value) else None
    return rows


def write_outputs(
    rows: Sequence[Row],
    out: str | Path,
    *,
    command: str = "",
    figure: bool = True,
    markdown: str | Path | None = None,
) -> list[Path]:
    """Write ``compare.json``, ``compare.csv``, ``compare.md`` (and ``compare.png``).

    Args:
        rows: Rows of :func:`compare`.
        out: Output folder.
        command: The command line, quoted in the Markdown.
        figure: Whether to draw the bar chart.
        markdown: Also write the Markdown report here (e.g. docs/results.md),
            with the chart linked relative to it.

    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = [write_json(out / "compare.json", list(rows))]
    files.append(write_rows_csv(out / "compare.csv", rows))
    chart = out / "compare.png"
    if figure:
        files.append(bar_chart(rows, chart))
    files.append(
        _write_text(
            out / "compare.md", markdown_report(rows, command, chart.name if figure else None)
        )
    )
    if markdown is not None:
        markdown = Path(markdown)
        link = _relative(chart, markdown.parent) if figure else None
        files.append(_write_text(markdown, markdown_report(rows, command, link)))
    return files


def markdown_table(rows: Sequence[Row]) -> str:
    """One line per row: robot, scenario, controller and :data:`TABLE_COLUMNS`."""
    names = _unit_names(rows)
    head = ["robot", "scenario", "controller"] + [h.format(**names) for _, h, _ in TABLE_COLUMNS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * 3 + "---:|" * len(TABLE_COLUMNS)]
    for r in rows:
        cells = [r["robot"], r["scenario"], r["controller"]]
        for key, _, digits in TABLE_COLUMNS:
            cells.append(_cell(r.get(key), digits))
        if r["diverged"]:
            cells[2] += " (diverged)"
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(lines)


def markdown_report(rows: Sequence[Row], command: str = "", chart: str | None = None) -> str:
    """The Markdown report: how it was made, the table, notes, the chart."""
    parts = ["# Comparison", ""]
    if command:
        parts += ["Produced by (genfuzz " + __version__ + "):", "", "```bash", command, "```", ""]
    durations = sorted({(r["robot"], r["duration_s"], r["tail_s"]) for r in rows})
    parts.append(
        "Runs: "
        + "; ".join(f"{name} {d:g} s (tail: last {t:g} s)" for name, d, t in durations)
        + ". Whole-arm figures: RMS over joints (tail RMS e, RMS τ), worst joint "
        "(tail max|e|), sum over joints (∫τ²dt, TV(τ)/s = total variation of τ per "
        "second), last joint to settle inside ±"
        + ", ".join(sorted({f"{r['tolerance']:g}" for r in rows}))
        + " rad (— : never). ÷ ctc: tail RMS e over computed torque's. Per-joint values "
        "are in compare.json and compare.csv."
    )
    parts += ["", markdown_table(rows), ""]
    findings = _findings(rows)
    if findings:
        parts += ["Per robot and scenario (lowest tail RMS e first):", "", *findings, ""]
    for r in rows:
        if r["diverged"]:
            parts.append(f"- {r['robot']} / {r['scenario']} / {r['controller']}: {r['message']}")
    if chart:
        parts += ["", f"![tail RMS error per controller]({chart})", ""]
    return "\n".join(parts).rstrip() + "\n"


def _unit_names(rows: Sequence[Row]) -> dict[str, str]:
    """Units of the rows' joints for the headers: rad and N·m, m and N, or both."""
    units = [u for r in rows for u in r.get("joint_units") or ["rad"] * r["n"]]
    rotary, linear = "rad" in units or not units, "m" in units
    pick = [x for x, used in ((0, rotary), (1, linear)) if used]
    return {
        "e": "|".join(("rad", "m")[i] for i in pick),
        "tau": "|".join(("N·m", "N")[i] for i in pick),
        "tau2": "|".join(("N²m²s", "N²s")[i] for i in pick),
    }


def _findings(rows: Sequence[Row]) -> list[str]:
    groups: dict[tuple[str, str], list[Row]] = {}
    for r in rows:
        groups.setdefault((r["robot"], r["scenario"]), []).append(r)
    lines = []
    for (robot, scenario), group in groups.items():
        ok = [r for r in group if not r["diverged"] and r["tail_rms_error"] is not None]
        ranked = sorted(ok, key=lambda r: r["tail_rms_error"])
        order = " < ".join(f"{r['controller']} {_cell(r['tail_rms_error'], 4)}" for r in ranked)
        failed = [r["controller"] for r in group if r not in ok]
        extra = f"; diverged: {', '.join(failed)}" if failed else ""
        lines.append(f"- **{robot} / {scenario}**: {order} {_unit_names(group)['e']}{extra}")
    return lines


def write_rows_csv(path: str | Path, rows: Sequence[Row]) -> Path:
    """One line per row; per-joint lists as ``key[j]`` columns (blank beyond a robot's n)."""
    width = max((r["n"] for r in rows), default=0)
    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys and k != "joint_names":
                keys.append(k)
    header: list[str] = []
    for k in keys:
        if any(isinstance(r.get(k), list) for r in rows):
            header += [f"{k}[{j}]" for j in range(width)]
        else:
            header.append(k)
    with atomic_open(path) as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for r in rows:
            line: list[Any] = []
            for k in keys:
                v = r.get(k)
                if any(isinstance(x.get(k), list) for x in rows):
                    vals = list(v) if isinstance(v, list) else []
                    line += [_csv(x) for x in vals] + [""] * (width - len(vals))
                else:
                    line.append(_csv(v))
            writer.writerow(line)
    return Path(path)


def bar_chart(rows: Sequence[Row], path: str | Path) -> Path:
    """Tail RMS error per controller (log scale), one panel per robot and scenario."""
    from .report.figures import _pyplot, _save

    plt = _pyplot()
    robots = list(dict.fromkeys(r["robot"] for r in rows))
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    fig, axes = plt.subplots(
        len(robots),
        len(scenarios),
        figsize=(
            1.2 + 0.55 * len(controllers) * len(scenarios) + 1.2 * len(scenarios),
            1.0 + 2.6 * len(robots),
        ),
        squeeze=False,
    )
    by_key = {(r["robot"], r["scenario"], r["controller"]): r for r in rows}
    palette = [f"C{i}" for i in range(10) if i != 3]  # no red: red marks divergence
    colours = {c: palette[i % len(palette)] for i, c in enumerate(controllers)}
    for i, robot in enumerate(robots):
        for k, scenario in enumerate(scenarios):
            ax = axes[i, k]
            for x, c in enumerate(controllers):
                r = by_key.get((robot, scenario, c))
                if r is None:
                    continue
                value = r["tail_rms_error"]
                if r["diverged"] or value is None or not math.isfinite(value):
                    ax.plot([x], [1.0], "rx", ms=10)
                    continue
                ax.bar([x], [value], color=colours[c])
            ax.set_yscale("log")
            ax.set_xticks(range(len(controllers)))
            ax.set_xticklabels(controllers, rotation=35, ha="right", fontsize=8)
            ax.set_title(f"{robot} — {scenario}", fontsize=10)
            ax.grid(alpha=0.3, axis="y", which="both")
            if k == 0:
                ax.set_ylabel(f"tail RMS e [{_unit_names(rows)['e']}]")
    fig.suptitle("tail RMS tracking error (red x: diverged)")
    fig.tight_layout()
    return _save(fig, Path(path))


def _rms(values: Sequence[float | None]) -> float | None:
    xs = [x for x in values if x is not None]
    if not xs or len(xs) != len(values) or any(math.isnan(x) for x in xs):
        return None
    return math.sqrt(sum(x * x for x in xs) / len(xs))


def _max(values: Sequence[float | None]) -> float | None:
    xs = [x for x in values if x is not None and not math.isnan(x)]
    return max(xs) if xs and len(xs) == len(values) else None


def _cell(value: Any, digits: int | None) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    if digits is None:
        return str(int(value))
    if digits >= 3 and abs(value) < 10 ** -(digits - 1) and value != 0:
        return f"{value:.2e}"
    return f"{value:.{digits}f}"


def _csv(value: Any) -> Any:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return value


def _write_text(path: Path, text: str) -> Path:
    with atomic_open(path) as fh:
        fh.write(text)
    return path


def _relative(target: Path, start: Path) -> str:
    import os

    return Path(os.path.relpath(target.resolve(), start.resolve())).as_posix()
