"""The description of the loop that a controller's design reads, made from sensing and actuation."""

from __future__ import annotations

import numpy as np

from .. import _checks
from ..loop import LoopModel
from .actuation import Actuation
from .sensing import Sensing


def loop_model(
    sensing: Sensing | None = None, actuation: Actuation | None = None, dt: float = 1e-3
) -> LoopModel:
    r"""The :class:`~genfuzz.loop.LoopModel` of a loop with this sensing and actuation.

    .. math::

        T = dt + d_s\,dt + 1/\omega_v + d_a\,dt + T_a

    T [s] is how late the torque answers the arm's state: the sample itself
    (dt), the measurement delay d_s samples, 1/ω_v of an estimated or noisy
    q̇ (:meth:`Sensing.velocity_bandwidth`), the command delay d_a samples and
    the drive's time constant T_a. ω_v is the q̇'s bandwidth (∞: exact).

    Args:
        sensing: What the controller sees; exact if None.
        actuation: What the drives do with the torque; ideal if None.
        dt: Controller period [s], > 0.

    """
    dt = _checks.positive("dt", dt)
    lag = dt
    bandwidth = float("inf")
    if sensing is not None:
        lag += sensing.delay * dt
        bandwidth = sensing.velocity_bandwidth(dt)
        if np.isfinite(bandwidth):
            lag += 1.0 / bandwidth
    if actuation is not None:
        lag += actuation.delay * dt + actuation.time_constant
    return LoopModel(dt=dt, lag=lag, velocity_bandwidth=bandwidth)
