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
import math
from functools import lru_cache
from importlib import resources

import numpy as np

from ..regimes import FEM_MAX_LH_OVER_R, NH_MAX_LH_OVER_R, NH_MIN_LH_OVER_R
from ..settings import Preset, presets_digest


@lru_cache(maxsize=1)
def table() -> dict:
    with resources.files("leidensweep").joinpath("data/ladder.json").open() as fh:
        return json.load(fh)


def stale() -> bool:
    """True when the shipped table was measured with other preset definitions than these
    (its errors then say nothing about the presets in use: re-run scripts/bench_models.py)."""
    return table().get("presets_digest") != presets_digest()


def rung_cost_s(rung: str) -> float:
    """A rung's median measured cost per solve [s] (the ladder table); 0.02 s for a rung the
    table does not hold (a custom mesh)."""
    costs = table()["cost_s"]
    return float(np.median(costs[rung])) if rung in costs else 0.02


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
#: smaller than the corrected fem path's own error at small lambda (4e-3 in h_center at
#: lambda 1e-10, l_H/R 0.05: fem_errors); each row is carried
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
           fem_max: float = FEM_MAX_LH_OVER_R, nh_max: float | None = NH_MAX_LH_OVER_R) -> tuple[str, float, str]:
    """(rung, its measured error, a note) for the requested relative accuracy.

    The choice is by each rung's own error (max over h_center and h_neck): the ladder's
    discretisation error, plus with l_H/R (a dimensional scene) the half-space models'
    finite-size error; the finite sphere's measured discretisation error (:func:`fem_errors`).
    The cheapest rung whose own error meets the accuracy is taken, the finite sphere last;
    if none does, the most accurate.  The error reported adds the lateral coupling that every
    linear rung shares (:func:`lateral_error`; it does not depend on the choice), and when
    that total exceeds the accuracy the note says so ("no rung reaches").  Where
    l_H/R >= fem_max no model is valid (the note says so; the caller marks it).
    """
    t = table()
    warn = "; measured with other presets (stale ladder table)" if stale() else ""
    dim = lH_over_R is not None
    fs = finite_size_error(lam, lH_over_R, nu) if dim else 0.0
    fse = finite_strain_error(lam, lH_over_R, nu) if dim else {"h_center": 0.0, "h_neck": 0.0}
    lat_h = max(fse["h_center"], fse["h_neck"]) if dim else 0.0   # the map includes the lateral coupling
    nh = nh_max is not None
    nh_max = nh_max if nh else fem_max
    nh_rung, nh_err = neohookean_rung(lH_over_R, accuracy, lam) if dim and nh else ("neohookean", np.inf)
    if dim and nh and fem_max <= lH_over_R <= nh_max:
        return nh_rung, nh_err, (f"auto: {nh_rung} (l_H/R = {lH_over_R:.3g} >= {fem_max}, past the linear"
                                 f" finite sphere's limit; measured error {nh_err:.1e})")
    rungs = sorted(t["error"], key=lambda k: float(np.median(t["cost_s"][k])))
    own = [(k, measured_error(k, lam) + fs, f"finite size {fs:.1e}, " if dim else "") for k in rungs]
    fem_ok = dim and lH_over_R < fem_max
    if fem_ok:
        fe = fem_errors(lam=lam)
        own.append(("fem", max(fe["h_center"], fe["h_neck"]), ""))
    if dim and not fem_ok:
        k, e, _ = min(own, key=lambda x: x[1])
        past = (f"> {nh_max}, past the neo-Hookean sphere's range" if nh else
                f">= {fem_max}, past the linear finite sphere's limit")
        return k, e + lat_h, (f"auto: no model is valid here (l_H/R = {lH_over_R:.3g} {past}); {k} solved it,"
                              " its result is marked invalid")
    met = [x for x in own if x[1] + lat_h <= accuracy]
    if dim and nh and not met and lH_over_R >= NH_MIN_LH_OVER_R and lat_h > nh_err:
        why = (f"the linear sphere's finite-strain error {lat_h:.1e} at l_H/R = {lH_over_R:.3g} with its own"
               f" error exceeds {accuracy:g}")
        if nh_err <= accuracy:
            return nh_rung, nh_err, f"auto: {nh_rung} ({why}; measured error {nh_err:.1e}{warn})"
        return nh_rung, nh_err, (f"auto: no rung reaches {accuracy:g} here; using the most accurate,"
                                 f" {nh_rung} ({why}), measured error {nh_err:.1e}{warn}")
    met = met or [x for x in own if x[1] <= accuracy]
    k, e, fs_part = met[0] if met else min(own, key=lambda x: x[1])
    total = e + lat_h
    parts = f" ({fs_part}lateral coupling / finite strain {lat_h:.1e})" if dim else ""
    if met and total <= accuracy:
        why = (f"the half-space models' finite-size error {fs:.1e} at l_H/R = {lH_over_R:.3g} exceeds"
               f" {accuracy:g}; " if dim and k == own[-1][0] and fem_ok else "")
        return k, total, f"auto: {k} ({why}measured error {total:.1e}{parts} <= {accuracy:g}{warn})"
    hint = (" (the lateral coupling: --model fem --preset deformed solves the film on the deformed"
            " surface)" if dim and lat_h > accuracy else "")
    return k, total, (f"auto: no rung reaches {accuracy:g} here; using {'the most accurate, ' if not met else ''}"
                      f"{k}, measured error {total:.1e}{parts}{hint}{warn}")


