"""Fuzz: mutated Monte Carlo study files, gains files and learned-state files.

The surfaces of issue 23, in the pattern of tests/test_fuzz.py. For every input, whatever
it holds:

- it is accepted or refused with one :class:`~genfuzz.GenfuzzError` line (in process)
  or exit code 0, 1 or 2 with one ``genfuzz: error:`` line and no traceback (end to end);
- it takes at most 20 s and 2 GB; nothing blocks (a FIFO is among the inputs' targets in
  tests/test_files.py, not here: every input is a regular file);
- the user's files beside it survive, and a refused warm start writes no run folder.

2 000 inputs of each kind run in-process through the functions the CLI calls
(``load_montecarlo`` for ``genfuzz study``; ``load_gains`` and building each controller
with its gains for ``run --gains``; ``AdaptiveFuzzyISMC.load`` for state files), then a
seeded sample of 5 of each runs end to end in fresh ``python -m genfuzz`` processes under
``RLIMIT_AS`` and a 20 s timeout. ``FUZZ_SEED`` / ``FUZZ_COUNT`` reproduce or widen it, as
in tests/test_fuzz.py. Measured on the shared 2-core machine (load 10, 2026-12-21): study
8 s + 15 s end to end, gains 11 s + 9 s, state 7 s + 16 s; 69 s in all, inside the two
minutes (``pytest -s tests/test_fuzz_files.py`` prints each kind's line).
"""

from __future__ import annotations

import io
import json
import os
import random
import time
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from genfuzz import GenfuzzError, load_robot, paper_controller, paper_scenario
from genfuzz.controllers import state
from genfuzz.controllers.registry import CONTROLLERS
from genfuzz.report.folder import state_file
from genfuzz.studies.gains import load_gains
from genfuzz.studies.spec import load_montecarlo
from tests.conftest import ROOT, TWOLINK
from tests.test_fuzz import _end_to_end, _toml_value
from tests.test_fuzz import area as area  # the fixture: a tmpfs folder when there is one

SEED = int(os.environ.get("FUZZ_SEED", "23"))
COUNT = int(os.environ.get("FUZZ_COUNT", "2000"))
END_TO_END = 5  # per kind: a fresh process costs ~3 s of imports on the shared machine
MAX_SECONDS = 20.0
MAX_BYTES = 2 * 2**30
RUN = ["--duration", "0.002", "--no-figures", "--quiet"]

#: Values a key may take: valid first, then what a hostile or careless user writes.
VALUES: list[object] = [
    1.0,
    0,
    -1,
    0.5,
    1e154,
    1e308,
    -1.7e308,
    float("nan"),
    float("inf"),
    True,
    "x",
    "",
    [],
    [1.0, 2.0],
    [[1.0]],
    {"uniform": [0.0, 1.0]},
    {"uniform": [-1.7e308, 1.7e308]},
    {"normal": [0.0, -1.0]},
    {"choice": []},
    {"choice": [0, 1, 2]},
    {"x": 1},
    2**63,
]


def _text_mutation(rng: random.Random, data: bytes) -> bytes:
    """One of the text damages every reader must survive."""
    op = rng.randrange(12)
    if op == 0 and data:
        data = data[: rng.randrange(len(data))]  # cut short
    elif op == 1 and data:
        i = rng.randrange(len(data))
        data = data[:i] + bytes([rng.choice([0, 0xE9, 0xFF, 0x22, 0x5B, 0x3D, 0x0A])]) + data[i:]
    elif op == 2:
        data += b"x = " + b"[" * 3000 + b"]" * 3000 + b"\n"
    elif op == 3:
        data += b"".join(b"[" + b".".join([b"a"] * i) + b"]\n" for i in range(1, 80))
    elif op == 4:
        data += data  # every key twice
    elif op == 5:
        data = b"\xef\xbb\xbf" + data  # a byte-order mark
    elif op == 6:
        data = data.replace(b"\n", b"\r\n")
    return data


# -- Monte Carlo study files -----------------------------------------------------------

_STUDY = (ROOT / "examples" / "monte_carlo.toml").read_text(encoding="utf-8").splitlines()


def mutate_study(rng: random.Random) -> bytes:
    """The example study with lines dropped, values replaced and the text damaged."""
    lines = list(_STUDY)
    for _ in range(rng.randint(0, 4)):
        i = rng.randrange(len(lines))
        op = rng.randrange(3)
        if op == 0:
            del lines[i]
        elif op == 1 and "=" in lines[i] and not lines[i].startswith("#"):
            key = lines[i].split("=")[0].strip()
            lines[i] = f"{key} = {_toml_value(rng.choice(VALUES))}"
        else:
            key = rng.choice(["samples", "seed", "duration", "dt", "x", "delay", "mass"])
            lines.insert(i, f"{key} = {_toml_value(rng.choice(VALUES))}")
    return _text_mutation(rng, ("\n".join(lines) + "\n").encode())


