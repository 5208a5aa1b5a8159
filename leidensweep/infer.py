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

from . import likelihood
from .api import solve
from .errors import ParameterError
from .executors import check_workers, default_workers, executor
from .measurements import Observations
from .models import registry
from .scales import LAM_MAX, LAM_MIN, UNITS as MATERIAL_UNITS, Material, check_lambda
from .lambda_table import ModelFailure, spline, table_for
from .scene import Scene, check_field
from .settings import Preset

#: Fitted parameters may move this factor from their start, each way (log parameters).
SPAN = 1e3
#: Finite-size passes (each one fem solve per sphere that needs it) before giving up.
MAX_FEM_PASSES = 4
#: Default cap on the estimated work of a fit [s] (`--max-time`).
MAX_TIME_S = 3600.0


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


class _WithRadii:
    """A validated Material's fields, with R an array of radii (for the vectorised scales)."""

    def __init__(self, material: Material, radii: np.ndarray):
        self.__dict__.update(material.asdict(), R=np.asarray(radii, float))


class Forward:
    """m(theta): the model gap of every observation, in metres."""

    def __init__(self, obs: Observations, base: dict, model: str, accuracy: float, geometry: str = "sphere",
                 preset: str = Preset.DEFAULT, workers: int | None = None):
        self.obs, self.base, self.accuracy = obs, dict(base), accuracy
        self.model = registry.get(model)
        g = Scene(geometry=geometry).geo
        # a model of lambda alone is tabulated itself; one with point parameters (fem, auto)
        # is the half-space table times the finite sphere's factors where they matter
        table_model = self.model if not self.model.params(g) else registry.HALFSPACE
        self.scene = Scene(model=table_model.name, geometry=geometry,
                           preset=preset if preset in table_model.presets else Preset.DEFAULT)
        self.auto = Scene(model=model, geometry=geometry, preset=preset, accuracy=accuracy)
        self.preset = preset
        self.table = table_for(self.scene, obs.kind == "profiles")
        # spheres of one radius are one scene: each is solved once, whatever the row count
        self.radii, self.first_sphere, self.radius_of = np.unique(np.asarray(obs.R, float), return_index=True,
                                                                  return_inverse=True)
        self._solves0 = self.table.solves
        self.ratio = np.ones(obs.n)
        self.fem_solves = 0
        self.nfev = 0
        self.workers = workers or default_workers()
        self.progress = lambda line: None

    def materials(self, theta: dict, radii=None) -> list[Material]:
        """The scene of each distinct radius (radii: the data's, :attr:`radii`, unless given)."""
        return [Material(**{**self.base, **theta, "R": float(R)}) for R in (self.radii if radii is None else radii)]

    def scales(self, theta: dict, radii=None):
        """The scales of each sphere (radii given: of each of those radii)."""
        sc = [self.scene.geo.checked_scales(m) for m in self.materials(theta, radii)]
        return sc if radii is not None else [sc[i] for i in self.radius_of]

    def radius_scales(self, theta: dict):
        """The scales of every distinct radius at once (a Scales of arrays): Eq. 4 and
        Table S1 are products of powers, so one call maps them all.  The scene is validated
        once (only R varies, and the data's radii are > 0); a lambda out of range is refused
        as for that one radius."""
        m = Material(**{**self.base, **theta, "R": float(self.radii[0])})
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            sc = self.scene.geo.scales(_WithRadii(m, self.radii))
        bad = ~((sc.lam >= LAM_MIN) & (sc.lam <= LAM_MAX))
        if bad.any():   # refused as `solve` refuses that radius, naming what differs from Table S2
            i = int(np.argmax(bad))
            self.scene.geo.checked_scales(m.replace(R=float(self.radii[i])))
            check_lambda(float(sc.lam[i]), f"R = {self.radii[i]:g}")
        return sc

    def predict(self, theta: dict, with_ratio: bool = True) -> np.ndarray:
        self.nfev += 1
        o = self.obs
        sc = self.radius_scales(theta)
        dH = sc.delta_H[self.radius_of]
        out = np.empty(o.n)
        if o.kind == "heights":
            hc, hn = self.table.heights(sc.lam)
            hc, hn = hc[self.radius_of], hn[self.radius_of]
            q = np.where(o.quantity == "h_center", hc[o.sphere], hn[o.sphere])
            out[:] = q * dH[o.sphere]
        else:
            for j, i in enumerate(self.radius_of):
                m = o.sphere == j
                out[m] = self.table.profile(sc.lam[i], o.r[m] / sc.l_H[i]) * sc.delta_H[i]
        return out * self.ratio if with_ratio else out

    def _radius_rungs(self, theta: dict) -> list[str]:
        table = self.scene.model_obj.label(self.scene, self.scene.settings())
        if self.model is self.scene.model_obj:   # a model of lambda alone: every radius is the table's
            return [table] * self.radii.size
        out = []
        for m in self.materials(theta):
            pt = self.model.point(material=m.asdict(), geometry=self.scene.geo)
            # the linear rungs only: a neo-Hookean solve per sphere and pass would cost minutes
            # (--model neohookean asks for it; docs/infer.md)
            rung = self.model.resolve(pt, self.auto, self.auto.settings(), finite_strain=False).model
            out.append(rung.label(self.auto, self.auto.settings()) if rung.params(self.scene.geo) else table)
        return out

    def rungs(self, theta: dict) -> list[str]:
        """The rung each sphere needs at theta: the model's own resolution (auto: the same
        choice as `solve`, from the measured maps); a half-space rung is this table's."""
        per_radius = self._radius_rungs(theta)
        return [per_radius[i] for i in self.radius_of]

    def solve_seconds(self, theta: dict) -> list[float]:
        """Cold seconds of each per-radius solve at theta (the distinct radii whose rung needs
        one): the rung's own cost estimate, its FE build included, since no two radii share
        one (fem about 2 s, neohookean 13-160 s by l_H/R: docs/neohookean.md)."""
        out = []
        for rung, mat in zip(self._radius_rungs(theta), self.materials(theta)):
            if not self.needs_solve(rung):
                continue
            fam = registry.family(rung)
            scene = Scene(model=fam.name, geometry=self.scene.geometry,
                          preset=self.preset if self.preset in fam.presets else Preset.DEFAULT)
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
        sphere (one fem solve per distinct radius, in parallel over them)."""
        self.ratio = np.ones(self.obs.n)
        base = self.predict(theta, with_ratio=False)
        o = self.obs
        mats = self.materials(theta)   # a radius's first sphere's rung stands for all of them
        todo = [(i, {**mats[i].asdict(), "model": registry.family(rungs[j]).name, "preset": self.preset})
                for i, j in enumerate(self.first_sphere) if self.needs_solve(rungs[j])]
        w = min(self.workers, len(todo))
        self.progress(f"infer: finite-size factors: {len(todo)} finite-sphere solve(s) on {max(w, 1)} worker(s)")
        if w > 1:
            with executor("process", workers=w) as ex:
                results = list(ex.map(_fem_solve, [m for _, m in todo]))
        else:
            results = [_fem_solve(m) for _, m in todo]
        for (i, _), (ok, msg, hc, hn, r, h, l_H, dH) in zip(todo, results):
            self.fem_solves += 1
            if not ok:
                raise ModelFailure(f"the finite-sphere solver did not converge for sphere {o.label[self.first_sphere[i]]}"
                                   f" ({msg})")
            m = self.radius_of[o.sphere] == i
            if o.kind == "heights":
                q = np.where(o.quantity[m] == "h_center", hc, hn)
            else:
                q = np.exp(spline(r, np.log(h))(o.r[m] / l_H)) * dH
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


def infer(obs: Observations, fit: list[str], fixed: dict | None = None, *, scene: Scene | None = None,
          model: str = "auto", accuracy: float | None = None, start: dict | None = None, geometry: str = "sphere",
          preset: str = "default", intervals: bool = True, workers: int | None = None,
          max_time_s: float = MAX_TIME_S, progress=None) -> Inference:
    """Fit the parameters `fit` (names of :class:`Material` fields) to the observations.

    fixed: values of other Material fields (SI); the rest take the Table S2 defaults.
    scene: a :class:`~leidensweep.scene.Scene` (its model, geometry, preset and accuracy), or
    those as the keywords model, geometry, preset and accuracy (not both).
    model: a rung of the ladder or "auto" (the finite sphere where the measured finite-size
    error exceeds `accuracy`, which defaults to :func:`default_accuracy`).
    start: starting values of fitted parameters (default: Table S2).
    max_time_s: refuse (before any fitting) a fit whose estimated work exceeds this
    (:func:`work_estimate`); progress: a callable given one line per stage (the CLI prints
    them on stderr).
    """
    t0 = time.perf_counter()
    if scene is not None:
        given = {k: v for k, v, d in (("model", model, "auto"), ("geometry", geometry, "sphere"),
                                      ("preset", preset, "default"), ("accuracy", accuracy, None)) if v != d}
        if given:
            k = sorted(given)[0]
            raise ParameterError(k, given[k], "given by the scene, not also as a keyword")
        model, geometry, preset, accuracy = scene.model, scene.geometry, scene.preset, scene.accuracy
    check_options(fit, start, model, accuracy, workers, max_time_s)
    fixed, defaults = _checked_inputs(obs, fit, fixed, model, geometry, preset)
    acc = default_accuracy(obs) if accuracy is None else float(accuracy)
    fw = Forward(obs, {**defaults, **fixed}, model, acc, geometry, preset, workers)
    say = progress or (lambda line: None)
    # said before any model work: a large file is never silent
    say(f"infer: read {obs.summary()} ({fw.radii.size} distinct radii); estimating the work")
    start = {**{k: getattr(Material(), k) for k in fit}, **(start or {})}
    _check_start_values(fit, start)
    obj = _Objective(fw, obs, fit, *_search_box(fit, start))
    _check_start(fw, obj.theta(obj.u0))
    est, line = work_estimate(fw, obj.theta(obj.u0), len(fit), intervals)
    if est > max_time_s:
        raise ParameterError("--max-time", f"{max_time_s:g} s", f">= the estimated work ({line});"
                             " raise --max-time, or fit fewer rows or spheres")
    say(f"infer: {obs.summary()}; estimated {line}")
    fw.progress = say
    try:
        res, rungs, converged, messages = _fit_passes(fw, obj.lsq, obj.u0, obj.theta)
    except ModelFailure as e:
        return _failed(str(e), fit, fixed, defaults, fw, acc, t0)
    edge = obj.at_edge(res.x)
    if edge:  # a minimum on the box is the box's, not the data's
        converged = False
        messages.append(", ".join(edge) + " stopped at the edge of the search box (" + ", ".join(
            f"a factor {SPAN:g} from the start {start[k]:g}" if k != "nu" else "the range -0.99..0.5"
            for k in edge) + "): start nearer the answer with --start")
    say(f"infer: fitted in {fw.nfev} model evaluations ({time.perf_counter() - t0:.1f} s)"
        + ("; profile-likelihood intervals" if intervals else ""))
    return _summary(obj, res, rungs, converged, messages, start, intervals, fixed, defaults, acc, geometry, t0)


@dataclass
class _Objective:
    """A fit's weighted residuals in its search coordinates u (ln theta for positive
    parameters), its box [lo, hi] and its least-squares solve."""

    fw: Forward
    obs: Observations
    fit: list
    logs: list
    u0: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    def theta(self, u) -> dict:
        return {k: (math.exp(v) if lg else float(v)) for k, v, lg in zip(self.fit, u, self.logs)}

    def resid(self, u, mask=None, uf=None):
        full = u if mask is None else _merge(uf, mask, u)
        try:
            m = self.fw.predict(self.theta(full))
        except ParameterError:
            return np.full(self.obs.n, 1e6)  # outside the accepted scenes: a wall, not a crash
        return (self.obs.y - m) / self.obs.sigma

    def lsq(self, u):
        from scipy.optimize import least_squares  # scipy.optimize only when fitting

        return least_squares(self.resid, u, bounds=(self.lo, self.hi), x_scale="jac", diff_step=1e-6,
                             xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=100 * (len(self.fit) + 1))

    def at_edge(self, u) -> list:
        """The fitted parameters that stopped on the search box."""
        return [k for k, v, a, b, lg in zip(self.fit, u, self.lo, self.hi, self.logs)
                if min(v - a, b - v) < (1e-6 if lg else 1e-9)]


def _summary(obj, res, rungs, converged, messages, start, intervals, fixed, defaults, acc, geometry, t0):
    """The Inference at the least-squares result: parameters, errors, warnings, prediction."""
    fw, obs, fit, u = obj.fw, obj.obs, obj.fit, res.x
    p = len(fit)
    r = obj.resid(u)
    chi2 = float(r @ r)
    cov = likelihood.cov(res.jac)
    th = obj.theta(u)
    params, warnings_ = _parameters(fit, obj.logs, obj.resid, u, cov, chi2, obj.lo, obj.hi, th, start, intervals)
    corr, rho = likelihood.correlation(fit, cov)
    warnings_ += likelihood.degeneracy_warnings(fit, rho, params)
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


def check_options(fit: list, start: dict, model: str = "auto", accuracy: float | None = None,
                  workers: int | None = None, max_time_s: float = MAX_TIME_S) -> None:
    """Refuse a fit's options before any data are read (one line naming the option): a
    model that has no steady gap to fit (drop), the accuracy, the workers, the work cap,
    and start values of parameters that are not fitted."""
    if not registry.get(model).steady:
        raise ParameterError("model", model, "a steady model (" + " | ".join(
            n for n, m in registry.REGISTRY.items() if m.steady) + "): a drop has no steady gap to fit")
    if accuracy is not None:
        check_field("accuracy", accuracy)
    check_workers(workers)
    if not (isinstance(max_time_s, (int, float)) and math.isfinite(max_time_s) and max_time_s > 0):
        raise ParameterError("--max-time", max_time_s, "a finite number of seconds > 0")
    bad = sorted(set(start or {}) - set(fit))
    if bad:
        raise ParameterError("start", bad[0], "a fitted parameter (" + ", ".join(fit) + ")")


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
        se = likelihood.stderr(res.jac)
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
            (a, b), opened = likelihood.profile_interval(resid, u, j, se_u[j], chi2, lo, hi)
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


def _failed(msg, fit, fixed, defaults, fw, acc, t0) -> Inference:
    nan = float("nan")
    params = {k: Parameter(k, nan, nan, (nan, nan), (True, True), k != "nu") for k in fit}
    return Inference(parameters=params, correlation={a: {b: nan for b in fit} for a in fit}, chi2=nan,
                     dof=fw.obs.n - len(fit), converged=False, message=msg, model_used={}, fixed=fixed,
                     defaults=defaults, warnings=[msg], nfev=fw.nfev,
                     model_solves=fw.table.solves - fw._solves0 + fw.fem_solves,
                     wall_time_s=time.perf_counter() - t0, accuracy=acc, predicted=None, rungs=[], curves={})
