"""Tracking controllers, all on the ``step`` protocol of :class:`Controller`."""

from .afismc import M_LAWS, AdaptiveFuzzyISMC, AFISMCGains, Universes
from .computed_torque import ComputedTorque
from .controller import Controller, StepController, TrackingError

__all__ = [
    "M_LAWS",
    "AFISMCGains",
    "AdaptiveFuzzyISMC",
    "ComputedTorque",
    "Controller",
    "StepController",
    "TrackingError",
    "Universes",
]
