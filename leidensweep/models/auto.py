"""`model = "auto"`: the cheapest rung of the ladder whose *measured* error meets a tolerance.

The errors come from the benchmark (scripts/bench_models.py writes
leidensweep/data/ladder.json): for each rung (rigid, hertz, halfspace with each preset) the
relative error max(|h_center/ref - 1|, |h_neck/ref - 1|) against a refine-4 halfspace
solve, on a log grid of lambda over [1e-12, 1e6], and its median cost.  At a lambda between
grid points the error is taken as the larger of its two neighbours (conservative); outside
the grid the end value is used.  Rungs are tried from the cheapest measured cost up.
If no rung meets the tolerance, the most accurate one is used and the choice says so.
"""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources

import numpy as np

from ..settings import presets_digest


@lru_cache(maxsize=1)
def table() -> dict:
    with resources.files("leidensweep").joinpath("data/ladder.json").open() as fh:
        return json.load(fh)


def stale() -> bool:
    """True when the shipped table was measured with other preset definitions than these
    (its errors then say nothing about the presets in use: re-run scripts/bench_models.py)."""
    return table().get("presets_digest") != presets_digest()


def measured_error(rung: str, lam: float) -> float:
    t = table()
    lams = np.asarray(t["lam"])
    err = np.asarray(t["error"][rung])
    if lam <= lams[0]:
        return float(err[0])
    if lam >= lams[-1]:
        return float(err[-1])
    i = int(np.searchsorted(lams, lam))
    return float(max(err[i - 1], err[i]))


def choose(lam: float, accuracy: float) -> tuple[str, float, str]:
    """(rung, its measured error at lam, a note) for the requested relative accuracy."""
    t = table()
    warn = "; measured with other presets (stale ladder table)" if stale() else ""
    rungs = sorted(t["error"], key=lambda k: float(np.median(t["cost_s"][k])))
    for k in rungs:
        e = measured_error(k, lam)
        if e <= accuracy:
            return k, e, f"auto: {k} (measured error {e:.1e} <= {accuracy:g}{warn})"
    best = min(rungs, key=lambda k: measured_error(k, lam))
    e = measured_error(best, lam)
    return best, e, (f"auto: no rung reaches {accuracy:g} here; using the most accurate, {best}"
                     f" (measured error {e:.1e}{warn})")
