"""genfuzz.report.folder: what a run folder is called and which files it holds."""

from __future__ import annotations

from pathlib import Path

from genfuzz.report.folder import default_out, run_file_names, safe_folder_name, state_file


def test_the_default_folder_is_chosen_by_genfuzz_not_the_urdf() -> None:
    assert safe_folder_name("/abs/path") == "abs_path"
    assert safe_folder_name("../../x") == "x"
    assert safe_folder_name("..") == "robot"
    assert safe_folder_name("ur5") == "ur5"
    assert safe_folder_name("a b\\c\x00") == "a_b_c"
    assert safe_folder_name(".hidden") == "hidden"
    assert len(safe_folder_name("x" * 500)) == 64


def test_default_out_is_one_safe_folder_under_genfuzz_out(twolink) -> None:
    assert default_out(twolink) == Path("genfuzz-out") / "twolink"


def test_the_files_of_a_run() -> None:
    assert state_file("out", "afismc") == Path("out") / "afismc.state.npz"
    assert run_file_names(["ctc"], figures=False) == ["summary.json", "ctc.csv"]
    assert run_file_names(["afismc"], adaptive=["afismc"]) == [
        "summary.json",
        "afismc.csv",
        "afismc.state.npz",
        "tracking_afismc.png",
        "adaptation_afismc.png",
        "errors.png",
    ]
