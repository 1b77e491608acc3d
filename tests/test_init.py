"""genfuzz/__init__.py: the public API is what users call, sorted, and every name resolves."""

from __future__ import annotations

import inspect

import genfuzz
from genfuzz import exceptions
from tests.conftest import loaded_after


def test_all_is_sorted_unique_and_resolves() -> None:
    assert genfuzz.__all__ == sorted(set(genfuzz.__all__))
    missing = [name for name in genfuzz.__all__ if not hasattr(genfuzz, name)]
    assert not missing


def test_all_holds_what_users_call() -> None:
    wanted = {
        # controllers, the baselines included
        "Controller",
        "StepController",
        "AdaptiveFuzzyISMC",
        "ComputedTorque",
        "PDGravity",
        "SlidingMode",
        "SlotineLi",
        # the loop: plants, sensing, actuation, reference, simulate
        "Plant",
        "PinocchioPlant",
        "MuJoCoPlant",
        "Sensing",
        "Actuation",
        "Sinusoid",
        "CsvReference",
        "simulate",
        "simulate_scenario",
        "Scenario",
        "load_robot",
        "Robot",
    }
    errors = {
        name
        for name, value in vars(exceptions).items()
        if inspect.isclass(value)
        and issubclass(value, (exceptions.GenfuzzError, Warning))
        and value.__module__ == exceptions.__name__
    }
    assert wanted | errors <= set(genfuzz.__all__)


def test_all_holds_no_internals() -> None:
    assert [n for n in genfuzz.__all__ if n.startswith("_") and n != "__version__"] == []
    for internal in ("CONTROLLERS", "ADAPTIVE", "parse_controllers", "build_summary", "run"):
        assert internal not in genfuzz.__all__


def test_importing_genfuzz_leaves_the_optional_parts_unloaded() -> None:
    assert loaded_after("genfuzz", ("mujoco", "meshcat", "optuna", "distributed")) == []
