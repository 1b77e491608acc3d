"""Adaptive computed torque of Slotine and Li (1987) (baseline ``slotine-li``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from .. import _checks
from ..robot import Robot
from .controller import Controller, TrackingError

#: Defaults of :meth:`SlotineLi.for_robot`: λ = 5 s⁻¹, K_D = 20 M̄_ii, γ = 3.
SL_LAMBDA, SL_DAMPING, SL_GAMMA = 5.0, 20.0, 3.0

#: |g| of the torque scale τ̄ = m_total g L of ``adaptation_gain`` [m/s²].
_G_SCALE = 9.81


class SlotineLi(Controller):
    r"""Adaptive computed torque: the dynamic parameters π are estimated online.

    Reference velocity, sliding variable and control law (Slotine & Li 1987):

    .. math::

        \dot q_r = \dot q_d - \Lambda e, \quad s = \dot q - \dot q_r = \dot e + \Lambda e,
        \quad \tau = Y(q, \dot q, \dot q_r, \ddot q_r)\,\hat\pi - K_D s,
        \quad \dot{\hat\pi} = -\Gamma\, Y^\top s

    with e = q − q_d and Y π = M(q) q̈_r + C(q, q̇) q̇_r + G(q), C the
    Christoffel-symbol Coriolis matrix (Ṁ − 2C skew-symmetric, which the
    proof with V = ½ sᵀ M s + ½ π̃ᵀ Γ⁻¹ π̃ needs).

    Pinocchio's ``computeJointTorqueRegressor`` gives Y_p(q, v, a) with
    RNEA(q, v, a) = Y_p π, i.e. M a + C(q, v) v + G: a quadratic form in v,
    not the bilinear C(q, q̇) q̇_r. Because the Christoffel form
    b(v, w) = C(q, v) w is symmetric and bilinear, polarisation recovers it
    exactly from three regressor calls (gravity cancels in the difference):

    .. math::

        Y = Y_p(q, 0, \ddot q_r)
            + \tfrac14\big[Y_p(q, \dot q + \dot q_r, 0) - Y_p(q, \dot q - \dot q_r, 0)\big]

    (Using Y_p(q, q̇, q̈_r) instead would leave C(q, q̇) s out of the error
    dynamics and the ½ sᵀṀs term of V̇ uncancelled.) π has 10 entries per
    body, [m, mc, I] in the joint frame (:meth:`Robot.dynamic_parameters`);
    π̂(0) is the nominal URDF's. The adaptation gain is diagonal,
    Γ = (γ / τ̄) diag(σ²) (``adaptation_gain``), σ the size of each
    parameter (body mass m_b for m, m_b L for mc, m_b L² for I, L the arm's
    extent) and τ̄ = m_total g L a torque scale: in the relative parameters
    p = π / σ the law reads ṗ = −γ (Y σ / τ̄)ᵀ s, so γ [1/rad] means the same
    on any arm. The law is integrated by
    explicit Euler over the controller period. There is no projection: π̂
    need not stay physically consistent.

    Args:
        robot: The nominal model (its structure and π̂(0)).
        lam: Λ > 0 [1/s], scalar or shape (n,).
        kd: K_D > 0 [N·m·s/rad], scalar or shape (n,).
        gamma: γ > 0 [1/rad], the scale of Γ.

    Raises:
        ConfigError: A gain is not finite and > 0.
        DimensionError: A gain has neither shape () nor (n,).

    """

    name = "slotine-li"

    #: Names :meth:`for_robot` accepts.
    GAINS = ("lam", "kd", "gamma")

    def __init__(self, robot: Robot, lam: Any, kd: Any, gamma: float = SL_GAMMA) -> None:
        super().__init__(robot.n)
        self.robot = robot
        self.lam = _checks.positive_vector("lam", lam, robot.n)
        self.kd = _checks.positive_vector("kd", kd, robot.n)
        self.gamma = _checks.positive("gamma", gamma)
        self.pi0 = robot.dynamic_parameters()  # (p,) [kg, kg·m, kg·m²]
        self.gamma_diag = adaptation_gain(robot, self.gamma)  # (p,), Γ's diagonal
        self._sigma = parameter_scales(robot)[1]
        self._zero = np.zeros(self.n)
        self.reset()

    @classmethod
    def for_robot(cls, robot: Robot, **gains: Any) -> SlotineLi:
        """Λ = 5 s⁻¹, K_D = 20 M̄_ii (M̄ at the neutral pose), γ = 3; ``gains`` overriding.

        Args:
            robot: The arm (its nominal model).
            **gains: Gains by name (those of ``GAINS``), overriding these.

        """
        _checks.known_gains(gains, cls.GAINS)
        inertia = np.diag(robot.mass_matrix(robot.neutral()))  # (n,) [kg·m²]
        return cls(
            robot,
            gains.get("lam", SL_LAMBDA),
            gains.get("kd", SL_DAMPING * inertia),
            gains.get("gamma", SL_GAMMA),
        )

    def reset(self) -> None:
        """Zero ∫e; π̂ back to the nominal parameters."""
        super().reset()
        self.pi_hat = self.pi0.copy()
        self.s = np.zeros(self.n)

    def regressor(
        self, q: np.ndarray, dq: np.ndarray, dq_r: np.ndarray, ddq_r: np.ndarray
    ) -> np.ndarray:
        """Y with Y π = M(q) q̈_r + C(q, q̇) q̇_r + G(q), shape (n, p).

        Args:
            q: Joint positions [rad or m], shape (n,).
            dq: Joint velocities [rad/s or m/s], shape (n,).
            dq_r: Reference velocities q̇_r [rad/s or m/s], shape (n,).
            ddq_r: Reference accelerations q̈_r [rad/s² or m/s²], shape (n,).

        """
        r = self.robot
        return r.torque_regressor(q, self._zero, ddq_r) + 0.25 * (
            r.torque_regressor(q, dq + dq_r, self._zero)
            - r.torque_regressor(q, dq - dq_r, self._zero)
        )

    def compute(
        self, q: np.ndarray, dq: np.ndarray, ddq_des: np.ndarray, err: TrackingError, dt: float
    ) -> np.ndarray:
        s = err.de + self.lam * err.e  # (n,) [rad/s]
        dq_r = dq - s  # q̇_d − Λe, (n,) [rad/s]
        ddq_r = ddq_des - self.lam * err.de  # (n,) [rad/s²]
        y = self.regressor(q, dq, dq_r, ddq_r)  # (n, p)
        tau = y @ self.pi_hat - self.kd * s  # (n,) [N·m]
        self.pi_hat = self.pi_hat - dt * self.gamma_diag * (y.T @ s)
        self.s = s
        return tau

    def telemetry(self) -> dict[str, np.ndarray]:
        """S (n,) and ‖(π̂ − π̂(0)) / σ‖ (1,) after the last step."""
        change = (self.pi_hat - self.pi0) / self._sigma
        return {"s": self.s.copy(), "pi_change": np.array([np.linalg.norm(change)])}


def adaptation_gain(robot: Robot, gamma: float) -> np.ndarray:
    """Γ's diagonal, (γ / τ̄) σ², shape (10·nb,) [kg²/(N·m·rad) … per parameter].

    τ̄ = m_total · 9.81 m/s² · L [N·m], σ and L from :func:`parameter_scales`.
    """
    reach, sigma = parameter_scales(robot)
    return gamma * sigma**2 / (robot.total_mass() * _G_SCALE * reach)


def parameter_scales(robot: Robot) -> tuple[float, np.ndarray]:
    """L [m] and σ per dynamic parameter, shape (10·nb,): [m_b, m_b L ×3, m_b L² ×6] per body.

    m_b is the body's nominal mass (at least 0.1 % of the arm's), L the
    largest distance of a joint or centre of mass from the base at the
    neutral pose (at least 0.1 m).
    """
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, robot.configuration(robot.neutral()))
    reach = 0.1
    for j in range(1, model.njoints):
        placement = data.oMi[j]
        reach = max(
            reach,
            float(np.linalg.norm(placement.translation)),
            float(np.linalg.norm(placement.act(model.inertias[j].lever))),
        )
    floor = 1e-3 * robot.total_mass()
    scales = []
    for j in range(1, model.njoints):
        m = max(float(model.inertias[j].mass), floor)
        scales.append([m] + [m * reach] * 3 + [m * reach**2] * 6)
    return reach, np.asarray(scales, dtype=float).ravel()
