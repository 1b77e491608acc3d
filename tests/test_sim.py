from __future__ import annotations

import numpy as np
import pytest

from genfuzz import (
    ComputedTorque,
    ConfigError,
    Controller,
    Disturbance,
    DivergenceError,
    Friction,
    Payload,
    Plant,
    Sinusoid,
    Uncertainty,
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


def test_payload_changes_the_plant(twolink) -> None:
    payload = Payload(1, times=[0.0, 1.0], masses=[0.0, 0.5], point=[0.8, 0, 0])
    plant = Plant(twolink, Uncertainty(payloads=(payload,)))
    q = np.array([0.2, 0.1])
    plant.set_time(0.0)
    assert plant.robot.mass_matrix(q)[1, 1] == pytest.approx(0.64)
    plant.set_time(0.5)
    assert plant.robot.mass_matrix(q)[1, 1] == pytest.approx(1.25 * 0.64)
    plant.set_time(3.0)
    assert plant.robot.mass_matrix(q)[1, 1] == pytest.approx(1.5 * 0.64)
    # The nominal model is untouched.
    assert twolink.mass_matrix(q)[1, 1] == pytest.approx(0.64)


def test_payload_cannot_remove_all_mass(twolink) -> None:
    payload = Payload("joint2", times=[0.0], masses=[-1.0])
    with pytest.raises(ConfigError, match="would leave the body without mass"):
        Plant(twolink, Uncertainty(payloads=(payload,)))


def test_friction_enters_the_plant(twolink) -> None:
    plant = Plant(twolink, Uncertainty(friction=Friction(viscous=[2.0, 1.0], coulomb=0.5)))
    q, dq, tau = np.array([0.1, 0.2]), np.array([1.0, -2.0]), np.array([5.0, 1.0])
    expected = twolink.forward_dynamics(q, dq, tau - (np.array([2.0, -2.0]) + 0.5 * np.sign(dq)))
    np.testing.assert_allclose(plant.acceleration(0.0, q, dq, tau), expected)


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


def _both(robot, make, reference, duration, **kwargs):
    out = []
    for compiled in (True, False):
        try:
            out.append(simulate(robot, make(), reference, duration, compiled=compiled, **kwargs))
        except DivergenceError as exc:
            out.append(exc)
    return out


def _assert_same(a, b, atol=1e-9):
    assert type(a) is type(b)
    if isinstance(a, DivergenceError):
        assert (a.time, a.joint, str(a)) == (b.time, b.joint, str(b))
        a, b = a.result, b.result
    assert a.t.shape == b.t.shape and a.saturated_steps == b.saturated_steps
    for name in ("t", "q", "dq", "q_des", "dq_des", "tau", "tau_cmd"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=atol, rtol=0)
    assert list(a.telemetry) == list(b.telemetry)
    for key in a.telemetry:
        np.testing.assert_allclose(a.telemetry[key], b.telemetry[key], atol=atol, rtol=0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"uncertainty": "paper"},
        {
            "uncertainty": Uncertainty(
                friction=Friction(viscous=[0.5, 0.2], coulomb=0.3),
                disturbance=Disturbance(amplitude=[1.0, 0.5], omega=3.0),
            ),
            "torque_limit": [30.0, 5.0],
        },
        {"integrator": "euler", "substeps": 3},
    ],
)
def test_compiled_loop_equals_python_loop(twolink, kwargs) -> None:
    sc = paper_scenario()
    kwargs = dict(kwargs)
    if kwargs.get("uncertainty") == "paper":
        kwargs["uncertainty"] = sc.uncertainty
    for make in (paper_controller, lambda: ComputedTorque(twolink)):
        a, b = _both(twolink, make, sc.reference, 1.5, q0=sc.q0, **kwargs)
        _assert_same(a, b)


def test_compiled_loop_diverges_like_python_loop(twolink) -> None:
    sc = paper_scenario()
    a, b = _both(
        twolink, lambda: paper_controller(m_law="printed"), sc.reference, 2.0,
        q0=sc.q0, uncertainty=sc.uncertainty,
    )  # fmt: skip
    assert isinstance(a, DivergenceError)
    _assert_same(a, b, atol=1e-6)


