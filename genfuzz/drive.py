r"""The drive of each joint: reflected rotor inertia and gearbox friction.

.. math::

    (M(q) + \operatorname{diag}(I_a))\,\ddot q + C(q, \dot q)\dot q + G(q)
        + B \dot q + F_c \operatorname{sgn}(\dot q) = \tau

A geared joint carries its rotor's inertia reflected through the gear
(I_a = N² I_rotor, the *armature*), which the URDF's links do not state and
which can be tens of times a light wrist's link inertia, and the viscous (B)
and Coulomb (F_c) friction of its gearbox. A :class:`Drive` holds the three
per joint.

Where it lives says who knows it:

- a drive the user states is the robot's (:meth:`genfuzz.robot.Robot.with_drive`,
  ``[robot.drive]`` in a study file): the Pinocchio model's ``armature``
  then enters CRBA, RNEA and ABA, so the plant *and* the controllers'
  nominal model have it;
- a drive nobody states is the plant's alone
  (:attr:`genfuzz.uncertainty.Uncertainty.drive`, as the ``realistic``
  scenario sets it): no controller is told.

Both plants apply the sum of the two the same way: Pinocchio's
``model.armature`` and the friction at every integration stage; MuJoCo's
``armature``, ``damping`` and ``frictionloss``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _checks
from .exceptions import ConfigError, DimensionError

if TYPE_CHECKING:
    from .robot import Robot

#: The fields of a drive, in the order of the TOML table ``[robot.drive]``.
DRIVE_FIELDS = ("armature", "damping", "coulomb")


@dataclass(frozen=True)
class Drive:
    """Reflected rotor inertia and joint friction, per joint (all zero by default).

    Each field is a scalar (every joint) or one value per joint, >= 0. Units
    follow the joint: rotary joints in kg·m², N·m·s/rad and N·m; prismatic
    joints in kg, N·s/m and N.

    Attributes:
        armature: Reflected rotor inertia I_a [kg·m² or kg], scalar or (n,).
        damping: Viscous friction B [N·m·s/rad or N·s/m], scalar or (n,).
        coulomb: Coulomb friction F_c [N·m or N], scalar or (n,).

    """

    armature: Any = 0.0
    damping: Any = 0.0
    coulomb: Any = 0.0

    def __post_init__(self) -> None:
        for f in DRIVE_FIELDS:
            value = getattr(self, f)
            if isinstance(value, bool):
                raise ConfigError(f"drive {f}", value, "must be a number >= 0 or a list of them")
            arr = _checks.vector(f"drive {f}", np.atleast_1d(value))
            if not np.all(arr >= 0.0):
                raise ConfigError(f"drive {f}", value, "must be >= 0")
            object.__setattr__(self, f, float(arr[0]) if np.ndim(value) == 0 else arr)

    @property
    def zero(self) -> bool:
        """Whether every field is zero (no drive to model)."""
        return not any(np.any(getattr(self, f)) for f in DRIVE_FIELDS)

    def per_joint(self, n: int) -> Drive:
        """The same drive with every field an (n,) array.

        Args:
            n: Number of joints.

        Raises:
            DimensionError: A field gives a number of values other than 1 or n.

        """
        values = {}
        for f in DRIVE_FIELDS:
            arr = np.atleast_1d(np.asarray(getattr(self, f), dtype=float))
            if arr.shape[0] not in (1, n):
                raise DimensionError(f"drive {f}", (n,), arr.shape)
            values[f] = np.broadcast_to(arr, (n,)).copy()
        return Drive(**values)

    def torque(self, dq: np.ndarray) -> np.ndarray:
        """Friction torque B q̇ + F_c sgn(q̇) [N·m or N], shape of ``dq``.

        Args:
            dq: Joint velocities [rad/s or m/s], shape (n,).

        """
        return self.damping * dq + self.coulomb * np.sign(dq)

    def __add__(self, other: Drive) -> Drive:
        """Fieldwise sum (a stated drive plus what the plant has beyond it)."""
        if not isinstance(other, Drive):
            return NotImplemented
        return Drive(**{f: np.add(getattr(self, f), getattr(other, f)) for f in DRIVE_FIELDS})

    def describe(self) -> str:
        """One line: the drive's values (``none`` when zero)."""
        if self.zero:
            return "none"
        return ", ".join(f"{f} {_fmt(getattr(self, f))}" for f in DRIVE_FIELDS)



