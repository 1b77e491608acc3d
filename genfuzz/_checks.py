"""Argument checks shared by the dataclasses and functions of genfuzz."""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

import numpy as np

from .exceptions import ConfigError as ConfigError
from .exceptions import DimensionError

#: A number as genfuzz reads it from text (the CLI, a reference CSV): ASCII digits with
#: an optional point and exponent, or nan / inf / infinity, spaces around allowed.
#: Python's float() also takes ``1_0`` (10) and other scripts' digits (``٣`` is 3).
NUMBER = re.compile(
    r"\s*[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|nan|inf|infinity)\s*",
    re.ASCII | re.IGNORECASE,
)

#: An integer as genfuzz reads it from text: ASCII digits, an optional sign.
INTEGER = re.compile(r"\s*[+-]?[0-9]+\s*", re.ASCII)


def parse_number(text: str) -> float:
    """``text`` as a float if it is a :data:`NUMBER`.

    Raises:
        ValueError: It is not (``1_0``, ``٣``, ``0x10``, ``5 6``, empty).

    """
    if not NUMBER.fullmatch(text):
        raise ValueError(f"not a number: {text!r}")
    return float(text)


def parse_integer(text: str) -> int:
    """``text`` as an int if it is an :data:`INTEGER` (ValueError otherwise)."""
    if not INTEGER.fullmatch(text):
        raise ValueError(f"not an integer: {text!r}")
    return int(text)


def real_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array, refusing what float() would only cast.

    Booleans (``True`` is not 1 s) and complex numbers (their imaginary part
    would be dropped) are not numbers here, nor is anything else that is
    not a real number.

    Raises:
        ConfigError: ``NAME must be numeric``, ``… must be real, not complex``
            or ``… must be a number`` (a bool).

    """
    if isinstance(value, (bool, np.bool_)) or _holds_bool(value):
        raise ConfigError(name, value, "must be a number")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise ConfigError(name, value, "must be numeric") from None
    if raw.dtype.kind == "b":
        raise ConfigError(name, value, "must be a number")
    if raw.dtype.kind == "c":
        raise ConfigError(name, value, "must be real, not complex")
    if raw.dtype.kind in "USV":  # text is not a number, even "1"
        raise ConfigError(name, value, "must be numeric")
    try:
        return np.array(raw, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(name, value, "must be numeric") from None


def _holds_bool(value: Any) -> bool:
    """Whether a (nested) list or tuple holds a bool, which numpy would turn into 0 or 1."""
    if not isinstance(value, (list, tuple)):
        return False
    stack = [value]
    while stack:
        for item in stack.pop():
            if isinstance(item, (bool, np.bool_)):
                return True
            if isinstance(item, (list, tuple)):
                stack.append(item)
    return False


def vector(name: str, value: Any, n: int | None = None) -> np.ndarray:
    """Return ``value`` as a finite float vector of length ``n``.

    A scalar is broadcast to ``n`` entries.

    Raises:
        DimensionError: Wrong length or not one-dimensional.
        ConfigError: Non-numeric (a bool, a complex number included) or
            non-finite entries.

    """
    arr = real_array(name, value)
    if arr.ndim == 0 and n is not None:
        arr = np.full(n, float(arr))
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        raise DimensionError(name, (n if n is not None else -1,), arr.shape)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, value, "must be finite")
    arr.setflags(write=False)
    return arr


def positive_vector(name: str, value: Any, n: int | None = None) -> np.ndarray:
    """Like :func:`vector`, and every entry must be > 0."""
    arr = vector(name, value, n)
    if not np.all(arr > 0):
        raise ConfigError(name, value, "must be > 0")
    return arr


def nonnegative_vector(name: str, value: Any, n: int | None = None) -> np.ndarray:
    """Like :func:`vector`, and every entry must be >= 0."""
    arr = vector(name, value, n)
    if not np.all(arr >= 0):
        raise ConfigError(name, value, "must be >= 0")
    return arr


def positive(name: str, value: Any) -> float:
    """Return ``value`` as a finite float > 0."""
    x = finite(name, value)
    if not x > 0:
        raise ConfigError(name, value, "must be > 0")
    return x


def nonnegative(name: str, value: Any) -> float:
    """Return ``value`` as a finite float >= 0."""
    x = finite(name, value)
    if not x >= 0:
        raise ConfigError(name, value, "must be >= 0")
    return x


def finite(name: str, value: Any) -> float:
    """Return ``value`` as a finite float (a bool or a complex number is refused)."""
    if isinstance(value, (bool, np.bool_)):
        raise ConfigError(name, value, "must be a number")
    if isinstance(value, (complex, np.complexfloating)):
        raise ConfigError(name, value, "must be real, not complex")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigError(name, value, "must be a number") from None
    if not np.isfinite(x):
        raise ConfigError(name, value, "must be finite")
    return x


def choice(name: str, value: Any, options: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``options``."""
    if value not in options:
        raise ConfigError(name, value, f"must be one of {', '.join(map(repr, options))}")
    return str(value)


def flag(name: str, value: Any) -> bool:
    """``value`` if it is ``True`` or ``False`` (``"yes"``, 1 and None are refused)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(name, value, "must be True or False")
    return bool(value)


def state(name: str, value: Any, n: int) -> np.ndarray:
    """Shape check of a per-step input vector (no copy when already a float vector).

    Raises:
        ConfigError: A bool or complex entry (:func:`real_array`), or not numeric.
        DimensionError: Not of shape (n,).

    """
    if isinstance(value, np.ndarray) and value.dtype.kind == "f":
        arr = np.asarray(value, dtype=float)
    else:
        arr = real_array(name, value)
    if arr.shape != (n,):
        raise DimensionError(name, (n,), arr.shape)
    return arr


def known_gains(given: Any, allowed: Sequence[str]) -> None:
    """Raise if ``given`` (a mapping) has a key not in ``allowed``."""
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise ConfigError(
            "gain",
            unknown[0],
            "is unknown",
            message=f"unknown gain {unknown[0]!r}; gains: {', '.join(allowed)}",
        )
