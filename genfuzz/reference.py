"""Desired joint trajectories q_d(t), q̇_d(t), q̈_d(t)."""

from __future__ import annotations

import abc
import array
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import _checks
from .exceptions import ReferenceFileError


class ReferenceSample(NamedTuple):
    """The desired motion at one instant."""

    q: np.ndarray
    """Desired joint positions q_d [rad or m], shape (n,)."""

    dq: np.ndarray
    """Desired joint velocities q̇_d [rad/s or m/s], shape (n,)."""

    ddq: np.ndarray
    """Desired joint accelerations q̈_d [rad/s² or m/s²], shape (n,)."""


class Reference(abc.ABC):
    """A desired joint trajectory, smooth to the second derivative."""

    @property
    @abc.abstractmethod
    def n(self) -> int:
        """Number of joints."""

    @abc.abstractmethod
    def __call__(self, t: float) -> ReferenceSample:
        """Desired position, velocity and acceleration at time ``t`` [s].

        Args:
            t: Time [s].

        """

    def sample(self, ts: np.ndarray) -> ReferenceSample:
        """The reference at each time of ``ts`` [s], shape (K,): arrays of shape (K, n).

        Row k holds exactly what ``self(ts[k])`` gives (the same floating-point
        numbers); :func:`genfuzz.simulate` reads the reference this way, a block
        of steps at a time. This default calls :meth:`__call__` per time; the
        references of genfuzz evaluate the whole block at once.

        Args:
            ts: Times [s], shape (K,).

        """
        samples = [self(float(t)) for t in np.asarray(ts, dtype=float)]
        n = self.n
        if not samples:
            return ReferenceSample(np.empty((0, n)), np.empty((0, n)), np.empty((0, n)))
        return ReferenceSample(
            *(np.array([np.asarray(s[i], dtype=float) for s in samples]) for i in range(3))
        )

    def bounds(self, duration: float, samples: int = 2001) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper q_d over [0, duration], each of shape (n,), by sampling.

        Args:
            duration: End of the interval [s].
            samples: Number of sampled times, evenly spaced.

        """
        ts = np.linspace(0.0, duration, samples)
        qs = np.array([self(float(t)).q for t in ts])
        return qs.min(axis=0), qs.max(axis=0)

    def velocity_bounds(
        self, duration: float, samples: int = 2001
    ) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper q̇_d over [0, duration], each of shape (n,), by sampling.

        Args:
            duration: End of the interval [s].
            samples: Number of sampled times, evenly spaced.

        """
        ts = np.linspace(0.0, duration, samples)
        dqs = np.array([self(float(t)).dq for t in ts])
        return dqs.min(axis=0), dqs.max(axis=0)