# -- each rung's own error per reported quantity ------------------------------------------
QUANTITIES = ("h_center", "h_neck", "r_neck", "p_max")


@lru_cache(maxsize=1)
def accuracy_table() -> dict:
    """scripts/accuracy_table.py: halfspace presets per quantity over lambda; fem per path."""
    with resources.files("leidensweep").joinpath("data/accuracy.json").open() as fh:
        return json.load(fh)


@lru_cache(maxsize=1)
def lateral_table() -> dict:
    """scripts/lateral_map.py: the relative change of each quantity when the film acts on
    the deformed surface, over (nu, lambda, l_H/R)."""
    with resources.files("leidensweep").joinpath("data/lateral.json").open() as fh:
        return json.load(fh)


def _bracket(grid: np.ndarray, x: float) -> list[int]:
    """Indices of the grid points bracketing x (one at or past an end)."""
    if x <= grid[0]:
        return [0]
    if x >= grid[-1]:
        return [grid.size - 1]
    i = int(np.searchsorted(grid, x))
    return [i - 1, i]


def lateral_error(lam: float, lH_over_R: float, nu: float) -> dict:
    """The lateral-coupling error of the linear models (gap at the undeformed radius) per
    quantity: |relative change| measured by scripts/lateral_map.py, interpolated in log-log
    over l_H/R (extrapolated by the slope of the two smallest, clamped above the largest),
    the larger of the bracketing lambda rows, linear in nu and extrapolated linearly below
    the smallest measured nu (the effect grows as nu falls)."""
    t = lateral_table()
    nus, lams, rats = (np.asarray(t[k], dtype=float) for k in ("nu", "lam", "lH_over_R"))
    x = float(np.clip(lH_over_R, 1e-6, rats[-1]))
    out = {}
    for q in QUANTITIES:
        e = np.abs(np.asarray(t["effect"][q], dtype=float))      # (nu, lam, ratio)
        per_nu = []
        for a in range(nus.size):
            vals = []
            for b in _bracket(lams, lam):
                row = e[a, b]
                ok = np.isfinite(row) & (row > 0)
                if ok.sum() < 2:
                    continue
                lr, le = np.log(rats[ok]), np.log(row[ok])
                if x <= rats[ok][0]:
                    slope = (le[1] - le[0]) / (lr[1] - lr[0])
                    vals.append(float(np.exp(le[0] + max(slope, 1.0) * (np.log(x) - lr[0]))))
                else:
                    vals.append(float(np.exp(np.interp(np.log(x), lr, le))))
            per_nu.append(max(vals) if vals else np.nan)
        per_nu = np.asarray(per_nu)
        j = int(np.clip(np.searchsorted(nus, nu), 1, nus.size - 1))
        w = (nu - nus[j - 1]) / (nus[j] - nus[j - 1])
        val = per_nu[j - 1] + w * (per_nu[j] - per_nu[j - 1]) if nu < nus[-1] else per_nu[-1]
        out[q] = float(max(val, 0.0))
    return out


