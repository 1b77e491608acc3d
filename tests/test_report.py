"""genfuzz.report: the figures' axis labels carry each joint's units."""

from __future__ import annotations

import numpy as np
import pytest

from genfuzz.report import figures
from genfuzz.result import SimResult


def _result(n: int = 2) -> SimResult:
    t = np.linspace(0.0, 1.0, 11)
    z = np.zeros((t.size, n))
    return SimResult(
        controller="ctc",
        joint_names=["slide", "hinge"][:n],
        dt=0.1,
        t=t,
        q=z,
        dq=z,
        q_des=z,
        dq_des=z,
        tau=z,
        tau_cmd=z,
    )


@pytest.fixture
def labels(monkeypatch):
    drawn: list[list[str]] = []

    def save(fig, path):
        drawn.append([ax.get_ylabel() for ax in fig.axes])
        figures._pyplot().close(fig)
        return path

    monkeypatch.setattr(figures, "_save", save)
    return drawn


def test_prismatic_joint_is_labelled_in_metres_and_newtons(labels, tmp_path) -> None:
    figures.tracking_figure(_result(), tmp_path / "t.png", ["m", "rad"])
    assert labels[0] == [
        "slide\nq [m]",
        "q̇ [m/s]",
        "τ [N]",
        "hinge\nq [rad]",
        "q̇ [rad/s]",
        "τ [N·m]",
    ]
    figures.error_comparison_figure([_result()], tmp_path / "e.png", ["m", "rad"])
    assert labels[1] == ["slide\ne [m]", "hinge\ne [rad]"]
    figures.adaptation_figure(_result(), tmp_path / "a.png", ["m", "rad"])
    assert labels[2][0] == "e = q − q_d [m|rad]"


def test_labels_default_to_radians(labels, tmp_path) -> None:
    figures.tracking_figure(_result(1), tmp_path / "t.png")
    assert labels[0] == ["slide\nq [rad]", "q̇ [rad/s]", "τ [N·m]"]
