"""The Franka plant: its limits and guards on a stand-in of pylibfranka, then the real
protocol against franky-sim (a simulated FR3 in its own process, on a loopback address).

The franky-sim tests skip with a reason where pylibfranka or franky-sim is not
installed (their wheels: CPython 3.10–3.12 on x86_64 Linux).
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from genfuzz.cli import main
from genfuzz.exceptions import ConfigError, PlantError, PlantStop
from genfuzz.plants import FrankaPlant, franka_options
from genfuzz.robots import load_robot

TICK = 1e-3


# ------------------------------------------------------------ a stand-in of pylibfranka
class NetworkException(RuntimeError):
    pass


class _Command:
    def __init__(self, values: list[float]) -> None:
        self.values = list(values)
        self.motion_finished = False


class _Control:
    def __init__(self, robot: _Robot, position: bool = False) -> None:
        self.robot = robot
        self.position = position  # a joint-position motion: the joints follow the command

    def readOnce(self) -> tuple[Any, Any]:  # noqa: N802 - pylibfranka's name
        robot = self.robot
        if robot.lost:
            raise NetworkException("libfranka: UDP receive: Timeout")
        period = robot.periods.pop(0) if robot.periods else TICK
        robot.step(period)
        return robot.state(), SimpleNamespace(to_sec=lambda: period)

    def writeOnce(self, command: _Command) -> None:  # noqa: N802 - UDP: never fails
        self.robot.sent.append(command)
        if self.position:
            self.robot.q = np.array(command.values)


class _Robot:
    """A robot whose joints move at the velocity ``dq`` (nothing else acts on them)."""

    def __init__(self, fake: FakeFranka) -> None:
        self.fake = fake
        self.q = np.array(fake.q0, dtype=float)
        self.dq = np.zeros(7)
        self.periods = list(fake.periods)
        self.sent: list[_Command] = []
        self.lost = False
        self.stopped = False
        fake.robots.append(self)

    def state(self) -> Any:
        return SimpleNamespace(q=self.q.copy(), dq=self.dq.copy(), current_errors=self.fake.errors)

    def step(self, period: float) -> None:
        self.dq = np.array(self.fake.dq, dtype=float)
        self.q = self.q + self.dq * period

    def read_once(self) -> Any:
        return self.state()

    def start_torque_control(self) -> _Control:
        return _Control(self)

    def start_joint_position_control(self, mode: Any) -> _Control:
        return _Control(self, position=True)

    def stop(self) -> None:
        self.stopped = True


class _Errors(list):
    def __str__(self) -> str:  # as libfranka prints them
        return "[" + ", ".join(f'"{e}"' for e in self) + "]"


class FakeFranka:
    """What FrankaPlant uses of the pylibfranka module."""

    RealtimeConfig = SimpleNamespace(kIgnore="ignore", kEnforce="enforce")
    ControllerMode = SimpleNamespace(JointImpedance="joint impedance")
    Torques = _Command
    JointPositions = _Command

    def __init__(self, q0: Any, *, periods: Any = (), dq: Any = 0.0, errors: Any = ()) -> None:
        self.q0 = np.asarray(q0, dtype=float)
        self.periods = list(periods)
        self.dq = np.broadcast_to(np.asarray(dq, dtype=float), (7,))
        self.errors = _Errors(errors)
        self.robots: list[_Robot] = []
        self.refuse: str | None = None

    def Robot(self, host: str, config: Any) -> _Robot:  # noqa: N802
        if self.refuse:
            raise NetworkException(self.refuse)
        return _Robot(self)


def _fr3_urdf() -> Path | None:
    try:
        import franky_sim
    except ImportError:
        return None
    return Path(franky_sim.__file__).parent / "assets" / "fr3.urdf"


FR3 = _fr3_urdf()
JOINTS = "fr3_joint[1-7]"


@pytest.fixture(scope="module")
def fr3() -> Any:
    if FR3 is None:
        pytest.skip("franky-sim is not installed (its fr3.urdf is the arm these tests use)")
    return load_robot(str(FR3), joints=[JOINTS]).with_gravity(0.0)


def _start(robot: Any) -> np.ndarray:
    return np.clip(np.zeros(7), robot.lower + 0.3, robot.upper - 0.3)


# ------------------------------------------------------------------- the stand-in
def test_the_command_is_clipped_to_the_effort_and_the_rate_limit(fr3) -> None:
    fake = FakeFranka(_start(fr3))
    plant = FrankaPlant(fr3, "fake", interface=fake)
    plant.reset(_start(fr3), np.zeros(7))
    for _ in range(3):
        plant.advance(np.full(7, 50.0), TICK)
    sent = np.array([c.values for c in fake.robots[0].sent])
    np.testing.assert_allclose(sent[:, 0], [1.0, 2.0, 3.0], rtol=1e-8)  # 1000 N·m/s × 1 ms
    report = plant.report()
    assert max(report["max_torque_rate"]) <= 1000.0
    assert report["rate_limited"] == 3 and report["effort_clipped"] == 3
    plant.close()
    finished = fake.robots[0].sent
    assert finished[-1].motion_finished and finished[-1].values == [0.0] * 7
    ramp = np.array([c.values for c in finished[2:]])
    assert np.all(np.abs(np.diff(ramp, axis=0)) <= 1.0 + 1e-9)  # ramped down at the limit


def test_the_effort_limit_clips_the_wrist_at_its_urdf_limit(fr3) -> None:
    fake = FakeFranka(_start(fr3))
    plant = FrankaPlant(fr3, "fake", interface=fake, rate_limit=None)
    plant.reset(_start(fr3), np.zeros(7))
    plant.advance(np.full(7, 50.0), TICK)
    assert fake.robots[0].sent[0].values == [50.0] * 4 + [12.0] * 3
    plant.close()


def test_consecutive_missed_ticks_stop_the_motion(fr3) -> None:
    fake = FakeFranka(_start(fr3), periods=[0.0] + [3 * TICK] * 10)
    plant = FrankaPlant(fr3, "fake", interface=fake, max_missed=20)
    plant.reset(_start(fr3), np.zeros(7))
    with pytest.raises(PlantStop) as info:
        for _ in range(10):
            plant.advance(np.zeros(7), TICK)
    assert str(info.value) == "franka fake: 20 consecutive ticks missed (max_missed = 20)"
    assert plant.t == pytest.approx(10 * 3 * TICK)
    plant.close()
    assert fake.robots[0].sent[-1].motion_finished
    assert plant.report()["missed_ticks"] == 20


def test_a_joint_near_its_limit_trips_the_position_guard(fr3) -> None:
    q0 = _start(fr3)
    q0[3] = fr3.upper[3] - 0.051
    fake = FakeFranka(q0, dq=[0, 0, 0, 1.0, 0, 0, 0])
    plant = FrankaPlant(fr3, "fake", interface=fake)
    plant.reset(q0, np.zeros(7))
    with pytest.raises(PlantStop) as info:
        for _ in range(5):
            plant.advance(np.zeros(7), TICK)
    assert str(info.value) == (
        "franka fake: joint 'fr3_joint4' at -0.1659 rad is within 0.05 rad of its upper "
        "limit -0.1169 rad"
    )
    plant.close()


def test_a_joint_too_fast_trips_the_velocity_guard(fr3) -> None:
    fake = FakeFranka(_start(fr3), dq=[0, 0, 0, 0, 0, 0, 5.0])
    plant = FrankaPlant(fr3, "fake", interface=fake)
    plant.reset(_start(fr3), np.zeros(7))
    with pytest.raises(PlantStop) as info:
        plant.advance(np.zeros(7), TICK)
    assert str(info.value) == (
        "franka fake: joint 'fr3_joint7' moves at 5.000 rad/s, over 90% of its 5.26 rad/s limit"
    )
    plant.close()


def test_a_lost_link_stops_with_one_line_and_cancels_the_motion(fr3) -> None:
    fake = FakeFranka(_start(fr3))
    plant = FrankaPlant(fr3, "fake", interface=fake)
    plant.reset(_start(fr3), np.zeros(7))
    plant.advance(np.zeros(7), TICK)
    fake.robots[0].lost = True
    with pytest.raises(PlantStop) as info:
        plant.advance(np.zeros(7), TICK)
    assert str(info.value) == "franka fake: the link was lost mid-run (UDP receive: Timeout)"
    plant.close()
    assert fake.robots[0].stopped


def test_no_robot_and_a_robot_in_error_are_one_line(fr3) -> None:
    fake = FakeFranka(_start(fr3))
    fake.refuse = (
        "libfranka: Connection to FCI refused. Please install FCI feature or enable FCI mode "
        "in Desk."
    )
    with pytest.raises(PlantError) as info:
        FrankaPlant(fr3, "10.0.0.2", interface=fake).read()
    assert str(info.value) == (
        "franka 10.0.0.2: no robot answers (Connection to FCI refused. Please install FCI "
        "feature or enable FCI mode in Desk.)"
    )
    fake = FakeFranka(_start(fr3), errors=["joint_reflex"])
    with pytest.raises(PlantError) as info:
        FrankaPlant(fr3, "fake", interface=fake).reset(_start(fr3), np.zeros(7))
    assert str(info.value) == (
        "franka fake: the robot is in an error state (joint_reflex); clear it (Desk, or "
        "automatic error recovery) and run again"
    )


def test_away_from_the_start_it_refuses_unless_it_may_move(fr3) -> None:
    start = _start(fr3)
    fake = FakeFranka(start + np.array([0.1, 0, 0, 0, 0, 0, 0]))
    with pytest.raises(PlantError) as info:
        FrankaPlant(fr3, "fake", interface=fake).reset(start, np.zeros(7))
    assert str(info.value) == (
        "franka fake: the robot is 0.100 rad from the reference's start on joint 'fr3_joint1'; "
        "let genfuzz move it there (--yes)"
    )
    plant = FrankaPlant(fr3, "fake", interface=fake, move=True)
    plant.reset(start, np.zeros(7))
    moves = [c for c in fake.robots[-1].sent]
    assert moves[-1].motion_finished
    np.testing.assert_allclose(moves[-1].values, start)
    steps = np.abs(np.diff([c.values for c in moves], axis=0)).max()
    assert steps <= 0.3 * TICK * 1.01  # the peak speed of the cosine profile
    plant.close()


def test_franka_options_are_parsed_and_checked() -> None:
    assert franka_options("mujoco") is None
    assert franka_options("franka:10.0.0.2,rate_limit=800,max_missed=5,realtime=1") == {
        "host": "10.0.0.2",
        "rate_limit": 800.0,
        "max_missed": 5,
        "realtime": True,
    }
    with pytest.raises(ConfigError) as info:
        franka_options("franka:")
    assert str(info.value) == "--plant franka:HOST needs the robot's address"
    with pytest.raises(ConfigError) as info:
        franka_options("franka:h,speed=2")
    assert str(info.value).startswith("--plant franka: unknown option 'speed=2'; options: ")
    with pytest.raises(ConfigError) as info:
        franka_options("franka:h,max_missed=x")
    assert str(info.value) == "--plant franka: max_missed must be an integer, got 'x'"


def test_a_franka_has_seven_joints() -> None:
    robot = load_robot("twolink")
    with pytest.raises(ConfigError) as info:
        FrankaPlant(robot, "h", interface=FakeFranka(np.zeros(7)))
    assert str(info.value).startswith("a Franka has 7 joints, ")


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--scenario", "payload"], "--plant franka: --scenario does not apply to a robot (it "
         "brings its own uncertainty, sensing and actuation)"),
        (["--viz"], "--viz with --plant franka: the live viewer would compete with the robot's "
         "1 kHz loop; write a replay with --html instead"),
    ],
)  # fmt: skip
def test_what_does_not_apply_to_a_robot_is_refused(fr3, extra, message, capsys) -> None:
    code = main(["run", str(FR3), "--joints", JOINTS, "--plant", "franka:127.0.0.1", *extra])
    assert code == 2
    assert capsys.readouterr().err == f"genfuzz: error: {message}\n"


def test_a_sensing_table_and_gravity_are_refused(fr3, tmp_path, capsys) -> None:
    config = tmp_path / "s.toml"
    config.write_text("[sensing]\ndelay = 1\n")
    args = ["run", str(FR3), "--joints", JOINTS, "--plant", "franka:127.0.0.1"]
    assert main([*args, "--config", str(config)]) == 2
    assert capsys.readouterr().err == (
        "genfuzz: error: --plant franka: [sensing] does not apply to a robot (it brings its "
        "own uncertainty, sensing and actuation)\n"
    )
    config.write_text("gravity = 9.81\n")
    assert main([*args, "--config", str(config)]) == 2
    assert capsys.readouterr().err == (
        "genfuzz: error: a Franka compensates gravity itself: the model must have none, got "
        "9.81 m/s² (it would be compensated twice)\n"
    )


# ------------------------------------------------------------------ franky-sim
def _free_loopback() -> str:
    """A loopback address on which nothing serves libfranka's port 1337."""
    for last in range(2 + os.getpid() % 200, 255):
        host = f"127.0.0.{last}"
        with socket.socket() as sock:
            try:
                sock.bind((host, 1337))
            except OSError:
                continue
        return host
    pytest.skip("no free loopback address for franky-sim")


