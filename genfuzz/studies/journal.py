"""A tuning's ``optuna.journal``, checked before optuna replays it.

Optuna's ``JournalFileBackend`` appends one JSON object a line (an
operation: create a study, a trial, set a parameter, tell a value). A tuning
stopped mid-write leaves a last line without its newline: optuna skips it
when reading but appends the next operation to it, and the journal is then
broken for good. :func:`check_journal` reads the file through the input gate
(a regular file, not a symbolic link, within ``GENFUZZ_MAX_ROWS_MB``,
UTF-8), cuts such a torn last line off, and refuses in one line a journal
whose other lines are not operations; :func:`replaying` turns whatever
optuna raises while replaying the rest (a tampered value of the wrong type,
a key missing) into the same one line.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..exceptions import GenfuzzError, RunFolderError
from .store import read_jsonl

#: File name of the optuna storage in a tuning folder.
JOURNAL = "optuna.journal"


def check_journal(path: Path) -> int:
    """The operations in ``path`` (0 if missing), a torn last line cut off first.

    Raises:
        RunFolderError: Not a regular file (a symbolic link, a FIFO …), too
            large, not UTF-8, or a line that is not an optuna operation.

    """
    lines, keep, torn = read_jsonl(path, "its journal", _MOVE)
    for number, op in lines:
        why = _not_an_operation(op)
        if why:
            raise RunFolderError(path, f"line {number}: not an optuna operation ({why}); {_MOVE}")
    if torn:  # a write cut short: what optuna would append to
        try:
            os.truncate(path, keep)
        except OSError as exc:
            raise RunFolderError(path, f"cannot cut its torn last line: {exc.strerror}") from None
    return len(lines)


_MOVE = "move it away to start the tuning afresh"


def _not_an_operation(op: object) -> str:
    if not isinstance(op, dict):
        return f"a {type(op).__name__}, not an object"
    code = op.get("op_code")
    if isinstance(code, bool) or not isinstance(code, int):
        return "no integer 'op_code'"
    if not isinstance(op.get("worker_id"), str):
        return "no 'worker_id' string"
    return ""


@contextmanager
def replaying(path: Path) -> Iterator[None]:
    """Whatever optuna raises while replaying ``path`` as one RunFolderError."""
    try:
        yield
    except (GenfuzzError, KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:
        text = str(exc).strip().splitlines()
        detail = f"{type(exc).__name__}: {text[0][:120]}" if text else type(exc).__name__
        raise RunFolderError(path, f"optuna cannot replay it ({detail}); {_MOVE}") from None
