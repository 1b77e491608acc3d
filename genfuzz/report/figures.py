"""Figures of a run, in the style of the paper's Figs. 6–7, written as PNG."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..result import SimResult
from ..robot import effort_unit, unit_label
from .files import atomic_open

#: Most points drawn per line (series are decimated beyond).
MAX_POINTS = 3000


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def preload() -> None:
    """Import matplotlib (Agg) and load its font now, before the first figure (a worker's start)."""
    plt = _pyplot()
    fig = plt.figure(figsize=(1, 1))
    fig.text(0.5, 0.5, "q̇ τ ‖θ‖")  # the default font, loaded and cached
    fig.canvas.draw()
    plt.close(fig)


def _every(result: SimResult) -> int:
    return max(1, result.t.size // MAX_POINTS)


def _save(fig: Any, path: Path) -> Path:
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=110)
    _pyplot().close(fig)
    return path


def _units(result: SimResult, units: Sequence[str] | None) -> list[str]:
    """Position unit per joint, ``"rad"`` or ``"m"`` (all ``"rad"`` if not given)."""
    return list(units) if units is not None else ["rad"] * result.n


def tracking_figure(
    result: SimResult, path: str | Path, units: Sequence[str] | None = None
) -> Path:
    """Per joint: q with q_d, q̇ with q̇_d, and τ (the paper's Figs. 6–7).

    Where the controller saw another q̇ than the true one (sensing not
    ideal), the q̇ panel shows the measured q̇ too; where the drives applied
    another τ than commanded, the τ panel shows the command too. ``units``:
    each joint's position unit, ``"rad"`` or ``"m"`` (prismatic), for the
    axis labels (``Robot.units``).
    """
    plt = _pyplot()
    n, k = result.n, _every(result)
    units = _units(result, units)
    t = result.t[::k]
    fig, axes = plt.subplots(n, 3, figsize=(13, 1.9 * n + 1.0), sharex=True, squeeze=False)
    commanded = bool(np.any(result.tau_cmd != result.tau))
    for j, name in enumerate(result.joint_names):
        ax = axes[j]
        ax[0].plot(t, result.q_des[::k, j], "k-", lw=1.2, label="desired")
        ax[0].plot(t, result.q[::k, j], "C3--", lw=1.0, label="actual")
        ax[1].plot(t, result.dq_des[::k, j], "k-", lw=1.2, label="desired")
        ax[1].plot(t, result.dq[::k, j], "C3--", lw=1.0, label="actual")
        if result.dq_meas is not None:  # on top: where it leaves the true q̇, it shows
            ax[1].plot(t, result.dq_meas[::k, j], "C2-", lw=0.6, alpha=0.9, label="measured")
        if commanded:
            ax[2].plot(t, result.tau_cmd[::k, j], "C1-", lw=0.6, alpha=0.8, label="commanded")
        ax[2].plot(t, result.tau[::k, j], "C0-", lw=0.8, label="applied")
        ax[0].set_ylabel(f"{name}\nq [{units[j]}]")
        ax[1].set_ylabel(f"q̇ [{units[j]}/s]")
        ax[2].set_ylabel(f"τ [{effort_unit(units[j])}]")
    axes[0, 0].legend(loc="upper right", fontsize=8)
    if result.dq_meas is not None:
        axes[0, 1].legend(loc="upper right", fontsize=8)
    if commanded:
        axes[0, 2].legend(loc="upper right", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    fig.suptitle(_title(result, "tracking"))
    _margins(fig, left=1.0, right=0.2, top=0.5, bottom=0.5, wspace=0.3, hspace=0.12)
    return _save(fig, Path(path))


def adaptation_figure(
    result: SimResult, path: str | Path, units: Sequence[str] | None = None
) -> Path:
    """E per joint, and for an adaptive controller s, ρ, ‖θ_f‖ and ‖θ_m‖.

    ``units``: each joint's position unit (see :func:`tracking_figure`).
    """
    plt = _pyplot()
    k = _every(result)
    t = result.t[::k]
    label = unit_label(_units(result, units))
    panels: list[tuple[str, np.ndarray, Sequence[str]]] = [
        (f"e = q − q_d [{label}]", result.e, result.joint_names)
    ]
    labels = {
        "s": "sliding variable s",
        "rho": f"adaptive bound ρ [{label}/s²]",
        "theta_f_norm": "‖θ_f,i‖",
        "theta_m_norm": "‖θ_m,ij‖",
    }
    for key, label in labels.items():
        if key in result.telemetry:
            arr = result.telemetry[key]
            panels.append((label, arr, result._labels(arr.shape[1])))
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 2.3 * len(panels) + 0.8), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, (label, arr, names) in zip(axes, panels):
        for j in range(arr.shape[1]):
            ax.plot(t, arr[::k, j], lw=0.9, label=names[j])
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if arr.shape[1] <= 12:
            # The legend spans the panel's width: room above the curves so it hides none.
            low, high = ax.get_ylim()
            ax.set_ylim(low, high + 0.3 * (high - low))
            ax.legend(loc="upper right", fontsize=7, ncol=min(arr.shape[1], 7))
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(_title(result, "error and adaptation"))
    _margins(fig, left=0.8, right=0.2, top=0.5, bottom=0.5, wspace=0.0, hspace=0.12)
    return _save(fig, Path(path))


def error_comparison_figure(
    results: Sequence[SimResult], path: str | Path, units: Sequence[str] | None = None
) -> Path:
    """Tracking error of each joint, one line per controller.

    ``units``: each joint's position unit (see :func:`tracking_figure`).
    """
    plt = _pyplot()
    n = results[0].n
    joint_units = _units(results[0], units)
    fig, axes = plt.subplots(n, 1, figsize=(10, 1.8 * n + 1.0), sharex=True, squeeze=False)
    for r in results:
        k = _every(r)
        for j in range(n):
            axes[j, 0].plot(r.t[::k], r.e[::k, j], lw=0.9, label=r.controller)
    for j, name in enumerate(results[0].joint_names):
        axes[j, 0].set_ylabel(f"{name}\ne [{joint_units[j]}]")
        axes[j, 0].grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("tracking error e = q − q_d")
    _margins(fig, left=1.0, right=0.2, top=0.5, bottom=0.5, wspace=0.0, hspace=0.12)
    return _save(fig, Path(path))


def _margins(
    fig: Any, left: float, right: float, top: float, bottom: float, wspace: float, hspace: float
) -> None:
    """Fixed margins in inches: no layout pass (tight/constrained layout is a second draw)."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(
        left=left / w,
        right=1 - right / w,
        top=1 - top / h,
        bottom=bottom / h,
        wspace=wspace,
        hspace=hspace,
    )


def _title(result: SimResult, what: str) -> str:
    extra = f" — {result.message}" if result.message else ""
    return f"{result.controller}: {what}{extra}"
