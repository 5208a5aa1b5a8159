"""The Python entry point: :func:`solve` (SPEC section 3).

`solve(lam=1e-6)` solves the non-dimensional problem; `solve(R=7e-3, E=50e3, ...)` maps a
dimensional scene to lambda and the Hertzian scales (:mod:`leidensweep.scales`) and
attaches them to the result, so dimensional heights are `sol.h_center_m`, `sol.h_neck_m`.
"""

from __future__ import annotations

from .errors import ParameterError
from .models import Solution, solve_hertz, solve_rigid
from .models.halfspace import PRESETS, SolverSettings, settings_for, solve_halfspace
from .scales import Material, check_lambda, scales

MODELS = ("rigid", "hertz", "halfspace")
GEOMETRIES = ("sphere",)


def solve(
    lam: float | None = None,
    *,
    model: str = "halfspace",
    geometry: str = "sphere",
    preset: str = "default",
    method: str = "newton",
    settings: SolverSettings | None = None,
    guess: Solution | None = None,
    **material,
) -> Solution:
    """Steady floating state for one scene.

    Parameters
    ----------
    lam : elastic Leidenfrost number (Eq. 4); give either this or dimensional parameters.
    model : "rigid" | "hertz" | "halfspace" (SPEC section 2).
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
    if lam is not None:
        if material:
            raise ParameterError("lam", lam, "either lam or dimensional parameters, not both")
        lam = check_lambda(lam)
    else:
        mat = Material(**material)
        sc = scales(mat)
        lam = sc.lam
    if model == "rigid":
        sol = solve_rigid(lam)
    elif model == "hertz":
        sol = solve_hertz(lam)
    else:
        st = settings if settings is not None else settings_for(preset, method=method)
        sol = solve_halfspace(lam, st, guess=guess)
    sol.material, sol.scales, sol.geometry = mat, sc, geometry
    return sol


__all__ = ["solve", "MODELS", "GEOMETRIES", "PRESETS", "Material", "scales"]
