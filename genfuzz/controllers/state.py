"""Learned state of an adaptive controller, saved to and loaded from a file.

The format (docs/state.md) is a NumPy ``.npz`` archive, read without pickle:

- ``meta``: a UTF-8 JSON document: ``format`` (``"genfuzz-controller-state"``),
  ``version`` (:data:`VERSION`), ``controller`` (class name), ``name``, ``n``,
  ``joint_names`` (or null), ``robot`` (or null), ``structure`` (name,
  radius, sets and every group's inputs and outputs), ``universes``,
  ``gains``, ``prior`` (whether it corrects a nominal model), and ``sha256``
  of the rest of the metadata (canonical JSON) and of the arrays below, in order;
- the arrays: ``theta_f_at`` / ``theta_f`` and ``theta_m_at`` / ``theta_m``
  (the non-zero consequents of F̂ and M̂: positions (int64) in the flat
  block of ``f_hat.values`` / ``m_hat.values``, whose lengths ``f_size`` and
  ``m_size`` the metadata gives, and their values), ``rho`` (n,), ``ie``
  (n,) (∫e), ``s`` (n,).

Reading goes through the reading gate (``genfuzz._files``), checks the
sizes the zip declares before decompressing anything, each ``.npy`` header
against its data, then the format, the version and the checksum (a corrupt
or edited file). Loading checks that the file's controller, joint count,
robot, joints, structure and prior match the controller's (what differs is
named in one line); the controller takes the file's universes, where its
rules were learned.

This module does not import the controller's: it knows it by the
:class:`Learner` protocol.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import struct
import zipfile
import zlib
from collections.abc import Callable
from dataclasses import fields
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from .. import limits
from .._files import atomic_write, loads_json, open_input
from ..exceptions import StateFileError
from ..fuzzy import FuzzyApproximator, Structure
from .gains import Universes

#: Identifies the file format.
FORMAT = "genfuzz-controller-state"

#: Version of the format this genfuzz writes and reads (2: the robot always named,
#: the checksum over the metadata too).
VERSION = 2

#: The arrays of a state file, in checksum order.
ARRAYS = ("theta_f_at", "theta_f", "theta_m_at", "theta_m", "rho", "ie", "s")

#: Largest metadata entry [bytes]: a few kB in practice.
META_BYTES = 1 << 20


class Learner(Protocol):
    """What this module reads and sets of an adaptive controller (:class:`AdaptiveFuzzyISMC`).

    A protocol, so that the controller's module imports this one and not
    the other way round.
    """

    name: str
    n: int
    joint_names: list[str] | None
    robot_name: str | None
    structure: Structure
    universes: Universes
    gains: Any
    nominal: Any
    f_hat: FuzzyApproximator
    m_hat: FuzzyApproximator
    rho: np.ndarray
    s: np.ndarray
    _ie: np.ndarray

    @property
    def set_universes(self) -> Callable[[Universes], None]:
        """Rebuilds F̂ and M̂ over other universes (zero)."""

    @property
    def set_initial_state(self) -> Callable[..., None]:
        """Starts (and resets to) a learned state: θ_f, θ_m (flat), ρ, ∫e, s."""


def describe(ctrl: Learner) -> dict[str, Any]:
    """The identity of ``ctrl`` that a state file records (JSON-ready)."""
    st = ctrl.structure
    u = ctrl.universes
    return {
        "controller": type(ctrl).__name__,
        "robot": ctrl.robot_name,
        "n": ctrl.n,
        "joint_names": ctrl.joint_names,
        "structure": {
            "name": st.name,
            "radius": st.radius,
            "sets": st.f.sets,
            "f": [[list(g.inputs), list(g.outputs)] for g in st.f.groups],
            "m": [[list(g.inputs), list(g.outputs)] for g in st.m.groups],
        },
        "universes": {
            key: np.asarray(getattr(u, key), dtype=float).tolist()
            for key in ("q_lower", "q_upper", "dq_lower", "dq_upper")
        },
        "prior": ctrl.nominal is not None,
    }


def _arrays(ctrl: Learner) -> dict[str, np.ndarray]:
    f, m = ctrl.f_hat.values, ctrl.m_hat.values
    f_at, m_at = np.flatnonzero(f), np.flatnonzero(m)  # only visited rules are non-zero
    return {
        "theta_f_at": f_at.astype(np.int64),
        "theta_f": f[f_at].copy(),
        "theta_m_at": m_at.astype(np.int64),
        "theta_m": m[m_at].copy(),
        "rho": np.array(ctrl.rho, dtype=float),
        "ie": np.array(ctrl._ie, dtype=float),
        "s": np.array(ctrl.s, dtype=float),
    }


def _digest(meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> str:
    """sha256 of the metadata (all but ``sha256``, canonical JSON) and of the arrays, in order."""
    h = hashlib.sha256()
    rest = {k: v for k, v in meta.items() if k != "sha256"}
    h.update(json.dumps(rest, sort_keys=True, separators=(",", ":"), allow_nan=False).encode())
    for key in ARRAYS:
        dtype = "<i8" if key.endswith("_at") else "<f8"
        h.update(np.ascontiguousarray(arrays[key], dtype=dtype).tobytes())
    return h.hexdigest()


def save(ctrl: Learner, path: str | Path) -> Path:
    """Write the learned state of ``ctrl`` to ``path`` (``.npz``), atomically.

    Only a regular file (or nothing) is replaced, and a failure leaves no
    temporary file (``genfuzz._files.atomic_open``).

    Returns:
        The path written.

    Raises:
        OutputError: ``path`` is not a path, names a FIFO, a device, a folder
            or a link, or cannot be written.

    """
    return atomic_write(_path(path, "save to"), dumps(ctrl))


def _path(path: Any, verb: str) -> Path:
    if isinstance(path, bool) or not isinstance(path, (str, os.PathLike)):
        raise StateFileError(f"cannot {verb} {path!r}: give the path of a state file (.npz)")
    return Path(path)


def dumps(ctrl: Learner) -> bytes:
    """The content of a state file of ``ctrl`` (what :func:`save` writes)."""
    arrays = _arrays(ctrl)
    gains = {
        f.name: _record(np.asarray(getattr(ctrl.gains, f.name)).tolist())
        if not isinstance(getattr(ctrl.gains, f.name), str)
        else getattr(ctrl.gains, f.name)
        for f in fields(ctrl.gains)
    }
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "name": ctrl.name,
        **describe(ctrl),
        "f_size": int(ctrl.f_hat.values.size),
        "m_size": int(ctrl.m_hat.values.size),
        "gains": gains,
    }
    meta["sha256"] = _digest(meta, arrays)
    buffer = io.BytesIO()
    blob = np.frombuffer(json.dumps(meta, allow_nan=False).encode(), dtype=np.uint8)
    np.savez(buffer, meta=blob, **arrays)  # type: ignore[arg-type]
    return buffer.getvalue()


def _record(value: Any) -> Any:
    """``value`` (numbers, lists) as strict JSON: a non-finite float as ``"inf"``, ``"-inf"``."""
    if isinstance(value, list):
        return [_record(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


#: What a damaged zip or npy member can raise while it is read.
_DAMAGE = (
    zipfile.BadZipFile,
    zlib.error,
    EOFError,
    struct.error,
    ValueError,
    OverflowError,
    NotImplementedError,
    KeyError,
    IndexError,
    SyntaxError,
    RuntimeError,
)


def _members(where: str, fh: Any) -> dict[str, bytes]:
    """The raw bytes of each ``.npy`` member, once the sizes the zip declares are within bounds.

    Nothing is decompressed before the declared sizes are checked: their sum
    against :data:`genfuzz.limits.STATE_MB`, ``meta``'s against
    :data:`META_BYTES`. A member that decompresses to more than it declares
    is cut there by :mod:`zipfile` and fails its CRC.
    """
    limit = limits.file_size_limit(limits.STATE_MB)
    try:
        archive = zipfile.ZipFile(fh)
    except zipfile.BadZipFile as exc:
        raise StateFileError(f"{where}: not a genfuzz controller state file ({exc})") from None
    with archive:
        infos = archive.infolist()
        total = sum(info.file_size for info in infos)
        if total > limit:
            raise StateFileError(
                f"{where}: its archive declares {total / 1e6:.4g} MB of content, over the "
                f"{limits.STATE_MB.hint()}"
            )
        names = [info.filename for info in infos]
        expected = {f"{key}.npy" for key in ("meta", *ARRAYS)}
        if len(set(names)) != len(names) or not set(names) <= expected:
            odd = sorted(set(names) - expected) or names
            raise StateFileError(f"{where}: not a genfuzz controller state file ({odd[0]!r})")
        out = {}
        for info in infos:
            key = info.filename.removesuffix(".npy")
            if key == "meta" and info.file_size > META_BYTES:
                raise StateFileError(
                    f"{where}: corrupt state file (its metadata declares {info.file_size} bytes, "
                    f"at most {META_BYTES} fit)"
                )
            out[key] = archive.read(info)
    return out


def _npy(where: str, key: str, raw: bytes) -> np.ndarray:
    """The array of one ``.npy`` member, its header checked against its length before use."""
    fmt = np.lib.format
    bio = io.BytesIO(raw)
    version = fmt.read_magic(bio)
    if version == (1, 0):
        shape, fortran, dtype = fmt.read_array_header_1_0(bio)
    elif version == (2, 0):
        shape, fortran, dtype = fmt.read_array_header_2_0(bio)
    else:
        raise ValueError(f"npy version {version}")
    if dtype.hasobject:
        raise ValueError("object array")
    count = 1
    for dim in shape:
        count *= int(dim)
    offset = bio.tell()
    if count * dtype.itemsize != len(raw) - offset:
        raise StateFileError(
            f"{where}: corrupt state file ({key!r} declares {count} values, "
            f"the file holds {(len(raw) - offset) // max(dtype.itemsize, 1)})"
        )
    flat = np.frombuffer(raw, dtype=dtype, count=count, offset=offset)
    return flat.reshape(shape, order="F" if fortran else "C").copy()


def read(path: str | Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The metadata and arrays of a state file, checked for format and corruption.

    The file passes the reading gate (a regular file within
    :data:`genfuzz.limits.STATE_MB`, never blocking), then the zip's declared
    sizes are checked before anything is decompressed, each ``.npy`` header
    against its data, the metadata's depth (:data:`genfuzz.limits.DEPTH`)
    and the checksum over metadata and arrays.

    Raises:
        StateFileError: Missing, too large, not a state file, another
            version, or corrupt (checksum, shapes, non-finite values).

    """
    path = _path(path, "read")
    where = str(path)

    def refuse(_: Any, reason: str) -> StateFileError:
        if reason == "file not found":
            return StateFileError(f"{where}: no controller state file there")
        return StateFileError(f"{where}: {reason}")

    with open_input(path, limits.STATE_MB, refuse) as fh:
        try:
            raw = _members(where, fh)
        except StateFileError:
            raise
        except (*_DAMAGE, OSError) as exc:
            raise StateFileError(f"{where}: corrupt state file ({_why(exc)})") from None
    if "meta" not in raw:
        raise StateFileError(f"{where}: not a genfuzz controller state file (no metadata)")
    try:
        data = {key: _npy(where, key, blob) for key, blob in raw.items()}
    except StateFileError:
        raise
    except _DAMAGE as exc:
        raise StateFileError(f"{where}: corrupt state file ({_why(exc)})") from None
    blob = data.pop("meta")
    if blob.dtype != np.uint8 or blob.ndim != 1:
        raise StateFileError(f"{where}: not a genfuzz controller state file (no metadata)")
    meta = loads_json(
        blob.tobytes(), where, lambda _, reason: StateFileError(f"{where}: metadata {reason}")
    )
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise StateFileError(f"{where}: not a genfuzz controller state file")
    if meta.get("version") != VERSION:
        raise StateFileError(
            f"{where}: state format version {_brief(meta.get('version'))}, "
            f"this genfuzz reads {VERSION}"
        )
    missing = [key for key in ARRAYS if key not in data]
    if missing:
        raise StateFileError(f"{where}: corrupt state file (no {missing[0]!r})")
    for key in ARRAYS:
        dtype = np.int64 if key.endswith("_at") else np.float64
        if data[key].dtype != dtype or data[key].ndim != 1:
            raise StateFileError(f"{where}: corrupt state file ({key!r} is not a {dtype} vector)")
        if dtype == np.float64 and not np.all(np.isfinite(data[key])):
            raise StateFileError(f"{where}: corrupt state file ({key!r} is not finite)")
    if meta.get("sha256") != _digest(meta, data):
        raise StateFileError(f"{where}: corrupt state file (checksum does not match)")
    return meta, data


