"""Plants: the engines behind the :class:`Plant` protocol that the closed loop drives.

:class:`PinocchioPlant` (the default) integrates Pinocchio's ABA;
:class:`MuJoCoPlant` (extra ``genfuzz[mujoco]``) runs the same URDF in
MuJoCo; :class:`FrankaPlant` (extra ``genfuzz[franka]``) is a real Franka (or
franky-sim) through libfranka; a user's own plant subclasses :class:`Plant`.
"""

from __future__ import annotations

from typing import Any

from ..exceptions import ConfigError
from ..robot import Robot
from ..uncertainty import Uncertainty
from .franka_plant import FrankaPlant
from .mujoco_plant import MuJoCoPlant
from .pinocchio_plant import INTEGRATORS, PinocchioPlant
from .plant import Plant

#: Engines by name, as ``genfuzz run --plant`` takes them (and ``franka:HOST``, a robot;
#: ``mujoco:KEY=VALUE,…`` and ``mujoco:franka``, :func:`mujoco_options`).
PLANTS = ("pinocchio", "mujoco")

#: Options of ``mujoco:KEY=VALUE,…`` and their types (:class:`MuJoCoPlant`'s arguments).
MUJOCO_OPTIONS: dict[str, type] = {"integrator": str, "substeps": int}

#: The integrator of ``mujoco:franka``: franky-sim's (its fr3.xml), one step per tick.
FRANKA_INTEGRATOR = "implicitfast"


#: Options of ``franka:HOST,KEY=VALUE,…`` and their types (:class:`FrankaPlant`'s arguments).
FRANKA_OPTIONS: dict[str, type] = {
    "rate_limit": float,
    "max_missed": int,
    "budget": float,
    "position_margin": float,
    "velocity_fraction": float,
    "move_speed": float,
    "realtime": bool,
}


_KINDS = {bool: "0 or 1", int: "an integer", float: "a number", str: "a name"}


def franka_options(name: str) -> dict[str, Any] | None:
    """``{"host": HOST, **options}`` of a plant name ``franka:HOST[,KEY=VALUE…]``, else None.

    Raises:
        ConfigError: ``franka:`` with no host, an unknown key or a bad value.

    """
    kind, sep, rest = name.partition(":")
    if kind != "franka" or not sep:
        return None
    host, *pairs = (part.strip() for part in rest.split(","))
    if not host:
        raise ConfigError(
            "--plant", name, "", message="--plant franka:HOST needs the robot's address"
        )
    return {"host": host, **_options(name, "franka", pairs, FRANKA_OPTIONS)}


def mujoco_options(name: str) -> dict[str, Any] | None:
    """The :class:`MuJoCoPlant` options of ``mujoco[:KEY=VALUE,…]``, else None.

    ``mujoco:franka`` (first, then options) is MuJoCo as the Franka presents
    itself (``{"franka": True}``): the run takes ``--plant franka``'s
    conventions (:func:`robot_conventions`: the robot compensates its own
    gravity, so neither the plant nor the model has any, and the scenario's
    uncertainty does not apply), integrated as franky-sim does
    (:data:`FRANKA_INTEGRATOR`): the simulation of a ``--plant franka:HOST``
    run, for the same command.

    Raises:
        ConfigError: An unknown key or a bad value.

    """
    kind, sep, rest = name.partition(":")
    if kind != "mujoco":
        return None
    pairs = [part.strip() for part in rest.split(",")] if sep else []
    options: dict[str, Any] = {}
    if pairs and pairs[0] == "franka":
        options = {"franka": True, "integrator": FRANKA_INTEGRATOR}
        pairs = pairs[1:]
    return {**options, **_options(name, "mujoco", pairs, MUJOCO_OPTIONS)}


def robot_conventions(name: str) -> bool:
    """Whether plant ``name`` presents a Franka's conventions: ``franka:HOST`` or ``mujoco:franka``.

    Such a run's model has no gravity (the robot compensates it itself), and
    the scenario's uncertainty, sensing and actuation do not apply.
    """
    if franka_options(name) is not None:
        return True
    options = mujoco_options(name)
    return bool(options and options.get("franka"))


def check_plant(name: str) -> str:
    """``name`` if it is a plant :func:`make_plant` builds (its options checked).

    Raises:
        ConfigError: Not one (the message lists the plants), or a bad option.

    """
    if name in PLANTS or franka_options(name) is not None or mujoco_options(name) is not None:
        return name
    raise ConfigError(
        "--plant",
        name,
        "",
        message=f"unknown plant {name!r}; plants: {', '.join(PLANTS)}, mujoco:KEY=VALUE,…, "
        "mujoco:franka, franka:HOST",
    )


def _options(name: str, kind: str, pairs: list[str], table: dict[str, type]) -> dict[str, Any]:
    """``KEY=VALUE`` pairs of plant ``name`` checked against ``table`` (key → type)."""
    options: dict[str, Any] = {}
    for pair in pairs:
        key, eq, value = pair.partition("=")
        key = key.strip()
        if key not in table or not eq:
            raise ConfigError(
                "--plant",
                name,
                "",
                message=f"--plant {kind}: unknown option {pair!r}; options: "
                f"{', '.join(f'{k}=VALUE' for k in table)}",
            )
        kind_ = table[key]
        try:
            if kind_ is bool:
                if value.strip().lower() not in ("0", "1", "true", "false"):
                    raise ValueError(value)
                options[key] = value.strip().lower() in ("1", "true")
            elif kind_ is str:
                options[key] = value.strip()
            else:
                options[key] = kind_(value)
        except ValueError:
            raise ConfigError(
                "--plant",
                name,
                "",
                message=f"--plant {kind}: {key} must be {_KINDS[kind_]}, got {value!r}",
            ) from None
    return options


def make_plant(
    name: str, robot: Robot, uncertainty: Uncertainty | None = None, **options: Any
) -> Plant:
    """The plant ``name`` (one of :data:`PLANTS`, ``mujoco:…`` or ``franka:HOST``) for ``robot``.

    ``uncertainty`` applies to the simulated engines; a robot has its own, so
    a Franka, and MuJoCo as one (``mujoco:franka``), ignore it.

    Raises:
        ConfigError: Unknown name, or a bad option.
        MuJoCoNotFound: ``"mujoco"`` without mujoco installed.
        FrankaNotFound: ``"franka:HOST"`` without pylibfranka installed.

    """
    franka = franka_options(name)
    if franka is not None:
        return FrankaPlant(robot, **{**franka, **options})
    if name == "pinocchio":
        return PinocchioPlant(robot, uncertainty, **options)
    mujoco = mujoco_options(check_plant(name))
    assert mujoco is not None
    if mujoco.pop("franka", False):
        uncertainty = None
    return MuJoCoPlant(robot, uncertainty, **{**mujoco, **options})


__all__ = [
    "INTEGRATORS",
    "PLANTS",
    "FrankaPlant",
    "MuJoCoPlant",
    "PinocchioPlant",
    "Plant",
    "FRANKA_INTEGRATOR",
    "FRANKA_OPTIONS",
    "MUJOCO_OPTIONS",
    "check_plant",
    "franka_options",
    "make_plant",
    "mujoco_options",
    "robot_conventions",
]
