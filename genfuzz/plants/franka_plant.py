"""A real arm as the plant: a Franka FR3 or Panda through libfranka's 1 kHz torque loop.

``pip install 'genfuzz[franka]'`` installs pylibfranka (the official
bindings; wheels for CPython 3.10–3.12 on x86_64 Linux). The robot, or
``franky-sim`` (a simulated FR3 behind the same network protocol), is
driven by the one loop of :func:`genfuzz.simulate` like any plant:
:meth:`FrankaPlant.advance` sends the command (``writeOnce``) and reads the
next state (``readOnce``), and the plant's time is the robot's own clock,
the sum of the periods it reports. docs/robots.md says how to go from the
simulator to a real robot.

A Franka compensates gravity itself: the nominal model of the controllers
must have none (:func:`check_nominal`).
"""

from __future__ import annotations

import math
import time as _time
from typing import Any, NoReturn

import numpy as np
from numba import njit

from .. import _checks
from ..exceptions import ConfigError, FrankaNotFound, PlantError, PlantStop
from ..loop import LoopModel
from ..robot import Robot
from .plant import Plant

#: A Franka's control period: one tick of its 1 kHz link [s].
TICK = 1e-3
#: The torque rate a Franka tolerates on every joint [N·m/s] (beyond it: a reflex).
RATE_LIMIT = 1000.0
#: Position guard: distance kept from each URDF position limit [rad].
POSITION_MARGIN = 0.05
#: Velocity guard: the fraction of each URDF velocity limit the joints may reach.
VELOCITY_FRACTION = 0.9
#: Consecutive ticks missed (from the robot's periods) after which the motion stops.
MAX_MISSED = 20
#: The time a cycle of genfuzz (read to write) may take [s]; longer ones are counted.
BUDGET = 0.5e-3
#: How far [rad] from the reference's start the robot may be and still start there.
START_TOLERANCE = 0.02
#: Peak joint speed of the move to the start [rad/s].
MOVE_SPEED = 0.3
#: How long the move may hold the goal after its profile, for the robot to settle [s]
#: (then it starts where it is if that is within START_TOLERANCE of the goal).
SETTLE_S = 2.0


def _settled(error: np.ndarray, dq: np.ndarray) -> bool:
    """At the goal (a quarter of the start tolerance) and at rest (0.02 rad/s) on every joint."""
    return bool(np.all(np.abs(error) < 0.25 * START_TOLERANCE) and np.all(np.abs(dq) < 0.02))


def _pylibfranka() -> Any:
    try:
        import pylibfranka
    except ImportError:
        raise FrankaNotFound() from None
    return pylibfranka


def check_nominal(robot: Robot) -> None:
    """Refuse a nominal model with gravity: a Franka compensates it itself.

    Raises:
        ConfigError: ``robot`` has gravity (give it ``with_gravity(0.0)``).

    """
    if robot.gravity_magnitude != 0.0:
        raise ConfigError(
            "gravity",
            robot.gravity_magnitude,
            "",
            message=f"a Franka compensates gravity itself: the model must have none, "
            f"got {robot.gravity_magnitude:g} m/s² (it would be compensated twice)",
        )