def _fmt(value: Any) -> str:
    arr = np.atleast_1d(value)
    if arr.size == 1 or np.all(arr == arr[0]):
        return f"{float(arr[0]):.4g}"
    return "[" + ", ".join(f"{v:.4g}" for v in arr) + "]"


def parse_drive(table: Any, source: str = "robot.drive") -> Drive:
    """A :class:`Drive` from a TOML table or a mapping (``armature``, ``damping``, ``coulomb``).

    Raises:
        ConfigError: Not a table, an unknown key, or a bad value; the message
            starts with ``source``.

    """
    if isinstance(table, Drive):
        return table
    if not isinstance(table, dict):
        raise ConfigError(source, table, "must be a table of armature, damping and coulomb")
    unknown = sorted(set(table) - set(DRIVE_FIELDS))
    if unknown:
        raise ConfigError(
            f"{source}.{unknown[0]}",
            table[unknown[0]],
            "",
            message=f"{source}: unknown key {unknown[0]!r}; keys: {', '.join(DRIVE_FIELDS)}",
        )
    for key, value in table.items():
        if isinstance(value, bool) or not (
            isinstance(value, (int, float))
            or (
                isinstance(value, (list, tuple))
                and value
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
            )
        ):
            raise ConfigError(f"{source}.{key}", value, "must be a number >= 0 or a list of them")
    return Drive(**table)


#: The typical drive per √(effort limit [N·m or N]) (:func:`typical_drive`): armature
#: [kg·m²], viscous [N·m·s/rad] and Coulomb [N·m] friction. Fitted to the Franka FR3
#: (MuJoCo Menagerie's ``franka_fr3/fr3.xml``: armature 0.195 kg·m², damping 0.21,
#: frictionloss 1.137 on joints 1–4, effort limit 87 N·m; armature 0.074 and
#: frictionloss 0.763, 0.44, 0.248 on joints 5–7, limit 12 N·m).
TYPICAL_ARMATURE, TYPICAL_DAMPING, TYPICAL_COULOMB = 0.021, 0.0225, 0.12


def typical_drive(robot: Robot) -> Drive:
    """The drive a geared arm of this size typically has, per joint, from its effort limits.

    A joint's drive is sized for its torque: a motor of torque τ_m through a
    gear of ratio N gives τ_max = N τ_m and reflects N² I_rotor. Over the
    Franka FR3's two drive sizes (87 and 12 N·m) the armature goes as
    √τ_max (0.195 and 0.074 kg·m²: 0.0209 and 0.0214 √τ_max), and so does
    its Coulomb friction (1.137 N·m on the large drives, 0.25–0.76 on the
    small: 0.12 √τ_max at their median); the viscous term is the large
    drives' 0.21 N·m·s/rad at the same scaling (``TYPICAL_ARMATURE``,
    ``TYPICAL_DAMPING``, ``TYPICAL_COULOMB``, docs/design.md). A
    joint whose effort limit is unspecified (inf or 0) gets none.

    Args:
        robot: The arm (its URDF effort limits).

    Returns:
        A :class:`Drive` with every field of shape (n,).

    """
    limit = np.asarray(robot.effort_limit, dtype=float)
    root = np.where(np.isfinite(limit) & (limit > 0.0), np.sqrt(np.abs(limit)), 0.0)
    return Drive(
        armature=TYPICAL_ARMATURE * root,
        damping=TYPICAL_DAMPING * root,
        coulomb=TYPICAL_COULOMB * root,
    )


__all__ = ["DRIVE_FIELDS", "Drive", "parse_drive", "typical_drive"]
