"""PD control plus gravity compensation from the nominal model (baseline ``pdg``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from ..robot import Robot
from .controller import Controller, TrackingError

#: Robot-scaled defaults of :meth:`PDGravity.for_robot`: k_p = 50 M̄_ii and
#: k_d = 20 M̄_ii, the paper's computed-torque gains (k_p = 50 s⁻², k_v = 20 s⁻¹)
#: in each joint's own inertia M̄_ii = M(q̄)_ii at the neutral configuration.
PDG_OMEGA2, PDG_DAMPING = 50.0, 20.0


class PDGravity(Controller):
    r"""PD feedback plus the nominal model's gravity, no feedforward.

    .. math::

        \tau = \hat G(q) - K_p e - K_d \dot e, \qquad e = q - q_d

    Ĝ is the nominal URDF's gravity torque; the payload, friction and
    disturbance of the plant are unknown to it. Without the feedforward
    M̂ q̈_d + Ĉ q̇_d, a moving reference leaves an error of order
    M q̈_d / K_p.

    Args:
        robot: The nominal model.
        kp: Position gains K_p > 0 [N·m/rad], scalar or shape (n,).
        kd: Velocity gains K_d > 0 [N·m·s/rad], scalar or shape (n,).

    Raises:
        ConfigError: A gain is not finite and > 0.
        DimensionError: A gain has neither shape () nor (n,).

    """

    name = "pdg"

    #: Names :meth:`for_robot` accepts.
    GAINS = ("kp", "kd")

    def __init__(self, robot: Robot, kp: Any, kd: Any) -> None:
        super().__init__(robot.n)
        self.robot = robot
        self.kp = _checks.positive_vector("kp", kp, robot.n)
        self.kd = _checks.positive_vector("kd", kd, robot.n)

    @classmethod
    def for_robot(cls, robot: Robot, **gains: Any) -> PDGravity:
        """Robot-scaled gains (``PDG_OMEGA2``, ``PDG_DAMPING``), ``gains`` overriding.

        Args:
            robot: The arm (its nominal model).
            **gains: Gains by name (those of ``GAINS``), overriding these.

        """
        _checks.known_gains(gains, cls.GAINS)
        inertia = np.diag(robot.mass_matrix(robot.neutral()))  # (n,) [kg·m²]
        kp = gains.get("kp", PDG_OMEGA2 * inertia)
        kd = gains.get("kd", PDG_DAMPING * inertia)
        return cls(robot, kp, kd)

    def compute(
        self, q: np.ndarray, dq: np.ndarray, ddq_des: np.ndarray, err: TrackingError, dt: float
    ) -> np.ndarray:
        return self.robot.gravity(q) - self.kp * err.e - self.kd * err.de  # (n,) [N·m]
