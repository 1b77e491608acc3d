"""Fuzz: mutated URDFs, reference CSVs and study files never break the CLI's contract.

For every input, whatever it holds:

- the exit code is 0, 1 or 2, never a signal;
- no traceback, and nothing on file descriptor 2 but genfuzz's own lines (no
  note of urdfdom's leaks);
- each input takes at most 20 s and 2 GB;
- the run folder is complete (its manifest's files all there, its
  ``summary.json`` readable through the schema) or absent, with no staging
  folder beside it;
- none of the user's files is removed: the run folder holds a note of the
  user's and the input file itself, and both survive every run.

How 2 000 inputs of each kind fit in two minutes on two cores: the
validation layer is fuzzed in-process, through ``genfuzz.cli.main`` (the
functions the CLI calls, with its error handling), on a tmpfs when there is
one, with runs of two controller steps (``--duration 0.002 --controller
ctc``) under a step guard of 1e5 (``GENFUZZ_MAX_STEPS``: the documented
guard is what bounds a run's time); then a sampled subset (10 of each kind) runs end to end in fresh
``python -m genfuzz`` processes under ``RLIMIT_AS`` and a 20 s timeout, their
peak memory taken from ``wait4``. The generator is seeded: a failure names
the kind and index, and ``FUZZ_SEED`` / ``FUZZ_COUNT`` reproduce or widen it. Measured: 55–70 s for
the three kinds in the full suite on the shared 2-core machine (load 7),
well inside the 2-minute bound.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from lxml import etree

from genfuzz.cli import main
from genfuzz.report.folder import MANIFEST
from genfuzz.report.summary import Summary
from genfuzz.urdf import captured_stderr
from tests.conftest import ROOT, TWOLINK, chain_urdf

SEED = int(os.environ.get("FUZZ_SEED", "12"))
COUNT = int(os.environ.get("FUZZ_COUNT", "2000"))
END_TO_END = 10  # per kind
MAX_SECONDS = 20.0
MAX_BYTES = 2 * 2**30
RUN = ["--controller", "ctc", "--duration", "0.002", "--no-figures", "--quiet"]

NUMBERS = [
    "0",
    "1",
    "-1",
    "0.5",
    " 5.0 ",
    "5 ",
    " 5",
    "1_0",
    "5 6",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "1e-400",
    "1e308",
    "-1e308",
    "0x10",
    "",
    " ",
    "1,5",
    "+.5",
    "5.",
    "1e5",
    "abc",
    "\t1",
    "1e-30",
    "3.14159265",
    "-0",
    "1e9",
    "٥",
]
NAMES = ["", " ", "/abs/path", "../../x", "a" * 300, "base", "l1", "link1", "joint1", "x y", "é"]
JOINT_TYPES = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "Revolute", ""]


# ---------------------------------------------------------------- generators
def _urdf_seeds() -> list[str]:
    return [
        TWOLINK.read_text(),
        chain_urdf(["revolute", "prismatic", "continuous"]),
        chain_urdf(["revolute"] * 4, masses=[1.0, 2.0, 0.5, 0.1]),
    ]


def mutate_urdf(rng: random.Random, seeds: list[str]) -> bytes:
    """A seed URDF with 1–3 structural or textual mutations."""
    text = rng.choice(seeds)
    root = etree.fromstring(text.encode())
    for _ in range(rng.choice([0, 1, 1, 1, 2, 3])):
        elems = [e for e in root.iter() if isinstance(e.tag, str)]
        elem = rng.choice(elems)
        op = rng.randrange(12)
        if op == 0 and elem.attrib:  # a number (or name) respelled
            attr = rng.choice(list(elem.attrib))
            elem.set(attr, rng.choice(NUMBERS if attr not in ("name", "link") else NAMES))
        elif op == 1 and elem is not root:  # an element removed
            elem.getparent().remove(elem)
        elif op == 2 and elem is not root:  # an element duplicated (names twice, two parents)
            elem.getparent().append(etree.fromstring(etree.tostring(elem)))
        elif op == 3:  # a joint's link pointed elsewhere (loops, self joints, missing links)
            ends = root.findall("joint/parent") + root.findall("joint/child")
            links = [link.get("name") for link in root.findall("link")] + ["ghost"]
            if ends:
                rng.choice(ends).set("link", rng.choice(links))
        elif op == 4:  # a joint type changed
            joints = root.findall("joint")
            if joints:
                rng.choice(joints).set("type", rng.choice(JOINT_TYPES))
        elif op == 5:  # a tag mis-cased or namespaced
            elem.tag = rng.choice([elem.tag.capitalize(), "{urn:x}" + elem.tag, elem.tag.upper()])
        elif op == 6 and elem.attrib:  # an attribute removed or mis-cased
            attr = rng.choice(list(elem.attrib))
            value = elem.attrib.pop(attr)
            if rng.random() < 0.5:
                elem.set(attr.upper(), value)
        elif op == 7:  # a random inertia
            for inertia in root.iter("inertia"):
                for attr in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
                    inertia.set(attr, str(rng.choice([0, 1, -1, 0.01, 100, 1e-9, 1e12])))
                break
        elif op == 8:  # a limit inverted or emptied
            for limit in root.iter("limit"):
                limit.set("lower", str(rng.uniform(-3, 3)))
                limit.set("upper", str(rng.uniform(-3, 3)))
                break
        elif op == 9:  # an axis changed
            for axis in root.iter("axis"):
                axis.set("xyz", rng.choice(["0 0 0", "1 1 1", "0 0 1e-300", "0 0", "1e200 0 0"]))
                break
        elif op == 10:  # the robot's name (it names the default output folder)
            root.set("name", rng.choice(NAMES))
        elif op == 11:  # a long chain (beyond the joint limit now and then)
            n = rng.choice([20, 130, 300, 2100])
            return chain_urdf(["revolute"] * n).encode()
    data = etree.tostring(root)
    op = rng.randrange(12)
    if op == 0:  # cut short
        data = data[: rng.randrange(len(data))]
    elif op == 1:  # a byte flipped (non-UTF-8, NUL, markup)
        i = rng.randrange(len(data))
        data = data[:i] + bytes([rng.choice([0, 0xFF, 0xE9, 0x26, 0x3C, 0x22])]) + data[i + 1 :]
    elif op == 2:  # a DTD
        data = b'<!DOCTYPE r [<!ENTITY e "x">]>' + data
    return data


def mutate_csv(rng: random.Random) -> bytes:
    """A reference CSV for two joints with mutations of its header, rows and cells."""
    n_rows = rng.choice([0, 1, 2, 5, 50, 400])
    header = ["t", "joint1", "joint2"]
    rows = [[f"{0.001 * i:g}", f"{0.01 * i:g}", "0"] for i in range(n_rows)]
    blanks: set[int] = set()  # blank lines, by position
    for _ in range(rng.randint(0, 3)):
        op = rng.randrange(9)
        if op == 0 and rows:
            row = rng.choice(rows)
            row[rng.randrange(len(row))] = rng.choice(NUMBERS)
        elif op == 1 and rows:
            row = rng.choice(rows)
            if row:
                row.pop()
        elif op == 2 and rows:
            rng.choice(rows).append("0")
        elif op == 3 and len(rows) > 1:
            i, j = rng.randrange(len(rows)), rng.randrange(len(rows))
            rows[i][0], rows[j][0] = rows[j][0], rows[i][0]
        elif op == 4:
            header[rng.randrange(len(header))] = rng.choice(["", "T", "\ufefft", "time", "q,1"])
        elif op == 5:
            header.append("joint3")
            for row in rows:
                row.append("0")
        elif op == 6 and rows:
            rows[-1][0] = rng.choice(["1e9", "1e300", "-1", "1e6"])
        elif op == 7:
            blanks.add(rng.randrange(len(rows) + 2))
        elif op == 8:
            header = header[:1]
    sep = rng.choice([",", ",", ",", ";", "\t"])
    newline = rng.choice(["\n", "\r\n"])
    lines = [sep.join(r) for r in [header, *rows]]
    for at in sorted(blanks, reverse=True):
        lines.insert(min(at, len(lines)), "")
    text = newline.join(lines) + newline
    data = text.encode()
    if rng.random() < 0.1:
        data = b"\xef\xbb\xbf" + data
    if rng.random() < 0.08 and data:
        i = rng.randrange(len(data))
        data = data[:i] + bytes([rng.choice([0, 0xFF, 0x22])]) + data[i:]
    return data


STUDY_VALUES: dict[str, list[object]] = {
    "robot": [
        "twolink",
        "twolink.urdf",
        "nope",
        "",
        5,
        ["twolink", "twolink"],
        {"source": "twolink"},
        {"source": "twolink", "lock": {"joint1": 0.1}},
        {"lock": {}},
        "../../etc/passwd",
    ],
    "scenario": ["nominal", "payload", "friction", "disturbance", "all", "wind", 3, ["nominal"]],
    "duration": [1.0, 0, -1, "10", 1e9, float("nan"), True, [1]],
    "dt": [0.001, 0, "x", 1e-9, 2.0, float("inf")],
    "tail_fraction": [0.25, 0, 2, "a"],
    "gravity": [9.81, -1, 0, "g"],
    "torque_limit": ["urdf", "none", 10, [10, 10], [1], -5, "max"],
    "q0": [[0.1, 0.2], [0.1], "x", [float("nan"), 0]],
    "dq0": [[0, 0], [1, 2, 3]],
    "tolerance": [0.05, 0, -1],
    "reference": [
        {"amplitude": [1, 0.8]},
        {"amplitude": [1]},
        {"omega": 1},
        {"amplitude": "x"},
        {"amplitude": [1, 1], "ramp": -1},
        5,
    ],
    "uncertainty": [
        {"friction": {"viscous": 0.5}},
        {"payload": [{"joint": 0, "times": [0, 1], "masses": [0, 1]}]},
        {"disturbance": {"amplitude": -1}},
        {"x": 1},
    ],
    "controllers": [
        {"ctc": {"kp": 50}},
        {"ctc": {"kp": -1}},
        {"pid": {}},
        {"ctc": 5},
        {"pdg": {"kq": 1}},
    ],
    "bogus": [1],
}


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if value != value else ("inf" if value == float("inf") else repr(value))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return (
            "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"
        )
    raise TypeError(value)


def _pick(rng: random.Random, values: list[object]) -> object:
    """The first (valid) value half the time, else any."""
    return values[0] if rng.random() < 0.5 else rng.choice(values)


def mutate_study(rng: random.Random) -> bytes:
    """A study file: random keys from valid and invalid values, then text mutations."""
    keys = rng.sample(list(STUDY_VALUES), rng.randint(1, 5))
    if "robot" not in keys and rng.random() < 0.8:
        keys.append("robot")
    lines = [f"{k} = {_toml_value(_pick(rng, STUDY_VALUES[k]))}" for k in keys]
    data = "\n".join(lines).encode() + b"\n"
    op = rng.randrange(10)
    if op == 0:
        data = data[: rng.randrange(len(data))]
    elif op == 1:
        i = rng.randrange(len(data))
        data = data[:i] + bytes([rng.choice([0, 0xFF, 0x22, 0x5B, 0x3D])]) + data[i:]
    elif op == 2:
        data += b"x = " + b"[" * 3000 + b"]" * 3000 + b"\n"
    elif op == 3:
        data += data  # every key twice
    return data


# ------------------------------------------------------------------- checks
@pytest.fixture(scope="module", autouse=True)
def bounded_runs() -> Iterator[None]:
    """The step guard (docs/limits.md) bounds each input's time: 1e5 steps fit 20 s."""
    saved = os.environ.get("GENFUZZ_MAX_STEPS")
    os.environ["GENFUZZ_MAX_STEPS"] = "100000"
    yield
    if saved is None:
        del os.environ["GENFUZZ_MAX_STEPS"]
    else:
        os.environ["GENFUZZ_MAX_STEPS"] = saved


