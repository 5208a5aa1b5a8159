"""The one executor abstraction: a `concurrent.futures.Executor` for local or cluster runs.

`executor("process", workers=N)` is a `ProcessPoolExecutor`; `executor("dask",
scheduler=ADDRESS)` connects a dask.distributed Client (or starts a `LocalCluster` on
loopback when no address is given) and hands back its `concurrent.futures`-compatible
executor.  Sweep code only ever calls `submit` and `concurrent.futures.as_completed`.

Process hygiene (pool workers):

* every worker pins its BLAS threads (:func:`leidensweep.threads.pin_process`), so N
  workers use N cores, not N x cores;
* workers ignore SIGINT: Ctrl-C reaches the whole process group, and only the main
  process handles it (no worker tracebacks);
* workers die with their parent: the kernel sends them SIGKILL when the main process
  dies (Linux ``PR_SET_PDEATHSIG``), and a watchdog thread checks the parent every second
  where that is not available;
* leaving the context on an exception (an interrupt, a failed write) terminates the
  workers at once instead of waiting for their running chunk.
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib
import os
import signal
import threading
from concurrent.futures import ProcessPoolExecutor

from .errors import ParameterError
from .threads import pin_process

KINDS = ("process", "dask")
#: Seconds to wait for a dask scheduler before giving up with one line
#: (environment LEIDENSWEEP_CONNECT_TIMEOUT_S overrides it).
CONNECT_TIMEOUT_S = 10.0


def check_workers(workers: int | None) -> int | None:
    """Refuse a worker count below 1 (None: the default); the one check of `--workers`."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ParameterError("workers", workers, "an integer >= 1")
    return workers


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _die_with_parent(parent: int) -> None:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)

    def watch():
        while True:
            threading.Event().wait(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="leidensweep-parent-watch", daemon=True).start()


#: What a worker imports before its first task, so that it starts warm under any start
#: method: a forked worker inherits these from its parent, a `spawn` or `forkserver` worker
#: would otherwise pay the imports inside its first chunk (docs/configs.md gives the cost).
WARM_MODULES = ("leidensweep.models.registry", "leidensweep.store")


def _worker_init(parent: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent(parent)
    pin_process()
    for m in WARM_MODULES:
        importlib.import_module(m)


def _terminate(pool: ProcessPoolExecutor) -> None:
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.kill()
    for p in procs:
        p.join(timeout=5)


def _connect(scheduler: str):
    from distributed import Client
    from distributed.comm.addressing import parse_address, parse_host_port

    try:  # refuse a malformed address here, before a Client starts threads that fail later
        parse_host_port(parse_address(scheduler)[1])
    except (ValueError, TypeError) as e:
        raise ParameterError("scheduler", scheduler, "the address of a reachable dask scheduler, e.g."
                             " tcp://HOST:8786", hint=str(e).splitlines()[0][:160]) from None
    try:
        timeout = float(os.environ.get("LEIDENSWEEP_CONNECT_TIMEOUT_S", CONNECT_TIMEOUT_S))
        return Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError, TypeError) as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ParameterError("scheduler", scheduler,
                             "the address of a reachable dask scheduler, e.g. tcp://HOST:8786",
                             hint=msg[:160]) from None


@contextlib.contextmanager
def executor(kind: str = "process", workers: int | None = None, scheduler: str | None = None):
    """Context manager yielding a concurrent.futures.Executor."""
    if kind not in KINDS:
        raise ParameterError("executor", kind, "one of " + ", ".join(KINDS))
    workers = check_workers(workers) or default_workers()
    if kind == "process":
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init,
                                   initargs=(os.getpid(),))
        try:
            yield pool
        except BaseException:
            _terminate(pool)
            raise
        pool.shutdown(wait=True)
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - the `dask` extra is not installed
        raise ParameterError("executor", kind, "process (install leidensweep[dask] for dask)") from None
    cluster = None
    if scheduler:
        client = _connect(scheduler)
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
