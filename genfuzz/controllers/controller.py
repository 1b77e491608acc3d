"""The protocol every genfuzz controller follows, and its shared base."""

from __future__ import annotations

import abc
from typing import NamedTuple, Protocol, runtime_checkable

import numba as nb
import numpy as np

from .. import _checks
from ..drive import Drive
from ..exceptions import ConfigError, DimensionError


@runtime_checkable
class StepController(Protocol):
    """Anything :func:`genfuzz.simulate` can drive.

    ``step`` gets the measured state and the reference at one control instant
    and returns the joint torques [N·m] (shape (n,)) to hold until the next
    one, ``dt`` [s] later. ``reset`` returns it to its initial state.
    """

    n: int

    def step(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        q_des: np.ndarray,
        dq_des: np.ndarray,
        ddq_des: np.ndarray,
        dt: float,
    ) -> np.ndarray:
        """The torques to hold until the next step [N·m], shape (n,).

        Args:
            q: Measured positions, shape (n,) (all per-joint arrays too).
            dq: Measured velocities.
            q_des: The reference's positions.
            dq_des: The reference's velocities.
            ddq_des: The reference's accelerations.
            dt: Time until the next step [s].

        """
        ...

    def reset(self) -> None: ...


class TrackingError(NamedTuple):
    """Tracking error at one control instant, the paper's sign: e = q − q_d."""

    e: np.ndarray
    """Position error q − q_d [rad], shape (n,)."""

    de: np.ndarray
    """Velocity error q̇ − q̇_d [rad/s], shape (n,)."""

    ie: np.ndarray
    """Integral ∫₀ᵗ e dt [rad·s], shape (n,) (rectangle rule, up to this instant)."""


_F64 = np.dtype(np.float64)

#: Slip velocity v_s [rad/s or m/s] of the stated friction's feed-forward,
#: B q̇_d + F_c tanh(q̇_d / v_s) (:meth:`Controller.set_friction`, docs/deviations.md D25):
#: the sign smoothed over 0.01 rad/s of the reference's velocity.
FRICTION_SLIP = 0.01

#: Longest step [s] a controller takes: a control period, not a leap (at 1e308 s
#: the integrators ∫e and θ overflow to NaN and stay there).
MAX_DT = 1.0


@nb.njit(cache=True, nogil=True)
def _errors(
    q: np.ndarray,
    dq: np.ndarray,
    q_des: np.ndarray,
    dq_des: np.ndarray,
    ddq_des: np.ndarray,
    ie: np.ndarray,
    out: np.ndarray,
) -> bool:  # pragma: no cover - compiled
    """Whether the five inputs are finite; out (3, n) = e = q − q_d, ė = q̇ − q̇_d, a copy of ∫e.

    One pass: the same subtractions as numpy's ``q - q_des`` and ``dq - dq_des``.
    """
    finite = True
    for i in range(q.shape[0]):
        if not (
            np.isfinite(q[i])
            and np.isfinite(dq[i])
            and np.isfinite(q_des[i])
            and np.isfinite(dq_des[i])
            and np.isfinite(ddq_des[i])
        ):
            finite = False
        out[0, i] = q[i] - q_des[i]
        out[1, i] = dq[i] - dq_des[i]
        out[2, i] = ie[i]
    return finite


@nb.njit(cache=True, nogil=True)
def _integrate(  # pragma: no cover
    ie: np.ndarray, e: np.ndarray, dt: float, gate: np.ndarray
) -> None:
    """In place, ie += e (dt gate): numpy's ``ie += e * (dt * gate)`` element by element.

    With a gate of ones that is ``ie += e * dt`` exactly (dt · 1 = dt).
    """
    for i in range(ie.shape[0]):
        ie[i] += e[i] * (dt * gate[i])


@nb.njit(cache=True, nogil=True)
def _friction(  # pragma: no cover - compiled
    tau: np.ndarray,
    v: np.ndarray,
    damping: np.ndarray,
    coulomb: np.ndarray,
    slip: float,
    out: np.ndarray,
) -> None:
    """``out`` = τ + B v + F_c tanh(v / v_s): numpy's expression, element by element.

    ``out`` is numpy's (the loop takes the float64 array it makes as it is).
    """
    for i in range(tau.shape[0]):
        out[i] = tau[i] + (damping[i] * v[i] + coulomb[i] * np.tanh(v[i] / slip))


