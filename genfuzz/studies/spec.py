"""A Monte Carlo study file: a study file (genfuzz/config.py) plus a ``[study]`` table.

Everything outside ``[study]`` is the schema of :mod:`genfuzz.config` (robots,
controllers with their gains, the base scenario and its settings) and is
parsed by it. ``[study]`` says how many samples to draw, from which seed, and
which scenario parameters each sample draws (:mod:`.distributions`)::

    robot = ["ur5"]
    duration = 8.0
    [controllers.afismc]
    [controllers.ctc]

    [study]
    samples = 200                       # sample indices 0 … samples − 1
    seed = 1
    gains = "gains.toml"                # optional: a gains file (genfuzz tune), relative
    [study.payload]                     # a pick-up on the last link, at its tip
    mass = { uniform = [0.0, 3.0] }     # [kg]
    time = { uniform = [1.0, 4.0] }     # [s] pick-up starts (default: the base's)
    ramp = 0.5                          # [s] to take the mass up
    [study.friction]                    # F_v q̇ + F_c sgn(q̇), same on every joint …
    scale = { uniform = [0.0, 2.0] }    # … or × the `friction` scenario's (5 % of τ̄)
    viscous = 0.0                       # [N·m·s/rad], added to the scaled one
    coulomb = 0.0                       # [N·m]
    [study.disturbance]
    scale = { uniform = [0.0, 1.0] }    # × the `disturbance` scenario's (10 % of τ̄)
    omega = { uniform = [1.0, 6.0] }    # [rad/s]
    [study.initial]
    offset = { normal = [0.0, 0.05] }   # [rad] added to q0, drawn per joint
    [study.model_error]                 # the controllers' URDF is wrong, the plant is not
    mass = 0.2                          # a number x: δ ~ U(−x, x) per link, m̂ = (1 + δ) m
    inertia = { uniform = [-0.2, 0.2] } # or a distribution of δ; Î = (1 + δ) I (about the COM)
    [study.sensing]                     # fields of Scenario.sensing (where genfuzz has it)
    [study.actuation]                   # fields of Scenario.actuation (likewise)

A parameter left out keeps the base scenario's value. Sample ``i`` is a
function of ``(seed, i)`` only: each parameter draws from its own generator
``numpy.random.default_rng([seed, i, crc32(name)])``, so adding a parameter
or a controller changes no other draw, and every controller sees the same
samples.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Study, parse_study
from ..exceptions import ConfigError, DimensionError
from ..scenarios import Scenario
from .distributions import Distribution, parse_distribution

#: Keys of ``[study]`` besides the parameter tables.
STUDY_KEYS = ("samples", "seed", "gains")

#: Parameter tables of ``[study]`` and their keys (``sensing``/``actuation``
#: take the fields of :class:`~genfuzz.scenarios.Scenario`'s, where it has them).
PARAMETERS: dict[str, tuple[str, ...]] = {
    "payload": ("mass", "time", "ramp"),
    "friction": ("scale", "viscous", "coulomb"),
    "disturbance": ("scale", "omega"),
    "drive": ("scale", "armature", "damping", "coulomb"),
    "initial": ("offset",),
    "model_error": ("mass", "inertia"),
    "sensing": (),
    "actuation": (),
}

#: Units of the sampled parameters, for tables and figure axes.
UNITS = {
    "payload.mass": "kg",
    "payload.time": "s",
    "payload.ramp": "s",
    "friction.scale": "×",
    "friction.viscous": "N·m·s/rad",
    "friction.coulomb": "N·m",
    "disturbance.scale": "×",
    "disturbance.omega": "rad/s",
    "drive.scale": "×",
    "drive.armature": "kg·m²",
    "drive.damping": "N·m·s/rad",
    "drive.coulomb": "N·m",
    "initial.offset": "rad",
    "model_error.mass": "",
    "model_error.inertia": "",
}

#: Parameters drawn once per joint (or link) rather than once per sample.
PER_JOINT = ("initial.offset", "model_error.mass", "model_error.inertia")

#: Controllers a study runs when its file names none.
DEFAULT_STUDY_CONTROLLERS = ("afismc", "afismc-prior", "ctc")


@dataclass(frozen=True)
class MonteCarloStudy:
    """A parsed Monte Carlo study file.

    Attributes:
        config: The part outside ``[study]``, parsed by :mod:`genfuzz.config`.
        controllers: Controller names in run order.
        samples: Number of samples.
        seed: Seed of every draw.
        distributions: Parameter name (``"payload.mass"``, …) → distribution,
            sorted by name.
        scenario_data: Canonical JSON of everything that makes a sample's
            scenario (the file without robots, controllers and the sample
            count): what a worker rebuilds the scenario from, and hashes.
        source: Where it came from (for messages).
        gains_file: ``[study] gains``: a gains file (:mod:`.gains`) over the
            file's gains, or None.

    """

    config: Study
    controllers: tuple[str, ...]
    samples: int
    seed: int
    distributions: tuple[tuple[str, Distribution], ...]
    scenario_data: str
    source: str = "<study>"
    gains_file: Path | None = None

    def gains(self, controller: str) -> dict[str, Any]:
        """The file's gain overrides of ``controller``."""
        return dict(self.config.controllers.get(controller, {}))

    def draw(self, index: int, n: int) -> dict[str, Any]:
        """The parameters of sample ``index`` for a robot of ``n`` joints.

        Returns:
            Parameter name → float, or a list of ``n`` floats for
            :data:`PER_JOINT` parameters.

        """
        values: dict[str, Any] = {}
        for name, dist in self.distributions:
            rng = sample_rng(self.seed, index, name)
            if name in PER_JOINT:
                values[name] = [float(x) for x in dist.sample(rng, n)]
            else:
                value = dist.sample(rng)
                values[name] = value if isinstance(value, str) else float(value)
        return values


