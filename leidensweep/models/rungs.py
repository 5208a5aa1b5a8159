"""The models of the ladder, each a thin :class:`~.base.Model` over the solvers of the layers
below: the closed forms (rigid, hertz), the half-space film solve, the finite linear sphere
(coupling.steady), the neo-Hookean sphere (coupling.tangent) and the sphere in time
(dynamics).  Their names are mapped by :mod:`.registry`."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .. import regimes, validity
from ..coupling import condensed, steady, tangent
from ..dynamics.run import Ringing, run_scene
from ..coupling.compliance import CORRECTED, compliance_of
from ..dynamics.scene import DROP_PARAMS, TIME_CAP_S, DropParam, DropScene, DropSettings, Elasticity, split_keywords
from ..errors import ParameterError
from ..film import FilmProblem
from ..halfspace import solve_halfspace
from ..mesh import band, make_mesh
from ..scales import Material
from ..settings import PRESETS, Method, Preset
from . import auto as ladder
from .base import LH_OVER_R, MESH_PRESETS, NU, Model, Param


class Rigid(Model):
    """The undeformed parabola, lubrication only: closed form (lambda >> 1)."""

    name = "rigid"
    rank = 0

    def solve(self, point, scene, settings, guess):
        return scene.geo.solve_rigid(point.lam)


class Hertz(Model):
    """The Hertzian-limit asymptotics: contact profile Eq. S18, neck scalings Eq. S30."""

    name = "hertz"
    rank = 1

    def solve(self, point, scene, settings, guess):
        return scene.geo.solve_hertz(point.lam)


class Halfspace(Model):
    """The coupled film problem of Eq. S12 with the half-space compliance (any lambda)."""

    name = "halfspace"
    rank = 2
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


def _newton_only(model: Model, scene):
    """The finite spheres' couplings are Newton's: the Picard baseline is refused, not replaced."""
    if scene.method != Method.NEWTON:
        return ("method", scene.method, f"newton for model {model.name} (the paper's Picard scheme is the"
                " half-space film's baseline)")
    return None


class Fem(Model):
    """The finite elastic sphere (axisymmetric linear elasticity coupled to the film)."""

    name = "fem"
    rank = 4
    geometries = ("sphere",)
    presets = MESH_PRESETS + (Preset.REFERENCE, Preset.DEFORMED)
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
        if scene.preset == Preset.DEFORMED:  # the film on the deformed surface (the paper's FE model)
            return steady.solve_fem_deformed(point.lam, lr, point.get("nu", 0.5), settings=st)[0]
        spec = condensed.REFERENCE if scene.preset == Preset.REFERENCE else condensed.FAST
        return steady.solve_fem(point.lam, lr, point.get("nu", 0.5), spec=spec, settings=st, start=None)

    #: seconds: one FE build of the corrected path's correction, a point that reuses it,
    #: a reference-path solve, a deformed-surface solve (docs/benchmarks_fem.md, docs/fem.md)
    COSTS = {"build": 2.0, "point": 0.025, Preset.REFERENCE: 15.0, Preset.DEFORMED: 40.0}

    def cost(self, point, scene, settings):
        if scene.preset in (Preset.REFERENCE, Preset.DEFORMED):
            return self.name, self.COSTS[scene.preset], None, 0.0
        lam_band = band(point.lam, settings.mesh.band_decades)
        return self.name, self.COSTS["point"], ("FE", lam_band, point.lH_over_R, point.get("nu", 0.5)), self.COSTS["build"]

    def scene_problem(self, scene):
        return _newton_only(self, scene)

    def measured_errors(self, raw, point, preset, nu):
        path = (raw.settings.get("fem") or {}).get("path")
        deformed = path == Preset.DEFORMED   # the FE paths carry their preset's name
        own = ladder.fem_errors(reference=path != "corrected", lam=raw.lam)
        return ladder.with_model_errors(own, raw.lam, point.lH_over_R, nu, finite_size=False, lateral=not deformed)

    def validity(self, lH_over_R, slender=math.nan):
        return validity.fem_warnings(lH_over_R) + validity.film_warnings(slender)

    def problem(self, point, scene, settings):
        return condensed.corrected_problem(point.lam, point.lH_over_R, point.get("nu", 0.5), settings)[0]


#: the neo-Hookean sphere's point parameters: l_H/R over the range its coupled solve was
#: measured to converge in, and the Poisson ratio
NH_LH_OVER_R = Param("lH_over_R", f"{regimes.NH_MIN_LH_OVER_R:g} <= l_H/R <= {regimes.NH_MAX_LH_OVER_R:g}"
                     " (the neo-Hookean sphere's range)", regimes.NH_MIN_LH_OVER_R, regimes.NH_MAX_LH_OVER_R,
                     low_open=False, high_open=False, required=True)


class Neohookean(Model):
    """The large-deformation sphere: a compressible neo-Hookean solid, the film acting on its
    deformed surface (:mod:`leidensweep.coupling.tangent`, docs/neohookean.md)."""

    name = "neohookean"
    rank = 5
    geometries = ("sphere",)
    presets = MESH_PRESETS
    reports_evidence = True
    continues = True         # from its sweep neighbour's film, cold where that fails
    #: a sweep's chunks hold 3 points or more: the first is solved cold, the rest warm (Fig 2b's
    #: six, fast mesh: the warm ones took 0.4-0.8x their cold time, docs/neohookean.md)
    chunk_least = 3
    judges_itself = True     # one solve per point; its own result says where the film is loaded
    own_extent = True        # the film-extent rule is measured on the deformed surface (finish)
    variables = {
        "outer_passes": ("1", "coupling passes (film Newton on the sphere's tangent compliance)"),
        "continuation_steps": ("1", "l_H/R continuation steps (1: solved directly)"),
        "neohookean_iterations": ("1", "FE Newton iterations over all passes"),
        "coupling_error": ("1", "max |h0 + deformed surface - h| / h at the end"),
        "max_stretch": ("1", "largest principal stretch in the sphere"),
        "min_stretch": ("1", "smallest principal stretch in the sphere"),
        "loaded_slope": ("1", "steepest deformed surface slope inside the radius carrying 99 % of the film force"),
        "equilibrium_residual": ("1", "FE residual of the sphere under the film's final pressure, relative to the loads"),
        "transfer_error": ("1", "|film load received by the FE surface / weight - 1| before its balancing scale"),
        "linear_h_center": ("1", "h_center of the linear finite sphere on the same mesh [delta_H]"),
        "linear_h_neck": ("1", "h_neck of the linear finite sphere on the same mesh [delta_H]"),
        "fe_dofs": ("1", "FE unknowns (P2 displacement, P1 solid pressure)"),
        "film_nodes": ("1", "film nodes (the FE film vertices)"),
        "warm_start": ("1", "1: solved from the sweep neighbour's film; 0: that failed, solved cold; -1: cold"),
    }
    #: wall-time cap of a solve when the scene sets none [s] (l_H/R = 0.9: ~18 s on one core;
    #: 0.975 at lambda = 4.7e-11, default mesh: ~36 s (before the exact tangent ~70 s, fine:
    #: ~330 s on a shared core); the slowest point measured before the chord and the longer
    #: continuation steps took 340 s)
    DEFAULT_CAP_S = 900.0
    #: measured cold solve time [s] against l_H/R (docs/neohookean.md's cost table, one core,
    #: lambda = 1e-4; at 0.05 the lambda = 1e-8 solve, 9.6 s: its mesh resolves the narrower
    #: contact), for the sweep's estimate
    COST_LR, COST_S = (0.05, 0.15, 0.5, 0.9, 0.975), (9.6, 2.8, 4.1, 17.7, 14.8)
    #: a solve below tangent.LAM_CONTINUE (above l_H/R 0.5) costs the table's times
    #: (1 + this x its decades below it)
    LAMBDA_STEP_COST = 0.3

    def params(self, geometry):
        return (NH_LH_OVER_R, NU) if geometry.name in self.geometries else ()

    def label(self, scene, settings, chosen_preset=None):
        name = chosen_preset or scene.preset
        return f"{self.name}:{name if name in self.presets else 'default'}"

    def scene_problem(self, scene):
        return _newton_only(self, scene)

    def settings_for_scene(self, scene, settings):
        return settings if scene.max_time_s is not None else replace(settings, max_time_s=self.DEFAULT_CAP_S)

    def solve(self, point, scene, settings, guess):
        lr = NH_LH_OVER_R.check(point.lH_over_R)
        st = replace(self.settings_for_scene(scene, settings), method="newton")
        start = guess if guess is not None and guess.converged and guess.model == self.name else None
        return tangent.solve_neohookean(point.lam, lr, point.get("nu", 0.5), spec=tangent.PRESET_MESHES[scene.preset],
                                        settings=st, start=start)

    def cost(self, point, scene, settings):
        scale = {Preset.FAST: 0.5, Preset.DEFAULT: 1.0, Preset.FINE: 2.5}.get(scene.preset, 1.0)
        seconds = float(np.interp(point.lH_over_R, self.COST_LR, self.COST_S)) * scale
        if point.lH_over_R > tangent.CONTINUE_FROM and point.lam < tangent.LAM_CONTINUE:
            # the step in lambda below LAM_CONTINUE, after the l_H/R continuation at it: its mesh
            # resolves the narrower neck (R 40 mm, E 1 kPa, l_H/R 0.974, lambda 4.7e-11: default
            # 36.1 s, fast 15.7 s, against the table's 14.8 s and 7.4 s at 1e-4: 1 + 0.23 and
            # 0.18 per decade)
            seconds *= 1.0 + self.LAMBDA_STEP_COST * math.log10(tangent.LAM_CONTINUE / point.lam)
        return self.label(scene, settings), seconds, None, 0.0

    def validity(self, lH_over_R, slender=math.nan):
        return validity.neohookean_warnings(lH_over_R) + validity.film_warnings(slender)

    def measured_errors(self, raw, point, preset, nu):
        e = ladder.neohookean_error(point.lH_over_R, preset if preset in ladder.NEOHOOKEAN_ERROR_AT else Preset.DEFAULT,
                                    point.lam)
        return {"h_center": e, "h_neck": e}

    def finish(self, raw, point, rung, note=""):
        out = super().finish(raw, point, rung, note)
        extra = validity.loaded_slope_warnings(raw.extras.get("loaded_slope", math.nan)) if raw.converged else []
        if extra:
            out = replace(out, warnings=out.warnings + tuple(extra), valid=False)
        return out


def _point_param(dp: DropParam) -> Param:
    """A drop parameter of the table as a sweep's point parameter (its own check)."""
    d = dp.check(dp.default)
    default = float(dp.choices.index(d)) if dp.choices else (float(d) if isinstance(d, bool) else d)
    return Param(dp.name, dp.allowed, default=default, free=True, choices=dp.choices, convert=dp.check,
                 unit=dp.unit)


