"""The network rules (genfuzz/_network.py): servers on loopback, every wait bounded.

Every peer here is on 127.0.0.1 and every wait has a deadline of a few
seconds: a silent peer, a peer that is not Dask, a real scheduler without
workers or stopped mid-study, and the listening sockets of a study's local
cluster and of the meshcat viewer, read from the process tree.
"""

from __future__ import annotations

import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from genfuzz._network import (
    LOOPBACK,
    dask_timeouts,
    is_loopback,
    loopback_address,
    parse_scheduler,
    probe_scheduler,
)
from genfuzz.cli import main
from genfuzz.exceptions import ClusterError, ConfigError
from tests.dask_cluster import Cluster, env

psutil = pytest.importorskip("psutil")

TINY = """\
robot = "twolink"
duration = {duration}
[controllers.ctc]
[study]
samples = {samples}
"""


class Peer:
    """A TCP server on 127.0.0.1 that accepts and then sends ``greeting`` (or nothing)."""

    def __init__(self, greeting: bytes | None = None, close: bool = False) -> None:
        self.sock = socket.socket()
        self.sock.bind((LOOPBACK, 0))
        self.sock.listen(8)
        self.port = self.sock.getsockname()[1]
        self.greeting, self.close_at_once = greeting, close
        self.conns: list[socket.socket] = []
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            if self.greeting is not None:
                conn.sendall(self.greeting)
            if self.close_at_once:
                conn.close()
            else:
                self.conns.append(conn)

    def stop(self) -> None:
        for conn in self.conns:
            conn.close()
        self.sock.close()


@pytest.fixture
def peer() -> Iterator[type[Peer]]:
    made: list[Peer] = []

    def make(greeting: bytes | None = None, close: bool = False) -> Peer:
        made.append(Peer(greeting, close))
        return made[-1]

    yield make  # type: ignore[misc]
    for p in made:
        p.stop()


