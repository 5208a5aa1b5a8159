"""Named boundaries of the lambda regimes and the validity limits of the models (one place).

Regimes of the elastic Leidenfrost number (docs/physics.md, crossover figure):

* Hertzian, lambda < HERTZIAN (the deformed contact carries the load; neck laws apply),
* transition, HERTZIAN <= lambda <= RIGID,
* rigid, lambda > RIGID (the film is too weak to deform the solid).

Scaling-law fits (:mod:`leidensweep.fit`) cut one decade deeper on each side
(FIT_HERTZIAN_MAX, FIT_RIGID_MIN), so no fitted window reaches into the transition.
A neck (an interior minimum of the gap) exists only below LAMBDA_NECK (measured: the
minimum leaves the centre at lambda ~ 0.0102 on the default mesh).

Validity of the half-space model for a dimensional scene (docs/physics.md): the contact
must be small against the sphere, l_H/R <= MAX_LH_OVER_R, and the film thin against its
lateral scale, gap / (a l_H) <= MAX_SLENDERNESS.  The finite sphere (fem) is built for
l_H/R < FEM_MAX_LH_OVER_R.

Numerical thresholds that are not regimes (the continuation start, the mesh's core blend)
live with the code that uses them and say so.
"""

from enum import StrEnum

HERTZIAN = 1e-3
RIGID = 10.0
FIT_HERTZIAN_MAX = 1e-4
FIT_RIGID_MIN = 1e2
LAMBDA_NECK = 0.0102
MAX_LH_OVER_R = 0.3
MAX_SLENDERNESS = 0.1
FEM_MAX_LH_OVER_R = 0.6
#: Largest lateral film scale a(lambda) l_H against R: the finite sphere's own limit on the
#: contact (a = 1 in the Hertzian regime), carried to the rigid regime, where the film
#: spreads over a >> 1 contact radii; beyond it the film covers the sphere's flank, where
#: the surface is not near horizontal (lubrication's premise) and the finite sphere's film,
#: cut at 0.9 R, misses load.
MAX_FILM_EXTENT = FEM_MAX_LH_OVER_R
#: Smallest l_H/R the finite sphere's FE mesh is built for (measured to solve at 1e-4; far
#: below it the half-space model is the finite sphere to its own accuracy, and the mesh
#: sizes underflow).
FEM_MIN_LH_OVER_R = 1e-4
#: The neo-Hookean sphere's range (coupling/tangent.py): measured to converge from 0.05 up to
#: 0.975 at lambda = 1e-8 and 1e-4 and on Fig 2b's axis (E = 1 kPa, R = 40 mm: l_H/R 0.974,
#: lambda 4.7e-11), a sphere flattened to principal stretches 0.48..1.45 (docs/neohookean.md).
#: At 0.01 (lambda = 1e-8) its load continuation failed after 406 s, 40,006 FE dofs: below
#: 0.05 the linear finite sphere (strains ~ l_H/R) is the model.
NH_MIN_LH_OVER_R = 0.05
NH_MAX_LH_OVER_R = 0.975
#: Largest slope of the deformed surface inside the radius that carries 99 % of the film
#: force: the slope of the undeformed sphere at the linear models' film-extent limit, 0.6 R
#: (0.6 / 0.8).
MAX_LOADED_SLOPE = 0.75


class FitRegime(StrEnum):
    """The two ends of the lambda axis that exponents are fitted at: the Hertzian regime
    (lambda -> 0) and the rigid one (lambda -> infinity)."""

    HERTZ = "hertz"
    RIGID = "rigid"
