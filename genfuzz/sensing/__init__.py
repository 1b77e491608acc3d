"""Sensing and actuation: what the controller sees of the arm, and what the arm does with a command.

:class:`Sensing` and :class:`Actuation` are configurations (frozen, in a
:class:`~genfuzz.scenarios.Scenario` and in study files); each builds the
stateful :class:`Sensor` / :class:`Actuator` of one run. The loop applies
them the same way to every controller: y = sensor.measure(q, q̇) →
u = controller.step(y, …) → τ = actuator.apply(sat(u)) → plant.
:func:`loop_model` describes the loop they make for a controller's design
(:class:`genfuzz.loop.LoopModel`: its lag and q̇ bandwidth).
"""

from .actuation import Actuation, Actuator
from .loop import loop_model
from .sensing import VELOCITY, Sensing, Sensor

__all__ = ["VELOCITY", "Actuation", "Actuator", "Sensing", "Sensor", "loop_model"]
