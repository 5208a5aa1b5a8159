"""The Python entry point: :func:`solve` (contracts: docs/datasets.md).

`solve(lam=1e-6)` solves the non-dimensional problem; `solve(R=7e-3, E=50e3, ...)` maps a
dimensional scene to lambda and the Hertzian scales (its geometry's, :mod:`leidensweep.geometry`)
and attaches them to the result, so dimensional heights are `sol.h_center_m`, `sol.h_neck_m`.

The steps, each in one place: the :class:`~leidensweep.scene.Scene` validates the choice of
model, geometry, preset and settings; the model (:mod:`leidensweep.models.registry`)
validates the point (lambda and its point parameters, or the material), resolves it to a
rung (`auto`: :mod:`leidensweep.models.auto`), solves it and finishes the frozen result
with its scales, rung and validity.
"""

from __future__ import annotations

from .errors import ParameterError
from .models import drop as drop_model
from .models import registry
from .models.registry import Point
from .scales import Material, scales
from .scene import GEOMETRIES, MODELS, PRESET_NAMES, Scene
from .settings import PRESETS, SolverSettings
from .solution import Solution
from .threads import pinned


def scene_point(lam, scene: Scene, params: dict | None = None, material: dict | None = None) -> Point:
    """Validate lambda (with the model's point parameters) or the dimensional parameters of a
    scene: the model's one rule (:meth:`leidensweep.models.registry.Model.point`)."""
    return scene.model_obj.point(lam, params, material, scene.geo, scene.support_fraction)


@pinned()  # BLAS on one thread per process during a solve (leidensweep.threads)
def solve(
    lam: float | None = None,
    *,
    model: str = "halfspace",
    geometry: str = "sphere",
    preset: str = "default",
    method: str = "newton",
    settings: SolverSettings | None = None,
    guess: Solution | None = None,
    accuracy: float = 1e-3,
    lH_over_R: float | None = None,
    scene: Scene | None = None,
    support_fraction: float = 0.0,
    **material,
) -> Solution:
    """Steady floating state for one scene.

    Parameters
    ----------
    lam : elastic Leidenfrost number (Eq. 4), 1e-20 <= lam <= 1e20; give either this or
        dimensional parameters.
    model : "rigid" | "hertz" | "halfspace" | "auto" | "fem" (docs/physics.md).  "fem" is
        the finite elastic sphere (:mod:`leidensweep.models.fem`); it needs l_H/R and nu,
        taken from a dimensional call or given as `lH_over_R` (and `nu`) with `lam`.  "auto"
        picks the cheapest rung whose measured error at this lambda meets `accuracy`
        (:mod:`leidensweep.models.auto`); the choice is in `sol.rung`.
    geometry : "sphere" | "cylinder" (:mod:`leidensweep.geometry`).
    preset : accuracy preset of the film mesh ("fast", "default", "fine"); with model "fem",
        "reference" takes the direct finite-element path (every FE film node a load; slow,
        the accuracy reference of the default corrected path, docs/fem.md).
    method : "newton" (default) or "picard" (the paper's fixed-point scheme, a baseline).
    settings : explicit :class:`SolverSettings` (overrides preset and method).
    guess : an earlier solution to continue from (sweeps).
    scene : a validated :class:`~leidensweep.scene.Scene` (instead of model ... accuracy).
    support_fraction : a support carries this share F of the weight (0 <= F < 1, dimensional
        calls): the steady state under the weight (1 - F) W.
    **material : R [m], E [Pa], nu, rho_solid [kg/m^3], g [m/s^2], eta [Pa s],
        kappa [W/m/K], latent_heat [J/kg], rho_vapor [kg/m^3], delta_T [K]; unspecified
        ones take the Table S2 defaults (:class:`leidensweep.scales.Material`).
    """
    if scene is None:
        scene = Scene(model=model, geometry=geometry, preset=preset, method=method, accuracy=accuracy,
                      support_fraction=support_fraction)
    params = {"lH_over_R": lH_over_R} if lH_over_R is not None else {}
    pt = scene_point(lam, scene, params, material)
    st = settings if settings is not None else scene.settings()
    return registry.solve_point(scene.model_obj, pt, scene, st, guess)


@pinned()
def drop(*, height: float = 1e-3, velocity: float = 0.0, support_fraction: float = 0.0,
         string_speed: float | None = None, string_stiffness: float | None = None, ablation: bool = False,
         t_end: float = 1.0, contact_height: float = 1e-6, compliance: str = "halfspace",
         preset: str = "default", rtol: float = 1e-4, stop_at: str = "settle", inertia: bool | None = None,
         evaporation: bool = True, max_time_s: float = 300.0, settle_tol: float = 1e-5,
         progress=None, **material) -> "drop_model.DropRun":
    """The sphere in time (docs/dynamics.md): released at `height` [m] (of its lowest point)
    moving down at `velocity` [m/s], optionally carried in part by a constant support
    (`support_fraction` of its weight) or lowered on a string (`string_speed` [m/s],
    `string_stiffness` [N/m]), with or without `ablation` of its underbelly, until it
    touches (min gap < `contact_height` [m]), settles on its film, or `t_end` [s].

    compliance: "halfspace" (default), "fem" (the finite sphere's corrected compliance) or
    "rigid" (no deflection); preset: the film mesh ("fast", "default", "fine"); rtol: the
    local error per step; stop_at: "settle" or "apex" (a float is decided at the first
    rebound apex: later compressions carry less energy); inertia: the sphere's inertia (None:
    on for a free drop, off on a string, docs/dynamics.md).  progress: a callable(str) told
    the simulated time every few seconds of a long run.  **material: as :func:`solve`.
    """
    comp = drop_model.compliance_of(compliance)
    if stop_at not in ("settle", "apex"):
        raise ParameterError("stop-at", stop_at, "settle | apex")
    if not (0 < rtol < 0.1):
        raise ParameterError("rtol", rtol, "local error per step, 0 < rtol < 0.1")
    if not (0 <= settle_tol < 1):
        raise ParameterError("settle-tol", settle_tol, "0 <= tol < 1 (0: run to t_end)")
    scene = drop_model.DropScene(height=height, velocity=velocity, support_fraction=support_fraction,
                                 string_speed=string_speed, string_stiffness=string_stiffness, ablation=ablation,
                                 t_end=t_end, contact_height=contact_height, inertia=inertia,
                                 evaporation=evaporation)
    pt = registry.HALFSPACE.point(material=material)
    if comp is drop_model.FEM_COMPLIANCE:  # the finite sphere's range
        registry.LH_OVER_R.check(pt.scales.lH_over_R)
    dset = drop_model.DropSettings(rtol=rtol, stop_at=stop_at, max_time_s=max_time_s, settle_tol=settle_tol)
    return drop_model.run_scene(pt.material, pt.scales, scene, compliance, Scene(preset=preset).settings(), dset,
                                progress=progress)


__all__ = ["solve", "drop", "scene_point", "MODELS", "GEOMETRIES", "PRESET_NAMES", "PRESETS", "Material", "scales",
           "Scene", "Point", "Solution", "SolverSettings"]
