"""The parts of the closed loop other than the plant, the sensor and the actuator.

Each is an object the loop (:func:`genfuzz.sim.closed_loop.run_loop`) is
given: the clock and the reference read on it (:class:`Ticks` at t_k = k·dt,
:class:`PlantClock` on a clocked plant's own time), the torque limit
(:class:`Saturation`), the state check after each advance
(:class:`RunawayGuard`), and what watches the samples (:class:`Part`: a live
viewer through :class:`Observe`, a progress bar through
:class:`ReportProgress`, or a user's own). A new part is a new object.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from .. import _checks
from ..exceptions import DivergenceError, PlantError
from ..plants import PinocchioPlant, Plant
from ..reference import Reference
from . import _kernels

if TYPE_CHECKING:  # pragma: no cover
    from ..robot import Robot
    from .recorder import Recorder

#: Progress callback: fraction done in [0, 1].
Progress = Callable[[float], None]

#: Observer of every sample: t [s], q (n,) [rad] and q_des (n,) [rad] (e.g. a live viewer).
Observer = Callable[[float, np.ndarray, np.ndarray], None]

#: One step's time [s] and the reference there: t, q_d, q̇_d, q̈_d (each (n,)).
Now = tuple[float, np.ndarray, np.ndarray, np.ndarray]

#: Steps of the reference evaluated at once (:meth:`Reference.sample`).
BLOCK = 1024


class Part:
    """Something the loop is given that watches every sample: a viewer, a progress bar, a log.

    Subclass it and override what you need; pass it in ``simulate(...,
    parts=[...])``. The loop calls :meth:`start` before the first step,
    :meth:`sample` at every step (once the torque is decided, before the
    plant advances), and :meth:`end` on every exit, whatever ended the run.
    A part that raises ``KeyboardInterrupt`` in :meth:`sample` stops the run
    as an interruption (the samples are kept).
    """

    def start(self, steps: int, dt: float, duration: float) -> None:
        """Before the first step: about ``steps`` steps of ``dt`` [s] over ``duration`` [s]."""

    def sample(self, t: float, q: np.ndarray, q_des: np.ndarray) -> None:
        """The sample at ``t`` [s]: true positions ``q`` and desired ``q_des``, (n,) each."""

    def end(self) -> None:
        """The run ended (completed, diverged, stopped, interrupted or failed)."""


class Observe(Part):
    """An :data:`Observer` callback as a part: called with (t, q, q_des) at every sample."""

    def __init__(self, observer: Observer) -> None:
        self.sample = observer  # type: ignore[method-assign,assignment]  # the callback itself


class ReportProgress(Part):
    """A :data:`Progress` callback as a part: the fraction done, about 100 times a run."""

    def __init__(self, progress: Progress) -> None:
        self.progress = progress
        self.steps, self.dt, self.duration, self.every, self.k = 1, 1.0, 1.0, 1, 0

    def start(self, steps: int, dt: float, duration: float) -> None:
        """Count from 0 to about ``steps``."""
        self.steps, self.dt, self.duration = steps, dt, duration
        self.every, self.k = max(1, steps // 100), 0

    def sample(self, t: float, q: np.ndarray, q_des: np.ndarray) -> None:
        """Report every ``steps // 100``-th step: the share of steps or of the duration done."""
        self.k += 1
        if self.k % self.every == 0:
            self.progress(min(1.0, max(self.k / self.steps, (t + self.dt) / self.duration)))


class Ticks:
    """The controller's clock: t_k = k·dt for k < ``steps``, the reference there by blocks.

    Args:
        reference: The desired trajectory.
        steps: Steps of the run.
        dt: Controller period [s].

    """

    clocked = False

    def __init__(self, reference: Reference, steps: int, dt: float) -> None:
        self.reference, self.steps, self.dt = reference, steps, dt
        self._k0 = self._size = 0
        self._rows: list[Now] = []

    def at(self, k: int) -> Now | None:
        """Step ``k``'s time and reference, or None past the last step."""
        j = k - self._k0
        if j == self._size:  # the next block of the reference, evaluated at once
            if k >= self.steps:
                return None
            self._k0, j = k, 0
            ts = np.arange(k, min(self.steps, k + BLOCK)) * self.dt  # k·dt, as floats do it
            q, dq, ddq = (np.ascontiguousarray(a, dtype=float) for a in self.reference.sample(ts))
            self._rows = list(zip(ts.tolist(), q, dq, ddq))  # the step's tuples, made at once
            self._size = len(self._rows)
        return self._rows[j]


