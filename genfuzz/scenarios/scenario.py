"""A scenario: what to track, from where, for how long, under what uncertainty and sensing."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _checks
from ..loop import LoopModel
from ..reference import Reference
from ..sensing import Actuation, Sensing, loop_model
from ..uncertainty import Uncertainty


@dataclass(frozen=True)
class Scenario:
    """Everything of a run except the robot and the controller.

    Attributes:
        name: Short name.
        reference: Desired trajectory.
        duration: Simulated time [s].
        q0: Initial positions [rad], shape (n,).
        dq0: Initial velocities [rad/s], shape (n,).
        uncertainty: What the plant has and the controllers are not told.
        dt: Controller period [s].
        tail_fraction: Final fraction of the run the tail metrics cover.
        gravity: |g| [m/s²] for the plant and the nominal model, or None to
            keep the robot's.
        torque_limit: ``None``, ``"urdf"`` or per-joint limits [N·m].
        sensing: What the controllers see of the arm (ideal by default).
        actuation: What the drives do with the commands (ideal by default).
        notes: What was adapted to the arm, one line each (``genfuzz run``
            prints them before the run).
        loop: The loop the controllers are designed for when a plant brings
            its own (a real robot's link and q̇); None: the one ``sensing``
            and ``actuation`` make (:meth:`loop_model`).

    """

    name: str
    reference: Reference
    duration: float
    q0: np.ndarray
    dq0: np.ndarray
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    dt: float = 1e-3
    tail_fraction: float = 1.0 / 3.0
    gravity: float | None = None
    torque_limit: Any = None
    sensing: Sensing = field(default_factory=Sensing)
    actuation: Actuation = field(default_factory=Actuation)
    notes: tuple[str, ...] = ()
    loop: LoopModel | None = None

    def __post_init__(self) -> None:
        n = self.reference.n
        object.__setattr__(self, "duration", _checks.positive("duration", self.duration))
        object.__setattr__(self, "dt", _checks.positive("dt", self.dt))
        object.__setattr__(self, "q0", _checks.vector("q0", self.q0, n))
        object.__setattr__(self, "dq0", _checks.vector("dq0", self.dq0, n))
        tail = _checks.positive("tail_fraction", self.tail_fraction)
        if tail > 1.0:
            raise _checks.ConfigError("tail_fraction", tail, "must be in (0, 1]")
        if not isinstance(self.sensing, Sensing):
            raise _checks.ConfigError("sensing", self.sensing, "must be a genfuzz.Sensing")
        if not isinstance(self.actuation, Actuation):
            raise _checks.ConfigError("actuation", self.actuation, "must be a genfuzz.Actuation")
        if self.loop is not None and not isinstance(self.loop, LoopModel):
            raise _checks.ConfigError("loop", self.loop, "must be a genfuzz.LoopModel")
        if self.gravity is not None:
            object.__setattr__(self, "gravity", _checks.nonnegative("gravity", self.gravity))

    def loop_model(self) -> LoopModel:
        """The loop the controllers see: :attr:`loop`, or that of the sensing and actuation."""
        if self.loop is not None:
            return self.loop
        return loop_model(self.sensing, self.actuation, self.dt)

    @property
    def tail_s(self) -> float:
        """Length of the tail [s]."""
        return self.duration * self.tail_fraction

    def with_(self, **changes: Any) -> Scenario:
        """A copy with ``changes`` (e.g. ``duration``, ``dt``)."""
        from dataclasses import replace

        return replace(self, **changes)
