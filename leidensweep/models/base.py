"""The model interface of the ladder (:class:`Model`), its validated scene point
(:class:`Point`, :class:`Param`) and the validity and accuracy every result is judged by.
The concrete models are :mod:`.rungs`; :mod:`.registry` maps their names.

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
from ..errors import ParameterError, within
from ..geometry import SPHERE, Geometry
from ..geometry import get as get_geometry
from ..scales import Material, Scales, check_lambda
from ..settings import PRESETS, SolverSettings
from ..solution import Solution
from . import auto as ladder

#: the film-mesh presets every model accepts; "reference" is the finite sphere's direct path,
#: "deformed" that path with the film on the deformed surface (lateral coupling, docs/fem.md)
MESH_PRESETS = tuple(str(p) for p in PRESETS)   # plain names: choices, messages, configs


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
    choices: tuple = ()             # a name among these, stored as its index (a sweep key is numbers)
    convert: object = None          # the parameter's own check (value -> value), instead of the range
    unit: str = "1"                 # SI unit a config's "number unit" string is read in

    def check(self, value) -> float | None:
        """The value as a point stores it: a float (a choice's index, a flag's 0/1), or None."""
        if self.convert is not None:
            if self.choices and _is_index(value, len(self.choices)):
                value = self.choices[int(value)]      # the stored form (from a sweep key)
            v = self.convert(value)
            if self.choices:
                return float(self.choices.index(v))
            return float(v) if isinstance(v, bool) else v
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParameterError(self.name, value, self.allowed) from None
        if not within(v, self.low, self.high, self.low_open, self.high_open):
            raise ParameterError(self.name, value, self.allowed)
        return v

    def decode(self, stored):
        """The value a point stores, as the model uses it (a choice's name)."""
        return self.choices[int(stored)] if self.choices and stored is not None else stored


def _is_index(value, n: int) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            and float(value).is_integer() and 0 <= value < n)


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

    def scene_for(self, scene):
        """The scene the chosen rung solves: a preset of its own FE mesh (the neo-Hookean
        sphere's) goes into the scene; a film-mesh preset is in the settings already."""
        return scene if self.preset is None or self.model.film_mesh else replace(scene, preset=self.preset)


class Model:
    """Interface of a model of the ladder (see the module docstring)."""

    name: str
    rank: int = 99                 # the order models are listed in, cheapest first
    geometries: tuple[str, ...] = ("sphere", "cylinder")
    presets: tuple[str, ...] = MESH_PRESETS
    continues: bool = False        # starts from an earlier solution when given one
    chunk_least: int = 1           # a sweep's chunks hold at least this many points (continuation)
    judges_itself: bool = False    # its results carry their own validity (else: validity(l_H/R, slenderness))
    film_mesh: bool = False         # its results depend on the half-space film mesh preset (a
                                    # second preset estimates their mesh error: fit's mesh check)
    reports_evidence: bool = False  # a numerical solve: residual and balances are worth printing
    steady: bool = True             # its result is a steady state (infer fits those; a drop's is not)
    #: its own per-point results (Solution.extras) as datasets store them: name -> (units, long_name)
    variables: dict = {}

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
                takers = [m.name for m in _models() if m.takes(k, g)]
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

    def scene_problem(self, scene) -> tuple | None:
        """(field, value, allowed) of a scene setting this model cannot use, else None."""
        return None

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
                       valid=not warns, message=msg, slenderness=slender, accuracy=self.accuracy(raw, point, rung))

    def accuracy(self, raw: Solution, point: Point, rung: str) -> dict:
        """The measured relative error per quantity of this rung at this point (discretisation
        plus, with l_H/R, the model's finite-size and lateral-coupling errors); empty where
        nothing was measured (rigid, hertz, the cylinder, custom meshes, a failed solve)."""
        if get_geometry(raw.geometry) is not SPHERE or not raw.converged:
            return {}
        nu = point.get("nu", point.material.nu if point.material is not None else 0.5)
        return self.measured_errors(raw, point, split_rung(rung)[1], nu)

    def __repr__(self) -> str:
        return f"<model {self.name}>"


def _models() -> list[Model]:
    """An instance of every concrete model class (each takes no arguments)."""
    out, todo = [], list(Model.__subclasses__())
    while todo:
        cls = todo.pop(0)
        todo += cls.__subclasses__()
        if isinstance(getattr(cls, "name", None), str):
            out.append(cls())
    return sorted(out, key=lambda m: m.rank)


def split_rung(rung: str) -> tuple[str, str | None]:
    """A rung label (`halfspace:default`, `fem`) as (model name, mesh preset or None)."""
    name, _, preset = str(rung).partition(":")
    return name, preset or None


def assess(model: "Model", scales: Scales | None, h_center: float, lam: float, geometry,
           lH_over_R: float | None = None) -> tuple[float, list]:
    """(film slenderness, validity warnings) of a point solved by `model` whose l_H/R is known: a dimensional point (its scales), or a non-dimensional one
    of a model with l_H/R as a point parameter; h_center NaN for a failed solve.  The one
    validity path of single solves and of every point of a sweep."""
    m = model
    lr = scales.lH_over_R if scales is not None else lH_over_R
    slender = validity.slenderness(h_center, lam, lr, geometry) if math.isfinite(h_center) else math.nan
    extent = [] if getattr(m, "own_extent", False) else validity.extent_warnings(lam, lr, geometry)
    return slender, m.validity(lr, slender) + extent
