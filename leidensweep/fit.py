"""Scaling-law fits: log-log slopes with standard errors, automatic windows, corrections.

Owns the regression of exponents from sweep datasets (no plotting, no file output; the
CLI writes the tables).  For every swept axis and quantity it fits

* a straight line  ln q = ln C + a ln x  (``scipy.stats.linregress``: slope and intercept
  with their standard errors), and
* for the neck quantities, whose approach to scaling is slow, a fit with the leading
  correction to scaling  q = C x^a (1 + b lam^w)  (``scipy.optimize.curve_fit``).

Theory exponents (docs/physics.md) are given in lambda (contact 1/4, neck 9/32, neck offset
3/16, neck pressure 3/32, rigid 1/2) and carried to a dimensional axis x by the chain rule
a_x = a_lam dln(lam)/dln(x) + dln(delta_H)/dln(x) for heights in metres (both derivatives
are exact power laws, read off the dataset's own lam and delta_H).  For R and E this gives
7/12, 43/96, -1/2 and -1/3, -7/24, 0.

Window rule (documented in docs/fitting.md): a regime is first cut by lambda (Hertzian:
lam <= 1e-4; rigid: lam >= 1e2).  Inside it, local slopes are taken between neighbouring
points; starting from the asymptotic end of the sweep, the window grows point by point
while the local slope stays within `settle` (default 0.02) of the local slope at that end
(the mean of the first two).  `--window "lam<1e-6"` (or "1e-10<lam<1e-6", "R>5e-3", ...) overrides it.
"""

from __future__ import annotations

import math
import re
import time
import warnings
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from . import regimes
from .regimes import FitRegime
from .settings import Preset
from .errors import ParameterError
from .geometry import get as get_geometry
from .laws import exponents
from .api import solve
from .models import registry

#: Exponents of the non-dimensional laws (docs/physics.md), per quantity and regime.
THEORY_LAM = exponents.LAMBDA
CORRECTED = ("h_neck", "neck_offset", "p_neck")
REGIMES = {FitRegime.HERTZ: (0.0, regimes.FIT_HERTZIAN_MAX), FitRegime.RIGID: (regimes.FIT_RIGID_MIN, math.inf)}
HEIGHTS_M = {"h_center": "h_center_m", "h_neck": "h_neck_m"}


@dataclass
class FitRow:
    quantity: str
    axis: str
    regime: str
    fit: str          # "line" or "corrected"
    window: str
    n: int
    exponent: float
    stderr: float
    theory: float
    deviation_sigma: float
    compare: bool     # the row the theory should be compared with
    prefactor: float = float("nan")
    prefactor_err: float = float("nan")
    correction_w: float = float("nan")
    stat_err: float = float("nan")   # asymptotic rows: statistical part of stderr
    sys_err: float = float("nan")    # asymptotic rows: systematic part (window, correction form)
    bias: float = float("nan")       # exponent - theory
    note: str = ""

    def asdict(self) -> dict:
        return asdict(self)


@dataclass
class LineFit:
    slope: float
    stderr: float
    intercept: float
    intercept_stderr: float
    n: int


def curve_fit(*args, **kw):
    """scipy.optimize.curve_fit, imported on first use (scipy.optimize: ~0.3 s)."""
    from scipy.optimize import curve_fit as fit

    return fit(*args, **kw)


def _optimize_warning():
    from scipy.optimize import OptimizeWarning

    return OptimizeWarning


def _linregress(x, y):
    from scipy.stats import linregress  # scipy.stats (~0.5 s to import) only when fitting

    return linregress(x, y)


def line_fit(x, y) -> LineFit:
    """OLS fit of ln y on ln x (scipy.stats.linregress)."""
    lx, ly = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    r = _linregress(lx, ly)
    return LineFit(r.slope, r.stderr, r.intercept, r.intercept_stderr, lx.size)


def corrected_fit(x, y, lam, a0):
    """Fit ln y = ln C + a ln x + ln(1 + b lam^w); returns (a, se_a, w) or None."""
    lx, ly, ll = np.log(x), np.log(y), np.log(lam)
    if lx.size < 6:
        return None

    def model(X, lnC, a, b, w):
        return lnC + a * X[0] + np.log1p(np.clip(b * np.exp(w * X[1]), -0.999, None))

    lf = line_fit(x, y)
    best = None
    for w0 in (0.05, 0.1, 0.2, 0.4):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", _optimize_warning())  # reported as a NaN error instead
                p, cov = curve_fit(model, np.vstack([lx, ll]), ly, p0=[lf.intercept, a0, 0.0, w0],
                                   bounds=([-np.inf, -5, -10, 0.01], [np.inf, 5, 10, 2.0]), maxfev=20000)
        except (RuntimeError, ValueError):
            continue
        res = float(np.sum((model(np.vstack([lx, ll]), *p) - ly) ** 2))
        if best is None or res < best[0]:
            best = (res, p, cov)
    if best is None:
        return None
    _, p, cov = best
    se = float(np.sqrt(cov[1, 1])) if np.all(np.isfinite(cov)) else float("nan")
    return float(p[1]), se, float(p[3])


@dataclass
class Asymptote:
    """The lambda -> 0 (or infinity) limit of a local exponent, with its error budget."""

    exponent: float
    stat_err: float
    sys_err: float
    w: float
    n: int
    note: str = ""

    @property
    def stderr(self) -> float:
        return float(math.hypot(self.stat_err, self.sys_err))


def _fit_local(t, s, terms: int = 1, w=None, p0=None):
    """Fit s = a + c t^w (+ d t^(2w) for terms = 2), w free or fixed.
    Returns (params, se_a) with params = (a, c, [d,] w), or None."""
    def model(t, a, c, *rest):
        d, ww = (rest[0], rest[1]) if terms == 2 else (0.0, rest[0])
        return a + c * t**ww + d * t ** (2 * ww)

    starts = [p0] if p0 is not None else [[s[0], s[-1] - s[0]] + ([0.0] if terms == 2 else []) + [w0]
                                          for w0 in (0.05, 0.15, 0.4, 1.0)]
    best = None
    for start in starts:
        try:
            # a degenerate start (e.g. d = 0 exactly) can leave the covariance undefined:
            # that is reported as a NaN error, not as a warning
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", _optimize_warning())
                p, cov = _curve(model, t, s, start, w, terms)
        except (RuntimeError, ValueError, np.linalg.LinAlgError):
            continue
        if w is not None:
            p = np.r_[p, w]
        r = float(np.sum((model(t, *p) - s) ** 2))
        if best is None or r < best[0]:
            best = (r, p, cov)
    if best is None:
        return None
    _, p, cov = best
    return p, float(np.sqrt(max(cov[0, 0], 0.0))) if np.all(np.isfinite(cov)) else float("nan")


#: Upper bound of the fitted correction exponent w (s = a + c t^w)
W_MAX = 2.0


def _curve(model, t, s, start, w, terms):
    if w is None:
        lo = [-10, -100] + ([-100] if terms == 2 else []) + [0.02]
        hi = [10, 100] + ([100] if terms == 2 else []) + [W_MAX]
        return curve_fit(model, t, s, p0=start, bounds=(lo, hi), maxfev=20000)
    f = (lambda t, a, c, *d: model(t, a, c, *d, w)) if terms == 2 else (lambda t, a, c: model(t, a, c, w))
    return curve_fit(f, t, s, p0=start[: 2 + (terms == 2)], maxfev=20000)


