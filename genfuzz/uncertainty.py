r"""What the plant has and no controller is told: payload, friction, disturbance.

.. math::

    M(q)\ddot q + C(q, \dot q)\dot q + G(q) + D = \tau, \qquad
    D = F_v \dot q + F_c \operatorname{sgn}(\dot q) + \tau_d(t) \qquad (8)–(9)

The payload changes the plant's inertial parameters over time (the paper's
"pick and place", Figs. 4–5); friction and the disturbance torque enter D.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _checks
from .drive import Drive
from .exceptions import ConfigError


@dataclass(frozen=True)
class Payload:
    """A point mass on the body of one joint, piecewise linear in time.

    Between the knots the added mass is interpolated linearly; before the
    first and after the last it is held.

    Attributes:
        joint: Joint whose body carries it: velocity index (0-based) or name.
        times: Knot times [s], increasing, shape (k,).
        masses: Mass added at each knot [kg], shape (k,); negative values take
            mass off the body (the body must keep a positive total).
        point: Where the mass sits, in the joint's frame [m], shape (3,).

    """

    joint: int | str
    times: Any
    masses: Any
    point: Any = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        times = _checks.vector("payload times", np.atleast_1d(self.times))
        masses = _checks.vector("payload masses", np.atleast_1d(self.masses), times.shape[0])
        if times.shape[0] > 1 and not np.all(np.diff(times) > 0):
            raise ConfigError("payload times", self.times, "must be strictly increasing")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "masses", masses)
        object.__setattr__(self, "point", _checks.vector("payload point", self.point, 3))

    def mass(self, t: float) -> float:
        """Added mass at time ``t`` [kg].

        Args:
            t: Time [s].

        """
        return float(np.interp(t, self.times, self.masses))


@dataclass(frozen=True)
class Friction:
    """Viscous plus Coulomb joint friction, F_v q̇ + F_c sgn(q̇) (9).

    Attributes:
        viscous: F_v >= 0 [N·m·s/rad], scalar or shape (n,).
        coulomb: F_c >= 0 [N·m], scalar or shape (n,).

    """

    viscous: Any = 0.0
    coulomb: Any = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "viscous", _checks.nonnegative_vector("viscous", np.atleast_1d(self.viscous))
        )
        object.__setattr__(
            self, "coulomb", _checks.nonnegative_vector("coulomb", np.atleast_1d(self.coulomb))
        )

    def torque(self, dq: np.ndarray) -> np.ndarray:
        """Friction torque [N·m], shape (n,).

        Args:
            dq: Joint velocities [rad/s or m/s], shape (n,).

        """
        return self.viscous * dq + self.coulomb * np.sign(dq)


@dataclass(frozen=True)
class Disturbance:
    """A bounded disturbance torque τ_d,i(t) = a_i sin(ω_i t + φ_i), ‖τ_d‖ ≤ ‖a‖.

    Attributes:
        amplitude: a_i >= 0 [N·m], scalar or shape (n,).
        omega: ω_i [rad/s], scalar or shape (n,).
        phase: φ_i [rad], scalar or shape (n,).

    """

    amplitude: Any = 0.0
    omega: Any = 2.0
    phase: Any = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "amplitude",
            _checks.nonnegative_vector("disturbance amplitude", np.atleast_1d(self.amplitude)),
        )
        object.__setattr__(self, "omega", _checks.vector("omega", np.atleast_1d(self.omega)))
        object.__setattr__(self, "phase", _checks.vector("phase", np.atleast_1d(self.phase)))

    def torque(self, t: float) -> np.ndarray:
        """τ_d(t) [N·m], shape (n,) (or broadcastable).

        Args:
            t: Time [s].

        """
        return self.amplitude * np.sin(self.omega * t + self.phase)


@dataclass(frozen=True)
class Uncertainty:
    """Everything the plant has beyond the nominal model (all off by default).

    Attributes:
        payloads: Time-varying point masses.
        friction: Joint friction, or None.
        disturbance: Disturbance torque, or None.
        drive: Rotor inertia and gearbox friction the plant's drives have
            beyond any the robot states (:mod:`genfuzz.drive`), or None.

    """

    payloads: tuple[Payload, ...] = field(default_factory=tuple)
    friction: Friction | None = None
    disturbance: Disturbance | None = None
    drive: Drive | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "payloads", tuple(self.payloads))
        if self.drive is not None and not isinstance(self.drive, Drive):
            raise ConfigError("uncertainty drive", self.drive, "must be a genfuzz.Drive")

    def joint_torque(self, t: float, dq: np.ndarray) -> np.ndarray | None:
        """D(t, q̇) = friction + disturbance [N·m], shape (n,), or None if zero.

        Args:
            t: Time [s].
            dq: Joint velocities [rad/s or m/s], shape (n,).

        """
        d: np.ndarray | None = None
        if self.friction is not None:
            d = self.friction.torque(dq)
        if self.disturbance is not None:
            td = np.broadcast_to(self.disturbance.torque(t), dq.shape)
            d = td.copy() if d is None else d + td
        return d


def pick_and_place(
    joint1: int | str = 0,
    joint2: int | str = 1,
    point1: Any = (1.0, 0, 0),
    point2: Any = (0.8, 0, 0),
) -> tuple[Payload, Payload]:
    """The default payload profile of the paper's scenario (Figs. 4–5).

    The paper shows the masses only as plots; genfuzz's profile, read off
    them: joint 1's tip mass goes 1 → 2.2 kg between t = 10 s and 12 s and
    stays; joint 2's goes 1 → 0.6 kg between 20 s and 22 s and stays (so both
    changes are in force over the tail 40–60 s). Masses are added at the
    twolink tips: (1, 0, 0) in joint 1's frame, (0.8, 0, 0) in joint 2's.

    Args:
        joint1: Joint (velocity index or name) of the first payload.
        joint2: Joint of the second payload.
        point1: Where the first rides, in joint1's frame [m], shape (3,).
        point2: Where the second rides, in joint2's frame [m], shape (3,).

    """
    return (
        Payload(joint1, times=(0.0, 10.0, 12.0), masses=(0.0, 0.0, 1.2), point=point1),
        Payload(joint2, times=(0.0, 20.0, 22.0), masses=(0.0, 0.0, -0.4), point=point2),
    )
