"""The one gate for every file genfuzz reads, and the one writer of every file it writes.

Reading (study files, gains files, ``rows.jsonl``, ``optuna.journal``, learned
states, reference CSVs, URDFs, run files):

- **kind**: the file is opened with ``O_NONBLOCK`` and judged by ``fstat``
  before a byte is read, so a FIFO, a device (``/dev/zero``), a socket or a
  folder is refused at once and never blocks;
- **size**: at most its ``…_MB`` limit of :mod:`genfuzz.limits` (the read
  stops one byte past it, so a file that grows meanwhile is refused too);
- **encoding**: text is UTF-8 (a leading byte-order mark is dropped); other
  bytes are refused in one line naming the byte offset;
- **depth**: TOML and JSON documents nest at most
  :data:`genfuzz.limits.DEPTH` tables / arrays / objects.

Every refusal is ``error(path, reason)``: the caller's
:class:`~genfuzz.exceptions.FileProblem`-like class (or a factory).

Writing: :func:`atomic_open` writes a temporary file beside the target and
renames it onto the target, which must be absent or a regular file (never a
FIFO, a device, a folder or a symbolic link); :func:`inside` keeps a name
given by data (a robot's) inside its folder. Its failures are
:class:`~genfuzz.exceptions.OutputError`, and no temporary file is left.
"""

from __future__ import annotations

import codecs
import io
import json
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from . import limits
from .exceptions import OutputError

#: Flags of every open for reading: never block on a FIFO, never take a terminal.
_READ_FLAGS = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0) | os.O_CLOEXEC


def check_input_file(path: Path, limit: limits.Limit, error: Any) -> int:
    """The size [bytes] of ``path`` once it is known to be a readable regular file within ``limit``.

    Nothing is read: the checks use ``stat`` only (:func:`open_input` repeats
    them on the open file).

    Args:
        path: The file.
        limit: A ``…_MB`` limit of :mod:`genfuzz.limits`.
        error: The exception class to raise, built as ``error(path, reason)``.

    Raises:
        error: Missing, not a regular file (a folder, a FIFO, a device),
            unreadable, or larger than the limit.

    """
    try:
        info = Path(path).stat()
    except FileNotFoundError:
        raise error(path, "file not found") from None
    except OSError as exc:
        raise error(path, f"cannot read file: {exc.strerror}") from None
    return _check_info(path, info, limit, error)


def _check_info(path: Path, info: os.stat_result, limit: limits.Limit, error: Any) -> int:
    kind = _file_kind(info.st_mode)
    if kind:
        raise error(path, kind)
    if info.st_size > limits.file_size_limit(limit):
        raise error(path, f"file is larger than the {limit.hint()}")
    return int(info.st_size)


def open_input(path: str | Path, limit: limits.Limit, error: Any) -> IO[bytes]:
    """``path`` opened for reading (binary), once it is a regular file within ``limit``.

    The kind is checked before opening (``stat``) and again on the open file
    (``fstat``), which is opened with ``O_NONBLOCK``: a FIFO swapped in
    between is refused, not waited on. The caller reads at most the limit.

    Raises:
        error: As :func:`check_input_file`.

    """
    path = Path(path)
    check_input_file(path, limit, error)
    try:
        fd = os.open(path, _READ_FLAGS)
    except FileNotFoundError:
        raise error(path, "file not found") from None
    except OSError as exc:
        raise error(path, f"cannot read file: {exc.strerror}") from None
    try:
        _check_info(path, os.fstat(fd), limit, error)
        os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return os.fdopen(fd, "rb")


def read_limited(path: str | Path, limit: limits.Limit, error: Any) -> bytes:
    """The bytes of a regular file no larger than ``limit`` (:func:`open_input`).

    Raises:
        error: As :func:`check_input_file`, or the read failed.

    """
    path = Path(path)
    size_limit = limits.file_size_limit(limit)
    with open_input(path, limit, error) as fh:
        try:
            data = fh.read(size_limit + 1)
        except OSError as exc:
            raise error(path, f"cannot read file: {exc.strerror}") from None
    if len(data) > size_limit:
        raise error(path, f"file is larger than the {limit.hint()}")
    return data