# ------------------------------------------------------------------ addresses
@pytest.mark.parametrize(
    "address, reason",
    [
        ("tcp://", "no host"),
        ("tcp://127.0.0.1", "no port"),
        ("tcp://127.0.0.1:", "no port"),
        ("tcp://:8786", "no host"),
        ("tcp://127.0.0.1:99999", "port 99999 is out of range (1-65535)"),
        ("tcp://127.0.0.1:0", "port 0 is out of range (1-65535)"),
        ("tcp://127.0.0.1:-1", "port '-1' is not a number"),
        ("tcp://127.0.0.1:http", "port 'http' is not a number"),
        ("tcp://127.0.0.1:٣", "port '٣' is not a number"),
        ("tcp://::1:8786", "an IPv6 host without brackets ([::1])"),
        ("tcp://[::1:8786", "an unclosed '['"),
        ("tcp://host:1/path", "a path, query or user part"),
        ("tcp://a b:1", "a space or control character"),
        ("inproc://x", "scheme 'inproc://' is not supported (inproc:// is this process only)"),
        ("ucx://127.0.0.1:1", "scheme 'ucx://' is not supported"),
        ("127.0.0.1:8786", "no scheme (tcp://)"),
    ],
)
def test_a_malformed_scheduler_address_is_one_line(address: str, reason: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_scheduler(address)
    assert str(info.value) == f"--scheduler: {reason} in {address!r}; give tcp://HOST:PORT"


def test_good_addresses_parse() -> None:
    assert str(parse_scheduler("tcp://127.0.0.1:8786")) == "tcp://127.0.0.1:8786"
    assert str(parse_scheduler("tcp://[::1]:8786")) == "tcp://[::1]:8786"
    assert parse_scheduler("tcp://scheduler.example:1").host == "scheduler.example"


def test_tls_without_certificates_is_one_line() -> None:
    with pytest.raises(ConfigError) as info:
        parse_scheduler("tls://127.0.0.1:1")
    assert str(info.value) == (
        "--scheduler: 'tls://127.0.0.1:1' needs TLS certificates; set "
        "distributed.comm.tls.ca-file and distributed.comm.tls.client.cert in Dask's "
        "configuration (DASK_DISTRIBUTED__COMM__TLS__CA_FILE, …)"
    )


def test_port_99999_is_refused_at_once(tmp_path: Path, capsys) -> None:
    study = tmp_path / "s.toml"
    study.write_text(TINY.format(duration=0.1, samples=1))
    start = time.monotonic()
    code = main(["study", str(study), "--out", str(tmp_path / "o"), "--scheduler",
                 "tcp://127.0.0.1:99999", "--quiet"])  # fmt: skip
    assert time.monotonic() - start < 5
    assert code == 2
    assert capsys.readouterr().err.strip() == (
        "genfuzz: error: --scheduler: port 99999 is out of range (1-65535) in "
        "'tcp://127.0.0.1:99999'; give tcp://HOST:PORT"
    )


def test_loopback_rule() -> None:
    assert loopback_address(0) == "127.0.0.1:0"
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("") and not is_loopback("10.0.0.1")
    assert dask_timeouts(3) == {
        "distributed.comm.timeouts.connect": "3s",
        "distributed.comm.timeouts.tcp": "11s",
    }


# --------------------------------------------------------------------- peers
def test_a_peer_that_accepts_and_never_answers_times_out(peer) -> None:
    p = peer()
    start = time.monotonic()
    with pytest.raises(ClusterError) as info:
        probe_scheduler(parse_scheduler(f"tcp://127.0.0.1:{p.port}"), timeout=1.0)
    assert time.monotonic() - start < 3
    assert str(info.value) == (
        f"cannot reach the Dask scheduler at tcp://127.0.0.1:{p.port}: accepted but sent no "
        "Dask handshake within 1 s"
    )


@pytest.mark.parametrize(
    "greeting, reason",
    [
        (struct.pack("<Q", 2**40), "its first message claims 1099511627776 bytes, a handshake "
         "is under 1048576 bytes"),
        (struct.pack("<Q", 0), "its first message claims 0 bytes, a handshake is under "
         "1048576 bytes"),
        (struct.pack("<QQQ", 16, 1, 2**40), "its first message is not a Dask handshake"),
        (struct.pack("<QQQ", 16, 2**30, 0), "its first message is not a Dask handshake"),
        (b"HTTP/1.1 400 Bad Request\r\n\r\n", "its first message claims 3543824036068086856 "
         "bytes, a handshake is under 1048576 bytes"),
    ],
)  # fmt: skip
def test_a_peer_that_is_not_dask_is_refused_before_any_allocation(peer, greeting, reason) -> None:
    p = peer(greeting)
    with pytest.raises(ClusterError) as info:
        probe_scheduler(parse_scheduler(f"tcp://127.0.0.1:{p.port}"), timeout=2.0)
    assert str(info.value) == (
        f"cannot reach the Dask scheduler at tcp://127.0.0.1:{p.port}: "
        f"not a Dask scheduler ({reason})"
    )


def test_a_peer_that_closes_at_once(peer) -> None:
    p = peer(b"", close=True)
    with pytest.raises(ClusterError) as info:
        probe_scheduler(parse_scheduler(f"tcp://127.0.0.1:{p.port}"), timeout=2.0)
    assert str(info.value).endswith("closed the connection before its Dask handshake")


def test_a_silent_scheduler_through_the_cli_is_one_line(peer, tmp_path: Path, monkeypatch, capsys):
    p = peer()
    study = tmp_path / "s.toml"
    study.write_text(TINY.format(duration=0.1, samples=1))
    monkeypatch.setenv("GENFUZZ_NETWORK_TIMEOUT_S", "1")
    start = time.monotonic()
    code = main(["study", str(study), "--out", str(tmp_path / "o"), "--scheduler",
                 f"tcp://127.0.0.1:{p.port}", "--quiet"])  # fmt: skip
    assert time.monotonic() - start < 10
    assert code == 1
    assert capsys.readouterr().err.strip() == (
        f"genfuzz: error: cannot reach the Dask scheduler at tcp://127.0.0.1:{p.port}: "
        "accepted but sent no Dask handshake within 1 s"
    )


# ------------------------------------------------------- a real scheduler
@pytest.fixture(scope="module")
def lonely(tmp_path_factory) -> Iterator[Cluster]:
    """A scheduler without workers."""
    with Cluster(tmp_path_factory.mktemp("dask-lonely"), workers=()) as c:
        yield c


def test_a_scheduler_without_workers_is_one_line(lonely: Cluster) -> None:
    from genfuzz.studies.executor import DaskExecutor

    with DaskExecutor(lonely.address, timeout=1.5) as ex:
        start = time.monotonic()
        with pytest.raises(ClusterError) as info:
            list(ex.as_completed(abs, [1, 2]))
        assert time.monotonic() - start < 10
    assert str(info.value) == (
        f"the Dask scheduler at {lonely.address} has no workers (none for 1.5 s); start some "
        f"(dask worker {lonely.address})"
    )


def test_a_scheduler_that_stops_answering_mid_study_is_one_line(lonely: Cluster) -> None:
    from genfuzz.studies.executor import DaskExecutor

    proc = lonely.procs["scheduler"]
    ex = DaskExecutor(lonely.address, timeout=1.5)
    try:
        os.kill(proc.pid, signal.SIGSTOP)
        start = time.monotonic()
        with pytest.raises(ClusterError) as info:
            list(ex.as_completed(abs, [1]))
        assert time.monotonic() - start < 15
    finally:
        os.kill(proc.pid, signal.SIGCONT)
        ex.close()
    assert str(info.value).startswith(
        f"lost the Dask scheduler at {lonely.address}: no answer within 1.5 s"
    )


# ------------------------------------------------------- listening sockets
def _listening(root: psutil.Process) -> set[tuple[str, int]]:
    found = set()
    for proc in [root, *root.children(recursive=True)]:
        try:
            for conn in proc.net_connections(kind="inet"):
                if conn.status == psutil.CONN_LISTEN:
                    found.add((conn.laddr.ip, conn.laddr.port))
        except psutil.Error:
            continue
    return found


def test_a_local_study_listens_on_loopback_only(tmp_path: Path) -> None:
    """``ss -ltn`` of the study's processes while it runs: 127.0.0.1 / ::1 only."""
    study = tmp_path / "s.toml"
    study.write_text(TINY.format(duration=2.0, samples=6))
    proc = subprocess.Popen(
        [sys.executable, "-m", "genfuzz", "study", str(study), "--out", str(tmp_path / "o"),
         "--scheduler", "local", "--workers", "2", "--quiet", "--no-figures"],
        env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
    )  # fmt: skip
    seen: set[tuple[str, int]] = set()
    try:
        root = psutil.Process(proc.pid)
        deadline = time.monotonic() + 120
        while proc.poll() is None and time.monotonic() < deadline:
            seen |= _listening(root)
            time.sleep(0.2)
        assert proc.poll() is not None, "the study did not end within 120 s"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    # scheduler, dashboard and each worker's and nanny's port: more than a few
    assert len(seen) >= 4, seen
    assert {ip for ip, _ in seen} <= {"127.0.0.1", "::1"}, seen


def test_the_viewer_listens_on_loopback_only() -> None:
    pytest.importorskip("meshcat")
    from genfuzz.viz.server import MeshcatServer

    with MeshcatServer() as server:
        seen = _listening(psutil.Process(server.pid))
    assert seen and {ip for ip, _ in seen} <= {"127.0.0.1", "::1"}, seen


def test_the_viewer_refuses_another_interface() -> None:
    from genfuzz.exceptions import VizError
    from genfuzz.viz.server import MeshcatServer

    with pytest.raises(VizError, match="^the viewer listens on loopback only, not on '0.0.0.0'$"):
        MeshcatServer("0.0.0.0")
