"""Desired joint trajectories q_d(t), q̇_d(t), q̈_d(t)."""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from . import _checks


class ReferenceSample(NamedTuple):
    """The desired motion at one instant."""

    q: np.ndarray
    """Desired joint positions q_d [rad or m], shape (n,)."""

    dq: np.ndarray
    """Desired joint velocities q̇_d [rad/s or m/s], shape (n,)."""

    ddq: np.ndarray
    """Desired joint accelerations q̈_d [rad/s² or m/s²], shape (n,)."""


class Reference(abc.ABC):
    """A desired joint trajectory, smooth to the second derivative."""

    @property
    @abc.abstractmethod
    def n(self) -> int:
        """Number of joints."""

    @abc.abstractmethod
    def __call__(self, t: float) -> ReferenceSample:
        """Desired position, velocity and acceleration at time ``t`` [s]."""

    def bounds(self, duration: float, samples: int = 2001) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper q_d over [0, duration], each of shape (n,), by sampling."""
        ts = np.linspace(0.0, duration, samples)
        qs = np.array([self(float(t)).q for t in ts])
        return qs.min(axis=0), qs.max(axis=0)

    def velocity_bounds(
        self, duration: float, samples: int = 2001
    ) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper q̇_d over [0, duration], each of shape (n,), by sampling."""
        ts = np.linspace(0.0, duration, samples)
        dqs = np.array([self(float(t)).dq for t in ts])
        return dqs.min(axis=0), dqs.max(axis=0)


@dataclass(frozen=True)
class Sinusoid(Reference):
    r"""Per-joint sinusoids.

    .. math::

        q_{d,i}(t) = o_i + A_i \sin(\omega_i t + \varphi_i)

    The paper's Section 5 reference, q_d1 = sin t and q_d2 = 0.8 cos t, is
    ``Sinusoid(amplitude=(1.0, 0.8), omega=1.0, phase=(0.0, pi/2))``.

    Attributes:
        amplitude: A_i [rad], shape (n,).
        omega: Angular frequency ω_i [rad/s], scalar or shape (n,).
        phase: Phase φ_i [rad], scalar or shape (n,).
        offset: Centre o_i [rad], scalar or shape (n,).

    """

    amplitude: np.ndarray
    omega: np.ndarray | float = 1.0
    phase: np.ndarray | float = 0.0
    offset: np.ndarray | float = 0.0
    _n: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        amplitude = _checks.vector("amplitude", np.atleast_1d(self.amplitude))
        n = amplitude.shape[0]
        object.__setattr__(self, "amplitude", amplitude)
        object.__setattr__(self, "omega", _checks.vector("omega", self.omega, n))
        object.__setattr__(self, "phase", _checks.vector("phase", self.phase, n))
        object.__setattr__(self, "offset", _checks.vector("offset", self.offset, n))
        object.__setattr__(self, "_n", n)

    @property
    def n(self) -> int:
        return self._n

    def __call__(self, t: float) -> ReferenceSample:
        w = np.asarray(self.omega)
        arg = w * t + self.phase
        sin, cos = np.sin(arg), np.cos(arg)
        a = np.asarray(self.amplitude)
        return ReferenceSample(
            q=self.offset + a * sin,
            dq=a * w * cos,
            ddq=-a * w * w * sin,
        )
