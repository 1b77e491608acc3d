from __future__ import annotations

from functools import partial

import numpy as np
import pytest

from genfuzz import (
    ComputedTorque,
    ConfigError,
    Controller,
    ControllerError,
    DivergenceError,
    InterruptedRun,
    PinocchioPlant,
    PlantError,
    PlantStop,
    Sinusoid,
    paper_controller,
    paper_scenario,
    simulate,
)
from genfuzz.sim import Part
from tests.test_plants import Pendulums


class Constant(Controller):
    name = "constant"

    def __init__(self, tau):
        super().__init__(len(tau))
        self.tau = np.asarray(tau, dtype=float)

    def compute(self, q, dq, ddq_des, err, dt):
        return self.tau


def test_free_fall_conserves_energy(twolink) -> None:
    """RK4 on ABA: with no torque (τ = G cancels nothing), energy is conserved."""
    ref = Sinusoid(amplitude=[0.0, 0.0])
    res = simulate(twolink, Constant([0.0, 0.0]), ref, 2.0, q0=[0.3, 0.5], dt=1e-3)

    def energy(q, dq):
        m = twolink.mass_matrix(q)
        l1, l2 = 1.0, 0.8
        h1 = l1 * np.sin(q[0])
        h2 = h1 + l2 * np.sin(q[0] + q[1])
        return 0.5 * dq @ m @ dq + 9.8 * (h1 + h2)

    e0 = energy(res.q[0], res.dq[0])
    e1 = energy(res.q[-1], res.dq[-1])
    assert abs(e1 - e0) < 1e-6 * 20


def test_result_shapes(twolink) -> None:
    sc = paper_scenario()
    res = simulate(twolink, paper_controller(), sc.reference, 0.5, q0=sc.q0)
    assert res.t.shape == (500,) and res.q.shape == (500, 2) and res.tau.shape == (500, 2)
    assert set(res.telemetry) == {"s", "rho", "theta_f_norm", "theta_m_norm"}
    assert res.telemetry["theta_m_norm"].shape == (500, 4)
    assert res.complete and not res.diverged
    np.testing.assert_allclose(res.q[0], sc.q0)
    np.testing.assert_allclose(res.t[1] - res.t[0], 1e-3)


def test_divergence_names_time_and_joint_and_keeps_samples(twolink) -> None:
    # A constant 1000 N·m on joint 2 spins it past the runaway velocity.
    with pytest.raises(DivergenceError) as info:
        simulate(twolink, Constant([0.0, 1000.0]), Sinusoid(amplitude=[0, 0]), 5.0)
    exc = info.value
    assert 0.0 < exc.time < 1.0
    assert exc.joint == "joint2"
    assert str(exc) == f"diverged at t = {exc.time:.3f} s on joint 'joint2': |dq| exceeds 100 rad/s"
    res = exc.result
    assert res is not None and res.diverged and res.stopped_at == exc.time
    assert res.t.size == round(exc.time / 1e-3)
    assert np.all(np.isfinite(res.q)) and np.all(np.abs(res.dq) <= 100.0)


def test_non_finite_torque_is_divergence(twolink) -> None:
    with pytest.raises(DivergenceError, match="controller returned a non-finite torque"):
        simulate(twolink, Constant([np.nan, 0.0]), Sinusoid(amplitude=[0, 0]), 0.1)


def test_torque_limit_saturates_and_counts(twolink) -> None:
    res = simulate(
        twolink, Constant([500.0, 0.0]), Sinusoid(amplitude=[0, 0]), 0.05, torque_limit="urdf"
    )
    assert np.all(res.tau[:, 0] == 200.0)
    assert res.saturated_steps == res.t.size


def test_computed_torque_tracks_exact_model(twolink) -> None:
    sc = paper_scenario(payload=False)
    res = simulate(twolink, ComputedTorque(twolink), sc.reference, 10.0, q0=sc.q0)
    assert np.max(np.abs(res.e[res.t > 5])) < 1e-3


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"duration": 0.0}, "duration must be > 0, got 0.0"),
        ({"duration": 1.0, "dt": -1.0}, "dt must be > 0, got -1.0"),
        ({"duration": 1.0, "substeps": 0}, "substeps must be an integer >= 1, got 0"),
        (
            {"duration": 1.0, "integrator": "rk45"},
            "integrator must be one of 'rk4', 'euler', got 'rk45'",
        ),
    ],
)
def test_bad_arguments(twolink, kwargs, message) -> None:
    with pytest.raises(ConfigError) as info:
        simulate(twolink, Constant([0.0, 0.0]), Sinusoid(amplitude=[0, 0]), **kwargs)
    assert str(info.value) == message


