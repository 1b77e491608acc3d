"""Learned-state files: one identity, the checksum over everything, tampered files refused.

Also guards the import direction of issue 22: ``controllers/state.py`` knows
the controller by a protocol and never imports ``controllers/afismc.py``.
"""

from __future__ import annotations

import ast
import io
import json
import os
import struct
import zipfile
from pathlib import Path

import numpy as np
import pytest

import genfuzz
from genfuzz import paper_controller
from genfuzz.cli import main
from genfuzz.controllers import state
from genfuzz.exceptions import OutputError, StateFileError
from genfuzz.report.folder import state_file
from tests.conftest import TWOLINK

STATE_PY = Path(genfuzz.__file__).parent / "controllers" / "state.py"


def test_state_does_not_import_the_controller() -> None:
    imported = set()
    for node in ast.walk(ast.parse(STATE_PY.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            imported.add(node.module or "")
            imported.update(alias.name for alias in node.names)
        elif isinstance(node, ast.Import):
            imported.update(alias.name for alias in node.names)
    assert not {m for m in imported if "afismc" in m or m == "AdaptiveFuzzyISMC"}


@pytest.fixture(scope="module")
def learned(tmp_path_factory) -> Path:
    """The state of afismc learned on the paper's arm (twolink) in a short run."""
    out = tmp_path_factory.mktemp("warm") / "twolink"
    assert main(["run", str(TWOLINK), *_RUN, "--out", str(out)]) == 0
    return out


_RUN = ["--controller", "afismc", "--duration", "0.05", "--quiet", "--no-figures"]


def test_the_paper_arms_state_records_its_robot(learned) -> None:
    meta, _ = state.read(state_file(learned, "afismc"))
    assert (meta["robot"], meta["joint_names"]) == ("twolink", ["joint1", "joint2"])


@pytest.mark.parametrize("robot", ["twodof", "double_pendulum"])
def test_a_state_of_another_arm_with_as_many_joints_is_refused(
    learned, tmp_path, capsys, robot
) -> None:
    code = main(["run", robot, *_RUN, "--out", str(tmp_path / "o"), "--warm-start", str(learned)])
    assert code == 1
    err = capsys.readouterr().err.splitlines()
    assert err[-1] == (
        f"genfuzz: error: {learned / 'afismc.state.npz'}: learned with another robot "
        f"('twolink'), this controller has {robot!r}"
    )
    assert not (tmp_path / "o").exists()


def test_a_warm_start_no_controller_uses_is_refused(learned, tmp_path, capsys) -> None:
    argv = ["run", str(TWOLINK), "--controller", "ctc", "--duration", "0.05", "--quiet"]
    assert main([*argv, "--out", str(tmp_path / "o"), "--warm-start", str(learned)]) == 2
    assert capsys.readouterr().err == (
        f"genfuzz: error: --warm-start {learned}: no controller of this run learns "
        "(only afismc, afismc-prior start from a learned state)\n"
    )


def _rewrite(path: Path, out: Path, **members: bytes) -> Path:
    """``path``'s archive with some ``.npy`` members replaced (raw bytes)."""
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(out, "w") as dst:
        for name in src.namelist():
            key = name.removesuffix(".npy")
            dst.writestr(name, members.get(key, src.read(name)))
    return out


def _npy(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, array)
    return buffer.getvalue()


@pytest.fixture
def saved(tmp_path) -> tuple[genfuzz.AdaptiveFuzzyISMC, Path]:
    ctrl = paper_controller()
    return ctrl, ctrl.save(tmp_path / "ctrl.npz")


def test_metadata_is_under_the_checksum(saved, tmp_path) -> None:
    ctrl, path = saved
    meta, _ = state.read(path)
    meta["robot"] = "twodof"
    blob = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    edited = _rewrite(path, tmp_path / "edited.npz", meta=_npy(blob))
    with pytest.raises(StateFileError) as info:
        ctrl.load(edited)
    assert str(info.value) == f"{edited}: corrupt state file (checksum does not match)"


def test_a_header_declaring_a_trillion_values_is_refused(saved, tmp_path) -> None:
    ctrl, path = saved
    raw = _npy(np.zeros(3))
    grown = raw.replace(b"(3,), }", b"(1000000000000,), }").replace(b" " * 12 + b"\n", b"\n", 1)
    assert len(grown) == len(raw)  # the same header length: only the shape differs
    bad = _rewrite(path, tmp_path / "huge.npz", theta_f=grown)
    with pytest.raises(StateFileError) as info:
        ctrl.load(bad)
    assert str(info.value) == (
        f"{bad}: corrupt state file ('theta_f' declares 1000000000000 values, the file holds 3)"
    )


def test_metadata_nested_3000_deep_is_refused(saved, tmp_path) -> None:
    ctrl, path = saved
    blob = np.frombuffer(("[" * 3000 + "]" * 3000).encode(), dtype=np.uint8)
    bad = _rewrite(path, tmp_path / "deep.npz", meta=_npy(blob))
    with pytest.raises(StateFileError) as info:
        ctrl.load(bad)
    assert str(info.value) == (
        f"{bad}: metadata nested deeper than the limit of 64 levels "
        "(set GENFUZZ_MAX_DEPTH to raise it)"
    )


def test_every_flipped_bit_of_the_zip_headers_is_one_line(saved, tmp_path) -> None:
    ctrl, path = saved
    blob = path.read_bytes()
    central = blob.rindex(b"PK\x01\x02")  # the last member's central record, and the end
    spots = [*range(0, 30), *range(central, len(blob))]
    for at in spots:
        for bit in range(8):
            bad = bytearray(blob)
            bad[at] ^= 1 << bit
            flipped = tmp_path / "flipped.npz"
            flipped.write_bytes(bytes(bad))
            try:
                ctrl.load(flipped)
            except StateFileError as exc:
                assert "\n" not in str(exc) and str(exc).startswith(f"{flipped}: ")
    ctrl.load(path)  # the good file still loads after all that


def test_a_zip_bomb_is_refused_before_decompressing(saved, tmp_path) -> None:
    ctrl, path = saved
    bomb = tmp_path / "bomb.npz"
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as dst:
        for name in src.namelist():
            dst.writestr(name, b"\0" * 1000 if name == "theta_m.npy" else src.read(name))
    blob = bytearray(bomb.read_bytes())
    record = blob.rindex(b"PK\x01\x02")  # declare 2.4 GB, as a real bomb does
    struct.pack_into("<I", blob, record + 24, 2_400_000_000)
    bomb.write_bytes(bytes(blob))
    with pytest.raises(StateFileError) as info:
        ctrl.load(bomb)
    assert str(info.value) == (
        f"{bomb}: its archive declares 2400 MB of content, over the limit of 1024 MB "
        "(set GENFUZZ_MAX_STATE_MB to raise it)"
    )


def test_load_and_save_refuse_what_is_not_a_path(saved) -> None:
    ctrl, _ = saved
    with pytest.raises(StateFileError) as info:
        ctrl.load(None)  # type: ignore[arg-type]
    assert str(info.value) == "cannot load None: give the path of a state file (.npz)"
    with pytest.raises(StateFileError) as info:
        ctrl.save(3)  # type: ignore[arg-type]
    assert str(info.value) == "cannot save to 3: give the path of a state file (.npz)"


def test_a_fifo_as_state_file_is_refused_without_blocking(saved, tmp_path) -> None:
    ctrl, _ = saved
    fifo = tmp_path / "state.npz"
    os.mkfifo(fifo)
    with pytest.raises(StateFileError) as info:
        ctrl.load(fifo)
    assert str(info.value) == f"{fifo}: not a regular file but a FIFO (named pipe)"
    with pytest.raises(OutputError) as out:
        ctrl.save(fifo)
    assert str(out.value) == (
        f"{fifo}: is a FIFO (named pipe), not a regular file; genfuzz replaces only files"
    )
    assert fifo.is_fifo()


def test_a_failed_save_is_an_output_error_and_leaves_no_temporary(saved, tmp_path) -> None:
    ctrl, _ = saved
    blocker = tmp_path / "plain"
    blocker.write_text("")
    with pytest.raises(OutputError) as info:
        ctrl.save(blocker / "ctrl.npz")
    assert str(info.value) == f"{blocker / 'ctrl.npz'}: cannot be written: Not a directory"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ctrl.npz", "plain"]