@lru_cache(maxsize=1)
def finite_strain_table() -> dict:
    """scripts/neohookean_map.py: the neo-Hookean sphere against the linear one on the same
    FE mesh, over (nu, lambda, l_H/R)."""
    with resources.files("leidensweep").joinpath("data/neohookean.json").open() as fh:
        return json.load(fh)


#: The neo-Hookean sphere's own discretisation error, the larger of h_center's and h_neck's, at
#: l_H/R = 0.5, 0.9 and 0.975 (the mesh study of docs/neohookean.md: the distance from its
#: finest mesh), linear in l_H/R between, 0.5's below.  Per preset (elements per contact
#: radius: fast 6, default 8, fine 12): fast is the study's coarsest mesh (6.8e-4, 7.7e-4,
#: 2.8e-3); default lies between it and the middle mesh (8.1e-5, 2.9e-4, 2.7e-5; the default
#: itself measured 1.6e-4 at 0.975); fine between the two finer ones, given the middle's
#: error or the finest's last change (2.9e-4 at 0.9), whichever is larger.
NEOHOOKEAN_ERROR_AT = {Preset.FAST: ((0.5, 0.9, 0.975), (7e-4, 8e-4, 3e-3)),
                       Preset.DEFAULT: ((0.5, 0.9, 0.975), (3e-4, 6e-4, 6e-4)),
                       Preset.FINE: ((0.5, 0.9, 0.975), (1.5e-4, 3e-4, 3e-4))}


@lru_cache(maxsize=1)
def neohookean_pareto() -> dict:
    """scripts/neohookean_pareto.py's table (leidensweep/data/neohookean_pareto.json): per
    (l_H/R, lambda) each preset's cold solve and heights; the fine preset is the reference."""
    with resources.files("leidensweep").joinpath("data/neohookean_pareto.json").open() as fh:
        rows = json.load(fh)["rows"]
    fine = {(r["lH_over_R"], r["lam"]): r for r in rows if r["preset"] == Preset.FINE}
    out: dict = {}
    for r in rows:
        f = fine.get((r["lH_over_R"], r["lam"]))
        if r["preset"] == Preset.FINE or f is None or not (r["converged"] and f["converged"]):
            continue
        e = max(abs(r[q] / f[q] - 1.0) for q in ("h_center", "h_neck"))
        out.setdefault(r["preset"], {}).setdefault(r["lam"], []).append((r["lH_over_R"], e))
    # the fine preset's own error below the mesh study's lambda: bounded by default's distance from it
    out[Preset.FINE] = out.get(Preset.DEFAULT, {})
    return {p: {lam: tuple(zip(*sorted(v))) for lam, v in by_lam.items()} for p, by_lam in out.items()}


#: the lambda of the mesh study behind NEOHOOKEAN_ERROR_AT
NEOHOOKEAN_STUDY_LAM = 1e-4


