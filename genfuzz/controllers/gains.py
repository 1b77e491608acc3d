"""Gains and input universes of :class:`~genfuzz.controllers.AdaptiveFuzzyISMC`."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .. import _checks
from ..exceptions import ConfigError
from ..fuzzy import RuleBase, TriangularPartition

#: Adaptive laws for M̂ (docs/deviations.md, D1).
M_LAWS = ("gradient", "printed", "printed-tau")


@dataclass(frozen=True)
class AFISMCGains:
    r"""Gains of :class:`AdaptiveFuzzyISMC`, validated at construction.

    Per-joint entries accept a scalar (broadcast to every joint) or an array
    of shape (n,), the entries of M̂ (``gamma_m``, ``bound_m``) a scalar or
    an array of shape (n, n); :meth:`for_joints` broadcasts them.

    Attributes:
        c: Sliding-surface slope c_i > 0 [1/s] (13).
        k: Sliding-surface integral gain k_i > 0 [1/s²] (13).
        phi: Boundary-layer width Φ_i > 0 [rad/s] (39).
        eta: Reaching margin η_i >= 0 [rad/s²] (15).
        gamma_f: Learning rate γ_f,i > 0 of f̂_i (26), per joint.
        gamma_m: Learning rate γ_m,ij > 0 of m̂_ij (27), per entry.
        gamma_rho: Learning rate γ_ρ > 0 of the bound ρ (28).
        rho0: Initial bound ρ_i(0) >= 0 [rad/s²].
        rho_deadzone: Dead zone δ >= 0 of the ρ law [rad/s]: ρ̇_i = γ_ρ
            max(|s_i| − δ, 0) (0: the paper's (28); docs/deviations.md D8).
        phi_sampling: κ_i >= 0, per joint: widen the boundary layer at each step to
            Φ_i' = max(Φ_i, (ρ_i + η_i) dt / κ), so that the sampled robust
            gain inside it stays at most κ/dt (0: the paper's fixed Φ;
            docs/deviations.md D10).
        layer_inertia: b_i >= 0 [kg·m²], per joint: where b_i > 0, κ_i is
            also at most b_i / m̂_ii(q) at each step, so the layer's gain in
            torque, κ m̂_ii / dt, stays at most b_i / dt however far M̂'s box
            lets m̂_ii go (0: κ_i alone; docs/deviations.md D15).
        ring_decay: δ_r in [0, 1): where s_i alternates from one sample to the
            next beyond Φ_i (the sampled layer rings), joint i's κ is
            multiplied by 1 − δ_r each step, for good, down to a tenth
            (0: off; docs/deviations.md D18).
        learning_lag: h_i >= 0 [s], per joint: T coupling_i, the loop's lag T
            times how far (M⁻¹)_ii exceeds 1/M_ii; where h_i > 0, row i of M̂'s
            law is slowed at each step so that its loop with the arm,
            ω_i² = (coupling_i / m̂_ii) Σ_j γ_m,ij a_j², keeps ω_i² T ≤ 2 K_i,
            K_i the layer's gain (0: off; docs/deviations.md D24).
        noisy_rate: σ_i in (0, 1], per joint: once the q̇_i seen is not the
            derivative of q_i (a loop the design was not told of, D20), row i
            of M̂'s law is scaled by σ_i (D17's cap at the unknown loop's lag;
            1: none; D24).
        noisy_lag: h'_i >= 0 [s], per joint: ``learning_lag`` from then on,
            where larger (D24).
        rho_max: Upper bound on ρ_i [rad/s²], per joint (projection; inf for
            the paper's unbounded law, docs/deviations.md D6).
        bound_f: Consequent bound M_f,i > 0 of f̂_i [rad/s²] (46), per joint.
        bound_m: Consequent bound M_m,ij > 0 of m̂_ij [kg·m²] (47), per entry.
        m_floor: Lower end L_i of the box of m̂_ii's diagonal consequents
            [kg·m²], per joint (box projection only; 0: the paper's symmetric
            box, −M_m,ii). Without a nominal model L_i >= 0: M̂'s diagonal
            then starts at L_i and never falls below it, so the sign of the
            input gain is kept (docs/deviations.md D12). With one
            (``afismc-prior``) L_i < 0 bounds the residual from below, while
            M_m,ii above it leaves room for a drive nobody states (D23).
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
    gamma_f: Any = 50.0
    gamma_m: Any = 0.5
    gamma_rho: float = 0.1
    rho0: Any = 0.2
    rho_deadzone: float = 0.0
    rho_max: Any = float("inf")
    phi_sampling: Any = 0.0
    layer_inertia: Any = 0.0
    ring_decay: float = 0.0
    learning_lag: Any = 0.0
    noisy_rate: Any = 1.0
    noisy_lag: Any = 0.0
    bound_f: Any = 40.0
    bound_m: Any = 80.0
    m_floor: Any = 0.0
    projection: str = "rule"
    m_law: str = "gradient"

    def __post_init__(self) -> None:
        for name in ("c", "k", "phi"):
            object.__setattr__(self, name, _positive_entries(name, getattr(self, name)))
        for name in ("eta", "rho0"):
            object.__setattr__(self, name, _nonnegative_entries(name, getattr(self, name)))
        object.__setattr__(self, "m_floor", _real_entries("m_floor", self.m_floor))
        for name in ("gamma_f", "gamma_m", "bound_f", "bound_m"):
            object.__setattr__(self, name, _positive_entries(name, getattr(self, name)))
        gamma_rho = _checks.positive("gamma_rho", self.gamma_rho)
        object.__setattr__(self, "gamma_rho", _at_most("gamma_rho", self.gamma_rho, gamma_rho))
        decay = _checks.nonnegative("ring_decay", self.ring_decay)
        if decay >= 1.0:
            raise ConfigError("ring_decay", self.ring_decay, "must be < 1")
        object.__setattr__(self, "ring_decay", decay)
        object.__setattr__(
            self, "rho_deadzone", _checks.nonnegative("rho_deadzone", self.rho_deadzone)
        )
        for name in ("phi_sampling", "layer_inertia", "learning_lag", "noisy_lag"):
            object.__setattr__(self, name, _nonnegative_entries(name, getattr(self, name)))
        rate = _positive_entries("noisy_rate", self.noisy_rate)
        if np.any(np.asarray(rate) > 1.0):
            raise ConfigError("noisy_rate", self.noisy_rate, "must be in (0, 1]")
        object.__setattr__(self, "noisy_rate", rate)
        try:
            rho_max = np.array(self.rho_max, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError("rho_max", self.rho_max, "must be numeric") from None
        if rho_max.ndim > 1 or not np.all(rho_max > 0):  # NaN fails too
            raise ConfigError("rho_max", self.rho_max, "must be > 0 (inf for no bound)")
        object.__setattr__(self, "rho_max", float(rho_max) if rho_max.ndim == 0 else rho_max)
        _checks.choice("projection", self.projection, ("rule", "ball"))
        _checks.choice("m_law", self.m_law, M_LAWS)

    def for_joints(self, n: int) -> AFISMCGains:
        """These gains with per-joint entries of shape (n,) and M̂'s of shape (n, n).

        Args:
            n: Number of joints.

        """
        per_joint: dict[str, Any] = {
            name: _checks.vector(name, getattr(self, name), n)
            for name in (
                "c",
                "k",
                "phi",
                "eta",
                "rho0",
                "gamma_f",
                "bound_f",
                "m_floor",
                "phi_sampling",
                "layer_inertia",
                "learning_lag",
                "noisy_rate",
                "noisy_lag",
            )
        }
        rho_max = (
            np.broadcast_to(np.asarray(self.rho_max, dtype=float), (n,))
            if np.ndim(self.rho_max) == 0
            else np.asarray(self.rho_max, dtype=float)
        )
        if rho_max.shape != (n,):
            raise ConfigError("rho_max", self.rho_max, f"must be a scalar or have {n} entries")
        per_joint["rho_max"] = rho_max.copy()
        for name in ("gamma_m", "bound_m"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.ndim == 0:
                value = np.full((n, n), float(value))
            if value.shape != (n, n):
                raise ConfigError(
                    name, getattr(self, name), f"must be a scalar or shape ({n}, {n})"
                )
            per_joint[name] = value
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
        self.q_partitions()
        self.dq_partitions()

    @classmethod
    def symmetric(cls, n: int, q: Any, dq: Any, sets: int = 3) -> Universes:
        """Universes [−q_i, q_i] and [−dq_i, dq_i].

        Args:
            n: Number of joints.
            q: Half-widths q_i [rad or m], scalar or shape (n,), > 0.
            dq: Half-widths dq_i [rad/s or m/s], scalar or shape (n,), > 0.
            sets: Fuzzy sets per input.

        """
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
        """The paper's rule base of each f̂_i over (q, q̇): sets^(2n) rules."""
        return RuleBase(self.q_partitions() + self.dq_partitions())

    def m_rule_base(self) -> RuleBase:
        """The paper's rule base of each m̂_ij over q: sets^n rules."""
        return RuleBase(self.q_partitions())

    def f_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper ends of the inputs (q, q̇) of F̂, each shape (2n,)."""
        return (
            np.concatenate((self.q_lower, self.dq_lower)),
            np.concatenate((self.q_upper, self.dq_upper)),
        )


#: Largest value of any gain: the laws multiply up to four gains and states
#: (γ_m s ξ dt, κ m̂ / dt, …), and at 1e154 such products overflow float64 to
#: inf and NaN, which the projections turn into zero torque for a whole run.
#: 1e12 leaves over 200 decades for the states; no tuning comes near it.
MAX_GAIN = 1e12


def _positive_entries(name: str, value: Any) -> Any:
    if np.ndim(value) == 0:
        return _at_most(name, value, _checks.positive(name, value))
    if np.ndim(value) == 2:  # an (n, n) array of M̂'s entries
        rows = [_checks.positive_vector(name, row) for row in _checks.real_array(name, value)]
        return _at_most(name, value, np.array(rows))
    return _at_most(name, value, _checks.positive_vector(name, value))


def _nonnegative_entries(name: str, value: Any) -> Any:
    arr = _at_most(name, value, _checks.nonnegative_vector(name, np.atleast_1d(value)))
    return float(arr[0]) if np.ndim(value) == 0 else arr


def _real_entries(name: str, value: Any) -> Any:
    arr = _at_most(name, value, _checks.vector(name, np.atleast_1d(value)))
    return float(arr[0]) if np.ndim(value) == 0 else arr


def _at_most(name: str, given: Any, value: Any) -> Any:
    """``value`` if no entry exceeds :data:`MAX_GAIN`."""
    if np.any(np.asarray(value) > MAX_GAIN):
        raise ConfigError(
            name, given, f"must be <= {MAX_GAIN:g} (larger gains overflow the adaptive laws)"
        )
    return value
