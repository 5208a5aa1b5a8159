"""The model registry: every model of the ladder as an object, and the one place that maps
their names (as :mod:`leidensweep.geometry` does for geometries).

A :class:`Model` declares

* its ``name``, the ``geometries`` it supports and the ``presets`` it accepts;
* the extra point parameters it needs beyond lambda (:class:`Param`: none for the half-space
  rungs, ``lH_over_R`` and ``nu`` for the finite sphere), from which :meth:`Model.point`
  builds one validated :class:`Point` for the API, the CLI and configs alike (one rule, one
  error text) and :meth:`Model.key` the sweep key (named, variable length);
* whether it ``continues`` from an earlier solution (sweeps pass a guess);
* :meth:`Model.resolve` (a rung resolves to itself; ``auto`` to the cheapest rung whose
  measured error meets the accuracy), :meth:`Model.solve` and :meth:`Model.validity`
  (the physical assumptions of the model, :mod:`leidensweep.validity`);
* :meth:`Model.finish`, which turns a solver's raw result into the complete, frozen
  :class:`~leidensweep.solution.Solution` of a scene point (scales, rung, validity).

No other module compares model names: they ask a model object (``model.takes("nu")``,
``model.continues``, ``get(name)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .. import regimes, validity
from ..errors import ParameterError
from ..film import FilmProblem
from ..mesh import band, make_mesh
from ..geometry import SPHERE, Geometry
from ..geometry import get as get_geometry
from ..scales import Material, Scales, check_lambda
from ..settings import PRESETS, SolverSettings
from ..solution import Solution
from . import auto as ladder
from . import drop as drop_model
from . import fem as fem_model
from .halfspace import solve_halfspace

#: the film-mesh presets every model accepts; "reference" is the finite sphere's direct path,
#: "deformed" that path with the film on the deformed surface (lateral coupling, docs/fem.md)
MESH_PRESETS = tuple(PRESETS)


@dataclass(frozen=True)
class Param:
    """An extra point parameter of a model: its check and its allowed range as errors say it."""

    name: str
    allowed: str
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = True
    high_open: bool = True
    default: float | None = None   # None: not given unless the scene says (a dimensional call derives it)
    required: bool = False          # the model cannot solve without it
    free: bool = False              # set by the scene, not derived from the material (a drop's velocity)

    def check(self, value) -> float:
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParameterError(self.name, value, self.allowed) from None
        above = v > self.low if self.low_open else v >= self.low
        below = v < self.high if self.high_open else v <= self.high
        if not (math.isfinite(v) and above and below):
            raise ParameterError(self.name, value, self.allowed)
        return v


#: the finite sphere's point parameters: l_H/R (Table S1) and the Poisson ratio
LH_OVER_R = Param("lH_over_R", f"{regimes.FEM_MIN_LH_OVER_R:g} <= l_H/R < {regimes.FEM_MAX_LH_OVER_R}"
                  " (the finite sphere's range)", regimes.FEM_MIN_LH_OVER_R, regimes.FEM_MAX_LH_OVER_R,
                  low_open=False, required=True)
NU = Param("nu", "Poisson ratio, -1 < nu <= 0.5", -1.0, 0.5, high_open=False, default=0.5)


@dataclass(frozen=True)
class Point:
    """One validated scene point: lambda, the model's named point parameters, and for a
    dimensional call its material and scales."""

    lam: float
    params: tuple = ()                 # ((name, value), ...) in the model's order
    material: Material | None = None
    scales: Scales | None = None

    def get(self, name: str, default=None):
        return dict(self.params).get(name, default)

    @property
    def lH_over_R(self) -> float | None:
        """l_H/R of the scene: the scales' (dimensional), else the point parameter, else None."""
        if self.scales is not None:
            return self.scales.lH_over_R
        return self.get("lH_over_R")


def lam_key(lam: float) -> float:
    """lambda to 12 digits: points closer than that share one solve."""
    return float(f"{lam:.12e}")


