"""Where independent runs execute: one small interface, four engines.

:class:`Executor` is all a comparison or a study needs: :meth:`~Executor.as_completed`
runs a picklable top-level function over picklable jobs and yields
``(job index, result)`` as each finishes; :meth:`~Executor.map` collects them
in job order. Results never depend on the executor.

- :class:`SerialExecutor`: one job after the other, in this process;
- :class:`LocalProcessExecutor`: a pool of processes on this machine
  (``concurrent.futures``; what ``genfuzz compare`` uses);
- :class:`DaskExecutor`: a ``dask.distributed`` cluster, either a
  ``LocalCluster`` it starts (processes, one thread each) or one that already
  runs (``tcp://HOST:PORT``). A worker that dies mid-job has its job run again
  elsewhere (Dask's ``allowed-failures``), and a job that raises is retried
  ``retries`` times.

:func:`make_executor` turns a ``--scheduler`` value into one of them.
"""

from __future__ import annotations

import abc
import logging
import os
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from types import TracebackType
from typing import Any, TypeVar

from ..exceptions import ClusterError, ConfigError

J = TypeVar("J")
R = TypeVar("R")

#: Called as each job finishes: (job index, job, result).
Done = Callable[[int, J, R], None]

#: ``--scheduler`` values besides ``tcp://HOST:PORT``.
SCHEDULERS = ("local", "processes", "serial")


