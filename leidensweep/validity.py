"""Physical validity: is a scene inside the assumptions of the model that solved it?

Every model here assumes a thin film (lubrication: gap / lateral film scale <=
MAX_SLENDERNESS).  The half-space models (rigid, hertz, halfspace) also assume a contact
small against the sphere, l_H/R <= MAX_LH_OVER_R; the finite sphere (fem) is built for
l_H/R < FEM_MAX_LH_OVER_R, the neo-Hookean sphere for l_H/R <= NH_MAX_LH_OVER_R, with the
film's extent judged on its deformed surface (:mod:`leidensweep.regimes`).  A non-dimensional result (lambda
only) has no l_H/R and is valid.  Used for single solves (`Solution.valid`, `warnings`)
and for every point of a sweep (`valid`, `warning`, `slenderness` in the dataset), through
each model's :meth:`~leidensweep.models.registry.Model.validity`, which composes these.
"""

from __future__ import annotations

import math

from . import regimes
from .geometry import get as get_geometry


def slenderness(h_center: float, lam: float, lH_over_R: float, geometry="sphere") -> float:
    """gap / lateral film scale = h_center_m / (a l_H) = h~(0) (l_H/R) / a(lambda)."""
    return h_center * lH_over_R / get_geometry(geometry).lateral_scale(lam)


def _known(lH_over_R) -> bool:
    return lH_over_R is not None and math.isfinite(lH_over_R)


def halfspace_warnings(lH_over_R: float | None) -> list[str]:
    """The half-space models (rigid, hertz, halfspace): the contact small against the sphere."""
    if not _known(lH_over_R) or lH_over_R <= regimes.MAX_LH_OVER_R:
        return []
    head = (f"l_H/R = {lH_over_R:.3g} > {regimes.MAX_LH_OVER_R}: the contact is not small against the"
            " sphere, so the half-space elasticity of this model is not physical here")
    if lH_over_R < regimes.FEM_MAX_LH_OVER_R:
        return [head + " (use model = fem)"]
    if lH_over_R <= regimes.NH_MAX_LH_OVER_R:
        return [head + " (use model = neohookean, the large-deformation sphere)"]
    return [head + f" (nor is any model here: neohookean handles l_H/R <= {regimes.NH_MAX_LH_OVER_R})"]


def fem_warnings(lH_over_R: float | None) -> list[str]:
    """The finite sphere (fem): built for l_H/R < FEM_MAX_LH_OVER_R."""
    if _known(lH_over_R) and lH_over_R >= regimes.FEM_MAX_LH_OVER_R:
        if lH_over_R <= regimes.NH_MAX_LH_OVER_R:
            return [f"l_H/R = {lH_over_R:.3g} >= {regimes.FEM_MAX_LH_OVER_R}: past the linear finite sphere's"
                    " limit (use model = neohookean, the large-deformation sphere)"]
        return [f"l_H/R = {lH_over_R:.3g} >= {regimes.FEM_MAX_LH_OVER_R}: past the finite sphere's limit;"
                f" no model here is valid for this scene (neohookean handles l_H/R <= {regimes.NH_MAX_LH_OVER_R})"]
    return []


def neohookean_warnings(lH_over_R: float | None) -> list[str]:
    """The neo-Hookean sphere: l_H/R within the range its coupled solve handles."""
    if _known(lH_over_R) and lH_over_R > regimes.NH_MAX_LH_OVER_R:
        return [f"l_H/R = {lH_over_R:.3g} > {regimes.NH_MAX_LH_OVER_R}: past the neo-Hookean sphere's range;"
                " no model here is valid for this scene"]
    return []


def loaded_slope_warnings(slope: float) -> list[str]:
    """A model on the deformed surface: the film's load must act where that surface is near
    horizontal (lubrication), slope <= MAX_LOADED_SLOPE inside the radius carrying 99 % of
    the film force."""
    if math.isfinite(slope) and slope > regimes.MAX_LOADED_SLOPE:
        return [f"the deformed surface's slope where the film carries load is {slope:.3g} >"
                f" {regimes.MAX_LOADED_SLOPE}: the film is not under a near-horizontal surface (lubrication)"]
    return []


def extent_warnings(lam: float, lH_over_R: float | None, geometry="sphere") -> list[str]:
    """Every model: the film's lateral scale a(lambda) l_H small against R (the underbelly
    near horizontal where the vapour pressure acts), a l_H / R <= MAX_FILM_EXTENT."""
    if not _known(lH_over_R):
        return []
    ext = get_geometry(geometry).lateral_scale(lam) * lH_over_R
    if ext <= regimes.MAX_FILM_EXTENT:
        return []
    return [f"film lateral scale / R = {ext:.3g} > {regimes.MAX_FILM_EXTENT}: the vapour film spreads over"
            " the sphere's flank, where the surface is not near horizontal (no model here holds)"]


def film_warnings(slender: float) -> list[str]:
    """Every model: a thin film (lubrication), gap / lateral scale <= MAX_SLENDERNESS."""
    if math.isfinite(slender) and slender > regimes.MAX_SLENDERNESS:
        return [f"gap / lateral scale = {slender:.3g} > {regimes.MAX_SLENDERNESS}: the film is not thin,"
                " so lubrication theory does not apply"]
    return []
