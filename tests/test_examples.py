"""The examples run headless, as a user would start them."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.conftest import ROOT

EXAMPLES = {
    "paper_section5.py": ["--duration", "2"],
    "custom_controller.py": ["--duration", "2"],
    "custom_plant.py": ["--duration", "2"],
    "see_it.py": ["--duration", "1", "--html", "replay.html"],  # headless: the replay only
    "one_arm.py": ["--duration", "1"],
}


def test_every_example_is_listed() -> None:
    assert {p.name for p in (ROOT / "examples").glob("*.py")} == set(EXAMPLES)


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_example_runs(tmp_path, name: str) -> None:
    args = EXAMPLES[name]
    if name == "paper_section5.py":
        args = [*args, "--out", str(tmp_path)]
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / name), *args],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
        env={
            "MPLBACKEND": "Agg",
            "PATH": "/usr/bin:/bin",
            "HOME": str(tmp_path),
            "PYTHONPATH": str(ROOT),  # this checkout, not another installed copy
        },
    )
    assert proc.returncode == 0, proc.stderr
    assert "RMS error" in proc.stdout or "tail RMS" in proc.stdout
    if name == "see_it.py":
        assert (tmp_path / "replay.html").stat().st_size > 850_000


def test_monte_carlo_study_runs(tmp_path) -> None:
    """examples/monte_carlo.toml, as a user runs it, on 2 of its 40 samples.

    The whole study takes a few minutes on two cores (docs/studies.md); CI runs
    the same file with ``--samples 2`` to keep its cost under a minute.
    """
    out = tmp_path / "mc"
    proc = subprocess.run(
        [sys.executable, "-m", "genfuzz", "study", str(ROOT / "examples" / "monte_carlo.toml"),
         "--out", str(out), "--samples", "2", "--scheduler", "serial", "--quiet"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
        env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin", "HOME": str(tmp_path),
             "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "| ur5 | afismc-prior | 2 |" in proc.stdout
    assert len((out / "rows.jsonl").read_text().splitlines()) == 10
    assert (out / "spread_ur5.png").exists() and (out / "sensitivity_ur5.png").exists()
