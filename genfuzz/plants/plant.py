"""The protocol of the true arm the closed loop drives: a plant."""

from __future__ import annotations

import abc
from typing import Any

import numpy as np


class Plant(abc.ABC):
    """The true arm: an engine that integrates its dynamics under a held torque.

    The closed loop (:func:`genfuzz.simulate`) knows a plant only by this
    protocol: it resets it to the initial state, reads its true state, and
    advances it by one controller period with the torque held (zero-order
    hold). A hardware driver or another simulator plugs in by subclassing it
    (``examples/custom_plant.py``).

    A plant that keeps its own time (a real robot's clock) sets ``clocked``:
    the loop then evaluates the reference at :attr:`t` and ends when
    ``t >= duration``, instead of at t_k = k·dt, and records the plant's
    times. The loop calls :meth:`close` on every exit (the end, a divergence,
    a controller's error, an interruption, any exception), then
    :meth:`report`. ``advance`` may raise
    :class:`~genfuzz.exceptions.PlantStop` (a guard tripped, the link was
    lost): the loop keeps every sample before it.

    Attributes:
        n: Velocity degrees of freedom, the controlled joints.
        joint_names: Names of the joints, in the order of ``q``, length n.
        clocked: Whether :attr:`t` is the plant's own clock (False: the loop's
            k·dt is the time, and ``t`` is only read back).

    """

    n: int
    joint_names: list[str]
    clocked: bool = False

    def close(self) -> None:
        """The run ended, whatever ended it: a robot plant stops the motion (default: nothing)."""

    def report(self) -> dict[str, Any]:
        """Figures the plant measured over the run (cycle times, missed ticks), JSON-able.

        ``{}`` by default. Called after :meth:`close`; the loop puts them in
        :attr:`SimResult.plant_report <genfuzz.result.SimResult.plant_report>`.
        """
        return {}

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