class Drop(Model):
    """The sphere in time (:mod:`leidensweep.dynamics`): released, or lowered on a string,
    until it touches or settles; its result is the final state, with the outcome and event
    times as extras.  A drop depends on the whole material (its inertia and time scales),
    not on lambda alone, so its sweep key carries every material parameter.  Its point
    parameters are the drop table's (:data:`leidensweep.dynamics.scene.DROP_PARAMS`); the
    support fraction and the wall-time cap are the scene's."""

    name = "drop"
    rank = 6
    geometries = ("sphere",)
    judges_itself = True  # validity from the run (quasi-static ratio, closest approach)
    steady = False        # its result is where a run ended, not a steady state
    variables = {
        "outcome": ("1", "touch, float (no touch), running (t_end first), stopped (at a cap) or failed"),
        "t_touch": ("s", "time of touchdown since release (NaN: none)"),
        "t_settle": ("s", "time the float settled since release (NaN: not settled)"),
        "min_gap_m": ("m", "smallest gap of the run"),
        "steps": ("1", "accepted time steps"),
        "supported_fraction": ("1", "share of the weight the film carries at the end"),
        "quasi_static_ratio": ("1", "film time scale / elastic transit time (quasi-static elasticity needs >= 10)"),
        "energy_error": ("1", "energy balance error of the run"),
        "elasticity": ("1", "the elasticity the run used: quasi-static or dynamic (the sphere rings)"),
        "restitution": ("1", "first bounce: rebound over impact speed (NaN: no rebound reached)"),
        "contact_time": ("s", "first bounce: time with the gap below the contact height"),
        "apex_height_m": ("m", "first bounce: the apex height reached after it (NaN: not reached)"),
        "peak_strain": ("1", "largest contact radius / R of the run (the linear sphere holds below 0.6)"),
    }
    PARAMS = tuple(_point_param(p) for p in DROP_PARAMS if p.sweep)

    def cost(self, point, scene, settings):
        # about 1 s a quasi-static run, 8 s a ringing one to its first apex, more per bounce
        # (docs/dynamics.md: 7 s a point of the dynamic phase diagram on 2 workers)
        _, st, run, _ = self._split(point)
        if run.get("elasticity", Elasticity.QUASI_STATIC) == Elasticity.QUASI_STATIC:
            return self.name, 1.0, None, 0.0
        return self.name, 8.0 * st.get("bounces", 1), None, 0.0

    def params(self, geometry):
        return self.PARAMS

    def point(self, lam=None, params=None, material=None, geometry="sphere", support_fraction: float = 0.0):
        """The drop's point at the material's full weight: a support acts in the dynamics (as a
        force), not through the scales, so the plan, the worker and the API agree.  Every
        combination is checked here, before a sweep starts (DropScene, the compliance's range)."""
        if lam is not None:
            raise ParameterError("lambda", lam, "a dimensional scene for model drop (its inertia and time"
                                 " scales need the material)")
        pt = super().point(None, params, material, geometry, 0.0)
        scene_kw, _, run_kw, _ = self._split(pt)
        DropScene(**scene_kw, support_fraction=support_fraction)
        if run_kw["elasticity"] == Elasticity.DYNAMIC:   # the ringing sphere is the finite sphere
            CORRECTED.check_range(pt.scales.lH_over_R)
        elif run_kw["elasticity"] == Elasticity.QUASI_STATIC:
            compliance_of(run_kw["compliance"]).check_range(pt.scales.lH_over_R)
        return pt

    def _split(self, point):
        """(scene, settings, run, -) keywords of a point's parameters, decoded."""
        return split_keywords({q.name: q.decode(v) for q, (_, v) in zip(self.PARAMS, point.params) if v is not None})

    def scene_problem(self, scene):
        if scene.tol is not None:
            return ("tol", scene.tol, "not used by model drop (its local error per step is [point] rtol)")
        return None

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
        scene_kw, settings_kw, run_kw, _ = self._split(point)
        ds = DropScene(**scene_kw, support_fraction=scene.support_fraction)
        cap = scene.max_time_s if scene.max_time_s is not None else TIME_CAP_S
        dset = DropSettings(**settings_kw, max_time_s=cap)
        ringing = Ringing(damping=run_kw["damping"], hardness=run_kw["contact_stiffness"])
        return run_scene(point.material, point.scales, ds, run_kw["compliance"], settings, dset,
                         elasticity=run_kw["elasticity"], ringing=ringing).solution()

    def finish(self, raw, point, rung, note=""):
        return replace(raw, material=point.material, scales=point.scales, rung=rung, valid=not raw.warnings,
                       message=f"{note}; {raw.message}" if note else raw.message)


