from __future__ import annotations

import numpy as np
import pytest

from genfuzz import (
    Actuation,
    ComputedTorque,
    ConfigError,
    Controller,
    Sensing,
    Sinusoid,
    paper_scenario,
    simulate,
)

DT = 1e-3


def _run_sensor(sensing, robot, qs, dqs=None):
    sensor = sensing.sensor(robot, DT)
    dqs = np.zeros_like(qs) if dqs is None else dqs
    sensor.reset(qs[0], dqs[0])
    out = [sensor.measure(q, dq) for q, dq in zip(qs, dqs)]
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


def test_the_default_is_ideal() -> None:
    assert Sensing().ideal and Actuation().ideal
    assert not Sensing(delay=1).ideal and not Actuation(time_constant=1e-3).ideal


def test_quantisation_step(twolink) -> None:
    sensing = Sensing(counts_per_rev=2**10)
    step = 2 * np.pi / 2**10
    np.testing.assert_allclose(sensing.quantum(twolink), [step, step])
    qs = np.random.default_rng(1).uniform(-3, 3, (500, 2))
    q_m, _ = _run_sensor(sensing, twolink, qs)
    counts = q_m / step
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    assert np.max(np.abs(q_m - qs)) <= step / 2 + 1e-12
    assert np.max(np.abs(q_m - qs)) > 0.4 * step  # it does quantise


def test_bias_is_applied(twolink) -> None:
    qs = np.linspace(0, 1, 20)[:, None] * np.array([1.0, -1.0])
    q_m, dq_m = _run_sensor(Sensing(q_bias=[0.01, -0.02]), twolink, qs)
    np.testing.assert_allclose(q_m, qs + [0.01, -0.02], atol=1e-15)


@pytest.mark.parametrize("k", [0, 1, 3])
def test_delay_is_exactly_k_samples(twolink, k) -> None:
    qs = np.stack([np.arange(30.0), -np.arange(30.0)], axis=1) * 1e-3
    dqs = qs * 7.0
    q_m, dq_m = _run_sensor(Sensing(delay=k, q_bias=1e-9), twolink, qs, dqs)
    np.testing.assert_allclose(q_m[k:], qs[: 30 - k] + 1e-9, atol=1e-15)
    np.testing.assert_allclose(dq_m[k:], dqs[: 30 - k], atol=1e-15)
    np.testing.assert_allclose(q_m[:k], np.tile(qs[0] + 1e-9, (k, 1)), atol=1e-15)


@pytest.mark.parametrize("velocity", ["difference", "tracker"])
def test_estimator_converges_on_a_ramp(twolink, velocity) -> None:
    t = np.arange(2000) * DT
    speed = np.array([0.8, -1.5])  # [rad/s]
    qs = 0.2 + t[:, None] * speed
    sensing = Sensing(counts_per_rev=2**19, velocity=velocity, cutoff_hz=50.0)
    _, dq_m = _run_sensor(sensing, twolink, qs)
    late = dq_m[-500:]
    np.testing.assert_allclose(late.mean(axis=0), speed, rtol=2e-3)
    assert np.max(np.abs(late - speed)) < 0.05
    assert np.max(np.abs(dq_m[:5] - speed)) > 0.3  # it started from rest: it converged


def test_tracker_beats_the_low_pass(twolink) -> None:
    """At the same cutoff (same low-frequency lag) the α-β tracker's q̇ is less noisy and closer.

    docs/architecture.md has the table this samples (17-bit encoders, 50 Hz).
    """
    t = np.arange(6000) * DT
    sine = np.stack([np.sin(t), 0.5 * np.sin(3 * t + 1)], axis=1)
    dsine = np.stack([np.cos(t), 1.5 * np.cos(3 * t + 1)], axis=1)
    ramp = 0.5 * t[:, None] * np.ones(2)
    rms, noise = {}, {}
    for velocity in ("difference", "tracker"):
        sensing = Sensing(counts_per_rev=2**17, velocity=velocity, cutoff_hz=50.0)
        _, dq_m = _run_sensor(sensing, twolink, sine, dsine)
        rms[velocity] = np.sqrt(np.mean((dq_m[2000:] - dsine[2000:]) ** 2))
        _, dq_m = _run_sensor(sensing, twolink, ramp, np.full_like(ramp, 0.5))
        noise[velocity] = np.std(dq_m[2000:] - 0.5)
    assert rms["tracker"] < 0.95 * rms["difference"]
    assert noise["tracker"] < 0.8 * noise["difference"]


def test_measured_velocity_noise_and_seeds(twolink) -> None:
    qs = np.zeros((4000, 2))
    a = _run_sensor(Sensing(q_noise_std=1e-3, dq_noise_std=0.1, seed=3), twolink, qs)
    b = _run_sensor(Sensing(q_noise_std=1e-3, dq_noise_std=0.1, seed=3), twolink, qs)
    c = _run_sensor(Sensing(q_noise_std=1e-3, dq_noise_std=0.1, seed=4), twolink, qs)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])
    np.testing.assert_allclose(a[0][1:].std(axis=0), 1e-3, rtol=0.1)
    np.testing.assert_allclose(a[1][1:].std(axis=0), 0.1, rtol=0.1)


