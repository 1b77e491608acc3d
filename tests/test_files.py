"""genfuzz._files: the one reading gate (kind, size, UTF-8, depth) and the one writer."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from genfuzz import limits
from genfuzz._files import (
    atomic_open,
    atomic_write,
    inside,
    loads_json,
    not_utf8,
    open_text,
    read_json,
    read_jsonl,
    read_limited,
    read_toml,
)
from genfuzz.exceptions import FileProblem, OutputError
from tests.conftest import ROOT

DEPTH = "nested deeper than the limit of 64 levels (set GENFUZZ_MAX_DEPTH to raise it)"


def _reason(call, *args) -> str:
    with pytest.raises(FileProblem) as info:
        call(*args, limits.STUDY_MB, FileProblem)
    return info.value.reason


def test_a_fifo_is_refused_without_blocking(tmp_path) -> None:
    fifo = tmp_path / "study.toml"
    os.mkfifo(fifo)
    for call in (read_limited, read_toml, read_json, read_jsonl, open_text):
        assert _reason(call, fifo) == "not a regular file but a FIFO (named pipe)"


def test_a_device_and_a_folder_are_refused(tmp_path) -> None:
    assert _reason(read_limited, "/dev/zero") == "not a regular file but a character device"
    assert _reason(read_limited, tmp_path) == "not a file"
    assert _reason(read_limited, tmp_path / "none") == "file not found"


def test_a_file_over_its_limit_is_refused(tmp_path, monkeypatch) -> None:
    path = tmp_path / "big.toml"
    path.write_bytes(b"#" * 2001)
    monkeypatch.setenv("GENFUZZ_MAX_STUDY_MB", "0.002")
    assert _reason(read_limited, path) == (
        "file is larger than the limit of 0.002 MB (set GENFUZZ_MAX_STUDY_MB to raise it)"
    )


def test_text_is_utf8_and_the_bad_byte_is_named(tmp_path) -> None:
    path = tmp_path / "latin.toml"
    path.write_bytes(b"a = 1\n# caf\xe9\n")
    assert _reason(read_toml, path) == "not UTF-8 text (byte 11 is 0xe9)"
    path.write_bytes(b"\xef\xbb\xbfa = 1\n")  # a byte-order mark is dropped
    assert read_toml(path, limits.STUDY_MB, FileProblem)[0] == {"a": 1}


def test_a_stream_names_the_bad_byte_across_blocks(tmp_path) -> None:
    path = tmp_path / "ref.csv"
    path.write_bytes(b"x" * ((1 << 20) - 1) + "é".encode() + b"\xff")
    assert str(not_utf8(path, limits.CSV_MB, FileProblem)) == (
        f"{path}: not UTF-8 text (byte {(1 << 20) + 1} is 0xff)"
    )


@pytest.mark.parametrize(
    "text",
    [
        "x = " + "[" * 3000 + "]" * 3000,
        "x = " + "[" * 65 + "]" * 65,
        "".join("[" + ".".join(["a"] * i) + "]\n" for i in range(1, 70)),
    ],
)
def test_toml_nested_too_deeply_is_refused(tmp_path, text) -> None:
    path = tmp_path / "deep.toml"
    path.write_text(text)
    assert _reason(read_toml, path) == DEPTH


def test_json_nested_too_deeply_is_refused(tmp_path) -> None:
    for depth in (65, 3000, 100_000):
        with pytest.raises(FileProblem) as info:
            loads_json("[" * depth + "]" * depth, "x.json", FileProblem)
        assert info.value.reason == DEPTH
    assert loads_json("[" * 64 + "]" * 64, "x.json", FileProblem) is not None


def test_json_refuses_nan_and_names_the_byte() -> None:
    with pytest.raises(FileProblem) as info:
        loads_json('{"a": NaN}', "x.json", FileProblem)
    assert info.value.reason == "invalid JSON: NaN is not JSON"
    with pytest.raises(FileProblem) as info:
        loads_json('{"a": ', "x.json", FileProblem)
    assert info.value.reason == "invalid JSON: Expecting value at byte 6"


def test_json_lines_count_the_lines_that_are_not_values(tmp_path) -> None:
    path = tmp_path / "rows.jsonl"
    assert read_jsonl(path, limits.ROWS_MB, FileProblem) == ([], 0)
    deep = "[" * 100 + "]" * 100
    path.write_bytes(b'{"a": 1}\n\n\xff\n' + deep.encode() + b'\n[2]\n{"cut": ')
    assert read_jsonl(path, limits.ROWS_MB, FileProblem) == ([{"a": 1}, [2]], 3)


def test_the_writer_refuses_a_fifo_and_a_link(tmp_path) -> None:
    fifo = tmp_path / "arm.urdf"
    os.mkfifo(fifo)
    with pytest.raises(OutputError) as info:
        atomic_write(fifo, "x")
    assert str(info.value) == (
        f"{fifo}: is a FIFO (named pipe), not a regular file; genfuzz replaces only files"
    )
    link = tmp_path / "link.urdf"
    link.symlink_to(tmp_path / "elsewhere.urdf")
    with pytest.raises(OutputError) as info:
        atomic_write(link, "x")
    assert str(info.value) == (
        f"{link}: is a symbolic link; give the file it points to ({tmp_path / 'elsewhere.urdf'})"
    )
    with pytest.raises(OutputError) as info:
        atomic_write(tmp_path, "x")
    assert str(info.value) == f"{tmp_path}: is a folder, not a file"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arm.urdf", "link.urdf"]
    assert fifo.is_fifo()


def test_a_failed_write_is_an_output_error_and_leaves_nothing(tmp_path) -> None:
    blocker = tmp_path / "plain"
    blocker.write_text("")
    with pytest.raises(OutputError) as info:
        atomic_write(blocker / "file.txt", "x")
    assert str(info.value) == f"{blocker / 'file.txt'}: cannot be written: Not a directory"
    with pytest.raises(ValueError), atomic_open(tmp_path / "b.txt") as fh:
        fh.write("half")
        raise ValueError
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain"]


def test_an_unwritable_folder_is_an_output_error(tmp_path) -> None:
    target = tmp_path / "ro" / "file.txt"
    target.parent.mkdir()
    target.parent.chmod(0o500)
    try:
        if os.access(target.parent, os.W_OK):
            pytest.skip("root writes anywhere")
        with pytest.raises(OutputError) as info:
            atomic_write(target, "x")
        assert str(info.value) == f"{target}: cannot be written: Permission denied"
    finally:
        target.parent.chmod(0o700)


@pytest.mark.parametrize("name", ["", ".", "..", "../x", "a/b", "a\\b", "a\x00"])
def test_a_name_from_data_stays_inside_its_folder(tmp_path, name) -> None:
    with pytest.raises(OutputError) as info:
        inside(tmp_path, name)
    assert info.value.reason == "is not a plain file name inside its folder"
    assert inside(tmp_path, "spread_x.png") == tmp_path / "spread_x.png"


def test_make_arm_refuses_a_fifo(tmp_path) -> None:
    fifo = tmp_path / "null"
    os.mkfifo(fifo)
    out = subprocess.run(
        [sys.executable, "-m", "genfuzz", "make-arm", "2", "--out", str(fifo)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert out.returncode == 1
    assert out.stderr == (
        f"genfuzz: error: {fifo}: is a FIFO (named pipe), not a regular file; "
        "genfuzz replaces only files\n"
    )
    assert fifo.is_fifo()


def test_a_run_keeps_controller_names_inside_its_folder(tmp_path) -> None:
    from genfuzz import load_robot, paper_controller, paper_scenario
    from genfuzz.runner import run

    with pytest.raises(OutputError) as info:
        run(load_robot("twolink"), paper_scenario(), {"../x": paper_controller()}, tmp_path / "o")
    assert (
        str(info.value)
        == f"{tmp_path / 'o' / '../x.csv'}: is not a plain file name inside its folder"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == []
