"""Output folders: checked before a run, written whole, never losing a user's file.

A run folder holds the files genfuzz wrote, listed in its manifest
(:data:`MANIFEST`), and whatever else the user keeps there (the URDF the run
came from, a study file, notes). A run is written into a staging folder
beside it (``.NAME.new-PID-…``) that also holds hard links to the user's
files, then swapped in with one atomic exchange (``renameat2``), so the
folder is at every instant either the old run or the new one, whole, and a
user's file is never removed. Only files of genfuzz's previous manifest are
replaced. A staging folder left by a killed process is removed by the next
run into the same place; while a run writes, a lock beside the folder
(``.NAME.lock``) makes a second run into it refuse to start.
"""

from __future__ import annotations

import ctypes
import errno
import os
import re
import secrets
import shutil
import sys
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from .. import limits
from .._files import atomic_write, read_json, read_limited
from ..exceptions import OutputError

if TYPE_CHECKING:  # pragma: no cover
    from ..robot import Robot

#: The list of files genfuzz wrote into a folder (JSON: {"genfuzz_files": [...]}).
MANIFEST = ".genfuzz-files.json"

#: What a folder name made from a robot name may hold.
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")

#: Files a genfuzz 0.1 run folder (no manifest) holds, besides ``<controller>.csv``.
_LEGACY = re.compile(r"^(summary\.json|errors\.png|(tracking|adaptation)_.+\.png)$")


def safe_folder_name(name: str, default: str = "robot") -> str:
    """A single, harmless folder name made of ``name`` (a robot's, from its URDF).

    Anything but letters, digits, ``.``, ``_`` and ``-`` becomes ``_`` (so
    ``/abs/path`` and ``../../x`` stay one folder below the output root),
    leading dots are dropped, and the result is at most 64 characters.
    """
    cleaned = re.sub(r"\.{2,}", "_", _UNSAFE.sub("_", name)).strip("._")
    return cleaned[:64].strip("._") or default


def read_manifest(folder: Path) -> set[str] | None:
    """Names genfuzz wrote into ``folder``; None when it has no (readable) manifest."""
    try:
        data = read_json(folder / MANIFEST, limits.GAINS_MB, OutputError)
    except OutputError:
        return None
    names = data.get("genfuzz_files") if isinstance(data, dict) else None
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        return None
    return {n for n in names if n and "/" not in n and n not in (".", "..")}


def write_manifest(folder: Path, names: Iterable[str]) -> None:
    """Record ``names`` as the files genfuzz wrote into ``folder`` (atomically)."""
    from .files import write_json

    write_json(folder / MANIFEST, {"genfuzz_files": sorted(set(names) - {MANIFEST})})


def genfuzz_files(folder: Path) -> set[str]:
    """The entries of an existing ``folder`` that genfuzz wrote (manifest, else 0.1 names)."""
    names = read_manifest(folder)
    if names is not None:
        return names
    if not (folder / "summary.json").is_file():
        return set()
    controllers: set[str] = set()
    try:
        summary = read_json(folder / "summary.json", limits.RUN_FILE_MB, OutputError)
        controllers = set(summary.get("controllers", {}))
    except (OutputError, AttributeError, TypeError):
        pass
    out = set()
    for entry in folder.iterdir():
        if _LEGACY.match(entry.name) or (entry.suffix == ".csv" and entry.stem in controllers):
            out.add(entry.name)
    return out


def check_output_folder(out: Path, marker: str = "summary.json", names: Iterable[str] = ()) -> None:
    """Refuse, before any work, an output location genfuzz could not or should not write.

    Args:
        out: The folder a run or comparison will write.
        marker: The file that makes a folder without a manifest genfuzz's
            (``summary.json`` for a run, ``compare.json`` for a comparison).
        names: Files the run will write: each must be absent or genfuzz's.

    Raises:
        OutputError: ``out`` is a file, a symbolic link, a mount point, a folder of the user's
            files, holds a user's file of one of ``names``, is busy (another
            run writes it) or cannot be written.

    """
    if out.is_symlink():
        raise OutputError(
            out, f"is a symbolic link; give the folder it points to ({os.path.realpath(out)})"
        )
    if out.exists() and not out.is_dir():
        raise OutputError(out, "exists and is not a folder")
    try:
        holds_cwd = Path.cwd().resolve().is_relative_to(out.resolve())
    except OSError:
        holds_cwd = False
    if out.is_dir() and holds_cwd:
        raise OutputError(
            out, "is the current folder or holds it; choose a folder inside it as --out"
        )
    if out.is_dir():
        if os.path.ismount(out):
            raise OutputError(out, "is a mount point; choose a folder inside it as --out")
        ours = genfuzz_files(out)
        entries = [e.name for e in out.iterdir()]
        if entries and not ours and not (out / marker).exists() and MANIFEST not in entries:
            raise OutputError(
                out,
                f"exists and is not a genfuzz output folder (no {marker}); choose another --out",
            )
        for name in names:
            if name in entries and name not in ours:
                raise OutputError(
                    out / name,
                    "is not a file genfuzz wrote; move it or choose another --out",
                )
    parent = _existing_parent(out)
    if not parent.is_dir():
        raise OutputError(parent, "is not a folder")
    _probe_writable(parent)
    if out.is_dir():
        _probe_writable(out)
    if _lock_holder(out):
        raise OutputError(out, "is busy: another genfuzz run is writing it")


