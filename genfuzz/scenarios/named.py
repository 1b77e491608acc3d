"""The default scenario of any arm, and the named variants a comparison runs.

The default for an arbitrary arm (:func:`arm_scenario`):

- **Home**: the robot's named home (the catalogue's), else one it can hold
  (:func:`~genfuzz.scenarios.home.choose_home`: gravity and the payload
  within :data:`~genfuzz.scenarios.home.SAFE_SHARE` of every effort limit
  along the reference; the payload shrinks, or the scenario refuses, where
  no home holds it).
- **Reference**: per-joint sinusoids around the home, ω = 1 rad/s, phases
  2πi/n (distinct, so the joints do not move in lockstep), starting at
  rest through a 2 s smooth ramp. Amplitude A_i = min(0.5 rad, 40 % of the
  distance from home to the nearer position limit, half the velocity
  limit / ω).
- **Payload**: a pick and place on the last link, as in the paper: a point
  mass of 12 % of the arm's moving mass (2.0 kg on a UR5 or a Panda; a
  lift's carriage not counted, :meth:`Robot.arm_mass`) at the
  tip frame of the last joint (of the hand where the last joints are a
  gripper's fingers, :meth:`Robot.payload_site`), picked up between 25 %
  and 25 % + 0.5 s of the run and held to the end. No controller is told.
- **Torque saturation** at the URDF effort limits (joints whose URDF limit is
  0 or missing are unsaturated, see :class:`~genfuzz.robot.JointInfo`).

The named scenarios (:func:`scenario_variant`, ``--scenario``) are variants
of a robot's default scenario (same reference, duration, initial state,
gravity and torque limits) with one kind of uncertainty (PAPER.md (8)–(9)):

| name | the plant has |
| --- | --- |
| ``nominal`` | nothing beyond the nominal model |
| ``payload`` | the default scenario's payload (Section 5's pick and place) |
| ``friction`` | F_v q̇ + F_c sgn(q̇): F_c and F_v · (peak reference speed) each 5 % of τ̄ |
| ``disturbance`` | τ_d,i = 10 % of τ̄_i · sin(π t + 2π i / n) |
| ``realistic`` | the default scenario's uncertainty and a drive, as on a real arm (below) |

The paper gives no friction or disturbance magnitudes (docs/deviations.md
D3), so they scale with the arm and the motion: τ̄_i is the peak nominal
torque |RNEA(q_d, q̇_d, q̈_d)|_i along the reference.

``realistic`` keeps the base scenario's uncertainty (the pick and place) and
gives every controller what an industrial arm's 1 kHz loop gives it
(:data:`REALISTIC_SENSING`, :data:`REALISTIC_ACTUATION`):

- 19-bit absolute encoders (2^19 counts per revolution: 1.2e-5 rad), no
  other noise or bias on q;
- q̇ estimated from the encoders by an α-β tracker at 50 Hz (the same lag
  as a 50 Hz low-pass of the finite difference, less noise:
  docs/architecture.md);
- one sample of measurement delay and one of command delay (2 ms in all at
  1 kHz, as a fieldbus master that latches at one sync and writes at the
  next);
- a drive (current loop) lag of 0.5 ms, saturation at the effort limits;
- the drive of a geared arm, which no controller is told of
  (:attr:`~genfuzz.uncertainty.Uncertainty.drive` =
  :func:`genfuzz.drive.typical_drive`: reflected rotor inertia, viscous and
  Coulomb friction per joint from the URDF's effort limits; none beyond a
  drive the robot states, :meth:`Robot.with_drive`; docs/design.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from ..drive import typical_drive
from ..exceptions import ConfigError, InfeasibleReferenceError
from ..reference import Reference, Sinusoid
from ..robot import Robot
from ..sensing import Actuation, Sensing
from ..uncertainty import Disturbance, Friction, Payload, Uncertainty
from .home import choose_home, payload_mass, refusal
from .paper import paper_scenario
from .scenario import Scenario

#: Default duration of an arm scenario [s].
ARM_DURATION = 30.0
#: Payload as a fraction of the arm's moving mass.
PAYLOAD_FRACTION = 0.12
#: Largest reference amplitude [rad].
MAX_AMPLITUDE = 0.5
#: Reference angular frequency [rad/s].
OMEGA = 1.0
#: Smooth start [s].
RAMP = 2.0


def arm_amplitude(robot: Robot, home: np.ndarray, omega: float = OMEGA) -> np.ndarray:
    """The default sinusoids' amplitudes around ``home`` [rad or m], shape (n,)."""
    return amplitude_within(robot.lower, robot.upper, robot.velocity_limit, home, omega)


def amplitude_within(
    lower: np.ndarray, upper: np.ndarray, velocity: np.ndarray, home: np.ndarray, omega: float
) -> np.ndarray:
    """:func:`arm_amplitude` from the limits [rad or m, rad/s or m/s], each (n,)."""
    room = np.minimum(home - lower, upper - home)  # inf for continuous
    amplitude = np.minimum(MAX_AMPLITUDE, 0.4 * room)
    amplitude = np.minimum(amplitude, 0.5 * velocity / omega)
    return np.maximum(amplitude, 0.0)


