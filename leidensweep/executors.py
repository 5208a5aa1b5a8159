"""The one executor abstraction: a `concurrent.futures.Executor` for local or cluster runs.

`executor("process", workers=N)` is a `ProcessPoolExecutor`; `executor("dask",
scheduler=ADDRESS)` connects a dask.distributed Client (or starts a `LocalCluster` on
loopback when no address is given) and hands back its `concurrent.futures`-compatible
executor.  Sweep code only ever calls `submit` and `concurrent.futures.as_completed`.
"""

from __future__ import annotations

import contextlib
import os
from concurrent.futures import ProcessPoolExecutor

from .errors import ParameterError

KINDS = ("process", "dask")


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@contextlib.contextmanager
def executor(kind: str = "process", workers: int | None = None, scheduler: str | None = None):
    """Context manager yielding a concurrent.futures.Executor."""
    if kind not in KINDS:
        raise ParameterError("executor", kind, "one of " + ", ".join(KINDS))
    workers = workers or default_workers()
    if workers < 1:
        raise ParameterError("workers", workers, ">= 1")
    if kind == "process":
        pool = ProcessPoolExecutor(max_workers=workers)
        try:
            yield pool
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - dask is a declared dependency
        raise ParameterError("executor", kind, "process (install dask[distributed] for dask)") from None
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    try:
        yield client.get_executor()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
