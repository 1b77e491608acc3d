"""THE closed loop: plant, sensor, controller, actuator, recorder, and the parts that watch.

.. code-block:: text

    reference(t_k) ───────────┐
    plant.q, q̇ ─► sensor ─► y ─► controller.step ─► u ─► saturate ─► actuator ─► τ ─► plant
          └───────────── recorder (true and measured state, u, τ, telemetry) ◄──────┘

The plant is any :class:`~genfuzz.plants.Plant`
(:class:`~genfuzz.plants.PinocchioPlant` with the uncertainty by default);
the controller runs at its period ``dt`` and the torque is held over the
period (zero-order hold). Sensing and actuation default to ideal, and are
then skipped. A clocked plant keeps the time (its own clock); every plant is
closed on every exit.

The package: ``api`` (:func:`simulate`, :func:`simulate_scenario`: the
arguments checked, the parts made), ``closed_loop`` (the step's order,
once), ``parts`` (the clock, the saturation, the guard, and
:class:`Part`, what watches the samples), ``recorder`` (the sample
storage) and ``_kernels`` (the compiled record and state check).
"""

from __future__ import annotations

from ..plants.pinocchio_plant import INTEGRATORS
from .api import simulate, simulate_scenario
from .parts import Observer, Part, Progress

__all__ = ["INTEGRATORS", "Observer", "Part", "Progress", "simulate", "simulate_scenario"]
