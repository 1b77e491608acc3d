"""Input files checked before they are read: a regular file, within its size limit."""

from __future__ import annotations

import stat
from pathlib import Path
from typing import Any

from . import limits


def check_input_file(path: Path, limit: limits.Limit, error: Any) -> int:
    """The size [bytes] of ``path`` once it is known to be a readable regular file within ``limit``.

    Nothing is read: the checks use ``stat`` only.

    Args:
        path: The file.
        limit: A ``…_MB`` limit of :mod:`genfuzz.limits`.
        error: The exception class to raise, built as ``error(path, reason)``.

    Raises:
        error: Missing, not a regular file (a folder, a FIFO, a device),
            unreadable, or larger than the limit.

    """
    try:
        info = path.stat()
    except FileNotFoundError:
        raise error(path, "file not found") from None
    except OSError as exc:
        raise error(path, f"cannot read file: {exc.strerror}") from None
    kind = _file_kind(info.st_mode)
    if kind:
        raise error(path, kind)
    if info.st_size > limits.file_size_limit(limit):
        raise error(path, f"file is larger than the {limit.hint()}")
    return int(info.st_size)


def read_limited(path: Path, limit: limits.Limit, error: Any) -> bytes:
    """The bytes of a regular file no larger than ``limit`` (:func:`check_input_file`).

    The read stops one byte past the limit, so a file that grows meanwhile is
    still refused.
    """
    check_input_file(path, limit, error)
    size_limit = limits.file_size_limit(limit)
    try:
        with open(path, "rb") as fh:
            data = fh.read(size_limit + 1)
    except OSError as exc:
        raise error(path, f"cannot read file: {exc.strerror}") from None
    if len(data) > size_limit:
        raise error(path, f"file is larger than the {limit.hint()}")
    return data


def _file_kind(mode: int) -> str:
    """Why a file of this ``st_mode`` cannot be read as a document ('' if it can)."""
    if stat.S_ISREG(mode):
        return ""
    if stat.S_ISDIR(mode):
        return "not a file"
    for test, name in (
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
    ):
        if test(mode):
            return f"not a regular file but {name}"
    return "not a regular file"
