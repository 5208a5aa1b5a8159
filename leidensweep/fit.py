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
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats
from scipy.optimize import curve_fit

from . import regimes
from .errors import ParameterError
from .geometry import get as get_geometry

#: Exponents of the non-dimensional laws (docs/physics.md), per quantity and regime.
THEORY_LAM = {
    ("h_center", "hertz"): 1 / 4,
    ("h_neck", "hertz"): 9 / 32,
    ("neck_offset", "hertz"): 3 / 16,
    ("p_neck", "hertz"): 3 / 32,
    ("h_center", "rigid"): 1 / 2,
    ("h_neck", "rigid"): 1 / 2,
}
#: Which fit the theory should be compared with: the neck laws converge slowly.
#: (The neck offset's approach is not captured by a single power-law correction: its
#: corrected fit is worse than the line over every window we tried, so the line is compared.)
COMPARE = {"h_center": "line", "h_neck": "corrected", "neck_offset": "line", "p_neck": "corrected"}
CORRECTED = ("h_neck", "neck_offset", "p_neck")
REGIMES = {"hertz": (0.0, regimes.FIT_HERTZIAN_MAX), "rigid": (regimes.FIT_RIGID_MIN, math.inf)}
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

    def asdict(self) -> dict:
        return asdict(self)


@dataclass
class LineFit:
    slope: float
    stderr: float
    intercept: float
    intercept_stderr: float
    n: int


def line_fit(x, y) -> LineFit:
    """OLS fit of ln y on ln x (scipy.stats.linregress)."""
    lx, ly = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    r = stats.linregress(lx, ly)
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


def _chain(ds, axis, name):
    """dln(name)/dln(axis), an exact power law across the dataset (1 if axis is lam)."""
    if name == axis:
        return 1.0
    v = np.asarray(ds[name].values, float)
    x = np.asarray(ds[axis].values, float)
    return float(stats.linregress(np.log(x), np.log(v)).slope)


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


def fit_dataset(ds, window: str | None = None, settle: float = 0.02,
                include_invalid: bool = False) -> list[FitRow]:
    """Every (quantity, regime) fit of a 1-D sweep dataset.  Points outside the validity of
    their model (`valid = 0`, :mod:`leidensweep.validity`) are left out unless include_invalid."""

    geometry = get_geometry(ds.attrs.get("geometry", "sphere"))
    dims = [d for d in ds.h_center.dims]
    if len(dims) != 1:
        raise ParameterError("dataset", f"dims {dims}", "a 1-D sweep (one grid axis) for fitting")
    axis = dims[0]
    dimensional = "delta_H" in ds
    order = np.argsort(ds[axis].values)
    ds = ds.isel({axis: order})
    x = np.asarray(ds[axis].values, float)
    lam = np.asarray(ds.lam.values if "lam" in ds.variables else x, float)
    ok = ds.converged.values.astype(bool)
    if "valid" in ds and not include_invalid:
        ok &= ds.valid.values.astype(bool)
    qs = quantities(ds, dimensional)
    dlam = _chain(ds, axis, "lam") if axis != "lam" else 1.0
    ddel = _chain(ds, axis, "delta_H") if dimensional else 0.0
    override = parse_window(window) if window else None
    rows: list[FitRow] = []
    for regime, (lo, hi) in REGIMES.items():
        in_reg = ok & (lam >= lo) & (lam <= hi)
        for base in ("h_center", "h_neck", "neck_offset", "p_neck"):
            if (base, regime) not in THEORY_LAM:
                continue
            a_lam = THEORY_LAM[(base, regime)]
            if regime == "rigid":
                # the geometry's rigid law (the cylinder's is Lam^(2/5)); its Hertzian laws
                # share the sphere's powers of lambda (docs/cylinder.md)
                a_lam = geometry.rigid_exponent
            names = [base]
            if dimensional and base in HEIGHTS_M:
                names.append(HEIGHTS_M[base])
            for name in names:
                y = qs[name]
                sel = in_reg & np.isfinite(y) & (y > 0)
                if override:
                    vname = override.name
                    src = lam if vname == "lam" else (ds[vname].values if vname in ds.variables else None)
                    if src is None:
                        raise ParameterError("window", window, f"a variable of the dataset ({axis}, lam)")
                    sel &= override.mask(np.asarray(src, float))
                elif sel.sum() >= 3:
                    idx = np.nonzero(sel)[0]
                    # The asymptotic end: small lambda for Hertz, large for rigid.
                    lam_sorted_low = lam[idx[0]] < lam[idx[-1]]
                    start = "low" if (regime == "hertz") == lam_sorted_low else "high"
                    sub = auto_window(x[idx], y[idx], start, settle)
                    sel = np.zeros_like(sel)
                    sel[idx[sub]] = True
                if sel.sum() < 3:
                    continue
                theory = a_lam * (1.0 if axis == "lam" else dlam) + (ddel if name.endswith("_m") else 0.0)
                win = f"{x[sel].min():.3g}..{x[sel].max():.3g}"
                lf = line_fit(x[sel], y[sel])
                C = math.exp(lf.intercept)
                rows.append(FitRow(name, axis, regime, "line", win, lf.n, lf.slope, lf.stderr, theory,
                                   (lf.slope - theory) / lf.stderr if lf.stderr > 0 else float("inf"),
                                   COMPARE[base] == "line" or regime == "rigid",
                                   C, C * lf.intercept_stderr))
                if base in CORRECTED and regime == "hertz":
                    cf = corrected_fit(x[sel], y[sel], lam[sel], lf.slope)
                    if cf is not None:
                        a, se, w = cf
                        rows.append(FitRow(name, axis, regime, "corrected", win, lf.n, a, se, theory,
                                           (a - theory) / se if se > 0 else float("inf"),
                                           COMPARE[base] == "corrected", correction_w=w))
    if not rows:
        n_ok = int(ok.sum())
        if window:
            raise ParameterError("window", window, "a window holding >= 3 converged points of a regime"
                                 f" (lam <= {REGIMES['hertz'][1]:g} or lam >= {REGIMES['rigid'][0]:g})",
                                 hint=f"{n_ok} of {ok.size} points converged")
        raise ParameterError("DATA", f"{n_ok} converged of {ok.size} points",
                             ">= 3 converged points inside a regime (Hertzian lam <= "
                             f"{REGIMES['hertz'][1]:g}, rigid lam >= {REGIMES['rigid'][0]:g}) to fit")
    return rows


def table_markdown(rows: list[FitRow]) -> str:
    head = ("| quantity | axis | regime | fit | window | n | exponent | std. err. | theory | dev. [sigma] |"
            " prefactor C | compare |\n|---|---|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        pref = f"{r.prefactor:.4g} +- {r.prefactor_err:.2g}" if np.isfinite(r.prefactor) else ""
        lines.append(f"| {r.quantity} | {r.axis} | {r.regime} | {r.fit} | {r.window} | {r.n} |"
                     f" {r.exponent:.5f} | {r.stderr:.5f} | {r.theory:.5f} | {r.deviation_sigma:+.1f} |"
                     f" {pref} | {'yes' if r.compare else ''} |")
    return "\n".join(lines)