@dataclass(frozen=True)
class Resolution:
    """What a model resolves a point to: the rung that solves it, its settings, the note
    that says why (auto), and the measured preset it chose (auto's half-space rungs)."""

    model: "Model"
    settings: SolverSettings
    note: str = ""
    preset: str | None = None


class Model:
    """Interface of a model of the ladder (see the module docstring)."""

    name: str
    geometries: tuple[str, ...] = ("sphere", "cylinder")
    presets: tuple[str, ...] = MESH_PRESETS
    continues: bool = False        # starts from an earlier solution when given one
    judges_itself: bool = False    # its results carry their own validity (else: validity(l_H/R, slenderness))
    film_mesh: bool = False         # its results depend on the half-space film mesh preset (a
                                    # second preset estimates their mesh error: fit's mesh check)
    reports_evidence: bool = False  # a numerical solve: residual and balances are worth printing

    # -- points --------------------------------------------------------------------------
    def params(self, geometry: Geometry) -> tuple[Param, ...]:
        """The extra point parameters this model needs on `geometry`."""
        return ()

    def requires(self, geometry) -> tuple[str, ...]:
        """Point parameters without which this model cannot solve (a lam sweep cannot give them)."""
        return tuple(p.name for p in self.params(get_geometry(geometry)) if p.required)

    def takes(self, name: str, geometry="sphere") -> bool:
        return any(p.name == name for p in self.params(get_geometry(geometry)))

    def point(self, lam=None, params: dict | None = None, material: dict | None = None,
              geometry="sphere", support_fraction: float = 0.0) -> Point:
        """Validate a scene point: lambda (with this model's point parameters) or the
        dimensional parameters (from which the point parameters follow).  One rule for the
        API, the CLI and configs; ParameterError naming the field on bad input.

        support_fraction F: a support carries F of the weight, so the film carries (1 - F) W:
        the scales (and lambda) are those of the weight (1 - F) W, i.e. of g (1 - F), the
        only way the weight enters (Table S1)."""
        g = get_geometry(geometry)
        params = {k: v for k, v in (params or {}).items() if v is not None}
        material = dict(material or {})
        mine = {p.name: p for p in self.params(g)}
        for k in [k for k in material if k in mine and mine[k].free]:  # keywords of the scene, not the material
            params.setdefault(k, material.pop(k))
        unknown = set(material) - set(Material.names())
        if unknown:
            name = sorted(unknown)[0]
            raise ParameterError(name, material[name], "a parameter among " + ", ".join(Material.names()))
        mine = {p.name: p for p in self.params(g)}
        for k in params:
            if k not in mine:
                takers = [m.name for m in REGISTRY.values() if m.takes(k, g)]
                raise ParameterError(k, params[k], f"only with model {' | '.join(takers) or 'none'}"
                                     f" (this scene's model is {self.name} on the {g.name})")
        if lam is not None:
            # a point parameter that is also a material parameter (nu) may come either way
            for k in list(material):
                if k in mine:
                    params.setdefault(k, material.pop(k))
            if material:
                raise ParameterError("lambda", lam, "either lambda or dimensional parameters, not both")
            if support_fraction:
                raise ParameterError("support_fraction", support_fraction, "0 with lambda (lambda already"
                                     " fixes the load; give the material instead)")
            # every parameter of the model has an entry (None: not given, no default)
            vals = tuple((p.name, p.check(params[p.name]) if p.name in params else p.default)
                         for p in mine.values())
            return Point(check_lambda(lam), vals)
        fixed = [k for k in params if not mine[k].free]
        if fixed:
            raise ParameterError(fixed[0], params[fixed[0]], "only with --lambda (a dimensional scene fixes it)")
        mat = Material(**material)
        sc = g.checked_scales(replace(mat, g=mat.g * (1.0 - support_fraction)) if support_fraction else mat)
        derived = {"lH_over_R": sc.lH_over_R, "nu": mat.nu}
        vals = tuple((p.name, p.check(params[p.name]) if p.name in params else
                      (p.default if p.free else derived[p.name])) for p in mine.values())
        return Point(sc.lam, vals, mat, sc)

    def key_names(self, geometry: Geometry) -> tuple[str, ...]:
        """Names of a sweep key's entries: lambda and the point parameters."""
        return ("lam",) + tuple(p.name for p in self.params(geometry))

    def key(self, point: Point) -> tuple:
        """The sweep key of a point: equal keys share one solve (12 significant digits;
        None where a parameter was not given)."""
        return (lam_key(point.lam),) + tuple(None if v is None else lam_key(v) for _, v in point.params)

    def point_of_key(self, key, geometry: Geometry) -> Point:
        """The (non-dimensional) point a sweep key stands for."""
        names = self.key_names(geometry)[1:]
        return Point(float(key[0]), tuple((n, None if v is None else float(v)) for n, v in zip(names, key[1:])))

    # -- solving -------------------------------------------------------------------------
    def resolve(self, point: Point, scene, settings: SolverSettings, finite_strain: bool = True) -> "Resolution":
        """The model that solves this point (a rung: itself) and its settings (finite_strain:
        whether auto may take the neo-Hookean sphere)."""
        return Resolution(self, settings)

    def label(self, scene, settings: SolverSettings, chosen_preset: str | None = None) -> str:
        """The rung as results and datasets name it (`model_used`)."""
        return self.name

    def solve(self, point: Point, scene, settings: SolverSettings, guess: Solution | None) -> Solution:
        raise NotImplementedError

    def problem(self, point: Point, scene, settings: SolverSettings):
        """The discrete film problem a numerical model solves at this point
        (:class:`leidensweep.film.FilmProblem`), or None for a closed form."""
        return None

    def cost(self, point: Point, scene, settings: SolverSettings) -> tuple[str, float, tuple | None, float]:
        """(rung label, seconds per point in a sweep, key of a build it shares or None (its
        first entry names the kind: "operator", "FE"), seconds of that build): the estimate a
        sweep prints before it starts.  From the ladder's measured median cost of the rung
        (docs/benchmarks_models.md)."""
        label = self.label(scene, settings)
        return label, ladder.rung_cost_s(label), None, 0.0

    def measured_errors(self, raw: Solution, point: Point, preset: str | None, nu: float) -> dict:
        """The measured relative error per quantity of this rung's result (benchmarks'
        tables, :mod:`leidensweep.models.auto`); empty where nothing was measured."""
        return {}

    def validity(self, lH_over_R: float | None, slender: float = math.nan) -> list[str]:
        """Warnings for a scene outside this model's assumptions (empty: valid)."""
        return validity.halfspace_warnings(lH_over_R) + validity.film_warnings(slender)

    def finish(self, raw: Solution, point: Point, rung: str, note: str = "") -> Solution:
        """The complete, frozen result of `point`: material, scales, rung and validity."""
        warns: list = []
        slender = math.nan
        if point.scales is not None or point.lH_over_R is not None:
            slender, warns = assess(self, point.scales, raw.h_center if raw.converged else math.nan, raw.lam,
                                    raw.geometry, point.lH_over_R)
        msg = f"{note}; {raw.message}" if note else raw.message
        return replace(raw, material=point.material, scales=point.scales, rung=rung, warnings=tuple(warns),
                       valid=not warns, message=msg, slenderness=slender, accuracy=accuracy_of(raw, point, rung))

    def __repr__(self) -> str:
        return f"<model {self.name}>"