def arm_reference(
    robot: Robot,
    omega: float = OMEGA,
    ramp: float = RAMP,
    scale: float = 1.0,
    *,
    home: np.ndarray | None = None,
) -> Sinusoid:
    """Sinusoids around ``home`` (``robot.home`` if None) inside the position and velocity limits.

    ``scale`` multiplies the amplitudes (:func:`arm_scenario` lowers it for an
    arm whose effort limits cannot follow the full ones).
    """
    n = robot.n
    home = robot.home if home is None else home
    amplitude = arm_amplitude(robot, home, omega)
    phase = 2.0 * np.pi * np.arange(n) / n
    return Sinusoid(amplitude=scale * amplitude, omega=omega, phase=phase, offset=home, ramp=ramp)


def tip_point(robot: Robot) -> np.ndarray:
    """The tip of the last joint's body, in that joint's frame [m] (:meth:`Robot.tip_point`)."""
    return robot.tip_point()


def pick_and_place_payload(robot: Robot, duration: float, mass: float | None = None) -> Payload:
    """The default payload of :func:`arm_scenario`: ``mass`` [kg], the payload rule's if None."""
    if mass is None:
        mass = payload_mass(robot)
    t0 = 0.25 * duration
    joint, point = robot.payload_site()
    return Payload(joint, times=(0.0, t0, t0 + 0.5), masses=(0.0, 0.0, mass), point=point)


def arm_scenario(
    robot: Robot,
    duration: float = ARM_DURATION,
    *,
    reference: Reference | None = None,
    payload: bool = True,
) -> Scenario:
    """The default scenario for any arm (see the module docstring).

    The default sinusoids sit at the home :func:`~genfuzz.scenarios.home.choose_home`
    chooses (the first of the ``notes`` names it), with the payload it may
    have shrunk. They are scaled down, and the ``notes`` say so, where the
    arm's effort limits cannot follow them with the payload
    (``EFFORT_USE`` of the limit at most); where even holding home
    exceeds the limits, :func:`effort_shortfall` names the joint.

    Raises:
        RobotError: With the default reference, no home holds the arm
            without payload (:func:`~genfuzz.scenarios.home.refusal`).

    """
    home = None
    mass = None
    if reference is None:
        home = choose_home(robot)
        if home.refused:
            raise refusal(robot, home)
        mass = home.payload_mass
    uncertainty = Uncertainty(
        payloads=(pick_and_place_payload(robot, duration, mass),) if payload else ()
    )
    first = (home.describe(robot),) if home is not None else ()

    def make(ref: Reference, notes: tuple[str, ...] = ()) -> Scenario:
        ref0 = ref(0.0)
        return Scenario(
            name="arm",
            reference=ref,
            duration=duration,
            q0=ref0.q,
            dq0=ref0.dq,
            uncertainty=uncertainty,
            dt=1e-3,
            tail_fraction=1.0 / 3.0,
            gravity=None,
            torque_limit="urdf",
            notes=first + notes,
        )

    if reference is not None:
        return make(reference)
    assert home is not None
    scenario = make(arm_reference(robot, home=home.q))
    limit = robot.effort_limit
    if not np.any(np.isfinite(limit)):
        return scenario
    period = min(duration, 2.0 * np.pi / OMEGA + RAMP)  # the sinusoids repeat after it
    q = home.q

    def fits(scale: float) -> bool:
        trial = make(arm_reference(robot, scale=scale, home=q)).with_(duration=period)
        return bool(np.all(peak_torque(robot, trial, 200) <= EFFORT_USE * limit))

    if fits(1.0) or not fits(0.0):
        return scenario  # fits, or nothing can (effort_shortfall says which joint)
    lo, hi = 0.0, 1.0
    for _ in range(12):  # bisection of the amplitude scale
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return make(
        arm_reference(robot, scale=lo, home=q),
        (
            f"reference amplitudes scaled to {100 * lo:.0f} % so that the arm's effort limits "
            f"can follow them with the payload ({100 * EFFORT_USE:.0f} % of the limits at most)",
        ),
    )


#: Largest share of an effort limit the default reference may need.
EFFORT_USE = 0.8


def is_paper_arm(robot: Robot) -> bool:
    """Whether ``robot`` is the paper's two-link arm (robots/twolink.urdf)."""
    return robot.name == "twolink" and robot.n == 2


def default_scenario(robot: Robot, duration: float | None = None) -> Scenario:
    """Section 5 for the paper's arm; :func:`arm_scenario` for any other.

    ``duration`` [s]: the arm scenario's length, its payload picked up at a
    quarter of it (the paper's profile keeps its own times).
    """
    if is_paper_arm(robot):
        sc = paper_scenario()
        return sc if duration is None else sc.with_(duration=duration)
    return arm_scenario(robot) if duration is None else arm_scenario(robot, duration)


