r"""The one wrapper of Pinocchio: a fixed-base arm and its rigid-body dynamics.

.. math::

    M(q)\,\ddot q + C(q, \dot q)\,\dot q + G(q) = \tau \qquad (8)

The arm is described by a URDF. genfuzz works with one coordinate per velocity
degree of freedom: a continuous joint, which Pinocchio represents as
(cos θ, sin θ), is seen as its angle θ.

One arm out of a bigger robot: ``joints=`` keeps the joints matching
shell-style patterns and locks every other one (Pinocchio
``buildReducedModel``) at its home or neutral value; a ``<mimic>`` joint
follows its leader (Pinocchio's ``JointModelMimic``) and is no coordinate of
its own (docs/design.md, "One arm out of a bigger robot").

The package, by concern: :mod:`.robot` (:class:`Robot`, the Pinocchio
wrapper), ``joints`` (joint kinds, units, :class:`JointInfo`),
``selection`` (globs, locks, :func:`select_joints`) and ``mimic``
(``<mimic>`` relations and the RNEA-based mass matrix).
"""

from __future__ import annotations

from .joints import JOINT_KINDS, JointInfo, effort_unit, neutral_position, position_unit, unit_label
from .mimic import Mimic, mass_matrix_by_rnea, mimic_relations, solve_dynamics_pin
from .robot import Robot
from .selection import Selection, select_joints

__all__ = [
    "JOINT_KINDS",
    "JointInfo",
    "Mimic",
    "Robot",
    "Selection",
    "effort_unit",
    "mass_matrix_by_rnea",
    "mimic_relations",
    "neutral_position",
    "position_unit",
    "select_joints",
    "solve_dynamics_pin",
    "unit_label",
]
