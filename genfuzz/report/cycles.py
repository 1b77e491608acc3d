"""A robot's cycle figures: genfuzz's compute time, the robot's periods, the ticks missed.

Written beside a run on a robot (:class:`~genfuzz.plants.FrankaPlant`) as
``cycles_<name>.csv`` (one row per cycle) and ``cycles_<name>.png``; the
summary figures are in ``summary.json`` (the plant's report, ``controllers.<name>.plant``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .figures import _pyplot, _save
from .files import atomic_open

#: Columns of ``cycles_<name>.csv``.
CYCLE_COLUMNS = ("cycle", "t", "period_ms", "compute_ms", "missed")


def write_cycles_csv(path: str | Path, cycles: Mapping[str, Any]) -> Path:
    """One row per cycle: the robot's time t [s] after it, its period and genfuzz's compute [ms].

    ``cycles`` holds ``period_s`` and ``compute_s`` (:meth:`FrankaPlant.cycles`),
    each (cycles,); ``missed`` is the ticks the period says were missed.
    """
    period = np.asarray(cycles["period_s"], dtype=float)
    compute = np.asarray(cycles["compute_s"], dtype=float)[: period.size]
    t = np.cumsum(period)
    missed = np.maximum(np.rint(period / 1e-3) - 1, 0).astype(int)
    with atomic_open(path) as fh:
        fh.write(",".join(CYCLE_COLUMNS) + "\n")
        for k in range(period.size):
            fh.write(f"{k},{t[k]:.6f},{period[k] * 1e3:.4f},{compute[k] * 1e3:.4f},{missed[k]}\n")
    return Path(path)


def cycles_figure(name: str, cycles: Mapping[str, Any], path: str | Path) -> Path:
    """Compute time per cycle with its budget, the robot's periods, and their histogram."""
    plt = _pyplot()
    period = np.asarray(cycles["period_s"], dtype=float) * 1e3
    compute = np.asarray(cycles["compute_s"], dtype=float)[: period.size] * 1e3
    report = cycles.get("report", {})
    budget = report.get("budget_ms")
    t = np.cumsum(period) * 1e-3
    fig, axes = plt.subplots(3, 1, figsize=(9, 7.5))
    axes[0].plot(t, compute, lw=0.6)
    if budget:
        axes[0].axhline(budget, color="r", lw=0.8, ls="--", label=f"budget {budget:g} ms")
        axes[0].legend(loc="upper right")
    axes[0].set_ylabel("compute [ms]")
    axes[0].set_title(
        f"{name}: {period.size} cycles, {report.get('missed_ticks', 0)} ticks missed, "
        f"{report.get('over_budget', 0)} cycles over budget"
    )
    axes[1].plot(t, period, lw=0.6, color="C1")
    axes[1].set_ylabel("robot period [ms]")
    axes[1].set_xlabel("robot time [s]")
    if compute.size:
        axes[2].hist(compute, bins=100, log=True)
        for p in (50.0, 99.0, 99.9):
            axes[2].axvline(float(np.percentile(compute, p)), color="k", lw=0.6, ls=":")
    axes[2].set_xlabel("compute [ms] (dotted: p50, p99, p99.9)")
    axes[2].set_ylabel("cycles")
    fig.tight_layout()
    return _save(fig, Path(path))
