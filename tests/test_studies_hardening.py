"""Studies and tuning under hostile inputs: diverging samples, tampered rows and journals,
folders that are not theirs, planted worker files, names that are paths.

Each case is one line, loses nothing already computed, and writes nothing
outside its folder; everything runs serially in this process, in seconds.
"""

from __future__ import annotations

import json
import os
import pickle
from pathlib import Path

import pytest

from genfuzz.cli import main
from genfuzz.exceptions import OutputError, RunFolderError
from genfuzz.report.folder import MANIFEST, output_lock
from genfuzz.studies.gains import write_gains
from genfuzz.studies.journal import check_journal
from genfuzz.studies.report import _num
from genfuzz.studies.store import ROWS, RowStore, finite_row
from genfuzz.studies.task import SampleError, urdf_file
from tests.conftest import TWOLINK

DIVERGING = """\
robot = "twolink"
duration = 0.5
[controllers.ctc]
[study]
samples = 3
[study.disturbance]
scale = { uniform = [0.0, 1e5] }
"""

SMALL = """\
robot = "twolink"
duration = 0.2
[controllers.ctc]
[study]
samples = 2
"""

ROW = {
    "robot": "r", "controller": "c", "sample": 0, "hash": "h", "diverged": False,
    "saturated": False, "x": {"payload.mass": 1.0}, "params": {"payload.mass": 1.0},
    "duration_s": 1.0, "tail_rms_error": 0.01, "chattering": 5.0, "peak_torque": 3.0,
}  # fmt: skip


def study(tmp_path: Path, text: str = SMALL, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def run(*argv: str) -> int:
    return main([*argv, "--scheduler", "serial", "--quiet", "--no-figures"])


# ------------------------------------------------------------ diverged = ∞
def test_a_study_whose_samples_diverge_finishes_and_reports_them(tmp_path: Path) -> None:
    out = tmp_path / "o"
    assert (
        main(
            [
                "study",
                str(study(tmp_path, DIVERGING)),
                "--out",
                str(out),
                "--scheduler",
                "serial",
                "--quiet",
            ]
        )
        == 0
    )  # fmt: skip  (figures too)
    rows = [json.loads(line) for line in (out / ROWS).read_text().splitlines()]
    assert len(rows) == 3 and all(r["diverged"] and r["tail_rms_error"] is None for r in rows)
    stats = json.loads((out / "study.json").read_text())["statistics"][0]
    assert stats["diverged_rate"] == 1.0 and stats["tail_rms_error"]["p95"] is None
    assert "| 100.0 % |" in (out / "study.md").read_text()
    assert run("study", str(tmp_path / "s.toml"), "--out", str(out)) == 0  # a rerun reuses


def test_the_policy_writes_nan_as_null_and_marks_the_row() -> None:
    row = finite_row({**ROW, "tail_rms_error": float("nan"), "chattering": float("inf")})
    assert row["tail_rms_error"] is None and row["chattering"] is None and row["diverged"]
    assert _num(-1e308) == "-1e+308" and _num(float("inf")) == "∞"


# ------------------------------------------------------------ rows.jsonl
def test_a_torn_last_line_is_dropped_and_cut_off(tmp_path: Path) -> None:
    with RowStore(tmp_path) as store:
        store.append(ROW)
    with open(tmp_path / ROWS, "a") as fh:
        fh.write('{"robot": "r", "contr')
    again = RowStore(tmp_path)
    assert len(again) == 1 and again.skipped == 1
    again.append({**ROW, "sample": 1})
    again.close()
    lines = (tmp_path / ROWS).read_text().splitlines()
    assert len(lines) == 2 and all(json.loads(line) for line in lines)


@pytest.mark.parametrize(
    "line, reason",
    [
        (b"\x7fELF\x00\x01\n", "invalid JSON: Expecting value at byte 0"),
        (b"\xff\xfe\n", "not UTF-8 text (byte 0 is 0xff)"),
        (b'{"robot": "r"}\n', "not a row (no 'controller')"),
        (b"[1, 2]\n", "not a row (not a JSON object but list)"),
        (b'{"robot": 1}\n', "not a row ('robot' is int, expected str)"),
        (b"NaN\n", "invalid JSON: NaN is not JSON"),
        (b"[" * 100 + b"]" * 100 + b"\n", "nested deeper than the limit of 64 levels (set "
         "GENFUZZ_MAX_DEPTH to raise it)"),
    ],
)  # fmt: skip
def test_a_tampered_line_is_one_error(tmp_path: Path, line: bytes, reason: str) -> None:
    with RowStore(tmp_path) as store:
        store.append(ROW)
    with open(tmp_path / ROWS, "ab") as fh:
        fh.write(line)
    with pytest.raises(RunFolderError) as info:
        RowStore(tmp_path)
    assert str(info.value) == (
        f"{tmp_path / ROWS}: line 2: {reason}; move the file away to recompute"
    )


def test_a_rows_symlink_never_appends_outside_the_folder(tmp_path: Path) -> None:
    outside = tmp_path / "elsewhere.jsonl"
    outside.write_text("")
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / ROWS).symlink_to(outside)
    with pytest.raises(RunFolderError) as info:
        RowStore(tmp_path / "o")
    assert str(info.value) == (
        f"{tmp_path / 'o' / ROWS}: is a symbolic link; genfuzz reads and appends rows only in "
        "its folder"
    )
    assert outside.read_text() == ""