def asymptotic_exponent(lam, q, regime: str = FitRegime.HERTZ, min_slopes: int = 6) -> Asymptote:
    """Extrapolate the local exponent s = d ln q / d ln lambda to lambda -> 0 ("hertz") or
    lambda -> infinity ("rigid") with the leading corrections to scaling,
    s = a + c t^w + d t^(2w), t = lambda (or 1/lambda), the correction exponent w fitted.
    (For q = C lambda^a (1 + b lambda^w) the local exponent is exactly of this form to
    second order.)

    The error budget: `stat_err` from the fit's covariance (the data are noise-free, so it is
    small); `sys_err` combines the change of a when the correction is cut to its leading term
    (correction form) and when the window is halved towards the asymptotic end (window
    choice).  Too few points, a failed fit, or a correction still above 5 % of the exponent
    at the asymptotic end of the window ("not asymptotic") give NaN and a note.
    """
    lam, q = np.asarray(lam, float), np.asarray(q, float)
    o = np.argsort(lam)
    lam, q = lam[o], q[o]
    s = np.diff(np.log(q)) / np.diff(np.log(lam))
    lm = np.sqrt(lam[1:] * lam[:-1])
    t = lm if regime == FitRegime.HERTZ else 1.0 / lm
    o = np.argsort(t)
    t, s = t[o], s[o]
    nan = float("nan")
    if s.size < min_slopes:
        return Asymptote(nan, nan, nan, nan, int(lam.size), f"cannot extrapolate: {lam.size} points (need {min_slopes + 1})")
    t = t / t[-1]  # the far end of the window at t = 1 (conditioning)
    one = _fit_local(t, s, 1)
    if one is None:
        return Asymptote(nan, nan, nan, nan, int(lam.size), "cannot extrapolate: the correction fit failed")
    (a1, c1, w1), _ = one
    if w1 <= 0.0201:
        return Asymptote(nan, nan, nan, w1, int(lam.size), "cannot extrapolate: the correction exponent"
                         " runs to its bound (no power-law approach in this window)")
    if abs(c1) * t[0] ** w1 > 0.05 * max(abs(a1), 1e-3):
        return Asymptote(nan, nan, nan, w1, int(lam.size), "cannot extrapolate: window not asymptotic"
                         f" (correction {abs(c1) * t[0] ** w1:.2g} at its asymptotic end)")
    two = _fit_local(t, s, 2, p0=[a1, c1, 0.0, w1]) if s.size >= min_slopes + 2 else None
    if two is not None:
        (a, _, _, w), se = two
        d_form = abs(a - a1)
    else:
        (a, _, w), se = one
        d_form = nan
    k = max(min_slopes - 1, s.size // 2)
    half = _fit_local(t[:k], s[:k], 2 if two is not None else 1, w=w)
    d_window = abs(half[0][0] - a) if half is not None else nan
    sys_ = float(np.hypot(np.nan_to_num(d_window), np.nan_to_num(d_form)))
    note = f"w = {w:.3g} fitted"
    if w >= 0.99 * W_MAX:
        # w at its bound: no resolved power-law approach, the fit calls the asymptotic half of
        # the window flat; the local exponent still drifts there (mesh error, slower
        # corrections), and the limit is known no better than that drift
        d_drift = float(np.ptp(s[:k]))
        sys_ = float(np.hypot(sys_, d_drift))
        note += (f" (at its bound: the local exponent's drift over the asymptotic half of the window,"
                 f" {d_drift:.1e}, is in the error)")
    if not (np.isfinite(d_window) and np.isfinite(d_form)):
        note += "; part of the systematic error could not be estimated"
    return Asymptote(float(a), float(se), sys_, float(w), int(lam.size), note)


def _end_slopes(lam, q, regime: str) -> float:
    """Mean of the last three local exponents d ln q / d ln lambda at the asymptotic end."""
    o = np.argsort(lam)
    lam, q = np.asarray(lam, float)[o], np.asarray(q, float)[o]
    s = np.diff(np.log(q)) / np.diff(np.log(lam))
    return float(np.mean(s[:3] if regime == FitRegime.HERTZ else s[-3:]))


_CMP = re.compile(r"^\s*(?:([0-9.eE+-]+)\s*(<=?)\s*)?([A-Za-z_]+)\s*(?:(<=?|>=?)\s*([0-9.eE+-]+))?\s*$")


@dataclass(frozen=True)
class Window:
    """A user window on one variable: lo < v < hi, each bound open or closed."""

    name: str
    lo: float = -math.inf
    hi: float = math.inf
    lo_closed: bool = False
    hi_closed: bool = False

    def mask(self, v: np.ndarray) -> np.ndarray:
        lo = v >= self.lo if self.lo_closed else v > self.lo
        hi = v <= self.hi if self.hi_closed else v < self.hi
        return lo & hi


def parse_window(expr: str) -> Window:
    """Parse "lam<1e-6", "1e-10<lam<=1e-6", "R>=5e-3" into a :class:`Window`."""
    m = _CMP.match(expr or "")
    if not m or (m.group(1) is None and m.group(4) is None):
        raise ParameterError("window", expr, 'an expression like "lam<1e-6", "1e-10<lam<1e-6" or "R>=5e-3"')
    w = {"name": m.group(3)}
    try:
        if m.group(1) is not None:
            w.update(lo=float(m.group(1)), lo_closed=m.group(2) == "<=")
        if m.group(4) is not None:
            v, op = float(m.group(5)), m.group(4)
            if op.startswith("<"):
                w.update(hi=v, hi_closed=op == "<=")
            elif m.group(1) is not None:
                raise ParameterError("window", expr, 'one lower bound: "lo<name<hi" or "name>lo"')
            else:
                w.update(lo=v, lo_closed=op == ">=")
    except ValueError:
        raise ParameterError("window", expr, "numbers as bounds") from None
    win = Window(**w)
    if not (win.lo < win.hi or (win.lo == win.hi and win.lo_closed and win.hi_closed)):
        raise ParameterError("window", expr, "an interval with its lower bound below its upper bound")
    return win


def auto_window(x, y, start: str, settle: float = 0.02) -> np.ndarray:
    """Boolean mask of the settled window (see module docstring).

    x ascending; start = "low" grows the window from the smallest x, "high" from the largest.
    """
    n = x.size
    mask = np.zeros(n, bool)
    if n < 3:
        mask[:] = True
        return mask
    order = np.arange(n) if start == "low" else np.arange(n)[::-1]
    lx, ly = np.log(x[order]), np.log(y[order])
    local = np.diff(ly) / np.diff(lx)
    ref = np.mean(local[:2])  # the slope at the asymptotic end of the sweep
    k = 1
    mask[order[:2]] = True
    while k < local.size:
        if abs(local[k] - ref) > settle:
            break
        k += 1
        mask[order[k]] = True
    return mask


def chain_factor(ds, axis, name="lam"):
    """d ln(name) / d ln(axis) across a dataset (an exact power law: the scales are), 1 if
    they are the same; the one place the chain rule's factors are measured."""
    if name == axis:
        return 1.0
    v = np.asarray(ds[name].values, float)
    x = np.asarray(ds[axis].values, float)
    return float(_linregress(np.log(x), np.log(v)).slope)


def quantities(ds, dimensional: bool) -> dict:
    """Quantity arrays over the (1-D) sweep: nondim heights, neck offset and pressure,
    and dimensional heights for dimensional sweeps."""
    q = {
        "h_center": ds.h_center.values,
        "h_neck": ds.h_neck.values,
        "neck_offset": np.abs(ds.r_neck.values - 1.0),
    }
    q["p_neck"] = ds.p_neck.values
    if dimensional:
        q["h_center_m"] = ds.h_center_m.values
        q["h_neck_m"] = ds.h_neck_m.values
    return q


def invalid_points(ds) -> int:
    """Converged points outside the validity of their model (`valid = 0`)."""
    if "valid" not in ds:
        return 0
    return int(np.sum(ds.converged.values.astype(bool) & ~ds.valid.values.astype(bool)))


def _other_preset(lams, geometry, preset: str) -> dict:
    """Non-dimensional quantities of the halfspace model at lams on another mesh preset (the
    mesh part of the asymptotic rows' systematic error), solved with continuation."""
    out = {k: [] for k in ("h_center", "h_neck", "neck_offset", "p_neck", "lam")}
    prev = None
    for lam in sorted(lams, reverse=True):
        sol = solve(float(lam), geometry=geometry.name, preset=preset, guess=prev)
        if not sol.converged:
            continue
        prev = sol
        for k, v in (("h_center", sol.h_center), ("h_neck", sol.h_neck), ("neck_offset", abs(sol.r_neck - 1.0)),
                     ("p_neck", sol.p_neck), ("lam", float(lam))):
            out[k].append(v)
    return {k: np.asarray(v) for k, v in out.items()}


@dataclass
class _Sweep:
    """A 1-D sweep prepared for fitting: sorted along its axis, with the chain-rule factors."""

    ds: object
    geometry: object
    axis: str
    x: np.ndarray
    lam: np.ndarray
    ok: np.ndarray            # converged (and valid, unless include_invalid)
    qs: dict
    dh: np.ndarray
    dlam: float
    ddel: float
    window: str | None
    override: object
    settle: float
    preset: str
    other_preset: str
    mesh_check: bool          # re-solve on another preset (halfspace-model data only)
    other: dict = field(default_factory=dict)  # those re-solves, by (regime, lambdas)
    progress: object = None   # callable(str) told of the re-solves, the slow part of a fit


def _prepare(ds, window, settle, include_invalid, mesh_check, progress=None) -> _Sweep:
    geometry = get_geometry(ds.attrs.get("geometry", "sphere"))
    dims = [d for d in ds.h_center.dims]
    if len(dims) != 1:
        raise ParameterError("dataset", f"dims {dims}", "a 1-D sweep (one grid axis) for fitting")
    axis = dims[0]
    dimensional = "delta_H" in ds
    ds = ds.isel({axis: np.argsort(ds[axis].values)})
    x = np.asarray(ds[axis].values, float)
    if not np.all(np.isfinite(x) & (x > 0)):
        # the exponents are slopes in log-log: an axis through zero or below has none
        raise ParameterError(f"the axis {axis}", f"{x.min():g}..{x.max():g}", "positive coordinates (a power law"
                             " is fitted in log-log; sweep a positive quantity, e.g. nu is not one)")
    ok = ds.converged.values.astype(bool)
    if "valid" in ds and not include_invalid:
        ok &= ds.valid.values.astype(bool)
    preset = ds.attrs.get("preset", Preset.DEFAULT)
    film_mesh = registry.get(ds.attrs.get("model", "halfspace")).film_mesh and preset in registry.MESH_PRESETS
    return _Sweep(ds=ds, geometry=geometry, axis=axis, x=x,
                  lam=np.asarray(ds.lam.values if "lam" in ds.variables else x, float), ok=ok,
                  qs=quantities(ds, dimensional),
                  dh=np.asarray(ds.delta_H.values, float) if dimensional else np.ones_like(x),
                  dlam=chain_factor(ds, axis, "lam") if axis != "lam" else 1.0,
                  ddel=chain_factor(ds, axis, "delta_H") if dimensional else 0.0,
                  window=window, override=parse_window(window) if window else None, settle=settle,
                  preset=preset, other_preset=Preset.DEFAULT if preset == Preset.FINE else Preset.FINE,
                  mesh_check=mesh_check and film_mesh, progress=progress)


def fit_dataset(ds, window: str | None = None, settle: float = 0.02,
                include_invalid: bool = False, mesh_check: bool = True, progress=None) -> list[FitRow]:
    """Every (quantity, regime) fit of a 1-D sweep dataset.  Points outside the validity of
    their model (`valid = 0`, :mod:`leidensweep.validity`) are left out unless include_invalid.

    mesh_check: the asymptotic rows' systematic error includes the change of the limit when
    the regime's lambdas are solved again on another mesh preset ("fast", or "default" for a
    fast sweep; halfspace-model sweeps only).  progress, a callable(str), is told when each
    re-solve starts (with the sweep's own time for those points) and how long it took."""
    sw = _prepare(ds, window, settle, include_invalid, mesh_check, progress)
    rows: list[FitRow] = []
    for regime, (lo, hi) in REGIMES.items():
        in_reg = sw.ok & (sw.lam >= lo) & (sw.lam <= hi)
        for base in ("h_center", "h_neck", "neck_offset", "p_neck"):
            if (base, regime) not in THEORY_LAM:
                continue
            if base != "h_center" and regime == FitRegime.RIGID:
                continue  # no neck in the rigid regime (the minimum is at the centre)
            if base != "h_center" and not np.any(in_reg & (sw.ds.r_neck.values > 0)):
                continue  # no neck anywhere in this regime's points
            names = [base] + ([HEIGHTS_M[base]] if "delta_H" in sw.ds and base in HEIGHTS_M else [])
            for name in names:
                rows += _rows(sw, base, name, regime, in_reg)
    if not rows:
        raise _no_rows(sw)
    return rows


def _theory_lam(sw: _Sweep, base: str, regime: str) -> float:
    # the geometry's rigid law (the cylinder's is Lam^(2/5)); its Hertzian laws share the
    # sphere's powers of lambda (docs/cylinder.md)
    return sw.geometry.rigid_exponent if regime == FitRegime.RIGID else THEORY_LAM[(base, regime)]


def _window(sw: _Sweep, y, regime: str, in_reg) -> np.ndarray:
    """The points a finite-window fit uses: the override, or the automatic window from the
    asymptotic end (small lambda for Hertz, large for rigid)."""
    sel = in_reg & np.isfinite(y) & (y > 0)
    if sw.override:
        vname = sw.override.name
        src = sw.lam if vname == "lam" else (sw.ds[vname].values if vname in sw.ds.variables else None)
        if src is None:
            raise ParameterError("window", sw.window, f"a variable of the dataset ({sw.axis}, lam)")
        src = np.asarray(src)
        if src.dtype.kind not in "biuf" or src.shape != sel.shape:
            raise ParameterError("window", sw.window, f"a numeric variable along the sweep ({sw.axis}, lam)")
        return sel & sw.override.mask(src.astype(float))
    if sel.sum() >= 3:
        idx = np.nonzero(sel)[0]
        lam_sorted_low = sw.lam[idx[0]] < sw.lam[idx[-1]]
        start = "low" if (regime == FitRegime.HERTZ) == lam_sorted_low else "high"
        sub = auto_window(sw.x[idx], y[idx], start, sw.settle)
        sel = np.zeros_like(sel)
        sel[idx[sub]] = True
    return sel


def _rows(sw: _Sweep, base: str, name: str, regime: str, in_reg) -> list[FitRow]:
    """The line (and corrected) fit over the window and the asymptotic row of one quantity."""
    y = sw.qs[name]
    sel = _window(sw, y, regime, in_reg)
    if sel.sum() < 3:
        return []
    metres = name.endswith("_m")
    theory = exponents.chain(_theory_lam(sw, base, regime), sw.dlam, sw.ddel if metres else 0.0)
    x = sw.x
    win = f"{x[sel].min():.3g}..{x[sel].max():.3g}"
    lf = line_fit(x[sel], y[sel])
    C = math.exp(lf.intercept)
    row = dict(quantity=name, axis=sw.axis, regime=regime, window=win, n=lf.n, theory=theory, compare=False)
    out = [FitRow(**row, fit="line", exponent=lf.slope, stderr=lf.stderr,
                  deviation_sigma=(lf.slope - theory) / lf.stderr if lf.stderr > 0 else float("inf"),
                  prefactor=C, prefactor_err=C * lf.intercept_stderr, bias=lf.slope - theory)]
    if base in CORRECTED and regime == FitRegime.HERTZ:
        cf = corrected_fit(x[sel], y[sel], sw.lam[sel], lf.slope)
        if cf is not None:
            a, se, w = cf
            out.append(FitRow(**row, fit="corrected", exponent=a, stderr=se,
                              deviation_sigma=(a - theory) / se if se > 0 else float("inf"),
                              correction_w=w, bias=a - theory))
    out.append(_asymptotic_row(sw, base, name, regime, in_reg & np.isfinite(y) & (y > 0)
                               & (sel if sw.override else True), theory))
    return out


def _asymptotic_row(sw: _Sweep, base: str, name: str, regime: str, full, theory: float) -> FitRow:
    """The lambda -> 0 (infinity) limit over the whole regime, in lambda, carried to the axis
    by the chain rule (exact power laws across the dataset), with the mesh check."""
    metres = name.endswith("_m")
    lam = sw.lam
    yl = sw.qs[name][full] / (sw.dh[full] if metres else 1.0)
    asy = asymptotic_exponent(lam[full], yl, regime)
    if sw.mesh_check and np.isfinite(asy.exponent):
        key = (regime, tuple(lam[full]))
        if key not in sw.other:
            t0 = time.perf_counter()
            if sw.progress:
                took = (np.nansum(sw.ds.wall_time_s.values[full]) if "wall_time_s" in sw.ds else float("nan"))
                sw.progress(f"mesh check: re-solving the {int(full.sum())} {regime} points on the {sw.other_preset}"
                            f" preset (the sweep solved them in {took:.1f} s on {sw.preset})")
            sw.other[key] = _other_preset(lam[full], sw.geometry, sw.other_preset)
            if sw.progress:
                sw.progress(f"mesh check: {regime} done in {time.perf_counter() - t0:.1f} s")
        o = sw.other[key]
        alt = asymptotic_exponent(o["lam"], o[base], regime) if o["lam"].size else None
        if alt is not None and np.isfinite(alt.exponent):
            # the presets' difference in the limit, or in the local exponent at the window's
            # asymptotic end where the limit is read (whichever is larger: an extrapolation
            # can agree while the data it starts from do not)
            d_end = abs(_end_slopes(o["lam"], o[base], regime) - _end_slopes(lam[full], yl, regime))
            # x 4/3: the finer preset's own error is 1/4 of this one's (second order)
            d_mesh = 4.0 / 3.0 * max(abs(alt.exponent - asy.exponent), d_end)
            asy = replace(asy, sys_err=float(np.hypot(asy.sys_err, d_mesh)),
                          note=f"{asy.note}; mesh: {d_mesh:.1e} ({sw.preset} vs {sw.other_preset})")
        else:
            asy = replace(asy, note=f"{asy.note}; mesh part not estimated")
    scale = 1.0 if sw.axis == "lam" else abs(sw.dlam)
    ddel = sw.ddel if metres else 0.0
    a_x = exponents.chain(asy.exponent, sw.dlam, ddel)
    win_a = f"{sw.x[full].min():.3g}..{sw.x[full].max():.3g}" if full.any() else ""
    err = asy.stderr * scale
    if np.isfinite(a_x) and err > 0 and abs(a_x - theory) > 3 * err:
        # say what the data show rather than leave a bare "-10 sigma"
        ends = _end_slopes(lam[full], yl, regime)
        asy = replace(asy, note=f"{asy.note}; off theory by {abs(a_x - theory) / err:.0f} sigma: the local"
                                f" exponent has settled at {exponents.chain(ends, sw.dlam, ddel):.4f}"
                                " over its last 3 slopes, the data do not reach the law in this window")
    return FitRow(quantity=name, axis=sw.axis, regime=regime, fit="asymptotic", window=win_a, n=int(full.sum()),
                  exponent=a_x, stderr=err, theory=theory,
                  deviation_sigma=(a_x - theory) / err if err > 0 else float("nan"), compare=bool(np.isfinite(a_x)),
                  correction_w=asy.w, stat_err=asy.stat_err * scale,
                  sys_err=asy.sys_err * scale, bias=a_x - theory, note=asy.note)


def _no_rows(sw: _Sweep) -> ParameterError:
    n_ok = int(sw.ok.sum())
    if sw.window:
        return ParameterError("window", sw.window, "a window holding >= 3 converged points of a regime"
                              f" (lam <= {REGIMES['hertz'][1]:g} or lam >= {REGIMES['rigid'][0]:g})",
                              hint=f"{n_ok} of {sw.ok.size} points converged")
    return ParameterError("DATA", f"{n_ok} converged of {sw.ok.size} points",
                          ">= 3 converged points inside a regime (Hertzian lam <= "
                          f"{REGIMES['hertz'][1]:g}, rigid lam >= {REGIMES['rigid'][0]:g}) to fit")


def table_markdown(rows: list[FitRow]) -> str:
    """The exponent table.  `line` and `corrected` are finite-window fits (what a regression
    of measured data does, like the paper's Fig S3), with their bias against theory;
    `asymptotic` is the lambda -> 0 (infinity) limit with its total error (stat and sys),
    the row to compare with theory."""
    head = ("| quantity | axis | regime | fit | window | n | exponent | std. err. | stat. err. | sys. err. |"
            " theory | bias | dev. [sigma] | prefactor C | compare | note |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]

    def f(v, fmt):
        return format(v, fmt) if np.isfinite(v) else ""

    for r in rows:
        pref = f"{r.prefactor:.4g} +- {r.prefactor_err:.2g}" if np.isfinite(r.prefactor) else ""
        lines.append(f"| {r.quantity} | {r.axis} | {r.regime} | {r.fit} | {r.window} | {r.n} |"
                     f" {f(r.exponent, '.5f')} | {f(r.stderr, '.5f')} | {f(r.stat_err, '.1e')} | {f(r.sys_err, '.1e')} |"
                     f" {r.theory:.5f} | {f(r.bias, '+.5f')} | {f(r.deviation_sigma, '+.1f')} |"
                     f" {pref} | {'yes' if r.compare else ''} | {r.note} |")
    return "\n".join(lines)