class Rigid(Model):
    """The undeformed parabola, lubrication only: closed form (lambda >> 1)."""

    name = "rigid"

    def solve(self, point, scene, settings, guess):
        return scene.geo.solve_rigid(point.lam)


class Hertz(Model):
    """The Hertzian-limit asymptotics: contact profile Eq. S18, neck scalings Eq. S30."""

    name = "hertz"

    def solve(self, point, scene, settings, guess):
        return scene.geo.solve_hertz(point.lam)


class Halfspace(Model):
    """The coupled film problem of Eq. S12 with the half-space compliance (any lambda)."""

    name = "halfspace"
    continues = True
    reports_evidence = True
    film_mesh = True

    def label(self, scene, settings, chosen_preset=None):
        name = chosen_preset or scene.preset
        return f"halfspace:{name if settings.mesh == PRESETS.get(name) else 'custom'}"

    def solve(self, point, scene, settings, guess):
        return solve_halfspace(point.lam, settings, guess=guess, geometry=scene.geo)

    #: seconds to build the film operator of one mesh band (a cold solve, docs/benchmarks_fem.md)
    BUILD_S = 0.1

    def cost(self, point, scene, settings):
        label = self.label(scene, settings)
        lam_band = band(point.lam, settings.mesh.band_decades)   # one operator per mesh band
        return label, ladder.rung_cost_s(label), ("operator", scene.geo.name, lam_band), self.BUILD_S

    def measured_errors(self, raw, point, preset, nu):
        return ladder.with_model_errors(ladder.halfspace_errors(preset, raw.lam), raw.lam, point.lH_over_R, nu)

    def problem(self, point, scene, settings):
        return FilmProblem.halfspace(make_mesh(point.lam, settings.mesh, scene.geo), scene.geo)


