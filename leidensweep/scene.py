"""The scene schema: which model, geometry, preset and solver settings a solve uses.

One :class:`Scene` is validated once (every field against its allowed range, then the
combinations) and then used by the API (:func:`leidensweep.solve`), the config files'
`[scene]` table (:mod:`leidensweep.config`) and the CLI.  The names of models, geometries,
presets and methods are defined here (geometries by their registry) and nowhere else.
"""

from __future__ import annotations

import numbers
from dataclasses import asdict, dataclass, fields, replace

from . import geometry as geo
from .errors import ParameterError
from .models import registry
from .settings import METHODS, Method, Preset, SolverSettings, settings_for

#: The model ladder, cheapest first (docs/physics.md), from the registry.
MODELS = registry.NAMES
GEOMETRIES = geo.NAMES
#: Every preset some model accepts ("reference": the finite sphere's direct FE path, with the
#: film mesh of "default"; "deformed": that path with the film on the deformed surface).
PRESET_NAMES = tuple(dict.fromkeys(str(p) for m in registry.REGISTRY.values() for p in m.presets))


def _real(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


#: field -> (check, allowed range as the error message gives it)
CHECKS = {
    "model": (lambda v: v in MODELS, " | ".join(MODELS)),
    "geometry": (lambda v: v in GEOMETRIES, " | ".join(GEOMETRIES)),
    "preset": (lambda v: v in PRESET_NAMES, " | ".join(PRESET_NAMES)),
    "method": (lambda v: v in METHODS, " | ".join(METHODS)),
    "accuracy": (lambda v: _real(v) and 0 < v < 1, "relative accuracy target of model = auto, 0 < accuracy < 1"),
    "tol": (lambda v: v is None or (_real(v) and 0 < v < 1), "scaled residual tolerance, 0 < tol < 1"),
    "max_iter": (lambda v: v is None or (isinstance(v, int) and not isinstance(v, bool) and v >= 1),
                 "Newton iteration cap per solve, integer >= 1"),
    "max_time_s": (lambda v: v is None or (_real(v) and v > 0), "wall-time cap per solve [s], > 0"),
    "refine": (lambda v: v is None or (_real(v) and 0.25 <= v <= 16),
               "uniform mesh refinement factor, 0.25 <= refine <= 16"),
    "relax": (lambda v: v is None or (_real(v) and 0 < v <= 1), "Picard under-relaxation, 0 < relax <= 1"),
    "support_fraction": (lambda v: _real(v) and 0 <= v < 1,
                         "fraction of the weight carried by a support, 0 <= F < 1 (dimensional scenes)"),
}


def check_field(name: str, value) -> None:
    """Refuse one scene value outside its allowed range (ParameterError naming the field)."""
    ok, allowed = CHECKS[name]
    try:
        good = ok(value)
    except TypeError:
        good = False
    if not good:
        raise ParameterError(name, value, allowed)


@dataclass(frozen=True)
class Scene:
    """What to solve with.  Optional numerical fields (None) take the preset's values."""

    model: str = "halfspace"
    geometry: str = "sphere"
    preset: str = Preset.DEFAULT
    method: str = "newton"
    accuracy: float = 1e-3
    tol: float | None = None
    max_iter: int | None = None
    max_time_s: float | None = None
    refine: float | None = None
    relax: float | None = None
    support_fraction: float = 0.0  # a support carries this share of the weight (steady: weight x (1 - F))

    def __post_init__(self):
        for f in fields(self):
            check_field(f.name, getattr(self, f.name))
        problem = self.combination_problem()
        if problem:
            raise ParameterError(*problem)

    def combination_problem(self) -> tuple[str, object, str] | None:
        """(field, value, allowed) of an invalid combination of valid fields, else None."""
        m = self.model_obj
        if self.geometry not in m.geometries:
            ok = registry.for_geometry(self.geometry)
            return ("model", self.model, f"one of {', '.join(ok)} for geometry"
                    f" {self.geometry} (the measured ladder and the finite sphere are the sphere's)")
        if self.preset not in m.presets:
            extra = [f"{p} is model {n}'s" for n, o in registry.REGISTRY.items() for p in o.presets
                     if p == self.preset]
            return ("preset", self.preset, " | ".join(m.presets) + f" for model {self.model}"
                    + (f" ({'; '.join(extra)})" if extra else ""))
        if self.relax is not None and self.method != Method.PICARD:
            return ("relax", self.relax, "only with method = picard")
        return m.scene_problem(self)

    @property
    def geo(self) -> geo.Geometry:
        return geo.get(self.geometry)

    @property
    def model_obj(self) -> registry.Model:
        """The registered model of this scene (:mod:`leidensweep.models.registry`)."""
        return registry.get(self.model)

    def settings(self) -> SolverSettings:
        """The SolverSettings of this scene: the preset plus explicit overrides."""
        over = {k: getattr(self, k) for k in ("tol", "max_iter", "max_time_s", "relax") if getattr(self, k) is not None}
        mesh_preset = self.preset if self.preset in registry.MESH_PRESETS else Preset.DEFAULT
        st = settings_for(mesh_preset, method=self.method, **over)
        if self.refine is not None:
            st = replace(st, mesh=replace(st.mesh, refine=st.mesh.refine * self.refine))
        return st

    def asdict(self) -> dict:
        return asdict(self)


#: the fields of a Scene (keywords of the API that build one)
SCENE_FIELDS = tuple(f.name for f in fields(Scene))

__all__ = ["Scene", "SCENE_FIELDS", "MODELS", "GEOMETRIES", "PRESET_NAMES", "METHODS", "check_field"]
