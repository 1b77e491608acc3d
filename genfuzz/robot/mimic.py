"""``<mimic>`` joints: their relations, the model without them, and M(q) by RNEA.

Pinocchio 4.1 models a mimic joint (``JointModelMimic``) but its CRBA, ABA and
torque regressor do not support it (or get it wrong past one): M(q) is built
column by column by RNEA and the regressor on the model with the mimic joints
as joints of their own.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..exceptions import RobotError
from ..urdf import check_urdf_text

if TYPE_CHECKING:
    from .robot import Robot


@dataclass(frozen=True)
class Mimic:
    """A ``<mimic>`` joint: q = multiplier · q_leader + offset.

    Attributes:
        joint: The joint that follows.
        leader: The joint it follows.
        multiplier: Ratio to the leader's position.
        offset: Offset [rad or m].

    """

    joint: str
    leader: str
    multiplier: float = 1.0
    offset: float = 0.0


def mimic_relations(text: str, source: str | Path = "<string>") -> dict[str, Mimic]:
    """The ``<mimic>`` elements of movable joints in URDF ``text``, by follower name.

    Raises:
        RobotError: A ``<mimic>`` names no joint.

    """
    root = check_urdf_text(text, source)  # refuses a nameless <robot> too
    relations: dict[str, Mimic] = {}
    for joint in root.findall("joint"):
        elem = joint.find("mimic")
        if elem is None or joint.get("type") == "fixed":
            continue
        name = str(joint.get("name"))
        leader = elem.get("joint")
        if not leader:
            raise RobotError(source, f"the <mimic> of joint {name!r} names no joint")
        relations[name] = Mimic(
            name,
            leader,
            float(elem.get("multiplier", "1")),
            float(elem.get("offset", "0")),
        )
    return relations


def mass_matrix_by_rnea(model: pin.Model, data: pin.Data, config: np.ndarray) -> np.ndarray:
    """M e_i = RNEA(q, 0, e_i) − G(q), column by column, symmetrised, shape (nv, nv).

    ``config`` is Pinocchio's configuration (nq,). For models with mimic
    joints, whose CRBA Pinocchio 4.1 gets wrong past a mimic joint.
    """
    zero = np.zeros(model.nv)
    g = pin.rnea(model, data, config, zero, zero).copy()
    m = np.column_stack([pin.rnea(model, data, config, zero, e) - g for e in np.eye(model.nv)])
    return 0.5 * (m + m.T)


def solve_dynamics_pin(
    model: pin.Model, data: pin.Data, config: np.ndarray, v: np.ndarray, tau: np.ndarray
) -> np.ndarray:
    """``pin.aba``'s q̈ = M⁻¹(τ − C q̇ − G) by RNEA and Cholesky, shape (nv,).

    The same arguments as ``pin.aba`` (``config`` (nq,), ``v`` and ``tau``
    (nv,)), for models with mimic joints, which ABA does not support.
    """
    m = mass_matrix_by_rnea(model, data, config)
    rhs = np.asarray(tau, dtype=float) - pin.nonLinearEffects(model, data, config, v)
    factor = np.linalg.cholesky(m)
    return np.linalg.solve(factor.T, np.linalg.solve(factor, rhs))


class _Unmimicked:
    """The model with mimic joints as joints of their own, and the map to it.

    q_u = J q + c (J: (nv_u, n), 1 at each joint, the multiplier at a mimic
    joint's leader; c: the offsets), so q̇_u = J q̇ and q̈_u = J q̈.
    """

    def __init__(self, model: pin.Model, robot: Robot) -> None:
        self.model = model
        self.data = model.createData()
        names = list(model.names)[1:]
        if names != list(robot.model.names)[1:]:
            raise RobotError(robot.name, "the mimic and unmimicked models differ")
        n_u = model.nv
        self.jac = np.zeros((n_u, robot.n))
        self.offset = np.zeros(n_u)
        self.kinds: list[tuple[int, int]] = []  # (idx_q, nq) per joint
        for i, name in enumerate(names, start=1):
            joint = model.joints[i]
            self.kinds.append((joint.idx_q, joint.nq))
            if name in robot.mimic:
                rel = robot.mimic[name]
                self.jac[joint.idx_v, robot.joint_names.index(rel.leader)] = rel.multiplier
                self.offset[joint.idx_v] = rel.offset
            else:
                self.jac[joint.idx_v, robot.joint_names.index(name)] = 1.0

    def regressor(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Jᵀ Y_u(q_u, J q̇, J q̈), shape (n, 10·n_bodies)."""
        angles = self.jac @ np.asarray(q, dtype=float) + self.offset  # (nv_u,)
        config = np.empty(self.model.nq)
        for v, (iq, nq) in enumerate(self.kinds):
            if nq == 2:
                config[iq : iq + 2] = np.cos(angles[v]), np.sin(angles[v])
            else:
                config[iq] = angles[v]
        y = pin.computeJointTorqueRegressor(
            self.model, self.data, config, self.jac @ dq, self.jac @ ddq
        )
        return self.jac.T @ y
