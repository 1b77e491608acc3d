"""Fuzz: tampered rows.jsonl, tampered optuna.journal and scheduler addresses keep the contract.

The pattern of tests/test_fuzz.py, for the surfaces of studies and tuning.
For every input, whatever it holds:

- the reader (``RowStore``, ``check_journal`` + optuna's replay, and
  ``parse_scheduler`` + ``probe_scheduler``) either accepts it, giving what
  the study needs (rows that pass the schema and summarise; a journal optuna
  replays; an address with a host and a port in range), or raises the one
  family of its kind (``RunFolderError`` / ``ConfigError`` / ``ClusterError``)
  with a one-line message naming the file or the option, never anything else;
- a torn last line is dropped, and cut off the file before the next write;
- each input takes at most 20 s; a network wait lasts its timeout and no more
  (every peer is on 127.0.0.1, played by this process);
- a sampled subset goes through ``genfuzz.cli.main`` as a user would (exit
  0, 1 or 2, no traceback, one line, the user's file in the folder kept).

How 2 000 inputs of each kind fit in two minutes on two cores: the readers
are fuzzed in-process on a tmpfs when there is one (a row file is read in
about a millisecond, a journal replayed in a few), the study and the tuning
they come from are computed once, serially, with runs of 0.05 s; the CLI
subset is 1 in 100 of the row inputs and 1 in 200 of the journals (a tuning
draws its two figures on every call). ``FUZZ_SEED`` / ``FUZZ_COUNT``
reproduce or widen it. Measured: 18 s of CPU for the three kinds (6 000
inputs, fixtures included; rows 94 s, journals 27 s, addresses 10 s of wall
time at a load average of 13.6 on the shared 2-core machine).
"""

from __future__ import annotations

import json
import os
import random
import socket
import struct
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from genfuzz._network import LOOPBACK, is_loopback, parse_scheduler, probe_scheduler
from genfuzz.exceptions import ClusterError, ConfigError, RunFolderError
from genfuzz.studies.journal import JOURNAL, check_journal, replaying
from genfuzz.studies.statistics import summarize_rows
from genfuzz.studies.store import ROWS, RowStore, check_row
from tests.test_fuzz import _cli as fuzz_cli

SEED = int(os.environ.get("FUZZ_SEED", "23"))
COUNT = int(os.environ.get("FUZZ_COUNT", "2000"))
MAX_SECONDS = 20.0

STUDY = """\
robot = "twolink"
duration = 0.05
[controllers.ctc]
[controllers.pdg]
[study]
samples = 3
seed = 4
[study.payload]
mass = { uniform = [0.0, 2.0] }
"""

TUNE = ["--controller", "ctc", "--trials", "2", "--samples", "1", "--holdout", "1"]
TUNE_STUDY = "duration = 0.05\n[study]\nseed = 1\n"

VALUES: list[object] = [
    None, True, False, 0, -1, 1e308, -1e308, 2**70, "", "x", "0", [], {}, [1, 2], {"a": 1},
    1.5, "NaN", [None], {"": None},
]  # fmt: skip


@pytest.fixture(scope="module")
def area() -> Iterator[Path]:
    """Where the inputs live: on a tmpfs where there is one (each row append is fsync-ed)."""
    shm = Path("/dev/shm")
    with tempfile.TemporaryDirectory(
        prefix="genfuzz-fuzz-studies-",
        dir=shm if shm.is_dir() and os.access(shm, os.W_OK) else None,
    ) as folder:
        yield Path(folder)


def _cli(argv: list[str]) -> tuple[int, str]:
    """tests/test_fuzz.py's CLI call; what leaked to fd 2 must be nothing."""
    code, err, leaked = fuzz_cli(argv)
    assert not leaked.strip(), f"leaked to fd 2: {leaked!r}"
    return code, err


def _one_line(where: str, code: int, err: str) -> None:
    assert code in (0, 1, 2), f"{where}: exit {code}: {err}"
    assert "Traceback" not in err, f"{where}: {err}"
    if code:
        lines = [line for line in err.splitlines() if not line.startswith("note: ")]
        assert len(lines) >= 1 and lines[0].startswith("genfuzz: error: "), f"{where}: {err!r}"
        assert len(lines) <= 2, f"{where}: {err!r}"  # the error, and the study's "kept" line


