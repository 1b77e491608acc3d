"""``summary.json``: the one schema of a run's summary, built, written and read here only.

:func:`build_summary` makes the :class:`Summary` of a run's results, the
runner writes it, and ``replay`` (and anyone else) reads it back with
:meth:`Summary.read`, which checks every field it relies on, so a hand-edited
or foreign file is one line of error naming the field, never a traceback.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._version import __version__
from ..exceptions import RunFolderError
from ..metrics import compute_metrics, step_latency

if TYPE_CHECKING:  # pragma: no cover
    from ..result import SimResult
    from ..robot import Robot
    from ..scenarios import Scenario

#: Per-joint lists every controller entry holds (length ``robot.n``).
PER_JOINT = ("rms_error", "rms_error_tail", "max_abs_error_tail", "max_abs_tau")


@dataclass(frozen=True)
class RobotSummary:
    """The robot of a run.

    Attributes:
        name: Robot name.
        urdf: Path of its URDF, if loaded from one.
        n: Velocity DOF (controlled joints).
        joint_names: Joint names, length ``n``.
        joint_units: Position unit of each joint, ``"rad"`` or ``"m"``, length ``n``.
        locked: Joints held fixed and their values [rad or m].
        mimic: Mimic joints: name → [leader, multiplier, offset].
        effort_limit: Effort limits [N·m or N], length ``n``; None where unlimited.
        velocity_limit: Velocity limits [rad/s or m/s], length ``n``; None where unlimited.
        gravity: |g| [m/s²].

    """

    name: str
    urdf: str | None
    n: int
    joint_names: list[str]
    effort_limit: list[float | None]
    velocity_limit: list[float | None]
    gravity: float
    joint_units: list[str] = field(default_factory=list)
    locked: dict[str, float] = field(default_factory=dict)
    mimic: dict[str, list[Any]] = field(default_factory=dict)


@dataclass(frozen=True)
class Summary:
    """The content of ``summary.json``.

    Attributes:
        genfuzz_version: Version that wrote it.
        robot: The robot.
        scenario: Scenario name.
        duration_s: Simulated time [s].
        dt_s: Controller period [s].
        tail_s: Length of the tail the tail metrics cover [s].
        controllers: Controller name → its metrics (``genfuzz.metrics``'s
            fields, plus ``diverged``, ``stopped_at``, ``message``, ``wall_s``,
            and ``plant``: what the plant measured over that run,
            :attr:`SimResult.plant_report <genfuzz.result.SimResult.plant_report>`,
            only when it reported something).
        interrupted: Whether the run was interrupted (Ctrl-C or SIGTERM).
        plant: The engine: ``"pinocchio"``, ``"mujoco"`` or a user plant's name.
        sensing: What the controller measured (``Sensing.describe()``).
        actuation: How its torque was applied (``Actuation.describe()``).

    """

    genfuzz_version: str
    robot: RobotSummary
    scenario: str
    duration_s: float
    dt_s: float
    tail_s: float
    controllers: dict[str, dict[str, Any]] = field(default_factory=dict)
    interrupted: bool = False
    plant: str = "pinocchio"
    sensing: str = "ideal"
    actuation: str = "ideal"

    def to_json(self) -> dict[str, Any]:
        """The JSON object (plain dicts and lists; non-finite numbers as None)."""
        from .files import jsonable

        return {
            "genfuzz_version": self.genfuzz_version,
            "robot": {
                "name": self.robot.name,
                "urdf": self.robot.urdf,
                "n": self.robot.n,
                "joint_names": list(self.robot.joint_names),
                "joint_units": list(self.robot.joint_units) or ["rad"] * self.robot.n,
                "locked": dict(self.robot.locked),
                "mimic": dict(self.robot.mimic),
                "effort_limit": jsonable(self.robot.effort_limit),
                "velocity_limit": jsonable(self.robot.velocity_limit),
                "gravity": self.robot.gravity,
            },
            "scenario": self.scenario,
            "duration_s": self.duration_s,
            "dt_s": self.dt_s,
            "tail_s": self.tail_s,
            "controllers": jsonable(self.controllers),
            "interrupted": self.interrupted,
            "plant": self.plant,
            "sensing": self.sensing,
            "actuation": self.actuation,
        }

    def write(self, path: str | Path) -> Path:
        """Write ``summary.json`` atomically."""
        from .files import write_json

        return write_json(path, self.to_json())

    @classmethod
    def from_json(cls, data: Any, source: str | Path = "summary.json") -> Summary:
        """Check a parsed ``summary.json`` and build the summary.

        Raises:
            RunFolderError: ``SOURCE: FIELD must be …, got …`` for the first bad field.

        """
        check = _Checker(source)
        top = check.table("summary", data)
        robot = check.table("robot", top.get("robot"))
        n = check.integer("robot.n", robot.get("n"), minimum=1)
        names = check.strings("robot.joint_names", robot.get("joint_names"), n)
        urdf = robot.get("urdf")
        if urdf is not None and not isinstance(urdf, str):
            check.fail("robot.urdf", urdf, "must be a path or null")
        info = RobotSummary(
            name=check.string("robot.name", robot.get("name")),
            urdf=urdf,
            n=n,
            joint_names=names,
            effort_limit=check.numbers(
                "robot.effort_limit", robot.get("effort_limit", [None] * n), n
            ),
            velocity_limit=check.numbers(
                "robot.velocity_limit", robot.get("velocity_limit", [None] * n), n
            ),
            gravity=check.number("robot.gravity", robot.get("gravity", 9.81)),
            joint_units=_units(check, robot.get("joint_units", ["rad"] * n), n),
        )
        controllers: dict[str, dict[str, Any]] = {}
        for name, entry in check.table("controllers", top.get("controllers")).items():
            key = f"controllers.{name}"
            entry = dict(check.table(key, entry))
            if not isinstance(entry.get("diverged"), bool):
                check.fail(f"{key}.diverged", entry.get("diverged"), "must be true or false")
            message = entry.get("message")
            if message is not None and not isinstance(message, str):
                check.fail(f"{key}.message", message, "must be text or null")
            for opt in ("wall_s", "stopped_at"):
                if entry.get(opt) is not None:
                    check.number(f"{key}.{opt}", entry[opt])
            if "samples" in entry:
                check.integer(f"{key}.samples", entry["samples"], minimum=0)
            if "plant" in entry:
                entry["plant"] = dict(check.table(f"{key}.plant", entry["plant"]))
            for per_joint in PER_JOINT:
                if per_joint in entry:
                    check.numbers(f"{key}.{per_joint}", entry[per_joint], n)
            controllers[str(name)] = entry
        interrupted = top.get("interrupted", False)
        if not isinstance(interrupted, bool):
            check.fail("interrupted", interrupted, "must be true or false")
        return cls(
            genfuzz_version=str(top.get("genfuzz_version", "")),
            robot=info,
            scenario=str(top.get("scenario", "")),
            duration_s=check.number("duration_s", top.get("duration_s"), positive=True),
            dt_s=check.number("dt_s", top.get("dt_s"), positive=True),
            tail_s=check.number("tail_s", top.get("tail_s", 0.0)),
            controllers=controllers,
            interrupted=interrupted,
            plant=check.string("plant", top.get("plant", "pinocchio")),
            sensing=check.string("sensing", top.get("sensing", "ideal")),
            actuation=check.string("actuation", top.get("actuation", "ideal")),
        )

    @classmethod
    def read(cls, path: str | Path) -> Summary:
        """Read and check a ``summary.json`` (size-guarded).

        Raises:
            RunFolderError: Missing, too large, not JSON, or of the wrong shape.

        """
        from .. import limits
        from .._files import read_json

        path = Path(path)
        parsed = read_json(path, limits.RUN_FILE_MB, RunFolderError)
        return cls.from_json(parsed, path)


def build_summary(
    robot: Robot,
    scenario: Scenario,
    results: Sequence[SimResult],
    *,
    interrupted: bool = False,
    plant: str = "pinocchio",
) -> Summary:
    """The :class:`Summary` of a run: each result's metrics, the robot and the loop.

    Args:
        robot: The nominal model (with the scenario's gravity).
        scenario: What was run.
        results: One per controller, in run order.
        interrupted: Whether Ctrl-C or SIGTERM stopped the run.
        plant: The engine's name.

    """
    controllers: dict[str, Any] = {}
    for result in results:
        metrics = compute_metrics(result, scenario.tail_s).to_dict()
        metrics.update(
            diverged=result.diverged,
            stopped_at=result.stopped_at,
            message=result.message,
            wall_s=result.wall_s,
        )
        lat = step_latency(result, scenario.dt)
        if lat is not None:
            metrics["step_latency"] = lat.to_dict()
        if result.plant_report:
            metrics["plant"] = dict(result.plant_report)
        if "theta_f_norm" in result.telemetry and result.t.size:
            metrics["final_rho"] = result.telemetry["rho"][-1].tolist()
            metrics["final_theta_f_norm"] = result.telemetry["theta_f_norm"][-1].tolist()
            metrics["final_theta_m_norm"] = result.telemetry["theta_m_norm"][-1].tolist()
        controllers[result.controller] = metrics
    return Summary(
        genfuzz_version=__version__,
        robot=RobotSummary(
            name=robot.name,
            urdf=str(robot.urdf) if robot.urdf else None,
            n=robot.n,
            joint_names=robot.joint_names,
            joint_units=robot.units,
            locked=dict(robot.locked),
            mimic={m.joint: [m.leader, m.multiplier, m.offset] for m in robot.mimic.values()},
            effort_limit=robot.effort_limit.tolist(),
            velocity_limit=robot.velocity_limit.tolist(),
            gravity=robot.gravity_magnitude,
        ),
        scenario=scenario.name,
        duration_s=scenario.duration,
        dt_s=scenario.dt,
        tail_s=scenario.tail_s,
        controllers=controllers,
        interrupted=interrupted,
        plant=plant,
        sensing=scenario.sensing.describe(),
        actuation=scenario.actuation.describe(),
    )


def _units(check: _Checker, value: Any, n: int) -> list[str]:
    units = check.strings("robot.joint_units", value, n)
    for unit in units:
        if unit not in ("rad", "m"):
            check.fail("robot.joint_units", value, "must list 'rad' or 'm' per joint")
    return units


class _Checker:
    def __init__(self, source: str | Path) -> None:
        self.source = source

    def fail(self, key: str, value: Any, reason: str) -> None:
        text = repr(value)
        text = text if len(text) <= 40 else text[:37] + "..."
        raise RunFolderError(self.source, f"{key} {reason}, got {text}")

    def table(self, key: str, value: Any) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            self.fail(key, value, "must be an object")
        return value

    def string(self, key: str, value: Any) -> str:
        if not isinstance(value, str):
            self.fail(key, value, "must be text")
        return value

    def integer(self, key: str, value: Any, minimum: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            self.fail(key, value, f"must be an integer >= {minimum}")
        return value

    def number(self, key: str, value: Any, positive: bool = False) -> float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not ok or not math.isfinite(value) or (positive and not value > 0):
            self.fail(key, value, "must be a finite number" + (" > 0" if positive else ""))
        return float(value)

    def strings(self, key: str, value: Any, n: int) -> list[str]:
        if not isinstance(value, list) or len(value) != n:
            self.fail(key, value, f"must be a list of {n} names")
        for item in value:
            if not isinstance(item, str) or not item:
                self.fail(key, value, f"must be a list of {n} names")
        return list(value)

    def numbers(self, key: str, value: Any, n: int) -> list[float | None]:
        if not isinstance(value, list) or len(value) != n:
            self.fail(key, value, f"must be a list of {n} numbers")
        out: list[float | None] = []
        for item in value:
            if item is None:
                out.append(None)
                continue
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                self.fail(key, value, f"must be a list of {n} numbers")
            out.append(float(item))
        return out
