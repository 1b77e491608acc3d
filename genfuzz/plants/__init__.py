"""Plants: the engines behind the :class:`Plant` protocol that the closed loop drives.

:class:`PinocchioPlant` (the default) integrates Pinocchio's ABA;
:class:`MuJoCoPlant` (extra ``genfuzz[mujoco]``) runs the same URDF in
MuJoCo; a user's own plant subclasses :class:`Plant`.
"""

from __future__ import annotations

from typing import Any

from ..exceptions import ConfigError
from ..robot import Robot
from ..uncertainty import Uncertainty
from .mujoco_plant import MuJoCoPlant
from .pinocchio_plant import INTEGRATORS, PinocchioPlant
from .plant import Plant

#: Engines by name, as ``genfuzz run --plant`` takes them.
PLANTS = ("pinocchio", "mujoco")


def make_plant(
    name: str, robot: Robot, uncertainty: Uncertainty | None = None, **options: Any
) -> Plant:
    """The plant ``name`` (one of :data:`PLANTS`) for ``robot`` with ``uncertainty``.

    Raises:
        ConfigError: Unknown name.
        MuJoCoNotFound: ``"mujoco"`` without mujoco installed.

    """
    if name == "pinocchio":
        return PinocchioPlant(robot, uncertainty, **options)
    if name == "mujoco":
        return MuJoCoPlant(robot, uncertainty, **options)
    raise ConfigError(
        "--plant", name, "", message=f"unknown plant {name!r}; plants: {', '.join(PLANTS)}"
    )


__all__ = ["INTEGRATORS", "PLANTS", "MuJoCoPlant", "Plant", "PinocchioPlant", "make_plant"]
