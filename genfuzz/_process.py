"""Process set-up: SIGTERM as an interruption, helpers that die with their parent, numba's cache.

``genfuzz`` treats SIGTERM like Ctrl-C (SIGINT): the run stops, what was
simulated is written, and the exit code is 128 + the signal's number (130
for Ctrl-C, 143 for SIGTERM). Worker processes (figures, comparisons) and
the meshcat bridge end when their parent ends, however it ends: on Linux the
kernel sends them SIGKILL (``prctl(PR_SET_PDEATHSIG)``), and everywhere a
watchdog thread exits once the parent is gone.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

#: The signal that interrupted the current command (SIGINT unless SIGTERM came).
_received: list[int] = []


def interrupt_signal() -> int:
    """The number of the signal that interrupted the command (SIGINT by default)."""
    return _received[-1] if _received else int(signal.SIGINT)


def interrupted_exit_code() -> int:
    """128 + the interrupting signal's number: 130 for Ctrl-C, 143 for SIGTERM."""
    return 128 + interrupt_signal()


def _raise_interrupt(signum: int, frame: FrameType | None) -> None:
    _received.append(signum)
    # Further SIGTERMs while cleaning up are ignored; a second Ctrl-C still stops.
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise KeyboardInterrupt


@contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """Within the block, SIGTERM raises KeyboardInterrupt (as Ctrl-C does).

    Only in the main thread (where Python delivers signals); elsewhere a no-op.
    """
    _received.clear()
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def die_with_parent(parent_pid: int | None = None, ignore_sigint: bool = True) -> None:
    """Make this (child) process end when its parent does.

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``. Everywhere: a daemon thread
    that exits the process once the parent pid changes (re-parented).

    Args:
        parent_pid: The parent to watch; ``os.getppid()`` if None.
        ignore_sigint: Leave Ctrl-C to the parent (it cancels the work).

    """
    parent = os.getppid() if parent_pid is None else parent_pid
    if ignore_sigint:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            pr_set_pdeathsig = 1
            libc.prctl(pr_set_pdeathsig, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)
    watchdog = threading.Thread(target=_watch, args=(parent,), name="genfuzz-parent", daemon=True)
    watchdog.start()


def _watch(parent: int, period: float = 1.0) -> None:
    while True:
        time.sleep(period)
        if os.getppid() != parent:
            os._exit(1)


def numba_cache_dir() -> None:
    """Point numba's kernel cache at a writable folder before numba is imported.

    numba caches compiled kernels beside the sources, else in ``~/.cache``;
    with a read-only install and no writable home it has neither and fails.
    ``NUMBA_CACHE_DIR`` set by the user wins; otherwise, when the package
    folders are not writable, the first writable of ``$XDG_CACHE_HOME``,
    ``~/.cache`` and the temporary folder gets a ``genfuzz-numba`` folder.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    import tempfile
    from pathlib import Path

    here = Path(__file__).resolve().parent
    folders = [here / sub for sub in ("fuzzy", "controllers", ".")]
    if all(_writable(f) and _writable(f / "__pycache__", missing_ok=True) for f in folders):
        return
    home_cache = os.path.expanduser("~/.cache")
    bases = [os.environ.get("XDG_CACHE_HOME"), home_cache, tempfile.gettempdir()]
    uid = os.getuid() if hasattr(os, "getuid") else 0
    for base in bases:
        if not base or base.startswith("~"):
            continue
        candidate = Path(base) / f"genfuzz-numba-{uid}"
        try:
            candidate.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if _writable(candidate):
            os.environ["NUMBA_CACHE_DIR"] = str(candidate)
            return


def _writable(folder: str | os.PathLike[str], missing_ok: bool = False) -> bool:
    path = os.fspath(folder)
    if not os.path.exists(path):
        return missing_ok
    return os.access(path, os.W_OK | os.X_OK)
