"""Figures of a study (matplotlib, Agg): the spread per controller, and where each breaks."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .spec import UNITS
from .statistics import METRICS, values


def _log_scale(ax: Any, data: Sequence[np.ndarray]) -> None:
    """A log y axis where some value is finite and > 0 (every sample diverged: linear)."""
    if any(np.any(np.isfinite(d) & (d > 0)) for d in data):
        ax.set_yscale("log")


def _palette(controllers: Sequence[str]) -> dict[str, str]:
    colours = [f"C{i}" for i in range(10) if i != 3]  # no red: red marks divergence
    return {c: colours[i % len(colours)] for i, c in enumerate(controllers)}


def spread_figure(rows: Sequence[dict[str, Any]], path: str | Path, title: str = "") -> Path:
    """Box plots per controller of tail RMS e, chattering and peak |τ| (one robot's rows).

    Boxes span the quartiles, whiskers the 5th and 95th percentiles, dots the
    samples beyond; diverged samples are not drawn, their count is under the name.
    """
    from ..report.figures import _pyplot, _save

    plt = _pyplot()
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    fig, axes = plt.subplots(1, len(METRICS), figsize=(4.2 * len(METRICS), 4.2), squeeze=False)
    colours = _palette(controllers)
    for ax, (key, label, unit) in zip(axes[0], METRICS):
        data, labels = [], []
        for c in controllers:
            x = values([r for r in rows if r["controller"] == c], key)
            bad = int(np.sum(~np.isfinite(x)))
            data.append(x[np.isfinite(x)])
            labels.append(c + (f"\n({bad} div.)" if bad else ""))
        box = ax.boxplot(
            [d if d.size else np.array([math.nan]) for d in data],
            whis=(5, 95),
            patch_artist=True,
            widths=0.6,
            flierprops={"markersize": 2, "alpha": 0.5},
        )
        for patch, c in zip(box["boxes"], controllers):
            patch.set_facecolor(colours[c])
            patch.set_alpha(0.55)
        ax.set_xticks(range(1, len(controllers) + 1))
        ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=8)
        if key != "peak_torque":
            _log_scale(ax, data)
        ax.set_ylabel(f"{label} [{unit}]")
        ax.grid(alpha=0.3, axis="y", which="both")
    fig.suptitle(title or "spread over the samples (box: quartiles, whiskers: 5–95 %)")
    fig.tight_layout()
    return _save(fig, Path(path))


def sensitivity_figure(
    rows: Sequence[dict[str, Any]], path: str | Path, title: str = ""
) -> Path | None:
    """Tail RMS e against each sampled parameter, a panel each, coloured per controller.

    Each controller's dots carry a line through the medians of 8 bins of the
    parameter; a diverged sample is a red x at the top of its panel.
    Returns None when the study samples no parameter.
    """
    from ..report.figures import _pyplot, _save

    names = sorted({k for r in rows for k in r["x"]})
    names = [n for n in names if len({r["x"].get(n) for r in rows}) > 1]
    if not names:
        return None
    plt = _pyplot()
    cols = min(3, len(names))
    nrows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.4 * cols, 3.4 * nrows), squeeze=False)
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    colours = _palette(controllers)
    y_all = values(rows, "tail_rms_error")
    finite = y_all[np.isfinite(y_all)]
    top = float(finite.max()) * 2.0 if finite.size else 1.0
    for ax, name in zip(axes.flat, names):
        for c in controllers:
            group = [r for r in rows if r["controller"] == c and name in r["x"]]
            x = np.array([r["x"][name] for r in group])
            y = values(group, "tail_rms_error")
            ok = np.isfinite(y)
            ax.plot(x[ok], y[ok], ".", ms=3, alpha=0.45, color=colours[c], label=c)
            if (~ok).any():
                ax.plot(x[~ok], np.full((~ok).sum(), top), "rx", ms=5)
            _binned_median(ax, x, y, colours[c])
        ax.set_yscale("log")
        unit = UNITS.get(name.removesuffix(".rms").removesuffix(".total"), "")
        label = name.replace(".rms", " (RMS over joints)").replace(
            ".mass.total", ".mass (of the moving mass)"
        )
        ax.set_xlabel(f"{label} [{unit}]" if unit else label)
        ax.set_ylabel("tail RMS e [rad]")
        ax.grid(alpha=0.3, which="both")
    for ax in list(axes.flat)[len(names) :]:
        ax.set_visible(False)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper right", fontsize=8, markerscale=3)
    fig.suptitle(title or "tail RMS error against each sampled parameter (red x: diverged)")
    fig.tight_layout(rect=(0, 0, 0.92, 1))
    return _save(fig, Path(path))


def _binned_median(ax: Any, x: np.ndarray, y: np.ndarray, colour: str, bins: int = 8) -> None:
    if x.size < 2 * bins or np.ptp(x) == 0:
        return
    edges = np.quantile(x, np.linspace(0, 1, bins + 1))
    centres, medians = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = (x >= lo) & (x <= hi)
        if inside.sum() >= 2:
            centres.append(0.5 * (lo + hi))
            medians.append(float(np.quantile(y[inside], 0.5, method="inverted_cdf")))
    medians_arr = np.array(medians)
    ok = np.isfinite(medians_arr)
    ax.plot(np.array(centres)[ok], medians_arr[ok], "-", color=colour, lw=1.6)


def comparison_figure(
    groups: dict[str, Sequence[dict[str, Any]]], path: str | Path, title: str = ""
) -> Path:
    """Box plots of tail RMS e and chattering for named sets of rows (e.g. default vs tuned)."""
    from ..report.figures import _pyplot, _save

    plt = _pyplot()
    names = list(groups)
    fig, axes = plt.subplots(1, 2, figsize=(8.4, 4.0), squeeze=False)
    for ax, (key, label, unit) in zip(axes[0], METRICS[:2]):
        data = []
        for name in names:
            x = values(groups[name], key)
            data.append(x[np.isfinite(x)] if np.isfinite(x).any() else np.array([math.nan]))
        box = ax.boxplot(data, whis=(5, 95), patch_artist=True, widths=0.6)
        for patch, colour in zip(box["boxes"], _palette(names).values()):
            patch.set_facecolor(colour)
            patch.set_alpha(0.55)
        ax.set_xticks(range(1, len(names) + 1))
        ax.set_xticklabels(names, fontsize=9)
        _log_scale(ax, data)
        ax.set_ylabel(f"{label} [{unit}]")
        ax.grid(alpha=0.3, axis="y", which="both")
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, Path(path))
