"""docs/errors.md is true to the code: every row's command gives its exit code and message."""

from __future__ import annotations

import os
import re
import shlex
import shutil

import pytest

from genfuzz.cli import main
from tests.conftest import ROOT, TWOLINK
from tests.error_inputs import FILES, SPECIAL

ROW = re.compile(
    r"^\| (?P<what>.+?) \| `(?P<cmd>genfuzz [^`]+)` \| (?P<code>\d+) \| `(?P<msg>.+)` \|$"
)
ROWS = [
    m.groupdict()
    for line in (ROOT / "docs" / "errors.md").read_text(encoding="utf-8").splitlines()
    if (m := ROW.match(line))
]


def test_the_table_is_not_empty() -> None:
    assert len(ROWS) >= 40


def test_every_input_file_is_documented() -> None:
    commands = " ".join(row["cmd"] for row in ROWS)
    for name in [*FILES, *SPECIAL]:
        assert name.split("/")[0] in commands, name


@pytest.fixture
def inputs(tmp_path, monkeypatch):
    for name, content in FILES.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
    (tmp_path / "folder.urdf").mkdir()
    for name, kind in SPECIAL.items():
        assert kind == "fifo"
        os.mkfifo(tmp_path / name)
    shutil.copy(TWOLINK, tmp_path / "twolink.urdf")
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("row", ROWS, ids=[r["cmd"] for r in ROWS])
def test_documented_error(inputs, capfd, row) -> None:
    argv = shlex.split(row["cmd"])[1:]
    if argv[0] == "run":  # never a long run, should a case stop failing
        argv += ["--out", "o", "--quiet", "--no-figures"]
        if "--duration" not in argv and "--reference" not in argv:
            argv += ["--duration", "0.05"]
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    captured = capfd.readouterr()  # fd 2 too: no note of urdfdom's may leak
    assert code == int(row["code"])
    assert captured.err == row["msg"].replace("\\|", "|") + "\n"
    assert "Traceback" not in captured.err
    assert not (inputs / "o").exists()  # nothing half-written
