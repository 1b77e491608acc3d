r"""Gain tuning over sampled scenarios: ``genfuzz tune ROBOT --controller NAME``.

Each optuna trial (TPE, seeded) proposes gains as factors of the
controller's defaults (log-uniform in [1/F, F]), runs them on the same K
training samples of a study (indices 0 … K − 1) and scores

.. math::

    J = \begin{cases} p_{95}(\text{tail RMS } e) & \text{if } \operatorname{med} TV
        \le \operatorname{med} TV^{\text{def}} \\
        \max(p_{95}, p_{95}^{\text{def}}) + w\, p_{95}^{\text{def}}
        \Big(\frac{\operatorname{med} TV}{\operatorname{med} TV^{\text{def}}} - 1\Big)
        & \text{otherwise,} \end{cases}

the 95th percentile of the tail RMS error, where the median chattering (TV:
total variation of τ per second) is no more than the defaults'; a trial that
chatters more scores no better than the defaults, whatever its error, so the
best gains never buy tracking with chattering. The defaults are trial 0, so
the best trial is never worse than them on the training samples.

Where it runs: the client keeps the optuna study (a ``JournalStorage`` file
in the output folder; optuna's ``DaskStorage`` needs the separate
``optuna-integration`` package, and is not needed here since only the
client touches the storage) and sends each trial's K samples as K tasks to
the executor, so one trial is spread over all workers of the cluster. Every
row goes to ``rows.jsonl`` (keyed by a hash that includes the gains), so an
interrupted tuning, run again, continues its trials and recomputes no
finished sample.

At the end the best gains are written to ``gains.toml`` and compared with
the defaults on H held-out samples (indices from :data:`HOLDOUT_START`,
never tuned on).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from ..config import ConfigRobot
from ..controllers.registry import CONTROLLERS
from ..exceptions import ConfigError, OutputError
from ..report import atomic_open, write_json
from ..scenarios import parse_scenarios
from .executor import Executor
from .journal import JOURNAL, check_journal, replaying
from .spec import MonteCarloStudy, fingerprint, load_montecarlo, parse_montecarlo
from .statistics import quantile, values
from .store import ROWS, RowStore
from .study import plan_study
from .task import RobotRef, Row, Task, make_task, run_task

#: Gains tuned per controller (public names, passed as ``**gains``).
TUNABLE: dict[str, tuple[str, ...]] = {
    "afismc": ("c", "k", "phi", "eta", "gamma_f", "gamma_m", "gamma_rho", "rho0", "rho_deadzone"),
    "afismc-prior": (
        "c", "k", "phi", "eta", "gamma_f", "gamma_m", "gamma_rho", "rho0", "rho_deadzone",
    ),
    "smc": ("lam", "k", "phi"),
    "ctc": ("kp", "kv"),
    "slotine-li": ("lam", "kd", "gamma"),
    "pdg": ("kp", "kd"),
}  # fmt: skip

#: Search range of each gain: factor of its default in [1/F, F] (log-uniform).
FACTOR = 4.0
#: Wider for learning rates.
RATE_FACTOR = 10.0

#: Weight w of the chattering penalty.
CHATTER_WEIGHT = 1.0

#: J of a diverged trial where the defaults diverge too [rad]: above any tail error.
DIVERGED_J = 1e6

#: Files a tuning writes into its folder.
TUNE_FILES = (
    "gains.toml",
    "tune.md",
    "tune.json",
    "tune_history.png",
    "tune_holdout.png",
    ROWS,
    JOURNAL,
)

#: First held-out sample index (training samples are 0 … K − 1).
HOLDOUT_START = 1_000_000

#: Samples of a tuning when no study file is given (the robot is added).
DEFAULT_TUNING_STUDY = """\
duration = 8.0
[study]
seed = 7
[study.payload]
mass = { uniform = [0.0, 3.0] }
time = { uniform = [1.0, 4.0] }
[study.friction]
scale = { uniform = [0.0, 2.0] }
[study.initial]
offset = { normal = [0.0, 0.02] }
[study.model_error]
mass = 0.2
inertia = 0.2
"""


@dataclass
class TuneReport:
    """What :func:`run_tune` found.

    Attributes:
        gains: The best gains (absolute values, ``**gains`` of the factory).
        defaults: The defaults they are factors of.
        train: Objective parts of the defaults and of the best trial.
        holdout: Held-out p95 tail RMS error and median chattering, default and tuned.
        gains_file: Where ``gains.toml`` was written.
        files: Other files written.
        summary: Lines for the terminal.

    """

    gains: dict[str, Any]
    defaults: dict[str, Any]
    train: dict[str, Any]
    holdout: dict[str, Any]
    gains_file: Path
    files: list[Path] = field(default_factory=list)
    summary: str = ""


def tuning_study(
    robot: str, config: str | Path | None, samples: int, scenario: str | None = None
) -> MonteCarloStudy:
    """The study whose samples a tuning runs on, for ``robot`` (in ``scenario`` if given)."""
    import tomllib

    if config is None:
        study = parse_montecarlo(tomllib.loads(DEFAULT_TUNING_STUDY), source="<default tuning>")
    else:
        study = load_montecarlo(config)
    one_robot = replace(study.config, robots=(ConfigRobot(robot),))
    if scenario is not None:  # the named scenario (issue 20: ``--scenario realistic``)
        one_robot = replace(one_robot, scenarios=tuple(parse_scenarios([scenario])))
    return replace(study, config=one_robot, samples=samples)


def check_tune(
    robot: str,
    controller: str,
    config: str | Path | None,
    samples: int,
    seed: int = 0,
    scenario: str | None = None,
) -> MonteCarloStudy:
    """The tuning study, with the controller, robot, gains and settings checked.

    Raises:
        ConfigError: An untunable controller, a seed out of [0, 2³²), a bad
            study file or gain.
        RobotError: The robot cannot be loaded.

    """
    _check_tunable(controller)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise ConfigError("--seed", seed, "", message=f"--seed must be in [0, 2**32), got {seed}")
    study = tuning_study(robot, config, samples, scenario)
    plan_study(study, controllers=[controller], samples=[0])
    return study


def default_gains(study: MonteCarloStudy, controller: str) -> dict[str, Any]:
    """The tunable gains of ``controller`` as its factory builds them for the nominal robot."""
    _check_tunable(controller)
    robot = RobotRef.from_spec(study.config.robots[0]).load()
    names = study.config.scenarios
    base = study.config.scenario(robot, names[0] if names else None)
    model = robot.with_gravity(base.gravity)
    built = CONTROLLERS[controller](model, base, **study.gains(controller))
    source = getattr(built, "gains", built)
    out: dict[str, Any] = {}
    for name in TUNABLE[controller]:
        value = np.asarray(getattr(source, name), dtype=float)
        out[name] = float(value.flat[0]) if np.all(value == value.flat[0]) else value.tolist()
    return out


def _check_tunable(controller: str) -> None:
    if controller not in TUNABLE:
        raise ConfigError(
            "--controller",
            controller,
            "",
            message=f"--controller: cannot tune {controller!r}; tunable: {', '.join(TUNABLE)}",
        )


def scaled(defaults: dict[str, Any], factors: dict[str, float]) -> dict[str, Any]:
    """Gains = factor × default (per joint or per entry where the default is a nested list)."""
    out: dict[str, Any] = {}
    for name, d in defaults.items():
        f = factors[name]
        out[name] = (f * np.asarray(d, dtype=float)).tolist() if isinstance(d, list) else f * d
    return out


def objective_parts(rows: Sequence[Row]) -> dict[str, float]:
    """p95 tail RMS error [rad] and median chattering [N·m/s] of a trial's rows."""
    return {
        "p95": quantile(values(rows, "tail_rms_error"), 0.95),
        "chattering": quantile(values(rows, "chattering"), 0.5),
        "diverged": float(np.mean([bool(r["diverged"]) for r in rows])),
    }