def test_compiled_loop_reports_progress_and_leaves_controller_state(twolink) -> None:
    sc = paper_scenario()
    seen: list[float] = []
    ctrl = paper_controller()
    simulate(twolink, ctrl, sc.reference, 0.5, q0=sc.q0, progress=seen.append)
    assert seen == pytest.approx([k / 100 for k in range(1, 101)])
    ref = paper_controller()
    simulate(twolink, ref, sc.reference, 0.5, q0=sc.q0, compiled=False)
    np.testing.assert_allclose(ctrl.rho, ref.rho, atol=1e-12)
    np.testing.assert_allclose(ctrl.s, ref.s, atol=1e-12)
    np.testing.assert_allclose(ctrl._ie, ref._ie, atol=1e-12)
    np.testing.assert_allclose(
        ctrl.f_hat.table.dense_values(), ref.f_hat.table.dense_values(), atol=1e-12
    )


def test_record_every_keeps_every_kth_sample(twolink) -> None:
    sc = paper_scenario()
    full = simulate(twolink, paper_controller(), sc.reference, 1.0, q0=sc.q0)
    thin = simulate(twolink, paper_controller(), sc.reference, 1.0, q0=sc.q0, record_every=10)
    assert thin.t.size == 100 and thin.dt == pytest.approx(1e-2)
    np.testing.assert_array_equal(thin.q, full.q[::10])
    np.testing.assert_array_equal(thin.telemetry["rho"], full.telemetry["rho"][::10])


def test_compiled_loop_keeps_every_kth_sample(twolink) -> None:
    sc = paper_scenario()
    a, b = _both(twolink, paper_controller, sc.reference, 0.7, q0=sc.q0, record_every=7)
    _assert_same(a, b)
    assert a.t.size == 100 and a.dt == pytest.approx(7e-3)


@pytest.mark.parametrize("sparse", [False, True])
def test_compiled_loop_with_a_prior_and_sparse_tables(monkeypatch, twolink, sparse) -> None:
    """New rules met inside the compiled loop are created (and initialised) in Python."""
    from genfuzz import AdaptiveFuzzyISMC
    from genfuzz.fuzzy import consequents

    if sparse:
        monkeypatch.setattr(consequents, "DENSE_LIMIT", 0)
    sc = paper_scenario()

    def make():
        return AdaptiveFuzzyISMC.for_robot(twolink, sc.reference, prior=True)

    a, b = _both(twolink, make, sc.reference, 1.0, q0=sc.q0, uncertainty=sc.uncertainty)
    _assert_same(a, b)


@pytest.mark.parametrize(
    "field",
    ["amplitude", "omega", "phase", "offset", "ramp"],
)
def test_compiled_loop_reads_every_sinusoid_field(twolink, field) -> None:
    """No field of the reference is silently ignored by the compiled loop."""
    import dataclasses

    values = {
        "amplitude": [0.7, 0.4],
        "omega": [1.3, 0.7],
        "phase": [0.2, 1.1],
        "offset": [0.3, -0.2],
        "ramp": 0.8,
    }
    kwargs = {"amplitude": [0.5, 0.5], field: values[field]}
    ref = Sinusoid(**kwargs)
    assert {f.name for f in dataclasses.fields(Sinusoid) if f.init} == set(values)
    runs = [
        simulate(twolink, ComputedTorque(twolink), ref, 1.0, q0=[0.1, 0.1], compiled=compiled)
        for compiled in (True, False)
    ]
    np.testing.assert_allclose(runs[0].q_des, runs[1].q_des, atol=1e-12)
    np.testing.assert_allclose(runs[0].tau, runs[1].tau, atol=1e-9)


def test_compiled_loop_on_the_ur5_arm_scenario() -> None:
    from genfuzz.robots import load_robot
    from genfuzz.runner import CONTROLLERS
    from genfuzz.scenarios import arm_scenario

    robot = load_robot("ur5")
    sc = arm_scenario(robot, 4.0)  # ramped reference, payload picked up at 1 s
    runs = [
        simulate(
            robot,
            CONTROLLERS[name](robot, sc),
            sc.reference,
            sc.duration,
            q0=sc.q0,
            dq0=sc.dq0,
            uncertainty=sc.uncertainty,
            torque_limit=sc.torque_limit,
            compiled=compiled,
        )
        for name in ("ctc", "afismc-prior")
        for compiled in (True, False)
    ]
    for fast, slow in (runs[0:2], runs[2:4]):
        np.testing.assert_allclose(fast.tau, slow.tau, atol=1e-7)
        np.testing.assert_allclose(fast.q, slow.q, atol=1e-9)
