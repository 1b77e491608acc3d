"""genfuzz.runner: several controllers, divergence, interruption, output folders."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from genfuzz import OutputError, paper_computed_torque, paper_controller, paper_scenario
from genfuzz.runner import run
from tests.conftest import ROOT, TWOLINK


def test_divergence_is_recorded_and_the_others_still_run(tmp_path, twolink) -> None:
    scenario = paper_scenario().with_(duration=2.0)
    controllers = {
        "printed": paper_controller(m_law="printed"),
        "ctc": paper_computed_torque(twolink),
    }
    report = run(twolink, scenario, controllers, tmp_path / "out", figures=False)
    assert len(report.errors) == 1 and report.errors[0].startswith("printed: diverged at t = ")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    bad, good = summary["controllers"]["printed"], summary["controllers"]["ctc"]
    assert bad["diverged"] is True and 0 < bad["stopped_at"] < 1.0
    assert bad["message"].startswith("diverged at t = ")
    assert good["diverged"] is False and good["samples"] == 2000
    rows = (tmp_path / "out" / "printed.csv").read_text().splitlines()
    assert len(rows) - 1 == bad["samples"] == round(bad["stopped_at"] / 1e-3)


def test_cli_exit_code_on_divergence(tmp_path, monkeypatch, capsys) -> None:
    from genfuzz.cli import main
    from genfuzz.controllers import registry

    monkeypatch.setitem(
        registry.CONTROLLERS, "afismc", lambda robot, sc: paper_controller(m_law="printed")
    )
    code = main(
        [
            "run",
            str(TWOLINK),
            "--duration",
            "2",
            "--quiet",
            "--no-figures",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert code == 1
    err = capsys.readouterr().err
    assert err.startswith("genfuzz: error: afismc: diverged at t = ")
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["controllers"]["afismc"]["diverged"] is True
    assert summary["controllers"]["ctc"]["diverged"] is False


def test_a_plant_stop_is_one_line_exit_1_and_no_more_runs(tmp_path, monkeypatch, capsys) -> None:
    from genfuzz.cli import main
    from genfuzz.sim import api
    from tests.test_sim import ClockedPlant

    made: list[ClockedPlant] = []

    def make_plant(name, robot, uncertainty=None, **options):
        made.append(ClockedPlant(stop_at=50))
        return made[-1]

    monkeypatch.setattr(api, "make_plant", make_plant)
    out = tmp_path / "o"
    code = main(
        ["run", str(TWOLINK), "--duration", "1", "--quiet", "--no-figures", "--out", str(out)]
    )
    assert code == 1
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert errors == [
        "genfuzz: error: afismc: plant stopped at t = 0.049 s: fake: the guard tripped"
    ]
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["controllers"]) == ["afismc"]  # a stopped robot runs no more
    stopped = summary["controllers"]["afismc"]
    assert stopped["diverged"] is False and stopped["stopped_at"] == pytest.approx(0.049)
    assert stopped["plant"] == {"ticks": 50, "missed": 0} and stopped["samples"] == 50
    assert len((out / "afismc.csv").read_text().splitlines()) == 51
    assert len(made) == 1 and made[0].closed == 1


def test_a_second_run_replaces_the_folder_whole(tmp_path, twolink) -> None:
    out = tmp_path / "out"
    scenario = paper_scenario().with_(duration=0.2)
    run(twolink, scenario, ["afismc", "ctc"], out, figures=True)
    assert (out / "afismc.csv").exists() and (out / "tracking_ctc.png").exists()
    report = run(twolink, scenario, ["ctc"], out, figures=False)
    assert sorted(p.name for p in out.iterdir()) == [
        ".genfuzz-files.json",
        "ctc.csv",
        "summary.json",
    ]
    assert sorted(p.name for p in report.files) == ["ctc.csv", "summary.json"]
    # Nothing left beside it either.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_refuses_a_folder_that_is_not_a_run(tmp_path, twolink) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    with pytest.raises(OutputError) as info:
        run(twolink, paper_scenario().with_(duration=0.1), ["ctc"], out)
    assert str(info.value) == (
        f"{out}: exists and is not a genfuzz output folder (no summary.json); choose another --out"
    )
    assert (out / "thesis.tex").read_text() == "precious"


def _cpu_seconds(pid: int) -> float:
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interruption_writes_what_was_simulated(tmp_path, twolink, signum, code) -> None:
    # Compile (or load) the numba kernels here first, so that the child only loads them.
    run(twolink, paper_scenario().with_(duration=0.01), ["afismc", "ctc"], tmp_path / "warm")
    out = tmp_path / "o"
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "genfuzz",
            "run",
            str(TWOLINK),
            "--out",
            str(out),
            "--no-figures",
            "--quiet",
            "--controller",
            "afismc,ctc",
            "--duration",
            "1800",  # long enough to be interrupted whatever the speed
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    # Wait until it has spent enough CPU time to be simulating (past the imports).
    deadline = time.monotonic() + 120
    while _cpu_seconds(proc.pid) < 8.0 and time.monotonic() < deadline:
        assert proc.poll() is None
        time.sleep(0.1)
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr
    assert "genfuzz: interrupted at t = " in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True
    assert list(summary["controllers"]) == ["afismc"]  # ctc never started
    afismc = summary["controllers"]["afismc"]
    assert 0 < afismc["stopped_at"] < 1800.0
    data = np.loadtxt(out / "afismc.csv", delimiter=",", skiprows=1, ndmin=2)
    assert data.shape[0] == afismc["samples"] > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o", "warm"]  # no staging left


def test_run_files_are_readable_by_others(tmp_path, twolink) -> None:
    old = os.umask(0o022)
    try:
        run(twolink, paper_scenario().with_(duration=0.1), ["ctc"], tmp_path / "o", figures=False)
    finally:
        os.umask(old)
    for path in [tmp_path / "o", *(tmp_path / "o").iterdir()]:
        assert path.stat().st_mode & 0o044 == 0o044, path


def test_a_rerun_keeps_the_users_files(tmp_path, twolink) -> None:
    out = tmp_path / "out"
    scenario = paper_scenario().with_(duration=0.05)
    run(twolink, scenario, ["afismc", "ctc"], out, figures=False)
    (out / "notes.txt").write_text("mine")
    (out / "arm.urdf").write_text(TWOLINK.read_text())
    (out / "study.toml").write_text("duration = 1\n")
    (out / "data").mkdir()
    (out / "data" / "x.csv").write_text("1")
    run(twolink, scenario, ["ctc"], out, figures=False)
    assert sorted(p.name for p in out.iterdir()) == [
        ".genfuzz-files.json",
        "arm.urdf",
        "ctc.csv",
        "data",
        "notes.txt",
        "study.toml",
        "summary.json",
    ]
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "data" / "x.csv").read_text() == "1"
    assert json.loads((out / ".genfuzz-files.json").read_text()) == {
        "genfuzz_files": ["ctc.csv", "summary.json"]
    }
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_rerun_from_a_urdf_inside_its_run_folder(tmp_path) -> None:
    from genfuzz.cli import main

    out = tmp_path / "out"
    args = ["--out", str(out), "--quiet", "--no-figures", "--duration", "0.05"]
    assert main(["run", str(TWOLINK), *args, "--controller", "ctc"]) == 0
    urdf = out / "arm.urdf"
    urdf.write_text(TWOLINK.read_text())
    assert main(["run", str(urdf), *args, "--controller", "pdg"]) == 0
    assert urdf.read_text() == TWOLINK.read_text()
    assert sorted(p.name for p in out.iterdir()) == [
        ".genfuzz-files.json",
        "arm.urdf",
        "pdg.csv",
        "summary.json",
    ]


def test_refuses_to_overwrite_a_users_file_of_an_output_name(tmp_path, twolink) -> None:
    out = tmp_path / "out"
    scenario = paper_scenario().with_(duration=0.05)
    run(twolink, scenario, ["ctc"], out, figures=False)
    (out / "pdg.csv").write_text("mine")
    with pytest.raises(OutputError) as info:
        run(twolink, scenario, ["pdg"], out, figures=False)
    assert str(info.value) == (
        f"{out / 'pdg.csv'}: is not a file genfuzz wrote; move it or choose another --out"
    )
    assert (out / "pdg.csv").read_text() == "mine"


def test_stale_staging_of_a_dead_process_is_removed(tmp_path, twolink) -> None:
    proc = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    dead = int(proc.stdout)
    out = tmp_path / "out"
    (tmp_path / f".out.new-{dead}-abcd1234").mkdir()
    (tmp_path / f".out.new-{dead}-abcd1234" / "summary.json").write_text("{}")
    alive = tmp_path / f".out.new-{os.getpid()}-abcd1234"  # this process: kept
    alive.mkdir()
    run(twolink, paper_scenario().with_(duration=0.05), ["ctc"], out, figures=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == [alive.name, "out"]


def test_sigkill_leaves_nothing_the_next_run_does_not_remove(tmp_path, twolink) -> None:
    out = tmp_path / "o"
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    code = (
        "import os, signal, sys\n"
        "from pathlib import Path\n"
        "from genfuzz.report.folder import staged_folder\n"
        "with staged_folder(Path(sys.argv[1])) as s:\n"
        "    (s / 'summary.json').write_text('{}')\n"
        "    os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(out)], env=env)
    assert proc.returncode == -signal.SIGKILL
    assert [p.name.startswith(".o.new-") for p in tmp_path.iterdir()] == [True]
    run(twolink, paper_scenario().with_(duration=0.05), ["ctc"], out, figures=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_a_busy_output_folder_is_refused_before_simulating(tmp_path, twolink) -> None:
    from genfuzz.report.folder import output_lock

    out = tmp_path / "out"
    with output_lock(out):
        with pytest.raises(OutputError) as info:
            run(twolink, paper_scenario().with_(duration=600.0), ["ctc"], out)
    assert str(info.value) == f"{out}: is busy: another genfuzz run is writing it"


def test_an_unwritable_output_folder_is_refused_before_simulating(twolink) -> None:
    with pytest.raises(OutputError) as info:  # not even root writes there
        run(twolink, paper_scenario().with_(duration=600.0), ["ctc"], Path("/proc/genfuzz/out"))
    assert str(info.value).startswith("/proc: is not writable")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_a_read_only_output_folder_is_refused_before_simulating(tmp_path, twolink) -> None:
    locked = tmp_path / "ro"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(OutputError) as info:
            run(twolink, paper_scenario().with_(duration=600.0), ["ctc"], locked / "out")
    finally:
        locked.chmod(0o700)
    assert str(info.value) == f"{locked}: is not writable"


def test_a_run_too_long_for_memory_is_refused_before_allocating(twolink) -> None:
    from genfuzz import ConfigError
    from genfuzz.runner import check_run_size

    with pytest.raises(ConfigError) as info:
        check_run_size(2, paper_scenario().with_(duration=1e9))
    assert str(info.value) == (
        "a run of 1e+12 steps (duration 1e+09 s / dt 0.001 s) exceeds the limit of 1e+08 "
        "steps (set GENFUZZ_MAX_STEPS to raise it)"
    )
    with pytest.raises(ConfigError) as info:
        check_run_size(2, paper_scenario().with_(duration=1e4))
    assert str(info.value) == (
        "a run of 1e+07 steps × 2 joints (duration 10000 s / dt 0.001 s) would record "
        "3920 MB, over the limit of 1024 MB (set GENFUZZ_MAX_RUN_MB to raise it)"
    )


def _gone(pid: int, within: float = 5.0) -> bool:
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        try:
            with open(f"/proc/{pid}/stat") as fh:
                if fh.read().rsplit(")", 1)[1].split()[0] == "Z":
                    return True
        except FileNotFoundError:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("pool", ["figures", "compare"])
def test_workers_die_with_their_parent(pool) -> None:
    code = (
        "from genfuzz.runner import _figure_workers\n"
        "with _figure_workers(4, True) as pool:\n"
        "    futures = [pool.submit(time.sleep, 600) for _ in range(2)]\n"
        "    time.sleep(1.0)\n"
        "    print(' '.join(str(p) for p in pool._processes), flush=True)\n"
        "    time.sleep(600)\n"
    )
    if pool == "compare":  # the executor's own pool, as compare builds it
        code = (
            "from genfuzz.studies.executor import LocalProcessExecutor\n"
            "import threading\n"
            "ex = LocalProcessExecutor(2)\n"
            "def spy():\n"
            "    import concurrent.futures.process as p\n"
            "    while True:\n"
            "        time.sleep(0.2)\n"
            "        for obj in __import__('gc').get_objects():\n"
            "            if isinstance(obj, p.ProcessPoolExecutor) and obj._processes:\n"
            "                if len(obj._processes) == 2:\n"
            "                    print(' '.join(map(str, obj._processes)), flush=True)\n"
            "                    return\n"
            "threading.Thread(target=spy, daemon=True).start()\n"
            "ex.map(time.sleep, [600, 600])\n"
        )
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.Popen(
        [sys.executable, "-c", "import os, sys, time\n" + code],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert proc.stdout is not None
    pids = [int(p) for p in proc.stdout.readline().split()]
    assert len(pids) == 2
    proc.kill()  # SIGKILL: no handler of the parent's runs
    proc.wait()
    assert all(_gone(pid) for pid in pids)


def test_a_symbolic_link_as_output_folder_is_refused(tmp_path, twolink) -> None:
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    with pytest.raises(OutputError) as info:
        run(twolink, paper_scenario().with_(duration=0.05), ["ctc"], tmp_path / "link")
    assert str(info.value) == (
        f"{tmp_path / 'link'}: is a symbolic link; give the folder it points to "
        f"{'(' + str(tmp_path / 'real') + ')'}"
    )


def test_the_current_folder_as_output_is_refused(tmp_path, twolink, monkeypatch) -> None:
    out = tmp_path / "out"
    run(twolink, paper_scenario().with_(duration=0.05), ["ctc"], out, figures=False)
    monkeypatch.chdir(out)
    for given in (Path("."), Path(""), out, tmp_path):
        with pytest.raises(OutputError) as info:
            run(twolink, paper_scenario().with_(duration=0.05), ["ctc"], given, figures=False)
        assert str(info.value) == (
            f"{given}: is the current folder or holds it; choose a folder inside it as --out"
        )


def test_a_step_over_the_period_is_one_warning_line(tmp_path, monkeypatch, capsys) -> None:
    """A controller whose step takes longer than dt: on hardware, a missed deadline."""
    import time

    from genfuzz.cli import main
    from genfuzz.controllers import ComputedTorque

    class Slow(ComputedTorque):
        def compute(self, q, dq, ddq_des, err, dt):
            if abs(err.ie[0]) == 0.0:  # the first step only
                time.sleep(3 * dt)
            return super().compute(q, dq, ddq_des, err, dt)

    from genfuzz.controllers import registry

    monkeypatch.setenv("GENFUZZ_LATENCY_WARNING", "1")
    monkeypatch.setitem(registry.CONTROLLERS, "ctc", lambda robot, sc, **g: Slow(robot, 50, 20))
    argv = ["run", str(TWOLINK), "--controller", "ctc", "--duration", "0.2", "--quiet"]
    assert main([*argv, "--no-figures", "--out", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err.splitlines()
    warned = [line for line in err if "took longer than the 1 ms period" in line]
    assert len(warned) == 1 and warned[0].startswith("genfuzz: warning: ctc: ")
    assert warned[0].endswith("on hardware this run would have missed deadlines")
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    lat = summary["controllers"]["ctc"]["step_latency"]
    assert lat["over_period"] >= 1 and lat["max_us"] >= 3000 and lat["steps"] == 200
