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
import secrets
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import ConfigRobot
from ..controllers.registry import CONTROLLERS
from ..exceptions import ConfigError, GenfuzzError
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


class SampleError(ConfigError):
    """One sample of a study cannot run (its drawn values); picklable, for the workers.

    Dask sends a task's exception back pickled; genfuzz's exceptions keep
    their data as arguments, so a worker sends this one line instead.
    """

    def __init__(self, message: str) -> None:
        super().__init__("sample", None, "", message=message)


def run_task(task: Task) -> Row:
    """:func:`simulate_task`, a failure of the sample one picklable line (:class:`SampleError`).

    Raises:
        SampleError: ``sample I (CONTROLLER on ROBOT): <why>``.

    """
    try:
        return simulate_task(task)
    except GenfuzzError as exc:
        robot = task.robot.name or "the study's URDF"
        raise SampleError(f"sample {task.sample} ({task.controller} on {robot}): {exc}") from None


def simulate_task(task: Task) -> Row:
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
    return load_robot(urdf_file(ref.urdf), lock=lock)


def urdf_file(text: str) -> Path:
    """A file holding ``text`` (a study's URDF), for a worker to load, checked before use.

    It lives in ``<tmp>/genfuzz-urdf-<uid>/<sha256>.urdf``: a folder of this
    user's own, mode 0700 (one that is not, or is a symbolic link, is refused),
    the file created with ``O_EXCL | O_NOFOLLOW`` and reused only if its
    content hashes to its name; a file planted there by anyone else, or a
    symbolic link, is never followed nor trusted.

    Raises:
        RobotError: The private folder cannot be made or is not private.

    """
    from ..exceptions import RobotError

    data = text.encode("utf-8")
    digest = hashlib.sha256(data).hexdigest()
    folder = Path(tempfile.gettempdir()) / f"genfuzz-urdf-{os.getuid()}"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        info = os.lstat(folder)
    except OSError as exc:
        raise RobotError(folder, f"cannot make the workers' URDF folder: {exc.strerror}") from None
    if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid() or info.st_mode & 0o077:
        raise RobotError(
            folder, "is not a private folder of this user (mode 0700); remove it to go on"
        )
    path = folder / f"{digest}.urdf"
    if _holds(path, data):
        return path
    tmp = folder / f".{digest}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)  # over a wrong file or a link: the name is replaced, not followed
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _holds(path: Path, data: bytes) -> bool:
    """Whether ``path`` is a regular file (not a link) whose bytes are ``data``."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return False
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return False
        return fh.read(len(data) + 1) == data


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
