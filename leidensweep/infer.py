"""Inference: material parameters from measured gap heights or profiles (docs/infer.md).

Owns the statistical model and the fit; reads nothing and writes nothing (measurements
come as :class:`~leidensweep.measurements.Observations`, the CLI prints and draws).

Statistical model: each measured gap y_i = m_i(theta) + e_i, e_i ~ N(0, sigma_i^2)
independent, m_i the steady solution of the scene (heights h(0), min h, or h(r) at the
measured radius, in metres).  The estimate minimises chi^2 = sum ((y_i - m_i)/sigma_i)^2
(``scipy.optimize.least_squares``, trust-region reflective) over the fitted parameters,
positive ones on a log scale.  Uncertainties:

* ``stderr``: from the Jacobian J of the weighted residuals at the optimum,
  cov = (J^T J)^-1 (sigma is known, so no rescaling by chi^2/dof), carried to the
  parameter by the delta method (theta * se(ln theta) for log parameters);
* ``interval``: the profile-likelihood interval {theta_j : min_others chi^2 <= chi^2_min + 1}
  (68.3 % for one parameter), found by bracketing and ``scipy.optimize.brentq``;
  it stays right where the Jacobian misleads (near-degenerate parameters);
* a warning when two parameters are correlated beyond |rho| > 0.99 or an interval is open
  (the data do not bound the parameter within a factor 1e3 of the start).

The model.  Every rung of the half-space ladder depends on lambda alone in Hertzian units, so
h~(0), min h~ and h~(r~) are tabulated once per fit on a fixed lambda grid (16 nodes per
decade, solved with continuation, extended on demand) and interpolated by local cubic
Hermite polynomials in ln lambda (a node, once solved, never changes, so neither does the
objective during a fit); a sphere's metres then follow from its scales (Table S1).  Spheres for which
`auto` (or `--model fem`) needs the finite sphere get a finite-size factor
m_fem/m_halfspace, computed by the fem solver at the current estimate and held fixed
during a least-squares pass; passes repeat until the estimate moves by less than 0.05 of
its standard error (at most 4), and the result says how many fem solves it took.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .cache import Cache
from .api import solve
from .errors import ParameterError
from .executors import default_workers, executor
from .measurements import Observations
from .models import registry
from .scales import UNITS as MATERIAL_UNITS, Material
from .scene import Scene

#: Fitted parameters may move this factor from their start, each way (log parameters).
SPAN = 1e3
#: Correlation beyond which two parameters are reported as not separately identifiable.
DEGENERATE_RHO = 0.99
#: The fixed grid of reduced radii on which profiles are tabulated: dense around the neck.
#: (disjoint pieces: knots a rounding error apart would make the spline through them wild)
R_GRID = np.r_[np.linspace(0, 0.8, 161)[:-1], np.linspace(0.8, 1.2, 801), np.linspace(1.2, 4, 561)[1:],
               np.linspace(4, 20, 161)[1:]]
PER_DECADE = 16
#: Finite-size passes (each one fem solve per sphere that needs it) before giving up.
MAX_FEM_PASSES = 4
#: Default cap on the estimated work of a fit [s] (`--max-time`).
MAX_TIME_S = 3600.0



def _spline(x, y):
    """A cubic spline (scipy.interpolate, ~0.4 s to import, loaded on first use)."""
    from scipy.interpolate import CubicSpline

    return CubicSpline(x, y)

class ModelFailure(RuntimeError):
    """The solver did not converge at a lambda the fit needed."""


#: lambda tables by (the whole frozen scene, profiles): repeated fits share their solves
TABLES = Cache("lambda tables", 8)


def table_for(scene: Scene, profiles: bool) -> "LambdaTable":
    """The process's table for this scene (in memory only: repeated fits share their solves)."""
    return TABLES.get((scene, profiles), lambda: LambdaTable(scene, profiles))


