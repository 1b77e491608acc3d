"""Distributions of a study file: what one sampled scenario parameter follows.

In TOML a distribution is a number (fixed) or a one-key table::

    mass = 1.5                          # fixed
    mass = { uniform = [0.0, 3.0] }     # U(low, high)
    mass = { normal = [1.0, 0.2] }      # N(mean, std)
    mass = { loguniform = [0.1, 10] }   # log-uniform on [low, high], low > 0
    mass = { choice = [0.0, 1.0, 2.5] } # one of the values, equally likely

Each draws from a ``numpy.random.Generator`` given by the caller, so a sample
is a function of the generator's seed alone.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ConfigError

#: Distribution kinds, as TOML keys.
KINDS = ("uniform", "normal", "loguniform", "choice")


@dataclass(frozen=True)
class Distribution:
    """One of :data:`KINDS`, or ``"fixed"``, with its parameters.

    Attributes:
        kind: ``"fixed"``, ``"uniform"``, ``"normal"``, ``"loguniform"`` or ``"choice"``.
        args: ``(value,)``, ``(low, high)``, ``(mean, std)``, ``(low, high)``
            or the choices (numbers, or strings for a setting such as
            ``velocity``).

    """

    kind: str
    args: tuple[Any, ...]

    def sample(self, rng: np.random.Generator, size: int | None = None) -> Any:
        """One draw (a float), or ``size`` independent draws (an array)."""
        if self.kind == "fixed":
            value = self.args[0]
            return value if size is None else np.full(size, value)
        if self.kind == "uniform":
            return rng.uniform(self.args[0], self.args[1], size)
        if self.kind == "normal":
            return rng.normal(self.args[0], self.args[1], size)
        if self.kind == "loguniform":
            low, high = math.log(self.args[0]), math.log(self.args[1])
            return np.exp(rng.uniform(low, high, size))
        picks = rng.integers(len(self.args), size=size)
        if size is None:
            return self.args[int(picks)]
        return np.array([self.args[int(i)] for i in picks])

    @property
    def bounds(self) -> tuple[float, float]:
        """Smallest and largest value it can take (±inf for a normal; nan for strings)."""
        if any(isinstance(a, str) for a in self.args):
            return (math.nan, math.nan)
        if self.kind == "normal":
            return (-math.inf, math.inf) if self.args[1] > 0 else (self.args[0], self.args[0])
        return min(self.args), max(self.args)

    def describe(self) -> str:
        """E.g. ``U(0, 3)``, ``N(1, 0.2)``, ``1.5``."""
        if any(isinstance(a, str) for a in self.args):
            return " | ".join(str(a) for a in self.args)
        if self.kind == "fixed":
            return f"{self.args[0]:g}"
        short = {"uniform": "U", "normal": "N", "loguniform": "logU", "choice": "one of "}
        inner = ", ".join(f"{a:g}" for a in self.args)
        return (
            f"{short[self.kind]}{{{inner}}}"
            if self.kind == "choice"
            else (f"{short[self.kind]}({inner})")
        )


def parse_distribution(key: str, value: Any) -> Distribution:
    """A distribution from its TOML value (see the module docstring).

    Raises:
        ConfigError: ``KEY: <what is wrong>``.

    """
    if _number(value):
        return Distribution("fixed", (float(value),))
    if isinstance(value, str):  # a setting such as Sensing.velocity = "tracker"
        return Distribution("fixed", (value,))
    if not isinstance(value, Mapping) or len(value) != 1:
        raise ConfigError(
            key,
            value,
            "",
            message=f"{key}: expected a number or one of {{ {' | '.join(KINDS)} = [...] }}",
        )
    ((kind, args),) = value.items()
    if kind not in KINDS:
        raise ConfigError(
            key,
            value,
            "",
            message=f"{key}: unknown distribution {kind!r}; distributions: {', '.join(KINDS)}",
        )
    if (
        kind == "choice"
        and isinstance(args, list)
        and args
        and all(isinstance(a, str) for a in args)
    ):
        return Distribution(kind, tuple(args))
    if not isinstance(args, list) or not args or not all(_number(a) for a in args):
        raise ConfigError(key, args, "", message=f"{key}.{kind}: expected a list of numbers")
    xs = tuple(float(a) for a in args)
    if kind == "choice":
        return Distribution(kind, xs)
    if len(xs) != 2:
        raise ConfigError(key, args, "", message=f"{key}.{kind}: expected 2 numbers, got {len(xs)}")
    a, b = xs
    if not math.isfinite(b - a):  # numpy would draw inf and nan
        raise ConfigError(
            key, args, "", message=f"{key}.{kind}: {a:g} and {b:g} span more than a float holds"
        )
    if kind in ("uniform", "loguniform") and not a <= b:
        raise ConfigError(key, args, "", message=f"{key}.{kind}: low {a:g} > high {b:g}")
    if kind == "loguniform" and a <= 0:
        raise ConfigError(key, args, "", message=f"{key}.loguniform: low must be > 0, got {a:g}")
    if kind == "normal" and b < 0:
        raise ConfigError(key, args, "", message=f"{key}.normal: std must be >= 0, got {b:g}")
    return Distribution(kind, xs)


def _number(value: Any) -> bool:
    return (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(float(value))
    )