def test_record_every_keeps_every_kth_sample(twolink) -> None:
    sc = paper_scenario()
    full = simulate(twolink, paper_controller(), sc.reference, 1.0, q0=sc.q0)
    thin = simulate(twolink, paper_controller(), sc.reference, 1.0, q0=sc.q0, record_every=10)
    assert thin.t.size == 100 and thin.dt == pytest.approx(1e-2)
    np.testing.assert_array_equal(thin.q, full.q[::10])
    np.testing.assert_array_equal(thin.telemetry["rho"], full.telemetry["rho"][::10])


class Returns(Controller):
    name = "returns"

    def __init__(self, value):
        super().__init__(2)
        self.value = value

    def compute(self, q, dq, ddq_des, err, dt):
        return self.value


@pytest.mark.parametrize(
    ("value", "what"),
    [
        (np.array([1.0 + 2j, 0.0]), "returned complex torques complex128, not real numbers"),
        ("1.0, 2.0", "returned str, not a torque vector of shape (2,)"),
        (None, "returned NoneType, not a torque vector of shape (2,)"),
        (np.zeros(3), "returned a torque of shape (3,), expected (2,)"),
        (np.zeros((2, 1)), "returned a torque of shape (2, 1), expected (2,)"),
        (np.array(["a", "b"]), "returned values of type <U1, not real numbers"),
    ],
)
def test_a_controller_output_that_is_no_torque_is_named(twolink, value, what) -> None:
    from genfuzz import ControllerError

    with pytest.raises(ControllerError) as info:
        simulate(twolink, Returns(value), Sinusoid(amplitude=[0, 0]), 0.1)
    assert str(info.value) == f"controller 'returns' at t = 0.000 s: {what}"
    assert info.value.result is not None and info.value.result.t.size == 0


def test_a_list_or_integer_torque_is_accepted(twolink) -> None:
    res = simulate(twolink, Returns([1, 2]), Sinusoid(amplitude=[0, 0]), 0.01)
    np.testing.assert_array_equal(res.tau_cmd, np.tile([1.0, 2.0], (10, 1)))


def test_the_loop_exists_once() -> None:
    """One closed loop: no compiled copy, no hand-written rigid-body algorithm."""
    import inspect
    from pathlib import Path

    import genfuzz
    from genfuzz import sim

    package = Path(genfuzz.__file__).parent
    for gone in ("_fastsim.py", "_rbd.py"):
        assert not (package / gone).exists()
    assert "compiled" not in inspect.signature(simulate).parameters
    assert not hasattr(genfuzz.Robot, "kernel_model")
    for name in ("_compiled_kind", "_setup_compiled", "_run_compiled"):
        assert not hasattr(sim, name)
    root = package  # the clone's sources, or the installed wheel's (CI tests the wheel)
    for path in root.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        for banned in ("def aba", "def rnea", "def crba"):
            assert banned not in text, f"{path.relative_to(root)} defines {banned[4:]}"


def test_interrupt_keeps_the_samples(twolink) -> None:
    from genfuzz import InterruptedRun

    def stop(t, q, q_des):
        if t >= 0.05:
            raise KeyboardInterrupt

    with pytest.raises(InterruptedRun) as info:
        simulate(twolink, Constant([0.0, 0.0]), Sinusoid(amplitude=[0, 0]), 1.0, observer=stop)
    res = info.value.result
    assert res is not None and res.t.size == 50 and res.stopped_at == pytest.approx(0.05)


def test_the_plants_state_check_speaks_the_loops_codes() -> None:
    from genfuzz.plants import _kernels
    from genfuzz.sim import _kernels as loop

    assert (_kernels.OK, _kernels.NOT_FINITE, _kernels.RUNAWAY) == (
        loop.OK, loop.NOT_FINITE, loop.RUNAWAY
    )  # fmt: skip
    assert np.zeros(2).dtype is np.dtype(np.float64)  # the loop's dtype test is `is`


def test_telemetry_rows_are_what_telemetry_says(twolink) -> None:
    """The loop records afismc's telemetry through its flat row: the dict's values, in order."""
    sc = paper_scenario()
    ctrl = paper_controller()
    res = simulate(twolink, ctrl, sc.reference, 0.3, q0=sc.q0)
    last = ctrl.telemetry()
    for key, value in last.items():
        np.testing.assert_array_equal(res.telemetry[key][-1], np.ravel(value))
    np.testing.assert_allclose(last["theta_f_norm"], ctrl.f_hat.norms(), rtol=1e-12, atol=0)
    np.testing.assert_allclose(last["theta_m_norm"], ctrl.m_hat.norms(), rtol=1e-12, atol=0)
    row = np.empty(sum(np.size(v) for v in last.values()))
    ctrl.telemetry_row(row)
    np.testing.assert_array_equal(row, np.concatenate([np.ravel(v) for v in last.values()]))