class FrankaPlant(Plant):
    """A Franka FR3 or Panda (or franky-sim) at ``host``, driven in torque.

    Each :meth:`advance` clips the command to the URDF's effort limits and to
    the rate limit (|Δτ| ≤ ``rate_limit`` × 1 ms per joint, from the last
    command sent), writes it, and reads the next state. The guards raise
    :class:`~genfuzz.exceptions.PlantStop` (the loop keeps the samples and
    :meth:`close` ends the motion): a joint within ``position_margin`` of its
    URDF position limit, or faster than ``velocity_fraction`` of its
    velocity limit; ``max_missed`` consecutive ticks missed (the robot's
    periods say how many); the link lost (no state for 1 s); the robot in an
    error state. Cycles longer than ``budget`` on genfuzz's own clock (from
    the state read to the command written) are counted, not acted on: the
    robot's periods say whether a tick was missed.

    The connection is made at :meth:`reset`, the torque motion starts at the
    first :meth:`advance` (so nothing between the two counts against the
    robot's deadlines), and :meth:`close` ramps the torque down at the rate
    limit and finishes the motion (or cancels it where the link is gone),
    then disconnects.

    Args:
        robot: The nominal model: its 7 joints in the robot's order, and the
            limits the guards and clipping use.
        host: The robot's (or the simulator's) address.
        rate_limit: Largest torque rate [N·m/s] per joint, > 0; None for no
            limit (a real Franka then stops with a reflex).
        position_margin: Guard distance from the position limits [rad], >= 0.
        velocity_fraction: Guard fraction of the velocity limits, in (0, 1].
        max_missed: Consecutive missed ticks that stop the motion, >= 1.
        budget: Time a cycle of genfuzz may take [s], > 0 (counted, reported).
        move: Whether :meth:`reset` may move the robot to the start with a
            joint-position motion when it is not there (else it refuses).
        move_speed: Peak joint speed of that motion [rad/s], > 0.
        realtime: libfranka's ``RealtimeConfig.kEnforce`` (a real-time
            kernel) if True, ``kIgnore`` (a simulator, a desktop) if False.
        interface: The pylibfranka module, or a stand-in of its API (tests).

    Raises:
        FrankaNotFound: pylibfranka is not installed.
        ConfigError: ``robot`` is not a 7-joint arm, or a bad option value.

    """

    clocked = True
    #: The loop the robot brings: 1 kHz, the command applied over the next tick, q̇ as the
    #: robot reports it (exact in franky-sim; a real FR3's is its own estimate).
    loop = LoopModel.ideal(TICK)
    _compute: list[float]
    _periods: list[float]
    _sent: list[np.ndarray]
    _missed: int
    _run: int
    _longest_run: int
    _max_rate: np.ndarray
    _rate_limited: int
    _clipped: int
    _stopped: str | None
    _t_read: float
    _dead: bool

    def __init__(
        self,
        robot: Robot,
        host: str,
        *,
        rate_limit: float | None = RATE_LIMIT,
        position_margin: float = POSITION_MARGIN,
        velocity_fraction: float = VELOCITY_FRACTION,
        max_missed: int = MAX_MISSED,
        budget: float = BUDGET,
        move: bool = False,
        move_speed: float = MOVE_SPEED,
        realtime: bool = False,
        interface: Any = None,
    ) -> None:
        self._franka = _pylibfranka() if interface is None else interface
        if robot.n != 7:
            raise ConfigError(
                "--joints",
                robot.n,
                "",
                message=f"a Franka has 7 joints, {robot.name} has {robot.n} "
                f"({', '.join(robot.joint_names)}); select them, e.g. --joints 'fr3_joint[1-7]'",
            )
        if not host or not isinstance(host, str):
            raise ConfigError("host", host, "must be the robot's address")
        self.n = 7
        self.joint_names = list(robot.joint_names)
        self.host = host
        self.rate_limit = None if rate_limit is None else _checks.positive("rate_limit", rate_limit)
        self.position_margin = _checks.nonnegative("position_margin", position_margin)
        fraction = _checks.positive("velocity_fraction", velocity_fraction)
        if fraction > 1.0:
            raise ConfigError("velocity_fraction", fraction, "must be in (0, 1]")
        self.velocity_fraction = fraction
        if isinstance(max_missed, bool) or not isinstance(max_missed, int) or max_missed < 1:
            raise ConfigError("max_missed", max_missed, "must be an integer >= 1")
        self.max_missed = max_missed
        self.budget = _checks.positive("budget", budget)
        self.move = bool(move)
        self.move_speed = _checks.positive("move_speed", move_speed)
        self.realtime = bool(realtime)
        effort = robot.effort_limit
        self._effort = np.where(np.isfinite(effort), effort, np.inf)
        self._lower = robot.lower + self.position_margin
        self._upper = robot.upper - self.position_margin
        self._vmax = robot.velocity_limit * self.velocity_fraction
        # [N·m] per tick, a hair under the limit so that |Δτ|/1 ms never rounds above it
        self._step = np.inf if self.rate_limit is None else self.rate_limit * TICK * (1 - 1e-9)
        self._robot: Any = None
        self._control: Any = None
        self._q = np.zeros(7)
        self._dq = np.zeros(7)
        self._t = 0.0
        self._last = np.zeros(7)  # the last command sent [N·m]
        self._clear_figures()
        zeros = np.zeros(7)  # the cycle's kernels compiled (or loaded) before connecting
        _limit(zeros, self._effort, zeros, 1.0, np.zeros(7), np.empty(7))
        _outside(zeros, zeros, self._lower, self._upper, self._vmax)

    # ------------------------------------------------------------- protocol
    @property
    def q(self) -> np.ndarray:
        return self._q

    @property
    def dq(self) -> np.ndarray:
        return self._dq

    @property
    def t(self) -> float:
        """The robot's clock since :meth:`reset`: the sum of the periods it reported [s]."""
        return self._t

    @property
    def name(self) -> str:
        """``franka HOST``, as messages name the plant."""
        return f"franka {self.host}"

    def read(self) -> np.ndarray:
        """The robot's joint positions now [rad], shape (7,), connecting if need be.

        Raises:
            PlantError: No robot at the host, or it is in an error state.

        """
        self._connect()
        return np.array(self._read_idle().q, dtype=float)

    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        """Connect, check the robot, and bring it to ``q0`` (it cannot be set: it is moved).

        Within ``START_TOLERANCE`` of ``q0`` the run starts where the robot
        is; further, with ``move``, a smooth joint-position motion takes it
        there first, and without ``move`` this refuses. ``dq0`` does not
        apply: the robot starts at rest (the controller sees its velocity).

        Raises:
            PlantError: No robot at the host, it is in an error state, or it is
                away from ``q0`` and ``move`` is off.

        """
        q0 = _checks.vector("q0", q0, 7)
        self.close()
        self._clear_figures()
        self._connect()
        state = self._read_idle()
        q = np.array(state.q, dtype=float)
        j = int(np.argmax(np.abs(q - q0)))
        if abs(q[j] - q0[j]) > START_TOLERANCE:
            if not self.move:
                self.close()
                raise PlantError(
                    self.name,
                    f"the robot is {abs(q[j] - q0[j]):.3f} rad from the reference's start on "
                    f"joint {self.joint_names[j]!r}; let genfuzz move it there (--yes)",
                )
            state = self.move_to(q0)
        self._set_state(state)
        self._t = 0.0
        self._last[:] = 0.0

    def advance(self, tau: np.ndarray, dt: float) -> None:
        """Send ``tau`` [N·m] (clipped to the effort and rate limits) and read the next state.

        ``dt`` is the period the loop assumes; the robot's own period is what
        :attr:`t` adds.

        Raises:
            PlantStop: A guard tripped, ticks were missed, the link was lost or
                the robot is in an error state (the motion is then stopped).

        """
        franka = self._franka
        if self._robot is None:
            raise PlantError(self.name, "not connected: reset() first")
        limited = np.empty(7)
        flags = _limit(tau, self._effort, self._last, self._step, self._max_rate, limited)
        self._clipped += flags & 1
        self._rate_limited += flags >> 1
        control = self._control
        if control is None:  # the motion starts with the first command
            try:
                control = self._control = self._robot.start_torque_control()
                control.readOnce()
            except Exception as exc:  # noqa: BLE001 - pylibfranka's families, one line
                self._lost(exc)
            self._t_read = _time.perf_counter()
        self._last = limited
        self._sent.append(limited)
        command = franka.Torques(limited.tolist())
        t_write = _time.perf_counter()
        self._compute.append(t_write - self._t_read)
        try:
            control.writeOnce(command)
            state, period = control.readOnce()
        except Exception as exc:  # noqa: BLE001
            self._lost(exc)
        self._t_read = _time.perf_counter()
        seconds = period.to_sec()
        self._periods.append(seconds)
        self._t += seconds
        missed = max(int(round(seconds / TICK)) - 1, 0)
        self._missed += missed
        self._run = self._run + missed if missed else 0
        self._longest_run = max(self._longest_run, self._run)
        self._set_state(state)
        if self._run >= self.max_missed:
            self._stop(f"{self._run} consecutive ticks missed (max_missed = {self.max_missed})")
        if _outside(self._q, self._dq, self._lower, self._upper, self._vmax):
            self._guard()

    def close(self) -> None:
        """End the motion and disconnect; safe to call again, and after any failure.

        A running torque motion is ramped down to zero torque at the rate
        limit and finished (``motion_finished``); where that fails (the link
        is gone) the motion is cancelled (``stop``) if the robot still answers.
        """
        control, robot = self._control, self._robot
        self._control = None
        if control is not None:
            try:
                if self._dead:  # nothing would receive the last commands: cancel
                    raise ConnectionError(self._stopped)
                self._finish(control)
            except BaseException:  # a second Ctrl-C, a dead link: cancel instead
                try:
                    robot.stop()
                except Exception:  # noqa: BLE001 - nothing answers: the robot stops itself
                    pass
        del control
        self._robot = None
        del robot

    def report(self) -> dict[str, Any]:
        """The cycle figures of the last run, JSON-able.

        ``compute_ms``: genfuzz's time per cycle, from the state read to the
        command written (percentiles p50, p99, p99.9 and max); ``over_budget``:
        cycles longer than ``budget_ms``; ``period_ms``: the robot's periods;
        ``missed_ticks`` and ``longest_miss_run``: ticks the periods say were
        missed, in all and in a row; ``max_torque_rate``: the largest |Δτ|/1 ms
        sent per joint [N·m/s]; ``rate_limited`` and ``effort_clipped``: the
        cycles where either limit changed the command.
        """
        compute = np.array(self._compute) * 1e3
        periods = np.array(self._periods) * 1e3

        def pct(values: np.ndarray) -> dict[str, float | None]:
            if not values.size:
                return {"p50": None, "p99": None, "p99.9": None, "max": None}
            p50, p99, p999 = np.percentile(values, [50.0, 99.0, 99.9])
            return {
                "p50": float(p50),
                "p99": float(p99),
                "p99.9": float(p999),
                "max": float(values.max()),
            }

        return {
            "kind": "franka",
            "host": self.host,
            "cycles": int(periods.size),
            "robot_time_s": self._t,
            "compute_ms": pct(compute),
            "budget_ms": self.budget * 1e3,
            "over_budget": int(np.count_nonzero(compute > self.budget * 1e3)),
            "period_ms": {
                "min": float(periods.min()) if periods.size else None,
                "max": float(periods.max()) if periods.size else None,
                "mean": float(periods.mean()) if periods.size else None,
            },
            "missed_ticks": self._missed,
            "longest_miss_run": self._longest_run,
            "max_missed": self.max_missed,
            "rate_limit": self.rate_limit,
            "max_torque_rate": self._max_rate.tolist(),
            "rate_limited": self._rate_limited,
            "effort_clipped": self._clipped,
            "stopped": self._stopped,
        }

    def cycles(self) -> dict[str, np.ndarray]:
        """The per-cycle figures of the last run.

        ``compute_s`` and ``period_s`` [s], each (cycles,); ``tau_sent`` [N·m],
        (cycles, 7): the commands sent, after the effort and rate limits.
        """
        return {
            "compute_s": np.array(self._compute),
            "period_s": np.array(self._periods),
            "tau_sent": np.array(self._sent).reshape(-1, 7),
        }

    # ------------------------------------------------------------- the move
    def move_to(self, q_goal: np.ndarray, speed: float | None = None) -> Any:
        """Move to ``q_goal`` [rad] with a smooth libfranka joint-position motion.

        A cosine profile in the robot's clock, every joint arriving together
        with zero velocity and acceleration at both ends, its peak speed
        ``speed`` [rad/s] (``move_speed`` if None) on the joint that moves
        furthest. Returns the state
        at the end.

        Raises:
            PlantError: The goal is outside the guards, the link was lost, or
                the robot refused the motion.

        """
        goal = _checks.vector("q_goal", q_goal, 7)
        outside = np.flatnonzero((goal < self._lower) | (goal > self._upper))
        if outside.size:
            j = int(outside[0])
            raise PlantError(
                self.name,
                f"the start {goal[j]:.3f} rad of joint {self.joint_names[j]!r} is outside its "
                f"guarded range [{self._lower[j]:.3f}, {self._upper[j]:.3f}] rad",
            )
        franka = self._franka
        self._connect()
        start = np.array(self._read_idle().q, dtype=float)
        delta = goal - start
        speed = self.move_speed if speed is None else _checks.positive("speed", speed)
        duration = max(math.pi * float(np.max(np.abs(delta))) / (2.0 * speed), 0.5)
        try:
            control = self._robot.start_joint_position_control(franka.ControllerMode.JointImpedance)
            state, _ = control.readOnce()
            t = 0.0
            while True:  # the profile, then the goal held until the robot is there and at rest
                s = min(t / duration, 1.0)
                command = franka.JointPositions(
                    (start + delta * 0.5 * (1.0 - math.cos(math.pi * s))).tolist()
                )
                q, dq = np.asarray(state.q, dtype=float), np.asarray(state.dq, dtype=float)
                settled = s >= 1.0 and _settled(q - goal, dq)
                if settled or t > duration + SETTLE_S:
                    command.motion_finished = True
                    control.writeOnce(command)
                    break
                control.writeOnce(command)
                state, period = control.readOnce()
                t += period.to_sec()
            del control
            state = self._read_idle()
            q = np.asarray(state.q, dtype=float)
            j = int(np.argmax(np.abs(q - goal)))
            if not settled and abs(q[j] - goal[j]) > START_TOLERANCE:
                raise PlantError(
                    self.name,
                    f"the move to the start did not settle within {SETTLE_S:g} s (joint "
                    f"{self.joint_names[j]!r} {abs(q[j] - goal[j]):.3f} rad away)",
                )
        except BaseException as exc:  # Ctrl-C, SIGTERM, a lost link: the motion is cancelled
            try:
                self._robot.stop()
            except Exception:  # noqa: BLE001
                pass
            if isinstance(exc, (PlantError, KeyboardInterrupt)) or not isinstance(exc, Exception):
                raise
            raise PlantError(self.name, f"the move to the start failed: {_reason(exc)}") from None
        return state

    # ------------------------------------------------------------ internals
    def _connect(self) -> None:
        if self._robot is not None:
            return
        franka = self._franka
        config = franka.RealtimeConfig.kEnforce if self.realtime else franka.RealtimeConfig.kIgnore
        try:
            self._robot = franka.Robot(self.host, config)
        except Exception as exc:  # noqa: BLE001
            reason = _reason(exc)
            if self.realtime and "realtime" in reason.lower():  # libfranka's kEnforce check
                raise PlantError(
                    self.name,
                    f"realtime=1 needs a real-time (PREEMPT_RT) kernel and the right to use "
                    f"it ({reason}); without one, leave realtime out (docs/robots.md)",
                ) from None
            raise PlantError(self.name, f"no robot answers ({reason})") from None

    def _read_idle(self) -> Any:
        """The robot's state outside a motion; refuses a robot in an error state."""
        try:
            state = self._robot.read_once()
        except Exception as exc:  # noqa: BLE001
            self.close()
            raise PlantError(self.name, f"the link was lost ({_reason(exc)})") from None
        errors = _errors(state)
        if errors:
            self.close()
            raise PlantError(
                self.name,
                f"the robot is in an error state ({errors}); clear it (Desk, or "
                "automatic error recovery) and run again",
            )
        return state

    def _set_state(self, state: Any) -> None:
        self._q = np.array(state.q, dtype=float)
        self._dq = np.array(state.dq, dtype=float)

    def _guard(self) -> None:
        """Stop, saying which joint is outside the guards and why."""
        q, dq = self._q, self._dq
        low = np.flatnonzero(q < self._lower)
        high = np.flatnonzero(q > self._upper)
        fast = np.flatnonzero(np.abs(dq) > self._vmax)
        if low.size or high.size:
            j = int((low if low.size else high)[0])
            side, limit = (
                ("lower", self._lower[j] - self.position_margin)
                if low.size
                else ("upper", self._upper[j] + self.position_margin)
            )
            self._stop(
                f"joint {self.joint_names[j]!r} at {q[j]:.4f} rad is within "
                f"{self.position_margin:g} rad of its {side} limit {limit:g} rad"
            )
        if fast.size:
            j = int(fast[0])
            self._stop(
                f"joint {self.joint_names[j]!r} moves at {abs(dq[j]):.3f} rad/s, over "
                f"{self.velocity_fraction:.0%} of its {self._vmax[j] / self.velocity_fraction:g}"
                " rad/s limit"
            )

    def _stop(self, why: str) -> NoReturn:
        self._stopped = why
        raise PlantStop(self.name, why)

    def _lost(self, exc: BaseException) -> NoReturn:
        self._dead = True
        text = _reason(exc)
        if "timeout" in text.lower() or type(exc).__name__ == "NetworkException":
            self._stop(f"the link was lost mid-run ({text})")
        self._stop(f"the robot stopped the motion ({text})")

    def _finish(self, control: Any) -> None:
        """Ramp the torque down at the rate limit, then finish the motion."""
        franka = self._franka
        ticks = (
            0
            if not np.isfinite(self._step)
            else int(np.ceil(np.max(np.abs(self._last)) / self._step))
        )
        last = self._last
        for _ in range(min(ticks, 1000)):
            last = np.clip(np.zeros(7), last - self._step, last + self._step)
            control.writeOnce(franka.Torques(last.tolist()))
            control.readOnce()
        self._last = last
        command = franka.Torques([0.0] * 7)
        command.motion_finished = True
        control.writeOnce(command)

    def _clear_figures(self) -> None:
        self._compute = []  # [s] per cycle, read to write
        self._periods = []  # [s] per cycle, the robot's
        self._sent = []  # [N·m] (7,) per cycle, the command sent
        self._missed = 0
        self._run = 0
        self._longest_run = 0
        self._max_rate = np.zeros(7)
        self._rate_limited = 0
        self._clipped = 0
        self._stopped = None
        self._t_read = 0.0
        self._dead = False


