"""Study files: a TOML description of a reproducible run or comparison.

``genfuzz run --config study.toml`` and ``genfuzz compare --config study.toml``
read one; the file is copied into the output folder. Every key is optional
except a robot (here or on the command line)::

    robot = "robots/twolink.urdf"      # a URDF path (relative to this file) or a name;
                                       # a list of them for compare; or a table:
                                       # [robot] source = "ur5"  lock = { wrist_3_joint = 0.0 }
                                       # [[robot]] source = "talos" joints = ["arm_left_*"]
    scenario = "payload"               # nominal | payload | friction | disturbance | all
                                       # (or a list); omitted: the robot's default scenario
    duration = 20.0                    # [s]
    dt = 0.001                         # controller period [s]
    tail_fraction = 0.25               # share of the run the tail metrics cover
    gravity = 9.81                     # [m/s²]
    torque_limit = "urdf"              # "urdf", "none", a number or a list [N·m]
    q0 = [0.5, -0.5]                   # [rad]
    dq0 = [0.0, 0.0]                   # [rad/s]
    tolerance = 0.05                   # settling band [rad]

    [reference]                        # q_d,i = offset + amplitude sin(omega t + phase),
                                       # amplitude ramped in over `ramp` s (default 0)
    amplitude = [1.0, 0.8]
    omega = 1.0
    phase = [0.0, 1.5708]
    offset = 0.0

    [uncertainty]                      # replaces the scenario's (then no `scenario` key)
    payload = [{ joint = 0, times = [0, 10, 12], masses = [0, 0, 1.2], point = [1, 0, 0] }]
    friction = { viscous = 0.5, coulomb = 0.2 }
    disturbance = { amplitude = 1.0, omega = 2.0, phase = 0.0 }

    [sensing]                          # what the controllers see (genfuzz.Sensing; default ideal)
    counts_per_rev = 524288            # encoder counts per revolution (19 bits)
    velocity = "tracker"               # measured | difference | tracker
    cutoff_hz = 50.0
    delay = 1                          # [samples]; also q_noise_std, q_bias, dq_noise_std, seed,
                                       # linear_resolution
    [actuation]                        # what the drives do (genfuzz.Actuation; default ideal)
    delay = 1                          # [samples]
    time_constant = 0.0005             # [s]
    rate_limit = 5000.0                # [N·m/s], a number or a list

    [controllers.ctc]                  # controllers to run, in order, with gain overrides
    kp = 50
    kv = 20
    [controllers.slotine-li]
    gamma = 1.0

Errors are one :class:`~genfuzz.exceptions.ConfigError` line that names the file
and the key.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from . import _checks
from .controllers import Controller
from .drive import DRIVE_FIELDS, Drive, parse_drive
from .exceptions import ConfigError, DimensionError
from .reference import Sinusoid
from .robot import Robot
from .scenarios import Scenario, parse_scenarios, scenario_variant
from .sensing import Actuation, Sensing
from .uncertainty import Disturbance, Friction, Payload, Uncertainty

_TOP = (
    "robot",
    "scenario",
    "duration",
    "dt",
    "tail_fraction",
    "gravity",
    "torque_limit",
    "q0",
    "dq0",
    "tolerance",
    "reference",
    "uncertainty",
    "sensing",
    "actuation",
    "controllers",
)
_REFERENCE = ("amplitude", "omega", "phase", "offset", "ramp")
_UNCERTAINTY = ("payload", "friction", "disturbance")
_PAYLOAD = ("joint", "times", "masses", "point")
_FRICTION = ("viscous", "coulomb")
_DISTURBANCE = ("amplitude", "omega", "phase")
_ROBOT = ("source", "lock", "joints", "drive")
_SENSING = tuple(f.name for f in fields(Sensing))
_ACTUATION = tuple(f.name for f in fields(Actuation))


@dataclass(frozen=True)
class ConfigRobot:
    """A robot to load: a URDF path or a known name, and joints to lock or keep.

    Attributes:
        source: URDF path or robot name.
        lock: Joints to hold, (name, position [rad or m]) pairs, each joint once.
        joints: Shell-style patterns of the joints to keep (the others are
            locked at home); all joints if empty.
        drive: The drive of each kept joint the user states (``[robot.drive]``:
            armature, damping, coulomb; :class:`genfuzz.drive.Drive`), or None.

    """

    source: str
    lock: tuple[tuple[str, float], ...] = ()
    joints: tuple[str, ...] = ()
    drive: Drive | None = None

    def __post_init__(self) -> None:
        names = [name for name, _ in self.lock]
        twice = sorted({name for name in names if names.count(name) > 1})
        if twice:
            raise ConfigError("lock", twice[0], "", message=f"joint {twice[0]!r} is locked twice")

    def load(self) -> Robot:
        """The robot (:func:`genfuzz.robots.load_robot`)."""
        from .robots import load_robot

        robot = load_robot(
            self.source, lock=dict(self.lock) or None, joints=list(self.joints) or None
        )
        if self.drive is None:
            return robot
        try:
            return robot.with_drive(self.drive)
        except DimensionError as exc:
            size = exc.actual[0] if exc.actual else 0
            raise ConfigError(
                exc.name,
                size,
                "",
                message=f"robot.{exc.name.replace(' ', '.')} gives {size} values for the "
                f"{robot.n} joints of {robot.name} ({', '.join(robot.joint_names)}): "
                "give one value, or one per joint",
            ) from None


@dataclass(frozen=True)
class Study:
    """A parsed study file (or the command line's equivalent).

    Attributes:
        robots: Robots to run on (may be empty when the command line gives them).
        scenarios: Scenario names (:data:`genfuzz.scenarios.SCENARIOS`), or
            None for each robot's default scenario.
        settings: Scenario fields that replace the default's (``duration``,
            ``dt``, ``q0``, ``reference``, ``uncertainty``, …).
        controllers: Controller name → gain overrides, in run order (empty:
            the command line's or the defaults).
        tolerance: Settling band of the metrics [rad], or None for the default.
        source: Where it came from (for messages; empty for the command line's).
        text: The file's text.

    """

    robots: tuple[ConfigRobot, ...] = ()
    scenarios: tuple[str, ...] | None = None
    settings: Mapping[str, Any] = field(default_factory=dict)
    controllers: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    tolerance: float | None = None
    source: str = ""
    text: str = ""

    def scenario(self, robot: Robot, name: str | None, base: Scenario | None = None) -> Scenario:
        """The scenario ``name`` (or the base) for ``robot``, with the settings applied.

        Args:
            robot: The robot.
            name: One of :data:`genfuzz.scenarios.SCENARIOS`, or None for the base.
            base: The scenario the settings and the variant apply to;
                :func:`genfuzz.scenarios.default_scenario` if None.

        Raises:
            ConfigError: A setting does not fit the robot (e.g. ``q0``'s length).

        """
        from .scenarios import default_scenario

        if base is None:
            duration = self.settings.get("duration")
            base = default_scenario(robot, duration if isinstance(duration, float) else None)
        if self.settings:
            try:
                base = replace(base, **self.settings)
            except (ConfigError, DimensionError) as exc:
                raise _error(self.source, exc) from None
        if not name:
            return base
        variant = scenario_variant(robot, base, name)
        loop = {k: self.settings[k] for k in ("sensing", "actuation") if k in self.settings}
        return replace(variant, **loop) if loop else variant  # the file's tables win

    def build_controllers(
        self, robot: Robot, scenario: Scenario, names: list[str]
    ) -> dict[str, Controller]:
        """Controllers ``names`` with this study's gains for ``robot``.

        Raises:
            ConfigError: ``controllers.<name>: <what is wrong>``.

        """
        from .controllers.registry import CONTROLLERS

        robot = robot.with_gravity(scenario.gravity)
        built: dict[str, Controller] = {}
        for name in names:
            gains = dict(self.controllers.get(name, {}))
            try:
                built[name] = CONTROLLERS[name](robot, scenario, **gains)
            except (ConfigError, DimensionError) as exc:
                raise ConfigError(
                    f"controllers.{name}",
                    gains,
                    "",
                    message=f"{_prefix(self.source)}controllers.{name}: {exc}",
                ) from None
        return built


def load_study(path: str | Path) -> Study:
    """Read and check a study file.

    The file must be a regular UTF-8 file within :data:`genfuzz.limits.STUDY_MB`.

    Raises:
        ConfigError: Unreadable file, invalid TOML, unknown key or bad value.

    """
    from . import limits
    from ._files import read_toml

    path = Path(path)

    def refuse(where: Any, reason: str) -> ConfigError:
        return ConfigError("--config", str(where), "", message=f"{where}: {reason}")

    parsed, text = read_toml(path, limits.STUDY_MB, refuse)
    return parse_study(parsed, source=str(path), base_dir=path.parent, text=text)


def parse_study(
    data: Mapping[str, Any], source: str = "", base_dir: Path | None = None, text: str = ""
) -> Study:
    """Check the content of a study file (a TOML document as a dict); see the module doc.

    ``source`` (the file) starts every message; none when empty.
    """
    try:
        return _parse(data, source, base_dir or Path("."), text)
    except (ConfigError, DimensionError) as exc:
        if source and str(exc).startswith(f"{source}: "):
            raise
        raise _error(source, exc) from None


def _prefix(source: str) -> str:
    return f"{source}: " if source else ""


def _error(source: str, exc: Exception) -> ConfigError:
    name = getattr(exc, "name", "config")
    message = f"{_prefix(source)}{exc}"
    return ConfigError(name, getattr(exc, "value", None), "", message=message)


def _number(key: str, value: Any) -> Any:
    """``value`` if it is a TOML number or an array of them (nested), else ConfigError.

    TOML has typed values: ``duration = "10"`` is text, refused here rather
    than converted.
    """
    if isinstance(value, list):
        for item in value:
            _number(key, item)
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(key, value, "must be a number")
    return value


def _parse(data: Mapping[str, Any], source: str, base_dir: Path, text: str) -> Study:
    _keys("", data, _TOP)
    robots = _robots(data.get("robot"), base_dir)
    scenarios: tuple[str, ...] | None = None
    if "scenario" in data:
        spec = data["scenario"]
        if not isinstance(spec, (str, list)):
            raise ConfigError("scenario", spec, "must be a name or a list of names")
        try:
            scenarios = tuple(parse_scenarios(spec))
        except ConfigError as exc:
            reason = str(exc).removeprefix("--scenario ")
            raise ConfigError("scenario", spec, "", message=f"scenario: {reason}") from None
    settings: dict[str, Any] = {}
    for key in ("duration", "dt", "tail_fraction"):
        if key in data:
            settings[key] = _checks.positive(key, _number(key, data[key]))
    if "gravity" in data:
        settings["gravity"] = _checks.nonnegative("gravity", _number("gravity", data["gravity"]))
    if "torque_limit" in data:
        settings["torque_limit"] = _torque_limit(data["torque_limit"])
    for key in ("q0", "dq0"):
        if key in data:
            settings[key] = _checks.vector(key, _number(key, data[key]))
    if "reference" in data:
        settings["reference"] = _reference(_table("reference", data["reference"]))
    if "uncertainty" in data:
        if scenarios is not None:
            raise ConfigError(
                "uncertainty", None, "", message="uncertainty cannot be combined with scenario"
            )
        settings["uncertainty"] = _uncertainty(_table("uncertainty", data["uncertainty"]))
        settings["name"] = "custom"
    for key, cls, keys in (("sensing", Sensing, _SENSING), ("actuation", Actuation, _ACTUATION)):
        if key in data:
            table = _table(key, data[key])
            _keys(f"{key}.", table, keys)
            try:
                settings[key] = cls(**table)
            except (ConfigError, DimensionError) as exc:
                name = getattr(exc, "name", key)
                raise ConfigError(f"{key}.{name}", table, "", message=f"{key}.{exc}") from None
    tolerance = None
    if "tolerance" in data:
        tolerance = _checks.positive("tolerance", _number("tolerance", data["tolerance"]))
    controllers = _controllers(data.get("controllers", {}))
    return Study(robots, scenarios, settings, controllers, tolerance, source, text)


def _keys(prefix: str, table: Mapping[str, Any], allowed: tuple[str, ...]) -> None:
    unknown = [k for k in table if k not in allowed]
    if unknown:
        key = f"{prefix}{unknown[0]}"
        raise ConfigError(
            key, table[unknown[0]], "", message=f"unknown key {key!r}; keys: {', '.join(allowed)}"
        )


def _table(key: str, value: Any) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(key, value, "must be a table")
    return value


def _robots(value: Any, base_dir: Path) -> tuple[ConfigRobot, ...]:
    if value is None:
        return ()
    items = value if isinstance(value, list) else [value]
    from . import limits

    if len(items) > limits.STUDY_ROBOTS.value():
        raise ConfigError(
            "robot",
            len(items),
            "",
            message=f"robot: {len(items)} robots exceed the {limits.STUDY_ROBOTS.hint()}",
        )
    specs = []
    for i, item in enumerate(items):
        key = "robot" if not isinstance(value, list) else f"robot[{i}]"
        lock: dict[str, Any] = {}
        joints: tuple[str, ...] = ()
        drive: Drive | None = None
        if isinstance(item, Mapping):
            _keys(f"{key}.", item, _ROBOT)
            if "source" not in item:
                raise ConfigError(f"{key}.source", None, "", message=f"{key}.source is missing")
            lock = dict(_table(f"{key}.lock", item.get("lock", {})))
            if "joints" in item:
                joints = _patterns(f"{key}.joints", item["joints"])
            if "drive" in item:
                drive = _drive(f"{key}.drive", item["drive"])
            item = item["source"]
        if not isinstance(item, str) or not item:
            raise ConfigError(key, item, "must be a URDF path or a robot name")
        if item.endswith(".urdf") and not Path(item).is_absolute():
            item = str(base_dir / item)
        specs.append(
            ConfigRobot(
                item,
                tuple(
                    (str(j), _checks.finite(f"{key}.lock.{j}", _number(f"{key}.lock.{j}", v)))
                    for j, v in lock.items()
                ),
                joints,
                drive,
            )
        )
    return tuple(specs)


def _drive(key: str, value: Any) -> Drive:
    """``[robot.drive]``: armature, damping, coulomb, each a number or a list (>= 0)."""
    table = dict(_table(key, value))
    _keys(f"{key}.", table, DRIVE_FIELDS)
    for k, v in table.items():
        _number(f"{key}.{k}", v)
    try:
        return parse_drive(table, key)
    except (ConfigError, DimensionError) as exc:
        name = getattr(exc, "name", key).removeprefix("drive ")
        raise ConfigError(
            f"{key}.{name}", table, "", message=f"{key}.{name}: {exc}".replace(f"drive {name} ", "")
        ) from None


def _patterns(key: str, value: Any) -> tuple[str, ...]:
    """``joints = ["arm_*", ...]``: a non-empty list of non-empty strings."""
    if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
        raise ConfigError(key, value, "must be a list of joint name patterns")
    return tuple(value)


def _torque_limit(value: Any) -> Any:
    if value == "none":
        return None
    if value == "urdf":
        return "urdf"
    if isinstance(value, str):
        raise ConfigError("torque_limit", value, "must be 'urdf', 'none', a number or a list")
    if isinstance(value, list):
        return _checks.positive_vector("torque_limit", _number("torque_limit", value))
    return _checks.positive("torque_limit", _number("torque_limit", value))


def _reference(table: Mapping[str, Any]) -> Sinusoid:
    _keys("reference.", table, _REFERENCE)
    if "amplitude" not in table:
        raise ConfigError("reference.amplitude", None, "", message="reference.amplitude is missing")
    for key, item in table.items():
        _number(f"reference.{key}", item)
    amplitude = _checks.vector("reference.amplitude", np.atleast_1d(table["amplitude"]))
    n = amplitude.shape[0]
    return Sinusoid(
        amplitude=amplitude,
        omega=_checks.vector("reference.omega", table.get("omega", 1.0), n),
        phase=_checks.vector("reference.phase", table.get("phase", 0.0), n),
        offset=_checks.vector("reference.offset", table.get("offset", 0.0), n),
        ramp=_checks.nonnegative("reference.ramp", table.get("ramp", 0.0)),
    )


def _uncertainty(table: Mapping[str, Any]) -> Uncertainty:
    _keys("uncertainty.", table, _UNCERTAINTY)
    payloads = []
    items = table.get("payload", [])
    if not isinstance(items, list):
        items = [items]
    for i, item in enumerate(items):
        key = f"uncertainty.payload[{i}]"
        item = _table(key, item)
        _keys(f"{key}.", item, _PAYLOAD)
        for required in ("joint", "times", "masses"):
            if required not in item:
                raise ConfigError(
                    f"{key}.{required}", None, "", message=f"{key}.{required} is missing"
                )
        for field_ in ("times", "masses", "point"):
            if field_ in item:
                _number(f"{key}.{field_}", item[field_])
        joint = item["joint"]
        if isinstance(joint, bool) or not isinstance(joint, (int, str)):
            raise ConfigError(f"{key}.joint", joint, "must be a joint index or name")
        times = _checks.vector(f"{key}.times", np.atleast_1d(item["times"]))
        masses = _checks.vector(f"{key}.masses", np.atleast_1d(item["masses"]), times.shape[0])
        if times.shape[0] > 1 and not np.all(np.diff(times) > 0):
            raise ConfigError(f"{key}.times", item["times"], "must be strictly increasing")
        point = _checks.vector(f"{key}.point", item.get("point", (0.0, 0.0, 0.0)), 3)
        payloads.append(Payload(joint, times, masses, point))
    friction = None
    if "friction" in table:
        f = _table("uncertainty.friction", table["friction"])
        _keys("uncertainty.friction.", f, _FRICTION)
        for k, v in f.items():
            _number(f"uncertainty.friction.{k}", v)
        friction = Friction(
            **{
                k: _checks.nonnegative_vector(f"uncertainty.friction.{k}", np.atleast_1d(v))
                for k, v in f.items()
            }
        )
    disturbance = None
    if "disturbance" in table:
        d = _table("uncertainty.disturbance", table["disturbance"])
        _keys("uncertainty.disturbance.", d, _DISTURBANCE)
        for k, v in d.items():
            _number(f"uncertainty.disturbance.{k}", v)
        values = {
            k: _checks.vector(f"uncertainty.disturbance.{k}", np.atleast_1d(v))
            for k, v in d.items()
        }
        if "amplitude" in values:
            _checks.nonnegative_vector("uncertainty.disturbance.amplitude", values["amplitude"])
        disturbance = Disturbance(**values)
    return Uncertainty(tuple(payloads), friction, disturbance)


def _controllers(value: Any) -> dict[str, dict[str, Any]]:
    from .controllers.registry import CONTROLLERS

    table = _table("controllers", value)
    out: dict[str, dict[str, Any]] = {}
    for name, gains in table.items():
        if name not in CONTROLLERS:
            raise ConfigError(
                f"controllers.{name}",
                name,
                "",
                message=f"controllers.{name}: unknown controller {name!r}; controllers: "
                + ", ".join(CONTROLLERS),
            )
        out[name] = dict(_table(f"controllers.{name}", gains))
    return out
