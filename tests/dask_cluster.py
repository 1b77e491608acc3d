"""A real dask.distributed cluster on 127.0.0.1 for the tests: a scheduler and workers.

Each is a subprocess (``python -m distributed.cli.dask_scheduler`` /
``dask_worker``, the ``dask scheduler`` / ``dask worker`` commands) in its
own process group, on a random free port, one thread per worker, so a test
can kill one worker (and its nanny) outright. Everything is stopped on exit.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.conftest import ROOT


def env() -> dict[str, str]:
    """The environment of the cluster and of the CLI: this checkout first on the path."""
    return {
        **os.environ,
        "PYTHONPATH": str(ROOT),
        "MPLBACKEND": "Agg",
    }


class Cluster:
    """A scheduler and named workers; use as a context manager.

    Args:
        folder: Where the scheduler file and the logs go.
        workers: Names of the workers to start.
        timeout: Seconds to wait for the scheduler and for the workers [s].

    """

    def __init__(self, folder: Path, workers: tuple[str, ...] = ("w1", "w2"), timeout: float = 90):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.timeout = timeout
        self.scheduler_file = self.folder / "scheduler.json"
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        try:
            self._boot(workers)
        except BaseException:
            self.close()
            raise

    def _boot(self, workers: tuple[str, ...]) -> None:
        self._start(
            "scheduler",
            [
                "distributed.cli.dask_scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(self.scheduler_file),
            ],
        )
        deadline = time.monotonic() + self.timeout
        while not self.scheduler_file.exists():
            self._alive("scheduler")
            if time.monotonic() > deadline:
                raise TimeoutError("the dask scheduler did not start")
            time.sleep(0.2)
        time.sleep(0.2)  # the file is written whole, but give it a moment
        self.address = json.loads(self.scheduler_file.read_text())["address"]
        for name in workers:
            self.start_worker(name)
        self.wait_for_workers(len(workers))

    def _start(self, name: str, args: list[str]) -> None:
        log = open(self.folder / f"{name}.log", "wb")
        self.procs[name] = subprocess.Popen(
            [sys.executable, "-m", *args],
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env(),
            start_new_session=True,  # a process group of its own: killed as one
        )

    def _alive(self, name: str) -> None:
        code = self.procs[name].poll()
        if code is not None:
            log = (self.folder / f"{name}.log").read_text(errors="replace")[-2000:]
            raise RuntimeError(f"dask {name} exited with {code}:\n{log}")

    def start_worker(self, name: str) -> None:
        """Start worker ``name`` (1 thread, with a nanny, no memory management)."""
        self._start(
            name,
            [
                "distributed.cli.dask_worker",
                "--scheduler-file",
                str(self.scheduler_file),
                "--nthreads",
                "1",
                "--nworkers",
                "1",
                "--name",
                name,
                "--memory-limit",
                "0",
                "--no-dashboard",
                "--death-timeout",
                "60",
            ],
        )

    def workers(self) -> int:
        """Workers the scheduler knows now."""
        from distributed import Client

        with Client(self.address, timeout=10) as client:
            return len(client.scheduler_info()["workers"])

    def wait_for_workers(self, n: int) -> None:
        """Wait until the scheduler has ``n`` workers."""
        deadline = time.monotonic() + self.timeout
        while self.workers() < n:
            for name in self.procs:
                self._alive(name)
            if time.monotonic() > deadline:
                raise TimeoutError(f"fewer than {n} dask workers after {self.timeout} s")
            time.sleep(0.3)

    def kill(self, name: str) -> None:
        """SIGKILL ``name``'s process group (a worker and its nanny, or the scheduler)."""
        proc = self.procs.pop(name)
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(timeout=30)

    def close(self) -> None:
        """Stop every process: workers first, then the scheduler."""
        for name in sorted(self.procs, key=lambda n: n == "scheduler"):
            proc = self.procs[name]
            try:
                os.killpg(proc.pid, signal.SIGTERM)
                proc.wait(timeout=15)
            except ProcessLookupError:
                pass
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=15)
        self.procs.clear()

    def __enter__(self) -> Cluster:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
