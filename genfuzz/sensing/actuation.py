"""What the arm does with a torque command: command delay, rate limit, drive lag."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _checks, limits
from . import _kernels
from .sensing import _fmt, _integer, _samples, per_joint_value


@dataclass(frozen=True)
class Actuation:
    r"""Configuration of the joint drives (TOML-able; the default is ideal).

    The command, already saturated at the effort limits by the loop, reaches
    the drive ``delay`` samples late; its change per sample is limited to
    ``rate_limit`` · dt; the drive's torque follows it through a first-order
    lag, :math:`T\dot\tau + \tau = u` (exact over a sample,
    β = 1 − e^{−dt/T}). The output stays inside the effort limits.

    Attributes:
        delay: Command delay [samples], >= 0.
        time_constant: T [s], >= 0 (0: no lag).
        rate_limit: Largest |τ̇| [N·m/s], scalar or (n,), or None.

    """

    delay: int = 0
    time_constant: float = 0.0
    rate_limit: Any = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "delay", _integer("delay", self.delay, 0))
        object.__setattr__(
            self, "time_constant", _checks.nonnegative("time_constant", self.time_constant)
        )
        if self.rate_limit is not None:
            object.__setattr__(
                self, "rate_limit", per_joint_value("rate_limit", self.rate_limit, "> 0")
            )

    @property
    def ideal(self) -> bool:
        """Whether the torque commanded is the torque applied (the loop skips the actuator)."""
        return self.delay == 0 and self.time_constant == 0.0 and self.rate_limit is None

    def actuator(self, n: int, dt: float) -> Actuator:
        """A fresh :class:`Actuator` for ``n`` joints sampled every ``dt`` [s].

        Args:
            n: Number of joints.
            dt: Controller period [s].

        """
        return Actuator(self, n, dt)

    def describe(self) -> str:
        """One line: what happens to a command."""
        if self.ideal:
            return "ideal (torque applied as commanded)"
        parts = [f"command delay {_samples(self.delay)}"]
        if self.time_constant:
            parts.append(f"drive lag {1e3 * self.time_constant:g} ms")
        if self.rate_limit is not None:
            parts.append(f"rate limit {_fmt(self.rate_limit)} N·m/s")
        return ", ".join(parts)


class Actuator:
    """The stateful drives of one run (built by :meth:`Actuation.actuator`).

    The delay line and the lag start at the first command (the arm's brakes
    hand over to the drives holding that torque).

    Args:
        actuation: The configuration.
        n: Number of joints.
        dt: Sample period [s].

    """

    def __init__(self, actuation: Actuation, n: int, dt: float) -> None:
        self.actuation = actuation
        self.n = n
        dt = _checks.positive("dt", dt)
        tc = actuation.time_constant
        self._beta = 1.0 if tc == 0.0 else 1.0 - float(np.exp(-dt / tc))
        self._limited = actuation.rate_limit is not None
        limits.check_memory(
            f"a delay line of {actuation.delay + 1} samples × {n} joints",
            8.0 * (actuation.delay + 1) * n,
            "actuation.delay",
            "take",
        )
        self._A = np.zeros((_kernels.A_RING + actuation.delay + 1, n))
        if self._limited:
            self._A[_kernels.MAX_CHANGE] = np.broadcast_to(actuation.rate_limit, (n,)) * dt
        self._out = self._A[_kernels.OUT]
        self._head = 0
        self._started = False

    def reset(self) -> None:
        """Forget every command."""
        self._started = False
        self._head = 0

    def apply(self, u: np.ndarray) -> np.ndarray:
        """The torque applied over this sample [N·m], (n,), for the command ``u`` [N·m].

        The returned array is the actuator's own, overwritten at the next call.
        """
        if not self._started:
            self._A[_kernels.A_RING :] = u
            self._A[_kernels.Y] = u
            self._started = True
        self._head = _kernels.actuate(self._A, u, self._beta, self._head, self._limited)
        return self._out
