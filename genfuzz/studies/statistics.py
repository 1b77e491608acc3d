"""What a study answers: per robot × controller, the spread of each metric over samples.

For tail RMS error [rad], chattering (total variation of τ per second,
summed over joints) [N·m/s] and peak |τ| [N·m]: the median, the 95th
percentile and the worst sample, with percentile-bootstrap 95 % confidence
intervals of the median and the p95; and the failure rates (diverged, torque
saturated on some step).

Quantiles are sample values (``numpy.quantile(method="inverted_cdf")``, no
interpolation), so a diverged sample, counted as an infinite error, makes
the quantiles it reaches infinite rather than being dropped: a controller
that diverges on more than 5 % of the samples has p95 = ∞.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from typing import Any

import numpy as np

#: Metrics summarised: row key, label, unit.
METRICS: tuple[tuple[str, str, str], ...] = (
    ("tail_rms_error", "tail RMS e", "rad"),
    ("chattering", "TV(τ)/s", "N·m/s"),
    ("peak_torque", "peak |τ|", "N·m"),
)

#: Bootstrap resamples and confidence level.
BOOTSTRAP, CONFIDENCE = 2000, 0.95


def quantile(x: np.ndarray, q: float) -> float:
    """The ``q`` quantile of ``x`` as a sample value (inf allowed)."""
    return float(np.quantile(x, q, method="inverted_cdf"))


def values(rows: Sequence[dict[str, Any]], key: str) -> np.ndarray:
    """``key`` of each row; a diverged row's (or a missing value) is +inf."""
    out = np.empty(len(rows))
    for i, r in enumerate(rows):
        v = r.get(key)
        out[i] = math.inf if r["diverged"] or v is None else float(v)
    return out


def bootstrap_ci(
    x: np.ndarray, q: float, rng: np.random.Generator, n: int = BOOTSTRAP
) -> tuple[float, float]:
    """Percentile-bootstrap interval (level :data:`CONFIDENCE`) of the ``q`` quantile of ``x``."""
    if x.size == 0:
        return (math.nan, math.nan)
    idx = rng.integers(x.size, size=(n, x.size))
    stats = np.quantile(x[idx], q, axis=1, method="inverted_cdf")
    alpha = (1.0 - CONFIDENCE) / 2.0
    return (quantile(stats, alpha), quantile(stats, 1.0 - alpha))


def summarize_group(rows: Sequence[dict[str, Any]], seed: int = 0) -> dict[str, Any]:
    """Statistics of one robot × controller's rows (see the module docstring).

    Args:
        rows: Its rows, one per sample.
        seed: Seed of the bootstrap (with the robot and controller names).

    """
    if not rows:
        return {"samples": 0}
    robot, controller = rows[0]["robot"], rows[0]["controller"]
    out: dict[str, Any] = {
        "robot": robot,
        "controller": controller,
        "samples": len(rows),
        "diverged_rate": float(np.mean([bool(r["diverged"]) for r in rows])),
        "saturated_rate": float(np.mean([bool(r["saturated"]) for r in rows])),
    }
    for key, _, _ in METRICS:
        x = values(rows, key)
        rng = np.random.default_rng([seed, zlib.crc32(f"{robot}/{controller}/{key}".encode())])
        out[key] = {
            "median": quantile(x, 0.5),
            "p95": quantile(x, 0.95),
            "worst": float(np.max(x)),
            "median_ci": list(bootstrap_ci(x, 0.5, rng)),
            "p95_ci": list(bootstrap_ci(x, 0.95, rng)),
            "mean_finite": float(np.mean(x[np.isfinite(x)])) if np.isfinite(x).any() else None,
        }
    return out


def summarize_rows(rows: Sequence[dict[str, Any]], seed: int = 0) -> list[dict[str, Any]]:
    """:func:`summarize_group` for each robot × controller, in the rows' order."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["robot"], r["controller"]), []).append(r)
    return [summarize_group(g, seed) for g in groups.values()]