def flatten_telemetry(telemetry: dict[str, np.ndarray], out: np.ndarray) -> None:
    """Each value of ``telemetry`` raveled, in order, into ``out``.

    Raises:
        DimensionError: The values do not fill ``out`` exactly.

    """
    flat = [np.ravel(v) for v in telemetry.values()]
    size = sum(v.size for v in flat)
    if size != out.size:
        raise DimensionError("telemetry", (out.size,), (size,))
    if flat:
        np.concatenate(flat, out=out)


class Controller(abc.ABC):
    """Base of the genfuzz controllers.

    It owns what every tracking controller shares: checking the inputs of
    :meth:`step`, the tracking error and its integral, and the reset. A
    subclass implements :meth:`compute`, and :meth:`telemetry` if it has
    internal signals worth recording (sliding variable, adaptive bound, …).

    Attributes:
        n: Number of joints.
        name: Short name used in tables and files.

    """

    name: str = "controller"
    _friction: tuple[np.ndarray, np.ndarray] | None = None  # (B, F_c) fed forward, (n,) each

    def __init__(self, n: int) -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError("n", n, "must be a positive integer")
        self.n = int(n)
        self._ie = np.zeros(self.n)
        z = np.zeros(self.n)
        # Compiled (or loaded from the cache) now, not on a step.
        _errors(z, z, z, z, z, z, np.empty((3, self.n)))
        _integrate(z.copy(), z, 1e-3, z)
        self._shape = (self.n,)
        self._shape3 = (3, self.n)
        self._friction = None
        self._ones = np.ones(self.n)  # the gate of ∫e when no subclass holds it
        #: 1 where ∫e integrates this step, 0 where a subclass holds it (anti-windup).
        self._ie_gate: np.ndarray | None = None

    def step(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        q_des: np.ndarray,
        dq_des: np.ndarray,
        ddq_des: np.ndarray,
        dt: float,
    ) -> np.ndarray:
        """Torques [N·m], shape (n,), for the state and reference at this instant.

        Args:
            q: Measured joint positions [rad], shape (n,).
            dq: Measured joint velocities [rad/s], shape (n,).
            q_des: Desired positions q_d [rad], shape (n,).
            dq_des: Desired velocities q̇_d [rad/s], shape (n,).
            ddq_des: Desired accelerations q̈_d [rad/s²], shape (n,).
            dt: Time until the next step [s], > 0.

        Raises:
            ConfigError: dt is not a number in (0, ``MAX_DT``] (a bool is not),
                or an input is not finite, real and numeric.
            DimensionError: An array does not have shape (n,).

        """
        if type(dt) is not float or not 0.0 < dt <= MAX_DT:
            if isinstance(dt, (bool, np.bool_)) or not (
                isinstance(dt, (float, int, np.floating, np.integer)) and 0.0 < dt <= MAX_DT
            ):
                raise ConfigError("dt", dt, f"must be a finite number > 0 and <= {MAX_DT:g} s")
        shape = self._shape
        arr, f64 = np.ndarray, _F64
        if not (  # already float vectors of shape (n,): nothing to convert
            type(q) is arr and q.dtype is f64 and q.shape == shape
            and type(dq) is arr and dq.dtype is f64 and dq.shape == shape
            and type(q_des) is arr and q_des.dtype is f64 and q_des.shape == shape
            and type(dq_des) is arr and dq_des.dtype is f64 and dq_des.shape == shape
            and type(ddq_des) is arr and ddq_des.dtype is f64 and ddq_des.shape == shape
        ):  # fmt: skip
            n = self.n
            q = _checks.state("q", q, n)
            dq = _checks.state("dq", dq, n)
            q_des = _checks.state("q_des", q_des, n)
            dq_des = _checks.state("dq_des", dq_des, n)
            ddq_des = _checks.state("ddq_des", ddq_des, n)
        errors = np.empty(self._shape3)  # new each step: the TrackingError may be kept
        finite = _errors(q, dq, q_des, dq_des, ddq_des, self._ie, errors)
        e, de, ie = errors[0], errors[1], errors[2]
        if not finite:
            for name, value in (
                ("q", q), ("dq", dq), ("q_des", q_des), ("dq_des", dq_des), ("ddq_des", ddq_des)
            ):  # fmt: skip
                if not np.isfinite(value).all():
                    raise ConfigError(name, value, "must be finite")
        tau = self.compute(q, dq, ddq_des, TrackingError(e, de, ie), float(dt))
        friction = self._friction
        if friction is not None:  # the stated drive's friction, fed forward (D25)
            out = np.empty(self._shape)
            _friction(tau, dq_des, *friction, FRICTION_SLIP, out)
            tau = out
        gate = self._ie_gate
        _integrate(self._ie, e, dt, self._ones if gate is None else gate)  # ∫e += e dt (gated)
        return tau

    def set_friction(self, drive: Drive | None) -> None:
        r"""Feed the friction of a stated drive forward on every command (D25).

        .. math::

            \tau = \tau_{law} + B \dot q_d + F_c \tanh(\dot q_d / v_s)

        added by :meth:`step` after :meth:`compute`, at the reference's
        velocity q̇_d (a feed-forward: no loop through the measured q̇) with
        ``FRICTION_SLIP`` = 0.01 rad/s as v_s. A drive's friction the user states is
        known, and every controller compensates it this one way: the
        registry gives each the robot's ``drive``
        (:meth:`~genfuzz.robot.Robot.with_drive`; a controller built
        directly gets it from this call). What nobody
        states (a plant's own drive) is left to the law.

        Args:
            drive: The stated drive (its ``damping`` and ``coulomb``); None, or
                one without friction, for none.

        Raises:
            ConfigError: The drive's values do not fit the controller's joints.

        """
        if drive is None:
            self._friction = None
            return
        drive = drive.per_joint(self.n)
        damping = np.asarray(drive.damping, dtype=float)
        coulomb = np.asarray(drive.coulomb, dtype=float)
        if not (np.any(damping) or np.any(coulomb)):
            self._friction = None
            return
        self._friction = (damping, coulomb)
        z = np.zeros(self.n)
        _friction(z, z, damping, coulomb, FRICTION_SLIP, z.copy())  # compiled now, not on a step

    @property
    def friction(self) -> Drive | None:
        """The friction fed forward (:meth:`set_friction`), or None."""
        if self._friction is None:
            return None
        return Drive(damping=self._friction[0].copy(), coulomb=self._friction[1].copy())

    @abc.abstractmethod
    def compute(
        self, q: np.ndarray, dq: np.ndarray, ddq_des: np.ndarray, err: TrackingError, dt: float
    ) -> np.ndarray:
        """The control law: torques [N·m], shape (n,).

        Args:
            q: Measured positions [rad], shape (n,).
            dq: Measured velocities [rad/s], shape (n,).
            ddq_des: Desired accelerations [rad/s²], shape (n,).
            err: Tracking error e = q − q_d, its derivative and integral.
            dt: Step [s], for the controller's own integrators.

        """

    def reset(self) -> None:
        """Back to the initial state (zero error integral, initial parameters)."""
        self._ie = np.zeros(self.n)

    def telemetry(self) -> dict[str, np.ndarray]:
        """Internal signals after the last step, name → array (for recording)."""
        return {}

    def telemetry_row(self, out: np.ndarray) -> None:
        """:meth:`telemetry` flattened into ``out``: each value raveled, in order.

        The loop's recorder calls this every recorded step, with the layout of
        the first :meth:`telemetry`; a controller whose signals are arrays at
        hand overrides it to skip building the dict.

        Args:
            out: Where to write: as long as the first :meth:`telemetry`'s values raveled.

        Raises:
            DimensionError: The telemetry no longer fills ``out`` (it changed shape).

        """
        flatten_telemetry(self.telemetry(), out)