def _server(host: str) -> subprocess.Popen[bytes]:
    """``franky-sim -s mujoco`` on ``host``, accepting (or a skip / failure with its output)."""
    try:
        import pylibfranka  # noqa: F401
    except ImportError:
        pytest.skip("pylibfranka is not installed (wheels: CPython 3.10-3.12, x86_64 Linux)")
    try:
        import franky_sim  # noqa: F401
    except ImportError:
        pytest.skip("franky-sim is not installed")
    log = tempfile.TemporaryFile()  # its warnings: a pipe nobody reads would fill and block it
    proc = subprocess.Popen(  # franky-sim's command, from this interpreter (a venv's too)
        [sys.executable, "-m", "franky_sim.run_server", "-s", "mujoco", "--hostname", host],
        stdout=subprocess.DEVNULL,
        stderr=log,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            log.seek(0)
            pytest.fail(f"franky-sim exited: {log.read().decode(errors='replace')[-500:]}")
        try:
            socket.create_connection((host, 1337), timeout=0.2).close()
            return proc
        except OSError:
            time.sleep(0.2)
    _kill(proc)
    pytest.fail("franky-sim did not accept within 60 s")


def _kill(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)


@pytest.fixture(scope="module")
def server() -> Iterator[str]:
    host = _free_loopback()
    proc = _server(host)
    yield host
    _kill(proc)


def _idle(robot: Any, host: str) -> None:
    """The simulator accepts a new connection, with no motion running."""
    import pylibfranka

    plant = FrankaPlant(robot, host)
    try:
        plant.read()
        state = plant._robot.read_once()
        assert state.robot_mode == pylibfranka.RobotMode.Idle
    finally:
        plant.close()


#: A quick move to the start; a loaded machine's stalls do not stop the run (the stop
#: after missed ticks is tested on the stand-in).
_OPTIONS = "move_speed=1,max_missed=1000"


def _args(host: str, out: Path, *extra: str) -> list[str]:
    return [
        "run", str(FR3), "--joints", JOINTS, "--plant", f"franka:{host},{_OPTIONS}", "--yes",
        "--controller", "afismc-prior", "--out", str(out), "--quiet", "--no-figures", *extra,
    ]  # fmt: skip


def test_a_short_run_tracks_within_the_rate_limit(fr3, server, tmp_path, capsys) -> None:
    code = main([*_args(server, tmp_path / "o"), "--duration", "1"])
    assert code == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    metrics = summary["controllers"]["afismc-prior"]
    assert not metrics["diverged"]
    assert max(metrics["rms_error_tail"][:4]) < 0.05  # 1 s: still learning the wrist
    assert max(metrics["rms_error_tail"]) < 0.15
    assert max(metrics["peak_torque_rate"]) <= 1000.0
    lines = (tmp_path / "o" / "cycles_afismc-prior.csv").read_text().splitlines()
    assert lines[0] == "cycle,t,period_ms,compute_ms,missed"
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    # The robot's clock: 1 s of periods, one cycle per period (a missed tick is a longer one).
    assert 900 <= len(rows) <= 1000 and np.all(rows[:, 2] >= 1.0 - 1e-6)
    assert rows[-1, 1] >= 1.0 - 1e-9 and rows[-2, 1] < 1.0
    assert rows[-1, 1] == pytest.approx(rows[:, 2].sum() / 1e3)
    assert "note: fr3: the nominal model has no gravity" in capsys.readouterr().err
    _idle(fr3, server)


#: franky-sim's drive (its fr3.xml), as a study file states it.
_DRIVE = """
[robot.drive]
armature = [0.195, 0.195, 0.195, 0.195, 0.074, 0.074, 0.074]
damping = 0.21
coulomb = [1.137, 1.137, 1.137, 1.137, 0.763, 0.44, 0.248]
"""


def _drive_config(path: Path) -> Path:
    path.write_text(f'[robot]\nsource = "{FR3}"\njoints = ["{JOINTS}"]\n{_DRIVE}')
    return path


def test_afismc_tracks_with_the_drive_stated_and_mujoco_franka_predicts_it(
    fr3, server, tmp_path
) -> None:
    """Issue 21: afismc ≤ 0.03 rad with franky-sim's drive stated (D25), and the same
    command with ``--plant mujoco:franka`` gives the same tail errors on joints 1–6.

    Joint 7 is not compared: franky-sim compensates gravity with another hand than the one
    its MuJoCo model carries (docs/robots.md); both are far inside the target there.
    """
    config = _drive_config(tmp_path / "fr3.toml")
    tails = {}
    for plant in (f"franka:{server},{_OPTIONS}", "mujoco:franka"):
        out = tmp_path / plant.partition(":")[0]
        args = [
            "run", "--config", str(config), "--plant", plant, "--yes", "--controller", "afismc",
            "--duration", "5", "--out", str(out), "--quiet", "--no-figures",
        ]  # fmt: skip
        assert main(args) == 0
        metrics = json.loads((out / "summary.json").read_text())["controllers"]["afismc"]
        assert not metrics["diverged"]
        tails[plant.partition(":")[0]] = np.array(metrics["rms_error_tail"])
        if plant.startswith("franka"):
            assert max(metrics["plant"]["max_torque_rate"]) <= 1000.0
    assert tails["franka"].max() < 0.03, tails  # 5 s: 0.0024; 20 s: 0.0015
    ratio = tails["mujoco"][:6] / tails["franka"][:6]
    assert np.all((ratio > 1 / 1.5) & (ratio < 1.5)), ratio  # 5 s: 0.8–1.0
    assert tails["mujoco"][6] < 0.005 and tails["franka"][6] < 0.005, tails
    _idle(fr3, server)


def test_a_guard_stops_the_run_and_keeps_the_samples(fr3, server, tmp_path, capsys) -> None:
    out = tmp_path / "o"
    code = main(_args(f"{server},velocity_fraction=0.05", out, "--duration", "2"))
    assert code == 1
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("genfuzz: error: afismc-prior: plant stopped at t = "), last
    assert f": franka {server}: joint 'fr3_joint" in last and "over 5% of its" in last, last
    rows = (out / "afismc-prior.csv").read_text().splitlines()
    assert 10 < len(rows) < 2001
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controllers"]["afismc-prior"]["plant"]["stopped"] in last
    _idle(fr3, server)


def test_without_a_server_the_error_is_one_line(fr3, capsys) -> None:
    pytest.importorskip("pylibfranka")
    host = _free_loopback()
    code = main(["run", str(FR3), "--joints", JOINTS, "--plant", f"franka:{host}", "--yes"])
    assert code == 1
    assert capsys.readouterr().err == (
        f"genfuzz: error: franka {host}: no robot answers (Connection to FCI refused. Please "
        "install FCI feature or enable FCI mode in Desk.)\n"
    )


def _realtime_kernel() -> bool:
    path = Path("/sys/kernel/realtime")
    return path.is_file() and path.read_text().strip() == "1"


def test_realtime_without_a_real_time_kernel_is_one_line(fr3, server, capsys) -> None:
    if _realtime_kernel():
        pytest.skip("this kernel is real-time: realtime=1 connects")
    argv = ["run", str(FR3), "--joints", JOINTS, "--plant", f"franka:{server},realtime=1"]
    assert main([*argv, "--yes", "--quiet"]) == 1
    assert capsys.readouterr().err == (
        f"genfuzz: error: franka {server}: realtime=1 needs a real-time (PREEMPT_RT) kernel "
        "and the right to use it (Running kernel does not have realtime capabilities.); "
        "without one, leave realtime out (docs/robots.md)\n"
    )
    _idle(fr3, server)


class _Cli:
    """``genfuzz run`` on the robot for 60 s in its own process, its stderr on a terminal.

    The progress bar (drawn on a terminal only) says when the loop runs.
    """

    def __init__(self, host: str, out: Path) -> None:
        import pty

        self.master, slave = pty.openpty()
        args = [a for a in _args(host, out, "--duration", "60") if a != "--quiet"]
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "genfuzz", *args],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=slave,
            env={**os.environ, "GENFUZZ_LATENCY_WARNING": "0"},
            cwd=Path(__file__).resolve().parents[1],
        )
        os.close(slave)
        self.err = b""

    def _read(self, timeout: float) -> bool:
        import select

        ready, _, _ = select.select([self.master], [], [], timeout)
        if not ready:
            return True
        try:
            chunk = os.read(self.master, 4096)
        except OSError:  # the process closed its terminal
            return False
        self.err += chunk
        return bool(chunk)

    def running(self, timeout: float = 120.0) -> None:
        """Wait until the loop has run 1 % of the duration (the bar's first step)."""
        deadline = time.monotonic() + timeout
        bar = re.compile(rb"\[[#.]+\] +[0-9.]+%")
        while not bar.search(self.err) and time.monotonic() < deadline:
            if not self._read(0.5) or self.proc.poll() is not None:
                break
        if not bar.search(self.err) or self.proc.poll() is not None:
            self.proc.kill()
            pytest.fail(f"the run's loop did not start: {self.err.decode(errors='replace')}")

    def finish(self, timeout: float = 60.0) -> tuple[int, str]:
        """The exit code and the last ``genfuzz:`` line on stderr."""
        try:
            self.proc.wait(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
        while self._read(0.2):
            pass
        os.close(self.master)
        text = self.err.decode(errors="replace")
        return int(self.proc.returncode), text[text.rindex("genfuzz: ") :].splitlines()[0]


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupt_ends_the_motion_and_writes_the_folder(
    fr3, server, tmp_path, signum, code
) -> None:
    out = tmp_path / "o"
    run = _Cli(server, out)
    run.running()
    run.proc.send_signal(signum)
    returncode, last = run.finish()
    assert returncode == code, last
    assert last.startswith("genfuzz: interrupted at t = "), last
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"]
    assert 1 < len((out / "afismc-prior.csv").read_text().splitlines()) < 60001
    _idle(fr3, server)


def test_the_server_killed_mid_run_is_a_lost_link(fr3, tmp_path) -> None:
    host = _free_loopback()
    srv = _server(host)
    out = tmp_path / "o"
    run = _Cli(host, out)
    try:
        run.running()
        _kill(srv)
        returncode, last = run.finish()
    finally:
        _kill(srv)
    assert returncode == 1, last
    assert last.startswith("genfuzz: error: afismc-prior: plant stopped at t = "), last
    assert last.endswith(f" s: franka {host}: the link was lost mid-run (UDP receive: Timeout)")
    assert (out / "summary.json").is_file()
    srv = _server(host)  # a new simulator there accepts a run
    try:
        _idle(fr3, host)
    finally:
        _kill(srv)