class _Signals(Controller):
    """A user controller with telemetry and no row method of its own."""

    name = "signals"

    def __init__(self, grow_at: int | None = None):
        super().__init__(2)
        self.k, self.grow_at = 0, grow_at

    def compute(self, q, dq, ddq_des, err, dt):
        self.k += 1
        return np.zeros(2)

    def telemetry(self):
        size = 3 if self.grow_at is not None and self.k >= self.grow_at else 2
        return {"k": np.array([float(self.k)]), "e": np.full(size, 0.5)}


def test_a_user_controllers_telemetry_is_recorded_and_a_changed_shape_refused(twolink) -> None:
    from genfuzz.exceptions import ControllerError

    sc = paper_scenario()
    res = simulate(twolink, _Signals(), sc.reference, 0.01, q0=sc.q0)
    np.testing.assert_array_equal(res.telemetry["k"][:, 0], np.arange(1, 11))
    assert res.telemetry["e"].shape == (10, 2)
    with pytest.raises(ControllerError) as info:
        simulate(twolink, _Signals(grow_at=5), sc.reference, 0.01, q0=sc.q0)
    assert str(info.value).startswith(
        "controller 'signals' at t = 0.004 s: its telemetry changed shape"
    )
    kept = info.value.result
    assert kept is not None and kept.t.shape == (4,)  # the steps before it
    np.testing.assert_array_equal(kept.telemetry["k"][:, 0], [1, 2, 3, 4])


# ------------------------------------------------------------ Shape 3: the plant's hooks
class ClockedPlant(Pendulums):
    """A robot-like plant: its own clock (ticks it misses count twice), stops, close() counted.

    Unit-inertia joints, q̈ = τ, stepped by the plant's own period.
    """

    clocked = True

    def __init__(self, skip=(), stop_at=None):
        super().__init__(["joint1", "joint2"])
        self.skip, self.stop_at = set(skip), stop_at
        self.closed = self.ticks = 0
        self.periods: list[float] = []

    def reset(self, q0, dq0):
        super().reset(q0, dq0)
        self.ticks = 0

    def advance(self, tau, dt):
        self.ticks += 1
        if self.ticks == self.stop_at:
            raise PlantStop("fake", "the guard tripped")
        period = 2 * dt if self.ticks in self.skip else dt  # a missed tick: two periods
        self._q = self._q + self._dq * period
        self._dq = self._dq + tau * period
        self._t += period
        self.periods.append(period)

    def close(self):
        self.closed += 1

    def report(self):
        return {"ticks": self.ticks, "missed": len(self.skip)}


def test_a_clocked_plant_keeps_the_time(twolink) -> None:
    plant = ClockedPlant(skip={3, 7})
    ref = Sinusoid(amplitude=[0.2, 0.1])
    res = simulate(twolink, Constant([0.0, 0.0]), ref, 0.02, plant=plant)
    expected = np.concatenate([[0.0], np.cumsum(plant.periods)[:-1]])
    np.testing.assert_array_equal(res.t, expected)  # the plant's times, not k·dt
    assert res.t[4] == pytest.approx(5e-3) and res.t.size == 18  # two ticks missed of 20
    assert res.t[-1] < 0.02 <= plant.t and res.complete
    for k in (0, 4, 17):  # the reference at the plant's time
        np.testing.assert_array_equal(res.q_des[k], ref(float(res.t[k])).q)
    assert res.plant_report == {"ticks": 18, "missed": 2} and plant.closed == 1
    assert res.step_latency is not None and res.step_latency.size == 18


def test_a_clocked_plant_that_ticks_more_often_grows_the_recorder(twolink) -> None:
    class Fast(ClockedPlant):
        def advance(self, tau, dt):
            super().advance(tau, dt / 4)

    plant = Fast()
    res = simulate(twolink, Constant([0.0, 0.0]), Sinusoid(amplitude=[0.1, 0]), 0.01, plant=plant)
    assert res.t.size == 40 and plant.closed == 1
    np.testing.assert_allclose(res.t, np.arange(40) * 2.5e-4)


def test_a_clocked_plant_whose_clock_stands_still_is_refused(twolink) -> None:
    class Stuck(ClockedPlant):
        @property
        def t(self):
            return 0.0

    plant = Stuck()
    with pytest.raises(PlantError) as info:
        simulate(twolink, Constant([0.0, 0.0]), Sinusoid(amplitude=[0, 0]), 0.01, plant=plant)
    assert str(info.value) == (
        "Stuck: a clocked plant's t must grow at every step, got 0.0 after 0.0"
    )
    assert plant.closed == 1


