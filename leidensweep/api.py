"""The Python entry point: :func:`solve` (docs/datasets.md).

`solve(lam=1e-6)` solves the non-dimensional problem; `solve(R=7e-3, E=50e3, ...)` maps a
dimensional scene to lambda and the Hertzian scales (:mod:`leidensweep.scales`) and
attaches them to the result, so dimensional heights are `sol.h_center_m`, `sol.h_neck_m`.
"""

from __future__ import annotations

from dataclasses import replace

from .errors import ParameterError
from .models import Solution, solve_hertz, solve_rigid
from .models.halfspace import PRESETS, SolverSettings, settings_for, solve_halfspace
from .scales import Material, check_lambda, checked_scales, scales
from .threads import pinned

MODELS = ("rigid", "hertz", "halfspace", "auto", "fem")
GEOMETRIES = ("sphere", "cylinder")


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
    **material,
) -> Solution:
    """Steady floating state for one scene.

    Parameters
    ----------
    lam : elastic Leidenfrost number (Eq. 4); give either this or dimensional parameters.
    model : "rigid" | "hertz" | "halfspace" | "auto" | "fem" (docs/physics.md).  "fem" is
        the finite elastic sphere (:mod:`leidensweep.models.fem`); it needs l_H/R and nu,
        taken from a dimensional call or given as `lH_over_R` (and `nu`) with `lam`.  "auto" picks the
        cheapest rung whose measured error at this lambda meets `accuracy`
        (:mod:`leidensweep.models.auto`); the choice is in `sol.settings["rung"]`.
    preset : accuracy preset of the halfspace solver ("fast", "default", "fine").
    method : "newton" (default) or "picard" (the paper's fixed-point scheme, a baseline).
    settings : explicit :class:`SolverSettings` (overrides preset and method).
    guess : an earlier solution to continue from (sweeps).
    **material : R [m], E [Pa], nu, rho_solid [kg/m^3], g [m/s^2], eta [Pa s],
        kappa [W/m/K], latent_heat [J/kg], rho_vapor [kg/m^3], delta_T [K]; unspecified
        ones take the Table S2 defaults (:class:`leidensweep.scales.Material`).
    """
    if model not in MODELS:
        raise ParameterError("model", model, "one of " + ", ".join(MODELS))
    if geometry not in GEOMETRIES:
        raise ParameterError("geometry", geometry, "one of " + ", ".join(GEOMETRIES))
    unknown = set(material) - set(Material.names())
    if unknown:
        name = sorted(unknown)[0]
        raise ParameterError(name, material[name], "a parameter among " + ", ".join(Material.names()))
    mat = sc = None
    if model == "fem" and geometry != "sphere":
        raise ParameterError("geometry", geometry, "sphere for model fem")
    nu_fem = 0.5
    if lam is not None:
        if model == "fem" and set(material) <= {"nu"}:
            nu_fem = material.pop("nu", 0.5)
            Material(nu=nu_fem)  # validates nu
        if material:
            raise ParameterError("lam", lam, "either lam or dimensional parameters, not both")
        lam = check_lambda(lam)
    else:
        mat = Material(**material)
        sc = checked_scales(mat, geometry)
        lam = sc.lam
    note = ""
    if model == "auto" and geometry == "cylinder":
        raise ParameterError("model", "auto", "rigid, hertz or halfspace for geometry cylinder"
                             " (the measured ladder is the sphere's)")
    if model == "auto":
        from .models import auto

        if not (isinstance(accuracy, (int, float)) and 0 < accuracy < 1):
            raise ParameterError("accuracy", accuracy, "0 < accuracy < 1 (relative)")
        rung, _, note = auto.choose(lam, accuracy)
        model, _, preset = rung.partition(":")
        if settings is not None and model == "halfspace":  # keep caps/tolerances, take the mesh
            settings = replace(settings, mesh=PRESETS[preset])
    if model == "fem":
        from .models.fem import solve_fem

        if sc is not None:
            lH_over_R, nu_fem = sc.lH_over_R, mat.nu
        if lH_over_R is None or not (0 < lH_over_R < 0.6):
            raise ParameterError("lH_over_R", lH_over_R, "0 < l_H/R < 0.6 for model fem (or a dimensional call)")
        st = settings if settings is not None else settings_for(preset, method="newton")
        sol = solve_fem(lam, lH_over_R, nu_fem, settings=st, start=guess)
    elif model in ("rigid", "hertz") and geometry == "cylinder":
        from .models import cylinder

        sol = cylinder.solve_rigid(lam) if model == "rigid" else cylinder.solve_hertz(lam)
    elif model == "rigid":
        sol = solve_rigid(lam)
    elif model == "hertz":
        sol = solve_hertz(lam)
    else:
        st = settings if settings is not None else settings_for(preset, method=method)
        sol = solve_halfspace(lam, st, guess=guess, geometry=geometry)
    sol.material, sol.scales, sol.geometry = mat, sc, geometry
    if model == "fem":
        rung = "fem"
    elif model == "halfspace":
        mesh = (settings or settings_for(preset)).mesh
        name = next((k for k, v in PRESETS.items() if v == mesh), "custom")
        rung = f"halfspace:{name}"
    else:
        rung = model
    sol.settings = {**sol.settings, "rung": rung}
    if sc is not None:
        sol.warnings = validity_warnings(sol)
    if note:
        sol.message = f"{note}; {sol.message}"
    return sol


#: Where the half-space model stops being physical (docs/physics.md).
MAX_LH_OVER_R = 0.3
MAX_SLENDERNESS = 0.1


def validity_warnings(sol: Solution) -> list[str]:
    """Physical-validity checks of a dimensional result (the model's own assumptions)."""
    from .mesh import lateral_scale

    out = []
    lr = sol.scales.lH_over_R
    if lr > MAX_LH_OVER_R and sol.model != "fem":
        out.append(f"l_H/R = {lr:.3g} > {MAX_LH_OVER_R}: the contact is not small against the sphere,"
                   " so the half-space elasticity of this model is not physical here (use model = fem)")
    if sol.converged:
        slender = sol.h_center_m / (lateral_scale(sol.lam, sol.geometry) * sol.l_H)
        if slender > MAX_SLENDERNESS:
            out.append(f"gap / lateral scale = {slender:.3g} > {MAX_SLENDERNESS}: the film is not thin,"
                       " so lubrication theory does not apply")
    return out


__all__ = ["solve", "MODELS", "GEOMETRIES", "PRESETS", "Material", "scales"]