class Fem(Model):
    """The finite elastic sphere (axisymmetric linear elasticity coupled to the film)."""

    name = "fem"
    geometries = ("sphere",)
    presets = MESH_PRESETS + ("reference", "deformed")
    reports_evidence = True

    def params(self, geometry):
        return (LH_OVER_R, NU) if geometry.name in self.geometries else ()

    def solve(self, point, scene, settings, guess):
        lr = point.lH_over_R
        if lr is None or not (regimes.FEM_MIN_LH_OVER_R <= lr < regimes.FEM_MAX_LH_OVER_R):
            raise ParameterError("lH_over_R", lr, f"{regimes.FEM_MIN_LH_OVER_R:g} <= l_H/R <"
                                 f" {regimes.FEM_MAX_LH_OVER_R} for model fem (or a dimensional call; below,"
                                 " the half-space model is the finite sphere)")
        st = replace(settings, method="newton")
        if scene.preset == "deformed":  # the film on the deformed surface (the paper's FE model)
            return fem_model.solve_fem_deformed(point.lam, lr, point.get("nu", 0.5), settings=st)[0]
        spec = fem_model.REFERENCE if scene.preset == "reference" else fem_model.FAST
        return fem_model.solve_fem(point.lam, lr, point.get("nu", 0.5), spec=spec, settings=st, start=None)

    #: seconds: one FE build of the corrected path's correction, a point that reuses it,
    #: a reference-path solve, a deformed-surface solve (docs/benchmarks_fem.md, docs/fem.md)
    COSTS = {"build": 2.0, "point": 0.025, "reference": 15.0, "deformed": 40.0}

    def cost(self, point, scene, settings):
        if scene.preset in ("reference", "deformed"):
            return self.name, self.COSTS[scene.preset], None, 0.0
        lam_band = band(point.lam, settings.mesh.band_decades)
        return self.name, self.COSTS["point"], ("FE", lam_band, point.lH_over_R, point.get("nu", 0.5)), self.COSTS["build"]

    def measured_errors(self, raw, point, preset, nu):
        path = (raw.settings.get("fem") or {}).get("path")
        deformed = path == "deformed"
        return ladder.with_model_errors(ladder.fem_errors(reference=path != "corrected"), raw.lam,
                                        point.lH_over_R, nu, finite_size=False, lateral=not deformed)

    def validity(self, lH_over_R, slender=math.nan):
        return validity.fem_warnings(lH_over_R) + validity.film_warnings(slender)

    def problem(self, point, scene, settings):
        return fem_model.corrected_problem(point.lam, point.lH_over_R, point.get("nu", 0.5), settings)[0]


