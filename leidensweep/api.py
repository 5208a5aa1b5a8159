"""The Python entry point: :func:`solve` (contracts: docs/datasets.md).

`solve(lam=1e-6)` solves the non-dimensional problem; `solve(R=7e-3, E=50e3, ...)` maps a
dimensional scene to lambda and the Hertzian scales (its geometry's, :mod:`leidensweep.geometry`)
and attaches them to the result, so dimensional heights are `sol.h_center_m`, `sol.h_neck_m`.

The steps, each in one place: the :class:`~leidensweep.scene.Scene` validates the choice of
model, geometry, preset and settings; :func:`scene_point` validates the point (lambda or
material); `auto` resolves to a rung (:mod:`leidensweep.models.auto`); the rung's solver in
RUNGS solves; :func:`validity_warnings` checks the model's physical assumptions.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from . import regimes, validity
from .errors import ParameterError
from .models import auto
from .models import fem
from .models.halfspace import solve_halfspace
from .solution import Solution
from .scales import Material, Scales, check_lambda, scales
from .scene import GEOMETRIES, MODELS, PRESET_NAMES, Scene
from .settings import PRESETS, SolverSettings
from .threads import pinned


@dataclass(frozen=True)
class Point:
    """One validated scene point: lambda, and for a dimensional call its material and scales;
    l_H/R and nu for the finite sphere."""

    lam: float
    material: Material | None = None
    scales: Scales | None = None
    lH_over_R: float | None = None
    nu: float = 0.5


def scene_point(lam, scene: Scene, lH_over_R=None, material: dict | None = None) -> Point:
    """Validate lambda or the dimensional parameters of a scene (ParameterError on bad input)."""
    material = dict(material or {})
    unknown = set(material) - set(Material.names())
    if unknown:
        name = sorted(unknown)[0]
        raise ParameterError(name, material[name], "a parameter among " + ", ".join(Material.names()))
    if lam is not None:
        nu = 0.5
        if scene.model in ("fem", "auto") and set(material) <= {"nu"}:
            nu = Material(nu=material.pop("nu", 0.5)).nu  # validates nu
        if material:
            raise ParameterError("lambda", lam, "either lambda or dimensional parameters, not both")
        return Point(check_lambda(lam), lH_over_R=lH_over_R, nu=nu)
    mat = Material(**material)
    sc = scene.geo.checked_scales(mat)
    return Point(sc.lam, mat, sc, sc.lH_over_R, mat.nu)


def _rigid(pt, scene, st, guess):
    return scene.geo.solve_rigid(pt.lam)


def _hertz(pt, scene, st, guess):
    return scene.geo.solve_hertz(pt.lam)


def _halfspace(pt, scene, st, guess):
    return solve_halfspace(pt.lam, st, guess=guess, geometry=scene.geo)


def _fem(pt, scene, st, guess):
    if pt.lH_over_R is None or not (0 < pt.lH_over_R < regimes.FEM_MAX_LH_OVER_R):
        raise ParameterError("lH_over_R", pt.lH_over_R, f"0 < l_H/R < {regimes.FEM_MAX_LH_OVER_R} for model"
                             " fem (or a dimensional call)")
    spec = fem.REFERENCE if scene.preset == "reference" else fem.FAST
    return fem.solve_fem(pt.lam, pt.lH_over_R, pt.nu, spec=spec, settings=replace(st, method="newton"),
                         start=guess)


#: The rungs of the ladder by model name (auto resolves to one of the first three).
RUNGS = {"rigid": _rigid, "hertz": _hertz, "halfspace": _halfspace, "fem": _fem}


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
        (:mod:`leidensweep.models.auto`); the choice is in `sol.settings["rung"]`.
    geometry : "sphere" | "cylinder" (:mod:`leidensweep.geometry`).
    preset : accuracy preset of the film mesh ("fast", "default", "fine"); with model "fem",
        "reference" takes the direct finite-element path (every FE film node a load; slow,
        the accuracy reference of the default corrected path, docs/fem.md).
    method : "newton" (default) or "picard" (the paper's fixed-point scheme, a baseline).
    settings : explicit :class:`SolverSettings` (overrides preset and method).
    guess : an earlier solution to continue from (sweeps).
    scene : a validated :class:`~leidensweep.scene.Scene` (instead of model ... accuracy).
    **material : R [m], E [Pa], nu, rho_solid [kg/m^3], g [m/s^2], eta [Pa s],
        kappa [W/m/K], latent_heat [J/kg], rho_vapor [kg/m^3], delta_T [K]; unspecified
        ones take the Table S2 defaults (:class:`leidensweep.scales.Material`).
    """
    if scene is None:
        scene = Scene(model=model, geometry=geometry, preset=preset, method=method, accuracy=accuracy)
    pt = scene_point(lam, scene, lH_over_R, material)
    st = settings if settings is not None else scene.settings()
    rung, note = scene.model, ""
    if rung == "auto":
        # the finite-size map is the sphere's (no fem for other geometries)
        lr = pt.lH_over_R if "fem" in scene.geo.models else None
        choice, _, note = auto.choose(pt.lam, scene.accuracy, lr, pt.nu, regimes.FEM_MAX_LH_OVER_R)
        rung, _, preset_name = choice.partition(":")
        if rung == "halfspace":  # keep caps and tolerances, take the measured preset's mesh
            st = replace(st, mesh=PRESETS[preset_name])
    sol = RUNGS[rung](pt, scene, st, guess if rung != "fem" else None)
    sol.material, sol.scales = pt.material, pt.scales
    label = rung
    if rung == "halfspace":
        name = preset_name if note else scene.preset
        label = f"halfspace:{name if st.mesh == PRESETS.get(name) else 'custom'}"
    sol.settings = {**sol.settings, "rung": label}
    if pt.scales is not None:
        sol.warnings = validity_warnings(sol)
        sol.valid = not sol.warnings
    if note:
        sol.message = f"{note}; {sol.message}"
    return sol


def validity_warnings(sol: Solution) -> list[str]:
    """Physical-validity warnings of a dimensional result (:mod:`leidensweep.validity`)."""
    lr = sol.scales.lH_over_R
    slender = validity.slenderness(sol.h_center, sol.lam, lr, sol.geometry) if sol.converged else float("nan")
    return validity.assess(sol.settings.get("rung", sol.model), lr, slender)[1]


__all__ = ["solve", "scene_point", "validity_warnings", "MODELS", "GEOMETRIES", "PRESET_NAMES",
           "PRESETS", "Material", "scales", "Scene"]