def decode_text(data: bytes, path: str | Path, error: Any) -> str:
    """``data`` as UTF-8 text (a leading byte-order mark dropped).

    Raises:
        error: ``not UTF-8 text (byte N is 0xXX)``, N counted from 0.

    """
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8) :]
        shift = len(codecs.BOM_UTF8)
    else:
        shift = 0
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        at = exc.start
        raise error(path, f"not UTF-8 text (byte {at + shift} is 0x{data[at]:02x})") from None


def open_text(path: str | Path, limit: limits.Limit, error: Any) -> IO[str]:
    """``path`` opened as UTF-8 text (:func:`open_input`; a byte-order mark dropped, newlines kept).

    For files read as a stream (a reference CSV): a ``UnicodeDecodeError``
    met while reading is turned into the gate's one line by :func:`not_utf8`.
    """
    return io.TextIOWrapper(open_input(path, limit, error), encoding="utf-8-sig", newline="")


def not_utf8(path: str | Path, limit: limits.Limit, error: Any) -> Exception:
    """The gate's ``not UTF-8 text (byte N is 0xXX)`` error for a file read as a stream.

    The file is scanned again in 1 MB blocks to find the first bad byte.
    """
    decoder = codecs.getincrementaldecoder("utf-8")()
    offset = 0
    try:
        with open_input(path, limit, error) as fh:
            while block := fh.read(1 << 20):
                pending = decoder.getstate()[0]  # bytes of a character cut by the last block
                try:
                    decoder.decode(block)
                except UnicodeDecodeError as exc:
                    bad = (pending + block)[exc.start]
                    at = offset - len(pending) + exc.start
                    return error(path, f"not UTF-8 text (byte {at} is 0x{bad:02x})")
                offset += len(block)
            decoder.decode(b"", final=True)
    except UnicodeDecodeError:
        return error(path, "not UTF-8 text (it ends inside a character)")
    except OSError as exc:
        return error(path, f"cannot read file: {exc.strerror}")
    return error(path, "not UTF-8 text")


def read_text(path: str | Path, limit: limits.Limit, error: Any) -> str:
    """The UTF-8 text of a regular file within ``limit`` (read, then :func:`decode_text`)."""
    return decode_text(read_limited(path, limit, error), path, error)


