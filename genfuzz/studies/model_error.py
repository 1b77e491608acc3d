"""Model error: the nominal URDF's link masses and inertias off by a sampled fraction.

The plant stays the true robot; the controllers are built from the
perturbed copy, so whatever model they use (``ctc``, ``slotine-li``, ``smc``,
``pdg``, the prior and the sizing of ``afismc``) is wrong by that much.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError
from ..robot import Robot


def perturbed(
    robot: Robot, mass: Sequence[float] | None = None, inertia: Sequence[float] | None = None
) -> Robot:
    r"""A copy of ``robot`` whose moving bodies are off by the given fractions.

    Body ``j`` (Pinocchio joint ``j + 1``, i.e. the link joint ``j`` moves,
    with whatever is welded to it) gets

    .. math::

        \hat m_j = (1 + \delta^m_j)\, m_j, \qquad
        \hat I_j = (1 + \delta^I_j)\, I_j \ \text{(about the centre of mass)},

    the centre of mass unchanged.

    Args:
        robot: The true robot.
        mass: δᵐ per body, shape (n,) (None: no mass error).
        inertia: δᴵ per body, shape (n,) (None: no inertia error).

    Raises:
        ConfigError: A list of the wrong length, or a δ <= −1.

    """
    other = robot.copy()
    bodies = robot.model.njoints - 1
    dm = _fractions("model_error.mass", mass, bodies)
    di = _fractions("model_error.inertia", inertia, bodies)
    for j in range(bodies):
        body = other.model.inertias[j + 1]
        other.model.inertias[j + 1] = pin.Inertia(
            body.mass * (1.0 + dm[j]),
            np.array(body.lever),
            np.array(body.inertia) * (1.0 + di[j]),
        )
    other.data = other.model.createData()
    return other


def _fractions(name: str, values: Sequence[float] | None, n: int) -> np.ndarray:
    if values is None:
        return np.zeros(n)
    out = np.asarray(values, dtype=float)
    if out.shape != (n,):
        raise ConfigError(name, list(values), f"needs {n} values (one per moving body)")
    if np.any(out <= -1.0) or not np.all(np.isfinite(out)):
        raise ConfigError(name, list(values), "must be finite and > -1")
    return out
