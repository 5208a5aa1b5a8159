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


@lru_cache(maxsize=1)
def finite_size_table() -> dict:
    with resources.files("leidensweep").joinpath("data/finite_size.json").open() as fh:
        return json.load(fh)


#: Below this l_H/R the measured map is not used directly: there the finite-size effect is
#: smaller than the corrected fem path's own error at small lambda (up to 1e-3 in h_center at
#: lambda 1e-8..1e-10 and l_H/R 0.02-0.05, docs/benchmarks_fem.md); each row is carried
#: down by the power law fitted through its entries at and above it (order ~2 at nu = 0.5,
#: ~1 at nu = 0.3).  Checked against the reference fem path: at lambda 1e-10, l_H/R 0.05
#: the law gives 7.3e-4 where the half-space model's measured error is 7.6e-4.
TRUSTED_LH_OVER_R = 0.2


@lru_cache(maxsize=1)
def _finite_size_laws():
    """Per (nu, lambda) row: (amplitude, order) of err = A (l_H/R)^p over the trusted columns."""
    t = finite_size_table()
    rat = np.asarray(t["lH_over_R"])
    err = np.asarray(t["error"], dtype=float)
    use = rat >= TRUSTED_LH_OVER_R
    laws = np.zeros(err.shape[:2] + (2,))
    for k in range(err.shape[0]):
        for i in range(err.shape[1]):
            y, x = err[k, i, use], rat[use]
            ok = np.isfinite(y) & (y > 0)
            p, lnA = np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)
            laws[k, i] = np.exp(lnA), float(np.clip(p, 1.0, 2.5))
    return np.asarray(t["lam"]), laws


def finite_size_error(lam: float, lH_over_R: float, nu: float) -> float:
    """The half-space model's finite-size error at (lam, l_H/R, nu) (scripts/finite_size_map.py):
    each row's power law in l_H/R (see TRUSTED_LH_OVER_R), the larger of the two bracketing
    lambda rows (conservative), linear in nu between the measured values and extrapolated
    linearly below the smallest (the error grows as nu falls: the surface's tangential
    displacement, which couples to the gap on the curved sphere, grows like 1 - 2 nu)."""
    lams, laws = _finite_size_laws()
    nus = np.asarray(finite_size_table()["nu"], dtype=float)
    order = np.argsort(lams)
    lams, laws = lams[order], laws[:, order]
    if lam <= lams[0]:
        rows = laws[:, [0]]
    elif lam >= lams[-1]:
        rows = laws[:, [-1]]
    else:
        i = int(np.searchsorted(lams, lam))
        rows = laws[:, [i - 1, i]]
    per_nu = np.max(rows[..., 0] * lH_over_R ** rows[..., 1], axis=1)  # conservative over lambda
    o = np.argsort(nus)
    nus, per_nu = nus[o], per_nu[o]
    if nu >= nus[-1]:
        return float(per_nu[-1])
    j = int(np.clip(np.searchsorted(nus, nu), 1, nus.size - 1))
    t = (nu - nus[j - 1]) / (nus[j] - nus[j - 1])
    return float(max(per_nu[j - 1] + t * (per_nu[j] - per_nu[j - 1]), min(per_nu[j - 1], per_nu[j])))


def choose(lam: float, accuracy: float, lH_over_R: float | None = None, nu: float = 0.5,
           fem_max: float = 0.6) -> tuple[str, float, str]:
    """(rung, its measured error, a note) for the requested relative accuracy.

    Without l_H/R (a non-dimensional scene) the half-space ladder alone decides.  With it,
    a half-space rung's error is its ladder error plus the measured finite-size error; the
    finite sphere ("fem") is taken exactly where no half-space rung meets the accuracy, and
    where l_H/R >= fem_max no model is valid (the note says so; the caller marks it).
    """
    t = table()
    warn = "; measured with other presets (stale ladder table)" if stale() else ""
    fs = finite_size_error(lam, lH_over_R, nu) if lH_over_R is not None else 0.0
    rungs = sorted(t["error"], key=lambda k: float(np.median(t["cost_s"][k])))
    for k in rungs:
        e = measured_error(k, lam) + fs
        if e <= accuracy:
            extra = f" incl. finite size {fs:.1e}" if lH_over_R is not None else ""
            return k, e, f"auto: {k} (measured error {e:.1e}{extra} <= {accuracy:g}{warn})"
    if lH_over_R is not None and fs > 0:
        if lH_over_R < fem_max:
            return "fem", 0.0, (f"auto: fem (the half-space models' finite-size error {fs:.1e} at"
                                f" l_H/R = {lH_over_R:.3g} exceeds {accuracy:g})")
        best = min(rungs, key=lambda k: measured_error(k, lam))
        return best, measured_error(best, lam) + fs, (
            f"auto: no model is valid here (l_H/R = {lH_over_R:.3g} >= {fem_max}, past the finite sphere's"
            f" limit); {best} solved it, its result is marked invalid")
    best = min(rungs, key=lambda k: measured_error(k, lam))
    e = measured_error(best, lam)
    return best, e, (f"auto: no rung reaches {accuracy:g} here; using the most accurate, {best}"
                     f" (measured error {e:.1e}{warn})")
