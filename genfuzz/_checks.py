"""Argument checks shared by the dataclasses and functions of genfuzz."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .exceptions import ConfigError as ConfigError
from .exceptions import DimensionError


def vector(name: str, value: Any, n: int | None = None) -> np.ndarray:
    """Return ``value`` as a finite float vector of length ``n``.

    A scalar is broadcast to ``n`` entries.

    Raises:
        DimensionError: Wrong length or not one-dimensional.
        ConfigError: Non-numeric or non-finite entries.

    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(name, value, "must be numeric") from None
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
    """Return ``value`` as a finite float."""
    if isinstance(value, bool):
        raise ConfigError(name, value, "must be a number")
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


def state(name: str, value: Any, n: int) -> np.ndarray:
    """Fast shape check of a per-step input vector (no copy when already fine)."""
    arr = np.asarray(value, dtype=float)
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