#: the neo-Hookean sphere's point parameters: l_H/R over the range its coupled solve was
#: measured to converge in, and the Poisson ratio
NH_LH_OVER_R = Param("lH_over_R", f"{regimes.NH_MIN_LH_OVER_R:g} <= l_H/R <= {regimes.NH_MAX_LH_OVER_R:g}"
                     " (the neo-Hookean sphere's range)", regimes.NH_MIN_LH_OVER_R, regimes.NH_MAX_LH_OVER_R,
                     low_open=False, high_open=False, required=True)


class Neohookean(Model):
    """The large-deformation sphere: a compressible neo-Hookean solid, the film acting on its
    deformed surface (:mod:`leidensweep.models.neohookean`, docs/neohookean.md)."""

    name = "neohookean"
    geometries = ("sphere",)
    presets = MESH_PRESETS
    reports_evidence = True
    judges_itself = True     # one solve per point; its own result says where the film is loaded
    own_extent = True        # the film-extent rule is measured on the deformed surface (finish)
    #: wall-time cap of a solve when the scene sets none [s] (l_H/R = 0.9: ~130 s on one core;
    #: 0.975 below lambda = 1e-4, the lambda continuation: 200-340 s on a shared core)
    DEFAULT_CAP_S = 900.0
    #: measured cold solve time [s] against l_H/R (docs/neohookean.md's cost table, one core,
    #: lambda = 1e-4), for the sweep's estimate
    COST_LR, COST_S = (0.15, 0.5, 0.9, 0.975), (12.6, 23.1, 130.0, 162.0)

    def params(self, geometry):
        return (NH_LH_OVER_R, NU) if geometry.name in self.geometries else ()

    def label(self, scene, settings, chosen_preset=None):
        return f"{self.name}:{scene.preset if scene.preset in self.presets else 'default'}"

    def settings_for_scene(self, scene, settings):
        return settings if scene.max_time_s is not None else replace(settings, max_time_s=self.DEFAULT_CAP_S)

    def solve(self, point, scene, settings, guess):
        from . import neohookean as nh

        lr = NH_LH_OVER_R.check(point.lH_over_R)
        st = replace(self.settings_for_scene(scene, settings), method="newton")
        return nh.solve_neohookean(point.lam, lr, point.get("nu", 0.5), spec=nh.PRESET_MESHES[scene.preset], settings=st)

    def cost(self, point, scene, settings):
        import numpy as np

        from . import neohookean as nh

        scale = {"fast": 0.5, "default": 1.0, "fine": 2.5}.get(scene.preset, 1.0)
        seconds = float(np.interp(point.lH_over_R, self.COST_LR, self.COST_S)) * scale
        if point.lH_over_R > nh.CONTINUE_FROM and point.lam < nh.LAM_CONTINUE:
            # the continuation in lambda by decades below LAM_CONTINUE (Fig 2b's sweep, fast
            # mesh: 176-254 s at l_H/R 0.62-0.97, lambda 3e-10..5e-11, about the table's cost per decade)
            seconds *= 1.0 + math.log10(nh.LAM_CONTINUE / point.lam)
        return self.label(scene, settings), seconds, None, 0.0

    def validity(self, lH_over_R, slender=math.nan):
        return validity.neohookean_warnings(lH_over_R) + validity.film_warnings(slender)

    def measured_errors(self, raw, point, preset, nu):
        e = ladder.neohookean_error(point.lH_over_R, preset if preset in ladder.NEOHOOKEAN_ERROR_AT else "default")
        return {"h_center": e, "h_neck": e}

    def finish(self, raw, point, rung, note=""):
        out = super().finish(raw, point, rung, note)
        extra = validity.loaded_slope_warnings(raw.extras.get("loaded_slope", math.nan)) if raw.converged else []
        if extra:
            out = replace(out, warnings=out.warnings + tuple(extra), valid=False)
        return out