# -- gains files -----------------------------------------------------------------------

_GAINS = ["c", "k", "phi", "eta", "gamma_f", "gamma_m", "gamma_rho", "rho0", "bound_f"]
_GAINS += ["kp", "kv", "robot", "scenario", "prior", "x", "m_law", "projection"]
_CONTROLLERS = ["afismc", "ctc", "smc", "slotine-li", "nope", "robot"]


def mutate_gains(rng: random.Random) -> bytes:
    """``[controllers.NAME]`` tables of random gains, then the text damaged."""
    out = []
    for _ in range(rng.randint(1, 3)):
        name = rng.choice(_CONTROLLERS[:1] if rng.random() < 0.6 else _CONTROLLERS)
        if rng.random() < 0.03:  # its design takes 0.3 s: a few of them
            name = "afismc-prior"
        out.append(f"[controllers.{name}]")
        for key in rng.sample(_GAINS, rng.randint(0, 4)):
            value = rng.choice([*VALUES[:4]] if rng.random() < 0.4 else VALUES)
            out.append(f"{key} = {_toml_value(value)}")
    if rng.random() < 0.1:
        out.insert(0, f"{rng.choice(['robot', 'x', 'study'])} = 1")
    return _text_mutation(rng, ("\n".join(out) + "\n").encode())


# -- learned-state files ---------------------------------------------------------------


def _npy(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, array, allow_pickle=False)
    return buffer.getvalue()


def _zip(members: dict[str, bytes], method: int = zipfile.ZIP_STORED) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", method) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return buffer.getvalue()


def _members(blob: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(blob)) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


_ODD_ARRAYS = [
    np.zeros(0),
    np.zeros((2, 2)),
    np.array([np.nan]),
    np.array([1, 2, 3], dtype=np.int32),
    np.array([10**12], dtype=np.int64),
    np.array([-1], dtype=np.int64),
    np.zeros(3, dtype=np.complex128),
    np.zeros(3, dtype="<U3"),
    np.asfortranarray(np.zeros((2, 3))),
]


def mutate_state(rng: random.Random, good: bytes) -> bytes:
    """A state file of the paper's arm, damaged at the byte, the zip, the npy or the JSON."""
    op = rng.randrange(8)
    if op == 0:  # flipped bits anywhere, most near the headers
        blob = bytearray(good)
        for _ in range(rng.randint(1, 3)):
            spot = rng.choice([rng.randrange(64), len(blob) - 1 - rng.randrange(300)])
            blob[spot % len(blob)] ^= 1 << rng.randrange(8)
        return bytes(blob)
    if op == 1:
        return good[: rng.randrange(len(good))]
    members = _members(good)
    meta = json.loads(np.load(io.BytesIO(members["meta.npy"])).tobytes())
    if op == 2:  # an array replaced by an odd one
        key = rng.choice([k for k in members if k != "meta.npy"])
        members[key] = _npy(rng.choice(_ODD_ARRAYS))
    elif op == 3:  # a header that lies about the shape
        key = rng.choice(list(members))
        members[key] = members[key].replace(b"'shape': (", b"'shape': (1000000000000, ", 1)
    elif op == 4:  # the identity or a key edited, the checksum then right or not
        key = rng.choice(["robot", "n", "joint_names", "structure", "prior", "f_size", "version"])
        meta[key] = rng.choice([None, "twodof", 3, [], {"name": "x"}, True, "x" * 100])
        if rng.random() < 0.5:
            data = {k.removesuffix(".npy"): np.load(io.BytesIO(v)) for k, v in members.items()}
            meta["sha256"] = state._digest(meta, data)
        members["meta.npy"] = _npy(np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8))
    elif op == 5:  # metadata that is not the JSON of a state
        text = rng.choice(["[" * 3000 + "]" * 3000, "{", '{"format": NaN}', "7", "\xe9"])
        members["meta.npy"] = _npy(np.frombuffer(text.encode("latin-1"), dtype=np.uint8))
    elif op == 6:  # members dropped or added
        if rng.random() < 0.5:
            members.pop(rng.choice(list(members)))
        else:
            members[rng.choice(["x.npy", "../x.npy", "meta.npy.npy"])] = b"\0"
    else:  # compressed, and declaring more than it holds
        blob = bytearray(_zip(members, zipfile.ZIP_DEFLATED))
        record = blob.rindex(b"PK\x01\x02")
        blob[record + 24 : record + 28] = rng.choice([2_400_000_000, 10**9]).to_bytes(4, "little")
        return bytes(blob)
    return _zip(members)