def objective(parts: dict[str, float], base: dict[str, float]) -> float:
    """J of the module docstring, always a finite number (optuna's journal is JSON).

    A trial with a diverged sample ("diverged counts as ∞") scores 100 × the
    defaults' p95, or :data:`DIVERGED_J` where the defaults diverge too, so
    it is never the best while any trial holds; where the defaults diverge,
    a trial that does not scores its p95 alone.
    """
    if not math.isfinite(parts["p95"]) or not math.isfinite(parts["chattering"]):
        worse = 100.0 * base["p95"]
        return worse if math.isfinite(worse) and worse > 0 else DIVERGED_J
    if not math.isfinite(base["p95"]) or not base["chattering"] > 0:
        return parts["p95"]
    if not math.isfinite(base["chattering"]):
        return parts["p95"]
    excess = parts["chattering"] / base["chattering"] - 1.0
    if excess <= 0.0:
        return parts["p95"]
    value = max(parts["p95"], base["p95"]) + CHATTER_WEIGHT * base["p95"] * excess
    return value if math.isfinite(value) else DIVERGED_J


def _rows(
    tasks: list[Task], store: RowStore, executor: Executor, study: MonteCarloStudy
) -> list[Row]:
    name = RobotRef.from_spec(study.config.robots[0]).load().name
    keys = [(name, t.controller, t.sample, t.hash) for t in tasks]
    missing = [t for t, k in zip(tasks, keys) if k not in store]
    for _, row in executor.as_completed(run_task, missing):
        store.append(row)
    return [store.rows[k] for k in keys]


