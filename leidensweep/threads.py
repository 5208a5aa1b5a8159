"""BLAS thread policy: one BLAS thread per solving process unless the user says otherwise.

Why: the solver's dense LU and matrix products are small (a few hundred to a few thousand
unknowns), where OpenBLAS threads gain little alone and lose a lot when they compete with
each other and with the pool workers of a sweep (measured on 2 cores: up to 6x slower,
docs/benchmarks.md).  So every solve (:func:`pinned`, entered by :func:`leidensweep.solve`)
and every pool or dask worker (:func:`pin_process`) runs its BLAS on `blas_threads()`
threads.

Override with the environment variable ``LEIDENSWEEP_BLAS_THREADS``: a positive integer,
or ``0`` to leave the BLAS libraries at their own default (all cores).  The CLI's
``--blas-threads`` option sets the same variable, so pool workers inherit it.
"""

from __future__ import annotations

import contextlib
import os
from functools import lru_cache

from .errors import ParameterError

ENV = "LEIDENSWEEP_BLAS_THREADS"
DEFAULT = 1


def max_threads() -> int:
    """The most BLAS threads a process may ask for: the cores it may run on (more only
    oversubscribe them: 1000 threads on 2 cores ran 150x slower)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def check_threads(n, name: str = ENV) -> int:
    """Refuse a thread count outside 0..cores (0: the BLAS library's default)."""
    top = max_threads()
    if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= top:
        raise ParameterError(name, n, f"an integer 0..{top} (the cores available; 0: the BLAS library's default)")
    return n


def blas_threads() -> int | None:
    """BLAS threads per process (None: the libraries' own default)."""
    raw = os.environ.get(ENV, "").strip()
    if raw == "":
        return DEFAULT
    try:
        n = int(raw)
    except ValueError:
        raise ParameterError(ENV, raw, f"an integer 0..{max_threads()} (0: the BLAS library's default)") from None
    return None if check_threads(n) == 0 else n


@lru_cache(maxsize=1)
def _controller():
    # Built once (it scans the loaded shared libraries, ~1 ms); entering a limit on it
    # afterwards costs ~10 us, negligible against a solve.  scipy.linalg is imported first
    # so that its own OpenBLAS is among the libraries found.
    import scipy.linalg  # noqa: F401
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


@contextlib.contextmanager
def pinned():
    """Run the body with BLAS limited to :func:`blas_threads` threads (then restore)."""
    n = blas_threads()
    if n is None:
        yield
        return
    with _controller().limit(limits=n, user_api="blas"):
        yield


def pin_process() -> None:
    """Limit BLAS threads for the rest of this process (pool and dask workers)."""
    n = blas_threads()
    if n is not None:
        _controller().limit(limits=n, user_api="blas")


def current() -> list[int]:
    """Thread counts of the loaded BLAS libraries (benchmarks report them)."""
    return [int(i["num_threads"]) for i in _controller().info() if i.get("user_api") == "blas"]
