"""Named scenarios (genfuzz/scenarios.py)."""

from __future__ import annotations

import numpy as np
import pytest

from genfuzz import ConfigError, Robot
from genfuzz.runner import default_scenario
from genfuzz.scenarios import SCENARIOS, parse_scenarios, reference_torque, scenario_variant


def test_parse() -> None:
    assert parse_scenarios("all") == list(SCENARIOS)
    assert parse_scenarios("payload, friction") == ["payload", "friction"]


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            "wind",
            "unknown scenario 'wind'; scenarios: nominal, payload, friction, disturbance (or all)",
        ),
        ("", "--scenario names no scenario, got ''"),
        ("payload,payload", "--scenario names a scenario twice, got 'payload,payload'"),
    ],
)
def test_parse_errors(spec, message) -> None:
    with pytest.raises(ConfigError) as info:
        parse_scenarios(spec)
    assert str(info.value) == message


def test_variants_isolate_one_uncertainty(twolink: Robot) -> None:
    base = default_scenario(twolink)
    tau = reference_torque(twolink, base)
    ref = [base.reference(float(t)) for t in np.linspace(0, base.duration, 400)]
    peak = np.max([np.abs(twolink.inverse_dynamics(r.q, r.dq, r.ddq)) for r in ref], axis=0)
    np.testing.assert_allclose(tau, peak)
    nominal = scenario_variant(twolink, base, "nominal").uncertainty
    assert nominal.payloads == () and nominal.friction is None and nominal.disturbance is None
    payload = scenario_variant(twolink, base, "payload")
    assert payload.uncertainty.payloads == base.uncertainty.payloads
    assert payload.reference == base.reference and payload.duration == base.duration
    friction = scenario_variant(twolink, base, "friction").uncertainty.friction
    assert friction is not None
    np.testing.assert_allclose(friction.coulomb, 0.05 * tau)
    # peak reference speeds of Section 5: 1 and 0.8 rad/s
    np.testing.assert_allclose(friction.viscous * [1.0, 0.8], 0.05 * tau, rtol=1e-4)
    d = scenario_variant(twolink, base, "disturbance").uncertainty.disturbance
    assert d is not None
    np.testing.assert_allclose(d.amplitude, 0.1 * tau)
    assert scenario_variant(twolink, base, "disturbance").name == "disturbance"


def test_payload_needs_a_payload(twolink: Robot) -> None:
    base = scenario_variant(twolink, default_scenario(twolink), "nominal")
    with pytest.raises(ConfigError, match="scenario needs a base scenario with a payload"):
        scenario_variant(twolink, base, "payload")