def run_tune(
    robot: str,
    controller: str,
    out: str | Path,
    executor: Executor,
    *,
    trials: int = 40,
    samples: int = 8,
    holdout: int = 40,
    seed: int = 0,
    config: str | Path | None = None,
    progress: TextIO | None = None,
    command: str = "",
    scenario: str | None = None,
) -> TuneReport:
    """Tune ``controller`` on ``robot`` (see the module docstring).

    Args:
        robot: Robot name or URDF path.
        controller: One of :data:`TUNABLE`.
        out: Folder: ``gains.toml``, ``tune.md``, ``tune.json``, figures,
            ``rows.jsonl`` and ``optuna.journal``.
        executor: Where the samples run.
        trials: Trials in total (trials of an earlier call count).
        samples: K training samples per trial.
        holdout: H held-out samples of the final comparison.
        seed: Seed of the TPE sampler.
        config: Study file of the samples (its robot is replaced by ``robot``);
            :data:`DEFAULT_TUNING_STUDY` if None.
        progress: Stream for a line per trial.
        command: The command line, quoted in the report.
        scenario: A named scenario (``realistic``) the samples run in, over the
            study file's; None: the file's.

    """
    from .study import study_folder

    out = Path(out)
    study = check_tune(robot, controller, config, samples, seed, scenario)
    with study_folder(out, TUNE_FILES, marker=JOURNAL):
        return _tune(
            study, robot, controller, out, executor, trials=trials, samples=samples,
            holdout=holdout, seed=seed, progress=progress, command=command,
        )  # fmt: skip