class Executor(abc.ABC):
    """Runs a function over jobs; usable as a context manager (``close`` on exit)."""

    #: Short description for messages and reports (e.g. ``"dask tcp://…, 2 workers"``).
    description: str = ""

    @abc.abstractmethod
    def as_completed(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[tuple[int, R]]:
        """Yield ``(index, fn(jobs[index]))`` as each job finishes, in any order.

        Closing the iterator early (``break``, an exception, Ctrl-C) cancels
        the jobs not yet finished.
        """

    @property
    def workers(self) -> int:
        """Number of jobs that run at once."""
        return 1

    def map(
        self, fn: Callable[[J], R], jobs: Sequence[J], done: Done[J, R] | None = None
    ) -> list[R]:
        """Results of ``fn`` over ``jobs`` in job order, calling ``done`` as each finishes."""
        results: dict[int, R] = {}
        for i, result in self.as_completed(fn, jobs):
            results[i] = result
            if done is not None:
                done(i, jobs[i], result)
        return [results[i] for i in range(len(jobs))]

    def close(self) -> None:
        """Release what the executor holds (processes, a cluster connection)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


class SerialExecutor(Executor):
    """One job after the other, in this process."""

    description = "serial"

    def as_completed(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[tuple[int, R]]:
        """``(i, fn(job))`` in job order."""
        for i, job in enumerate(jobs):
            yield i, fn(job)


class LocalProcessExecutor(Executor):
    """Jobs in a pool of worker processes on this machine (``concurrent.futures``).

    Args:
        workers: Number of processes; ``os.cpu_count()`` if None.

    Raises:
        ConfigError: ``workers`` is not a positive integer.

    """

    def __init__(self, workers: int | None = None) -> None:
        self._workers = _worker_count(workers)
        self.description = f"{self._workers} local processes"

    @property
    def workers(self) -> int:
        """Number of processes."""
        return self._workers

    def as_completed(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[tuple[int, R]]:
        """As each job finishes; the first failure is raised (the others are cancelled)."""
        from .._process import die_with_parent

        pool = ProcessPoolExecutor(  # workers end with this process, however it ends
            max_workers=min(self._workers, max(len(jobs), 1)),
            initializer=die_with_parent,
            initargs=(os.getpid(),),
        )
        try:
            pending: dict[Future[R], int] = {pool.submit(fn, job): i for i, job in enumerate(jobs)}
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    yield pending.pop(future), future.result()
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()


class DaskExecutor(Executor):
    """Jobs on a ``dask.distributed`` cluster.

    Args:
        address: ``"local"`` to start a ``LocalCluster`` on this machine
            (processes, one thread each), or a scheduler address
            (``tcp://HOST:PORT``) to join a cluster that already runs.
        workers: Worker processes of the local cluster; ``os.cpu_count()`` if
            None (ignored when joining a cluster).
        retries: Times a job that raised is run again before its error counts.
        timeout: Seconds any wait on the scheduler may last (connecting, its
            handshake, its silence while jobs run);
            ``genfuzz._network.network_timeout`` if None.

    Only plain data travels: the function is pickled by reference (its module
    must be importable on the workers, i.e. genfuzz installed there) and the
    jobs are frozen dataclasses of strings and numbers.

    Raises:
        ConfigError: ``workers`` is not a positive integer (or over its
            limit), or ``address`` is malformed.
        ClusterError: dask.distributed is missing, or the scheduler does not answer.

    """

    def __init__(
        self,
        address: str = "local",
        workers: int | None = None,
        *,
        retries: int = 2,
        timeout: float | None = None,
    ) -> None:
        from .._network import LOOPBACK, dask_timeouts, loopback_address, network_timeout

        target = None if address == "local" else _scheduler_address(address)
        n = _worker_count(workers) if target is None else 0
        try:
            import dask
            from distributed import Client, LocalCluster
        except ImportError:  # pragma: no cover - the extra is part of [test]
            raise ClusterError(
                "dask.distributed not found, try: pip install 'genfuzz[study]'"
            ) from None
        quiet_dask_logs()
        self.timeout = network_timeout() if timeout is None else timeout
        self.address = address
        self.retries = retries
        self._cluster: Any = None
        self._config = dask.config.set(dask_timeouts(self.timeout))
        if target is None:
            with _sigint_ignored():  # the workers inherit it: Ctrl-C is the client's to handle
                self._cluster = LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    host=LOOPBACK,  # scheduler, nannies and workers: loopback only
                    dashboard_address=loopback_address(0),  # a free port, loopback only
                    worker_dashboard_address=None,
                    silence_logs=logging.CRITICAL,  # a task's failure is genfuzz's one line
                )
            self.client = Client(self._cluster, timeout=self.timeout)
            self.description = f"dask LocalCluster, {n} workers × 1 thread"
        else:
            from .._network import probe_scheduler

            probe_scheduler(target, self.timeout)
            try:
                self.client = Client(str(target), timeout=self.timeout)
            except (OSError, TimeoutError) as exc:
                raise ClusterError(
                    f"cannot reach the Dask scheduler at {target}: {_reason(exc)}"
                ) from None
            self.description = f"dask {target}, {self.workers} workers"

    @property
    def workers(self) -> int:
        """Threads the cluster offers now (at least 1)."""
        try:
            info = self.client.scheduler_info()
        except Exception:  # a lost scheduler: nothing runs at once
            return 1
        return max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))

    def as_completed(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[tuple[int, R]]:
        """As each job finishes on the cluster.

        Raises:
            ClusterError: The scheduler was lost, or a job failed on every
                worker it was given to (e.g. each one was killed running it).

        """
        from distributed import wait

        futures: dict[Any, int] = {}
        try:
            for i, job in enumerate(jobs):
                future = self.client.submit(fn, job, pure=False, retries=self.retries)
                futures[future] = i
            while futures:
                try:
                    done = wait(
                        list(futures), timeout=self.timeout, return_when="FIRST_COMPLETED"
                    ).done
                except TimeoutError:  # nothing finished for a whole timeout
                    done = set()
                except Exception as exc:  # the futures were cancelled: the scheduler is gone
                    raise self._failure(exc) from None
                if not done:
                    self._check_alive()  # is the scheduler still there, with workers?
                    continue
                for future in done:
                    i = futures.pop(future)
                    try:
                        result = future.result(timeout=self.timeout)
                    except Exception as exc:
                        raise self._failure(exc) from None
                    yield i, result
        finally:
            if futures:
                try:
                    self.client.cancel(list(futures), force=True)
                except Exception:  # the scheduler may be gone already
                    pass

    def _check_alive(self) -> None:
        """The scheduler answers within the timeout and has workers, else ClusterError."""
        try:
            identity = self.client.sync(
                self.client.scheduler.identity, callback_timeout=self.timeout
            )
        except Exception as exc:
            raise ClusterError(
                f"lost the Dask scheduler at {self.where}: no answer within {self.timeout:g} s "
                f"({_reason(exc)})"
            ) from None
        if isinstance(identity, dict) and not identity.get("workers"):
            raise ClusterError(
                f"the Dask scheduler at {self.where} has no workers (none for "
                f"{self.timeout:g} s); start some (dask worker {self.where})"
            )

    def _failure(self, exc: Exception) -> Exception:
        from distributed import KilledWorker

        if isinstance(exc, KilledWorker):
            return ClusterError(f"a job was running on each worker that died: {exc}")
        if self.client.status != "running" or type(exc).__name__ in (
            "CancelledError",
            "FutureCancelledError",
            "FuturesCancelledError",
            "CommClosedError",
        ):
            return ClusterError(f"lost the Dask scheduler at {self.where}: {_reason(exc)}")
        return exc

    @property
    def where(self) -> str:
        """The scheduler's address."""
        return self._cluster.scheduler_address if self._cluster is not None else self.address

    def close(self) -> None:
        """Disconnect; stop the local cluster if this executor started it."""
        try:
            self.client.close(timeout=10)
        except Exception:  # closing a lost connection
            pass
        if self._cluster is not None:
            try:
                self._cluster.close(timeout=20)
            except Exception:
                pass
            self._cluster = None
        self._config.__exit__(None, None, None)


def make_executor(scheduler: str = "local", workers: int | None = None) -> Executor:
    """The executor of a ``--scheduler`` value.

    Args:
        scheduler: ``"local"`` (a Dask ``LocalCluster``), ``"processes"`` (a
            process pool without Dask), ``"serial"`` (this process), or
            ``tcp://HOST:PORT`` (a running Dask scheduler).
        workers: Worker processes for ``local`` and ``processes``.

    Raises:
        ConfigError: An unknown value.
        ClusterError: The scheduler does not answer.

    """
    check_scheduler(scheduler)
    if scheduler == "serial":
        return SerialExecutor()
    if scheduler == "processes":
        return LocalProcessExecutor(workers)
    return DaskExecutor(scheduler, workers)


def check_scheduler(scheduler: str) -> None:
    """Refuse, before anything runs or connects, a ``--scheduler`` value that cannot work.

    Raises:
        ConfigError: An unknown value or a malformed address
            (``genfuzz._network.parse_scheduler``).

    """
    if scheduler in SCHEDULERS:
        return
    if "://" in scheduler:
        _scheduler_address(scheduler)
        return
    raise ConfigError(
        "--scheduler",
        scheduler,
        "",
        message=f"--scheduler: unknown value {scheduler!r}; give local, processes, serial "
        "or tcp://HOST:PORT",
    )


@contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while processes are started, so that they inherit it ignored.

    A terminal's Ctrl-C reaches the whole process group: the client stops the
    study and then the cluster; workers that took the signal themselves would
    die first, each printing a traceback.
    """
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: nothing to change
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _worker_count(workers: int | None) -> int:
    from .. import limits

    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError("workers", workers, "must be a positive integer")
    limits.check_count(limits.WORKERS, workers, "--workers", f"--workers: {workers} workers exceed")
    return workers


def _scheduler_address(address: str) -> Any:
    from .._network import parse_scheduler

    return parse_scheduler(address)


def quiet_dask_logs() -> None:
    """Dask's own log lines off (a lost connection's or a failed task's traceback).

    genfuzz says what happened in one line. Called before any cluster starts,
    so that nothing of Dask's logging reaches the terminal.
    """
    try:
        import distributed  # noqa: F401 - its logging configuration first, then ours over it
    except ImportError:  # pragma: no cover - the serial and process executors need no Dask
        return
    names = [n for n in logging.root.manager.loggerDict if n.startswith(("distributed", "tornado"))]
    for name in ["distributed", "distributed.client", "tornado", "asyncio", *names]:
        logging.getLogger(name).setLevel(logging.CRITICAL)


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text
