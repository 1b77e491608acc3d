"""One unit of work of a study: a (robot, controller, sample) as plain data, and its row.

A :class:`Task` holds only strings and numbers: the robot's catalogue name
or URDF text, the study's scenario part as JSON, the controller name, its
gains as JSON and the sample index. :func:`run_task` rebuilds everything
from it wherever it runs (a Dask worker on another machine needs genfuzz
installed, nothing else) and returns the row: the sampled parameters and the
metrics.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import ConfigRobot
from ..controllers.registry import CONTROLLERS
from ..metrics import DEFAULT_TOLERANCE, compute_metrics
from ..robot import Robot
from ..runner import run_one
from ..scenarios import Scenario
from .sample import make_sample, scalar_params
from .spec import MonteCarloStudy, fingerprint, scenario_part

#: A row of ``rows.jsonl``.
Row = dict[str, Any]


@dataclass(frozen=True)
class RobotRef:
    """A robot as plain data.

    Attributes:
        name: Catalogue name (``"ur5"``), or "" when ``urdf`` is given.
        urdf: URDF text, or "" for a catalogue robot.
        lock: Joints held, (name, position) pairs.

    """

    name: str = ""
    urdf: str = ""
    lock: tuple[tuple[str, float], ...] = ()

    @classmethod
    def from_spec(cls, spec: ConfigRobot) -> RobotRef:
        """The reference of a study file's robot: a path's text is read here."""
        from ..robots import CATALOGUE
        from ..urdf import read_urdf

        source = spec.source
        if source in CATALOGUE and not Path(source).is_file():
            return cls(name=source, lock=spec.lock)
        return cls(urdf=read_urdf(source), lock=spec.lock)

    @property
    def fingerprint(self) -> str:
        """Hash of what defines the robot."""
        return fingerprint(self.name, hashlib.sha256(self.urdf.encode()).hexdigest(), self.lock)

    def load(self) -> Robot:
        """The robot (cached per process)."""
        return _load(self)


@dataclass(frozen=True)
class Task:
    """One (robot, controller, sample) of a study, as plain data.

    Attributes:
        robot: The robot.
        scenario_data: :attr:`MonteCarloStudy.scenario_data`.
        controller: Controller name (:data:`genfuzz.controllers.registry.CONTROLLERS`).
        gains: The controller's gain overrides as JSON (``"{}"``: its defaults).
        sample: Sample index.
        tolerance: Settling band of the metrics [rad].

    """

    robot: RobotRef
    scenario_data: str
    controller: str
    gains: str
    sample: int
    tolerance: float = DEFAULT_TOLERANCE

    @property
    def hash(self) -> str:
        """What the row depends on, but the sample index (16 hex digits)."""
        return fingerprint(
            self.robot.fingerprint, self.scenario_data, self.controller, self.gains, self.tolerance
        )


def make_task(
    study: MonteCarloStudy,
    robot: RobotRef,
    controller: str,
    sample: int,
    gains: dict[str, Any] | None = None,
) -> Task:
    """The task of ``sample`` for ``controller`` (the file's gains unless ``gains``)."""
    gains = study.gains(controller) if gains is None else gains
    return Task(
        robot=robot,
        scenario_data=study.scenario_data,
        controller=controller,
        gains=json.dumps(gains, sort_keys=True, default=_plain),
        sample=sample,
        tolerance=study.config.tolerance or DEFAULT_TOLERANCE,
    )


def run_task(task: Task) -> Row:
    """Simulate one task and return its row.

    The row holds the keys (``robot``, ``controller``, ``sample``, ``hash``),
    the drawn parameters (``params``: as drawn; ``x``: one number each), the
    whole-arm metrics (``tail_rms_error`` [rad], ``chattering`` [N·m/s],
    ``peak_torque`` [N·m], …), per-joint ones (``joint``) and the outcome
    (``diverged``, ``saturated``, ``message``, ``wall_s``).
    """
    from ..compare import summarize

    study = _study(task.scenario_data)
    true, base = _robot_and_base(task.robot, task.scenario_data)
    sample = make_sample(study, true, base, task.sample)
    scenario = sample.scenario
    nominal = sample.nominal.with_gravity(scenario.gravity)
    controller = CONTROLLERS[task.controller](nominal, scenario, **json.loads(task.gains))
    result = run_one(true, scenario, controller, task.controller)
    metrics = compute_metrics(result, scenario.tail_s, task.tolerance).to_dict()
    whole = summarize(metrics)
    tail = whole["tail_rms_error"]
    return {
        "robot": true.name,
        "controller": task.controller,
        "sample": task.sample,
        "hash": task.hash,
        "params": sample.params,
        "x": scalar_params(sample.params, true),
        "tail_rms_error": tail if tail is not None and math.isfinite(tail) else None,
        "max_error_tail": whole["max_error_tail"],
        "chattering": whole["chattering_total"],
        "peak_torque": max(metrics["max_abs_tau"]) if result.t.size else None,
        "rms_torque": whole["rms_torque"],
        "saturated_steps": metrics["saturated_steps"],
        "saturated": metrics["saturated_steps"] > 0,
        "diverged": result.diverged,
        "stopped_at": result.stopped_at,
        "message": result.message,
        "joint": {
            "rms_error_tail": metrics["rms_error_tail"],
            "max_abs_tau": metrics["max_abs_tau"],
            "chattering": metrics["chattering"],
        },
        "duration_s": scenario.duration,
        "wall_s": result.wall_s,
    }


@functools.lru_cache(maxsize=16)
def _study(scenario_data: str) -> MonteCarloStudy:
    return scenario_part(scenario_data)


@functools.lru_cache(maxsize=8)
def _load(ref: RobotRef) -> Robot:
    from ..robots import load_robot

    lock = dict(ref.lock) or None
    if ref.name:
        return load_robot(ref.name, lock=lock)
    digest = hashlib.sha256(ref.urdf.encode()).hexdigest()[:16]
    folder = Path(tempfile.gettempdir()) / "genfuzz-urdf"
    folder.mkdir(exist_ok=True)
    path = folder / f"{digest}.urdf"
    if not path.exists():
        tmp = folder / f".{digest}.{os.getpid()}.tmp"
        tmp.write_text(ref.urdf, encoding="utf-8")
        os.replace(tmp, path)
    return load_robot(path, lock=lock)


@functools.lru_cache(maxsize=8)
def _robot_and_base(ref: RobotRef, scenario_data: str) -> tuple[Robot, Scenario]:
    study = _study(scenario_data)
    robot = ref.load()
    names = study.config.scenarios
    base = study.config.scenario(robot, names[0] if names else None)
    return robot.with_gravity(base.gravity), base


def _plain(value: Any) -> Any:
    import numpy as np

    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON-able: {type(value).__name__}")