def _tune(
    study: MonteCarloStudy,
    robot: str,
    controller: str,
    out: Path,
    executor: Executor,
    *,
    trials: int,
    samples: int,
    holdout: int,
    seed: int,
    progress: TextIO | None,
    command: str,
) -> TuneReport:
    """:func:`run_tune` in its locked folder."""
    journal = out / JOURNAL
    check_journal(journal)  # before any sample runs: a tampered journal is one line
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend
    from optuna.trial import TrialState

    from .gains import write_gains

    ref = RobotRef.from_spec(study.config.robots[0])
    robot_name = ref.load().name
    defaults = default_gains(study, controller)
    file_gains = study.gains(controller)
    train = list(range(samples))
    store = RowStore(out)

    def tasks(gains: dict[str, Any], indices: Sequence[int]) -> list[Task]:
        return [make_task(study, ref, controller, i, {**file_gains, **gains}) for i in indices]

    base = objective_parts(_rows(tasks({}, train), store, executor, study))
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    key = fingerprint(robot_name, controller, study.scenario_data, samples, defaults, FACTOR)
    study_name = f"genfuzz-{robot_name}-{controller}-{key}"
    with replaying(journal):
        storage = JournalStorage(JournalFileBackend(str(journal)))
        others = [s.study_name for s in storage.get_all_studies() if s.study_name != study_name]
        if others:
            raise OutputError(
                out,
                f"holds another tuning ({others[0]}); give another --out for "
                f"{robot_name} {controller} with these samples",
            )
        opt = optuna.create_study(
            storage=storage,
            study_name=study_name,
            sampler=optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=10),
            direction="minimize",
            load_if_exists=True,
        )
        if not opt.trials:
            opt.enqueue_trial({name: 1.0 for name in defaults})  # trial 0: the defaults
        _check_trials(journal, opt.trials, defaults)
        running = opt.get_trials(states=(TrialState.RUNNING,))

    def suggest(trial: optuna.trial.Trial) -> dict[str, float]:
        return {
            name: trial.suggest_float(name, 1.0 / _factor(name), _factor(name), log=True)
            for name in defaults
        }

    def evaluate(trial: optuna.trial.Trial) -> None:
        gains = scaled(defaults, suggest(trial))
        parts = objective_parts(_rows(tasks(gains, train), store, executor, study))
        for k, v in parts.items():
            trial.set_user_attr(k, v if math.isfinite(v) else None)
        value = objective(parts, base)
        opt.tell(trial, value)
        if progress is not None:
            done = sum(t.state == TrialState.COMPLETE for t in opt.trials)
            progress.write(
                f"trial {trial.number} ({done}/{trials}): J = {value:.4g}, p95 tail RMS "
                f"{parts['p95']:.4g} rad, chattering {parts['chattering']:.4g} N·m/s "
                f"(best J {opt.best_value:.4g})\n"
            )
            progress.flush()

    for frozen in running:
        # asked but never told (an interrupted call): finish it with its own params;
        # optuna has no public way from a FrozenTrial back to its Trial
        evaluate(optuna.trial.Trial(opt, frozen._trial_id))
    while sum(t.state == TrialState.COMPLETE for t in opt.trials) < trials:
        evaluate(opt.ask())

    with replaying(journal):
        best = opt.best_trial
        gains = scaled(defaults, {name: best.params[name] for name in defaults})
        best_parts = {k: best.user_attrs.get(k) for k in ("p95", "chattering", "diverged")}

    held = list(range(HOLDOUT_START, HOLDOUT_START + holdout))
    default_rows = _rows(tasks({}, held), store, executor, study)
    tuned_rows = _rows(tasks(gains, held), store, executor, study)
    store.close()
    d, t = objective_parts(default_rows), objective_parts(tuned_rows)
    ratio = t["p95"] / d["p95"] if d["p95"] > 0 and math.isfinite(d["p95"]) else math.nan
    held_out = {
        "samples": holdout,
        "default": d,
        "tuned": t,
        "p95_ratio": ratio,
        "chattering_ratio": t["chattering"] / d["chattering"] if d["chattering"] else math.nan,
        "passes": bool(ratio <= 0.7 and t["chattering"] <= d["chattering"]),
    }
    header = [
        command or f"genfuzz tune {robot} --controller {controller} --trials {trials}",
        f"robot {robot_name}, {trials} trials × {samples} samples, best trial {best.number}",
        f"held out ({holdout} samples): p95 tail RMS {t['p95']:.4g} rad vs default "
        f"{d['p95']:.4g} (× {ratio:.2f}); median chattering {t['chattering']:.4g} vs "
        f"{d['chattering']:.4g} N·m/s",
    ]
    gains_file = write_gains(out / "gains.toml", {controller: {**file_gains, **gains}}, header)
    report = TuneReport(
        gains=gains,
        defaults=defaults,
        train={"default": base, "best": best_parts, "best_value": best.value},
        holdout=held_out,
        gains_file=gains_file,
    )
    report.files = _write_report(out, report, opt, default_rows, tuned_rows, robot_name,
                                 controller, command)  # fmt: skip
    report.summary = "\n".join(header[1:])
    return report


