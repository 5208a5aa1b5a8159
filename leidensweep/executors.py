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


#: Workers per available core a run may start (more only queue on the same cores).
MAX_WORKERS_PER_CORE = 4


def check_workers(workers: int | None) -> int | None:
    """Refuse a worker count outside 1..4 x cores (None: the default); the one check of
    `--workers` (100 workers for 8 chunks on 2 cores started 101 processes)."""
    top = MAX_WORKERS_PER_CORE * default_workers()
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= top):
        raise ParameterError("workers", workers, f"an integer 1..{top} ({MAX_WORKERS_PER_CORE} per available core)")
    return workers


ENV_TIMEOUT = "LEIDENSWEEP_CONNECT_TIMEOUT_S"


def connect_timeout() -> float:
    """Seconds to wait for a dask scheduler (and its first worker): the environment's
    LEIDENSWEEP_CONNECT_TIMEOUT_S, 0 < t <= 3600, else CONNECT_TIMEOUT_S."""
    raw = os.environ.get(ENV_TIMEOUT, "").strip()
    if not raw:
        return CONNECT_TIMEOUT_S
    try:
        t = float(raw)
    except ValueError:
        t = float("nan")
    if not (0 < t <= 3600):  # NaN and inf fail too
        raise ParameterError(ENV_TIMEOUT, raw, "seconds to wait for a dask scheduler, 0 < t <= 3600")
    return t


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


#: Set when a pool's workers were killed (an interrupt): see :func:`workers_killed`.
_KILLED = threading.Event()


def workers_killed() -> bool:
    """Whether this process killed a pool's workers.  Its interpreter exit may then hang:
    the pool's manager thread can be blocked reading a result a killed worker half wrote,
    on a pipe this process still holds open, and the exit joins that thread (seen once in
    ten interrupts on a loaded machine).  The CLI then leaves with os._exit after
    flushing; everything worth keeping (the checkpoints) is fsynced already."""
    return _KILLED.is_set()


def _terminate(pool: ProcessPoolExecutor) -> None:
    _KILLED.set()
    procs = list((getattr(pool, "_processes", None) or {}).values())
    # The queue feeding tasks to the workers is joined at interpreter exit; with its readers
    # killed, a pending put never drains and the exit hangs (seen on a loaded machine after
    # Ctrl-C): nothing it holds is wanted any more.
    for q in (getattr(pool, "_call_queue", None), getattr(pool, "_result_queue", None)):
        if q is not None and hasattr(q, "cancel_join_thread"):
            q.cancel_join_thread()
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
    timeout = connect_timeout()
    allowed = "the address of a reachable dask scheduler, e.g. tcp://HOST:8786"
    # The Client's own timeout covers the TCP connect, not a scheduler that accepts and never
    # answers the handshake: the connection runs in a thread with a hard deadline.
    box: dict = {}

    def connect():
        try:
            box["client"] = Client(scheduler, timeout=timeout)
        except BaseException as e:  # noqa: BLE001 - reported below, one line
            box["error"] = e

    th = threading.Thread(target=connect, name="leidensweep-dask-connect", daemon=True)
    th.start()
    grace = min(5.0, max(2.0, timeout))   # the handshake after the connect
    th.join(timeout + grace)
    if th.is_alive():
        raise ParameterError("scheduler", scheduler, allowed,
                             hint=f"it accepted the connection but did not answer within {timeout + grace:g} s")
    e = box.get("error")
    if e is not None:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ParameterError("scheduler", scheduler, allowed, hint=msg[:160]) from None
    client = box["client"]
    try:
        client.wait_for_workers(1, timeout=timeout)
    except Exception:  # noqa: BLE001 - dask raises TimeoutError or its own
        client.close()
        raise ParameterError("scheduler", scheduler, "a dask scheduler with at least one worker",
                             hint=f"no worker connected within {timeout:g} s") from None
    return client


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
    stop = threading.Event()
    threading.Thread(target=_watch_workers, args=(client, stop), name="leidensweep-dask-watch", daemon=True).start()
    try:
        yield client.get_executor()
    finally:
        stop.set()
        client.close()
        if cluster is not None:
            cluster.close()


def _watch_workers(client, stop: threading.Event, every_s: float = 30.0) -> None:
    """Say so (stderr) while the cluster has no worker: a run waits for one, not silently."""
    import sys

    while not stop.wait(every_s):
        try:
            n = len(client.scheduler_info().get("workers", {}))
        except Exception:  # noqa: BLE001 - the client is closing
            return
        if n == 0:
            print("leidensweep: notice: the dask cluster has no worker; the run waits for one"
                  " (Ctrl-C stops it, finished chunks are kept)", file=sys.stderr, flush=True)


class Terminated(KeyboardInterrupt):
    """SIGTERM, delivered as an interrupt so that the same clean-up runs."""


def _terminated(signum, frame):
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # one clean-up, however many signals
    raise Terminated()


@contextlib.contextmanager
def interruptible():
    """SIGTERM (kill, a batch scheduler) stops a command the way Ctrl-C does: workers killed,
    finished work kept, one line.  SIGINT too, even when the command was started with it
    ignored (a background job of a script, some CI runners): `kill -INT` is then the user's
    only interrupt, and a command that ignored it would finish and exit 0.  Outside the main
    thread (where signals cannot be set) it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _terminated)
    previous_int = signal.getsignal(signal.SIGINT)
    if previous_int is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
        signal.signal(signal.SIGINT, previous_int)