class Auto(Model):
    """The cheapest rung whose measured error meets the accuracy (:mod:`leidensweep.models.auto`);
    on the sphere, the finite sphere where the half-space models' finite-size error is too large,
    the neo-Hookean sphere where the linear sphere's finite-strain error is."""

    name = "auto"
    geometries = ("sphere",)  # the measured ladder and finite-size map are the sphere's
    film_mesh = True

    def params(self, geometry):
        if geometry.name not in FEM.geometries:
            return ()
        return (replace(LH_OVER_R, required=False), NU)

    def resolve(self, point, scene, settings, finite_strain: bool = True):
        """finite_strain False: the linear rungs only (infer: a neo-Hookean solve per sphere and
        pass would cost minutes)."""
        lr = point.lH_over_R if self.params(scene.geo) else None
        choice, _, note = ladder.choose(point.lam, scene.accuracy, lr, point.get("nu", 0.5),
                                        regimes.FEM_MAX_LH_OVER_R,
                                        regimes.NH_MAX_LH_OVER_R if finite_strain else None)
        rung, preset = split_rung(choice)
        if preset is not None:  # keep caps and tolerances, take the measured preset's mesh
            settings = replace(settings, mesh=PRESETS[preset])
        return Resolution(get(rung), settings, note, preset)

    def solve(self, point, scene, settings, guess):
        res = self.resolve(point, scene, settings)
        return res.model.solve(point, scene, res.settings, guess if res.model.continues else None)

    def cost(self, point, scene, settings):
        res = self.resolve(point, scene, settings)
        _, per, key, build = res.model.cost(point, scene, res.settings)
        return res.model.label(scene, res.settings, res.preset), per, key, build


def _free(name, allowed, low=0.0, high=math.inf, default=None, low_open=True, high_open=True):
    return Param(name, allowed, low, high, low_open, high_open, default, free=True)


class Drop(Model):
    """The sphere in time (:mod:`leidensweep.models.drop`): released, or lowered on a string,
    until it touches or settles; its result is the final state, with the outcome and event
    times as extras.  A drop depends on the whole material (its inertia and time scales),
    not on lambda alone, so its sweep key carries every material parameter."""

    name = "drop"
    geometries = ("sphere",)
    judges_itself = True  # validity from the run (quasi-static ratio, closest approach)
    PARAMS = (
        _free("velocity", "downward approach velocity [m/s], >= 0", 0.0, default=0.0, low_open=False),
        _free("height", "release height of the lowest point [m], > 0", default=1e-3),
        _free("contact_height", "touchdown gap [m], 0 < HC < height", default=1e-6),
        _free("t_end", "end time [s], > 0", default=1.0),
        _free("string_speed", "string lowering speed [m/s], > 0"),
        _free("string_stiffness", "string stiffness [N/m], > 0"),
        _free("ablation", "0 (off) or 1 (on)", 0.0, 1.0, 0.0, low_open=False, high_open=False),
        _free("stop_at_apex", "0 (decide a float when settled) or 1 (at the first apex)", 0.0, 1.0, 0.0,
              low_open=False, high_open=False),
    )

    def cost(self, point, scene, settings):
        return self.name, 1.0, None, 0.0   # about 1 s a run (docs/dynamics.md)

    def params(self, geometry):
        return self.PARAMS

    def point(self, lam=None, params=None, material=None, geometry="sphere", support_fraction: float = 0.0):
        if lam is not None:
            raise ParameterError("lambda", lam, "a dimensional scene for model drop (its inertia and time"
                                 " scales need the material)")
        return super().point(None, params, material, geometry, support_fraction)

    def key_names(self, geometry):
        return super().key_names(geometry) + Material.names()

    def key(self, point):
        return super().key(point) + tuple(float(v) for v in point.material.asdict().values())

    def point_of_key(self, key, geometry):
        n = len(self.PARAMS)
        mat = Material(**dict(zip(Material.names(), key[1 + n:])))
        return self.point(params={k: v for k, v in zip(self.key_names(geometry)[1:1 + n], key[1:1 + n])
                                  if v is not None}, material=mat.asdict(), geometry=geometry)

    def solve(self, point, scene, settings, guess):
        p = dict(point.params)
        ds = drop_model.DropScene(height=p["height"], velocity=p["velocity"], string_speed=p["string_speed"],
                                  string_stiffness=p["string_stiffness"], ablation=bool(p["ablation"]),
                                  contact_height=p["contact_height"], t_end=p["t_end"],
                                  support_fraction=scene.support_fraction)
        dset = drop_model.DropSettings(stop_at="apex" if p["stop_at_apex"] else "settle",
                                       rtol=scene.tol if scene.tol is not None else 1e-3)
        return drop_model.run_scene(point.material, point.scales, ds, "halfspace", settings, dset).solution()

    def finish(self, raw, point, rung, note=""):
        return replace(raw, material=point.material, scales=point.scales, rung=rung, valid=not raw.warnings,
                       message=f"{note}; {raw.message}" if note else raw.message)


