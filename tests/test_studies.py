"""Monte Carlo studies (genfuzz/studies/): samples, model error, rows, and real clusters.

The cluster tests start a real dask.distributed scheduler and two workers on
127.0.0.1 (tests/dask_cluster.py), run the CLI against them as a user would,
and stop them after.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from genfuzz.exceptions import ConfigError
from genfuzz.robots import load_robot
from genfuzz.studies.distributions import parse_distribution
from genfuzz.studies.model_error import perturbed
from genfuzz.studies.spec import parse_montecarlo
from genfuzz.studies.store import ROWS, RowStore
from tests.dask_cluster import Cluster, env

TINY = """\
robot = "twolink"
duration = {duration}
[controllers.ctc]
[controllers.smc]
k = 15.0
[study]
samples = {samples}
seed = 3
[study.payload]
mass = {{ uniform = [0.0, 2.0] }}
time = {{ uniform = [0.1, 0.5] }}
[study.friction]
scale = {{ uniform = [0.0, 2.0] }}
[study.initial]
offset = {{ normal = [0.0, 0.02] }}
[study.model_error]
mass = 0.2
inertia = 0.2
"""


def tiny(tmp_path: Path, samples: int = 4, duration: float = 1.0) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY.format(samples=samples, duration=duration))
    return path


def study_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "genfuzz", "study", *args, "--quiet"],
        capture_output=True,
        text=True,
        env=env(),
        timeout=timeout,
        check=False,
    )


def rows_of(folder: Path) -> list[dict]:
    lines = (folder / ROWS).read_text().splitlines()
    return [json.loads(line) for line in lines]


def comparable(rows: list[dict]) -> list[dict]:
    """Rows without the wall time, in key order."""
    out = [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]
    return sorted(out, key=lambda r: (r["robot"], r["controller"], r["sample"]))


# ----------------------------------------------------------------- samples
def parse(text: str):
    import tomllib

    return parse_montecarlo(tomllib.loads(text))


def test_a_sample_depends_on_seed_and_index_only() -> None:
    study = parse(TINY.format(samples=4, duration=1.0))
    a, b = study.draw(2, 2), study.draw(2, 2)
    assert a == b
    assert study.draw(3, 2) != a
    assert set(a) == {
        "friction.scale",
        "initial.offset",
        "model_error.inertia",
        "model_error.mass",
        "payload.mass",
        "payload.time",
    }
    assert len(a["initial.offset"]) == 2 and 0.0 <= a["payload.mass"] <= 2.0
    # removing a parameter changes no other draw
    without = parse(
        TINY.format(samples=4, duration=1.0).replace(
            "[study.friction]\nscale = { uniform = [0.0, 2.0] }\n", ""
        )
    )
    assert {k: v for k, v in a.items() if k != "friction.scale"} == without.draw(2, 2)


def test_another_seed_draws_other_samples() -> None:
    one = parse(TINY.format(samples=4, duration=1.0))
    other = parse(TINY.format(samples=4, duration=1.0).replace("seed = 3", "seed = 4"))
    assert one.draw(0, 2)["payload.mass"] != other.draw(0, 2)["payload.mass"]


def test_distributions_draw_inside_their_support() -> None:
    rng = np.random.default_rng(0)
    u = parse_distribution("x", {"uniform": [1.0, 2.0]}).sample(rng, 1000)
    assert u.min() >= 1.0 and u.max() <= 2.0
    lu = parse_distribution("x", {"loguniform": [0.1, 10.0]}).sample(rng, 1000)
    assert lu.min() >= 0.1 and lu.max() <= 10.0 and np.median(lu) == pytest.approx(1.0, rel=0.3)
    c = parse_distribution("x", {"choice": [0, 5]}).sample(rng, 100)
    assert set(c.tolist()) == {0.0, 5.0}
    assert parse_distribution("x", 2.5).sample(rng) == 2.5


@pytest.mark.parametrize(
    "value, message",
    [
        ({"uniform": [2, 1]}, "x.uniform: low 2 > high 1"),
        (
            {"gauss": [0, 1]},
            "x: unknown distribution 'gauss'; distributions: uniform, normal, loguniform, choice",
        ),
        ({"normal": [0]}, "x.normal: expected 2 numbers, got 1"),
        ({"loguniform": [0, 1]}, "x.loguniform: low must be > 0, got 0"),
        ([1], "x: expected a number or one of { uniform | normal | loguniform | choice = [...] }"),
    ],
)
def test_bad_distributions(value, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_distribution("x", value)
    assert str(info.value) == message


@pytest.mark.parametrize(
    "extra, message",
    [
        (
            "[study.payload]\nweight = 1\n",
            "<study>: unknown key 'study.payload.weight'; keys: mass, time, ramp",
        ),
        (
            "[study.friction]\nscale = { uniform = [-1, 1] }\n",
            "<study>: study.friction.scale: must be >= 0, can be -1",
        ),
        ('[study.payload]\nmass = "heavy"\n', "<study>: study.payload.mass: expected numbers"),
        (
            "[study.model_error]\nmass = 1.5\n",
            "<study>: study.model_error.mass must be in [0, 1) (a fraction), got 1.5",
        ),
    ],
)
def test_bad_study_tables(extra: str, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse('robot = "twolink"\n[study]\nsamples = 2\n' + extra)
    assert str(info.value) == message


def test_a_study_needs_its_table() -> None:
    with pytest.raises(ConfigError, match=r"^<study>: \[study\] is missing$"):
        parse('robot = "twolink"\n')


def test_sensing_plugs_in_where_the_scenario_has_it() -> None:
    import dataclasses

    from genfuzz.scenarios import Scenario

    text = 'robot = "twolink"\n[study]\n[study.sensing]\nnoise = 0.001\n'
    if "sensing" in {f.name for f in dataclasses.fields(Scenario)}:
        pytest.skip("this genfuzz has Scenario.sensing: tested with its fields")
    with pytest.raises(ConfigError) as info:
        parse(text)
    assert str(info.value) == (
        "<study>: study.sensing: this genfuzz's Scenario has no sensing (realistic sensing "
        "and actuation are not in this version)"
    )


# -------------------------------------------------------------- model error
def test_model_error_changes_the_nominal_copy_only() -> None:
    robot = load_robot("ur5")
    n = robot.n
    dm = np.linspace(-0.2, 0.2, n)
    di = np.linspace(0.1, -0.1, n)
    wrong = perturbed(robot, dm, di)
    for j in range(n):
        true, bad = robot.model.inertias[j + 1], wrong.model.inertias[j + 1]
        assert bad.mass == pytest.approx(true.mass * (1 + dm[j]))
        np.testing.assert_allclose(bad.lever, true.lever)
        np.testing.assert_allclose(bad.inertia, true.inertia * (1 + di[j]))
    q = robot.home
    assert not np.allclose(robot.gravity(q), wrong.gravity(q))
    assert robot.total_mass() == pytest.approx(load_robot("ur5").total_mass())
    with pytest.raises(ConfigError, match="needs 6 values"):
        perturbed(robot, [0.1])


# -------------------------------------------------------------------- rows
ROW = {
    "robot": "r", "controller": "c", "sample": 0, "hash": "h", "diverged": False,
    "saturated": False, "x": {"payload.mass": 1.0}, "params": {"payload.mass": 1.0},
    "duration_s": 1.0, "tail_rms_error": 0.01, "chattering": 5.0, "peak_torque": 3.0,
}  # fmt: skip


def test_rows_survive_a_line_cut_short(tmp_path: Path) -> None:
    store = RowStore(tmp_path)
    row = ROW
    store.append(row)
    store.close()
    with open(tmp_path / ROWS, "a") as fh:
        fh.write('{"robot": "r", "contr')  # a crash in the middle of a write
    again = RowStore(tmp_path)
    assert len(again) == 1 and again.skipped == 1
    again.append({**row, "sample": 1})
    again.close()
    assert len(RowStore(tmp_path)) == 2


def test_serial_study_writes_rows_and_report(tmp_path: Path) -> None:
    from genfuzz.cli import main

    out = tmp_path / "out"
    assert main(["study", str(tiny(tmp_path)), "--out", str(out), "--scheduler", "serial",
                 "--quiet"]) == 0  # fmt: skip
    rows = rows_of(out)
    assert len(rows) == 8
    assert {(r["controller"], r["sample"]) for r in rows} == {
        (c, i) for c in ("ctc", "smc") for i in range(4)
    }
    by_sample = {}
    for r in rows:  # every controller sees the same samples
        by_sample.setdefault(r["sample"], []).append(r["params"])
    assert all(a == b for a, b in by_sample.values())
    for r in rows:
        assert r["tail_rms_error"] > 0 and r["chattering"] > 0 and r["peak_torque"] > 0
        assert abs(r["x"]["model_error.mass.total"]) <= 0.2  # Σδm/Σm of δ in ±20 %
        assert r["x"]["initial.offset.rms"] > 0
        assert r["diverged"] is False and len(r["joint"]["rms_error_tail"]) == 2
    stats = json.loads((out / "study.json").read_text())["statistics"]
    assert [(s["controller"], s["samples"]) for s in stats] == [("ctc", 4), ("smc", 4)]
    ctc = [r["tail_rms_error"] for r in rows if r["controller"] == "ctc"]
    assert stats[0]["tail_rms_error"]["worst"] == max(ctc)
    lo, hi = stats[0]["tail_rms_error"]["median_ci"]
    assert min(ctc) <= lo <= stats[0]["tail_rms_error"]["median"] <= hi <= max(ctc)
    text = (out / "study.md").read_text()
    assert "| twolink | ctc | 4 |" in text and "![twolink: spread per controller]" in text
    assert (out / "spread_twolink.png").stat().st_size > 10_000
    assert (out / "sensitivity_twolink.png").stat().st_size > 10_000
    assert (out / "tiny.toml").exists()
    # the same command again computes nothing; more samples compute only the new ones
    before = (out / ROWS).read_text()
    assert main(["study", str(tiny(tmp_path)), "--out", str(out), "--scheduler", "serial",
                 "--quiet", "--no-figures"]) == 0  # fmt: skip
    assert (out / ROWS).read_text() == before
    assert main(["study", str(tiny(tmp_path)), "--out", str(out), "--scheduler", "serial",
                 "--quiet", "--no-figures", "--samples", "5"]) == 0  # fmt: skip
    assert (out / ROWS).read_text().startswith(before) and len(rows_of(out)) == 10


def test_model_error_reaches_the_controllers_not_the_plant(tmp_path: Path) -> None:
    from genfuzz.studies.study import plan_study
    from genfuzz.studies.task import run_task

    text = TINY.format(samples=1, duration=1.0)
    exact = parse(text.replace("mass = 0.2\ninertia = 0.2\n", "mass = 0.0\ninertia = 0.0\n"))
    wrong = parse(text)
    a = run_task(plan_study(exact, controllers=["ctc"]).tasks[0])
    b = run_task(plan_study(wrong, controllers=["ctc"]).tasks[0])
    assert a["params"]["payload.mass"] == b["params"]["payload.mass"]  # same plant
    assert a["tail_rms_error"] != b["tail_rms_error"]  # another model in the controller


def test_a_folder_of_something_else_is_refused(tmp_path: Path, capsys) -> None:
    from genfuzz.cli import main

    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    code = main(["study", str(tiny(tmp_path)), "--out", str(tmp_path / "other"), "--quiet"])
    assert code == 1
    assert capsys.readouterr().err.strip() == (
        f"genfuzz: error: {tmp_path / 'other'}: exists and is not a genfuzz output folder "
        "(no rows.jsonl); choose another --out"
    )


def test_unknown_scheduler(tmp_path: Path, capsys) -> None:
    from genfuzz.cli import main

    code = main(["study", str(tiny(tmp_path)), "--out", str(tmp_path / "o"), "--scheduler", "x"])
    assert code == 2
    assert capsys.readouterr().err.strip() == (
        "genfuzz: error: --scheduler: unknown value 'x'; give local, processes, serial or "
        "tcp://HOST:PORT"
    )


# ---------------------------------------------------------- a real cluster
@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    with Cluster(tmp_path_factory.mktemp("dask")) as c:
        yield c


def test_tcp_local_and_serial_give_the_same_rows(tmp_path: Path, cluster: Cluster) -> None:
    study = tiny(tmp_path, samples=4)
    outs = {}
    for scheduler in ("serial", "local", cluster.address):
        out = tmp_path / scheduler.replace("://", "_").replace(":", "_")
        args = [str(study), "--out", str(out), "--scheduler", scheduler, "--no-figures"]
        if scheduler == "local":
            args += ["--workers", "2"]
        proc = study_cli(*args)
        assert proc.returncode == 0, proc.stderr
        outs[scheduler] = comparable(rows_of(out))
    assert len(outs["serial"]) == 8
    assert outs["serial"] == outs["local"] == outs[cluster.address]


def _wait_for_rows(out: Path, n: int, proc: subprocess.Popen, timeout: float = 120) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if (out / ROWS).exists():
            count = len((out / ROWS).read_text().splitlines())
            if count >= n:
                return count
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise TimeoutError(f"fewer than {n} rows after {timeout} s")


def test_an_interrupted_study_resumes_without_recomputing(tmp_path: Path, cluster: Cluster) -> None:
    study = tiny(tmp_path, samples=10, duration=3.0)
    out = tmp_path / "out"
    args = [str(study), "--out", str(out), "--scheduler", cluster.address, "--no-figures"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "genfuzz", "study", *args, "--quiet"],
        env=env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_for_rows(out, 3, proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "keeps its finished rows" in err
    first = rows_of(out)
    assert 3 <= len(first) < 20
    done = {(r["controller"], r["sample"]) for r in first}
    resumed = study_cli(*args)
    assert resumed.returncode == 0, resumed.stderr
    assert f"computed {20 - len(first)} runs" in resumed.stdout
    rows = rows_of(out)
    assert rows[: len(first)] == first  # the finished rows are untouched
    keys = [(r["controller"], r["sample"]) for r in rows]
    assert len(keys) == len(set(keys)) == 20  # no sample computed twice
    assert done <= set(keys)


def test_a_killed_worker_does_not_fail_the_study(tmp_path: Path, cluster: Cluster) -> None:
    study = tiny(tmp_path, samples=10, duration=3.0)
    out = tmp_path / "out"
    args = [str(study), "--out", str(out), "--scheduler", cluster.address, "--no-figures"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "genfuzz", "study", *args, "--quiet"],
        env=env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait_for_rows(out, 2, proc)
        cluster.kill("w1")  # mid-study: the worker and its nanny, SIGKILL
        stdout, err = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
        cluster.start_worker("w1")
    assert proc.returncode == 0, err
    log = (cluster.folder / "scheduler.log").read_text()
    assert "Remove worker" in log and "name: w1" in log  # it did lose a worker mid-study
    serial = tmp_path / "serial"
    ref = study_cli(str(study), "--out", str(serial), "--scheduler", "serial", "--no-figures")
    assert ref.returncode == 0, ref.stderr
    assert comparable(rows_of(out)) == comparable(rows_of(serial))


def test_a_lost_scheduler_keeps_the_rows_and_a_rerun_finishes(tmp_path: Path) -> None:
    study = tiny(tmp_path, samples=10, duration=3.0)
    out = tmp_path / "out"
    with Cluster(tmp_path / "dask", workers=("w1",)) as cluster:
        args = [str(study), "--out", str(out), "--scheduler", cluster.address, "--no-figures"]
        proc = subprocess.Popen(
            [sys.executable, "-m", "genfuzz", "study", *args, "--quiet"],
            env=env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        _wait_for_rows(out, 2, proc)
        cluster.kill("scheduler")
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1
    lines = err.strip().splitlines()
    assert lines[0].startswith(f"genfuzz: error: lost the Dask scheduler at {cluster.address}: ")
    assert lines[1].startswith(f"genfuzz: interrupted; {out / ROWS} keeps its finished rows (")
    assert len(lines) == 2  # no traceback, no Dask log
    kept = rows_of(out)
    assert 2 <= len(kept) < 20
    again = study_cli(str(study), "--out", str(out), "--scheduler", "serial", "--no-figures")
    assert again.returncode == 0, again.stderr
    assert f"computed {20 - len(kept)} runs" in again.stdout
    assert rows_of(out)[: len(kept)] == kept


def test_sensing_fields_are_sampled_into_the_scenario_of_a_version_that_has_them() -> None:
    """The sensing path, on a stand-in for Scenario.sensing (frozen dataclass, seeded)."""
    import dataclasses

    from genfuzz.studies.distributions import Distribution
    from genfuzz.studies.sample import coerce, make_sample
    from genfuzz.studies.spec import _field_names
    from genfuzz.uncertainty import Uncertainty

    @dataclasses.dataclass(frozen=True)
    class Sensing:
        q_noise_std: float = 0.0
        delay: int = 0
        velocity: str = "measured"
        seed: int = 0

    @dataclasses.dataclass(frozen=True)
    class Base:
        uncertainty: Uncertainty = dataclasses.field(default_factory=Uncertainty)
        sensing: Sensing = dataclasses.field(default_factory=Sensing)
        q0: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
        duration: float = 1.0

        def with_(self, **changes):
            return dataclasses.replace(self, **changes)

    assert _field_names("sensing", Base) == ("q_noise_std", "delay", "velocity")
    assert coerce(Sensing(), "delay", 2.4) == 2 and coerce(Sensing(), "q_noise_std", 0.1) == 0.1
    study = dataclasses.replace(
        parse('robot = "twolink"\n[study]\n'),
        distributions=(
            ("sensing.delay", Distribution("uniform", (0.0, 3.0))),
            ("sensing.q_noise_std", Distribution("uniform", (1e-4, 1e-3))),
            ("sensing.velocity", Distribution("choice", ("tracker", "difference"))),
        ),
    )
    robot = load_robot("twolink")
    a = make_sample(study, robot, Base(), 5).scenario.sensing
    b = make_sample(study, robot, Base(), 5).scenario.sensing
    c = make_sample(study, robot, Base(), 6).scenario.sensing
    assert a == b and a != c
    assert isinstance(a.delay, int) and 0 <= a.delay <= 3 and 1e-4 <= a.q_noise_std <= 1e-3
    assert a.velocity in ("tracker", "difference") and a.seed != 0 and a.seed != c.seed


@pytest.mark.parametrize("scheduler", ["local", "processes"])
def test_ctrl_c_on_a_terminal_is_one_line(tmp_path: Path, scheduler: str) -> None:
    """A terminal's Ctrl-C reaches the whole process group, workers included."""
    import os

    study = tiny(tmp_path, samples=10, duration=3.0)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "genfuzz", "study", str(study), "--out", str(out),
         "--scheduler", scheduler, "--workers", "2", "--quiet", "--no-figures"],
        env=env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )  # fmt: skip
    try:
        _wait_for_rows(out, 2, proc)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130
    assert err.strip().splitlines() == [
        f"genfuzz: interrupted; {out / ROWS} keeps its finished rows ({len(rows_of(out))} in "
        "the file, 20 in this study): rerun the same command to compute only the missing ones"
    ]
