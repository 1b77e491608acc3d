"""The rows of a study on disk: ``rows.jsonl``, append-only, one JSON object a line.

Each row is written, flushed and ``fsync``-ed as it arrives, so whatever
stops the study (Ctrl-C, SIGTERM, a lost scheduler, a power cut) keeps every
row that finished. Rows are keyed by (robot, controller, sample, hash), the
hash covering everything the row depends on but the index (robot, scenario
part of the study file, controller, gains): running the same study again
finds its rows and computes only the missing ones; a row of an edited study
(another hash) is kept in the file but not used. A last line cut short by a
crash is ignored (and completed by the next append).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from ..exceptions import OutputError

#: File name of the rows in a study folder.
ROWS = "rows.jsonl"

#: A row's key.
Key = tuple[str, str, int, str]


def row_key(row: dict[str, Any]) -> Key:
    """(robot, controller, sample, hash) of a row."""
    return (row["robot"], row["controller"], int(row["sample"]), row["hash"])


class RowStore:
    """The append-only rows of one study folder.

    Args:
        folder: The study's output folder (created if missing).

    Raises:
        OutputError: ``folder`` is a file, or ``rows.jsonl`` cannot be opened.

    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        if self.folder.exists() and not self.folder.is_dir():
            raise OutputError(self.folder, "exists and is not a folder")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.path = self.folder / ROWS
        self.rows: dict[Key, dict[str, Any]] = {}
        self.skipped = 0  # lines that are not a row (a write cut short)
        for row in self._read():
            self.rows[row_key(row)] = row
        self._fh: IO[str] | None = None

    def _read(self) -> Iterator[dict[str, Any]]:
        if not self.path.exists():
            return
        with open(self.path, encoding="utf-8") as fh:
            for line in fh:
                try:
                    row = json.loads(line)
                    row_key(row)
                except (ValueError, KeyError, TypeError):
                    self.skipped += 1
                    continue
                yield row

    def __contains__(self, key: Key) -> bool:
        return key in self.rows

    def __len__(self) -> int:
        return len(self.rows)

    def append(self, row: dict[str, Any]) -> None:
        """Write ``row`` durably (write, flush, fsync), then remember it."""
        if self._fh is None:
            try:
                self._fh = open(self.path, "a+", encoding="utf-8")
            except OSError as exc:
                raise OutputError(self.path, f"cannot be written: {exc.strerror}") from None
            self._fh.seek(0, os.SEEK_END)
            if self._fh.tell() > 0:  # a line cut short by a crash gets its newline
                self._fh.seek(self._fh.tell() - 1)
                last = self._fh.read(1)
                self._fh.seek(0, os.SEEK_END)
                if last != "\n":
                    self._fh.write("\n")
        line = json.dumps(row, allow_nan=False, separators=(",", ":"))
        self._fh.write(line + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.rows[row_key(row)] = row

    def close(self) -> None:
        """Close the file (rows are already on disk)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> RowStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