@njit(cache=True)
def _limit(
    tau: np.ndarray,
    effort: np.ndarray,
    last: np.ndarray,
    step: float,
    max_rate: np.ndarray,
    out: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """τ clipped to ±effort, then to last ± step, into ``out``; the rates into ``max_rate``.

    Returns 1 if the effort limit acted, + 2 if the rate limit did.
    """
    flags = 0
    for i in range(tau.shape[0]):
        u = tau[i]
        if u > effort[i]:
            u = effort[i]
            flags |= 1
        elif u < -effort[i]:
            u = -effort[i]
            flags |= 1
        if u > last[i] + step:
            u = last[i] + step
            flags |= 2
        elif u < last[i] - step:
            u = last[i] - step
            flags |= 2
        out[i] = u
        rate = abs(u - last[i]) / TICK
        if rate > max_rate[i]:
            max_rate[i] = rate
    return flags


@njit(cache=True)
def _outside(
    q: np.ndarray, dq: np.ndarray, lower: np.ndarray, upper: np.ndarray, vmax: np.ndarray
) -> bool:  # pragma: no cover - compiled
    """Whether a joint is outside [lower, upper] or faster than vmax."""
    for i in range(q.shape[0]):
        if q[i] < lower[i] or q[i] > upper[i] or abs(dq[i]) > vmax[i]:
            return True
    return False


def _reason(exc: BaseException) -> str:
    """The message of a pylibfranka error, without its ``libfranka:`` prefix."""
    text = str(exc).strip() or type(exc).__name__
    return text.removeprefix("libfranka:").strip()


def _errors(state: Any) -> str:
    """The robot's current errors, comma-separated ('' for none)."""
    errors = getattr(state, "current_errors", None)
    if errors is None or not bool(errors):
        return ""
    text = str(errors).strip().strip("[]").replace('"', "").strip()  # ["a", "b"] → a, b
    return text or "unknown error"