def sample_rng(seed: int, index: int, stream: str) -> np.random.Generator:
    """The generator of parameter ``stream`` in sample ``index``."""
    return np.random.default_rng([seed, index, zlib.crc32(stream.encode())])


def load_montecarlo(path: str | Path) -> MonteCarloStudy:
    """Read and check a Monte Carlo study file.

    Raises:
        ConfigError: Unreadable file, invalid TOML, unknown key or bad value.

    """
    from .. import limits
    from .._files import read_toml

    path = Path(path)

    def refuse(where: Any, reason: str) -> ConfigError:
        return ConfigError("FILE", str(where), "", message=f"{where}: {reason}")

    data, _ = read_toml(path, limits.STUDY_MB, refuse)
    return parse_montecarlo(data, source=str(path), base_dir=path.parent)


def parse_montecarlo(
    data: Mapping[str, Any], source: str = "<study>", base_dir: Path | None = None
) -> MonteCarloStudy:
    """Check a Monte Carlo study document (a TOML document as a dict).

    Raises:
        ConfigError: ``SOURCE: <key>: <what is wrong>``.

    """
    data = dict(data)
    table = data.pop("study", None)
    if table is None:
        raise ConfigError("study", None, "", message=f"{source}: [study] is missing")
    config = parse_study(data, source=source, base_dir=base_dir)
    try:
        samples, seed, distributions = _parse_table(table)
        _check_scenario_settings(config)
    except (ConfigError, DimensionError) as exc:
        raise ConfigError(
            getattr(exc, "name", "study"), None, "", message=f"{source}: {exc}"
        ) from None
    controllers = tuple(config.controllers) or DEFAULT_STUDY_CONTROLLERS
    gains_file = None
    if "gains" in table:
        if not isinstance(table["gains"], str) or not table["gains"]:
            raise ConfigError(
                "study.gains", table["gains"], "", message=f"{source}: study.gains: not a file name"
            )
        gains_file = (base_dir or Path(".")) / table["gains"]
    scenario = {k: v for k, v in data.items() if k not in ("robot", "controllers")}
    scenario["study"] = {k: v for k, v in table.items() if k not in ("samples", "gains")}
    return MonteCarloStudy(
        config=config,
        controllers=controllers,
        samples=samples,
        seed=seed,
        distributions=distributions,
        scenario_data=json.dumps(scenario, sort_keys=True, separators=(",", ":")),
        source=source,
        gains_file=gains_file,
    )