def _mutate_lines(rng: random.Random, data: bytes) -> bytes:
    """Structural and byte-level damage to a JSON-lines file."""
    lines = data.split(b"\n")[:-1]
    for _ in range(rng.choice([0, 1, 1, 2, 3])):
        op = rng.randrange(12)
        i = rng.randrange(len(lines)) if lines else 0
        if op == 0 and lines:  # a value of another type
            try:
                obj = json.loads(lines[i])
            except ValueError:
                continue
            if isinstance(obj, dict) and obj:
                key = rng.choice(list(obj))
                obj[key] = rng.choice(VALUES)
                lines[i] = json.dumps(obj).encode()
        elif op == 1 and lines:  # a key removed
            try:
                obj = json.loads(lines[i])
            except ValueError:
                continue
            if isinstance(obj, dict) and obj:
                obj.pop(rng.choice(list(obj)))
                lines[i] = json.dumps(obj).encode()
        elif op == 2 and lines:  # a line dropped or duplicated
            if rng.random() < 0.5:
                lines.pop(i)
            else:
                lines.insert(i, lines[i])
        elif op == 3:  # binary junk
            lines.insert(i, bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40))))
        elif op == 4:  # not an object
            lines.insert(i, rng.choice([b"[]", b"1", b'"row"', b"null", b"NaN", b"{}"]))
        elif op == 5:  # nested deep
            lines.insert(i, b"[" * 200 + b"]" * 200)
        elif op == 6 and lines:  # a byte flipped
            line = bytearray(lines[i])
            if line:
                line[rng.randrange(len(line))] = rng.choice([0, 0xFF, 0x22, 0x7B, 0x7D, 0x0A])
                lines[i] = bytes(line)
        elif op == 7:  # blank lines, CRLF
            lines.insert(i, rng.choice([b"", b" ", b"\r"]))
        elif op == 8 and lines:  # Latin-1 text
            lines[i] = lines[i].replace(b"twolink", "twölink".encode("latin-1"))
        elif op == 9 and lines:  # a huge number
            lines[i] = lines[i].replace(b"0", b"1" + b"0" * 5000, 1)
        elif op == 10:  # NaN written by hand
            lines.insert(i, b'{"robot": NaN}')
    out = b"".join(line + b"\n" for line in lines)
    if rng.random() < 0.35 and out:  # cut short: a crash mid-write
        out = out[: rng.randrange(len(out))]
    return out


# ------------------------------------------------------------------- rows
@pytest.fixture(scope="module")
def study_folder(area: Path) -> tuple[Path, Path, bytes]:
    folder = area / "study"
    folder.mkdir()
    path = folder / "s.toml"
    path.write_text(STUDY)
    out = folder / "out"
    code, err = _cli(["study", str(path), "--out", str(out), "--scheduler", "serial",
                      "--quiet", "--no-figures"])  # fmt: skip
    assert code == 0, err
    return path, out, (out / ROWS).read_bytes()