def _why(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else ""
    text = text if len(text) <= 80 else text[:77] + "..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def load(ctrl: Learner, path: str | Path) -> None:
    """Make the learned state of ``path`` the initial state of ``ctrl``.

    ``ctrl.reset()`` (which :func:`~genfuzz.simulate` calls first) then
    returns to it. The gains are the controller's own: a state may be reused
    with other gains, never with another arm, structure or prior. The rules
    stay where they were learned: ``ctrl`` takes the file's universes.

    Raises:
        StateFileError: The file is not a valid state, or it was learned on
            another robot, joints, structure or prior (the first that differs
            is named).

    """
    where = str(_path(path, "load"))
    meta, data = read(path)
    mine = describe(ctrl)
    labels = {
        "controller": "controller",
        "n": "joint count",
        "robot": "robot",
        "joint_names": "joints",
        "structure": "fuzzy structure",
        "prior": "model prior",
    }
    for key, label in labels.items():
        theirs = meta.get(key)
        if theirs != mine[key]:
            raise StateFileError(
                f"{where}: learned with another {label} ({_brief(theirs)}), "
                f"this controller has {_brief(mine[key])}"
            )
    n = ctrl.n
    for key in ("rho", "ie", "s"):
        if data[key].shape != (n,):
            raise StateFileError(
                f"{where}: corrupt state file ({key!r} has shape {data[key].shape}, "
                f"expected ({n},))"
            )
    full = []
    for part, size in (("f", ctrl.f_hat.values.size), ("m", ctrl.m_hat.values.size)):
        at, values = data[f"theta_{part}_at"], data[f"theta_{part}"]
        if meta.get(f"{part}_size") != size or at.shape != values.shape:
            raise StateFileError(f"{where}: corrupt state file (theta_{part} does not fit)")
        if at.size and (at.min() < 0 or at.max() >= size or np.any(np.diff(at) <= 0)):
            raise StateFileError(f"{where}: corrupt state file (theta_{part}_at out of range)")
        block = np.zeros(size)
        block[at] = values
        full.append(block)
    if meta.get("universes") != mine["universes"]:  # the rules are where they were learned
        try:
            saved = meta["universes"]
            ctrl.set_universes(
                Universes(
                    np.array(saved["q_lower"], dtype=float),
                    np.array(saved["q_upper"], dtype=float),
                    np.array(saved["dq_lower"], dtype=float),
                    np.array(saved["dq_upper"], dtype=float),
                    meta["structure"]["sets"],
                )
            )
        except (KeyError, TypeError, ValueError) as exc:  # ConfigError is a ValueError
            raise StateFileError(f"{where}: corrupt state file (universes: {exc})") from None
    ctrl.set_initial_state(full[0], full[1], data["rho"], data["ie"], data["s"])


def _brief(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, dict) and "name" in value:
        radius = value.get("radius")
        return f"{value['name']}" + ("" if radius is None else f" r = {radius}")
    if isinstance(value, dict):
        return "other values"
    if isinstance(value, list):
        text = ", ".join(str(v) for v in value)
        return text if len(text) <= 60 else text[:57] + "..."
    return repr(value)
