"""The paper's robust adaptive fuzzy integral sliding-mode controller."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .. import _checks
from ..exceptions import ConfigError
from ..fuzzy import FuzzySystem, RuleBase, TriangularPartition
from ..reference import Reference
from ..robot import Robot
from .controller import Controller, TrackingError

#: Adaptive laws for M̂ (docs/deviations.md, D1).
M_LAWS = ("gradient", "printed", "printed-tau")

#: A prior on the consequents: rule centres (k, d) → values (k, n_out).
Prior = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class AFISMCGains:
    r"""Gains of :class:`AdaptiveFuzzyISMC`, validated at construction.

    Per-joint entries accept a scalar (broadcast to every joint) or an array
    of shape (n,); :meth:`for_joints` broadcasts them.

    Attributes:
        c: Sliding-surface slope c_i > 0 [1/s] (13).
        k: Sliding-surface integral gain k_i > 0 [1/s²] (13).
        phi: Boundary-layer width Φ_i > 0 [rad/s] (39).
        eta: Reaching margin η_i >= 0 [rad/s²] (15).
        gamma_f: Learning rate γ_f > 0 of F̂ (26).
        gamma_m: Learning rate γ_m > 0 of M̂ (27).
        gamma_rho: Learning rate γ_ρ > 0 of the bound ρ (28).
        rho0: Initial bound ρ_i(0) >= 0 [rad/s²].
        rho_deadzone: Dead zone δ >= 0 of the ρ law [rad/s]: ρ̇_i = γ_ρ
            max(|s_i| − δ, 0) (0: the paper's (28); docs/deviations.md D8).
        phi_sampling: κ >= 0: widen the boundary layer at each step to
            Φ_i' = max(Φ_i, (ρ_i + η_i) dt / κ), so that the sampled robust
            gain inside it stays at most κ/dt (0: the paper's fixed Φ;
            docs/deviations.md D10).
        rho_max: Upper bound on ρ_i [rad/s²] (projection; inf for the
            paper's unbounded law, docs/deviations.md D6).
        bound_f: Consequent bound M_f > 0 of F̂ [rad/s²] (46).
        bound_m: Consequent bound M_m > 0 of M̂ [kg·m²] (47).
        projection: ``"rule"`` (|θ| ≤ M per consequent) or ``"ball"``
            (the paper's ‖θ‖ ≤ M per system), docs/deviations.md D5.
        m_law: ``"gradient"`` (genfuzz's, converges), ``"printed"`` or
            ``"printed-tau"`` (the paper's literal variants, kept to show
            they fail), docs/deviations.md D1.

    """

    c: Any = 1.0
    k: Any = 0.5
    phi: Any = 0.1
    eta: Any = 0.01
    gamma_f: float = 50.0
    gamma_m: float = 0.5
    gamma_rho: float = 0.1
    rho0: Any = 0.2
    rho_deadzone: float = 0.0
    rho_max: float = float("inf")
    phi_sampling: float = 0.0
    bound_f: float = 40.0
    bound_m: float = 80.0
    projection: str = "rule"
    m_law: str = "gradient"

    def __post_init__(self) -> None:
        for name in ("c", "k", "phi"):
            object.__setattr__(self, name, _positive_entries(name, getattr(self, name)))
        for name in ("eta", "rho0"):
            object.__setattr__(self, name, _nonnegative_entries(name, getattr(self, name)))
        for name in ("gamma_f", "gamma_m", "gamma_rho", "bound_f", "bound_m"):
            object.__setattr__(self, name, _checks.positive(name, getattr(self, name)))
        object.__setattr__(
            self, "rho_deadzone", _checks.nonnegative("rho_deadzone", self.rho_deadzone)
        )
        object.__setattr__(
            self, "phi_sampling", _checks.nonnegative("phi_sampling", self.phi_sampling)
        )
        rho_max = float(self.rho_max)
        if not rho_max > 0 or np.isnan(rho_max):
            raise ConfigError("rho_max", self.rho_max, "must be > 0 (inf for no bound)")
        object.__setattr__(self, "rho_max", rho_max)
        _checks.choice("projection", self.projection, ("rule", "ball"))
        _checks.choice("m_law", self.m_law, M_LAWS)

    def for_joints(self, n: int) -> AFISMCGains:
        """These gains with every per-joint entry an array of shape (n,)."""
        per_joint: dict[str, Any] = {
            name: _checks.vector(name, getattr(self, name), n)
            for name in ("c", "k", "phi", "eta", "rho0")
        }
        return replace(self, **per_joint)

    def replace(self, **changes: Any) -> AFISMCGains:
        """A copy with ``changes`` applied (validated again)."""
        unknown = sorted(set(changes) - set(self.__dataclass_fields__))
        if unknown:
            raise ConfigError(
                "gain",
                unknown[0],
                "is unknown",
                message=f"unknown gain {unknown[0]!r}; gains: "
                + ", ".join(self.__dataclass_fields__),
            )
        return replace(self, **changes)


@dataclass(frozen=True)
class Universes:
    """Universes of discourse of the fuzzy inputs, per joint.

    Attributes:
        q_lower: Lower end for each q_i [rad], shape (n,).
        q_upper: Upper end for each q_i [rad], shape (n,).
        dq_lower: Lower end for each q̇_i [rad/s], shape (n,).
        dq_upper: Upper end for each q̇_i [rad/s], shape (n,).
        sets: Triangular sets per input (3: NEGATIVE, ZERO, POSITIVE).

    """

    q_lower: np.ndarray
    q_upper: np.ndarray
    dq_lower: np.ndarray
    dq_upper: np.ndarray
    sets: int = 3
    n: int = field(init=False)

    def __post_init__(self) -> None:
        q_lower = _checks.vector("q_lower", np.atleast_1d(self.q_lower))
        n = q_lower.shape[0]
        object.__setattr__(self, "q_lower", q_lower)
        for name in ("q_upper", "dq_lower", "dq_upper"):
            object.__setattr__(self, name, _checks.vector(name, getattr(self, name), n))
        object.__setattr__(self, "n", n)
        # Construct once so that bad universes fail here, with the partition's message.
        self.f_rule_base()

    @classmethod
    def symmetric(cls, n: int, q: Any, dq: Any, sets: int = 3) -> Universes:
        """Universes [−q_i, q_i] and [−dq_i, dq_i]."""
        qh = _checks.positive_vector("q half-width", q, n)
        dqh = _checks.positive_vector("dq half-width", dq, n)
        return cls(-qh, qh, -dqh, dqh, sets)

    def q_partitions(self) -> tuple[TriangularPartition, ...]:
        """Partitions of q_1 … q_n."""
        return tuple(
            TriangularPartition(lo, hi, self.sets) for lo, hi in zip(self.q_lower, self.q_upper)
        )

    def dq_partitions(self) -> tuple[TriangularPartition, ...]:
        """Partitions of q̇_1 … q̇_n."""
        return tuple(
            TriangularPartition(lo, hi, self.sets) for lo, hi in zip(self.dq_lower, self.dq_upper)
        )

    def f_rule_base(self) -> RuleBase:
        """Rule base of each f̂_i over (q, q̇): sets^(2n) rules."""
        return RuleBase(self.q_partitions() + self.dq_partitions())

    def m_rule_base(self) -> RuleBase:
        """Rule base of each m̂_ij over q: sets^n rules."""
        return RuleBase(self.q_partitions())


class AdaptiveFuzzyISMC(Controller):
    r"""Robust adaptive fuzzy tracking control with an integral sliding surface.

    Sliding surface (13) and auxiliary input (15), (39):

    .. math::

        s_i = c_i e_i + \dot e_i + k_i \int_0^t e_i\,dt, \qquad
        v'_i = \ddot q_{d,i} - c_i \dot e_i - k_i e_i - (\rho_i + \eta_i)\,
               \operatorname{sat}(s_i / \Phi_i)

    Control law (23), with the fuzzy estimates F̂ ≈ F = −M⁻¹(Cq̇ + G) (24)
    and M̂ ≈ M (25):

    .. math::

        a = -\hat F(q, \dot q) + v', \qquad \tau = \hat M(q)\, a

    Adaptive laws (26), (28), and genfuzz's M̂ law (docs/deviations.md D1),
    each followed by the projection (46)–(49):

    .. math::

        \dot\theta_{f_i} = \gamma_f s_i \xi(q, \dot q), \qquad
        \dot\theta_{m_{ij}} = -\gamma_m s_i a_j \xi(q), \qquad
        \dot\rho_i = \gamma_\rho |s_i|

    The controller sees only q, q̇ and the reference; F̂ is n systems over the
    2n inputs (q, q̇), M̂ is n × n systems over q, each input partitioned by
    :class:`Universes`. Only the 2^(2n) and 2^n rules that fire are
    evaluated and adapted.

    Args:
        n: Number of joints.
        gains: Gains and bounds; :class:`AFISMCGains` defaults if None.
        universes: Input universes; ±π/2 rad and ±π/2 rad/s if None.
        f_prior: Initial F̂ consequents at rule centres (k, 2n) → (k, n);
            zero ("no prior knowledge") if None.
        m_prior: Initial M̂ consequents at rule centres (k, n) → (k, n·n),
            row-major; zero if None.
        name: Name in tables and files.
        fast: Step with the compiled kernel (numba); False for the plain
            numpy reference :meth:`compute_reference` (same numbers to 1e-12).

    """

    name = "afismc"

    def __init__(
        self,
        n: int,
        gains: AFISMCGains | None = None,
        universes: Universes | None = None,
        *,
        f_prior: Prior | None = None,
        m_prior: Prior | None = None,
        name: str | None = None,
        fast: bool = True,
    ) -> None:
        super().__init__(n)
        self.gains = (gains or AFISMCGains()).for_joints(self.n)
        self.universes = universes or Universes.symmetric(self.n, np.pi / 2, np.pi / 2)
        if self.universes.n != self.n:
            raise ConfigError("universes", self.universes.n, f"must cover {self.n} joints")
        if name is not None:
            self.name = name
        g = self.gains
        f_rules = self.universes.f_rule_base()
        m_rules = self.universes.m_rule_base()
        self.f_hat = FuzzySystem(
            f_rules, self.n, g.bound_f, g.projection, _at_centres(f_rules, f_prior)
        )
        self.m_hat = FuzzySystem(
            m_rules, self.n * self.n, g.bound_m, g.projection, _at_centres(m_rules, m_prior)
        )
        # Per-step constants, as plain arrays for the hot path.
        self._c = np.asarray(g.c)
        self._k = np.asarray(g.k)
        self._phi = np.asarray(g.phi)
        self._eta = np.asarray(g.eta)
        self._x = np.empty(2 * self.n)
        self.fast = bool(fast)
        self._gains = np.array([g.c, g.k, g.phi, g.eta], dtype=float)  # (4, n)
        self._scalars = np.array(
            [g.gamma_f, g.gamma_m, g.gamma_rho, g.rho_max, g.rho_deadzone, g.phi_sampling]
        )
        self._m_law = M_LAWS.index(g.m_law)
        self._s, self._a, self._tau = np.empty(self.n), np.empty(self.n), np.empty(self.n)
        self.reset()

    @classmethod
    def for_robot(
        cls,
        robot: Robot,
        reference: Reference | None = None,
        duration: float = 2.0 * np.pi,
        *,
        prior: bool = False,
        sets: int = 3,
        universes: Universes | None = None,
        name: str | None = None,
        **gain_overrides: Any,
    ) -> AdaptiveFuzzyISMC:
        """The controller sized for ``robot`` tracking ``reference``.

        Universes cover the reference over ``duration`` with a margin,
        clipped to the limits; bounds and learning rates scale with the
        nominal model (:mod:`genfuzz.controllers.design` gives each rule).
        The URDF is used only here, to size things, and, with ``prior``, to
        initialise each consequent at its rule centre when the rule first
        fires (F̂ from −M⁻¹(Cq̇ + G), M̂ from M); at run time the controller
        still sees only q, q̇ and the reference.

        Args:
            robot: The nominal model.
            reference: What the arm will track; ±0.5 rad around home if None.
            duration: Time span of ``reference`` to cover [s].
            prior: Initialise the consequents from the nominal model.
            sets: Triangular sets per input.
            universes: Use these instead of deriving them.
            name: Name in tables; ``"afismc-prior"`` / ``"afismc"``.
            **gain_overrides: Changes to the derived :class:`AFISMCGains`.

        """
        from . import design

        universes = universes or design.universes_for(robot, reference, duration, sets)
        gains = design.gains_for(robot, universes)
        if gain_overrides:
            gains = gains.replace(**gain_overrides)
        f_prior = m_prior = None
        if prior:
            f_prior, m_prior = design.model_priors(robot)
        return cls(
            robot.n,
            gains,
            universes,
            f_prior=f_prior,
            m_prior=m_prior,
            name=name or ("afismc-prior" if prior else "afismc"),
        )

    def reset(self) -> None:
        """Zero ∫e, consequents back to the prior (or 0), ρ back to ρ(0)."""
        super().reset()
        self.f_hat.reset()
        self.m_hat.reset()
        self.rho = np.array(self.gains.rho0, dtype=float)
        self.s = np.zeros(self.n)
        self.last_a = np.zeros(self.n)

    def compute(
        self, q: np.ndarray, dq: np.ndarray, ddq_des: np.ndarray, err: TrackingError, dt: float
    ) -> np.ndarray:
        """The law (13), (39), (23) and the adaptive laws (26)–(28).

        With ``fast`` the compiled kernel (``controllers/_kernels.py``), else
        :meth:`compute_reference`; both compute the same numbers.
        """
        if not self.fast:
            return self.compute_reference(q, dq, ddq_des, err, dt)
        from . import _kernels

        status = _kernels.F_NEW
        while status > 0:
            status = _kernels.afismc_step(
                q, dq, ddq_des, err.e, err.de, err.ie, self._gains, self.rho, self._scalars,
                self._m_law, dt, self._x, self.f_hat.kernel_state(), self.m_hat.kernel_state(),
                self._s, self._a, self._tau,
            )  # fmt: skip
            if status == _kernels.F_NEW:
                self.f_hat.prepare(self._x)  # creates (and initialises) the new rules
            elif status == _kernels.M_NEW:
                self.m_hat.prepare(self._x[: self.n])
        if status < 0:  # not finite: the reference path raises what it raises
            return self.compute_reference(q, dq, ddq_des, err, dt)
        self.s = self._s.copy()
        self.last_a = self._a.copy()
        return self._tau.copy()

    def compute_reference(
        self, q: np.ndarray, dq: np.ndarray, ddq_des: np.ndarray, err: TrackingError, dt: float
    ) -> np.ndarray:
        """The law in plain numpy, through the :class:`FuzzySystem` API (the reference)."""
        g, n = self.gains, self.n
        s = self._c * err.e + err.de + self._k * err.ie  # (13), (n,) [rad/s]
        phi = self._phi
        if g.phi_sampling > 0.0:  # Φ widened so that the layer's gain (ρ + η)/Φ ≤ κ/dt
            phi = np.maximum(phi, (self.rho + self._eta) * dt / g.phi_sampling)
        sat = np.clip(s / phi, -1.0, 1.0)
        v = ddq_des - self._c * err.de - self._k * err.e - (self.rho + self._eta) * sat  # (39)

        x = self._x
        x[:n] = q
        x[n:] = dq
        f_act = self.f_hat.activate(x)
        m_act = self.m_hat.activate(q)
        f_hat = self.f_hat.output(f_act)  # F̂(q, q̇), (n,) [rad/s²]
        m_hat = self.m_hat.output(m_act).reshape(n, n)  # M̂(q), (n, n) [kg·m²]
        a = v - f_hat  # (n,) [rad/s²]
        tau = m_hat @ a  # (23), (n,) [N·m]

        # Adaptive laws (26)–(28), explicit Euler over dt, then projection (46)–(49).
        self.f_hat.adapt(f_act, g.gamma_f * s, dt)
        if g.m_law == "gradient":
            m_gain = -g.gamma_m * np.outer(s, a)
        elif g.m_law == "printed":
            m_gain = g.gamma_m * np.outer(s, a)
        else:  # "printed-tau": u_j = τ_j as in (27) read literally
            m_gain = g.gamma_m * np.outer(s, tau)
        self.m_hat.adapt(m_act, m_gain.ravel(), dt)
        growth = np.abs(s) if g.rho_deadzone == 0.0 else np.maximum(np.abs(s) - g.rho_deadzone, 0.0)
        self.rho = np.minimum(self.rho + dt * g.gamma_rho * growth, g.rho_max)  # (28)
        self.s = s
        self.last_a = a
        return tau

    def telemetry(self) -> dict[str, np.ndarray]:
        """S (n,), ρ (n,), ‖θ_f_i‖ (n,), ‖θ_m_ij‖ (n·n,) after the last step."""
        return {
            "s": self.s.copy(),
            "rho": self.rho.copy(),
            "theta_f_norm": self.f_hat.table.norms(),
            "theta_m_norm": self.m_hat.table.norms(),
        }


def _at_centres(rules: RuleBase, prior: Prior | None) -> Callable[[np.ndarray], np.ndarray] | None:
    if prior is None:
        return None
    return lambda ids: prior(rules.centres(ids))


def _positive_entries(name: str, value: Any) -> Any:
    arr = _checks.positive_vector(name, np.atleast_1d(value))
    return float(arr[0]) if np.ndim(value) == 0 else arr


def _nonnegative_entries(name: str, value: Any) -> Any:
    arr = _checks.nonnegative_vector(name, np.atleast_1d(value))
    return float(arr[0]) if np.ndim(value) == 0 else arr
