"""The paper's robust adaptive fuzzy integral sliding-mode controller."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import _checks
from ..exceptions import ConfigError
from ..fuzzy import FuzzyApproximator, Structure
from ..fuzzy import structure as fuzzy_structure
from ..loop import LoopModel
from ..reference import Reference
from ..robot import Robot
from . import _kernels, design
from ._kernels import WORK_FIELDS, work_shapes
from .controller import Controller, TrackingError
from .gains import M_LAWS, AFISMCGains, Universes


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

    F̂ and M̂ are :class:`~genfuzz.fuzzy.FuzzyApproximator` objects of a
    :class:`~genfuzz.fuzzy.Structure`: the paper's single tensor-product
    systems (``"full"``: F̂ over the 2n inputs (q, q̇), M̂ over q), or one
    system per joint neighbourhood (``"local"``) past what fits. Only the
    rules that fire are evaluated and adapted, and all storage is allocated
    at construction: a step costs the same whichever rules it visits.

    With a ``nominal`` model (``afismc-prior``) the estimates are the
    nominal model evaluated online plus the fuzzy systems, which learn the
    residual: F̂ = F₀(q, q̇) + Θ_fᵀξ, M̂ = M₀(q) + Θ_mᵀξ (docs/deviations.md
    D11). Without it (the paper's), the controller sees only q, q̇ and the
    reference.

    Args:
        n: Number of joints.
        gains: Gains and bounds; :class:`AFISMCGains` defaults if None.
        universes: Input universes; ±π/2 rad and ±π/2 rad/s if None.
        structure: A :class:`~genfuzz.fuzzy.Structure`, or a name of
            :data:`~genfuzz.fuzzy.STRUCTURES` built for ``parents``.
        parents: Parent joint of each joint (−1: the base), for a named
            structure; a serial chain if None.
        memory_budget: Largest consequent memory [bytes] for a named
            structure (1 GiB if None); a structure over it is refused
            before anything is allocated.
        nominal: Nominal model whose F₀ and M₀ the fuzzy systems correct
            (anything with ``drift(q, dq)`` and ``mass_matrix(q)``, such as
            a :class:`~genfuzz.robot.Robot`); None for the paper's zero start.
        torque_limit: The actuators' limits [N·m], scalar or shape (n,) (inf:
            none); None for none (the paper's). τ is clipped to them, and a
            joint whose torque was clipped holds its adaptation, ρ and ∫e on
            the next step (anti-windup, docs/deviations.md D15).
        name: Name in tables and files.
        fast: Step with the compiled kernel (numba); False for the plain
            numpy reference :meth:`compute_reference` (same numbers to 1e-12).

    Raises:
        ConfigError: Bad gains, universes or structure.
        MemoryBudgetError: The structure's consequents exceed the budget.

    """

    # Views of ``_work`` bound by :meth:`_bind_work` (``_kernels.WORK_FIELDS``).
    _gains: np.ndarray
    _scalars: np.ndarray
    _rates: np.ndarray
    _rates_m: np.ndarray
    _x: np.ndarray
    _f0: np.ndarray
    _m0: np.ndarray
    _fgain: np.ndarray
    _mgain: np.ndarray
    _fy: np.ndarray
    _my: np.ndarray
    _hold: np.ndarray
    _ring: np.ndarray
    _s: np.ndarray
    _a: np.ndarray
    _tau: np.ndarray
    _fnorm: np.ndarray
    _mnorm: np.ndarray
    _norms: np.ndarray

    name = "afismc"

    def __init__(
        self,
        n: int,
        gains: AFISMCGains | None = None,
        universes: Universes | None = None,
        *,
        structure: Structure | str = "full",
        parents: Sequence[int] | None = None,
        memory_budget: int | None = None,
        nominal: Any = None,
        torque_limit: Any = None,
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
        if isinstance(structure, str):
            structure = fuzzy_structure.build(
                structure,
                fuzzy_structure.chain_parents(self.n) if parents is None else parents,
                sets=self.universes.sets,
                memory_budget=memory_budget,
                source=f"{self.name}",
            )
        elif not isinstance(structure, Structure) or structure.n != self.n:
            raise ConfigError(
                "structure", structure, f"must be a Structure for {self.n} joints or a name"
            )
        self.structure = structure
        g = self.gains
        u = self.universes
        self.f_hat = FuzzyApproximator(structure.f, *u.f_bounds(), g.bound_f, g.projection)
        floor = None
        lower = np.asarray(g.m_floor)
        if nominal is None and np.any(lower < 0):
            reason = "must be >= 0 without a nominal model (D12)"
            raise ConfigError("m_floor", lower.tolist(), reason)
        if nominal is None and np.any(lower > 0) or nominal is not None and np.any(lower < 0):
            # without a model, M̂'s diagonal keeps its sign (D12); with one, the
            # residual's box is [L_i, M_m,ii]: room above for an unstated drive (D23)
            if g.projection != "rule":
                raise ConfigError("m_floor", g.m_floor, "needs the 'rule' (box) projection")
            floor = -np.ravel(g.bound_m).copy()
            floor[:: self.n + 1] = np.maximum(lower, floor[:: self.n + 1])
        self.m_hat = FuzzyApproximator(
            structure.m, u.q_lower, u.q_upper, np.ravel(g.bound_m), g.projection, floor
        )
        self.nominal = nominal
        # Per-step constants and scratch, as plain arrays for the hot path.
        self._c = np.asarray(g.c)
        self._k = np.asarray(g.k)
        self._phi = np.asarray(g.phi)
        self._eta = np.asarray(g.eta)
        self.fast = bool(fast)
        self._m_law = M_LAWS.index(g.m_law)
        n = self.n
        # The kernel's gains and scratch: views of one work array (few arrays per call).
        self._work = np.zeros(sum(int(np.prod(sh)) for sh in work_shapes(n)))
        self._bind_work()
        self._gains[...] = np.array([g.c, g.k, g.phi, g.eta], dtype=float)  # (4, n)
        self._scalars[...] = (g.gamma_rho, g.rho_deadzone, g.ring_decay)
        self._rates[...] = np.array(
            [
                g.gamma_f, g.rho_max, g.phi_sampling, g.layer_inertia, g.learning_lag,
                g.noisy_rate, g.noisy_lag,
            ],
            dtype=float,
        )  # (7, n)
        self._rates_m[...] = np.ravel(g.gamma_m).astype(float)  # (n·n,), row-major
        if torque_limit is None:
            self.torque_limit = np.full(n, np.inf)
        else:
            self.torque_limit = np.broadcast_to(np.asarray(torque_limit, dtype=float), (n,)).copy()
            if not np.all(self.torque_limit > 0):  # NaN fails too
                raise ConfigError("torque_limit", torque_limit, "must be > 0 (inf for none)")
        self._hold[...] = 1.0  # 1: adapt this step; 0: the last torque was clipped
        #: Joints and robot this controller was built for (None if not from a robot).
        self.joint_names: list[str] | None = None
        self.robot_name: str | None = None
        self._initial: tuple[np.ndarray, ...] | None = None
        self.reset()
        if self.fast:
            self._load_kernel()

    def _bind_work(self) -> None:
        """The kernel's gains and scratch (``_kernels.WORK_FIELDS``) as views of ``_work``."""
        o = 0
        for name, shape in zip(WORK_FIELDS, work_shapes(self.n)):
            size = int(np.prod(shape))
            setattr(self, f"_{name}", self._work[o : o + size].reshape(shape))
            o += size
        self._ie_gate = self._hold  # ∫e holds where the last torque was clipped
        n = self.n
        self._norms = self._work[self._work.size - n - n * n :]  # ‖θ_f,i‖ then ‖θ_m,ij‖

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for name in ("_ie_gate", "_norms", *(f"_{f}" for f in WORK_FIELDS)):
            state.pop(name, None)  # views of _work: rebuilt from it, not copied apart
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind_work()

    def _load_kernel(self) -> None:
        """Compile (or load from numba's cache) the step now, not on the first step.

        A non-finite q makes the kernel return before it changes anything.
        """
        self._kernel = _kernels.afismc_step
        nan = np.full(self.n, np.nan)
        z = np.zeros(self.n)
        _kernels.afismc_step(
            nan, z, z, z, z, z, self.rho.copy(), self.torque_limit, self._work.copy(),
            self._m_law, 1e-3, self.f_hat.kernel_arrays(), self.m_hat.kernel_arrays(), False,
        )  # fmt: skip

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
        structure: str = "auto",
        memory_budget: int | None = None,
        name: str | None = None,
        loop: LoopModel | None = None,
        **gain_overrides: Any,
    ) -> AdaptiveFuzzyISMC:
        """The controller sized for ``robot`` tracking ``reference``.

        Universes cover the reference over ``duration`` with a margin,
        clipped to the limits; bounds and learning rates scale with the
        nominal model (:mod:`genfuzz.controllers.design` gives each rule).
        The structure is chosen from the joint count, the kinematic tree and
        the memory budget (``"auto"``). The URDF is used only here, to size
        things, and, with ``prior``, as the nominal model the fuzzy systems
        correct online.

        Args:
            robot: The nominal model.
            reference: What the arm will track; ±0.5 rad around home if None.
            duration: Time span of ``reference`` to cover [s].
            prior: Start from the nominal model (``afismc-prior``).
            sets: Triangular sets per input.
            universes: Use these instead of deriving them.
            structure: ``"auto"``, ``"full"`` or ``"local"``.
            memory_budget: Largest consequent memory [bytes]; 1 GiB if None.
            name: Name in tables; ``"afismc-prior"`` / ``"afismc"``.
            loop: The loop the controller will run in (its period, lag and
                q̇ bandwidth; :func:`genfuzz.sensing.loop_model` makes one from
                a sensing and an actuation): an estimated or noisy q̇ sets the
                sliding loop by its bandwidth
                (:func:`~genfuzz.controllers.design.surface`), the lag slows
                M̂'s law (:func:`~genfuzz.controllers.design.sampled_rate`).
                The exact loop at 1 kHz if None.
            **gain_overrides: Changes to the derived :class:`AFISMCGains`.

        """
        prior = _checks.flag("prior", prior)
        label = name or ("afismc-prior" if prior else "afismc")
        # The structure first: a robot too large for it is refused before any sampling.
        chosen = fuzzy_structure.build(
            structure,
            design.joint_parents(robot),
            sets=sets,
            memory_budget=memory_budget,
            source=f"{robot.name}: {label}",
        )
        universes = universes or design.universes_for(robot, reference, duration, sets)
        gains = design.gains_for(robot, universes, prior, loop)
        if gain_overrides:
            gains = gains.replace(**gain_overrides)
        ctrl = cls(
            robot.n,
            gains,
            universes,
            structure=chosen,
            nominal=design.NominalModel(robot) if prior else None,
            torque_limit=robot.effort_limit,
            name=label,
        )
        ctrl.joint_names = list(robot.joint_names)
        ctrl.robot_name = robot.name
        return ctrl

    def reset(self) -> None:
        """Back to the initial state: ∫e = 0, θ = 0, ρ = ρ(0), or a loaded state."""
        super().reset()
        self.f_hat.reset()
        self.m_hat.reset()
        self.rho = np.array(self.gains.rho0, dtype=float)
        self.s = np.zeros(self.n)
        self.last_a = np.zeros(self.n)
        self._hold[:] = 1.0
        self._ring[...] = 0.0  # s, Δs of the last step; r = 1 (smooth) and the scale 1 (D18)
        self._ring[_kernels.RING_R] = 1.0
        self._ring[_kernels.RING_SCALE] = 1.0
        self._ring[_kernels.RING_CAP] = np.inf  # no noise seen yet (D20)
        self._ring[_kernels.RING_Q] = np.nan  # no last sample
        self._ring[_kernels.RING_DQ] = np.nan
        self._ring[_kernels.RING_LEARN] = 1.0  # M̂'s rows as designed (D24)
        self._norms_current = False
        if self._initial is not None:
            theta_f, theta_m, rho, ie, s = self._initial
            self.f_hat.load_values(theta_f)
            self.m_hat.load_values(theta_m)
            self.rho = rho.copy()
            self._ie = ie.copy()
            self.s = s.copy()

    def set_universes(self, universes: Universes) -> None:
        """Rebuild F̂ and M̂ (same structure and bounds, zero) over other universes.

        Args:
            universes: The new universes of discourse, for the same joints and sets.

        """
        if universes.n != self.n or universes.sets != self.universes.sets:
            raise ConfigError("universes", universes.n, f"must cover {self.n} joints")
        g, u = self.gains, universes
        floor = self.m_hat.floor if self.m_hat.projection == "rule" else None
        self.universes = universes
        self.f_hat = FuzzyApproximator(self.structure.f, *u.f_bounds(), g.bound_f, g.projection)
        self.m_hat = FuzzyApproximator(
            self.structure.m, u.q_lower, u.q_upper, np.ravel(g.bound_m), g.projection, floor
        )
        self._initial = None
        self.reset()

    def set_initial_state(
        self,
        theta_f: np.ndarray,
        theta_m: np.ndarray,
        rho: np.ndarray,
        ie: np.ndarray,
        s: np.ndarray,
    ) -> None:
        """Start (and :meth:`reset` to) this learned state rather than from zero.

        Args:
            theta_f: Every consequent of F̂, flat, shape of ``f_hat.values``.
            theta_m: Every consequent of M̂, flat, shape of ``m_hat.values``.
            rho: ρ [rad/s²], shape (n,).
            ie: ∫e [rad·s], shape (n,).
            s: Last sliding variable [rad/s], shape (n,).

        """
        self._initial = tuple(np.array(a, dtype=float) for a in (theta_f, theta_m, rho, ie, s))
        self.reset()

    def save(self, path: str | Path) -> Path:
        """Write what this controller has learned (θ_f, θ_m, ρ, ∫e) to ``path``.

        The format is documented in docs/state.md (:mod:`genfuzz.controllers.state`).

        Args:
            path: The state file to write (``.npz``).

        """
        from . import state

        return state.save(self, path)

    def load(self, path: str | Path) -> None:
        """Start from the learned state in ``path`` (written by :meth:`save`).

        Args:
            path: A state file written by :meth:`save`.

        Raises:
            StateFileError: Corrupt, or learned on another robot, structure,
                universes or prior; the message names what differs.

        """
        from . import state

        state.load(self, path)

    def _nominal_terms(self, q: np.ndarray, dq: np.ndarray) -> None:
        """F₀(q, q̇) and M₀(q) of the nominal model into the scratch arrays."""
        self._f0[:] = self.nominal.drift(q, dq)
        self._m0[:] = self.nominal.mass_matrix(q)

    def compute(
        self, q: np.ndarray, dq: np.ndarray, ddq_des: np.ndarray, err: TrackingError, dt: float
    ) -> np.ndarray:
        """The law (13), (39), (23) and the adaptive laws (26)–(28).

        With ``fast`` the compiled kernel (``controllers/_kernels.py``), else
        :meth:`compute_reference`; both compute the same numbers.

        Args:
            q: Joint positions [rad or m], shape (n,).
            dq: Joint velocities [rad/s or m/s], shape (n,).
            ddq_des: Desired accelerations [rad/s² or m/s²], shape (n,).
            err: The tracking error e = q − q_d, its derivative and integral.
            dt: Controller period [s].

        """
        if not self.fast:
            return self.compute_reference(q, dq, ddq_des, err, dt)
        prior = self.nominal is not None
        if prior:
            self._nominal_terms(q, dq)
        e, de, ie = err
        status = self._kernel(
            q, dq, ddq_des, e, de, ie, self.rho, self.torque_limit, self._work, self._m_law, dt,
            self.f_hat.kernel_arrays(), self.m_hat.kernel_arrays(), prior,
        )  # fmt: skip
        if status:  # not finite (status NONFINITE): the reference path raises what it raises
            return self.compute_reference(q, dq, ddq_des, err, dt)
        self.s = self._s.copy()
        self.last_a = self._a.copy()
        self._norms_current = True  # the kernel wrote ‖θ‖ per output into the work array
        return self._tau.copy()

    def compute_reference(
        self, q: np.ndarray, dq: np.ndarray, ddq_des: np.ndarray, err: TrackingError, dt: float
    ) -> np.ndarray:
        """The law in plain numpy, through the :class:`FuzzyApproximator` API (the reference).

        Its arguments are :meth:`compute`'s.
        """
        self._norms_current = False  # telemetry reads the approximators' own norms
        g, n = self.gains, self.n
        x = np.concatenate((q, dq))
        f_act = self.f_hat.activate(x)
        m_act = self.m_hat.activate(q)
        f_hat = self.f_hat.output(f_act)  # F̂(q, q̇), (n,) [rad/s²]
        m_hat = self.m_hat.output(m_act).reshape(n, n)  # M̂(q), (n, n) [kg·m²]
        if self.nominal is not None:  # the fuzzy systems hold the residual (D11)
            f_hat = f_hat + self.nominal.drift(q, dq)
            m_hat = m_hat + self.nominal.mass_matrix(q)

        s = self._c * err.e + err.de + self._k * err.ie  # (13), (n,) [rad/s]
        phi = self._phi
        kappa = np.array(g.phi_sampling, dtype=float)
        m_ii = np.diag(m_hat)
        online = (np.asarray(g.layer_inertia) > 0.0) & (m_ii > 0.0)
        if np.any(online):  # κ_i ≤ b_i / m̂_ii: the layer's torque gain is bounded (D15)
            ratio = np.asarray(g.layer_inertia) / np.where(online, m_ii, 1.0)
            kappa = np.where(online, np.minimum(kappa, ratio), kappa)
        kappa = kappa * self._ring_scale(s, phi)  # lowered where the layer rings (D18)
        kappa = self._noise_cap(q, dq, kappa, phi, dt)  # K ≤ p where q̇ is noisy (D20)
        wide = np.where(kappa > 0.0, (self.rho + self._eta) * dt / np.where(kappa > 0, kappa, 1), 0)
        if np.any(kappa > 0.0):  # Φ widened so that the layer's gain (ρ + η)/Φ ≤ κ/dt
            phi = np.maximum(phi, wide)
        sat = np.clip(s / phi, -1.0, 1.0)
        self._ring[_kernels.RING_GAIN] = (self.rho + self._eta) / phi  # K_i this step [1/s]
        v = ddq_des - self._c * err.de - self._k * err.e - (self.rho + self._eta) * sat  # (39)
        a = v - f_hat  # (n,) [rad/s²]
        tau = m_hat @ a  # (23), (n,) [N·m]
        hold = self._hold.copy()  # 0 where the last torque was clipped (D15)
        learn = self._learning_scale(a, np.diag(m_hat))  # M̂ no faster than the layer damps (D24)

        # Adaptive laws (26)–(28), explicit Euler over dt, then projection (46)–(49).
        self.f_hat.adapt(f_act, g.gamma_f * s * hold, dt)
        if g.m_law == "gradient":
            m_gain = -g.gamma_m * np.outer(s, a)  # γ_m,ij per entry, (n, n)
        elif g.m_law == "printed":
            m_gain = g.gamma_m * np.outer(s, a)
        else:  # "printed-tau": u_j = τ_j as in (27) read literally
            m_gain = g.gamma_m * np.outer(s, tau)
        self.m_hat.adapt(m_act, (m_gain * (hold * learn)[:, None]).ravel(), dt)
        zone = np.maximum(g.rho_deadzone, wide)  # the dead zone is the layer, however wide (D8)
        growth = np.maximum(np.abs(s) - zone, 0.0) if g.rho_deadzone > 0.0 else np.abs(s)
        self.rho = np.minimum(self.rho + dt * g.gamma_rho * growth * hold, g.rho_max)  # (28)
        clipped = np.abs(tau) > self.torque_limit
        tau = np.clip(tau, -self.torque_limit, self.torque_limit)
        self._hold[:] = np.where(clipped, 0.0, 1.0)
        self.s = s
        self.last_a = a
        return tau

    def _ring_scale(self, s: np.ndarray, width: np.ndarray) -> np.ndarray:
        """:func:`_kernels.layer_ring` for every joint, in numpy (the reference path)."""
        decay = float(self.gains.ring_decay)
        ring = self._ring
        if decay <= 0.0:
            return np.ones(self.n)
        ds = s - ring[_kernels.RING_S]
        p = np.sign(ds * ring[_kernels.RING_DS])
        ring[_kernels.RING_R] += (p - ring[_kernels.RING_R]) / _kernels.RING_STEPS
        ringing = (ring[_kernels.RING_R] < _kernels.RING_THRESHOLD) & (np.abs(s) > width)
        ring[_kernels.RING_SCALE] = np.where(
            ringing,
            np.maximum(ring[_kernels.RING_SCALE] * (1.0 - decay), _kernels.RING_FLOOR),
            ring[_kernels.RING_SCALE],
        )
        ring[_kernels.RING_S] = s
        ring[_kernels.RING_DS] = ds
        return ring[_kernels.RING_SCALE].copy()

    def _learning_scale(self, a: np.ndarray, m_ii: np.ndarray) -> np.ndarray:
        """:func:`_kernels.learning_scale` for every row, in numpy (the reference path)."""
        g = self.gains
        noisy = self._ring[_kernels.RING_CAP] < np.inf  # a loop the design was not told of
        lag = np.where(noisy, np.maximum(g.learning_lag, g.noisy_lag), g.learning_lag)
        rate = np.where(noisy, g.noisy_rate, 1.0)
        rows = rate * (np.asarray(g.gamma_m) @ (a * a))  # Σ_j γ_m,ij a_j²
        on = (lag > 0.0) & (m_ii > 0.0) & (rows > 0.0)
        w2 = lag * rows / np.where(on, m_ii, 1.0)  # ω_i² T [1/s]
        room = _kernels.LAG_DAMPING * self._ring[_kernels.RING_GAIN]
        fast = on & (w2 > room)
        scale = rate * np.where(fast, room / np.where(fast, w2, 1.0), 1.0)
        self._ring[_kernels.RING_LEARN] = scale
        return scale

    def _noise_cap(
        self, q: np.ndarray, dq: np.ndarray, kappa: np.ndarray, width: np.ndarray, dt: float
    ) -> np.ndarray:
        """:func:`_kernels.layer_noise` for every joint, in numpy (the reference path)."""
        decay = float(self.gains.ring_decay)
        ring = self._ring
        if decay <= 0.0:
            return kappa
        last_q, last_dq = ring[_kernels.RING_Q].copy(), ring[_kernels.RING_DQ].copy()
        ring[_kernels.RING_Q] = q
        ring[_kernels.RING_DQ] = dq
        if np.all(np.isnan(last_q)):  # the first step
            return np.minimum(kappa, ring[_kernels.RING_CAP])
        rate = (q - last_q) / dt  # trapezoid or backward (semi-implicit engines, D25)
        eps = np.minimum(np.abs(rate - 0.5 * (dq + last_dq)), np.abs(rate - dq))
        hit = (eps > _kernels.NOISE_AMPLITUDE * width).astype(float)
        ring[_kernels.RING_N] += (hit - ring[_kernels.RING_N]) / _kernels.RING_STEPS
        floor = 0.5 * self._c * dt  # the layer's gain K ≤ p = c/2 (D16)
        cap = ring[_kernels.RING_CAP]
        noisy = ring[_kernels.RING_N] > _kernels.NOISE_SHARE
        cap[...] = np.where(noisy, np.maximum(np.minimum(cap, kappa) * (1.0 - decay), floor), cap)
        return np.minimum(kappa, cap)

    @property
    def noise_cap(self) -> np.ndarray:
        """Cap of each joint's κ set by a noisy q̇ (inf: none seen; D20), shape (n,)."""
        return self._ring[_kernels.RING_CAP].copy()

    @property
    def learning_scale(self) -> np.ndarray:
        """Scale of each row of M̂'s law at the last step (1: as designed; D24), shape (n,)."""
        return self._ring[_kernels.RING_LEARN].copy()

    @property
    def layer_scale(self) -> np.ndarray:
        """Scale of each joint's sampled layer (1, lowered where it rang; D18), shape (n,)."""
        return self._ring[_kernels.RING_SCALE].copy()

    def telemetry(self) -> dict[str, np.ndarray]:
        """S (n,), ρ (n,), ‖θ_f_i‖ (n,), ‖θ_m_ij‖ (n·n,) after the last step."""
        n = self.n
        norms = self._current_norms()
        return {
            "s": self.s.copy(),
            "rho": self.rho.copy(),
            "theta_f_norm": norms[:n].copy(),
            "theta_m_norm": norms[n:].copy(),
        }

    def telemetry_row(self, out: np.ndarray) -> None:
        """:meth:`telemetry` flattened into ``out`` (shape (2n + n + n²,)), with no dict.

        Args:
            out: Where to write, shape (2n + n + n²,).

        """
        n = self.n
        out[:n] = self.s
        out[n : 2 * n] = self.rho
        out[2 * n :] = self._current_norms()

    def _current_norms(self) -> np.ndarray:
        """‖θ_f,i‖ then ‖θ_m,ij‖, shape (n + n²,): the compiled step's, else computed."""
        if not self._norms_current:
            n = self.n
            self._norms[:n] = self.f_hat.norms()
            self._norms[n:] = self.m_hat.norms()
            self._norms_current = True
        return self._norms