def _probe_writable(folder: Path) -> None:
    """Make and remove a folder in ``folder`` (what staging does); OutputError if refused."""
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(folder, "is not writable")
    probe = folder / f".genfuzz-probe-{os.getpid()}-{secrets.token_hex(4)}"
    try:
        probe.mkdir()
        probe.rmdir()
    except OSError as exc:
        raise OutputError(folder, f"is not writable ({exc.strerror})") from None


def _existing_parent(path: Path) -> Path:
    parent = path.absolute().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    return parent


def _lock_path(out: Path) -> Path:
    return out.parent / f".{out.name}.lock"


def _lock_holder(out: Path) -> bool:
    """Whether a live process holds the lock of ``out``."""
    lock = _lock_path(out)
    if not lock.exists():
        return False
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return False
    try:
        fd = os.open(lock, os.O_RDWR)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)
    return False


@contextmanager
def output_lock(out: Path) -> Iterator[None]:
    """Hold the lock of ``out`` while writing it; a second holder gets OutputError."""
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    lock = _lock_path(out)
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise OutputError(out.parent, f"cannot be written: {exc.strerror}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise OutputError(out, "is busy: another genfuzz run is writing it") from None
        clean_stale(out)
        try:
            yield
        finally:
            try:
                lock.unlink()
            except OSError:
                pass
    finally:
        os.close(fd)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OverflowError:
        return False
    return True


_STAGING = re.compile(r"^\.(?P<name>.+)\.(new|old)-(?P<pid>[0-9]+)-[0-9a-f]+$")


def clean_stale(out: Path) -> None:
    """Remove staging folders beside ``out`` left by processes that no longer run.

    If ``out`` itself is missing (a kill between the two renames of the
    fallback swap), the newest complete leftover is put back first.
    """
    parent = out.parent
    if not parent.is_dir():
        return
    stale = []
    for entry in parent.iterdir():
        m = _STAGING.match(entry.name)
        if m and m["name"] == out.name and entry.is_dir() and not _alive(int(m["pid"])):
            stale.append(entry)
    if not out.exists():
        olds = sorted((e for e in stale if ".old-" in e.name), key=lambda e: e.stat().st_mtime)
        if olds:
            os.replace(olds[-1], out)
            stale.remove(olds[-1])
    for entry in stale:
        shutil.rmtree(entry, ignore_errors=True)
    lock = _lock_path(out)
    if lock.exists() and not _lock_holder(out):
        try:
            lock.unlink()
        except OSError:
            pass


def _staging_path(out: Path, kind: str = "new") -> Path:
    return out.parent / f".{out.name}.{kind}-{os.getpid()}-{secrets.token_hex(4)}"


@contextmanager
def staged_folder(out: Path, keep: Iterable[str] = ()) -> Iterator[Path]:
    """Write a run into a fresh folder beside ``out``, then swap it in whole.

    The staging folder receives the new files; on success the user's files
    of ``out`` (all but its manifest's and ``keep``-less genfuzz files) are
    hard-linked (copied where links fail) into it, the manifest is written,
    and the two folders are exchanged atomically. A failure or interruption
    while writing removes the staging folder and leaves ``out`` untouched.

    Args:
        out: The run folder.
        keep: Names the caller writes into ``out`` afterwards that must count
            as genfuzz's (none by default).

    Yields:
        The staging folder to write into.

    """
    out.parent.mkdir(parents=True, exist_ok=True)
    clean_stale(out)
    staging = _staging_path(out)
    staging.mkdir()
    try:
        yield staging
        written = {p.name for p in staging.iterdir()}
        ours = genfuzz_files(out) if out.is_dir() else set()
        if out.is_dir():
            for entry in out.iterdir():
                if entry.name in ours or entry.name == MANIFEST or entry.name in written:
                    continue
                if _STAGING.match(entry.name) or entry.resolve() == staging.resolve():
                    continue  # never a staging folder (nor this one) into itself
                _link_tree(entry, staging / entry.name)
        write_manifest(staging, written | set(keep))
        _chmod_like_mkdir(staging)
        _swap_in(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _link_tree(src: Path, dst: Path) -> None:
    """``dst`` as a hard-linked copy of ``src`` (files linked, folders made, links copied)."""
    if src.is_symlink():
        os.symlink(os.readlink(src), dst)
    elif src.is_dir():
        dst.mkdir()
        for entry in src.iterdir():
            _link_tree(entry, dst / entry.name)
        shutil.copystat(src, dst)
    elif src.is_file():
        try:
            os.link(src, dst)
        except OSError:
            shutil.copy2(src, dst)
    else:  # FIFO, socket, device: recreate what can be, as the user had it
        mode = src.lstat().st_mode
        import stat

        if stat.S_ISFIFO(mode):
            os.mkfifo(dst, mode & 0o7777)
        else:
            raise OutputError(src, "is a special file genfuzz cannot keep; move it")


def _chmod_like_mkdir(folder: Path) -> None:
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(folder, 0o777 & ~umask)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False if unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_uint,
    ]
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _swap_in(staging: Path, out: Path) -> None:
    """Put ``staging`` at ``out``; the old ``out`` (if any) is removed after."""
    if not out.exists():
        os.replace(staging, out)
        return
    if _exchange(staging, out):
        shutil.rmtree(staging, ignore_errors=True)  # now the old run
        return
    old = _staging_path(out, "old")
    os.replace(out, old)
    os.replace(staging, out)
    shutil.rmtree(old, ignore_errors=True)


def record_written(folder: Path, names: Iterable[str]) -> None:
    """Add ``names`` (files genfuzz just wrote into ``folder``) to its manifest."""
    write_manifest(folder, (read_manifest(folder) or set()) | set(names))


def copy_into(src: Path, folder: Path) -> Path | None:
    """Copy ``src`` into ``folder`` (e.g. the study file) unless a user's file is in the way.

    Returns:
        The copy, or None when ``folder`` already holds ``src`` itself or a
        file of that name that genfuzz did not write (it is left alone).

    """
    dst = folder / src.name
    folder.mkdir(parents=True, exist_ok=True)
    if dst.exists():
        try:
            if dst.samefile(src):
                return None
        except OSError:
            return None
        if dst.name not in (read_manifest(folder) or set()):
            return None
    atomic_write(dst, read_limited(src, limits.STUDY_MB, OutputError))
    record_written(folder, [dst.name])
    return dst


def state_file(folder: str | Path, name: str) -> Path:
    """Where a run folder keeps the learned state of controller ``name``."""
    return Path(folder) / f"{name}.state.npz"


def run_file_names(
    controllers: Sequence[str],
    figures: bool = True,
    adaptive: Sequence[str] = (),
    cycles: bool = False,
) -> list[str]:
    """The files a run of ``controllers`` writes into its folder.

    ``adaptive``: the controllers whose learned state is written; ``cycles``:
    a robot's cycle figures too (``cycles_<name>.csv`` and ``.png``).
    """
    names = ["summary.json", *(f"{c}.csv" for c in controllers)]
    names += [state_file("", c).name for c in adaptive]
    if cycles:
        names += [f"cycles_{c}.csv" for c in controllers]
    if figures:
        names += [f"{kind}_{c}.png" for c in controllers for kind in ("tracking", "adaptation")]
        names += [f"cycles_{c}.png" for c in controllers] if cycles else []
        names.append("errors.png")
    return names


def default_out(robot: Robot) -> Path:
    """The output folder of ``genfuzz run`` without ``--out``: ``genfuzz-out/<robot>``.

    The robot's name comes from its URDF, so it is made a single harmless
    folder name (:func:`safe_folder_name`): the input never chooses where the
    output goes.
    """
    return Path("genfuzz-out") / safe_folder_name(robot.name)
