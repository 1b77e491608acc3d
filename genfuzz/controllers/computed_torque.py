"""Computed torque control on the nominal model: the paper's baseline."""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from .. import _checks
from ..robot import Robot
from .controller import Controller, TrackingError


class ComputedTorque(Controller):
    r"""Computed torque control with the nominal model (Section 5's baseline).

    .. math::

        \tau = M(q)\,(\ddot q_d + k_v \dot{\tilde e} + k_p \tilde e) + C(q, \dot q)\dot q + G(q),
        \qquad \tilde e = q_d - q

    The paper writes the law with its own e = q − q_d, which makes the loop
    unstable; with ẽ = q_d − q the error obeys ë + k_v ė + k_p e = 0 on the
    exact model (docs/deviations.md). The model is the nominal one the
    controller is given: payload, friction and disturbances of the plant are
    unknown to it, which leaves the steady-state error the paper shows.

    Args:
        robot: The nominal model.
        kp: Position gain k_p [1/s²], scalar or shape (n,) (the paper: 50).
        kv: Velocity gain k_v [1/s], scalar or shape (n,) (the paper: 20).

    """

    name = "ctc"

    def __init__(self, robot: Robot, kp: Any = 50.0, kv: Any = 20.0) -> None:
        super().__init__(robot.n)
        self.robot = robot
        self.kp = _checks.positive_vector("kp", kp, robot.n)
        self.kv = _checks.positive_vector("kv", kv, robot.n)
        z = np.zeros(robot.n)
        _acceleration(z, z, z, z, z)  # compiled (or loaded from the cache) now, not on a step

    def compute(
        self, q: np.ndarray, dq: np.ndarray, ddq_des: np.ndarray, err: TrackingError, dt: float
    ) -> np.ndarray:
        # e = q − q_d in TrackingError; the stable law uses q_d − q = −e.
        acc = _acceleration(ddq_des, self.kv, err.de, self.kp, err.e)  # (n,) [rad/s²]
        return self.robot.inverse_dynamics(q, dq, acc)  # M acc + C q̇ + G [N·m]


@nb.njit(cache=True, nogil=True)
def _acceleration(
    ddq_des: np.ndarray, kv: np.ndarray, de: np.ndarray, kp: np.ndarray, e: np.ndarray
) -> np.ndarray:  # pragma: no cover - compiled
    """q̈_d − k_v ė − k_p e, a new (n,) array: numpy's expression, element by element."""
    acc = np.empty(ddq_des.shape[0])
    for i in range(acc.shape[0]):
        acc[i] = ddq_des[i] - kv[i] * de[i] - kp[i] * e[i]
    return acc