def test_a_rows_fifo_does_not_hang(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / ROWS)
    with pytest.raises(RunFolderError, match="not a regular file but a FIFO"):
        RowStore(tmp_path)


# ------------------------------------------------------------------ folders
def test_a_study_file_named_rows_jsonl_does_not_replace_the_rows(tmp_path: Path) -> None:
    src = tmp_path / "src"
    src.mkdir()
    path = study(src, name=ROWS)
    out = tmp_path / "o"
    assert run("study", str(path), "--out", str(out)) == 0
    assert all(
        json.loads(line)["robot"] == "twolink" for line in (out / ROWS).read_text().splitlines()
    )


def test_rerunning_from_the_copy_in_the_folder_works(tmp_path: Path) -> None:
    out = tmp_path / "o"
    assert run("study", str(study(tmp_path)), "--out", str(out)) == 0
    assert (out / "s.toml").is_file()
    assert run("study", str(out / "s.toml"), "--out", str(out)) == 0


def test_a_busy_study_folder_is_refused(tmp_path: Path, capsys) -> None:
    out = tmp_path / "o"
    with output_lock(out):
        assert run("study", str(study(tmp_path)), "--out", str(out)) == 1
    assert capsys.readouterr().err.strip() == (
        f"genfuzz: error: {out}: is busy: another genfuzz run is writing it"
    )


def test_a_robot_named_like_a_path_draws_inside_out(tmp_path: Path) -> None:
    urdf = tmp_path / "evil.urdf"
    urdf.write_text(TWOLINK.read_text().replace('name="twolink"', 'name="../../../X"', 1))
    path = study(tmp_path, SMALL.replace('robot = "twolink"', f'robot = "{urdf}"'))
    out = tmp_path / "deep" / "o"
    assert main(["study", str(path), "--out", str(out), "--scheduler", "serial", "--quiet"]) == 0
    assert (out / "spread_X.png").is_file()
    assert not list(tmp_path.rglob("X")) and not (tmp_path / "spread_X.png").exists()


TUNE = ["--controller", "ctc", "--trials", "2", "--samples", "1", "--holdout", "1"]


def tune_config(tmp_path: Path) -> Path:
    return study(tmp_path, "duration = 0.2\n[study]\nseed = 1\n", name="t.toml")


def test_tune_keeps_the_users_gains_and_a_second_tuning_refuses(tmp_path: Path, capsys) -> None:
    config = tune_config(tmp_path)
    out = tmp_path / "t"
    out.mkdir()
    (out / "gains.toml").write_text("# mine\n")
    assert main(["tune", "twolink", *TUNE, "--config", str(config), "--out", str(out),
                 "--scheduler", "serial", "--quiet"]) == 1  # fmt: skip
    assert capsys.readouterr().err.strip() == (
        f"genfuzz: error: {out}: exists and is not a genfuzz output folder (no optuna.journal); "
        "choose another --out"
    )
    assert (out / "gains.toml").read_text() == "# mine\n"
    (out / MANIFEST).write_text(
        '{"genfuzz_files": ["rows.jsonl"]}'
    )  # genfuzz's, but not gains.toml
    assert main(["tune", "twolink", *TUNE, "--config", str(config), "--out", str(out),
                 "--scheduler", "serial", "--quiet"]) == 1  # fmt: skip
    assert capsys.readouterr().err.strip() == (
        f"genfuzz: error: {out / 'gains.toml'}: is not a file genfuzz wrote; move it or choose "
        "another --out"
    )
    assert (out / "gains.toml").read_text() == "# mine\n"
    fresh = tmp_path / "fresh"
    args = ["--config", str(config), "--out", str(fresh), "--scheduler", "serial", "--quiet"]
    assert main(["tune", "twolink", *TUNE, *args]) == 0
    assert MANIFEST in os.listdir(fresh)
    assert main(["tune", "twolink", *TUNE, *args]) == 0  # the same tuning: it resumes
    other = ["--controller", "pdg", *TUNE[2:]]
    assert main(["tune", "twolink", *other, *args]) == 1
    assert (
        capsys.readouterr()
        .err.strip()
        .startswith(f"genfuzz: error: {fresh}: holds another tuning (genfuzz-twolink-ctc-")
    )


