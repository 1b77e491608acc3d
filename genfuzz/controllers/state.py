"""Learned state of an adaptive controller, saved to and loaded from a file.

The format (docs/state.md) is a NumPy ``.npz`` archive, read without pickle:

- ``meta``: a UTF-8 JSON document: ``format`` (``"genfuzz-controller-state"``),
  ``version`` (:data:`VERSION`), ``controller`` (class name), ``name``, ``n``,
  ``joint_names`` (or null), ``robot`` (or null), ``structure`` (name,
  radius, sets and every group's inputs and outputs), ``universes``,
  ``gains``, ``prior`` (whether it corrects a nominal model), and ``sha256``
  of the arrays below, in order;
- the arrays: ``theta_f_at`` / ``theta_f`` and ``theta_m_at`` / ``theta_m``
  (the non-zero consequents of F̂ and M̂: positions (int64) in the flat
  block of ``f_hat.values`` / ``m_hat.values``, whose lengths ``f_size`` and
  ``m_size`` the metadata gives, and their values), ``rho`` (n,), ``ie``
  (n,) (∫e), ``s`` (n,).

Loading checks the format, the version, the checksum (a corrupt or edited
file), and that the file's joint count, joints, structure and prior match the
controller's (what differs is named in one line); the controller takes the
file's universes, where its rules were learned.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..exceptions import StateFileError
from .gains import Universes

if TYPE_CHECKING:  # pragma: no cover
    from .afismc import AdaptiveFuzzyISMC

#: Identifies the file format.
FORMAT = "genfuzz-controller-state"

#: Version of the format this genfuzz writes and reads.
VERSION = 1

#: The arrays of a state file, in checksum order.
ARRAYS = ("theta_f_at", "theta_f", "theta_m_at", "theta_m", "rho", "ie", "s")

#: Largest state file read [bytes] (4 GiB: four times the default memory budget).
MAX_BYTES = 4 << 30


def describe(ctrl: AdaptiveFuzzyISMC) -> dict[str, Any]:
    """The identity of ``ctrl`` that a state file records (JSON-ready)."""
    st = ctrl.structure
    u = ctrl.universes
    return {
        "controller": type(ctrl).__name__,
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


def _arrays(ctrl: AdaptiveFuzzyISMC) -> dict[str, np.ndarray]:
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


def _digest(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for key in ARRAYS:
        dtype = "<i8" if key.endswith("_at") else "<f8"
        h.update(np.ascontiguousarray(arrays[key], dtype=dtype).tobytes())
    return h.hexdigest()


def save(ctrl: AdaptiveFuzzyISMC, path: str | Path) -> Path:
    """Write the learned state of ``ctrl`` to ``path`` (``.npz``), atomically.

    Returns:
        The path written.

    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(dumps(ctrl))
    tmp.replace(path)
    return path


def dumps(ctrl: AdaptiveFuzzyISMC) -> bytes:
    """The content of a state file of ``ctrl`` (what :func:`save` writes)."""
    import io

    arrays = _arrays(ctrl)
    gains = {
        f.name: np.asarray(getattr(ctrl.gains, f.name)).tolist()
        if not isinstance(getattr(ctrl.gains, f.name), str)
        else getattr(ctrl.gains, f.name)
        for f in fields(ctrl.gains)
    }
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "name": ctrl.name,
        "robot": ctrl.robot_name,
        **describe(ctrl),
        "f_size": int(ctrl.f_hat.values.size),
        "m_size": int(ctrl.m_hat.values.size),
        "gains": gains,
        "sha256": _digest(arrays),
    }
    buffer = io.BytesIO()
    blob = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(buffer, meta=blob, **arrays)  # type: ignore[arg-type]
    return buffer.getvalue()


def read(path: str | Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The metadata and arrays of a state file, checked for format and corruption.

    Raises:
        StateFileError: Missing, too large, not a state file, another
            version, or corrupt (checksum, shapes, non-finite values).

    """
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise StateFileError(f"{where}: no controller state file there")
    if path.stat().st_size > MAX_BYTES:
        raise StateFileError(f"{where}: larger than {MAX_BYTES >> 30} GiB, not a state file")
    try:
        with np.load(path, allow_pickle=False) as archive:
            data = {key: archive[key] for key in archive.files}
    except zipfile.BadZipFile as exc:
        raise StateFileError(f"{where}: corrupt state file ({exc})") from None
    except (OSError, ValueError, EOFError) as exc:
        raise StateFileError(f"{where}: not a genfuzz controller state file ({exc})") from None
    try:
        meta = json.loads(bytes(data.pop("meta")).decode())
    except (KeyError, UnicodeDecodeError, json.JSONDecodeError, TypeError, ValueError):
        raise StateFileError(
            f"{where}: not a genfuzz controller state file (no metadata)"
        ) from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise StateFileError(f"{where}: not a genfuzz controller state file")
    if meta.get("version") != VERSION:
        raise StateFileError(
            f"{where}: state format version {meta.get('version')!r}, this genfuzz reads {VERSION}"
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
    if meta.get("sha256") != _digest(data):
        raise StateFileError(f"{where}: corrupt state file (checksum does not match)")
    return meta, data


def load(ctrl: AdaptiveFuzzyISMC, path: str | Path) -> None:
    """Make the learned state of ``path`` the initial state of ``ctrl``.

    ``ctrl.reset()`` (which :func:`~genfuzz.simulate` calls first) then
    returns to it. The gains are the controller's own: a state may be reused
    with other gains, never with another arm, structure or prior. The rules
    stay where they were learned: ``ctrl`` takes the file's universes.

    Raises:
        StateFileError: The file is not a valid state, or it was learned on
            another robot, structure, universes or prior (named).

    """
    meta, data = read(path)
    where = str(path)
    mine = describe(ctrl)
    labels = {
        "controller": "controller",
        "n": "joint count",
        "joint_names": "joints",
        "structure": "fuzzy structure",
        "prior": "model prior",
    }
    for key, label in labels.items():
        theirs = meta.get(key)
        if key == "joint_names" and (theirs is None or mine[key] is None):
            continue
        if theirs != mine[key]:
            raise StateFileError(
                f"{where}: learned with another {label} ({_brief(theirs)}), "
                f"this controller has {_brief(mine[key])}"
            )
    n = ctrl.n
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
    ctrl.set_initial_state(full[0], full[1], data["rho"], data["ie"], data["s"])


def _brief(value: Any) -> str:
    if isinstance(value, dict) and "name" in value:
        radius = value.get("radius")
        return f"{value['name']}" + ("" if radius is None else f" r = {radius}")
    if isinstance(value, dict):
        return "other values"
    if isinstance(value, list):
        text = ", ".join(str(v) for v in value)
        return text if len(text) <= 60 else text[:57] + "..."
    return repr(value)