def neohookean_error(lH_over_R: float, preset: str = Preset.DEFAULT, lam: float | None = None) -> float:
    """The neo-Hookean sphere's measured discretisation error (h_center, h_neck) at l_H/R and
    lambda: the mesh study's (NEOHOOKEAN_STUDY_LAM) and, below it, the larger of that and the
    speed-accuracy table's row at lambda, or the larger of the two rows that bracket it (its
    distance from the fine preset, linear in l_H/R, 0.5's below): the coarse meshes lose the
    narrowing neck (fast: 1.4e-2 at lambda 4.7e-11, l_H/R 0.5, docs/neohookean.md)."""
    e = float(np.interp(lH_over_R, *NEOHOOKEAN_ERROR_AT[preset]))
    rows = neohookean_pareto().get(preset, {})
    lams = sorted(rows, reverse=True)
    if lam is None or lam >= NEOHOOKEAN_STUDY_LAM:
        # the table's row at the study's lambda bounds it too (its l_H/R reach further: at
        # 0.15 the default mesh is 4.6e-4 from fine, the study's 0.5 gives 3e-4)
        at = [m for m in lams if math.isclose(m, NEOHOOKEAN_STUDY_LAM, rel_tol=1e-9)]
        return max([e] + [float(np.interp(lH_over_R, *rows[m])) for m in at])
    # the row at lambda, else the two that bracket it (the larger), else the nearest end's
    near = ([m for m in lams if math.isclose(m, lam, rel_tol=1e-9)]
            or [m for m in lams if m > lam][-1:] + [m for m in lams if m < lam][:1])
    for m in near:
        e = max(e, float(np.interp(lH_over_R, *rows[m])))
    return e


#: The neo-Hookean presets, cheapest first (docs/neohookean.md: FE meshes of 6, 8 and 12
#: elements per contact radius)
NEOHOOKEAN_PRESETS = (Preset.FAST, Preset.DEFAULT, Preset.FINE)


def neohookean_rung(lH_over_R: float, accuracy: float, lam: float | None = None) -> tuple[str, float]:
    """('neohookean:<preset>', its measured error): the cheapest neo-Hookean mesh preset whose
    error at (l_H/R, lambda) meets the accuracy, else the most accurate."""
    errs = [(p, neohookean_error(lH_over_R, p, lam)) for p in NEOHOOKEAN_PRESETS]
    # none meets it: the finest mesh, the most accurate by construction (below the study's
    # lambda fine's claim is default's distance from it, so a coarser claim can undercut it)
    p, e = next(((p, e) for p, e in errs if e <= accuracy), errs[-1])
    return f"neohookean:{p}", e


def finite_strain_error(lam: float, lH_over_R: float, nu: float) -> dict:
    """The finite-strain error of the linear models per height (h_center, h_neck): the
    |relative change| to the neo-Hookean sphere measured by scripts/neohookean_map.py (it
    includes the lateral coupling), interpolated linearly in l_H/R (below the smallest
    measured l_H/R proportionally to l_H/R: the measured first order), the larger of the
    bracketing lambda rows (log lambda clamped to the measured range), and linear in nu
    between the measured nu (0.3, 0.5; clamped outside), with nu = 0.5's alone where the
    nu = 0.3 rows do not reach this l_H/R."""
    rows = [r for r in finite_strain_table()["rows"] if r["converged"]]
    nus = sorted({r["nu"] for r in rows})
    out = {}
    for q in ("h_center", "h_neck"):
        per_nu = {}
        for n in nus:
            vals = []
            mine = [r for r in rows if r["nu"] == n]
            lams = np.array(sorted({r["lam"] for r in mine}))
            for b in _bracket(lams, lam):
                row = sorted((r for r in mine if r["lam"] == lams[b]), key=lambda r: r["lH_over_R"])
                lr = np.array([r["lH_over_R"] for r in row])
                e = np.abs([r[f"effect_{q}"] for r in row])
                if not (lr[0] <= lH_over_R <= lr[-1]) and n != nus[-1]:
                    continue  # a partial nu row speaks only inside its range
                x = min(lH_over_R, lr[-1])
                vals.append(float(e[0] * x / lr[0]) if x < lr[0] else float(np.interp(x, lr, e)))
            if vals:
                per_nu[n] = max(vals)
        known = sorted(per_nu)
        if len(known) == 1:
            out[q] = per_nu[known[0]]
        else:
            out[q] = float(np.interp(nu, known, [per_nu[k] for k in known]))
    return out