# -- the runs --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def learned(area) -> tuple[Path, bytes]:
    """A run folder of twolink with afismc's learned state, and that state's bytes."""
    from genfuzz.cli import main

    out = area / "learned"
    assert main(["run", str(TWOLINK), "--controller", "afismc", "--out", str(out), *RUN]) == 0
    return out, state_file(out, "afismc").read_bytes()


def _one_line(where: str, exc: BaseException) -> None:
    assert isinstance(exc, GenfuzzError), f"{where}: {type(exc).__name__}: {exc}"
    assert str(exc) and "\n" not in str(exc), f"{where}: {exc!r}"


def _in_process(
    kind: str, make: Callable[[random.Random], bytes], path: Path, use: Callable[[Path], object]
) -> tuple[list[bytes], dict[str, int]]:
    rng = random.Random(f"{SEED}-{kind}")
    keep = path.parent / "notes.txt"
    keep.write_text("the user's")
    outcomes: dict[str, int] = {}
    inputs = []
    for index in range(COUNT):
        data = make(rng)
        inputs.append(data)
        path.write_bytes(data)
        where = f"{kind} #{index} (FUZZ_SEED={SEED})"
        start = time.perf_counter()
        try:
            use(path)
            outcome = "accepted"
        except BaseException as exc:  # noqa: BLE001 - the contract: only GenfuzzError
            _one_line(where, exc)
            outcome = type(exc).__name__
        assert time.perf_counter() - start <= MAX_SECONDS, where
        assert keep.exists() and path.exists(), f"{where}: a user's file is gone"
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
    return random.Random(SEED).sample(inputs, END_TO_END), outcomes


def _report(kind: str, outcomes: dict[str, int], start: float, middle: float) -> None:
    print(
        f"\nfuzz {kind}: {COUNT} inputs in-process in {middle - start:.1f} s, {outcomes}; "
        f"{END_TO_END} end to end in {time.perf_counter() - middle:.1f} s"
    )
    assert sum(outcomes.values()) == COUNT >= 2000 or "FUZZ_COUNT" in os.environ
    assert len(outcomes) >= 2  # both accepted and refused inputs


def test_fuzz_study_files(area, monkeypatch) -> None:
    folder = area / "study"
    folder.mkdir()
    start = time.perf_counter()
    sample, outcomes = _in_process("study", mutate_study, folder / "study.toml", load_montecarlo)
    middle = time.perf_counter()

    def argv(path: Path, out: Path, e2e: bool = True) -> list[str]:
        # Not `out`: a study folder's manifest claims the files it will write (its folder
        # rule, docs/studies.md), so "complete or absent" is not its contract.
        out = out.with_name("study-out")
        return ["study", str(path), "--out", str(out), "--scheduler", "serial", "--samples", "1",
                "--controller", "ctc", "--no-figures", "--quiet"]  # fmt: skip

    # The step guard bounds each sample's time (an 8 s UR5 sample is 8 000 steps).
    monkeypatch.setenv("GENFUZZ_MAX_STEPS", "1000")
    _end_to_end(area, "study", sample, "study.toml", argv)
    _report("study", outcomes, start, middle)


def test_fuzz_gains_files(area) -> None:
    folder = area / "gains"
    folder.mkdir()

    robot = load_robot(str(TWOLINK))
    scenario = paper_scenario()

    def use(path: Path) -> None:  # what `run --gains` does before it simulates
        for name, gains in load_gains(path).items():
            CONTROLLERS[name](robot, scenario, **gains)

    start = time.perf_counter()
    sample, outcomes = _in_process("gains", mutate_gains, folder / "gains.toml", use)
    middle = time.perf_counter()

    def argv(path: Path, out: Path, e2e: bool = True) -> list[str]:
        return ["run", str(TWOLINK), "--controller", "afismc", "--gains", str(path),
                "--out", str(out), *RUN]  # fmt: skip

    _end_to_end(area, "gains", sample, "gains.toml", argv)
    _report("gains", outcomes, start, middle)


def test_fuzz_state_files(area, learned) -> None:
    folder = area / "state"
    folder.mkdir()
    _, good = learned
    ctrl = paper_controller()
    ctrl.joint_names, ctrl.robot_name = ["joint1", "joint2"], "twolink"

    def use(path: Path) -> None:
        ctrl.load(path)

    start = time.perf_counter()
    make = lambda rng: mutate_state(rng, good)  # noqa: E731
    sample, outcomes = _in_process("state", make, folder / "ctrl.state.npz", use)
    middle = time.perf_counter()

    def argv(path: Path, out: Path, e2e: bool = True) -> list[str]:  # path: FOLDER/afismc.state.npz
        return ["run", str(TWOLINK), "--controller", "afismc", "--warm-start", str(path.parent),
                "--out", str(out), *RUN]  # fmt: skip

    _end_to_end(area, "state", sample, state_file("", "afismc").name, argv)
    _report("state", outcomes, start, middle)