RIGID, HERTZ, HALFSPACE, FEM, AUTO, DROP = Rigid(), Hertz(), Halfspace(), Fem(), Auto(), Drop()
NEOHOOKEAN = Neohookean()
#: every model, cheapest first (the order the CLI lists them)
REGISTRY: dict[str, Model] = {m.name: m for m in (RIGID, HERTZ, HALFSPACE, AUTO, FEM, NEOHOOKEAN, DROP)}
NAMES = tuple(REGISTRY)


def get(model: "str | Model") -> Model:
    """The model of a name (or the object itself); unknown names are refused here."""
    if isinstance(model, Model):
        return model
    try:
        return REGISTRY[model]
    except (KeyError, TypeError):
        raise ParameterError("model", model, " | ".join(NAMES)) from None


def for_geometry(geometry) -> tuple[str, ...]:
    """Names of the models that support a geometry."""
    g = get_geometry(geometry)
    return tuple(n for n, m in REGISTRY.items() if g.name in m.geometries)


def split_rung(rung: str) -> tuple[str, str | None]:
    """A rung label (`halfspace:default`, `fem`) as (model name, mesh preset or None)."""
    name, _, preset = str(rung).partition(":")
    return name, preset or None


def family(rung: str) -> Model:
    """The model of a rung label as results store it (`halfspace:default` -> halfspace)."""
    return get(split_rung(rung)[0])


def assess(model: "Model | str", scales: Scales | None, h_center: float, lam: float, geometry,
           lH_over_R: float | None = None) -> tuple[float, list]:
    """(film slenderness, validity warnings) of a point solved by `model` (or its rung
    label) whose l_H/R is known: a dimensional point (its scales), or a non-dimensional one
    of a model with l_H/R as a point parameter; h_center NaN for a failed solve.  The one
    validity path of single solves and of every point of a sweep."""
    m = model if isinstance(model, Model) else family(model)
    lr = scales.lH_over_R if scales is not None else lH_over_R
    slender = validity.slenderness(h_center, lam, lr, geometry) if math.isfinite(h_center) else math.nan
    extent = [] if getattr(m, "own_extent", False) else validity.extent_warnings(lam, lr, geometry)
    return slender, m.validity(lr, slender) + extent


def accuracy_of(raw: Solution, point: Point, rung: str) -> dict:
    """The measured relative error per quantity of this rung at this point (discretisation
    plus, with l_H/R, the model's finite-size and lateral-coupling errors); empty where
    nothing was measured (rigid, hertz, the cylinder, custom meshes, a failed solve)."""
    if get_geometry(raw.geometry) is not SPHERE or not raw.converged:
        return {}
    name, preset = split_rung(rung)
    nu = point.get("nu", point.material.nu if point.material is not None else 0.5)
    return REGISTRY[name].measured_errors(raw, point, preset, nu)


def solve_point(model: Model, point: Point, scene, settings: SolverSettings, guess=None) -> Solution:
    """Resolve, solve and finish one point: the complete result (the API and sweeps)."""
    res = model.resolve(point, scene, settings)
    rung = res.model
    raw = rung.solve(point, scene, res.settings, guess if rung.continues else None)
    return rung.finish(raw, point, rung.label(scene, res.settings, res.preset), res.note)