#: The error between the table's grid points exceeds the largest around it by up to 8 %
#: (measured against refine-6 solves at lambda 20-35, 0.021, 2.7, 880): the claim carries 25 %.
#: On the n_neck 36 / far_growth 0.04 mesh the actual error is at most 0.83 of the claim at 13
#: lambdas off the grid (3e-10 ... 3e4, h_center, h_neck and p_max against refine 6).
BETWEEN_GRID = 1.25


def halfspace_errors(preset: str, lam: float) -> dict:
    """A half-space preset's measured discretisation error per quantity at lambda (the
    largest of the grid values around it, times BETWEEN_GRID); empty for a preset not
    measured."""
    t = accuracy_table()
    if preset not in t["halfspace"]:
        return {}
    lams = np.asarray(t["lam"])
    b = _bracket(lams, lam)
    # one grid point more each side: the meshes change in bands of lambda, so the error
    # between two grid points is not bounded by theirs (measured: 1.23e-4 at 0.021 between
    # 1.0e-4 and 1.0e-4)
    idx = range(max(b[0] - 1, 0), min(b[-1] + 2, lams.size))
    return {q: BETWEEN_GRID * float(max(t["halfspace"][preset][q][i] for i in idx)) for q in QUANTITIES}


def fem_errors(reference: bool = False, lam: float | None = None) -> dict:
    """The finite sphere's measured discretisation error per quantity, of the default
    (corrected) path or the reference path: the largest over the benchmark scenes (lambda
    1.6e-5 to 1e-8); below their smallest lambda, at least the largest over the
    small-lambda scenes (lambda 1e-10 and 1e-11) from the nearest one at or below lam up,
    where the corrected path's error grows tenfold (its FE mesh does not resolve the neck).
    lam None: the benchmark scenes' alone."""
    t = accuracy_table()
    path = Preset.REFERENCE if reference else Preset.DEFAULT
    out = dict(t["fem"][path])
    small = t.get("fem_small_lambda", [])
    lam_min = min((r["lam"] for r in t["fem_scenes"]), default=0.0)
    if lam is None or not small or lam >= lam_min:
        return out
    below = [r["lam"] for r in small if r["lam"] <= lam]
    floor = max(below) if below else min(r["lam"] for r in small)
    for r in small:
        if r["lam"] >= floor:
            out = {k: max(v, r[path][k]) for k, v in out.items()}
    return out


def with_model_errors(errs: dict, lam: float, lH_over_R: float | None, nu: float,
                      finite_size: bool = True, lateral: bool = True) -> dict:
    """errs plus, with l_H/R, the model errors: the half-space finite-size error (when the
    model lacks the finite sphere) and the lateral coupling (when it lacks the deformed
    surface)."""
    if not errs or lH_over_R is None:
        return errs
    add = dict.fromkeys(QUANTITIES, finite_size_error(lam, lH_over_R, nu) if finite_size else 0.0)
    # the linear models against the neo-Hookean sphere (finite strain and the film on the
    # deformed surface: the heights' measured map), the lateral coupling for r_neck and p_max;
    # the deformed-surface path (lateral=False) lacks the finite strain alone
    lat = lateral_error(lam, lH_over_R, nu)
    fse = finite_strain_error(lam, lH_over_R, nu)
    if lateral:
        add = {q: add[q] + (fse[q] if q in fse else lat[q]) for q in QUANTITIES}
    else:
        add = {q: add[q] + (abs(fse[q] - lat[q]) if q in fse else 0.0) for q in QUANTITIES}
    return {q: v + add[q] for q, v in errs.items()}