#: Scenario names, as ``--scenario`` takes them (``all`` runs every one).
SCENARIOS = ("nominal", "payload", "friction", "disturbance", "realistic")

#: Sensing of the ``realistic`` scenario: 19-bit encoders, q̇ by a 50 Hz
#: α-β tracker, one sample of measurement delay.
REALISTIC_SENSING = Sensing(counts_per_rev=2**19, velocity="tracker", cutoff_hz=50.0, delay=1)

#: Actuation of the ``realistic`` scenario: one sample of command delay, 0.5 ms drive lag.
REALISTIC_ACTUATION = Actuation(delay=1, time_constant=0.5e-3)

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
    robot = robot.with_gravity(scenario.gravity)
    peak = np.zeros(robot.n)
    for t in np.linspace(0.0, scenario.duration, samples):
        ref = scenario.reference(float(t))
        peak = np.maximum(peak, np.abs(robot.inverse_dynamics(ref.q, ref.dq, ref.ddq)))
    return np.maximum(peak, max(1e-2 * float(peak.max()), 1e-6))


def peak_torque(robot: Robot, scenario: Scenario, samples: int = 400) -> np.ndarray:
    """Peak |τ| of the nominal inverse dynamics along the reference, payloads at their largest.

    Returns:
        Per joint [N·m or N], shape (n,).

    """
    model = robot.with_gravity(scenario.gravity)
    model = robot.copy() if model is robot else model  # its own, for the payloads
    for p in scenario.uncertainty.payloads:
        j = p.joint if isinstance(p.joint, int) else robot.joint_names.index(p.joint)
        heaviest = float(np.max(p.masses))
        if heaviest > 0.0:
            model.add_point_mass(j, heaviest, p.point)
    peak = np.zeros(robot.n)
    for t in np.linspace(0.0, scenario.duration, samples):
        ref = scenario.reference(float(t))
        peak = np.maximum(peak, np.abs(model.inverse_dynamics(ref.q, ref.dq, ref.ddq)))
    return peak


def effort_shortfall(robot: Robot, scenario: Scenario, samples: int = 400) -> str | None:
    """One line saying where the reference needs more than the effort limits, or None.

    The nominal inverse dynamics along the reference, with the scenario's
    payloads at their largest, against the URDF effort limits (when the
    scenario saturates at them): a reference that needs more cannot be
    tracked, whatever the controller.
    """
    urdf_limits = isinstance(scenario.torque_limit, str) and scenario.torque_limit == "urdf"
    if not urdf_limits or not np.any(np.isfinite(robot.effort_limit)):
        return None
    peak = peak_torque(robot, scenario, samples)
    over = peak / robot.effort_limit
    worst = int(np.argmax(over))
    if not over[worst] > 1.0:
        return None
    from ..robot import effort_unit

    unit = effort_unit(robot.units[worst])
    return (
        f"{robot.name}: the reference needs up to {peak[worst]:.3g} {unit} on joint "
        f"{robot.joint_names[worst]!r} (limit {robot.effort_limit[worst]:.3g} {unit}): it cannot "
        "be tracked within the effort limits; choose another home or reference"
    )


def check_feasible(robot: Robot, scenario: Scenario) -> None:
    """Refuse, before the run, a reference the effort limits cannot track.

    The one gate of the rule "genfuzz never runs a reference it already knows
    it cannot track" (docs/design.md, "A home the arm can hold"): the nominal
    inverse dynamics along the reference, the scenario's payloads at their
    largest, against the URDF effort limits (:func:`effort_shortfall`).
    A scenario that does not saturate at the URDF's limits (``torque_limit``
    ``"none"`` or numbers) is not checked.

    Raises:
        InfeasibleReferenceError: One line naming the joint, the torque needed
            and its limit.

    """
    shortfall = effort_shortfall(robot, scenario)
    if shortfall is not None:
        raise InfeasibleReferenceError(
            "reference",
            scenario.name,
            "",
            message=f"{shortfall} (or set torque_limit = \"none\" to run it unsaturated)",
        )


def scenario_variant(robot: Robot, base: Scenario, name: str) -> Scenario:
    """The scenario ``name`` (one of :data:`SCENARIOS`) built on ``base``.

    Raises:
        ConfigError: Unknown name, or ``payload`` on a base without payload.

    """
    parse_scenarios([name])
    if name == "nominal":
        return base.with_(name=name, uncertainty=Uncertainty())
    if name == "realistic":
        # a geared arm's drive, unstated; a drive the robot states is the whole drive
        drive = typical_drive(robot) if robot.drive.zero else None
        uncertainty = replace(base.uncertainty, drive=drive)
        return base.with_(
            name=name,
            uncertainty=uncertainty,
            sensing=REALISTIC_SENSING,
            actuation=REALISTIC_ACTUATION,
        )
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


def is_paper_scenario(robot: Robot, scenario: Scenario) -> bool:
    """Whether ``scenario`` is Section 5 or one of its variants on the paper's arm."""
    return scenario.name == "paper" or (is_paper_arm(robot) and scenario.name in SCENARIOS)
