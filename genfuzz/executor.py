"""Where the independent runs of a comparison execute: one small interface.

:class:`Executor` is all :func:`genfuzz.compare.compare` needs: ``map`` a
picklable top-level function over picklable jobs and return the results in
job order, calling ``done`` as each finishes (for the one progress display).
:class:`SerialExecutor` runs them here, :class:`LocalProcessExecutor` on all
cores of this machine; a cluster engine can take over by implementing the
same method. Results never depend on the executor.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Protocol, TypeVar

from .exceptions import ConfigError

J = TypeVar("J")
R = TypeVar("R")

#: Called as each job finishes: (job index, job, result).
Done = Callable[[int, J, R], None]


class Executor(Protocol):
    """Runs ``fn`` over ``jobs``; returns the results in job order."""

    def map(
        self, fn: Callable[[J], R], jobs: Sequence[J], done: Done[J, R] | None = None
    ) -> list[R]: ...


class SerialExecutor:
    """One job after the other, in this process."""

    def map(
        self, fn: Callable[[J], R], jobs: Sequence[J], done: Done[J, R] | None = None
    ) -> list[R]:
        """``[fn(job) for job in jobs]``, calling ``done`` after each."""
        results: list[R] = []
        for i, job in enumerate(jobs):
            results.append(fn(job))
            if done is not None:
                done(i, job, results[-1])
        return results


class LocalProcessExecutor:
    """Jobs in a pool of worker processes (``concurrent.futures``).

    Args:
        workers: Number of processes; ``os.cpu_count()`` if None.

    Raises:
        ConfigError: ``workers`` is not a positive integer.

    """

    def __init__(self, workers: int | None = None) -> None:
        if workers is None:
            workers = os.cpu_count() or 1
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ConfigError("workers", workers, "must be a positive integer")
        self.workers = workers

    def map(
        self, fn: Callable[[J], R], jobs: Sequence[J], done: Done[J, R] | None = None
    ) -> list[R]:
        """Results of ``fn`` over ``jobs`` in job order; the first failure is raised."""
        results: dict[int, R] = {}
        from ._process import die_with_parent

        pool = ProcessPoolExecutor(  # workers end with this process, however it ends
            max_workers=min(self.workers, max(len(jobs), 1)),
            initializer=die_with_parent,
            initargs=(os.getpid(),),
        )
        try:
            pending: dict[Future[R], int] = {pool.submit(fn, job): i for i, job in enumerate(jobs)}
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    i = pending.pop(future)
                    results[i] = future.result()
                    if done is not None:
                        done(i, jobs[i], results[i])
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
        return [results[i] for i in range(len(jobs))]