def test_plant_stop_keeps_the_samples(twolink) -> None:
    plant = ClockedPlant(stop_at=6)
    with pytest.raises(PlantStop) as info:
        simulate(twolink, Constant([0.0, 0.0]), Sinusoid(amplitude=[0, 0]), 1.0, plant=plant)
    assert str(info.value) == "fake: the guard tripped"
    res = info.value.result
    assert res is not None and res.t.size == 6  # the sample whose advance stopped, kept
    assert res.stopped_at == pytest.approx(5e-3) and not res.diverged and not res.complete
    assert res.message == "plant stopped at t = 0.005 s: fake: the guard tripped"
    assert res.plant_report == {"ticks": 6, "missed": 0} and plant.closed == 1
    assert issubclass(PlantStop, PlantError)


class Raises(Controller):
    name = "raises"

    def __init__(self, exc, at=3):
        super().__init__(2)
        self.exc, self.at, self.k = exc, at, 0

    def compute(self, q, dq, ddq_des, err, dt):
        self.k += 1
        if self.k == self.at:
            raise self.exc
        return np.zeros(2)


@pytest.mark.parametrize(
    ("exit_", "controller", "plant", "raised"),
    [
        ("end", Constant([0.0, 0.0]), ClockedPlant(), None),
        ("divergence", Constant([0.0, 1e6]), ClockedPlant(), DivergenceError),
        ("controller error", Returns(None), ClockedPlant(), ControllerError),
        ("interrupt", Raises(KeyboardInterrupt()), ClockedPlant(), InterruptedRun),
        ("plant stop", Constant([0.0, 0.0]), ClockedPlant(stop_at=2), PlantStop),
        ("other exception", Raises(RuntimeError("bug")), ClockedPlant(), RuntimeError),
    ],
    ids=lambda v: v if isinstance(v, str) else "",
)
def test_the_plant_is_closed_once_on_every_exit(twolink, exit_, controller, plant, raised) -> None:
    run = partial(simulate, twolink, controller, Sinusoid(amplitude=[0, 0]), 0.01, plant=plant)
    if raised is None:
        assert run().plant_report == {"ticks": 10, "missed": 0}
    else:
        with pytest.raises(raised) as info:
            run()
        kept = getattr(info.value, "result", None)
        assert kept is None or kept.plant_report["missed"] == 0
    assert plant.closed == 1, exit_


def test_a_plant_is_closed_when_its_reset_fails(twolink) -> None:
    class Broken(ClockedPlant):
        def reset(self, q0, dq0):
            raise PlantStop("fake", "the robot is in error")

    plant = Broken()
    with pytest.raises(PlantStop) as info:
        simulate(twolink, Constant([0.0, 0.0]), Sinusoid(amplitude=[0, 0]), 0.01, plant=plant)
    assert info.value.result is None and plant.closed == 1


def test_the_default_plant_reports_nothing_and_is_not_clocked(twolink) -> None:
    res = simulate(twolink, Constant([0.0, 0.0]), Sinusoid(amplitude=[0, 0]), 0.01)
    assert res.plant_report == {} and not PinocchioPlant.clocked
    np.testing.assert_array_equal(res.t, np.arange(10) * 1e-3)


class Seen(Part):
    """A part of the loop: what it was told, in order."""

    def __init__(self):
        self.calls: list[tuple] = []

    def start(self, steps, dt, duration):
        self.calls.append(("start", steps, dt, duration))

    def sample(self, t, q, q_des):
        self.calls.append(("sample", t))

    def end(self):
        self.calls.append(("end",))


def test_a_part_sees_start_every_sample_and_end(twolink) -> None:
    seen, fractions = Seen(), []
    simulate(
        twolink,
        Constant([0.0, 0.0]),
        Sinusoid(amplitude=[0, 0]),
        0.005,
        parts=[seen],
        progress=fractions.append,
    )
    assert seen.calls == [
        ("start", 5, 1e-3, 0.005),
        *[("sample", k * 1e-3) for k in range(5)],
        ("end",),
    ]
    assert fractions == [0.2, 0.4, 0.6, 0.8, 1.0]
    with pytest.raises(ConfigError) as info:
        simulate(twolink, Constant([0.0, 0.0]), Sinusoid(amplitude=[0, 0]), 0.01, parts=[print])
    assert str(info.value).startswith("parts must be genfuzz.sim.Part objects, got ")


def test_a_part_ends_on_a_divergence_too(twolink) -> None:
    seen = Seen()
    with pytest.raises(DivergenceError):
        simulate(twolink, Constant([np.nan, 0.0]), Sinusoid(amplitude=[0, 0]), 0.01, parts=[seen])
    assert seen.calls[-1] == ("end",)
