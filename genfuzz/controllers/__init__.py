"""Tracking controllers, all on the ``step`` protocol of :class:`Controller`."""

from .afismc import AdaptiveFuzzyISMC
from .computed_torque import ComputedTorque
from .controller import Controller, StepController, TrackingError
from .gains import M_LAWS, AFISMCGains, Universes
from .pd_gravity import PDGravity
from .sliding_mode import SlidingMode
from .slotine_li import SlotineLi

__all__ = [
    "M_LAWS",
    "AFISMCGains",
    "AdaptiveFuzzyISMC",
    "ComputedTorque",
    "Controller",
    "PDGravity",
    "SlidingMode",
    "SlotineLi",
    "StepController",
    "TrackingError",
    "Universes",
]
