"""Physical validity: is a scene inside the assumptions of the model that solved it?

Every model here assumes a thin film (lubrication: gap / lateral film scale <=
MAX_SLENDERNESS).  The half-space models (rigid, hertz, halfspace) also assume a contact
small against the sphere, l_H/R <= MAX_LH_OVER_R; the finite sphere (fem) is built for
l_H/R < FEM_MAX_LH_OVER_R (:mod:`leidensweep.regimes`).  A non-dimensional result (lambda
only) has no l_H/R and is valid.  Used for single solves (`Solution.valid`, `warnings`)
and for every point of a sweep (`valid`, `warning`, `slenderness` in the dataset).
"""

from __future__ import annotations

import math

from . import regimes
from .geometry import get as get_geometry


def slenderness(h_center: float, lam: float, lH_over_R: float, geometry="sphere") -> float:
    """gap / lateral film scale = h_center_m / (a l_H) = h~(0) (l_H/R) / a(lambda)."""
    return h_center * lH_over_R / get_geometry(geometry).lateral_scale(lam)


def assess(model: str, lH_over_R: float | None, slender: float = math.nan) -> tuple[bool, list[str]]:
    """(valid, warnings) of a result of `model` ("rigid", "hertz", "halfspace[:preset]", "fem")."""
    if lH_over_R is None or not math.isfinite(lH_over_R):
        return True, []
    family = model.split(":")[0]
    out = []
    if family == "fem":
        if lH_over_R >= regimes.FEM_MAX_LH_OVER_R:
            out.append(f"l_H/R = {lH_over_R:.3g} >= {regimes.FEM_MAX_LH_OVER_R}: past the finite sphere's limit;"
                       " no model here is valid for this scene (the sphere is squashed flat)")
    elif lH_over_R > regimes.MAX_LH_OVER_R:
        if lH_over_R < regimes.FEM_MAX_LH_OVER_R:
            out.append(f"l_H/R = {lH_over_R:.3g} > {regimes.MAX_LH_OVER_R}: the contact is not small against the"
                       " sphere, so the half-space elasticity of this model is not physical here (use model = fem)")
        else:
            out.append(f"l_H/R = {lH_over_R:.3g} > {regimes.MAX_LH_OVER_R}: the contact is not small against the"
                       " sphere, so the half-space elasticity of this model is not physical here (nor is any"
                       f" model here: fem is built for l_H/R < {regimes.FEM_MAX_LH_OVER_R})")
    if math.isfinite(slender) and slender > regimes.MAX_SLENDERNESS:
        out.append(f"gap / lateral scale = {slender:.3g} > {regimes.MAX_SLENDERNESS}: the film is not thin,"
                   " so lubrication theory does not apply")
    return not out, out
