"""What the controller sees of the arm: encoders, velocity estimate, noise, delay."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _checks, limits
from ..exceptions import ConfigError, DimensionError
from ..robot import Robot
from . import _kernels

#: How q̇ reaches the controller (:attr:`Sensing.velocity`).
VELOCITY = ("measured", "difference", "tracker")

#: Normal draws made at a time (a block of the seeded stream).
_CHUNK = 4096


@dataclass(frozen=True)
class Sensing:
    r"""Configuration of the joint sensors (TOML-able; the default is ideal).

    Position, per joint: :math:`q_m = \delta\,\mathrm{round}((q + b + \sigma_q\nu)/\delta)`
    with δ = 2π / ``counts_per_rev`` on rotary joints (``linear_resolution``
    on prismatic ones), b the bias and ν ~ N(0, 1) white.

    Velocity, per ``velocity``:

    - ``"measured"``: :math:`\dot q_m = \dot q + \sigma_{\dot q}\nu'` (a
      tachometer or the drive's own estimate);
    - ``"difference"``: :math:`(q_{m,k} - q_{m,k-1})/dt` through a
      first-order low-pass at ``cutoff_hz``;
    - ``"tracker"``: an α-β tracker on q_m (a steady-state Kalman filter of
      a constant-velocity model), critically damped with both poles at
      :math:`e^{-\omega_n dt}`, ω_n = 2 · 2π f_c: its q̇ is q̇ through
      ω_n² / (s + ω_n)², the same low-frequency lag 1 / (2π f_c) as the
      low-pass, with a second-order roll-off of the encoder noise.

    Both reach the controller ``delay`` samples late.

    Attributes:
        counts_per_rev: Encoder counts per revolution (e.g. 2**19), or None
            for no quantisation on rotary joints.
        linear_resolution: Quantisation step on prismatic joints [m], or None.
        q_noise_std: σ_q [rad], scalar or (n,).
        q_bias: b [rad], scalar or (n,).
        velocity: One of :data:`VELOCITY`.
        dq_noise_std: σ_q̇ of ``"measured"`` [rad/s], scalar or (n,).
        cutoff_hz: f_c of ``"difference"`` and ``"tracker"`` [Hz], > 0.
        delay: Measurement delay [samples], >= 0.
        seed: Seed of the noise (``np.random.default_rng(seed)``), per run.

    """

    counts_per_rev: int | None = None
    linear_resolution: float | None = None
    q_noise_std: Any = 0.0
    q_bias: Any = 0.0
    velocity: str = "measured"
    dq_noise_std: Any = 0.0
    cutoff_hz: float = 100.0
    delay: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.counts_per_rev is not None:
            object.__setattr__(
                self, "counts_per_rev", _integer("counts_per_rev", self.counts_per_rev, 1)
            )
        if self.linear_resolution is not None:
            object.__setattr__(
                self,
                "linear_resolution",
                _checks.positive("linear_resolution", self.linear_resolution),
            )
        for key in ("q_noise_std", "q_bias", "dq_noise_std"):
            lowest = None if key == "q_bias" else ">= 0"
            object.__setattr__(self, key, per_joint_value(key, getattr(self, key), lowest))
        _checks.choice("velocity", self.velocity, VELOCITY)
        object.__setattr__(self, "cutoff_hz", _checks.positive("cutoff_hz", self.cutoff_hz))
        object.__setattr__(self, "delay", _integer("delay", self.delay, 0))
        object.__setattr__(self, "seed", _integer("seed", self.seed, 0))

    @property
    def ideal(self) -> bool:
        """Whether the controller sees the exact state (then the loop skips the sensor)."""
        return (
            self.counts_per_rev is None
            and self.linear_resolution is None
            and not np.any(self.q_noise_std)
            and not np.any(self.q_bias)
            and self.velocity == "measured"
            and not np.any(self.dq_noise_std)
            and self.delay == 0
        )

    def velocity_bandwidth(self, dt: float) -> float:
        """Bandwidth ω_v [rad/s] of the noise on the q̇ the controller sees.

        ``inf`` when q̇ is exact (``"measured"`` without noise); π/dt (white up
        to Nyquist) when measured with noise; 2π f_c for ``"difference"`` and
        ``"tracker"``, whose low-pass passes the encoder noise up to f_c.

        Args:
            dt: Sample period [s].

        """
        if self.velocity == "measured":
            return np.pi / dt if np.any(self.dq_noise_std) else float("inf")
        return 2.0 * np.pi * self.cutoff_hz

    def quantum(self, robot: Robot) -> np.ndarray:
        """Quantisation step δ per joint [rad or m], shape (n,) (0: none).

        Args:
            robot: The arm whose joint kinds decide rotary or linear resolution.

        """
        rotary = self.counts_per_rev and 2.0 * np.pi / self.counts_per_rev
        linear = self.linear_resolution or 0.0
        return np.array(
            [linear if j.kind == "prismatic" else (rotary or 0.0) for j in robot.joints]
        )

    def sensor(self, robot: Robot, dt: float) -> Sensor:
        """A fresh :class:`Sensor` for ``robot`` sampled every ``dt`` [s], seeded.

        Args:
            robot: The arm measured.
            dt: Controller period [s].

        """
        return Sensor(self, robot, dt)

    def describe(self) -> str:
        """One line: what the controller sees."""
        if self.ideal:
            return "ideal (exact q and q̇)"
        parts = []
        if self.counts_per_rev:
            bits = np.log2(self.counts_per_rev)
            bits_text = f"{bits:.0f}-bit, " if bits == round(bits) else ""
            parts.append(
                f"encoders {bits_text}{self.counts_per_rev} counts/rev "
                f"({2 * np.pi / self.counts_per_rev:.2g} rad)"
            )
        if self.linear_resolution:
            parts.append(f"linear resolution {self.linear_resolution:g} m")
        if np.any(self.q_noise_std):
            parts.append(f"q noise σ {_fmt(self.q_noise_std)} rad")
        if np.any(self.q_bias):
            parts.append(f"q bias {_fmt(self.q_bias)} rad")
        if self.velocity == "measured":
            parts.append(f"q̇ measured (noise σ {_fmt(self.dq_noise_std)} rad/s)")
        elif self.velocity == "difference":
            parts.append(f"q̇ by finite difference, low-pass {self.cutoff_hz:g} Hz")
        else:
            parts.append(f"q̇ by an α-β tracker, {self.cutoff_hz:g} Hz")
        parts.append(f"measurement delay {_samples(self.delay)}")
        return ", ".join(parts)


class Sensor:
    """The stateful sensor of one run (built by :meth:`Sensing.sensor`).

    Args:
        sensing: The configuration.
        robot: The arm (its joint kinds and count).
        dt: Sample period [s].

    """

    def __init__(self, sensing: Sensing, robot: Robot, dt: float) -> None:
        n = robot.n
        self.sensing = sensing
        self.n = n
        self.dt = _checks.positive("dt", dt)
        depth = sensing.delay + 1
        limits.check_memory(
            f"a delay line of {depth} samples × {n} joints",
            8.0 * 2 * depth * n,
            "sensing.delay",
            "take",
        )
        P = np.zeros((_kernels.RING + 2 * depth, n))
        P[_kernels.BIAS] = _per_joint("q_bias", sensing.q_bias, n)
        P[_kernels.Q_STD] = _per_joint("q_noise_std", sensing.q_noise_std, n)
        P[_kernels.DQ_STD] = _per_joint("dq_noise_std", sensing.dq_noise_std, n)
        P[_kernels.QUANTUM] = sensing.quantum(robot)
        self._P = P
        self._depth = depth
        self._mode = VELOCITY.index(sensing.velocity)
        if sensing.velocity == "difference":
            a, b = 1.0 - float(np.exp(-2.0 * np.pi * sensing.cutoff_hz * dt)), 0.0
        else:  # tracker: z² − (2 − α − β) z + (1 − α) = (z − p)², ω_n = 2 · 2π f_c
            p = float(np.exp(-4.0 * np.pi * sensing.cutoff_hz * dt))
            a, b = 1.0 - p * p, (1.0 - p) ** 2
        self._gains = np.array([self.dt, a, b])
        self._noisy = bool(np.any(P[_kernels.Q_STD]) or np.any(P[_kernels.DQ_STD]))
        self._head = 0
        self.reset(np.zeros(n), np.zeros(n))

    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        """Start over at the state ``q0`` [rad], ``dq0`` [rad/s] (the delay line full of it).

        The noise stream restarts from the seed, so a rerun is the same run.
        """
        self._rng = np.random.default_rng(self.sensing.seed)
        self._noise = np.zeros((0, 2 * self.n))
        self._k = 0
        P, depth = self._P, self._depth
        step = P[_kernels.QUANTUM]
        q0 = np.asarray(q0, dtype=float) + P[_kernels.BIAS]
        qm = np.where(step > 0, step * np.round(q0 / np.where(step > 0, step, 1.0)), q0)
        ring = _kernels.RING
        P[ring : ring + depth] = qm
        P[ring + depth : ring + 2 * depth] = dq0
        P[_kernels.X] = qm
        P[_kernels.V] = dq0
        self._head = 0

    def measure(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the controller gets now for the true ``q`` [rad], ``dq`` [rad/s], (n,) each.

        Returns:
            (q_m, q̇_m), new arrays of shape (n,): ``delay`` samples old.

        """
        k = self._k
        if self._noisy:
            if k == self._noise.shape[0]:
                self._noise = self._rng.standard_normal((_CHUNK, 2 * self.n))
                k = 0
            self._k = k + 1
        out = np.empty((2, self.n))
        self._head = _kernels.measure(
            self._P, self._gains, q, dq, self._noise, k, self._mode, self._head, out
        )
        return out[0], out[1]


def per_joint_value(name: str, value: Any, bound: str | None) -> float | np.ndarray:
    """A finite scalar or (n,) vector as a float or a read-only array, ``bound`` ">= 0" or "> 0".

    Raises:
        ConfigError: Not numeric, not finite, or out of bound (naming the value given).
        DimensionError: Not a scalar or a vector.

    """
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError(name, value, "must be a number or a list of numbers") from None
    if arr.ndim != 1 or arr.size == 0:
        raise DimensionError(name, (-1,), arr.shape)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, value, "must be finite")
    if bound == ">= 0" and not np.all(arr >= 0):
        raise ConfigError(name, value, "must be >= 0")
    if bound == "> 0" and not np.all(arr > 0):
        raise ConfigError(name, value, "must be > 0")
    if arr.size == 1:
        return float(arr[0])
    arr.setflags(write=False)
    return arr


def _per_joint(name: str, value: Any, n: int) -> np.ndarray:
    return np.ascontiguousarray(_checks.vector(name, value, n), dtype=float)


def _integer(name: str, value: Any, lowest: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lowest:
        raise ConfigError(name, value, f"must be an integer >= {lowest}")
    return int(value)


def _samples(k: int) -> str:
    return f"{k} sample" if k == 1 else f"{k} samples"


def _fmt(value: Any) -> str:
    arr = np.atleast_1d(value)
    return f"{float(arr[0]):g}" if arr.size == 1 else "[" + ", ".join(f"{x:g}" for x in arr) + "]"
