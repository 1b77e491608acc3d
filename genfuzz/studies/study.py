"""Run a Monte Carlo study: plan its tasks, run the missing ones, report.

``genfuzz study FILE --out DIR`` is :func:`run_study`: every (robot,
sample, controller) is a :class:`~genfuzz.studies.task.Task`; those whose row
is not yet in ``DIR/rows.jsonl`` go to an
:class:`~genfuzz.studies.executor.Executor`, and each row is stored the
moment it comes back. Once all are there, the statistics, figures and the
report are written from the rows on disk.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..controllers.registry import CONTROLLERS, parse_controllers
from ..exceptions import ConfigError, DimensionError
from ..report import atomic_open, write_json
from .executor import Executor
from .sample import check_values, make_sample
from .spec import MonteCarloStudy
from .statistics import summarize_rows
from .store import ROWS, Key, RowStore
from .task import RobotRef, Row, Task, make_task, run_task

#: Called as each row arrives: (rows done, rows to do, the row).
OnRow = Callable[[int, int, Row], None]


@dataclass
class Plan:
    """The tasks of a study and their keys, in (robot, sample, controller) order.

    Attributes:
        study: The study.
        robots: Robot references and the names their rows carry.
        controllers: Controller names.
        samples: Sample indices.
        tasks: One per (robot, sample, controller).
        keys: The row key of each task.

    """

    study: MonteCarloStudy
    robots: list[tuple[RobotRef, str]]
    controllers: list[str]
    samples: list[int]
    tasks: list[Task] = field(default_factory=list)
    keys: list[Key] = field(default_factory=list)


@dataclass
class StudyRun:
    """What :func:`run_study` did.

    Attributes:
        out: The study folder.
        rows: Every row of the plan, in plan order.
        stats: Statistics per robot × controller.
        computed: Rows computed by this call.
        reused: Rows found in ``rows.jsonl``.
        wall_s: Wall time spent computing [s].
        files: Files written.

    """

    out: Path
    rows: list[Row]
    stats: list[dict[str, Any]]
    computed: int
    reused: int
    wall_s: float
    files: list[Path] = field(default_factory=list)


def plan_study(
    study: MonteCarloStudy,
    *,
    controllers: Sequence[str] | None = None,
    samples: Sequence[int] | None = None,
    gains: dict[str, dict[str, Any]] | None = None,
) -> Plan:
    """The tasks of ``study``, each controller and gain checked on sample 0.

    Args:
        study: The study.
        controllers: Controller names instead of the file's.
        samples: Sample indices instead of ``range(study.samples)``.
        gains: Controller name → gains instead of the file's.

    Raises:
        ConfigError: No robot, two robots of one name, a bad gain, or a
            setting that does not fit a robot.

    """
    if not study.config.robots:
        raise ConfigError(
            "robot", None, "", message=f"{study.source}: a study needs robot = … (names or URDFs)"
        )
    from .. import limits

    names = parse_controllers(list(controllers or study.controllers))
    count = study.samples if samples is None else len(samples)
    limits.check_count(
        limits.STUDY_SAMPLES, count, "samples", f"{study.source}: {count} samples exceed"
    )
    indices = list(range(study.samples)) if samples is None else list(samples)
    gains = gains or {}
    robots: list[tuple[RobotRef, str]] = []
    for spec in study.config.robots:
        ref = RobotRef.from_spec(spec)
        robot = ref.load()
        if robot.name in [name for _, name in robots]:
            raise ConfigError(
                "robot", robot.name, "", message=f"{study.source}: robot {robot.name!r} twice"
            )
        robots.append((ref, robot.name))
        _check(study, robot, names, gains)
    plan = Plan(study, robots, names, indices)
    for ref, name in robots:
        for i in indices:
            for c in names:
                task = make_task(study, ref, c, i, gains.get(c))
                plan.tasks.append(task)
                plan.keys.append((name, c, i, task.hash))
    return plan


def _check(
    study: MonteCarloStudy, robot: Any, names: Sequence[str], gains: dict[str, dict[str, Any]]
) -> None:
    """Build the base scenario and each controller once, so bad settings fail before any run."""
    scenarios = study.config.scenarios
    base = study.config.scenario(robot, scenarios[0] if scenarios else None)
    check_values(study, base, study.source)
    sample = make_sample(study, robot.with_gravity(base.gravity), base, 0)
    nominal = sample.nominal.with_gravity(sample.scenario.gravity)
    for c in names:
        g = gains.get(c, study.gains(c))
        try:
            CONTROLLERS[c](nominal, sample.scenario, **g)
        except (ConfigError, DimensionError) as exc:
            raise ConfigError(
                f"controllers.{c}", g, "", message=f"{study.source}: controllers.{c}: {exc}"
            ) from None


def study_files(plan: Plan) -> list[str]:
    """The files a study writes into its folder (rows, report, each robot's figures)."""
    names = [ROWS, "study.json", "study.md"]
    for stem in figure_stems(plan).values():
        names += [f"spread_{stem}.png", f"sensitivity_{stem}.png"]
    return names


def figure_stems(plan: Plan) -> dict[str, str]:
    """Robot name → the part of its figures' file names: one safe name each, never a path."""
    from ..report.folder import safe_folder_name

    stems: dict[str, str] = {}
    for _, name in plan.robots:
        stem = safe_folder_name(name)
        if stem in stems.values():  # two names that clean to one: number the second
            stem = f"{stem}-{len(stems) + 1}"
        stems[name] = stem
    return stems


def check_study_folder(out: Path, names: Sequence[str] = (ROWS,), marker: str = ROWS) -> None:
    """Refuse, before any work, a folder this study (or tuning) cannot or must not write.

    The folder rule of every command (``genfuzz.report.folder.check_output_folder``):
    a file, a symbolic link, a folder of the user's files (no manifest and no
    ``marker``), a user's file of one of ``names``, or a folder another
    genfuzz process is writing (its lock) is refused. A folder of an earlier
    genfuzz without a manifest but with ``marker`` counts its ``names`` as
    genfuzz's.

    Raises:
        OutputError: ``out`` cannot hold this study.

    """
    from ..report.folder import check_output_folder, read_manifest

    legacy = out.is_dir() and read_manifest(out) is None and (out / marker).is_file()
    check_output_folder(out, marker, () if legacy else names)


@contextmanager
def study_folder(out: Path, names: Sequence[str], marker: str = ROWS) -> Iterator[None]:
    """Hold ``out``'s lock while a study or tuning writes it, its files in its manifest.

    ``names`` (what will be written) go into the manifest first, so that a
    run stopped half-way leaves a folder genfuzz knows as its own and the same
    command resumes into it; a second study or tuning into it meanwhile is
    refused (``is busy``).

    Raises:
        OutputError: The folder fails :func:`check_study_folder`, or is busy.

    """
    from ..report.folder import output_lock, record_written

    check_study_folder(out, names, marker)
    with output_lock(out):
        out.mkdir(parents=True, exist_ok=True)
        record_written(out, names)
        yield


def compute(
    plan: Plan, store: RowStore, executor: Executor, on_row: OnRow | None = None
) -> tuple[int, float]:
    """Run the plan's tasks whose rows ``store`` lacks, storing each row as it arrives.

    Returns:
        (rows computed, wall time [s]).

    """
    missing = [t for t, k in zip(plan.tasks, plan.keys) if k not in store]
    start = time.perf_counter()
    done = 0
    for _, row in executor.as_completed(run_task, missing):
        store.append(row)
        done += 1
        if on_row is not None:
            on_row(done, len(missing), row)
    return done, time.perf_counter() - start


def run_study(
    plan: Plan,
    out: str | Path,
    executor: Executor,
    *,
    on_row: OnRow | None = None,
    figures: bool = True,
    command: str = "",
    source_file: str | Path | None = None,
) -> StudyRun:
    """Compute what ``out/rows.jsonl`` lacks, then write the statistics, figures and report.

    An interruption (Ctrl-C, SIGTERM as KeyboardInterrupt, a
    :class:`~genfuzz.exceptions.ClusterError`) propagates after every
    finished row is on disk; the same call again computes only the rest.

    Args:
        plan: What to run (:func:`plan_study`).
        out: The study folder.
        executor: Where the tasks run.
        on_row: Called as each row arrives.
        figures: Whether to draw the figures.
        command: The command line, quoted in the report.
        source_file: The study file, copied into ``out``.

    """
    from ..report.folder import MANIFEST, copy_into

    out = Path(out)
    names = study_files(plan)
    with study_folder(out, names):
        with RowStore(out) as store:
            source = Path(source_file) if source_file is not None else None
            if source is not None and source.name not in (*names, MANIFEST):
                copy_into(source, out)  # never over a file the study writes (rows.jsonl …)
            reused = sum(k in store for k in plan.keys)
            computed, wall = compute(plan, store, executor, on_row)
            rows = [store.rows[k] for k in plan.keys]
        run = StudyRun(out, rows, summarize_rows(rows, plan.study.seed), computed, reused, wall)
        run.files = write_report(plan, run, command=command, figures=figures, executor=executor)
    return run


def write_report(
    plan: Plan, run: StudyRun, *, command: str = "", figures: bool = True, executor: Any = None
) -> list[Path]:
    """Write ``study.json``, ``study.md`` and the figures (``spread_*``, ``sensitivity_*``)."""
    from .figures import sensitivity_figure, spread_figure
    from .report import markdown_report

    out = run.out
    files: list[Path] = []
    pictures: list[tuple[str, str]] = []
    if figures:
        stems = figure_stems(plan)
        for _, name in plan.robots:
            rows = [r for r in run.rows if r["robot"] == name]
            path = spread_figure(
                rows,
                out / f"spread_{stems[name]}.png",
                f"{name}: spread over "
                f"{len(plan.samples)} samples (box: quartiles, whiskers: 5–95 %)",
            )
            files.append(path)
            pictures.append((f"{name}: spread per controller", path.name))
            sens = sensitivity_figure(
                rows,
                out / f"sensitivity_{stems[name]}.png",
                f"{name}: tail RMS error against each sampled parameter",
            )
            if sens is not None:
                files.append(sens)
                pictures.append((f"{name}: error against each parameter", sens.name))
    study = plan.study
    description = [
        f"{len(plan.samples)} samples (seed {study.seed}) × controllers "
        f"{', '.join(plan.controllers)} × robots {', '.join(n for _, n in plan.robots)}; "
        f"{run.rows[0]['duration_s']:g} s simulated each"
        if run.rows
        else "no rows",
        "sampled: "
        + ("; ".join(f"`{name}` ~ {d.describe()}" for name, d in study.distributions) or "nothing"),
    ]
    throughput = ""
    if run.computed:
        rate = run.computed / run.wall_s if run.wall_s > 0 else float("inf")
        where = getattr(executor, "description", "") or ""
        throughput = (
            f"this call computed {run.computed} runs in {run.wall_s:.1f} s "
            f"({rate:.2f} runs/s, {rate / max(len(plan.controllers), 1):.2f} samples/s"
            f"{', ' + where if where else ''}); {run.reused} rows were already in {ROWS}"
        )
    elif run.reused:
        throughput = f"all {run.reused} rows were already in {ROWS} (nothing computed)"
    data = {
        "source": study.source,
        "command": command,
        "samples": len(plan.samples),
        "seed": study.seed,
        "controllers": plan.controllers,
        "robots": [name for _, name in plan.robots],
        "distributions": {
            name: {"kind": d.kind, "args": list(d.args)} for name, d in study.distributions
        },
        "hashes": sorted({k[3] for k in plan.keys}),
        "computed": run.computed,
        "reused": run.reused,
        "wall_s": run.wall_s,
        "statistics": run.stats,
    }
    files.append(write_json(out / "study.json", data))
    text = markdown_report(
        run.stats, command=command, description=description, figures=pictures,
        throughput=throughput,
    )  # fmt: skip
    with atomic_open(out / "study.md") as fh:
        fh.write(text)
    files.append(out / "study.md")
    return files
