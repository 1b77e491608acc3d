"""The recorder: preallocated sample storage of one run, trimmed into a SimResult."""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

from ..controllers.controller import Controller, StepController, flatten_telemetry
from ..result import SimResult


def _committed(shape: tuple[int, ...], dtype: Any = np.float64) -> np.ndarray:
    """Zeros of ``shape``, every page written (resident now, not at its first sample)."""
    arr = np.empty(shape, dtype=dtype)
    arr.fill(0)
    return arr


def telemetry_writer(controller: StepController) -> Callable[[np.ndarray], None] | None:
    """What writes the controller's telemetry into one flat row (None: it has none).

    Its own ``telemetry_row``, or ``telemetry()`` flattened for a step
    controller of the protocol without one; None for the base's (always empty).
    """
    telemetry = getattr(controller, "telemetry", None)
    row = getattr(controller, "telemetry_row", None)
    if getattr(type(controller), "telemetry", None) is Controller.telemetry or not callable(
        telemetry
    ):
        return None
    if row is None:
        return partial(_flat_telemetry, telemetry)
    return row  # type: ignore[no-any-return]


def _flat_telemetry(telemetry: Callable[[], dict[str, np.ndarray]], out: np.ndarray) -> None:
    """``telemetry()`` into the row ``out`` (a controller with no ``telemetry_row``)."""
    flatten_telemetry(telemetry(), out)


class Recorder:
    """Preallocated sample storage; :meth:`result` trims to what was stored.

    Room for ``steps`` controller steps (every ``every``-th recorded); a
    clocked plant that ticks more often than ``duration / dt`` makes it
    :meth:`grow`.

    Args:
        steps: Controller steps to make room for.
        joint_names: The joints, length n.
        label: The run's name (the result's ``controller``).
        dt: Controller period [s].
        duration: Duration asked for [s].
        every: Keep every k-th sample only.
        measured: Whether to keep the measured state too (sensing not ideal).
        clocked: Whether the times are the plant's, recorded per sample (else
            t_k = k·dt, made by :meth:`result`).

    """

    def __init__(
        self,
        steps: int,
        joint_names: list[str],
        label: str,
        dt: float,
        duration: float,
        every: int = 1,
        measured: bool = False,
        clocked: bool = False,
    ) -> None:
        self.every = every
        self.clocked = clocked
        self.n = len(joint_names)
        self.joint_names = list(joint_names)
        self.label = label
        self.dt = dt
        self.duration = duration
        self.saturated = 0
        self._telemetry_layout: list[tuple[str, int]] = []
        self.telemetry_block: np.ndarray | None = None
        self._allocate(steps, measured)
        self.start = _time.perf_counter()

    def _allocate(self, steps: int, measured: bool) -> None:
        self.capacity = steps
        rows = -(-steps // self.every)  # samples kept
        shape = (rows, self.n)
        # Buffers are written through at allocation (np.zeros leaves the pages to the first
        # write): the run's memory is committed up front, and resident memory stays flat.
        self.data = _committed((6, *shape))
        self.times = _committed((rows,))  # [s] of each sample (a clocked plant's)
        self.measured = _committed((2, *shape)) if measured else None  # q, q̇ the controller got
        self.latency = _committed((steps,), np.float32)  # [s] per controller step
        self.rows = rows

    def grow(self) -> int:
        """Twice the room, the samples so far kept; the new capacity [steps]."""
        old = (self.data, self.times, self.measured, self.latency, self.telemetry_block)
        rows = self.rows
        self._allocate(2 * self.capacity, self.measured is not None)
        self.data[:, :rows] = old[0]
        self.times[:rows] = old[1]
        if self.measured is not None and old[2] is not None:
            self.measured[:, :rows] = old[2]
        self.latency[: old[3].size] = old[3]
        if old[4] is not None:
            self.telemetry_block = np.full((self.rows, old[4].shape[1]), np.nan)
            self.telemetry_block[:rows] = old[4]
        return self.capacity

    def telemetry_rows(self, first: dict[str, np.ndarray]) -> np.ndarray:
        """The (rows, Σ sizes) block of flat telemetry rows, laid out as ``first``."""
        self._telemetry_layout = [(key, int(np.size(value))) for key, value in first.items()]
        total = sum(size for _, size in self._telemetry_layout)
        self.telemetry_block = np.full((self.rows, total), np.nan)
        return self.telemetry_block

    def _telemetry(self, count: int) -> dict[str, np.ndarray]:
        """Name → (count, size) of the recorded rows."""
        out, o = {}, 0
        block = self.telemetry_block
        for key, size in self._telemetry_layout:
            assert block is not None
            out[key] = block[:count, o : o + size].copy()
            o += size
        return out

    def result(self, steps_done: int) -> SimResult:
        """The samples of the first ``steps_done`` controller steps."""
        count = -(-steps_done // self.every)
        q, dq, q_des, dq_des, tau, tau_cmd = (a[:count].copy() for a in self.data)
        ticks = (np.arange(count) * self.every) * self.dt  # t_k = k·dt
        t = self.times[:count].copy() if self.clocked else ticks
        return SimResult(
            controller=self.label,
            joint_names=list(self.joint_names),
            dt=self.dt * self.every,
            t=t,
            q=q,
            dq=dq,
            q_des=q_des,
            dq_des=dq_des,
            tau=tau,
            tau_cmd=tau_cmd,
            telemetry=self._telemetry(count),
            duration=self.duration,
            wall_s=_time.perf_counter() - self.start,
            saturated_steps=self.saturated,
            q_meas=None if self.measured is None else self.measured[0, :count].copy(),
            dq_meas=None if self.measured is None else self.measured[1, :count].copy(),
            step_latency=self.latency[:steps_done].copy(),
        )
