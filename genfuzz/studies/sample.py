"""One sample of a study: the drawn parameters made into a scenario and a nominal model.

:func:`make_sample` is a pure function of (study, robot, sample index): it
draws the parameters (:meth:`MonteCarloStudy.draw`) and applies them to the
base scenario (the file's, or the robot's default) and to a copy of the
robot (the model error). The plant is always the true robot.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..drive import Drive
from ..exceptions import ConfigError, DimensionError
from ..robot import Robot
from ..scenarios import Scenario, scenario_variant
from ..uncertainty import Disturbance, Friction, Payload
from .model_error import perturbed
from .spec import MonteCarloStudy

#: Pick-up time when the study samples a mass but not a time and the base has
#: no payload, as a fraction of the duration.
PICK_FRACTION = 0.25
#: Default pick-up ramp [s].
PICK_RAMP = 0.5


@dataclass(frozen=True)
class Sample:
    """What one sample runs.

    Attributes:
        index: Sample index.
        params: Parameter name → value drawn (a float, or a list per joint).
        scenario: The sampled scenario (the plant's uncertainty, q0, sensing …).
        nominal: The model the controllers are built from (the robot with
            the sampled model error; the robot itself if none).

    """

    index: int
    params: dict[str, Any]
    scenario: Scenario
    nominal: Robot


def make_sample(study: MonteCarloStudy, robot: Robot, base: Scenario, index: int) -> Sample:
    """Sample ``index`` of ``study`` on ``robot`` around ``base``.

    Args:
        study: The study.
        robot: The true robot (the plant), with the scenario's gravity.
        base: The base scenario for ``robot``.
        index: Sample index, 0 ≤ index.

    """
    p = study.draw(index, robot.n)
    u = base.uncertainty
    changes: dict[str, Any] = {}
    if any(k.startswith("payload.") for k in p):  # the first payload is the sampled pick-up
        changes["payloads"] = (_payload(robot, base, p), *u.payloads[1:])
    if any(k.startswith("friction.") for k in p):
        changes["friction"] = _friction(robot, base, p)
    if any(k.startswith("disturbance.") for k in p):
        changes["disturbance"] = _disturbance(robot, base, p)
    if any(k.startswith("drive.") for k in p):
        changes["drive"] = _drive(robot, base, p)
    scenario = base.with_(uncertainty=replace(u, **changes))
    if "initial.offset" in p:
        scenario = scenario.with_(q0=_clip(robot, base.q0 + np.asarray(p["initial.offset"])))
    for group in ("sensing", "actuation"):
        current = getattr(scenario, group, None)
        if current is None:  # a genfuzz whose Scenario has no such field
            continue
        fields = {k.split(".", 1)[1]: v for k, v in p.items() if k.startswith(group + ".")}
        fields = {k: coerce(current, k, v) for k, v in fields.items()}
        if any(f.name == "seed" for f in dataclasses.fields(current)):
            fields["seed"] = _seed(study.seed, index, group)  # noise of its own per sample
        scenario = scenario.with_(**{group: replace(current, **fields)})
    nominal = robot
    if "model_error.mass" in p or "model_error.inertia" in p:
        nominal = perturbed(robot, p.get("model_error.mass"), p.get("model_error.inertia"))
    return Sample(index, p, scenario, nominal)


def check_values(study: MonteCarloStudy, base: Scenario, source: str) -> None:
    """Refuse, before any sample runs, a distribution that can draw a value that cannot run.

    Every value a sample can take is checked, not sample 0's: each
    ``sensing.*`` / ``actuation.*`` distribution's lowest and highest value
    (each choice of a ``choice``) builds the base's settings, and a pick-up
    time must come before the end of the run.

    Raises:
        ConfigError: ``SOURCE: study.GROUP.KEY: can be VALUE: <why>``.

    """
    for name, dist in study.distributions:
        where = f"{source}: study.{name}"
        if name == "payload.time" and dist.bounds[1] >= base.duration:
            raise ConfigError(
                f"study.{name}",
                None,
                "",
                message=f"{where}: can be {dist.bounds[1]:g} s, not before the end of the "
                f"run ({base.duration:g} s): the pick-up would never happen",
            )
        group, _, key = name.partition(".")
        current = getattr(base, group, None) if group in ("sensing", "actuation") else None
        if current is None:
            continue
        candidates = dist.args if dist.kind in ("choice", "fixed") else dist.bounds
        for value in candidates:
            try:
                replace(current, **{key: coerce(current, key, value)})
            except (ConfigError, DimensionError, OverflowError, ValueError, TypeError) as exc:
                shown = f"{value:g}" if isinstance(value, float) else repr(value)
                raise ConfigError(
                    f"study.{name}", value, "", message=f"{where}: can be {shown}: {exc}"
                ) from None


def coerce(config: Any, name: str, value: Any) -> Any:
    """``value`` in the type of field ``name`` of the dataclass ``config``.

    A draw is a float; an integer field (``delay`` [samples], ``counts_per_rev``)
    gets it rounded, a boolean one its truth; anything else is passed as drawn.
    """
    field = {f.name: f for f in dataclasses.fields(config)}[name]
    current = getattr(config, name)
    annotation = str(field.type)
    if isinstance(current, bool) or annotation == "bool":
        return bool(value)
    integer = isinstance(current, int) or (
        current is None and "int" in annotation and "float" not in annotation
    )
    if integer and isinstance(value, float):
        return int(round(value))
    return value


def scalar_params(params: dict[str, Any], robot: Robot | None = None) -> dict[str, float]:
    """One number per parameter, for tables and scatter plots.

    A per-joint parameter becomes its RMS over joints (``name`` + ``".rms"``);
    with ``robot``, the link mass error becomes the error of the moving mass,
    Σ δ_j m_j / Σ m_j (``"model_error.mass.total"``), the one gravity feels.
    """
    out: dict[str, float] = {}
    for name, value in params.items():
        if isinstance(value, str):  # a setting drawn among strings: not on an axis
            continue
        if name == "model_error.mass" and robot is not None:
            masses = np.array([robot.model.inertias[j + 1].mass for j in range(len(value))])
            out[f"{name}.total"] = float(np.dot(value, masses) / masses.sum())
        elif isinstance(value, list):
            out[f"{name}.rms"] = float(np.sqrt(np.mean(np.square(value)))) if value else 0.0
        else:
            out[name] = float(value)
    return out


def _payload(robot: Robot, base: Scenario, p: dict[str, Any]) -> Payload:
    old = base.uncertainty.payloads[0] if base.uncertainty.payloads else None
    if old is not None and len(old.times) >= 2:
        t0, ramp = float(old.times[-2]), float(old.times[-1] - old.times[-2])
        mass, joint, point = float(old.masses[-1]), old.joint, old.point
    else:
        t0, ramp = PICK_FRACTION * base.duration, PICK_RAMP
        mass = 0.0
        joint, point = robot.payload_site()
    t0 = p.get("payload.time", t0)
    ramp = p.get("payload.ramp", ramp)
    mass = p.get("payload.mass", mass)
    if t0 <= 0.0:
        return Payload(joint, times=(0.0, ramp), masses=(0.0, mass), point=point)
    return Payload(joint, times=(0.0, t0, t0 + ramp), masses=(0.0, 0.0, mass), point=point)


def _friction(robot: Robot, base: Scenario, p: dict[str, Any]) -> Friction:
    viscous = np.zeros(robot.n)
    coulomb = np.zeros(robot.n)
    if "friction.scale" in p:
        ref = scenario_variant(robot, base, "friction").uncertainty.friction
        assert ref is not None
        viscous = viscous + p["friction.scale"] * ref.viscous
        coulomb = coulomb + p["friction.scale"] * ref.coulomb
    viscous = viscous + p.get("friction.viscous", 0.0)
    coulomb = coulomb + p.get("friction.coulomb", 0.0)
    return Friction(viscous=viscous, coulomb=coulomb)


def _disturbance(robot: Robot, base: Scenario, p: dict[str, Any]) -> Disturbance:
    ref = scenario_variant(robot, base, "disturbance").uncertainty.disturbance
    assert ref is not None
    amplitude = p.get("disturbance.scale", 1.0) * ref.amplitude
    omega = np.full(robot.n, p["disturbance.omega"]) if "disturbance.omega" in p else ref.omega
    return Disturbance(amplitude=amplitude, omega=omega, phase=ref.phase)


def _drive(robot: Robot, base: Scenario, p: dict[str, Any]) -> Drive:
    """The plant's unstated drive: ``drive.scale`` × the base's, plus the drawn values.

    The base's is the scenario's own unstated drive (``realistic``'s), none
    by default; ``drive.armature``, ``drive.damping`` and ``drive.coulomb``
    add the same value on every joint. The robot's stated drive stays: the
    controllers know it.
    """
    own = base.uncertainty.drive or Drive()
    ref = own.per_joint(robot.n)
    scale = p.get("drive.scale", 1.0)
    return Drive(
        armature=scale * ref.armature + p.get("drive.armature", 0.0),
        damping=scale * ref.damping + p.get("drive.damping", 0.0),
        coulomb=scale * ref.coulomb + p.get("drive.coulomb", 0.0),
    )


def _clip(robot: Robot, q: np.ndarray) -> np.ndarray:
    return np.clip(q, robot.lower, robot.upper)


def _seed(seed: int, index: int, group: str) -> int:
    from .spec import sample_rng

    return int(sample_rng(seed, index, f"{group}.seed").integers(2**31))