def test_fuzz_rows(study_folder: tuple[Path, Path, bytes]) -> None:
    path, out, good = study_folder
    note = out / "notes.txt"
    note.write_text("the user's")
    rng = random.Random(f"{SEED}-rows")
    codes: dict[str, int] = {}
    start = time.perf_counter()
    for index in range(COUNT):
        where = f"rows #{index} (FUZZ_SEED={SEED})"
        data = _mutate_lines(rng, good)
        (out / ROWS).write_bytes(data)
        t0 = time.perf_counter()
        try:
            store = RowStore(out)
        except RunFolderError as exc:
            text = str(exc)
            assert text.startswith(f"{out / ROWS}: ") and "\n" not in text, f"{where}: {text!r}"
            codes["refused"] = codes.get("refused", 0) + 1
        else:
            assert all(not check_row(r) for r in store.rows.values()), where
            json.dumps(summarize_rows(list(store.rows.values())), default=str)
            torn = not data.endswith(b"\n") and bool(data)
            assert store.skipped == (1 if torn else 0), where
            store.append({**next(iter(store.rows.values()), json.loads(good.split(b"\n")[0])),
                          "sample": 99})  # fmt: skip
            store.close()
            text = (out / ROWS).read_bytes()
            assert text.endswith(b"\n") and RowStore(out).skipped == 0, where
            codes["read"] = codes.get("read", 0) + 1
        if index % 100 == 0:  # as a user would: the study resumes or is one line
            (out / ROWS).write_bytes(data)
            code, err = _cli(["study", str(path), "--out", str(out), "--scheduler", "serial",
                              "--quiet", "--no-figures"])  # fmt: skip
            _one_line(where, code, err)
            assert note.read_text() == "the user's", where
            codes[f"exit {code}"] = codes.get(f"exit {code}", 0) + 1
        assert time.perf_counter() - t0 <= MAX_SECONDS, f"{where}: too slow"
    print(f"\nfuzz rows: {COUNT} inputs in {time.perf_counter() - start:.1f} s, {codes}")
    assert codes.get("read") and codes.get("refused")
    assert codes.get("exit 0") or "FUZZ_COUNT" in os.environ


# ---------------------------------------------------------------- journals
@pytest.fixture(scope="module")
def tune_folder(area: Path) -> tuple[list[str], Path, bytes]:
    folder = area / "tune"
    folder.mkdir()
    config = folder / "t.toml"
    config.write_text(TUNE_STUDY)
    out = folder / "out"
    argv = ["tune", "twolink", *TUNE, "--config", str(config), "--out", str(out),
            "--scheduler", "serial", "--quiet"]  # fmt: skip
    code, err = _cli(argv)
    assert code == 0, err
    return argv, out, (out / JOURNAL).read_bytes()


def _replay(path: Path) -> int:
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    check_journal(path)
    with replaying(path):
        storage = JournalStorage(JournalFileBackend(str(path)))
        studies = storage.get_all_studies()
        return sum(len(storage.get_all_trials(s._study_id)) for s in studies)


def test_fuzz_journals(tune_folder: tuple[list[str], Path, bytes]) -> None:
    argv, out, good = tune_folder
    path = out / JOURNAL
    rng = random.Random(f"{SEED}-journal")
    codes: dict[str, int] = {}
    start = time.perf_counter()
    for index in range(COUNT):
        where = f"journal #{index} (FUZZ_SEED={SEED})"
        data = _mutate_lines(rng, good)
        path.write_bytes(data)
        (out / f"{JOURNAL}.lock").unlink(missing_ok=True)
        t0 = time.perf_counter()
        try:
            _replay(path)
        except RunFolderError as exc:
            text = str(exc)
            assert text.startswith(f"{path}: ") and "\n" not in text, f"{where}: {text!r}"
            codes["refused"] = codes.get("refused", 0) + 1
        else:
            assert path.read_bytes().endswith(b"\n") or not path.read_bytes(), where
            codes["replayed"] = codes.get("replayed", 0) + 1
        if index % 200 == 0:
            path.write_bytes(data)
            code, err = _cli(argv)
            _one_line(where, code, err)
            codes[f"exit {code}"] = codes.get(f"exit {code}", 0) + 1
        assert time.perf_counter() - t0 <= MAX_SECONDS, f"{where}: too slow"
    print(f"\nfuzz journals: {COUNT} inputs in {time.perf_counter() - start:.1f} s, {codes}")
    assert codes.get("replayed") and codes.get("refused")


# ------------------------------------------------------------- addresses
class Peers:
    """Servers on 127.0.0.1, each answering a connection its own way."""

    GREETINGS: dict[str, bytes | None] = {
        "silent": None,
        "huge": struct.pack("<Q", 2**40),
        "http": b"HTTP/1.1 400 Bad Request\r\n\r\n",
        "frames": struct.pack("<QQQ", 16, 1, 2**40),
        "close": b"",
    }

    def __init__(self) -> None:
        self.socks: dict[str, socket.socket] = {}
        self.ports: dict[str, int] = {}
        for name in self.GREETINGS:
            sock = socket.socket()
            sock.bind((LOOPBACK, 0))
            sock.listen(64)
            self.socks[name] = sock
            self.ports[name] = sock.getsockname()[1]
            threading.Thread(target=self._serve, args=(name,), daemon=True).start()
        self.held: list[socket.socket] = []

    def _serve(self, name: str) -> None:
        greeting = self.GREETINGS[name]
        while True:
            try:
                conn, _ = self.socks[name].accept()
            except OSError:
                return
            if greeting is not None:
                conn.sendall(greeting)
            if name == "close":
                conn.close()
            else:
                self.held.append(conn)

    def close(self) -> None:
        for sock in [*self.socks.values(), *self.held]:
            sock.close()


