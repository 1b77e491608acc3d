"""The protocol of the true arm the closed loop drives: a plant."""

from __future__ import annotations

import abc

import numpy as np


class Plant(abc.ABC):
    """The true arm: an engine that integrates its dynamics under a held torque.

    The closed loop (:func:`genfuzz.simulate`) knows a plant only by this
    protocol: it resets it to the initial state, reads its true state, and
    advances it by one controller period with the torque held (zero-order
    hold). A hardware driver or another simulator plugs in by subclassing it
    (``examples/custom_plant.py``).

    Attributes:
        n: Velocity degrees of freedom, the controlled joints.
        joint_names: Names of the joints, in the order of ``q``, length n.

    """

    n: int
    joint_names: list[str]

    @abc.abstractmethod
    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        """Back to t = 0 at positions ``q0`` [rad or m] and velocities ``dq0``, shapes (n,).

        Args:
            q0: Initial positions [rad or m], shape (n,).
            dq0: Initial velocities [rad/s or m/s], shape (n,).

        """

    @abc.abstractmethod
    def advance(self, tau: np.ndarray, dt: float) -> None:
        """Integrate over ``dt`` [s] with the joint torques ``tau`` [N·m], shape (n,), held.

        Args:
            tau: Joint torques [N·m or N], shape (n,).
            dt: Time step [s], > 0.

        """

    @property
    @abc.abstractmethod
    def q(self) -> np.ndarray:
        """True joint positions [rad or m], shape (n,); not modified by later calls."""

    @property
    @abc.abstractmethod
    def dq(self) -> np.ndarray:
        """True joint velocities [rad/s or m/s], shape (n,); not modified by later calls."""

    @property
    @abc.abstractmethod
    def t(self) -> float:
        """Time since :meth:`reset` [s]."""
