"""Classic boundary-layer sliding-mode control on the nominal model (baseline ``smc``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from ..robot import Robot
from .controller import Controller, TrackingError

#: Defaults of :class:`SlidingMode`: λ = 5 s⁻¹, K = 20 rad/s², Φ = 0.1 rad/s
#: (the layer's rate K/Φ = 200 s⁻¹ is 0.2 per step at 1 kHz). On Section 5's
#: payload K = 5 or 10 rad/s² is below the model error of joint 2 and it
#: slides off (tail RMS error > 1 rad).
SMC_LAMBDA, SMC_K, SMC_PHI = 5.0, 20.0, 0.1


class SlidingMode(Controller):
    r"""Sliding-mode control with a boundary layer, on the nominal model.

    .. math::

        s = \dot e + \lambda e, \qquad
        \ddot q_r = \ddot q_d - \lambda \dot e, \qquad
        \tau = \hat M(q)\,\big(\ddot q_r - K \operatorname{sat}(s / \Phi)\big)
               + \hat C(q, \dot q)\,\dot q + \hat G(q)

    with e = q − q_d. On the exact model ṡ = −K sat(s/Φ): s reaches the
    layer |s| ≤ Φ in finite time and then decays with rate K/Φ; a model error
    of acceleration d (‖d‖ < K) leaves |s| ≲ Φ d / K, so |e| ≲ Φ d / (K λ).
    The right-hand side is one RNEA call on the nominal model.

    Args:
        robot: The nominal model.
        lam: Surface slope λ > 0 [1/s], scalar or shape (n,).
        k: Switching gain K > 0 [rad/s²], scalar or shape (n,).
        phi: Boundary-layer width Φ > 0 [rad/s], scalar or shape (n,).

    Raises:
        ConfigError: A gain is not finite and > 0.
        DimensionError: A gain has neither shape () nor (n,).

    """

    name = "smc"

    #: Names :meth:`for_robot` accepts.
    GAINS = ("lam", "k", "phi")

    def __init__(
        self, robot: Robot, lam: Any = SMC_LAMBDA, k: Any = SMC_K, phi: Any = SMC_PHI
    ) -> None:
        super().__init__(robot.n)
        self.robot = robot
        self.lam = _checks.positive_vector("lam", lam, robot.n)
        self.k = _checks.positive_vector("k", k, robot.n)
        self.phi = _checks.positive_vector("phi", phi, robot.n)
        self.s = np.zeros(self.n)

    @classmethod
    def for_robot(cls, robot: Robot, **gains: Any) -> SlidingMode:
        """The defaults (already in the robot's units: accelerations), ``gains`` overriding.

        Args:
            robot: The arm (its nominal model).
            **gains: Gains by name (those of ``GAINS``), overriding these.

        """
        _checks.known_gains(gains, cls.GAINS)
        return cls(robot, **gains)

    def reset(self) -> None:
        """Zero ∫e and s."""
        super().reset()
        self.s = np.zeros(self.n)

    def compute(
        self, q: np.ndarray, dq: np.ndarray, ddq_des: np.ndarray, err: TrackingError, dt: float
    ) -> np.ndarray:
        s = err.de + self.lam * err.e  # (n,) [rad/s]
        ddq_r = ddq_des - self.lam * err.de  # (n,) [rad/s²]
        acc = ddq_r - self.k * np.clip(s / self.phi, -1.0, 1.0)
        self.s = s
        return self.robot.inverse_dynamics(q, dq, acc)  # M̂ acc + Ĉ q̇ + Ĝ [N·m]

    def telemetry(self) -> dict[str, np.ndarray]:
        """S (n,) after the last step."""
        return {"s": self.s.copy()}
