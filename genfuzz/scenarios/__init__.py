"""Scenarios: what to track, from where, for how long, under what uncertainty and sensing.

:class:`Scenario` (``scenario.py``) is the value; Section 5's is
``paper.py``'s; the default of any other arm and the named variants
(``nominal``, ``payload``, ``friction``, ``disturbance``, ``realistic``) are
``named.py``'s.
"""

from .named import (
    REALISTIC_ACTUATION,
    REALISTIC_SENSING,
    SCENARIOS,
    arm_reference,
    arm_scenario,
    check_feasible,
    default_scenario,
    effort_shortfall,
    is_paper_arm,
    is_paper_scenario,
    parse_scenarios,
    pick_and_place_payload,
    reference_torque,
    scenario_variant,
    tip_point,
)
from .paper import PAPER_GRAVITY, paper_reference, paper_scenario
from .scenario import Scenario

__all__ = [
    "PAPER_GRAVITY",
    "REALISTIC_ACTUATION",
    "REALISTIC_SENSING",
    "SCENARIOS",
    "Scenario",
    "arm_reference",
    "arm_scenario",
    "check_feasible",
    "default_scenario",
    "effort_shortfall",
    "is_paper_arm",
    "is_paper_scenario",
    "paper_reference",
    "paper_scenario",
    "parse_scenarios",
    "pick_and_place_payload",
    "reference_torque",
    "scenario_variant",
    "tip_point",
]
