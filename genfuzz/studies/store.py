"""The rows of a study on disk: ``rows.jsonl``, append-only, one JSON object a line.

Each row is written, flushed and ``fsync``-ed as it arrives, so whatever
stops the study (Ctrl-C, SIGTERM, a lost scheduler, a power cut) keeps every
row that finished. Rows are keyed by (robot, controller, sample, hash), the
hash covering everything the row depends on but the index (robot, scenario
part of the study file, controller, gains): running the same study again
finds its rows and computes only the missing ones; a row of an edited study
(another hash) is kept in the file but not used.

**Diverged counts as ∞** (one policy for every row and metric,
:func:`finite_row`): a metric that is not a finite number (NaN, ±∞) is
written as ``null``, and a row whose run diverged, or whose tail RMS error is
not finite, has ``"diverged": true``; every reader
(:func:`genfuzz.studies.statistics.values`) counts a diverged row's metrics,
and any ``null`` metric, as +∞. So every row is valid JSON and a diverging
sample is stored like any other.

**Reading back** goes through the input gate (a regular file, not a symbolic
link, within ``GENFUZZ_MAX_ROWS_MB``, UTF-8): a last line cut short by a
crash (no newline at its end) is dropped, and cut off the file before the
next append; any other line that is not a row (not JSON, not an object,
a key missing, a value of the wrong type) is one error naming the line.
"""

from __future__ import annotations

import json
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .. import limits
from .._files import loads_json, read_limited
from ..exceptions import OutputError, RunFolderError
from ..report.files import jsonable

#: File name of the rows in a study folder.
ROWS = "rows.jsonl"

#: A row's key.
Key = tuple[str, str, int, str]

#: Metrics of a row: a finite number, or null (counted as +∞).
ROW_METRICS = ("tail_rms_error", "max_error_tail", "chattering", "peak_torque", "rms_torque")

#: Keys every row has, and the type each must have.
ROW_SCHEMA: dict[str, tuple[type, ...]] = {
    "robot": (str,),
    "controller": (str,),
    "sample": (int,),
    "hash": (str,),
    "diverged": (bool,),
    "saturated": (bool,),
    "x": (dict,),
    "params": (dict,),
    "duration_s": (int, float),
}


def row_key(row: dict[str, Any]) -> Key:
    """(robot, controller, sample, hash) of a row."""
    return (row["robot"], row["controller"], int(row["sample"]), row["hash"])


def finite_row(row: dict[str, Any]) -> dict[str, Any]:
    """``row`` under the policy "diverged counts as ∞" (module docstring): valid JSON."""
    out: dict[str, Any] = jsonable(row)
    if "tail_rms_error" in out and out["tail_rms_error"] is None:
        out["diverged"] = True
    return out


def check_row(row: Any) -> str:
    """Why ``row`` is not a row of ``rows.jsonl`` ('' if it is one)."""
    if not isinstance(row, dict):
        return f"not a JSON object but {type(row).__name__}"
    for key, types in ROW_SCHEMA.items():
        if key not in row:
            return f"no {key!r}"
        value = row[key]
        if not isinstance(value, types) or (bool not in types and isinstance(value, bool)):
            return f"{key!r} is {type(value).__name__}, expected {types[0].__name__}"
    if row["sample"] < 0:
        return f"'sample' is {row['sample']}, expected an index >= 0"
    for key in ROW_METRICS:
        value = row.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            return f"{key!r} is {type(value).__name__}, expected a number or null"
    for name, value in row["x"].items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"'x.{name}' is {type(value).__name__}, expected a number"
    return ""


_MOVE_ROWS = "move the file away to recompute"