@dataclass(frozen=True)
class Sinusoid(Reference):
    r"""Per-joint sinusoids.

    .. math::

        q_{d,i}(t) = o_i + A_i \sin(\omega_i t + \varphi_i)

    The paper's Section 5 reference, q_d1 = sin t and q_d2 = 0.8 cos t, is
    ``Sinusoid(amplitude=(1.0, 0.8), omega=1.0, phase=(0.0, pi/2))``.

    With ``ramp > 0`` the amplitude grows from 0 over the first ``ramp``
    seconds by the quintic smoothstep r(t) = 10u³ − 15u⁴ + 6u⁵, u = t/ramp,
    so the trajectory starts at rest at the offset and stays C² (a real arm
    starts at its home configuration).

    Attributes:
        amplitude: A_i [rad], shape (n,).
        omega: Angular frequency ω_i [rad/s], scalar or shape (n,).
        phase: Phase φ_i [rad], scalar or shape (n,).
        offset: Centre o_i [rad], scalar or shape (n,).
        ramp: Duration of the smooth start [s], >= 0 (0: none).

    """

    amplitude: np.ndarray
    omega: np.ndarray | float = 1.0
    phase: np.ndarray | float = 0.0
    offset: np.ndarray | float = 0.0
    ramp: float = 0.0
    _n: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        amplitude = _checks.vector("amplitude", np.atleast_1d(self.amplitude))
        n = amplitude.shape[0]
        object.__setattr__(self, "amplitude", amplitude)
        object.__setattr__(self, "omega", _checks.vector("omega", self.omega, n))
        object.__setattr__(self, "phase", _checks.vector("phase", self.phase, n))
        object.__setattr__(self, "offset", _checks.vector("offset", self.offset, n))
        object.__setattr__(self, "ramp", _checks.nonnegative("ramp", self.ramp))
        object.__setattr__(self, "_n", n)

    @property
    def n(self) -> int:
        return self._n

    def __call__(self, t: float) -> ReferenceSample:
        w = np.asarray(self.omega)
        arg = w * t + self.phase
        sin, cos = np.sin(arg), np.cos(arg)
        a = np.asarray(self.amplitude)
        if self.ramp > 0.0 and t < self.ramp:
            u = max(t, 0.0) / self.ramp
            r = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
            dr = 30.0 * u**2 * (1.0 - u) ** 2 / self.ramp
            ddr = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / self.ramp**2
            return ReferenceSample(
                q=self.offset + r * a * sin,
                dq=a * (dr * sin + r * w * cos),
                ddq=a * (ddr * sin + 2.0 * dr * w * cos - r * w * w * sin),
            )
        return ReferenceSample(
            q=self.offset + a * sin,
            dq=a * w * cos,
            ddq=-a * w * w * sin,
        )

    def sample(self, ts: np.ndarray) -> ReferenceSample:
        """:meth:`__call__` at every time of ``ts``, (K, n) arrays, in one pass.

        Element by element the same operations as :meth:`__call__` (the ramp's
        polynomials in Python floats, as there), so the same numbers.

        Args:
            ts: Times [s], shape (K,).

        """
        ts = np.asarray(ts, dtype=float)
        w = np.asarray(self.omega)
        arg = w * ts[:, None] + self.phase
        sin, cos = np.sin(arg), np.cos(arg)
        a = np.asarray(self.amplitude)
        q = self.offset + a * sin
        dq = a * w * cos
        ddq = -a * w * w * sin
        ramp = self.ramp
        if ramp > 0.0:
            rows = np.flatnonzero(ts < ramp)
            if rows.size:
                coef = np.empty((3, rows.size))
                for j, t in enumerate(ts[rows].tolist()):
                    u = max(t, 0.0) / ramp
                    coef[0, j] = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
                    coef[1, j] = 30.0 * u**2 * (1.0 - u) ** 2 / ramp
                    coef[2, j] = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / ramp**2
                r, dr, ddr = coef[0][:, None], coef[1][:, None], coef[2][:, None]
                s, c = sin[rows], cos[rows]
                q[rows] = self.offset + r * a * s
                dq[rows] = a * (dr * s + r * w * c)
                ddq[rows] = a * (ddr * s + 2.0 * dr * w * c - r * w * w * s)
        return ReferenceSample(q, dq, ddq)


class CsvReference(Reference):
    """A reference from a CSV file of ``t`` and q_d per joint.

    The first row is a header: ``t`` then one column per joint (any names;
    joint names make the file self-describing). Times must be finite and
    strictly increasing. q̇_d and q̈_d come from a cubic spline through the
    samples with zero end velocities (``bc_type="clamped"``); before the first
    and after the last time the end positions are held at rest.

    Args:
        path: The CSV file.

    Raises:
        ReferenceFileError: The file cannot be read or its content is invalid
            (the message names the file and the row or column).

    """

    def __init__(self, path: str | Path) -> None:
        from scipy.interpolate import CubicSpline

        self.path = Path(path)
        self.columns, t, q = _read_reference_csv(self.path)
        self.t_start, self.t_end = float(t[0]), float(t[-1])
        with np.errstate(all="ignore"):
            try:
                self._spline = CubicSpline(t, q, axis=0, bc_type="clamped")
            except ValueError:
                self._spline = None  # type: ignore[assignment]
            if self._spline is None or not np.all(np.isfinite(self._spline.c)):
                raise ReferenceFileError(
                    self.path,
                    "positions too large or too steep to interpolate "
                    f"(|q_d| up to {np.max(np.abs(q)):.3g}, time steps down to "
                    f"{np.min(np.diff(t)):.3g} s)",
                )
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)
        self._first, self._last = q[0].copy(), q[-1].copy()
        self._n = q.shape[1]

    @property
    def n(self) -> int:
        return self._n

    def __call__(self, t: float) -> ReferenceSample:
        if t <= self.t_start or t >= self.t_end:
            end = self._first if t <= self.t_start else self._last
            return ReferenceSample(end.copy(), np.zeros(self._n), np.zeros(self._n))
        return ReferenceSample(
            np.asarray(self._spline(t)), np.asarray(self._d1(t)), np.asarray(self._d2(t))
        )

    def sample(self, ts: np.ndarray) -> ReferenceSample:
        """:meth:`__call__` at every time of ``ts``, (K, n) arrays (the spline on all at once).

        Args:
            ts: Times [s], shape (K,).

        """
        ts = np.asarray(ts, dtype=float)
        q = np.empty((ts.size, self._n))
        dq, ddq = np.zeros_like(q), np.zeros_like(q)
        before, after = ts <= self.t_start, ts >= self.t_end
        q[before] = self._first
        q[after & ~before] = self._last
        inside = np.flatnonzero(~(before | after))
        if inside.size:
            t_in = ts[inside]
            q[inside], dq[inside], ddq[inside] = self._spline(t_in), self._d1(t_in), self._d2(t_in)
        return ReferenceSample(q, dq, ddq)


