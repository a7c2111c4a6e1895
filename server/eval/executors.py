"""Where evaluation work runs: in-process, a local process pool, or a Dask cluster.

Every executor maps one picklable function over work items and yields results as they
complete, in any order. The caller stores each result as it arrives (idempotently), so the
executor never needs to be reliable: a lost or repeated work item is resumed or ignored by
the next run, and results are identical whichever executor computed them (planners are
deterministic functions of the scenario and the config).
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Protocol, TypeVar

T = TypeVar("T")
R = TypeVar("R")


class ExecutorError(RuntimeError):
    """The executor could not run the work (cluster unreachable, worker pool broken...)."""


def one_thread_per_worker() -> None:
    """Workers already fill the cores: nested BLAS/OpenMP/torch threads only contend (and
    OpenMP spin-waits), which made a 2 ms network forward take ~40 ms."""
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


class Executor(Protocol):
    """Runs ``fn`` over items; results come back in completion order."""

    name: str

    def map_unordered(
        self, fn: Callable[[T], R], items: Iterable[T], should_stop: Callable[[], bool]
    ) -> Iterator[R]: ...

    def close(self) -> None:
        """Release processes or connections kept between calls."""


class InlineExecutor:
    """In the calling process, one item after the other (``--jobs 1``)."""

    name = "inline"

    def map_unordered(
        self, fn: Callable[[T], R], items: Iterable[T], should_stop: Callable[[], bool]
    ) -> Iterator[R]:
        for item in items:
            if should_stop():
                return
            yield fn(item)

    def close(self) -> None:
        pass


class LocalExecutor:
    """A pool of ``workers`` processes on this machine (the default).

    At most ``2 × workers`` items are in flight, so a cancel only waits for the items being
    computed, never for a long queue. Processes are forked where only one thread runs (the
    CLI, a user's script: fast, and no re-import of ``__main__``), and come from a
    ``forkserver`` with the planners preloaded where threads run (the API server), as forking
    a multi-threaded process can deadlock. They are kept from one call to the next (one per
    planner of an evaluation) until :meth:`close`, as starting them costs seconds.
    """

    name = "local"

    def __init__(self, workers: int, *, start_method: str | None = None) -> None:
        if workers < 1:
            msg = f"workers must be ≥ 1, got {workers}"
            raise ValueError(msg)
        self.workers = workers
        self.start_method = start_method
        self._pool: ProcessPoolExecutor | None = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def map_unordered(
        self, fn: Callable[[T], R], items: Iterable[T], should_stop: Callable[[], bool]
    ) -> Iterator[R]:
        from concurrent.futures.process import BrokenProcessPool

        if self._pool is None:
            method = self.start_method or (
                "fork" if threading.active_count() == 1 else "forkserver"
            )
            ctx = multiprocessing.get_context(method)
            if method == "forkserver":
                ctx.set_forkserver_preload(["server.eval.evaluate"])
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=ctx, initializer=one_thread_per_worker
            )
        pool = self._pool
        pending: set[Future[R]] = set()
        todo = iter(items)
        try:
            while True:
                while not should_stop() and len(pending) < 2 * self.workers:
                    item = next(todo, None)
                    if item is None:
                        break
                    pending.add(pool.submit(fn, item))
                if should_stop():
                    # Queued items never start; running ones finish and are still stored.
                    pending = {f for f in pending if not f.cancel()}
                if not pending:
                    return
                done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                for fut in done:
                    try:
                        yield fut.result()
                    except BrokenProcessPool as exc:
                        self._pool = None  # unusable: the next call starts a fresh one
                        pool.shutdown(wait=False, cancel_futures=True)
                        msg = f"a worker process died ({exc}); rerun to resume"
                        raise ExecutorError(msg) from exc
        finally:
            for fut in pending:  # the caller stopped early: what has not started never will
                fut.cancel()


class DaskExecutor:
    """A Dask distributed cluster at ``address`` (``tcp://host:8786``).

    Workers must be able to import ``server`` and read the same ``SIDEWALK_HOME`` arrays
    (a shared filesystem), and should run one thread each (``dask worker --nthreads 1``) for
    the reason given in :func:`one_thread_per_worker`. Dask reschedules the items of a worker
    that dies, so a killed worker costs time, not results.
    """

    name = "dask"

    def __init__(self, address: str, *, timeout_s: float = 10.0) -> None:
        if "://" not in address:
            msg = f"scheduler address must look like tcp://host:8786, got '{address}'"
            raise ValueError(msg)
        self.address = address
        self.timeout_s = timeout_s

    def map_unordered(
        self, fn: Callable[[T], R], items: Iterable[T], should_stop: Callable[[], bool]
    ) -> Iterator[R]:
        from distributed import Client, as_completed

        try:
            client = Client(self.address, timeout=self.timeout_s, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            msg = f"cannot reach the Dask scheduler at {self.address}: {exc}"
            raise ExecutorError(msg) from exc
        try:
            client.run(one_thread_per_worker)
            futures = client.map(fn, list(items), pure=False)
            try:
                with client.as_current():  # as_completed looks the client up
                    stream = as_completed(futures, with_results=True)
                for _fut, result in stream:
                    yield result
                    if should_stop():
                        return
            finally:
                client.cancel(futures)
        finally:
            client.close()

    def close(self) -> None:
        pass  # one client per call: nothing is kept


def make_executor(*, workers: int = 1, scheduler: str | None = None) -> Any:
    """Dask when ``scheduler`` is given, else a local pool of ``workers`` (inline for 1)."""
    if scheduler:
        return DaskExecutor(scheduler)
    if workers <= 1:
        return InlineExecutor()
    return LocalExecutor(workers)
