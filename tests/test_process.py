"""genfuzz._process: SIGTERM as an interruption, and numba's cache on a read-only install."""

from __future__ import annotations

import os
import signal

import pytest

from genfuzz import _process


def test_sigterm_raises_keyboard_interrupt_and_names_its_exit_code() -> None:
    with pytest.raises(KeyboardInterrupt):
        with _process.sigterm_interrupts():
            os.kill(os.getpid(), signal.SIGTERM)  # the handler runs before the next line
            pytest.fail("SIGTERM did not interrupt")
    assert _process.interrupted_exit_code() == 143
    with _process.sigterm_interrupts():
        pass
    assert _process.interrupted_exit_code() == 130  # Ctrl-C by default
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # restored


def test_a_read_only_install_caches_kernels_in_a_writable_folder(tmp_path, monkeypatch) -> None:
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    home = tmp_path / "home-is-a-file"
    home.write_text("")
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("XDG_CACHE_HOME", str(home / "cache"))  # not creatable either
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    package = os.path.dirname(_process.__file__)
    real = _process._writable
    monkeypatch.setattr(
        _process,
        "_writable",
        lambda folder, missing_ok=False: (
            False if os.fspath(folder).startswith(package) else real(folder, missing_ok)
        ),
    )
    try:
        _process.numba_cache_dir()
        chosen = os.environ["NUMBA_CACHE_DIR"]
    finally:
        os.environ.pop("NUMBA_CACHE_DIR", None)  # the other tests keep the real cache
    assert chosen == str(tmp_path / "tmp" / f"genfuzz-numba-{os.getuid()}")
    assert os.path.isdir(chosen)


def test_a_writable_install_leaves_numba_alone(monkeypatch) -> None:
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(_process, "_writable", lambda folder, missing_ok=False: True)
    _process.numba_cache_dir()
    assert "NUMBA_CACHE_DIR" not in os.environ
