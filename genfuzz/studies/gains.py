"""Gains files: ``[controllers.NAME]`` tables of a study file, and nothing else.

``genfuzz tune`` writes one; ``genfuzz run --gains``, ``genfuzz compare
--gains``, ``genfuzz study --gains`` and a study file's ``[study] gains =
"FILE"`` read it. Its schema is the ``[controllers.*]`` part of
:mod:`genfuzz.config`, so its tables can also be pasted into any study file::

    # genfuzz tune ur5 --controller afismc --trials 60 (p95 tail RMS 0.012 rad)
    [controllers.afismc]
    c = 12.5
    k = 6.1
    phi = [0.05, 0.05, 0.05, 0.05, 0.05, 0.05]
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Study, parse_study
from ..exceptions import ConfigError
from ..report import atomic_open

#: Gain overrides per controller name.
Gains = dict[str, dict[str, Any]]


def load_gains(path: str | Path) -> Gains:
    """The gains of a gains file.

    Raises:
        ConfigError: Unreadable file, invalid TOML, a key other than
            ``controllers``, or an unknown controller.

    """
    from .. import limits
    from .._files import read_toml

    path = Path(path)

    def refuse(where: Any, reason: str) -> ConfigError:
        return ConfigError("--gains", str(where), "", message=f"{where}: {reason}")

    data, _ = read_toml(path, limits.GAINS_MB, refuse)
    other = [k for k in data if k != "controllers"]
    if other:
        raise ConfigError(
            "--gains",
            str(path),
            "",
            message=f"{path}: a gains file holds only [controllers.NAME] tables, "
            f"found {other[0]!r}",
        )
    study = parse_study(data, source=str(path))
    return {name: dict(g) for name, g in study.controllers.items()}


def with_gains(study: Study, gains: Mapping[str, Mapping[str, Any]], names: Sequence[str]) -> Study:
    """``study`` with ``gains`` over its own for the controllers ``names`` (which run)."""
    controllers = {name: dict(study.controllers.get(name, {})) for name in names}
    for name in names:
        controllers[name].update(gains.get(name, {}))
    return replace(study, controllers=controllers)


def write_gains(path: str | Path, gains: Gains, header: Sequence[str] = ()) -> Path:
    """Write ``gains`` as a gains file, ``header`` lines as comments above.

    A header line holding a line break (an ``--out`` of a newline) becomes
    several comment lines, and any other control character a ``?``, so the
    header never leaves the comments.
    """
    lines = [
        "# " + "".join(c if c.isprintable() or c == "\t" else "?" for c in part)
        for line in header
        for part in (str(line).splitlines() or [""])
    ]
    for name, table in gains.items():
        lines += ["", f"[controllers.{name}]"]
        for key, value in table.items():
            lines.append(f"{key} = {_toml(value)}")
    with atomic_open(path) as fh:
        fh.write("\n".join(lines).lstrip("\n") + "\n")
    return Path(path)


def _toml(value: Any) -> str:
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml(v) for v in np.asarray(value).tolist()) + "]"
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    x = float(value)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)