def read_toml(path: str | Path, limit: limits.Limit, error: Any) -> tuple[dict[str, Any], str]:
    """The document and text of a TOML file (gate: kind, size, UTF-8, depth).

    Raises:
        error: As :func:`read_text`; ``invalid TOML: …``; nested deeper than
            :data:`genfuzz.limits.DEPTH`.

    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10: the same parser, as a package
        import tomli as tomllib  # type: ignore[no-redef]

    text = read_text(path, limit, error)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(path, f"invalid TOML: {exc}") from None
    except RecursionError:
        raise error(path, f"nested deeper than the {limits.DEPTH.hint()}") from None
    check_depth(data, path, error)
    return data, text


def loads_json(text: str | bytes, path: str | Path, error: Any) -> Any:
    """A JSON document (``NaN``/``Infinity`` refused, nesting within :data:`~genfuzz.limits.DEPTH`).

    Raises:
        error: ``not UTF-8 text …``, ``invalid JSON: …``, or nested too deeply.

    """
    if isinstance(text, bytes):
        text = decode_text(text, path, error)
    try:
        value = json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise error(path, f"invalid JSON: {exc.msg} at byte {exc.pos}") from None
    except RecursionError:
        raise error(path, f"nested deeper than the {limits.DEPTH.hint()}") from None
    except ValueError as exc:
        raise error(path, f"invalid JSON: {exc}") from None
    check_depth(value, path, error)
    return value


def read_json(path: str | Path, limit: limits.Limit, error: Any) -> Any:
    """The JSON document of a regular file within ``limit`` (the gate, then :func:`loads_json`)."""
    return loads_json(read_limited(path, limit, error), path, error)


def read_jsonl(path: str | Path, limit: limits.Limit, error: Any) -> tuple[list[Any], int]:
    """The JSON values of a JSON-lines file, and how many lines were not one.

    A line that is not UTF-8, not JSON or nested too deeply (a write cut
    short, a flipped byte) is counted, not returned; blank lines are skipped.
    The file itself passes the gate (kind, size) or is refused; a missing
    file reads as no lines.

    Returns:
        ``(values, bad)``: the values in file order, and the count of bad lines.

    Raises:
        error: Not a regular file, unreadable or larger than ``limit``.

    """
    path = Path(path)
    if not os.path.lexists(path):
        return [], 0
    data = read_limited(path, limit, error)
    values: list[Any] = []
    bad = 0
    for line in data.split(b"\n"):
        if not line.strip():
            continue
        try:
            values.append(loads_json(line, path, _LineError))
        except _LineError:
            bad += 1
    return values, bad


class _LineError(Exception):
    def __init__(self, path: Any, reason: str) -> None:
        super().__init__(reason)


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def check_depth(value: Any, path: str | Path, error: Any) -> None:
    """Refuse a parsed document nested deeper than :data:`genfuzz.limits.DEPTH` (iteratively).

    Raises:
        error: ``nested deeper than the limit of N levels (…)``.

    """
    most = limits.DEPTH.value()
    stack: list[tuple[Any, int]] = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children: Any = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        if depth > most:
            raise error(path, f"nested deeper than the {limits.DEPTH.hint()}")
        stack.extend((child, depth + 1) for child in children)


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


# -- writing ---------------------------------------------------------------------------


def check_output_file(path: str | Path) -> None:
    """Refuse a target genfuzz must not replace: anything but absent or a regular file.

    Raises:
        OutputError: ``path`` is a symbolic link, a folder, a FIFO, a device
            or a socket (a rename would replace it by a regular file).

    """
    path = Path(path)
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OutputError(path, f"cannot be written: {exc.strerror}") from None
    if stat.S_ISLNK(info.st_mode):
        raise OutputError(
            path, f"is a symbolic link; give the file it points to ({os.path.realpath(path)})"
        )
    if stat.S_ISDIR(info.st_mode):
        raise OutputError(path, "is a folder, not a file")
    kind = _file_kind(info.st_mode)
    if kind:
        what = kind.removeprefix("not a regular file but ")
        raise OutputError(path, f"is {what}, not a regular file; genfuzz replaces only files")


def inside(folder: str | Path, name: str) -> Path:
    """``folder / name`` where ``name`` (made from data, e.g. a robot's name) is one plain entry.

    Raises:
        OutputError: ``name`` is empty, ``.``/``..``, or holds a path separator
            or a NUL (it would land outside ``folder``).

    """
    if not name or name in (".", "..") or "/" in name or "\\" in name or "\x00" in name:
        raise OutputError(Path(folder) / name, "is not a plain file name inside its folder")
    return Path(folder) / name


@contextmanager
def atomic_open(path: str | Path, mode: str = "w") -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; rename it onto ``path`` on success.

    A reader never sees a half-written file, a failure leaves any previous
    ``path`` untouched and no temporary file, and only a regular file (or
    nothing) is ever replaced: :func:`check_output_file` runs before the
    temporary file is made and again before the rename.

    Raises:
        OutputError: The target cannot be replaced (:func:`check_output_file`)
            or writing failed (``cannot be written: REASON``).

    """
    path = Path(path)
    check_output_file(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise OutputError(path, f"cannot be written: {exc.strerror or exc}") from None
    try:
        raw: IO[Any] = (
            os.fdopen(fd, mode)
            if "b" in mode
            else os.fdopen(fd, mode, encoding="utf-8", newline="")
        )
        with raw as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; a run's files are not
        check_output_file(path)
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(path, f"cannot be written: {exc.strerror or exc}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write(path: str | Path, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` through :func:`atomic_open`; returns ``path``."""
    with atomic_open(path, "wb" if isinstance(data, bytes) else "w") as fh:
        fh.write(data)
    return Path(path)


__all__ = [
    "atomic_open",
    "atomic_write",
    "check_depth",
    "check_input_file",
    "check_output_file",
    "decode_text",
    "not_utf8",
    "open_text",
    "inside",
    "loads_json",
    "open_input",
    "read_json",
    "read_jsonl",
    "read_limited",
    "read_text",
    "read_toml",
]
