r"""What a controller's design knows of the loop it will run in.

A controller sees only its measurements; the design of its defaults reads
this small description of the loop instead of the sensing and actuation
that make it (:func:`genfuzz.sensing.loop_model` builds one from them; a
plant that brings its own loop, a real robot, declares one).

- ``dt``: the controller's period [s];
- ``lag`` T [s]: how late the torque answers the arm's state: the sample
  itself, the measurement and command delays, the drive's time constant and
  1/ω_v of an estimated q̇;
- ``velocity_bandwidth`` ω_v [rad/s]: the bandwidth of the noise on the q̇
  the controller sees (∞: q̇ is exact).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _checks
from .exceptions import ConfigError


@dataclass(frozen=True)
class LoopModel:
    """The loop a controller is designed for (the exact sampled loop by default).

    Attributes:
        dt: Controller period [s], > 0.
        lag: T [s], >= dt: how late τ answers the state; ``dt`` if None.
        velocity_bandwidth: ω_v [rad/s] of the noise on the measured q̇, > 0;
            ``inf`` when q̇ is exact.

    """

    dt: float = 1e-3
    lag: float | None = None
    velocity_bandwidth: float = float("inf")

    def __post_init__(self) -> None:
        dt = _checks.positive("dt", self.dt)
        object.__setattr__(self, "dt", dt)
        lag = dt if self.lag is None else _checks.positive("lag", self.lag)
        if lag < dt:
            raise ConfigError("lag", lag, f"must be at least the period dt = {dt:g} s")
        object.__setattr__(self, "lag", lag)
        bandwidth = self.velocity_bandwidth
        if isinstance(bandwidth, bool) or not isinstance(bandwidth, (int, float, np.floating)):
            raise ConfigError("velocity_bandwidth", bandwidth, "must be a number > 0 or inf")
        if np.isnan(bandwidth) or bandwidth <= 0:
            raise ConfigError("velocity_bandwidth", bandwidth, "must be > 0 (inf: exact)")
        object.__setattr__(self, "velocity_bandwidth", float(bandwidth))

    @classmethod
    def ideal(cls, dt: float = 1e-3) -> LoopModel:
        """The exact sampled loop: q and q̇ exact, τ applied over the next period.

        Args:
            dt: Controller period [s].

        """
        return cls(dt=dt)

    @property
    def exact_velocity(self) -> bool:
        """Whether the controller sees the exact q̇."""
        return not np.isfinite(self.velocity_bandwidth)

    @property
    def exact(self) -> bool:
        """Whether this is the exact sampled loop (no lag but the sample's, exact q̇)."""
        assert self.lag is not None
        return self.exact_velocity and self.lag <= self.dt

    def describe(self) -> str:
        """One line: the period, the lag and the velocity's bandwidth."""
        assert self.lag is not None
        v = "exact q̇" if self.exact_velocity else f"q̇ bandwidth {self.velocity_bandwidth:.4g} rad/s"
        return f"dt {1e3 * self.dt:g} ms, lag {1e3 * self.lag:.3g} ms, {v}"


__all__ = ["LoopModel"]
