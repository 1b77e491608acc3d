"""The named scenarios of a comparison: nominal, payload, friction, disturbance.

Each is a variant of a robot's default scenario (same reference, duration,
initial state, gravity and torque limits) with one kind of uncertainty
(PAPER.md (8)–(9)):

| name | the plant has |
| --- | --- |
| ``nominal`` | nothing beyond the nominal model |
| ``payload`` | the default scenario's payload (Section 5's pick and place) |
| ``friction`` | F_v q̇ + F_c sgn(q̇): F_c = 5 % of τ̄, F_v = 5 % of τ̄ at the peak reference speed |
| ``disturbance`` | τ_d,i = 10 % of τ̄_i · sin(π t + 2π i / n) |

The paper gives no friction or disturbance magnitudes (docs/deviations.md
D3), so they scale with the arm and the motion: τ̄_i is the peak nominal
torque |RNEA(q_d, q̇_d, q̈_d)|_i along the reference.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .exceptions import ConfigError
from .robot import Robot
from .scenario import Scenario
from .uncertainty import Disturbance, Friction, Uncertainty

#: Scenario names, as ``--scenario`` takes them (``all`` runs every one).
SCENARIOS = ("nominal", "payload", "friction", "disturbance")

#: Coulomb friction as a fraction of τ̄, and viscous friction's share of τ̄ at
#: the peak reference speed.
FRICTION_COULOMB, FRICTION_VISCOUS = 0.05, 0.05

#: Disturbance amplitude as a fraction of τ̄, and its frequency [rad/s].
DISTURBANCE_FRACTION, DISTURBANCE_OMEGA = 0.10, np.pi

#: Slowest reference speed used to scale viscous friction [rad/s].
_MIN_SPEED = 0.1


def parse_scenarios(spec: str | Sequence[str]) -> list[str]:
    """Scenario names from ``"a,b"``, ``"all"`` or a list, checked against :data:`SCENARIOS`."""
    names = [s.strip() for s in spec.split(",")] if isinstance(spec, str) else list(spec)
    names = [s for s in names if s]
    if names == ["all"]:
        return list(SCENARIOS)
    if not names:
        raise ConfigError("--scenario", spec, "names no scenario")
    for name in names:
        if name not in SCENARIOS:
            raise ConfigError(
                "--scenario",
                name,
                "is unknown",
                message=f"unknown scenario {name!r}; scenarios: {', '.join(SCENARIOS)} (or all)",
            )
    if len(set(names)) != len(names):
        raise ConfigError("--scenario", spec, "names a scenario twice")
    return names


def reference_torque(robot: Robot, scenario: Scenario, samples: int = 400) -> np.ndarray:
    """τ̄: peak |M q̈_d + C q̇_d + G| of the nominal model along the reference [N·m], (n,).

    Each entry is at least 1 % of the largest (and > 0).
    """
    if scenario.gravity is not None:
        robot = robot.copy()
        robot.set_gravity(scenario.gravity)
    peak = np.zeros(robot.n)
    for t in np.linspace(0.0, scenario.duration, samples):
        ref = scenario.reference(float(t))
        peak = np.maximum(peak, np.abs(robot.inverse_dynamics(ref.q, ref.dq, ref.ddq)))
    return np.maximum(peak, max(1e-2 * float(peak.max()), 1e-6))


def scenario_variant(robot: Robot, base: Scenario, name: str) -> Scenario:
    """The scenario ``name`` (one of :data:`SCENARIOS`) built on ``base``.

    Raises:
        ConfigError: Unknown name, or ``payload`` on a base without payload.

    """
    parse_scenarios([name])
    if name == "nominal":
        return base.with_(name=name, uncertainty=Uncertainty())
    if name == "payload":
        if not base.uncertainty.payloads:
            raise ConfigError("scenario", name, "needs a base scenario with a payload")
        return base.with_(name=name, uncertainty=Uncertainty(payloads=base.uncertainty.payloads))
    tau = reference_torque(robot, base)
    if name == "friction":
        dq_min, dq_max = base.reference.velocity_bounds(base.duration)
        speed = np.maximum(np.maximum(np.abs(dq_max), np.abs(dq_min)), _MIN_SPEED)  # [rad/s]
        friction = Friction(viscous=FRICTION_VISCOUS * tau / speed, coulomb=FRICTION_COULOMB * tau)
        return base.with_(name=name, uncertainty=Uncertainty(friction=friction))
    n = robot.n
    disturbance = Disturbance(
        amplitude=DISTURBANCE_FRACTION * tau,
        omega=np.full(n, DISTURBANCE_OMEGA),
        phase=2.0 * np.pi * np.arange(n) / n,
    )
    return base.with_(name=name, uncertainty=Uncertainty(disturbance=disturbance))
