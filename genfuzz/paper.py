"""Section 5 of Ho, Wong and Rad (2007), as genfuzz runs it.

Its controllers and gains are here; its reference and scenario are
:mod:`genfuzz.scenarios.paper`'s, re-exported. The paper's numbers are in
PAPER.md's table; where the paper gives none (universes, payload profile),
the choice is genfuzz's and docs/deviations.md says so.
"""

from __future__ import annotations

import numpy as np

from .controllers import AdaptiveFuzzyISMC, AFISMCGains, ComputedTorque, Universes
from .robot import Robot
from .scenarios.paper import PAPER_GRAVITY, paper_reference, paper_scenario

__all__ = [
    "PAPER_GAINS",
    "PAPER_GRAVITY",
    "PAPER_KP",
    "PAPER_KV",
    "PAPER_UNIVERSES",
    "paper_computed_torque",
    "paper_controller",
    "paper_reference",
    "paper_scenario",
]

#: The paper's gains (Section 5): γ_f = 50, γ_m = 0.5, γ_ρ = 0.1, Φ_i = 0.1,
#: η_i = 0.01, c = (1.2, 0.8), k = (0.5, 0.5), M_f = 40, M_m = 80, ρ(0) = 0.2,
#: with the paper's ball projection ‖θ_fi‖ ≤ M_f, ‖θ_mij‖ ≤ M_m.
PAPER_GAINS = AFISMCGains(
    c=np.array([1.2, 0.8]),
    k=np.array([0.5, 0.5]),
    phi=0.1,
    eta=0.01,
    gamma_f=50.0,
    gamma_m=0.5,
    gamma_rho=0.1,
    rho0=0.2,
    bound_f=40.0,
    bound_m=80.0,
    projection="ball",
    m_law="gradient",
)

#: genfuzz's universes for Section 5 (the paper gives Fig. 3 without
#: numbers): q_i ∈ [−1.5, 1.5] rad and q̇_i ∈ [−1.5, 1.5] rad/s, i.e. the
#: reference's range (|q_d1| ≤ 1, |q_d2| ≤ 0.8, same for q̇_d) with a 50 % margin.
PAPER_UNIVERSES = Universes.symmetric(2, q=1.5, dq=1.5, sets=3)

#: Computed-torque gains of Section 5.
PAPER_KP = 50.0
PAPER_KV = 20.0


def paper_controller(
    structure: str = "full", memory_budget: int | None = None, **gain_overrides: object
) -> AdaptiveFuzzyISMC:
    """The fuzzy controller exactly as Section 5: two joints, zero consequents.

    Args:
        structure: The paper's ``"full"`` system (``"local"`` for comparison).
        memory_budget: Largest consequent memory [bytes].
        **gain_overrides: Changes to :data:`PAPER_GAINS` (e.g. ``m_law``).

    """
    gains = PAPER_GAINS.replace(**gain_overrides) if gain_overrides else PAPER_GAINS
    return AdaptiveFuzzyISMC(
        2, gains, PAPER_UNIVERSES, structure=structure, memory_budget=memory_budget, name="afismc"
    )


def paper_computed_torque(robot: Robot) -> ComputedTorque:
    """The baseline of Section 5: computed torque, k_p = 50, k_v = 20, nominal model.

    Args:
        robot: The nominal model the controller computes with.

    """
    return ComputedTorque(robot, PAPER_KP, PAPER_KV)