def _check_trials(journal: Path, trials: Sequence[Any], defaults: dict[str, Any]) -> None:
    """Every trial of the journal draws this tuning's factors, every told one a finite J.

    Raises:
        RunFolderError: A trial with a parameter this tuning does not draw, a
            factor out of its range or not a number, or a value that is not
            a finite number.

    """
    from ..exceptions import RunFolderError

    def bad(trial: Any, why: str) -> RunFolderError:
        return RunFolderError(
            journal, f"trial {trial.number}: {why}; move it away to start the tuning afresh"
        )

    for trial in trials:
        for name, value in trial.params.items():
            if name not in defaults:
                raise bad(trial, f"parameter {name!r} is not a gain this tuning draws")
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not ok or not 1.0 / _factor(name) <= value <= _factor(name):
                raise bad(trial, f"factor {name} = {value!r} is not in its range")
        value = trial.value if trial.values is not None and len(trial.values) == 1 else None
        if trial.values is not None and (
            value is None or isinstance(value, bool) or not math.isfinite(value)
        ):
            raise bad(trial, f"value {trial.values!r} is not a finite number")


def _factor(name: str) -> float:
    return RATE_FACTOR if name.startswith("gamma") else FACTOR


def _write_report(
    out: Path,
    report: TuneReport,
    opt: Any,
    default_rows: list[Row],
    tuned_rows: list[Row],
    robot: str,
    controller: str,
    command: str,
) -> list[Path]:
    from optuna.trial import TrialState

    from ..report.figures import _pyplot, _save
    from .figures import comparison_figure

    files = [
        comparison_figure(
            {"default": default_rows, "tuned": tuned_rows},
            out / "tune_holdout.png",
            f"{robot} {controller}: {report.holdout['samples']} held-out samples",
        )
    ]
    plt = _pyplot()
    done = [t for t in opt.trials if t.state == TrialState.COMPLETE]
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    xs = [t.number for t in done]
    ys = [t.value for t in done]
    ax.plot(xs, ys, ".", label="trial")
    ax.plot(xs, np.minimum.accumulate(ys), "-", label="best so far")
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("J [rad]")
    ax.set_title(f"{robot} {controller}: objective per trial (trial 0: defaults)")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    files.append(_save(fig, out / "tune_history.png"))
    h = report.holdout
    data = {
        "command": command,
        "robot": robot,
        "controller": controller,
        "defaults": report.defaults,
        "gains": report.gains,
        "train": report.train,
        "holdout": h,
        "trials": [
            {"number": t.number, "value": t.value, "params": t.params, **t.user_attrs} for t in done
        ],
    }
    files.append(write_json(out / "tune.json", data))
    lines = [
        f"# Tuning {controller} on {robot}",
        "",
        "```bash",
        command,
        "```",
        "",
        "| gain | default | tuned |",
        "|---|---:|---:|",
    ]
    for name in report.defaults:
        lines.append(f"| {name} | {_short(report.defaults[name])} | {_short(report.gains[name])} |")
    lines += [
        "",
        f"Held out ({h['samples']} samples never tuned on):",
        "",
        "| | p95 tail RMS e [rad] | median TV(τ)/s [N·m/s] | diverged |",
        "|---|---:|---:|---:|",
        f"| default | {h['default']['p95']:.4g} | {h['default']['chattering']:.4g} | "
        f"{100 * h['default']['diverged']:.0f} % |",
        f"| tuned | {h['tuned']['p95']:.4g} | {h['tuned']['chattering']:.4g} | "
        f"{100 * h['tuned']['diverged']:.0f} % |",
        "",
        f"p95 ratio tuned/default: {h['p95_ratio']:.2f}; chattering ratio: "
        f"{h['chattering_ratio']:.2f}; "
        + ("meets ≤ 0.7× with no more chattering." if h["passes"] else "does NOT meet ≤ 0.7×."),
        "",
        "![held out](tune_holdout.png)",
        "",
        "![history](tune_history.png)",
        "",
    ]
    with atomic_open(out / "tune.md") as fh:
        fh.write("\n".join(lines))
    files.append(out / "tune.md")
    return files


def _short(value: Any) -> str:
    """A gain for the table: a number, or a per-joint / per-entry (nested) list."""
    if isinstance(value, list):
        return "[" + ", ".join(_short(x) for x in value) + "]"
    return f"{value:.4g}"