def mutate_address(rng: random.Random, ports: list[int]) -> str:
    schemes = ["tls", "inproc", "ucx", "http", "TCP", "", "tcp:"]
    hosts = ["localhost", "[::1]", "::1", "", "[", "127.0.0.1]", "a b", "ho\nst",
             "\u0661\u0662.0.0.1", "host/x", "u@h", "0.0.0.0"]  # fmt: skip
    bad_ports = ["0", "-1", "99999", "65536", "65535", "", "http", "\u0663", "1e3", "08786",
                 " 1", "1 ", str(2**64)]  # fmt: skip
    scheme = "tcp" if rng.random() < 0.7 else rng.choice(schemes)
    host = LOOPBACK if rng.random() < 0.6 else rng.choice(hosts)
    port = str(rng.choice(ports)) if rng.random() < 0.6 else rng.choice(bad_ports)
    text = f"{scheme}://{host}:{port}"
    op = rng.randrange(12)
    if op == 0:
        text = text.replace(":", "", 1)
    elif op == 1:
        text = text.rsplit(":", 1)[0]
    elif op == 2 and text:
        i = rng.randrange(len(text))
        text = text[:i] + rng.choice(["/", "?", "#", "\x00", "%", "[", "]", ":"]) + text[i:]
    return text


def test_fuzz_scheduler_addresses(area: Path) -> None:
    peers = Peers()
    ports = list(peers.ports.values())
    study = area / "addr.toml"
    study.write_text(STUDY)
    rng = random.Random(f"{SEED}-scheduler")
    codes: dict[str, int] = {}
    start = time.perf_counter()
    try:
        for index in range(COUNT):
            where = f"address #{index} (FUZZ_SEED={SEED})"
            address = mutate_address(rng, ports)
            t0 = time.perf_counter()
            try:
                parsed = parse_scheduler(address)
            except ConfigError as exc:
                text = str(exc)
                assert text.startswith("--scheduler: ") and "\n" not in text, f"{where}: {text!r}"
                codes["malformed"] = codes.get("malformed", 0) + 1
                if index % 50 == 0:  # refused at once by the CLI, before anything runs
                    code, err = _cli(["study", str(study), "--out", str(area / "never"),
                                      "--scheduler", address, "--quiet"])  # fmt: skip
                    _one_line(where, code, err)
                    assert code == 2 and not (area / "never").exists(), where
                    assert time.perf_counter() - t0 < 5, f"{where}: not at once"
                continue
            assert parsed.host and 1 <= parsed.port <= 65535, where
            codes["parsed"] = codes.get("parsed", 0) + 1
            if not is_loopback(parsed.host) or parsed.port not in ports:
                continue  # network tests only on 127.0.0.1, against our own peers
            try:
                probe_scheduler(parsed, timeout=0.1)
            except ClusterError as exc:
                text = str(exc)
                assert text.startswith("cannot reach the Dask scheduler at "), f"{where}: {text}"
                assert "\n" not in text, where
                codes["no dask"] = codes.get("no dask", 0) + 1
            else:  # pragma: no cover - none of the peers is Dask
                pytest.fail(f"{where}: {address!r} taken for a Dask scheduler")
            assert time.perf_counter() - t0 < 2.0, f"{where}: waited past its timeout"
    finally:
        peers.close()
    print(f"\nfuzz scheduler addresses: {COUNT} in {time.perf_counter() - start:.1f} s, {codes}")
    assert codes.get("malformed") and codes.get("parsed") and codes.get("no dask")
