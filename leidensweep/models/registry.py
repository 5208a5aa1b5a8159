"""The model registry: the one place that maps model names to the model objects of
:mod:`.rungs` (as :mod:`leidensweep.geometry` does for geometries), and `auto`, the ladder's
dispatch to the cheapest rung whose measured error meets the accuracy.

No other module compares model names: they ask a model object (``model.takes("nu")``,
``model.continues``, ``get(name)``).  The interface is :mod:`.base`.
"""

from __future__ import annotations

from dataclasses import replace

from .. import regimes
from ..errors import named
from ..geometry import get as get_geometry
from ..scales import Scales
from ..settings import PRESETS, SolverSettings
from ..solution import Solution
from . import auto as ladder
from . import base
from .base import LH_OVER_R, MESH_PRESETS, NU, Model, Param, Point, Resolution, lam_key, split_rung  # noqa: F401
from .rungs import NH_LH_OVER_R, Drop, Fem, Halfspace, Hertz, Neohookean, Rigid  # noqa: F401


class Auto(Model):
    """The cheapest rung whose measured error meets the accuracy (:mod:`leidensweep.models.auto`);
    on the sphere, the finite sphere where the half-space models' finite-size error is too large,
    the neo-Hookean sphere where the linear sphere's finite-strain error is."""

    name = "auto"
    rank = 3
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
        model = get(rung)
        if preset is not None and model.film_mesh:  # keep caps and tolerances, take the measured preset's mesh
            settings = replace(settings, mesh=PRESETS[preset])
        return Resolution(model, settings, note, preset)

    def solve(self, point, scene, settings, guess):
        res = self.resolve(point, scene, settings)
        return res.model.solve(point, res.scene_for(scene), res.settings, guess if res.model.continues else None)

    def cost(self, point, scene, settings):
        res = self.resolve(point, scene, settings)
        _, per, key, build = res.model.cost(point, res.scene_for(scene), res.settings)
        return res.model.label(scene, res.settings, res.preset), per, key, build


RIGID, HERTZ, HALFSPACE, FEM, AUTO, DROP = Rigid(), Hertz(), Halfspace(), Fem(), Auto(), Drop()
NEOHOOKEAN = Neohookean()
#: every model, cheapest first (the order the CLI lists them)
REGISTRY: dict[str, Model] = {m.name: m for m in sorted((RIGID, HERTZ, HALFSPACE, AUTO, FEM, NEOHOOKEAN, DROP),
                                                        key=lambda m: m.rank)}
NAMES = tuple(REGISTRY)


def get(model: "str | Model") -> Model:
    """The model of a name (or the object itself); unknown names are refused here."""
    return named(REGISTRY, model, "model", Model)


def for_geometry(geometry) -> tuple[str, ...]:
    """Names of the models that support a geometry."""
    g = get_geometry(geometry)
    return tuple(n for n, m in REGISTRY.items() if g.name in m.geometries)


def family(rung: str) -> Model:
    """The model of a rung label as results store it (`halfspace:default` -> halfspace)."""
    return get(split_rung(rung)[0])


def assess(model: "Model | str", scales: Scales | None, h_center: float, lam: float, geometry,
           lH_over_R: float | None = None) -> tuple[float, list]:
    """:func:`leidensweep.models.base.assess` of a model or its rung label."""
    return base.assess(model if isinstance(model, Model) else family(model), scales, h_center, lam, geometry,
                       lH_over_R)



def accuracy_of(raw: Solution, point: Point, rung: str) -> dict:
    """The measured relative error per quantity of this rung at this point (discretisation
    plus, with l_H/R, the model's finite-size and lateral-coupling errors); empty where
    nothing was measured (rigid, hertz, the cylinder, custom meshes, a failed solve)."""
    return family(rung).accuracy(raw, point, rung)


def solve_point(model: Model, point: Point, scene, settings: SolverSettings, guess=None) -> Solution:
    """Resolve, solve and finish one point: the complete result (the API and sweeps)."""
    res = model.resolve(point, scene, settings)
    rung = res.model
    raw = rung.solve(point, res.scene_for(scene), res.settings, guess if rung.continues else None)
    return rung.finish(raw, point, rung.label(scene, res.settings, res.preset), res.note)