#: Memory per CSV cell [bytes]: the value, the spline's 4 coefficients and
#: its two derivatives' 3 + 2 (scipy's PPoly arrays, float64).
_BYTES_PER_CELL = 8 * (1 + 4 + 3 + 2)


def _read_reference_csv(path: Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Header, times (m,) and positions (m, n) of a reference CSV, streamed row by row.

    The file's kind and size are checked before it is opened
    (:data:`genfuzz.limits.CSV_MB`), the row count while it is read
    (:data:`genfuzz.limits.CSV_ROWS`). A UTF-8 byte-order mark is accepted.
    """
    import csv

    from . import limits
    from ._files import not_utf8, open_text

    max_rows = int(limits.CSV_ROWS.value())
    header: list[str] | None = None
    data = array.array("d")  # row-major values, 8 bytes each
    rows = 0
    lines: list[int] = []
    budget = limits.RUN_MB.value() * 1e6  # [bytes]
    try:
        with open_text(path, limits.CSV_MB, ReferenceFileError) as fh:
            for line, row in enumerate(csv.reader(fh), start=1):
                if not row or not any(c.strip() for c in row):
                    continue
                if header is None:
                    header = [c.strip() for c in row]
                    if len(header) < 2 or header[0] != "t":
                        shown = ",".join(header)
                        shown = shown if len(shown) <= 60 else shown[:57] + "..."
                        raise ReferenceFileError(
                            path,
                            f"header must be 't' then one column per joint, got {shown!r}",
                        )
                    continue
                if rows >= max_rows:
                    raise ReferenceFileError(
                        path, f"more than {max_rows} rows: over the {limits.CSV_ROWS.hint()}"
                    )
                if (rows + 1) * len(header) * _BYTES_PER_CELL > budget:
                    raise ReferenceFileError(
                        path,
                        f"{rows + 1} rows × {len(header)} columns would take "
                        f"{(rows + 1) * len(header) * _BYTES_PER_CELL / 1e6:.4g} MB to "
                        f"interpolate, over the {limits.RUN_MB.hint()}",
                    )
                data.extend(_csv_row(path, line, row, header))
                rows += 1
                lines.append(line)
    except UnicodeDecodeError:
        raise not_utf8(path, limits.CSV_MB, ReferenceFileError) from None
    except csv.Error as exc:
        raise ReferenceFileError(path, f"not a CSV file ({exc})") from None
    except OSError as exc:
        raise ReferenceFileError(path, f"cannot read: {exc.strerror}") from None
    if header is None:
        raise ReferenceFileError(path, "file is empty")
    if rows < 2:
        raise ReferenceFileError(path, "needs at least two rows of samples")
    arr = np.frombuffer(data, dtype=float).reshape(rows, len(header))
    t = arr[:, 0]
    steps = np.diff(t)
    if np.any(steps <= 0):
        line = lines[int(np.flatnonzero(steps <= 0)[0]) + 1]
        raise ReferenceFileError(path, f"time is not strictly increasing at row {line}")
    return header[1:], t, arr[:, 1:]


def _csv_row(path: Path, line: int, row: list[str], header: list[str]) -> list[float]:
    if len(row) != len(header):
        raise ReferenceFileError(
            path, f"row {line} has {len(row)} columns, the header has {len(header)}"
        )
    for cell in row:
        if not _checks.NUMBER.fullmatch(cell):
            raise ReferenceFileError(path, f"row {line} holds a value that is not a number")
    values = [float(c) for c in row]
    if not all(math.isfinite(v) for v in values):
        bad = header[next(i for i, v in enumerate(values) if not math.isfinite(v))]
        raise ReferenceFileError(path, f"row {line}, column {bad!r} is not finite")
    return values
