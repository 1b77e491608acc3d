"""Section 5's scenario: the paper's reference, initial state, gravity and payload.

The paper's controllers and gains are :mod:`genfuzz.paper`'s.
"""

from __future__ import annotations

import numpy as np

from ..reference import Sinusoid
from ..uncertainty import Uncertainty, pick_and_place
from .scenario import Scenario

#: Gravity of Section 5 [m/s²].
PAPER_GRAVITY = 9.8


def paper_reference() -> Sinusoid:
    """q_d1 = sin t, q_d2 = 0.8 cos t [rad]."""
    return Sinusoid(amplitude=np.array([1.0, 0.8]), omega=1.0, phase=np.array([0.0, np.pi / 2]))


def paper_scenario(payload: bool = True) -> Scenario:
    """Section 5: 60 s from q(0) = (0.5, −0.5), q̇(0) = 0, g = 9.8, pick and place.

    Args:
        payload: Include the pick-and-place payload profile (Figs. 4–5).

    """
    return Scenario(
        name="paper",
        reference=paper_reference(),
        duration=60.0,
        q0=np.array([0.5, -0.5]),
        dq0=np.zeros(2),
        uncertainty=Uncertainty(payloads=pick_and_place() if payload else ()),
        dt=1e-3,
        tail_fraction=1.0 / 3.0,
        gravity=PAPER_GRAVITY,
        torque_limit=None,
    )