class PlantClock:
    """A clocked plant's own time: t = ``plant.t`` until ``duration``, the reference there.

    Args:
        plant: The clocked plant.
        reference: The desired trajectory.
        duration: The run ends when ``plant.t >= duration`` [s].

    Raises:
        PlantError: (from :meth:`at`) the plant's clock did not move forward.

    """

    clocked = True

    def __init__(self, plant: Plant, reference: Reference, duration: float) -> None:
        self.plant, self.reference, self.duration = plant, reference, duration
        self._last = -np.inf

    def at(self, k: int) -> Now | None:
        """The plant's time and the reference there, or None once the duration is reached."""
        t = float(self.plant.t)
        if t >= self.duration:
            return None
        if not t > self._last:  # NaN too: a clock that stands still would never end the run
            name = type(self.plant).__name__
            raise PlantError(
                name, f"a clocked plant's t must grow at every step, got {t!r} after {self._last!r}"
            )
        self._last = t
        ref = self.reference(t)
        return t, *(np.ascontiguousarray(a, dtype=float) for a in ref)  # type: ignore[return-value]


class Saturation:
    """sat(u) at the torque limit [N·m], per joint, or none (applied by the record step).

    Args:
        limit: The limit, shape (n,), or None.
        n: Number of joints.

    """

    def __init__(self, limit: np.ndarray | None, n: int) -> None:
        self.limited = limit is not None
        self.work = np.zeros((2, n))  # torque limit [N·m], saturated command [N·m]
        if limit is not None:
            self.work[0] = limit

    @property
    def tau(self) -> np.ndarray:
        """The saturated command [N·m], (n,), rewritten in place at each step."""
        return self.work[1]

    @classmethod
    def of(cls, robot: Robot, torque_limit: object) -> Saturation:
        """None, ``"urdf"`` (the URDF's effort limits; none if all are inf), or a scalar / (n,)."""
        limit: np.ndarray | None = None
        if isinstance(torque_limit, str):
            _checks.choice("torque_limit", torque_limit, ("urdf",))
            limit = None if np.all(np.isinf(robot.effort_limit)) else robot.effort_limit
        elif torque_limit is not None:
            limit = _checks.positive_vector("torque_limit", torque_limit, robot.n)
        return cls(limit, robot.n)


class RunawayGuard:
    """The state check after every advance: a non-finite state or |q̇| past ``runaway`` diverges.

    Args:
        runaway: |q̇| bound [rad/s or m/s], shape (n,).
        joint_names: The joints, for the message.

    """

    def __init__(self, runaway: np.ndarray, joint_names: list[str]) -> None:
        self.runaway = runaway
        self.joint_names = joint_names

    @classmethod
    def of(cls, robot: Robot, runaway_velocity: float | None) -> RunawayGuard:
        """``runaway_velocity`` for all joints; else 10× the velocity limit (>= 100), or 1000."""
        if runaway_velocity is not None:
            bound = np.full(robot.n, _checks.positive("runaway_velocity", runaway_velocity))
        else:
            v = robot.velocity_limit
            bound = np.where(np.isfinite(v), np.maximum(10.0 * v, 100.0), 1000.0)
        return cls(bound, robot.joint_names)

    def advance(self, plant: Plant) -> Callable[[np.ndarray, float, np.ndarray], int]:
        """``advance(tau, dt, runaway)``: ``plant.advance``, then the check of the new state.

        It returns OK, NOT_FINITE or RUNAWAY. PinocchioPlant's last stage checks the
        state it writes: one call less.
        """
        if isinstance(plant, PinocchioPlant) and type(plant).advance is PinocchioPlant.advance:
            return plant._advance  # type: ignore[return-value]
        check = _kernels.check_state

        def advance_and_check(tau: np.ndarray, dt: float, runaway: np.ndarray) -> int:
            plant.advance(tau, dt)
            return check(plant.q, plant.dq, runaway)  # type: ignore[no-any-return]

        return advance_and_check

    def diverged(
        self, plant: Plant, status: int, t: float, rec: Recorder, count: int
    ) -> DivergenceError:
        """The DivergenceError of a bad state at ``t`` [s], the first ``count`` steps kept."""
        q, dq = plant.q, plant.dq
        if status == _kernels.NOT_FINITE:
            bad = np.flatnonzero(~(np.isfinite(q) & np.isfinite(dq)))
            return diverged(self.joint_names, t, bad, "state is not finite", rec, count)
        bad = np.flatnonzero(np.abs(dq) > self.runaway)
        what = f"|dq| exceeds {self.runaway[bad[0]]:g} rad/s"
        return diverged(self.joint_names, t, bad, what, rec, count)


def diverged(
    joint_names: list[str], t: float, bad: np.ndarray, what: str, rec: Recorder, count: int
) -> DivergenceError:
    """The DivergenceError at ``t`` [s] on the first joint of ``bad``, the first ``count`` kept.

    ``bad`` holds joint indices, or is the torque vector (its first
    non-finite entry names the joint).
    """
    bad = np.asarray(bad)
    if bad.dtype.kind == "f":  # a torque vector: find the first bad joint
        n = len(joint_names)
        flat = np.flatnonzero(~np.isfinite(bad)) if bad.shape == (n,) else np.array([0])
        bad = flat if flat.size else np.array([0])
    result = rec.result(count)
    exc = DivergenceError(t, joint_names[int(bad[0])], what, result)
    result.diverged = True
    result.stopped_at = t
    result.message = str(exc)
    return exc
