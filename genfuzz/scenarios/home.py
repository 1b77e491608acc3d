"""A home the arm can hold: where the default scenario's sinusoids sit on any URDF.

A named home (the catalogue's, or ``Robot.from_urdf(home=...)``) is kept as
given. Otherwise (a URDF given by path, a ``Robot`` built without one) the
home is chosen by the rule of docs/design.md ("A home the arm can hold"):

- the **load** of a home is the worst joint's share of its effort limit that
  gravity and the default payload (its mass at its site, picked up and held)
  need along the default reference around that home (sinusoids of the
  amplitudes ``arm_amplitude`` gives there, the
  ramp included);
- the neutral configuration is the home if its load is at most
  :data:`SAFE_SHARE`;
- else the home is the configuration of least load that a deterministic
  coarse-to-fine coordinate search finds (from the neutral pose, then from
  the middle of the limits; within the joint limits less a margin for the
  reference's amplitude; on a smooth p-mean of the shares);
- where that load is above :data:`SAFE_SHARE`, the payload shrinks to the
  largest mass (by 0.01 kg) that the best home of the arm alone holds; where
  the arm cannot hold even itself, :func:`choose_home` says so and the
  default scenario refuses (:class:`~genfuzz.exceptions.RobotError`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import RobotError
from ..robot import Robot

#: Largest share of any effort limit that gravity and the payload may need
#: along the default reference (docs/design.md, "A home the arm can hold").
SAFE_SHARE = 0.7
#: Values per joint and level of the search, and its levels.
GRID, LEVELS = 9, 5
#: Change of any share below which a joint moves no load and leaves the search.
SCREEN = 1e-3
#: Evaluations of the objective the whole search may take, times the joint
#: count (an n-joint arm gets BUDGET / n: 2000 on 7 joints, 140 on 100).
BUDGET = 14000
#: Samples of one period of the reference in the search's objective.
SEARCH_SAMPLES = 8
#: Samples of the ramp and one period in the load that decides (:func:`load`).
CHECK_SAMPLES = 256
#: Exponent of the p-mean the search minimises (a smooth worst share).
P_MEAN = 8.0
#: Weight of the pull towards the neutral pose (leaves joints that carry no
#: load where they were) per rad² of distance over π².
PULL = 1e-3
#: Largest margin kept from each limit [rad or m], and its share of the range.
MARGIN, MARGIN_SHARE = 1.25, 0.25


@dataclass(frozen=True)
class Home:
    """The home of the default scenario and what holding it costs.

    Attributes:
        q: Home configuration [rad or m], shape (n,).
        source: ``"named"`` (kept as given), ``"neutral"`` or ``"searched"``.
        load: Worst joint's share of its effort limit that gravity and the
            payload need along the reference (:func:`load`), ≥ 0.
        joint: Index of that joint.
        payload_mass: Mass of the payload the load includes [kg].
        full_mass: The payload rule's mass [kg] (larger where it shrank).
        neutral_load: The neutral configuration's load (searched homes), else nan.

    """

    q: np.ndarray
    source: str
    load: float
    joint: int
    payload_mass: float
    full_mass: float
    neutral_load: float = float("nan")

    @property
    def holds(self) -> bool:
        """Whether the load is within :data:`SAFE_SHARE`."""
        return self.load <= SAFE_SHARE

    @property
    def refused(self) -> bool:
        """Whether the default scenario refuses it: a chosen home that does not hold.

        A named home is kept whatever its load (the catalogue's TIAGo needs
        0.93 of arm_3's limit and tracks).
        """
        return self.source != "named" and not self.holds

    def describe(self, robot: Robot) -> str:
        """One line: which home, and the share of the limits it needs."""
        if self.source == "searched":
            values = ", ".join(f"{v:.2f}" for v in self.q)
            what = f"searched (the neutral one needs {100 * self.neutral_load:.0f} %): [{values}]"
        else:
            what = {"named": "named", "neutral": "neutral (0, or mid-range)"}[self.source]
        payload = f"the {self.payload_mass:.2f} kg payload"
        if self.payload_mass < self.full_mass:
            payload = (
                f"a {self.payload_mass:.2f} kg payload (shrunk from {self.full_mass:.2f} kg: "
                f"no home holds it within {100 * SAFE_SHARE:.0f} % of the effort limits)"
            )
        return (
            f"home {what}: gravity and {payload} need up to {100 * self.load:.0f} % of the "
            f"effort limit of joint {robot.joint_names[self.joint]!r} along the reference"
        )


def payload_mass(robot: Robot) -> float:
    """The default payload's mass [kg]: the payload rule's share of the arm's mass."""
    from .named import PAYLOAD_FRACTION

    return round(PAYLOAD_FRACTION * robot.arm_mass(), 2)


def loaded(robot: Robot, mass: float) -> Robot:
    """A copy of ``robot`` carrying ``mass`` [kg] at its payload site."""
    out = robot.copy()
    if mass > 0.0:
        joint, point = robot.payload_site()
        out.add_point_mass(joint, mass, point)
    return out


def load(robot: Robot, home: np.ndarray, mass: float) -> np.ndarray:
    """Share of each effort limit that gravity and ``mass`` need along the reference.

    The default reference around ``home`` (:func:`~genfuzz.scenarios.named.arm_reference`)
    over its ramp and one period, :data:`CHECK_SAMPLES` samples, the payload
    of ``mass`` [kg] at :meth:`Robot.payload_site` throughout.

    Returns:
        max_t |G(q_d(t))|_i / τ_max,i per joint, shape (n,); 0 where a joint
        has no effort limit.

    """
    return _load(robot, home, loaded(robot, mass))


def choose_home(robot: Robot) -> Home:
    """The home of ``robot``'s default scenario (the module docstring's rule).

    Deterministic; 0.2–0.4 s on a 7-joint arm (TIAGo's, which needs the
    search); bounded on any robot by :data:`BUDGET`.
    """
    full = payload_mass(robot)
    carrying = loaded(robot, full)
    if robot.home_named:
        return _home(robot, robot.home, "named", carrying, full, full)
    neutral = robot.neutral()
    first = _home(robot, neutral, "neutral", carrying, full, full)
    if first.holds:
        return first
    budget = [BUDGET // robot.n]  # evaluations left, shared by every descent
    best = _searched(robot, carrying, full, full, first.load, budget)
    if best.holds or full <= 0.0:
        return best
    bare = _searched(robot, robot, 0.0, full, first.load, budget)
    if not bare.holds:
        return bare
    # G is linear in the payload's mass: at the bare home, the largest mass that holds.
    unit = _gravity_along(robot, bare.q, loaded(robot, 1.0))
    own = _gravity_along(robot, bare.q, robot)
    masses = np.arange(int(round(100 * full)) + 1) / 100.0  # [kg], by 0.01 kg
    shares = np.array([np.max(np.abs(own + m * (unit - own))) for m in masses])
    mass = float(masses[np.flatnonzero(shares <= SAFE_SHARE)[-1]])
    return _home(robot, bare.q, "searched", loaded(robot, mass), mass, full, first.load)


def refusal(robot: Robot, home: Home) -> RobotError:
    """The one-line refusal of an arm that cannot hold itself at any home."""
    joint = robot.joint_names[home.joint]
    return RobotError(
        robot.urdf if robot.urdf is not None else robot.name,
        f"no home within the joint limits holds the arm within {100 * SAFE_SHARE:.0f} % of its "
        f"effort limits: without payload its gravity needs {100 * home.load:.0f} % of the limit "
        f"of joint {joint!r} at best; give a home or a reference (--reference)",
    )


def _load(robot: Robot, home: np.ndarray, model: Robot) -> np.ndarray:
    """:func:`load` with ``model``, the robot already carrying the payload."""
    return np.max(np.abs(_gravity_along(robot, home, model)), axis=0)


def _gravity_along(robot: Robot, home: np.ndarray, model: Robot) -> np.ndarray:
    """G/τ_max of ``model`` along the reference around ``home`` (:func:`load`), (samples, n)."""
    from .named import OMEGA, RAMP, arm_reference

    reference = arm_reference(robot, home=home)
    times = np.linspace(0.0, RAMP + 2.0 * np.pi / OMEGA, CHECK_SAMPLES)
    return np.array([model.gravity(reference(float(t)).q) for t in times]) / robot.effort_limit


def _home(
    robot: Robot,
    q: np.ndarray,
    source: str,
    model: Robot,
    mass: float,
    full: float,
    neutral: float = np.nan,
) -> Home:
    share = _load(robot, q, model)
    worst = int(np.argmax(share))
    return Home(np.array(q, dtype=float), source, float(share[worst]), worst, mass, full, neutral)


def _searched(
    robot: Robot, model: Robot, mass: float, full: float, neutral_load: float, budget: list[int]
) -> Home:
    """The least-load home a coarse-to-fine coordinate search finds within the box.

    ``model`` is the robot carrying ``mass`` [kg]. The box is the joint
    limits less :data:`MARGIN` (at most :data:`MARGIN_SHARE` of the range)
    on each side, ±π around neutral where a joint has none. From the neutral
    pose (clipped into the box), then from the box's centre if the first
    does not hold: each joint in turn takes the best of :data:`GRID` values
    across its window, two sweeps a level; the window halves at each of
    :data:`LEVELS` levels (level 0 spans the box, one sweep). A joint that
    moves no load (:data:`SCREEN`) leaves the search; at most
    ``budget`` evaluations (what is left of :data:`BUDGET`). Numpy only: no BLAS thread pool to
    wait for on a loaded machine.
    """
    neutral = robot.neutral()
    lower = np.where(np.isfinite(robot.lower), robot.lower, neutral - np.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, neutral + np.pi)
    margin = np.minimum(MARGIN, MARGIN_SHARE * (upper - lower))
    lo, hi = lower + margin, upper - margin
    objective = _Objective(robot, model, neutral)
    best: Home | None = None
    for start in (np.clip(neutral, lo, hi), 0.5 * (lo + hi)):
        x = _descend(objective, start, lo, hi, budget)
        home = _home(robot, x, "searched", model, mass, full, neutral_load)
        if best is None or home.load < best.load:
            best = home
        if best.holds:
            break
    assert best is not None
    return best


def _descend(
    objective: _Objective, start: np.ndarray, lo: np.ndarray, hi: np.ndarray, budget: list[int]
) -> np.ndarray:
    """Coordinate search from ``start`` in the box [lo, hi] (:func:`_searched`)."""
    x = start.copy()
    value = objective(x)
    movable = [int(i) for i in np.flatnonzero(hi > lo)]
    active = [i for i in movable if objective.moves_load(x, i, lo[i], hi[i])]
    for level in range(LEVELS):
        half = 0.5 * (hi - lo) / 2.0**level
        for _ in range(1 if level == 0 else 2):
            for i in list(active):
                if budget[0] < GRID:
                    return x
                centre = 0.5 * (lo[i] + hi[i]) if level == 0 else x[i]
                values = np.linspace(centre - half[i], centre + half[i], GRID)
                values = np.clip(values, lo[i], hi[i])
                trials = [np.concatenate((x[:i], [v], x[i + 1 :])) for v in values]
                scores = [objective(t) for t in trials]
                budget[0] -= GRID
                k = int(np.argmin(scores))
                if scores[k] < value:
                    x, value = trials[k], scores[k]
                if level == 0 and max(scores) - min(scores) < SCREEN:
                    active.remove(i)  # moves no load along the sweep
    return x


class _Objective:
    """The search's objective: a p-mean of the shares along one period, and a pull.

    f(h) = (mean_k,i |G_i(q_k)/τ_max,i|^p)^(1/p) + PULL |h − q_neutral|²/π², with
    q_k = h + A(h) sin(θ_k + φ) the default reference at :data:`SEARCH_SAMPLES`
    phases θ_k, G the gravity of the arm with the payload.
    """

    def __init__(self, robot: Robot, model: Robot, neutral: np.ndarray) -> None:
        from .named import OMEGA

        n = robot.n
        self.model, self.neutral = model, neutral
        self.scale = 1.0 / robot.effort_limit  # 0 where a joint has no limit
        self.lower, self.upper = robot.lower, robot.upper
        self.velocity = robot.velocity_limit
        self.omega = OMEGA
        phase = 2.0 * np.pi * np.arange(n) / n
        theta = 2.0 * np.pi * np.arange(SEARCH_SAMPLES) / SEARCH_SAMPLES
        self.sines = np.sin(theta[:, None] + phase[None, :])  # (K, n)

    def __call__(self, h: np.ndarray) -> float:
        from .named import amplitude_within

        amplitude = amplitude_within(self.lower, self.upper, self.velocity, h, self.omega)
        sweep = h + amplitude * self.sines
        g = np.abs(np.array([self.model.gravity(q) for q in sweep]) * self.scale)
        offset = h - self.neutral
        pull = PULL * float(np.sum(offset * offset)) / np.pi**2
        top = float(np.max(g))
        if top == 0.0:
            return pull
        return top * float(np.mean((g / top) ** P_MEAN)) ** (1.0 / P_MEAN) + pull

    def moves_load(self, x: np.ndarray, i: int, lo: float, hi: float) -> bool:
        """Whether moving joint ``i`` from ``x`` to either end of [lo, hi] changes a share."""
        here = self.model.gravity(x)
        for v in (lo, hi):
            there = self.model.gravity(np.concatenate((x[:i], [v], x[i + 1 :])))
            if float(np.max(np.abs(there - here) * self.scale)) >= SCREEN:
                return True
        return False
