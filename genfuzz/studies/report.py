"""The report of a study: ``study.json`` (statistics) and ``study.md`` (table, figures)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from .._version import __version__
from .statistics import CONFIDENCE, METRICS


def markdown_table(stats: Sequence[dict[str, Any]]) -> str:
    """One line per robot × controller: median [CI], p95 [CI], worst of each metric, rates."""
    head = ["robot", "controller", "n"]
    for _, label, unit in METRICS:
        head += [f"{label} median [{unit}]", f"{label} p95", f"{label} worst"]
    head += ["diverged", "saturated"]
    lines = ["| " + " | ".join(head) + " |", "|---|---|---:|" + "---:|" * (len(head) - 3)]
    for s in stats:
        cells = [s["robot"], s["controller"], str(s["samples"])]
        for key, _, _ in METRICS:
            m = s[key]
            cells += [
                f"{_num(m['median'])} [{_num(m['median_ci'][0])}, {_num(m['median_ci'][1])}]",
                f"{_num(m['p95'])} [{_num(m['p95_ci'][0])}, {_num(m['p95_ci'][1])}]",
                _num(m["worst"]),
            ]
        cells += [f"{100 * s['diverged_rate']:.1f} %", f"{100 * s['saturated_rate']:.1f} %"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def markdown_report(
    stats: Sequence[dict[str, Any]],
    *,
    command: str = "",
    description: Sequence[str] = (),
    figures: Sequence[tuple[str, str]] = (),
    throughput: str = "",
) -> str:
    """The Markdown report.

    Args:
        stats: Statistics of :func:`~genfuzz.studies.statistics.summarize_rows`.
        command: The command line, quoted.
        description: Lines describing the study (samples, distributions, …).
        figures: (caption, relative path) of each figure.
        throughput: A line about the run's speed.

    """
    parts = ["# Monte Carlo study", ""]
    if command:
        parts += [f"Produced by (genfuzz {__version__}):", "", "```bash", command, "```", ""]
    parts += [f"- {line}" for line in description]
    if throughput:
        parts.append(f"- {throughput}")
    parts += [
        "",
        "Per robot and controller over the samples: median and 95th percentile "
        f"(brackets: {100 * CONFIDENCE:.0f} % percentile-bootstrap intervals) and the worst "
        "sample of the tail RMS error (RMS over joints), the chattering (total "
        "variation of τ per second, summed over joints) and the peak |τ| (any joint). "
        "A diverged sample counts as an infinite error (∞). Saturated: the torque hit "
        "its limit on some step.",
        "",
        markdown_table(stats),
        "",
    ]
    for caption, path in figures:
        parts += [f"![{caption}]({path})", ""]
    return "\n".join(parts).rstrip() + "\n"


def _num(x: Any) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if math.isinf(x):
        return "∞"
    if x == 0:
        return "0"
    if abs(x) >= 1e6:  # never hundreds of digits (−1e308)
        return f"{x:.3g}"
    if abs(x) >= 100:
        return f"{x:.0f}"
    if abs(x) >= 1e-3:
        return f"{x:.3g}"
    return f"{x:.2e}"
