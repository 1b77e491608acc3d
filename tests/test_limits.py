"""genfuzz.limits: each guard documented in docs/limits.md with its default and variable."""

from __future__ import annotations

import pytest

from genfuzz import ConfigError
from genfuzz.limits import JOINTS, LIMITS
from tests.conftest import ROOT


def test_every_guard_is_documented_with_its_default() -> None:
    text = (ROOT / "docs" / "limits.md").read_text(encoding="utf-8")
    for limit in LIMITS:
        row = f"| `{limit.env}` | {limit.default:g} | {limit.unit} | {limit.what} |"
        assert row in text, row
    assert text.count("| `GENFUZZ_") == len(LIMITS)


def test_a_variable_changes_a_limit(monkeypatch) -> None:
    assert JOINTS.value() == 128
    monkeypatch.setenv("GENFUZZ_MAX_JOINTS", "300")
    assert JOINTS.value() == 300
    assert JOINTS.hint() == "limit of 300 joints (set GENFUZZ_MAX_JOINTS to raise it)"


@pytest.mark.parametrize("raw", ["0", "-1", "nan", "inf", "many"])
def test_a_bad_variable_is_one_line(monkeypatch, raw) -> None:
    monkeypatch.setenv("GENFUZZ_MAX_JOINTS", raw)
    with pytest.raises(ConfigError) as info:
        JOINTS.value()
    assert str(info.value) == f"GENFUZZ_MAX_JOINTS={raw!r} must be a finite number > 0"