@pytest.fixture(scope="module")
def area() -> Iterator[Path]:
    base = "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None
    folder = Path(tempfile.mkdtemp(prefix="genfuzz-fuzz-", dir=base))
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


def _cli(argv: list[str]) -> tuple[int, str, str]:
    """main(argv) with the CLI's handling: exit code, its stderr, and what reached fd 2."""
    err = io.StringIO()
    with captured_stderr() as leaked:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse
                code = exc.code if isinstance(exc.code, int) else 2
    return code, err.getvalue(), "".join(leaked)


def _check_folder(out: Path, keep: list[Path]) -> str | None:
    """What is wrong with the run folder ``out`` (None if complete or absent)."""
    for path in keep:
        if not path.exists():
            return f"user file {path.name} removed"
    leftovers = [p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")]
    if leftovers:
        return f"leftovers beside the run folder: {leftovers}"
    if not out.exists():
        return None
    manifest = out / MANIFEST
    if not manifest.exists():
        return "run folder without a manifest"
    names = json.loads(manifest.read_text())["genfuzz_files"]
    missing = [n for n in names if not (out / n).exists()]
    if missing:
        return f"manifest names missing files {missing}"
    if "summary.json" in names:
        Summary.read(out / "summary.json")
    return None


def _contract(kind: str, index: int, code: int, err: str, leaked: str, seconds: float) -> None:
    where = f"{kind} #{index} (FUZZ_SEED={SEED})"
    assert code in (0, 1, 2), f"{where}: exit {code}: {err}"
    assert "Traceback" not in err, f"{where}: {err}"
    assert not leaked.strip(), f"{where}: leaked to fd 2: {leaked!r}"
    if code:
        assert err.splitlines()[-1].startswith("genfuzz: error: "), f"{where}: {err!r}"
    assert seconds <= MAX_SECONDS, f"{where}: took {seconds:.1f} s"


def _fuzz(
    area: Path,
    kind: str,
    make: Callable[[random.Random], bytes],
    argv: Callable[..., list[str]],
    name: str,
) -> tuple[list[bytes], dict[int, int]]:
    """COUNT inputs of ``kind`` through the CLI in-process; returns a sample and the exit codes."""
    rng = random.Random(f"{SEED}-{kind}")
    folder = area / kind
    folder.mkdir()
    out = folder / "out"
    # A run folder to rerun into; every scenario once, so that no input pays
    # for compiling kernels (the cold first run, docs/performance.md).
    assert main(["run", str(TWOLINK), "--out", str(out), "--scenario", "all", *RUN]) == 0
    shutil.rmtree(out)
    assert main(["run", str(TWOLINK), "--out", str(out), *RUN]) == 0
    note = out / "notes.txt"
    note.write_text("the user's")
    shutil.copy(TWOLINK, out / "twolink.urdf")
    path = out / name  # the input lives in the run folder, as a user's file
    codes: dict[int, int] = {}
    inputs = []
    for index in range(COUNT):
        data = make(rng)
        inputs.append(data)
        path.write_bytes(data)
        start = time.perf_counter()
        code, err, leaked = _cli(argv(path, out))
        _contract(kind, index, code, err, leaked, time.perf_counter() - start)
        problem = _check_folder(out, [note, path, out / "twolink.urdf"])
        assert problem is None, f"{kind} #{index}: {problem}"
        codes[code] = codes.get(code, 0) + 1
    sample = random.Random(SEED).sample(inputs, END_TO_END)
    return sample, codes


def _end_to_end(
    area: Path, kind: str, sample: list[bytes], name: str, argv: Callable[..., list[str]]
) -> None:
    """The sample in fresh processes, each under RLIMIT_AS and the time limit."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}

    def limit() -> None:
        _, hard = resource.getrlimit(resource.RLIMIT_AS)  # address space: a cap under any given
        cap = 8 * 2**30 if hard == resource.RLIM_INFINITY else min(8 * 2**30, hard)
        resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
        os.setsid()

    jobs = []
    for index, data in enumerate(sample):
        folder = area / f"{kind}-e2e-{index}"
        out = folder / "out"
        folder.mkdir()
        path = folder / name
        path.write_bytes(data)
        shutil.copy(TWOLINK, folder / "twolink.urdf")
        cmd = [sys.executable, "-m", "genfuzz", *argv(path, out, True)]
        jobs.append((index, cmd, out, path))
    running: list[tuple[int, list[str], Path, Path, subprocess.Popen[bytes], float]] = []
    while jobs or running:
        while jobs and len(running) < 2:  # two at a time: two cores
            index, cmd, out, path = jobs.pop(0)
            proc = subprocess.Popen(
                cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, preexec_fn=limit
            )
            running.append((index, cmd, out, path, proc, time.perf_counter()))
        index, cmd, out, path, proc, start = running.pop(0)
        try:
            _, stderr = proc.communicate(
                timeout=max(0.1, start + MAX_SECONDS - time.perf_counter())
            )
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            pytest.fail(f"{kind} e2e #{index}: over {MAX_SECONDS} s: {cmd}")
        seconds = time.perf_counter() - start
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        err = stderr.decode("utf-8", "replace")
        assert proc.returncode >= 0, f"{kind} e2e #{index}: signal {-proc.returncode}: {err}"
        _contract(f"{kind} e2e", index, proc.returncode, err, "", seconds)
        assert usage.ru_maxrss * 1024 <= MAX_BYTES, f"{kind} e2e #{index}: {usage.ru_maxrss} kB"
        problem = _check_folder(out, [path])
        assert problem is None, f"{kind} e2e #{index}: {problem}"


def _urdf_argv(path: Path, out: Path, e2e: bool = False) -> list[str]:
    return ["run", str(path), "--out", str(out), *RUN]


def _csv_argv(path: Path, out: Path, e2e: bool = False) -> list[str]:
    """In-process two steps; end to end the reference's own length (its last-time guard)."""
    argv = ["run", str(TWOLINK), "--reference", str(path), "--out", str(out)]
    argv += ["--controller", "ctc", "--no-figures", "--quiet"]
    return argv if e2e else [*argv, "--duration", "0.002"]


def _study_argv(path: Path, out: Path, e2e: bool = False) -> list[str]:
    return ["run", "--config", str(path), "--out", str(out), *RUN]


_SEEDS = _urdf_seeds()

KINDS: dict[str, tuple[Callable[[random.Random], bytes], str, Callable[..., list[str]]]] = {
    "urdf": (lambda rng: mutate_urdf(rng, _SEEDS), "robot.urdf", _urdf_argv),
    "csv": (mutate_csv, "reference.csv", _csv_argv),
    "study": (mutate_study, "study.toml", _study_argv),
}


@pytest.mark.parametrize("kind", list(KINDS))
def test_fuzz(area, kind) -> None:
    make, name, argv = KINDS[kind]
    start = time.perf_counter()
    sample, codes = _fuzz(area, kind, make, argv, name)
    middle = time.perf_counter()
    _end_to_end(area, kind, sample, name, argv)
    end = time.perf_counter()
    print(
        f"\nfuzz {kind}: {COUNT} inputs in-process in {middle - start:.1f} s, exit codes {codes}; "
        f"{END_TO_END} end to end in {end - middle:.1f} s"
    )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # this process, all inputs
    assert peak <= MAX_BYTES, f"in-process peak {peak / 2**30:.2f} GB"
    assert sum(codes.values()) == COUNT >= 2000 or "FUZZ_COUNT" in os.environ
    assert len(codes) >= 2  # the generator makes both valid and invalid inputs