def scenario_part(scenario_data: str) -> MonteCarloStudy:
    """The study a worker rebuilds from :attr:`MonteCarloStudy.scenario_data`."""
    data = json.loads(scenario_data)
    data["study"] = {**data["study"], "samples": 1}
    return parse_montecarlo(data, source="<study>")


def fingerprint(*parts: Any) -> str:
    """A short stable hash (16 hex digits) of JSON-able parts."""
    text = json.dumps(parts, sort_keys=True, separators=(",", ":"), default=_jsonable)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON-able: {type(value).__name__}")


def _parse_table(table: Any) -> tuple[int, int, tuple[tuple[str, Distribution], ...]]:
    if not isinstance(table, Mapping):
        raise ConfigError("study", table, "must be a table")
    allowed = STUDY_KEYS + tuple(PARAMETERS)
    for key in table:
        if key not in allowed:
            raise ConfigError(
                f"study.{key}",
                None,
                "",
                message=f"unknown key 'study.{key}'; keys: {', '.join(allowed)}",
            )
    samples = table.get("samples", 100)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ConfigError("study.samples", samples, "must be an integer >= 1")
    seed = table.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError("study.seed", seed, "must be an integer >= 0")
    distributions: dict[str, Distribution] = {}
    for group, keys in PARAMETERS.items():
        if group not in table:
            continue
        sub = table[group]
        if not isinstance(sub, Mapping):
            raise ConfigError(f"study.{group}", sub, "must be a table")
        keys = keys or _field_names(group)
        for key, value in sub.items():
            where = f"study.{group}.{key}"
            if key not in keys:
                raise ConfigError(
                    where, None, "", message=f"unknown key {where!r}; keys: {', '.join(keys)}"
                )
            if group == "model_error" and _is_number(value):
                x = float(value)
                if not 0 <= x < 1:
                    raise ConfigError(where, value, "must be in [0, 1) (a fraction)")
                dist = Distribution("uniform", (-x, x))
            else:
                dist = parse_distribution(where, value)
            if group not in ("sensing", "actuation") and any(isinstance(a, str) for a in dist.args):
                raise ConfigError(where, value, "", message=f"{where}: expected numbers")
            _check_range(where, f"{group}.{key}", dist)
            distributions[f"{group}.{key}"] = dist
    return samples, seed, tuple(sorted(distributions.items()))


def _check_range(where: str, name: str, dist: Distribution) -> None:
    low, high = dist.bounds
    nonnegative = ("payload.time", "payload.ramp", "friction.scale", "friction.viscous",
                   "friction.coulomb", "disturbance.scale", "drive.scale", "drive.armature",
                   "drive.damping", "drive.coulomb")  # fmt: skip
    if name in nonnegative and low < 0:
        raise ConfigError(where, None, "", message=f"{where}: must be >= 0, can be {low:g}")
    if name == "payload.ramp" and low <= 0:
        raise ConfigError(where, None, "", message=f"{where}: must be > 0, can be {low:g}")
    if name.startswith("model_error.") and low <= -1:
        raise ConfigError(
            where, None, "", message=f"{where}: δ must stay > −1 (a positive mass), can be {low:g}"
        )


def _field_names(group: str, scenario: type = Scenario) -> tuple[str, ...]:
    """Fields of Scenario.sensing / Scenario.actuation, where this genfuzz has them."""
    fields = {f.name: f for f in dataclasses.fields(scenario)}
    if group not in fields:
        raise ConfigError(
            f"study.{group}",
            None,
            "",
            message=f"study.{group}: this genfuzz's Scenario has no {group} "
            "(realistic sensing and actuation are not in this version)",
        )
    default = _default(fields[group])
    if not dataclasses.is_dataclass(default):
        raise ConfigError(f"study.{group}", None, "", message=f"study.{group}: not sampleable")
    return tuple(f.name for f in dataclasses.fields(default) if f.name != "seed")


def _default(field: dataclasses.Field[Any]) -> Any:
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return field.default


def _check_scenario_settings(config: Study) -> None:
    if config.scenarios is not None and len(config.scenarios) > 1:
        raise ConfigError(
            "scenario",
            list(config.scenarios),
            "",
            message="scenario: a study samples around one base scenario, got "
            + ", ".join(config.scenarios),
        )


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)