def test_reset_restarts_the_noise(twolink) -> None:
    sensor = Sensing(q_noise_std=1e-3, seed=5).sensor(twolink, DT)
    runs = []
    for _ in range(2):
        sensor.reset(np.zeros(2), np.zeros(2))
        runs.append(np.array([sensor.measure(np.zeros(2), np.zeros(2))[0] for _ in range(5000)]))
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"counts_per_rev": 0}, "counts_per_rev must be an integer >= 1, got 0"),
        ({"delay": -1}, "delay must be an integer >= 0, got -1"),
        ({"delay": 1.5}, "delay must be an integer >= 0, got 1.5"),
        (
            {"velocity": "kalman"},
            "velocity must be one of 'measured', 'difference', 'tracker', got 'kalman'",
        ),
        ({"cutoff_hz": 0.0}, "cutoff_hz must be > 0, got 0.0"),
        ({"q_bias": [0.1, float("nan")]}, "q_bias must be finite, got [0.1, nan]"),
        ({"q_noise_std": -1.0}, "q_noise_std must be >= 0, got -1.0"),
    ],
)
def test_bad_sensing(kwargs, message) -> None:
    with pytest.raises(ConfigError) as info:
        Sensing(**kwargs)
    assert str(info.value) == message


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"delay": -2}, "delay must be an integer >= 0, got -2"),
        ({"time_constant": -1e-3}, "time_constant must be >= 0, got -0.001"),
        ({"rate_limit": 0.0}, "rate_limit must be > 0, got 0.0"),
    ],
)
def test_bad_actuation(kwargs, message) -> None:
    with pytest.raises(ConfigError) as info:
        Actuation(**kwargs)
    assert str(info.value) == message


# ---------------------------------------------------------------- actuation
def test_actuator_lag_is_first_order() -> None:
    act = Actuation(time_constant=5e-3).actuator(2, DT)
    act.apply(np.zeros(2))  # starts holding 0
    out = np.array([act.apply(np.array([1.0, -2.0])).copy() for _ in range(50)])
    k = np.arange(1, 51)[:, None]
    np.testing.assert_allclose(out, (1 - np.exp(-k * DT / 5e-3)) * [1.0, -2.0], atol=1e-12)


def test_actuator_delay_is_exactly_k_samples() -> None:
    act = Actuation(delay=2).actuator(1, DT)
    out = [float(act.apply(np.array([float(i)]))[0]) for i in range(10)]
    assert out == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]


def test_actuator_rate_limit() -> None:
    act = Actuation(rate_limit=[100.0, 1000.0]).actuator(2, DT)
    act.apply(np.zeros(2))
    out = np.array([act.apply(np.array([1.0, 1.0])).copy() for _ in range(20)])
    np.testing.assert_allclose(out[:, 0], np.minimum(0.1 * np.arange(1, 21), 1.0), atol=1e-12)
    np.testing.assert_allclose(out[:, 1], 1.0)  # 1 N·m in one sample at 1000 N·m/s


class Constant(Controller):
    name = "constant"

    def __init__(self, tau):
        super().__init__(len(tau))
        self.tau = np.asarray(tau, dtype=float)

    def compute(self, q, dq, ddq_des, err, dt):
        return self.tau


def test_saturation_comes_before_the_drive(twolink) -> None:
    """The command is clipped at the effort limit; lag and delay keep τ inside it."""
    res = simulate(
        twolink, Constant([500.0, -500.0]), Sinusoid(amplitude=[0, 0]), 0.05,
        torque_limit=[200.0, 100.0], runaway_velocity=1e6,
        actuation=Actuation(delay=1, time_constant=2e-3, rate_limit=5e4),
    )  # fmt: skip
    assert res.saturated_steps == res.t.size
    assert np.all(np.abs(res.tau) <= [200.0, 100.0])
    np.testing.assert_allclose(res.tau[-1], [200.0, -100.0], rtol=1e-6)
    np.testing.assert_allclose(res.tau_cmd, np.tile([500.0, -500.0], (50, 1)))


# ---------------------------------------------------------------- in the loop
def test_ideal_sensing_is_the_exact_loop(twolink) -> None:
    sc = paper_scenario()
    runs = [
        simulate(twolink, ComputedTorque(twolink), sc.reference, 0.5, q0=sc.q0, **kwargs)
        for kwargs in ({}, {"sensing": Sensing(), "actuation": Actuation()})
    ]
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    assert runs[1].q_meas is None and runs[1].dq_meas is None


def test_the_loop_records_what_the_controller_saw(twolink) -> None:
    sc = paper_scenario()
    sensing = Sensing(counts_per_rev=2**12, velocity="difference", cutoff_hz=30.0, delay=2)
    res = simulate(twolink, ComputedTorque(twolink), sc.reference, 0.5, q0=sc.q0, sensing=sensing)
    step = 2 * np.pi / 2**12
    assert res.q_meas is not None and res.dq_meas is not None
    np.testing.assert_allclose(res.q_meas[2:] / step, np.round(res.q_meas[2:] / step), atol=1e-9)
    assert np.max(np.abs(res.q_meas[2:] - res.q[:-2])) <= step / 2 + 1e-12  # two samples late
    assert not np.allclose(res.dq_meas, res.dq)
    cols = res.columns()
    assert "dq_meas[joint1]" in cols and "q_meas[joint2]" in cols
