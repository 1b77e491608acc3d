"""The time series of one closed-loop simulation."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class SimResult:
    """Samples of a closed-loop run at the controller rate.

    Sample k is the state at t_k and the torque held over [t_k, t_k + dt).
    A run that stopped early (divergence, interruption) holds the samples up
    to that point, with ``diverged``/``stopped_at`` saying so.

    Attributes:
        controller: Controller name.
        joint_names: Names of the joints, length n.
        dt: Sample period [s]: the controller period, times ``record_every``.
        t: Sample times [s], shape (T,).
        q: Joint positions [rad], shape (T, n).
        dq: Joint velocities [rad/s], shape (T, n).
        q_des: Desired positions [rad], shape (T, n).
        dq_des: Desired velocities [rad/s], shape (T, n).
        tau: Torques applied (after saturation) [N·m], shape (T, n).
        tau_cmd: Torques the controller asked for [N·m], shape (T, n).
        telemetry: Controller signals by name, each shape (T, ·): for the
            fuzzy controller ``s`` (T, n), ``rho`` (T, n), ``theta_f_norm``
            (T, n) and ``theta_m_norm`` (T, n·n).
        duration: Duration asked for [s].
        diverged: Whether the run stopped on divergence.
        stopped_at: Time the run stopped early [s], or None.
        message: Why it stopped early, or "".
        wall_s: Wall-clock time of the run [s].
        saturated_steps: Steps where some torque hit its limit.
        q_meas: Positions the controller was given [rad], shape (T, n), when
            sensing is not ideal (else None: it got ``q``).
        dq_meas: Velocities the controller was given [rad/s], shape (T, n),
            when sensing is not ideal (else None: it got ``dq``).
        step_latency: Wall time of each ``controller.step`` inside the loop
            [s], shape (steps,), float32 (every step, whatever
            ``record_every``); see :func:`genfuzz.metrics.step_latency`.
        plant_report: What the plant measured (:meth:`Plant.report
            <genfuzz.plants.Plant.report>`: cycle times, missed ticks),
            JSON-able; empty for the simulated plants.

    """

    controller: str
    joint_names: list[str]
    dt: float
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_des: np.ndarray
    dq_des: np.ndarray
    tau: np.ndarray
    tau_cmd: np.ndarray
    telemetry: dict[str, np.ndarray] = field(default_factory=dict)
    duration: float = 0.0
    diverged: bool = False
    stopped_at: float | None = None
    message: str = ""
    wall_s: float = 0.0
    saturated_steps: int = 0
    q_meas: np.ndarray | None = None
    dq_meas: np.ndarray | None = None
    step_latency: np.ndarray | None = None
    plant_report: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @property
    def e(self) -> np.ndarray:
        """Tracking error q − q_d [rad], shape (T, n)."""
        return self.q - self.q_des

    @property
    def de(self) -> np.ndarray:
        """Velocity error q̇ − q̇_d [rad/s], shape (T, n)."""
        return self.dq - self.dq_des

    @property
    def complete(self) -> bool:
        """Whether the run reached its duration."""
        return self.stopped_at is None

    def columns(self) -> dict[str, np.ndarray]:
        """Every series as a named 1-D column (for CSV), in a fixed order."""
        cols: dict[str, np.ndarray] = {"t": self.t}
        series = [
            ("q", self.q),
            ("q_des", self.q_des),
            ("dq", self.dq),
            ("dq_des", self.dq_des),
            ("e", self.e),
            ("tau", self.tau),
            ("tau_cmd", self.tau_cmd),
        ]
        if self.q_meas is not None and self.dq_meas is not None:
            series += [("q_meas", self.q_meas), ("dq_meas", self.dq_meas)]
        for prefix, arr in series:
            for j, name in enumerate(self.joint_names):
                cols[f"{prefix}[{name}]"] = arr[:, j]
        for key, arr in self.telemetry.items():
            width = arr.shape[1] if arr.ndim == 2 else 1
            labels = self._labels(width)
            for j in range(width):
                cols[f"{key}[{labels[j]}]"] = arr[:, j] if arr.ndim == 2 else arr
        return cols

    def _labels(self, width: int) -> list[str]:
        names = self.joint_names
        if width == len(names):
            return list(names)
        if width == len(names) ** 2:
            return [f"{a},{b}" for a in names for b in names]
        return [str(j) for j in range(width)]