def read_jsonl(path: Path, what: str, move: str) -> tuple[list[tuple[int, Any]], int, int]:
    """The lines of a JSON-lines file genfuzz appends to, through the input gate.

    Each line is parsed by ``genfuzz._files.loads_json`` (no ``NaN``, nesting
    within ``GENFUZZ_MAX_DEPTH``). Unlike ``genfuzz._files.read_jsonl``, a
    bad line is not skipped: only a last line cut short (no newline after it)
    is, anything else is refused, so that nothing is recomputed or lost
    silently.

    Args:
        path: The file (missing: no lines).
        what: What it holds, for messages ("rows", "its journal").
        move: What the user can do, appended to a refusal.

    Returns:
        ((line number, parsed value) of each whole non-blank line, bytes of
        whole lines, 1 if a last line was cut short (dropped) else 0).

    Raises:
        RunFolderError: A symbolic link, not a regular file, larger than
            ``GENFUZZ_MAX_ROWS_MB``, or a line that is not UTF-8 JSON.

    """
    if not os.path.lexists(path):
        return [], 0, 0
    if path.is_symlink():
        raise RunFolderError(
            path, f"is a symbolic link; genfuzz reads and appends {what} only in its folder"
        )
    data = read_limited(path, limits.ROWS_MB, RunFolderError)
    raw_lines = data.split(b"\n")
    torn = raw_lines.pop()  # after the last newline: b"" unless a write was cut short
    out: list[tuple[int, Any]] = []
    for number, raw in enumerate(raw_lines, start=1):
        if not raw.strip():
            continue

        def refuse(_: Any, reason: str, number: int = number) -> RunFolderError:
            return RunFolderError(path, f"line {number}: {reason}; {move}")

        out.append((number, loads_json(raw, path, refuse)))
    return out, len(data) - len(torn), 1 if torn else 0


class RowStore:
    """The append-only rows of one study folder.

    Args:
        folder: The study's output folder (created if missing).

    Raises:
        OutputError: ``folder`` is a file, or ``rows.jsonl`` cannot be opened.
        RunFolderError: ``rows.jsonl`` is not a regular file (a symbolic link,
            a FIFO …), is too large or holds a line that is not a row.

    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        if self.folder.is_symlink() or (self.folder.exists() and not self.folder.is_dir()):
            raise OutputError(self.folder, "exists and is not a folder")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.path = self.folder / ROWS
        self.rows: dict[Key, dict[str, Any]] = {}
        self.skipped = 0  # a last line cut short by a crash, dropped
        self._keep = 0  # bytes of whole lines: what a torn last line is cut back to
        for row in self._read():
            self.rows[row_key(row)] = row
        self._fd: int | None = None

    def _read(self) -> Iterator[dict[str, Any]]:
        lines, self._keep, torn = read_jsonl(self.path, "rows", _MOVE_ROWS)
        self.skipped += torn
        for number, row in lines:
            why = check_row(row)
            if why:
                raise RunFolderError(self.path, f"line {number}: not a row ({why}); {_MOVE_ROWS}")
            yield row

    def __contains__(self, key: Key) -> bool:
        return key in self.rows

    def __len__(self) -> int:
        return len(self.rows)

    def _open(self) -> int:
        flags = os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK
        try:
            fd = os.open(self.path, flags | getattr(os, "O_CLOEXEC", 0), 0o666)
        except OSError as exc:
            raise OutputError(self.path, f"cannot be written: {exc.strerror}") from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise RunFolderError(self.path, "not a regular file; genfuzz appends rows to a file")
        os.set_blocking(fd, True)
        if os.fstat(fd).st_size > self._keep:  # a line cut short by a crash: cut it off
            os.ftruncate(fd, self._keep)
        return fd

    def append(self, row: dict[str, Any]) -> None:
        """Write ``row`` durably (write, flush, fsync), :func:`finite_row` first; remember it."""
        row = finite_row(row)
        line = (json.dumps(row, allow_nan=False, separators=(",", ":")) + "\n").encode("utf-8")
        if self._fd is None:
            self._fd = self._open()
        view = memoryview(line)
        while view:
            view = view[os.write(self._fd, view) :]
        os.fsync(self._fd)
        self._keep += len(line)
        self.rows[row_key(row)] = row

    def close(self) -> None:
        """Close the file (rows are already on disk)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> RowStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
