"""Progress displays on stderr: a bar per run, one display for a set of jobs."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, TextIO


class ProgressBar:
    """A one-line progress bar on a terminal (nothing when not a terminal)."""

    def __init__(self, stream: TextIO, width: int = 30) -> None:
        self.stream = stream
        self.width = width
        self.tty = stream.isatty()

    def __call__(self, label: str) -> Callable[[float], None]:
        start = time.perf_counter()

        def update(fraction: float) -> None:
            if not self.tty:
                return
            done = int(self.width * fraction)
            bar = "#" * done + "." * (self.width - done)
            elapsed = time.perf_counter() - start
            self.stream.write(f"\r{label:>14} [{bar}] {100 * fraction:5.1f}% {elapsed:6.1f} s")
            if fraction >= 1.0:
                self.stream.write("\n")
            self.stream.flush()

        return update


class JobProgress:
    """One progress display for a set of jobs: a bar on a terminal, else a line per job."""

    def __init__(self, stream: TextIO, total: int, width: int = 30) -> None:
        self.stream = stream
        self.total = total
        self.width = width
        self.count = 0
        self.tty = stream.isatty()
        self.start = time.perf_counter()

    def __call__(self, index: int, job: Any, row: dict) -> None:
        self.count += 1
        what = f"{row['robot']} {row['scenario']} {row['controller']}"
        elapsed = time.perf_counter() - self.start
        if self.tty:
            done = int(self.width * self.count / self.total)
            bar = "#" * done + "." * (self.width - done)
            self.stream.write(
                f"\r[{bar}] {self.count}/{self.total} {elapsed:6.1f} s  {what:<40.40}"
            )
            if self.count == self.total:
                self.stream.write("\n")
        else:
            self.stream.write(f"[{self.count}/{self.total}] {what} ({row['wall_s']:.1f} s)\n")
        self.stream.flush()