class LambdaTable:
    """h~(0), min h~ and (optionally) h~ on R_GRID as functions of lambda, for one rung of the
    half-space ladder, tabulated at 10^(k/16) and interpolated by cubic splines in ln lambda."""

    def __init__(self, scene: Scene, profiles: bool = False):
        self.scene, self.profiles = scene, profiles
        self.nodes: dict[int, tuple] = {}
        self.solves = 0

    def _ensure(self, lam_lo: float, lam_hi: float):
        k0 = math.floor(PER_DECADE * math.log10(lam_lo)) - 2
        k1 = math.ceil(PER_DECADE * math.log10(lam_hi)) + 2
        if self.nodes:
            k0, k1 = min(k0, min(self.nodes)), max(k1, max(self.nodes))
        missing = [k for k in range(k0, k1 + 1) if k not in self.nodes]
        if not missing:
            return
        # continuation outwards from the nodes already solved (or from the middle)
        have = sorted(self.nodes)
        mid = have[len(have) // 2] if have else (k0 + k1) // 2
        up = [k for k in missing if k >= mid]
        down = sorted((k for k in missing if k < mid), reverse=True)
        for seq in (up, down):
            guess = None
            for k in seq:
                nb = [j for j in (k - 1, k + 1) if j in self.nodes]
                guess = self.nodes[nb[0]][-1] if nb and guess is None else guess
                sol = solve(10.0 ** (k / PER_DECADE), scene=self.scene, guess=guess)
                self.solves += 1
                if not sol.converged:
                    raise ModelFailure(f"the {self.scene.model} solver did not converge at lambda = {sol.lam:.3g}"
                                       f" ({sol.message})")
                prof = None
                if self.profiles:
                    keep = sol.r <= R_GRID[-1] * 1.05
                    prof = _spline(sol.r[keep], np.log(sol.h[keep]))(R_GRID)
                self.nodes[k] = (math.log(sol.h_center), math.log(sol.h_neck), prof, sol)
                guess = sol

    def _hermite(self, lam: float, i: int):
        """Cubic Hermite interpolation in ln lambda between the two nodes around lam, slopes by
        central differences: local (a node added far away changes nothing here, so the
        objective stays fixed during a fit) and continuously differentiable."""
        x = PER_DECADE * math.log10(lam)
        k = math.floor(x)
        t = x - k
        f = [self.nodes[k + j][i] for j in (-1, 0, 1, 2)]
        d0, d1 = (f[2] - f[0]) / 2.0, (f[3] - f[1]) / 2.0
        t2, t3 = t * t, t * t * t
        return ((2 * t3 - 3 * t2 + 1) * f[1] + (t3 - 2 * t2 + t) * d0 + (-2 * t3 + 3 * t2) * f[2]
                + (t3 - t2) * d1)

    def heights(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(h~(0), min h~) at each lambda."""
        lam = np.asarray(lam, float)
        self._ensure(lam.min(), lam.max())
        hc = np.asarray([self._hermite(v, 0) for v in lam])
        hn = np.asarray([self._hermite(v, 1) for v in lam])
        return np.exp(hc), np.exp(hn)

    def profile(self, lam: float, rt: np.ndarray) -> np.ndarray:
        """h~ at reduced radii rt (<= 20) at one lambda."""
        self._ensure(lam, lam)
        logh = self._hermite(lam, 2)
        return np.exp(_spline(R_GRID, logh)(np.clip(rt, 0.0, R_GRID[-1])))


@dataclass
class Parameter:
    name: str
    value: float
    stderr: float
    interval: tuple[float, float]
    interval_open: tuple[bool, bool]
    log: bool

    def asdict(self) -> dict:
        return {"value": self.value, "stderr": self.stderr, "interval": list(self.interval),
                "interval_open": list(self.interval_open), "scale": "log" if self.log else "linear"}


@dataclass
class Inference:
    """What `infer` returns: estimates with errors and intervals, and the fit's evidence."""

    parameters: dict[str, Parameter]
    correlation: dict[str, dict[str, float]]
    chi2: float
    dof: int
    converged: bool
    message: str
    model_used: dict[str, int]
    fixed: dict[str, float]
    defaults: dict[str, float]
    warnings: list[str]
    nfev: int
    model_solves: int
    wall_time_s: float
    accuracy: float
    predicted: np.ndarray = field(repr=False, default=None)
    rungs: list = field(repr=False, default_factory=list)
    curves: dict = field(repr=False, default_factory=dict)

    @property
    def chi2_per_dof(self) -> float:
        return self.chi2 / self.dof if self.dof > 0 else float("nan")

    def asdict(self) -> dict:
        """The JSON contract of `infer --format json` (docs/datasets.md): non-finite values
        are None (null), numpy scalars plain numbers."""
        return _json_safe({"parameters": {k: p.asdict() for k, p in self.parameters.items()},
                "correlation": self.correlation, "chi2": self.chi2, "dof": self.dof,
                "chi2_per_dof": self.chi2_per_dof, "converged": self.converged, "message": self.message,
                "model_used": self.model_used, "fixed": self.fixed, "defaults": self.defaults,
                "warnings": self.warnings, "nfev": self.nfev, "model_solves": self.model_solves,
                "accuracy": self.accuracy, "wall_time_s": self.wall_time_s})


def _json_safe(v):
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


class Forward:
    """m(theta): the model gap of every observation, in metres."""

    def __init__(self, obs: Observations, base: dict, model: str, accuracy: float, geometry: str = "sphere",
                 preset: str = "default", workers: int | None = None):
        self.obs, self.base, self.accuracy = obs, dict(base), accuracy
        self.model = registry.get(model)
        g = Scene(geometry=geometry).geo
        # a model of lambda alone is tabulated itself; one with point parameters (fem, auto)
        # is the half-space table times the finite sphere's factors where they matter
        table_model = self.model if not self.model.params(g) else registry.HALFSPACE
        self.scene = Scene(model=table_model.name, geometry=geometry,
                           preset=preset if preset in table_model.presets else "default")
        self.auto = Scene(model=model, geometry=geometry, preset=preset, accuracy=accuracy)
        self.preset = preset
        self.table = table_for(self.scene, obs.kind == "profiles")
        self._solves0 = self.table.solves
        self.ratio = np.ones(obs.n)
        self.fem_solves = 0
        self.nfev = 0
        self.workers = workers or default_workers()
        self.progress = lambda line: None

    def materials(self, theta: dict, radii=None) -> list[Material]:
        """The scene of each sphere (radii: the data's unless given)."""
        return [Material(**{**self.base, **theta, "R": float(R)}) for R in (self.obs.R if radii is None else radii)]

    def scales(self, theta: dict, radii=None):
        return [self.scene.geo.checked_scales(m) for m in self.materials(theta, radii)]

    def predict(self, theta: dict, with_ratio: bool = True) -> np.ndarray:
        self.nfev += 1
        sc = self.scales(theta)
        o = self.obs
        lam = np.asarray([s.lam for s in sc])
        dH = np.asarray([s.delta_H for s in sc])
        out = np.empty(o.n)
        if o.kind == "heights":
            hc, hn = self.table.heights(lam)
            q = np.where(o.quantity == "h_center", hc[o.sphere], hn[o.sphere])
            out[:] = q * dH[o.sphere]
        else:
            for j, s in enumerate(sc):
                m = o.sphere == j
                out[m] = self.table.profile(s.lam, o.r[m] / s.l_H) * s.delta_H
        return out * self.ratio if with_ratio else out

    def rungs(self, theta: dict) -> list[str]:
        """The rung each sphere needs at theta: the model's own resolution (auto: the same
        choice as `solve`, from the measured maps); a half-space rung is this table's."""
        table = self.scene.model_obj.label(self.scene, self.scene.settings())
        out = []
        for m in self.materials(theta):
            pt = self.model.point(material=m.asdict(), geometry=self.scene.geo)
            # the linear rungs only: a neo-Hookean solve per sphere and pass would cost minutes
            # (--model neohookean asks for it; docs/infer.md)
            rung = self.model.resolve(pt, self.auto, self.auto.settings(), finite_strain=False).model
            out.append(rung.label(self.auto, self.auto.settings()) if rung.params(self.scene.geo) else table)
        return out

    def solve_seconds(self, theta: dict) -> list[float]:
        """Cold seconds of each per-sphere solve at theta (the spheres whose rung needs one):
        the rung's own cost estimate, its FE build included, since no two spheres share one
        (fem about 2 s, neohookean 13-160 s by l_H/R: docs/neohookean.md)."""
        out = []
        for rung, mat in zip(self.rungs(theta), self.materials(theta)):
            if not self.needs_solve(rung):
                continue
            fam = registry.family(rung)
            scene = Scene(model=fam.name, geometry=self.scene.geometry,
                          preset=self.preset if self.preset in fam.presets else "default")
            _, per_point, _, build = fam.cost(fam.point(material=mat.asdict(), geometry=self.scene.geo), scene,
                                              scene.settings())
            out.append(per_point + build)
        return out

    @staticmethod
    def needs_solve(rung: str) -> bool:
        """Whether a sphere's rung is solved per sphere (a model with point parameters: fem)
        rather than read from the lambda table."""
        return bool(registry.family(rung).params(Scene().geo))

    def update_ratio(self, theta: dict, rungs: list[str]):
        """Finite-size factors m_fem / m_table at theta for the spheres that need the finite
        sphere (one fem solve each, in parallel over the spheres)."""
        self.ratio = np.ones(self.obs.n)
        base = self.predict(theta, with_ratio=False)
        o = self.obs
        todo = [(j, {**mat.asdict(), "model": registry.family(rung).name, "preset": self.preset})
                for j, (rung, mat) in enumerate(zip(rungs, self.materials(theta))) if self.needs_solve(rung)]
        w = min(self.workers, len(todo))
        self.progress(f"infer: finite-size factors: {len(todo)} finite-sphere solve(s) on {max(w, 1)} worker(s)")
        if w > 1:
            with executor("process", workers=w) as ex:
                results = list(ex.map(_fem_solve, [m for _, m in todo]))
        else:
            results = [_fem_solve(m) for _, m in todo]
        for (j, _), (ok, msg, hc, hn, r, h, l_H, dH) in zip(todo, results):
            self.fem_solves += 1
            if not ok:
                raise ModelFailure(f"the finite-sphere solver did not converge for sphere {o.label[j]} ({msg})")
            m = o.sphere == j
            if o.kind == "heights":
                q = np.where(o.quantity[m] == "h_center", hc, hn)
            else:
                q = np.exp(_spline(r, np.log(h))(o.r[m] / l_H)) * dH
            self.ratio[m] = q / base[m]


def _fem_solve(scene: dict) -> tuple:
    """One finite-sphere solve (a pool task; `scene`: model, preset and material):
    (converged, message, h_center_m, h_neck_m, r~, h~, l_H, delta_H)."""
    sol = solve(**scene)
    return (bool(sol.converged), sol.message, sol.h_center_m, sol.h_neck_m, sol.r, sol.h, sol.scales.l_H,
            sol.scales.delta_H)


def default_accuracy(obs: Observations) -> float:
    """A third of the smallest relative noise sigma/y of the data, in [1e-4, 0.1]: the model
    error `auto` may spend without showing up against the noise."""
    return float(np.clip(np.min(obs.sigma / obs.y) / 3.0, 1e-4, 0.1))


def _check_names(fit, fixed):
    names = Material.names()
    for n in list(fit) + list(fixed):
        if n not in names:
            raise ParameterError("fit" if n in fit else "fixed", n, "a parameter among " + ", ".join(names))
    both = sorted(set(fit) & set(fixed))
    if both:
        raise ParameterError("fixed", both[0], "a parameter that is not also fitted")
    if not fit:
        raise ParameterError("fit", "", "at least one parameter to fit, e.g. E,delta_T")
    if len(set(fit)) != len(fit):
        raise ParameterError("fit", ",".join(fit), "each parameter once")
    if "R" in fit:
        raise ParameterError("fit", "R", "a material parameter (R is measured: a data column or --fixed R=...)")


def infer(obs: Observations, fit: list[str], fixed: dict | None = None, *, model: str = "auto",
          accuracy: float | None = None, start: dict | None = None, geometry: str = "sphere",
          preset: str = "default", intervals: bool = True, workers: int | None = None,
          max_time_s: float = MAX_TIME_S, progress=None) -> Inference:
    """Fit the parameters `fit` (names of :class:`Material` fields) to the observations.

    fixed: values of other Material fields (SI); the rest take the Table S2 defaults.
    model: a rung of the ladder or "auto" (the finite sphere where the measured finite-size
    error exceeds `accuracy`, which defaults to :func:`default_accuracy`).
    start: starting values of fitted parameters (default: Table S2).
    max_time_s: refuse (before any fitting) a fit whose estimated work exceeds this
    (:func:`work_estimate`); progress: a callable given one line per stage (the CLI prints
    them on stderr).
    """
    t0 = time.perf_counter()
    fixed, defaults = _checked_inputs(obs, fit, fixed, model, geometry, preset)
    p = len(fit)
    acc = default_accuracy(obs) if accuracy is None else float(accuracy)
    fw = Forward(obs, {**defaults, **fixed}, model, acc, geometry, preset, workers)
    start = {**{k: getattr(Material(), k) for k in fit}, **(start or {})}
    _check_start_values(fit, start)
    logs, u0, lo, hi = _search_box(fit, start)

    def theta(u):
        return {k: (math.exp(v) if lg else float(v)) for k, v, lg in zip(fit, u, logs)}

    say = progress or (lambda line: None)
    _check_start(fw, theta(u0))
    est, line = work_estimate(fw, theta(u0), p, intervals)
    if est > max_time_s:
        raise ParameterError("--max-time", f"{max_time_s:g} s", f">= the estimated work ({line});"
                             " raise --max-time, or fit fewer rows or spheres")
    say(f"infer: {obs.summary()}; estimated {line}")
    fw.progress = say

    def resid(u, mask=None, uf=None):
        full = u if mask is None else _merge(uf, mask, u)
        try:
            m = fw.predict(theta(full))
        except ParameterError:
            return np.full(obs.n, 1e6)  # outside the accepted scenes: a wall, not a crash
        return (obs.y - m) / obs.sigma

    from scipy.optimize import least_squares  # scipy.optimize only when fitting

    def lsq(u):
        return least_squares(resid, u, bounds=(lo, hi), x_scale="jac", diff_step=1e-6,
                             xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=100 * (p + 1))

    try:
        res, rungs, converged, messages = _fit_passes(fw, lsq, u0, theta)
    except ModelFailure as e:
        return _failed(str(e), fit, fixed, defaults, fw, acc, t0)
    u = res.x
    edge = [k for k, v, a, b, lg in zip(fit, u, lo, hi, logs) if min(v - a, b - v) < (1e-6 if lg else 1e-9)]
    if edge:  # a minimum on the box is the box's, not the data's
        converged = False
        messages.append(", ".join(edge) + " stopped at the edge of the search box (" + ", ".join(
            f"a factor {SPAN:g} from the start {start[k]:g}" if k != "nu" else "the range -0.99..0.5"
            for k in edge) + "): start nearer the answer with --start")
    r = resid(u)
    chi2 = float(r @ r)
    cov = _cov(res.jac)
    th = theta(u)
    say(f"infer: fitted in {fw.nfev} model evaluations ({time.perf_counter() - t0:.1f} s)"
        + ("; profile-likelihood intervals" if intervals else ""))
    params, warnings_ = _parameters(fit, logs, resid, u, cov, chi2, lo, hi, th, start, intervals)
    corr, rho = _correlation(fit, cov)
    warnings_ += _degeneracy_warnings(fit, rho, params)
    if chi2 / max(obs.n - p, 1) > 3.0 and obs.n > p:
        warnings_.append(f"chi^2/dof = {chi2 / (obs.n - p):.3g}: the model does not describe these data within their"
                         " errors (a wrong fixed parameter, underestimated sigma, or the wrong model)")
    warnings_ += _validity_warnings(fw, th, rungs, geometry)
    used = {rg: rungs.count(rg) for rg in dict.fromkeys(rungs)}
    pred = fw.predict(th)  # before nfev is read: it counts this evaluation too
    return Inference(parameters=params, correlation=corr, chi2=chi2, dof=obs.n - p, converged=converged,
                     message="; ".join(messages), model_used=used, fixed=fixed, defaults=defaults,
                     warnings=warnings_, nfev=fw.nfev, model_solves=fw.table.solves - fw._solves0 + fw.fem_solves,
                     wall_time_s=time.perf_counter() - t0, accuracy=acc, predicted=pred, rungs=rungs,
                     curves=_curves(fw, th))


def work_estimate(fw: "Forward", theta0: dict, p: int, intervals: bool) -> tuple[float, str]:
    """(typical seconds, one line) of a fit: one model evaluation timed at the start, times
    the evaluations a fit typically takes (20 (p + 1) per least-squares pass, up to 3
    passes, 40 per parameter for the profile intervals), plus one solve per pass for each
    sphere whose rung needs one (:meth:`Forward.solve_seconds` each), shared over the workers."""
    t = time.perf_counter()
    fw.predict(theta0)
    t_eval = time.perf_counter() - t
    solve_s = fw.solve_seconds(theta0)
    n_fem = len(solve_s)
    passes = 3 if n_fem else 1
    n_eval = 20 * (p + 1) * passes + (40 * p if intervals else 0)
    fem_s = passes * sum(solve_s) / max(1, min(fw.workers, n_fem or 1))
    total = n_eval * t_eval + fem_s
    return total, (f"{total:.3g} s ({n_eval} model evaluations of {t_eval * 1e3:.3g} ms,"
                   f" {n_fem * passes} finite-sphere solves of ~{sum(solve_s) / max(n_fem, 1):.2g} s"
                   f" on {fw.workers} worker(s))")


def _check_start_values(fit, start: dict) -> None:
    """Start values inside their parameter's domain (one clear error, never a clip): > 0 and
    finite for the log parameters, nu in -0.99..0.5."""
    for k in fit:
        v = start[k]
        if k == "nu":
            if not (isinstance(v, (int, float)) and -0.99 <= v <= 0.5):
                raise ParameterError(f"--start {k}", v, "-0.99 <= nu <= 0.5 (the fit's range of nu)")
        elif not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ParameterError(f"--start {k}", v, f"a finite value > 0 [{MATERIAL_UNITS.get(k, '')}]")


def _check_start(fw: Forward, theta0: dict) -> None:
    """The start must be a valid scene: one clear error if not."""
    try:
        fw.predict(theta0)
    except ParameterError as e:
        raise ParameterError(e.field, e.value, e.allowed, hint="at the start of the fit: set --start") from None


def _checked_inputs(obs, fit, fixed, model, geometry, preset):
    """(fixed values, Table S2 defaults of the rest), refusing bad names, ranges or too few data."""
    fixed = dict(fixed or {})
    fixed.pop("R", None)
    _check_names(fit, fixed)
    Scene(model=model, geometry=geometry, preset=preset)  # validates the names
    if obs.n < len(fit):
        raise ParameterError("DATA", f"{obs.n} measured value(s)",
                             f">= {len(fit)}, one per fitted parameter ({', '.join(fit)})")
    Material(**fixed)  # ranges
    defaults = {k: v for k, v in Material().asdict().items() if k not in fit and k not in fixed and k != "R"}
    return fixed, defaults


def _search_box(fit, start):
    """(log scale per parameter, start, lower and upper bounds) of the fit's variables:
    ln theta within a factor SPAN of the start (nu linear on its range)."""
    logs = [k != "nu" for k in fit]
    u0 = np.asarray([math.log(start[k]) if lg else start[k] for k, lg in zip(fit, logs)])
    lo = np.where(logs, u0 - math.log(SPAN), -0.99)
    hi = np.where(logs, u0 + math.log(SPAN), 0.5)
    return logs, np.clip(u0, lo + 1e-9, hi - 1e-9), lo, hi


def _fit_passes(fw: Forward, lsq, u0, theta):
    """Least squares with the table alone (finite-size factors 1: cheap, and close to the
    answer), then passes with the finite sphere's factors held fixed, until the estimate
    moves by < 0.05 standard errors and the rungs stay.  (result, rungs, converged, messages)."""
    messages, converged = [], True
    res = lsq(u0)
    u = res.x
    rungs = fw.rungs(theta(u))
    passes = 0
    while any(fw.needs_solve(rg) for rg in rungs):
        if passes == MAX_FEM_PASSES:
            converged = False
            messages.append(f"the finite-size factors did not settle in {MAX_FEM_PASSES} passes")
            break
        u_at = u
        fw.update_ratio(theta(u_at), rungs)
        passes += 1
        res = lsq(u)
        u = res.x
        se = _stderr(res.jac)
        moved = np.abs(u - u_at) / np.where(np.isfinite(se) & (se > 0), se, np.inf)
        new_rungs = fw.rungs(theta(u))
        if np.all(moved < 0.05) and new_rungs == rungs:
            kinds = "/".join(sorted({registry.family(rg).name for rg in rungs if fw.needs_solve(rg)}))
            messages.append(f"finite-size factors from {fw.fem_solves} {kinds} solves in {passes} pass(es),"
                            f" the last within {moved.max():.2g} standard errors of the estimate")
            break
        rungs = new_rungs
    converged &= bool(res.success)
    messages.insert(0, res.message.rstrip(".").replace("`", ""))
    return res, rungs, converged, messages


def _parameters(fit, logs, resid, u, cov, chi2, lo, hi, th, start, intervals):
    """Each fitted parameter with its Jacobian error and profile-likelihood interval, and a
    warning for each side the data leave open."""
    se_u = np.sqrt(np.diag(cov))
    params, warnings_ = {}, []
    for j, (k, lg) in enumerate(zip(fit, logs)):
        if intervals:
            (a, b), opened = _profile_interval(resid, u, j, se_u[j], chi2, lo, hi)
        else:
            # without the profile likelihood: the Jacobian's +-1 sigma (in ln theta for log parameters)
            (a, b), opened = (u[j] - se_u[j], u[j] + se_u[j]), (False, False)
        conv = (lambda v: math.exp(min(v, 700.0)) if np.isfinite(v) else (math.inf if v > 0 else 0.0)) if lg else float
        params[k] = Parameter(k, th[k], th[k] * se_u[j] if lg else se_u[j], (conv(a), conv(b)), opened, lg)
        if any(opened):
            side = " and ".join(s for s, o in zip(("below", "above"), opened) if o)
            where = f"within a factor {SPAN:g} of the start, {start[k]:g}" if lg else "within its range -0.99..0.5"
            warnings_.append(f"{k} is not bounded {side} by these data ({where})")
    return params, warnings_


def _correlation(fit, cov):
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = cov / np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
    return {a: {b: float(rho[i, j]) for j, b in enumerate(fit)} for i, a in enumerate(fit)}, rho


def _degeneracy_warnings(fit, rho, params) -> list[str]:
    out = []
    for i in range(len(fit)):
        for j in range(i + 1, len(fit)):
            r_ij = rho[i, j]
            if not np.isfinite(r_ij) or abs(r_ij) > DEGENERATE_RHO:
                unbounded = (not np.isfinite(r_ij) or abs(r_ij) > 0.999
                             or any(params[fit[i]].interval_open) or any(params[fit[j]].interval_open))
                inflation = 1.0 / math.sqrt(max(1.0 - r_ij**2, 1e-300)) if np.isfinite(r_ij) else math.inf
                head = "are not separately identifiable from" if unbounded else "are nearly degenerate in"
                out.append(f"{fit[i]} and {fit[j]} {head} these data (correlation {r_ij:+.4f}: each error is"
                           f" {inflation:.3g}x what it would be with the other fixed); mainly a combination"
                           " of them is measured: add neck heights, whole profiles or a wider spread of"
                           " radii, or fix one")
    return out


def _validity_warnings(fw: Forward, th: dict, rungs: list, geometry) -> list[str]:
    """Each sphere outside the validity of its rung at the estimate."""
    sc = fw.scales(th)
    hc = fw.table.heights(np.asarray([s.lam for s in sc]))[0]
    out = []
    for j, s in enumerate(sc):
        _, why = registry.assess(rungs[j], s, hc[j], s.lam, geometry)
        if why:
            out.append(f"sphere {fw.obs.label[j]} (R = {fw.obs.R[j]:g} m): {why[0]}")
    return out


def _curves(fw: Forward, th: dict) -> dict:
    """The fitted model on fine grids for the figure: heights against R (the finite-size
    factors interpolated in ln R between the spheres), or each profile against r."""
    o = fw.obs
    if o.kind == "heights":
        Rg = np.geomspace(o.R.min() / 1.1, o.R.max() * 1.1, 120)
        sc = fw.scales(th, Rg)
        hc, hn = fw.table.heights(np.asarray([s.lam for s in sc]))
        dH = np.asarray([s.delta_H for s in sc])
        out = {"R": Rg}
        for q, v in (("h_center", hc), ("h_neck", hn)):
            m = o.quantity == q
            if m.any():
                lr, rat = np.log(o.R[o.sphere[m]]), fw.ratio[m]
                k = np.argsort(lr)
                out[q] = v * dH * np.interp(np.log(Rg), lr[k], rat[k])
        return out
    out = {"r": [], "h": []}
    for j, s in enumerate(fw.scales(th)):
        m = o.sphere == j
        rg = np.linspace(0.0, o.r[m].max() * 1.05, 300)
        rat = np.interp(rg, np.sort(o.r[m]), fw.ratio[m][np.argsort(o.r[m])])
        out["r"].append(rg)
        out["h"].append(fw.table.profile(s.lam, rg / s.l_H) * s.delta_H * rat)
    return out


def _merge(uf, mask, u):
    out = uf.copy()
    out[mask] = u
    return out


def _cov(J):
    """(J^T J)^-1 by SVD; a direction the data do not constrain gets an infinite variance."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    inv = np.where(s > s[0] * 1e-12, 1.0 / np.where(s > 0, s, 1.0) ** 2, np.inf) if s.size else s
    with np.errstate(invalid="ignore"):
        return (Vt.T * inv) @ Vt if np.all(np.isfinite(inv)) else np.full((J.shape[1],) * 2, np.inf)


def _stderr(J):
    return np.sqrt(np.diag(_cov(J)))


def _profile_interval(resid, u_hat, j, se, chi2_min, lo, hi):
    """The Delta chi^2 = 1 interval of parameter j, minimising over the others at each value."""
    from scipy.optimize import brentq, least_squares

    others = np.arange(u_hat.size) != j
    warm = {-1: u_hat[others].copy(), 1: u_hat[others].copy()}

    def prof(t, d):
        uf = u_hat.copy()
        uf[j] = t
        if not others.any():
            r = resid(uf)
            return float(r @ r) - chi2_min - 1.0
        # from the last profile point and from the estimate: a warm start alone can stall where
        # the other parameter's effect is stationary (nu = 0 in E / (1 - nu^2))
        best = None
        for x0 in (warm[d], u_hat[others]):
            res = least_squares(lambda v: resid(v, others, uf), x0, bounds=(lo[others], hi[others]),
                                x_scale="jac", diff_step=1e-6, xtol=1e-10, ftol=1e-10)
            if best is None or res.cost < best.cost:
                best = res
            if np.array_equal(warm[d], u_hat[others]):
                break
        warm[d] = best.x
        return float(best.fun @ best.fun) - chi2_min - 1.0

    ends, opened = [], []
    for d in (-1, 1):
        step = se if np.isfinite(se) and se > 0 else 0.1
        step = min(max(step, 1e-6), 1.0)
        a, fa = u_hat[j], -1.0
        bound = lo[j] if d < 0 else hi[j]
        end, op = bound, True
        for _ in range(40):
            b = a + d * step
            if (b - bound) * d >= 0:
                b = bound
            fb = prof(b, d)
            if fb >= 0:
                known = {a: fa, b: fb}  # the inner minimum is warm-started: reuse the bracket's values

                def g(t):
                    return known[t] if t in known else prof(t, d)

                tol = 1e-4 * min(max(se, 1e-6), 1.0) if np.isfinite(se) else 1e-4
                end, op = brentq(g, min(a, b), max(a, b), xtol=tol), False
                break
            if b == bound:
                break
            a, fa, step = b, fb, step * 2.0
        ends.append(end)
        opened.append(op)
    return (ends[0], ends[1]), (opened[0], opened[1])


def _failed(msg, fit, fixed, defaults, fw, acc, t0) -> Inference:
    nan = float("nan")
    params = {k: Parameter(k, nan, nan, (nan, nan), (True, True), k != "nu") for k in fit}
    return Inference(parameters=params, correlation={a: {b: nan for b in fit} for a in fit}, chi2=nan,
                     dof=fw.obs.n - len(fit), converged=False, message=msg, model_used={}, fixed=fixed,
                     defaults=defaults, warnings=[msg], nfev=fw.nfev,
                     model_solves=fw.table.solves - fw._solves0 + fw.fem_solves,
                     wall_time_s=time.perf_counter() - t0, accuracy=acc, predicted=None, rungs=[], curves={})