def test_a_tuning_cut_mid_write_resumes(tmp_path: Path) -> None:
    config = tune_config(tmp_path)
    out = tmp_path / "t"
    args = ["--config", str(config), "--out", str(out), "--scheduler", "serial", "--quiet"]
    assert main(["tune", "twolink", *TUNE, *args]) == 0
    with open(out / "optuna.journal", "a") as fh:
        fh.write('{"op_code": 5, "worker_id": "x", "tri')  # cut mid-line
    with open(out / ROWS, "a") as fh:
        fh.write('{"robot": "twolink", "contr')
    assert check_journal(out / "optuna.journal") > 0
    assert (out / "optuna.journal").read_text().endswith("\n")
    more = ["--controller", "ctc", "--trials", "3", *TUNE[4:]]
    assert main(["tune", "twolink", *more, *args]) == 0


def test_a_journal_symlink_is_refused(tmp_path: Path) -> None:
    (tmp_path / "x").write_text("")
    (tmp_path / "optuna.journal").symlink_to(tmp_path / "x")
    with pytest.raises(RunFolderError, match="is a symbolic link"):
        check_journal(tmp_path / "optuna.journal")


def test_a_newline_in_out_stays_in_the_comments(tmp_path: Path) -> None:
    import tomllib

    path = write_gains(tmp_path / "g.toml", {"ctc": {"kp": 1.0}}, ["genfuzz tune --out 'a\nb\rc'"])
    assert tomllib.loads(path.read_text()) == {"controllers": {"ctc": {"kp": 1.0}}}


# ---------------------------------------------------------- worker files
def test_the_workers_urdf_is_private_checked_and_never_followed(tmp_path: Path) -> None:
    text = TWOLINK.read_text()
    path = urdf_file(text)
    folder = path.parent
    assert folder.stat().st_mode & 0o777 == 0o700 and folder.stat().st_uid == os.getuid()
    assert path.read_text() == text
    path.write_text(text.replace("twolink", "planted"))  # someone replaced it
    assert urdf_file(text).read_text() == text
    target = tmp_path / "victim"
    target.write_text("keep")
    path.unlink()
    path.symlink_to(target)  # a planted link
    assert urdf_file(text).read_text() == text and not path.is_symlink()
    assert target.read_text() == "keep"


def test_a_sample_error_crosses_processes_as_one_line() -> None:
    error = pickle.loads(pickle.dumps(SampleError("sample 3 (ctc on twolink): boom")))
    assert isinstance(error, SampleError) and str(error) == "sample 3 (ctc on twolink): boom"


# ------------------------------------------------------------ payloads
def test_the_papers_two_payloads_survive_sampling() -> None:
    import tomllib

    from genfuzz.robots import load_robot
    from genfuzz.studies.sample import make_sample
    from genfuzz.studies.spec import parse_montecarlo

    robot = load_robot("twolink")

    def payloads(table: str) -> list:
        st = parse_montecarlo(tomllib.loads('robot = "twolink"\n[study]\n' + table))
        base = st.config.scenario(robot, None)
        assert len(base.uncertainty.payloads) == 2  # the paper's scenario
        return list(make_sample(st, robot.with_gravity(base.gravity), base, 1).scenario
                    .uncertainty.payloads)  # fmt: skip

    assert len(payloads("[study.friction]\nscale = 1.0\n")) == 2
    sampled = payloads("[study.payload]\nmass = { uniform = [0.0, 3.0] }\n")
    assert len(sampled) == 2
    assert list(sampled[1].masses) == [0.0, 0.0, -0.4] and list(sampled[1].times)[1] == 20.0


def test_no_error_for_a_folder_of_ours_and_none_for_another(tmp_path: Path) -> None:
    with pytest.raises(OutputError):
        RowStore(TWOLINK)


def test_a_memory_budget_beyond_the_machine_is_one_line(capsys) -> None:
    with pytest.raises(SystemExit) as info:  # argparse: before anything runs
        main(["run", "twolink", "--memory-budget", "1e300", "--out", "o"])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("genfuzz: error: argument --memory-budget: '1e300' MiB is more than ")
    assert err.endswith(" MiB)") and "\n" not in err
