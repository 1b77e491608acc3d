from __future__ import annotations

import numpy as np
import pytest

from genfuzz import (
    ComputedTorque,
    ConfigError,
    Controller,
    DivergenceError,
    Sinusoid,
    paper_controller,
    paper_scenario,
    simulate,
)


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
    from genfuzz import sim
    from genfuzz.plants import _kernels

    assert (_kernels.OK, _kernels.NOT_FINITE, _kernels.RUNAWAY) == (
        sim._OK, sim._NOT_FINITE, sim._RUNAWAY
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
