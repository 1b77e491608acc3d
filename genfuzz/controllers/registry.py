"""The controllers by name, as ``genfuzz run --controller`` and study files take them.

Each entry builds a controller for a robot and a scenario, with the paper's
gains on the paper's arm and gains designed for the arm otherwise. The
registry sits on top of ``controllers/``: it knows the scenarios (to tell
Section 5 from an arm scenario), never the loop, the viewer or the reports.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from .. import _checks
from ..exceptions import ConfigError
from ..paper import PAPER_KP, PAPER_KV, paper_computed_torque, paper_controller
from ..robot import Robot
from ..scenarios import Scenario, is_paper_arm, is_paper_scenario
from . import design
from .afismc import AdaptiveFuzzyISMC
from .computed_torque import ComputedTorque
from .controller import Controller
from .pd_gravity import PDGravity
from .sliding_mode import SlidingMode
from .slotine_li import SlotineLi

#: Builds a controller for a robot and scenario; keyword arguments override
#: its gains (unknown ones raise :class:`ConfigError`).
ControllerFactory = Callable[..., Controller]


def _afismc(robot: Robot, scenario: Scenario, **gains: Any) -> Controller:
    # The paper's gains are for its loop: exact q and q̇ (an estimated q̇: D16).
    if is_paper_scenario(robot, scenario) and scenario.sensing.ideal:
        ctrl = paper_controller(**gains)
        ctrl.joint_names, ctrl.robot_name = list(robot.joint_names), robot.name  # its identity
        return ctrl
    return AdaptiveFuzzyISMC.for_robot(
        robot,
        scenario.reference,
        scenario.duration,
        loop=scenario.loop_model(),
        **gains,
    )


def _afismc_prior(robot: Robot, scenario: Scenario, **gains: Any) -> Controller:
    return AdaptiveFuzzyISMC.for_robot(
        robot,
        scenario.reference,
        scenario.duration,
        prior=True,
        loop=scenario.loop_model(),
        **gains,
    )


def _ctc(robot: Robot, scenario: Scenario, **gains: Any) -> Controller:
    if not gains:
        return paper_computed_torque(robot)
    _checks.known_gains(gains, ("kp", "kv"))
    return ComputedTorque(robot, gains.get("kp", PAPER_KP), gains.get("kv", PAPER_KV))


def _pdg(robot: Robot, scenario: Scenario, **gains: Any) -> Controller:
    return PDGravity.for_robot(robot, **gains)


def _smc(robot: Robot, scenario: Scenario, **gains: Any) -> Controller:
    return SlidingMode.for_robot(robot, **gains)


def _slotine_li(robot: Robot, scenario: Scenario, **gains: Any) -> Controller:
    return SlotineLi.for_robot(robot, **gains)


#: What the factories set from the robot and the scenario: never a gain.
FACTORY_ARGUMENTS = (
    "robot", "scenario", "reference", "duration", "prior", "loop", "sensing", "actuation", "dt",
)  # fmt: skip


def _gains_only(factory: ControllerFactory) -> ControllerFactory:
    """``factory`` refusing, in one line, a gain named like one of its own arguments."""

    def build(robot: Robot, scenario: Scenario, /, **gains: Any) -> Controller:
        taken = [name for name in gains if name in FACTORY_ARGUMENTS]
        if taken:
            raise ConfigError(
                "gain",
                taken[0],
                "",
                message=f"unknown gain {taken[0]!r}: genfuzz sets it from the robot and "
                "the scenario",
            )
        controller = factory(robot, scenario, **gains)
        controller.set_friction(robot.drive)  # a stated drive's friction, fed forward (D25)
        return controller

    build.__doc__, build.__name__ = factory.__doc__, factory.__name__
    return build


#: Controllers by name, as ``--controller`` takes them (``all`` runs every one).
CONTROLLERS: dict[str, ControllerFactory] = {
    name: _gains_only(factory)
    for name, factory in {
        "afismc": _afismc,
        "afismc-prior": _afismc_prior,
        "ctc": _ctc,
        "pdg": _pdg,
        "smc": _smc,
        "slotine-li": _slotine_li,
    }.items()
}

#: Controllers of :data:`CONTROLLERS` whose learned state a run folder keeps.
ADAPTIVE = ("afismc", "afismc-prior")

#: Controllers run when none are named: for the paper's arm, and for any other.
PAPER_CONTROLLERS = ("afismc", "ctc")
DEFAULT_CONTROLLERS = ("afismc", "afismc-prior", "ctc")


def default_controllers(robot: Robot) -> tuple[str, ...]:
    """The controllers ``genfuzz run`` uses when ``--controller`` is not given."""
    return default_controllers_and_notes(robot)[0]


def default_controllers_and_notes(
    robot: Robot, scenarios: Sequence[Scenario] = ()
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """:func:`default_controllers`, and one line per controller they leave out, saying why.

    ``afismc`` is left out where it cannot hold the arm in sampled time
    (:func:`~genfuzz.controllers.design.unmodelled_loop`), or in the lag of
    the loop of one of ``scenarios`` (:func:`~genfuzz.controllers.design.lagged_loop`).
    """
    if is_paper_arm(robot):
        return PAPER_CONTROLLERS, ()
    left_out = design.unmodelled_loop(robot)
    for scenario in scenarios:
        if left_out is None:
            left_out = design.lagged_loop(
                robot, scenario.reference, scenario.duration, scenario.loop_model()
            )
    if left_out is not None:
        return tuple(name for name in DEFAULT_CONTROLLERS if name != "afismc"), (left_out,)
    return DEFAULT_CONTROLLERS, ()


def parse_controllers(spec: str | Sequence[str]) -> list[str]:
    """Controller names from ``"a,b"`` or a list, checked against :data:`CONTROLLERS`."""
    names = [s.strip() for s in spec.split(",")] if isinstance(spec, str) else list(spec)
    names = [s for s in names if s]
    if names == ["all"]:
        return list(CONTROLLERS)
    if not names:
        raise ConfigError("--controller", spec, "names no controller")
    for name in names:
        if name not in CONTROLLERS:
            raise ConfigError(
                "--controller",
                name,
                "is unknown",
                message=f"unknown controller {name!r}; controllers: "
                f"{', '.join(CONTROLLERS)} (or all)",
            )
    if len(set(names)) != len(names):
        raise ConfigError("--controller", spec, "names a controller twice")
    return names
