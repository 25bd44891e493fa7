"""Where cells run: one background thread, a local process pool, or a Dask cluster.

Each backend is a :class:`concurrent.futures.Executor` (Dask through ``Client.get_executor``), so
the runner drives all three with the same code and the numbers cannot depend on the choice.
Dask is an optional extra (``pip install probdet[distributed]``), imported only when asked for.
On a cluster, the results directory must be on a file system every worker sees: tasks pass
paths, not data.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass

from probdet.errors import InputError

__all__ = ["Backend", "open_backend", "default_jobs"]


def default_jobs() -> int:
    """All cores (``os.cpu_count()``), at least one."""
    return max(1, os.cpu_count() or 1)


@dataclass(frozen=True, slots=True)
class Backend:
    """An open executor and how many tasks it runs at once."""

    executor: Executor
    slots: int  # tasks that run at the same time
    description: str  # for summaries: "1 process", "2 processes", "dask local (2 workers)", ...


@contextmanager
def open_backend(*, jobs: int | None = None, scheduler: str | None = None) -> Iterator[Backend]:
    """Open the executor for ``jobs`` local processes, or for a Dask scheduler.

    Parameters
    ----------
    jobs : int, optional
        Local worker processes (default: all cores); with ``scheduler="local"``, the workers of
        the local Dask cluster. ``jobs=1`` runs in one background thread of this process.
    scheduler : str, optional
        ``"local"`` starts a local Dask cluster; any other value is a scheduler address
        (``tcp://host:8786``) whose workers are used as they are.
    """
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise InputError(f"must be a positive integer, got {jobs!r}", where="option '--jobs'")
    n = jobs or default_jobs()
    if scheduler is None:
        if n == 1:
            import cv2

            threads = cv2.getNumThreads()  # the cells set one OpenCV thread; give this process its own back
            try:
                with ThreadPoolExecutor(max_workers=1, thread_name_prefix="probdet-cell") as ex:
                    yield Backend(ex, 1, "1 process")
            finally:
                cv2.setNumThreads(threads)
            return
        ctx = multiprocessing.get_context("spawn")  # no fork of a threaded parent; workers start clean
        ex = ProcessPoolExecutor(max_workers=n, mp_context=ctx)
        try:
            yield Backend(ex, n, f"{n} processes")
        finally:
            ex.shutdown(wait=True, cancel_futures=True)
        return
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise InputError(
            "needs Dask: pip install 'probdet[distributed]' (or pip install 'dask[distributed]')",
            where="option '--scheduler'",
        ) from None
    cluster = None
    try:
        if scheduler == "local":
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout="20s")
            except OSError as exc:
                raise InputError(
                    f"cannot reach the Dask scheduler {scheduler!r}: {exc}", where="option '--scheduler'"
                ) from None
        try:
            slots = max(1, sum(client.nthreads().values()))
            label = f"dask local ({n} workers)" if cluster is not None else f"dask {scheduler} ({slots} threads)"
            ex = client.get_executor(pure=False)
            try:
                yield Backend(ex, slots, label)
            finally:
                ex.shutdown(wait=False)
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()
