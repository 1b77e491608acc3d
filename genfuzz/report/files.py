"""Run files: time-series CSV and summary JSON, each written atomically."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import IO, Any

import numpy as np

from .._files import atomic_open
from ..result import SimResult

__all__ = ["atomic_open", "jsonable", "read_result_csv", "write_json", "write_result_csv"]


def jsonable(value: Any) -> Any:
    """``value`` with numpy types as Python ones and non-finite floats as None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        x = float(value)
        return x if math.isfinite(x) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, Path):
        return str(value)
    return value


def write_json(path: str | Path, data: Any) -> Path:
    """Write ``data`` as indented JSON, atomically."""
    with atomic_open(path) as fh:
        json.dump(jsonable(data), fh, indent=2, allow_nan=False)
        fh.write("\n")
    return Path(path)


def write_result_csv(path: str | Path, result: SimResult) -> Path:
    """Write every series of ``result`` as CSV, one row per sample, atomically."""
    cols = result.columns()
    header = ",".join(f'"{c}"' if "," in c else c for c in cols)
    data = np.column_stack(list(cols.values())) if result.t.size else np.empty((0, len(cols)))
    with atomic_open(path) as fh:
        fh.write(header + "\n")
        _write_rows(fh, data)
    return Path(path)


def _write_rows(fh: IO[Any], data: np.ndarray, chunk: int = 2048) -> None:
    """Rows as ``%.9g`` joined by commas: np.savetxt's text, formatted a chunk at a time."""
    if data.shape[0] == 0:
        return
    row = ",".join(["%.9g"] * data.shape[1]) + "\n"
    for start in range(0, data.shape[0], chunk):
        block = data[start : start + chunk]
        fh.write((row * block.shape[0]) % tuple(block.ravel().tolist()))


def read_result_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a CSV written by :func:`write_result_csv` back into named columns."""
    import csv

    from .. import limits
    from .._files import open_text
    from ..exceptions import RunFolderError

    with open_text(path, limits.RUN_FILE_MB, RunFolderError) as fh, warnings.catch_warnings():
        header = next(csv.reader([fh.readline()]))
        warnings.filterwarnings("ignore", "loadtxt: input contained no data", UserWarning)
        data = np.loadtxt(fh, delimiter=",", ndmin=2)  # a run cut at its start has no rows
    if data.size == 0:
        data = np.empty((0, len(header)))
    return {name: data[:, i] for i, name in enumerate(header)}
