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

#: Engines by name, as ``genfuzz run --plant`` takes them (and ``franka:HOST``, a robot).
PLANTS = ("pinocchio", "mujoco")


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


_KINDS = {bool: "0 or 1", int: "an integer", float: "a number"}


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
    options: dict[str, Any] = {"host": host}
    for pair in pairs:
        key, eq, value = pair.partition("=")
        key = key.strip()
        if key not in FRANKA_OPTIONS or not eq:
            raise ConfigError(
                "--plant",
                name,
                "",
                message=f"--plant franka: unknown option {pair!r}; options: "
                f"{', '.join(f'{k}=VALUE' for k in FRANKA_OPTIONS)}",
            )
        kind_ = FRANKA_OPTIONS[key]
        try:
            if kind_ is bool:
                if value.strip().lower() not in ("0", "1", "true", "false"):
                    raise ValueError(value)
                options[key] = value.strip().lower() in ("1", "true")
            else:
                options[key] = kind_(value)
        except ValueError:
            raise ConfigError(
                "--plant",
                name,
                "",
                message=f"--plant franka: {key} must be {_KINDS[kind_]}, got {value!r}",
            ) from None
    return options


def make_plant(
    name: str, robot: Robot, uncertainty: Uncertainty | None = None, **options: Any
) -> Plant:
    """The plant ``name`` (one of :data:`PLANTS`, or ``franka:HOST``) for ``robot``.

    ``uncertainty`` applies to the simulated engines; a robot has its own, so
    a Franka ignores it.

    Raises:
        ConfigError: Unknown name.
        MuJoCoNotFound: ``"mujoco"`` without mujoco installed.
        FrankaNotFound: ``"franka:HOST"`` without pylibfranka installed.

    """
    franka = franka_options(name)
    if franka is not None:
        return FrankaPlant(robot, **{**franka, **options})
    if name == "pinocchio":
        return PinocchioPlant(robot, uncertainty, **options)
    if name == "mujoco":
        return MuJoCoPlant(robot, uncertainty, **options)
    raise ConfigError(
        "--plant",
        name,
        "",
        message=f"unknown plant {name!r}; plants: {', '.join(PLANTS)}, franka:HOST",
    )


__all__ = [
    "INTEGRATORS",
    "PLANTS",
    "FrankaPlant",
    "MuJoCoPlant",
    "PinocchioPlant",
    "Plant",
    "FRANKA_OPTIONS",
    "franka_options",
    "make_plant",
]
