"""The baselines pdg, smc and slotine-li (genfuzz/controllers/)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from genfuzz import ConfigError, DimensionError, Payload, Robot, Sinusoid, Uncertainty, simulate
from genfuzz.controllers import PDGravity, SlidingMode, SlotineLi
from genfuzz.controllers.slotine_li import adaptation_gain, parameter_scales
from genfuzz.metrics import compute_metrics
from genfuzz.uncertainty import pick_and_place
from tests.conftest import chain_urdf

Q = np.array([0.3, -0.2])
DQ = np.array([0.5, 1.0])


def test_pdg_law(twolink: Robot) -> None:
    c = PDGravity(twolink, kp=[100.0, 50.0], kd=[10.0, 5.0])
    q_des, dq_des = np.array([0.1, 0.1]), np.array([0.0, 0.5])
    tau = c.step(Q, DQ, q_des, dq_des, np.zeros(2), 1e-3)
    expected = twolink.gravity(Q) - [100.0, 50.0] * (Q - q_des) - [10.0, 5.0] * (DQ - dq_des)
    np.testing.assert_allclose(tau, expected, atol=1e-12)


def test_pdg_robot_scaled_gains(twolink: Robot) -> None:
    c = PDGravity.for_robot(twolink, kd=3.0)
    m = np.diag(twolink.mass_matrix(twolink.neutral()))
    np.testing.assert_allclose(c.kp, 50.0 * m)
    np.testing.assert_allclose(c.kd, [3.0, 3.0])


def test_pdg_regulates_on_exact_model(twolink: Robot) -> None:
    ref = Sinusoid(amplitude=np.zeros(2), offset=np.array([0.4, -0.3]))
    r = simulate(twolink, PDGravity.for_robot(twolink), ref, 4.0, q0=np.zeros(2))
    assert np.max(np.abs(r.e[-1])) < 1e-4


def test_smc_law_is_rnea_of_reaching_acceleration(twolink: Robot) -> None:
    c = SlidingMode(twolink, lam=2.0, k=3.0, phi=0.5)
    q_des, dq_des, ddq_des = np.array([0.1, 0.1]), np.array([0.0, 0.5]), np.array([1.0, -1.0])
    e, de = Q - q_des, DQ - dq_des
    s = de + 2.0 * e
    acc = ddq_des - 2.0 * de - 3.0 * np.clip(s / 0.5, -1, 1)
    tau = c.step(Q, DQ, q_des, dq_des, ddq_des, 1e-3)
    np.testing.assert_allclose(tau, twolink.inverse_dynamics(Q, DQ, acc), atol=1e-12)
    np.testing.assert_allclose(c.telemetry()["s"], s)


def test_smc_reaches_the_layer_on_exact_model(twolink: Robot) -> None:
    ref = Sinusoid(amplitude=np.array([0.5, 0.5]))
    r = simulate(twolink, SlidingMode.for_robot(twolink), ref, 2.0, q0=np.array([0.3, -0.3]))
    s = r.telemetry["s"]
    assert np.max(np.abs(s[0])) > 0.1  # starts outside the layer Φ = 0.1
    # ṡ = −K sat(s/Φ) with no model error: deep inside (only the ZOH's error is left)
    assert np.max(np.abs(s[-500:])) < 1e-3 * 0.1


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda r: PDGravity(r, kp=0.0, kd=1.0), "kp must be > 0, got 0.0"),
        (lambda r: PDGravity(r, kp=1.0, kd=[1.0, -1.0]), "kd must be > 0, got [1.0, -1.0]"),
        (lambda r: SlidingMode(r, lam=-1.0), "lam must be > 0, got -1.0"),
        (lambda r: SlidingMode(r, phi=float("nan")), "phi must be finite, got nan"),
        (lambda r: SlotineLi(r, lam=1.0, kd=1.0, gamma=0.0), "gamma must be > 0, got 0.0"),
        (lambda r: PDGravity.for_robot(r, kv=1.0), "unknown gain 'kv'; gains: kp, kd"),
        (lambda r: SlidingMode.for_robot(r, K=1.0), "unknown gain 'K'; gains: lam, k, phi"),
        (
            lambda r: SlotineLi.for_robot(r, gain=1.0),
            "unknown gain 'gain'; gains: lam, kd, gamma",
        ),
    ],
)
def test_gains_are_validated(twolink: Robot, make, message) -> None:
    with pytest.raises(ConfigError) as info:
        make(twolink)
    assert str(info.value) == message


def test_gain_shape_is_checked(twolink: Robot) -> None:
    with pytest.raises(DimensionError, match=r"k must have shape \(2,\), got \(3,\)"):
        SlidingMode(twolink, k=[1.0, 2.0, 3.0])


@pytest.mark.parametrize(
    "kinds", [["revolute", "revolute"], ["revolute", "continuous", "prismatic"]]
)
def test_slotine_li_regressor_is_christoffel_form(write_urdf, kinds) -> None:
    robot = Robot.from_urdf(write_urdf(chain_urdf(kinds, masses=[1.0, 2.0, 0.5][: len(kinds)])))
    n = robot.n
    rng = np.random.default_rng(1)
    q, dq, dq_r, ddq_r = (rng.normal(size=n) for _ in range(4))
    c = SlotineLi.for_robot(robot)
    y = c.regressor(q, dq, dq_r, ddq_r)
    qp = robot.configuration(q)
    coriolis = pin.computeCoriolisMatrix(robot.model, robot.data, qp, dq)
    expected = robot.mass_matrix(q) @ ddq_r + coriolis @ dq_r + robot.gravity(q)
    np.testing.assert_allclose(y @ robot.dynamic_parameters(), expected, atol=1e-10)
    # Ṁ − 2C skew-symmetric: the property the Slotine–Li proof needs.
    h = 1e-6
    mdot = (robot.mass_matrix(q + h * dq) - robot.mass_matrix(q - h * dq)) / (2 * h)
    skew = mdot - 2 * coriolis
    np.testing.assert_allclose(skew, -skew.T, atol=1e-6)


def test_slotine_li_adaptation_gain_scaling(twolink: Robot) -> None:
    reach, sigma = parameter_scales(twolink)
    assert reach == pytest.approx(1.8)
    np.testing.assert_allclose(sigma[:4], [1.0, 1.8, 1.8, 1.8])
    np.testing.assert_allclose(sigma[4:10], 1.8**2)
    gamma = adaptation_gain(twolink, 3.0)
    np.testing.assert_allclose(gamma, 3.0 * sigma**2 / (2.0 * 9.81 * 1.8))


def test_slotine_li_starts_at_nominal_and_learns_payload(twolink: Robot) -> None:
    ref = Sinusoid(amplitude=np.array([1.0, 0.8]), phase=np.array([0.0, np.pi / 2]))
    payload = pick_and_place()
    tail = {}
    for gamma in (1e-6, 3.0):
        c = SlotineLi.for_robot(twolink, gamma=gamma)
        np.testing.assert_array_equal(c.pi_hat, twolink.dynamic_parameters())
        # the final pick-and-place masses, from t = 0
        shifted = Uncertainty(
            payloads=tuple(Payload(p.joint, [0.0], [p.masses[-1]], p.point) for p in payload)
        )
        r = simulate(twolink, c, ref, 8.0, uncertainty=shifted)
        tail[gamma] = max(compute_metrics(r, 2.0).rms_error_tail)
        assert r.telemetry["pi_change"][-1, 0] > (0.0 if gamma > 1 else -1.0)
    assert tail[3.0] < 0.3 * tail[1e-6]
