"""The sphere in time (`leidensweep drop`, `model = "drop"`) -- approach, squeeze film, touchdown or float,
settling, support by a string or a constant force, and ablation of the underbelly
(docs/dynamics.md).

Dimensional model (lengths in m, time in s):

* gap       h(r, t) = D(t) + r^2/(2R) + u(r, t) + a(r, t)   (D: height of the undeformed
  lowest point, u: quasi-static elastic deflection from the current pressure through the
  scene's compliance, a: ablated depth);
* film      dh/dt = (1/(12 eta r)) d/dr (r h^3 dP/dr) + e kappa dT / (rho_v L h),  P = 0 at
  the outer edge (e = 1 with evaporation; its steady form is the paper's Eq. 2);
* sphere    M D'' = int 2 pi r P dr - M g + F_s(t),   M = (4/3) pi R^3 rho_s;
* support   F_s = f W (a constant fraction), or a string lowered at speed S from the release
  height with stiffness K: F_s = max(0, W + K (H - S t - D)) (it carries the weight at the
  start and goes slack when the film takes it);
* ablation  da/dt = kappa dT / (rho_s L h) (optional).

In Hertzian units (r~ = r/l_H, h~ = h/delta_H, P~ = P/P_H) with the film time
T = eta l_H^2 / (delta_H^2 P_H) the film equation reads

    dh~/dt~ = (1/r~) d/dr~ (r~ h~^3/12 dP~/dr~) + e lam / h~,

the force balance  h0~'' = Gamma (3 int r~ P~ dr~ - 1 + s),  Gamma = g T^2 / delta_H (inertia),
and the ablation  a~' = eps lam / h~,  eps = rho_v / rho_s.  h0~ = D / delta_H is the
steady solver's rigid-body offset (Eq. S12).

Numerics: the same finite volumes and compliance as the steady film problem
(:class:`leidensweep.film.FilmProblem`) and any compliance
(:mod:`leidensweep.coupling.compliance`); the unknowns of a step are the nodal pressures,
h0 and its rate V (the gap follows from the elastic relation h = h0 + base + G P + a).  Each
implicit step is a Newton solve with the exact Jacobian of the steady problem plus the
storage and inertia terms; variable-step BDF2 (BDF1 for the first step) with the local
error estimated from the predictor, and the ablated depth lagged inside a step's Newton
iteration (its coupling is of order eps = rho_v/rho_s).  Events: touchdown (min gap below the
contact height), rebound apex (V from up to down), settled (force balance, velocity and
gap rates below tolerances); a wall-time cap.

Modules: :mod:`.scene` (scene, settings, units), :mod:`.system` (residual, Jacobian, one
step's Newton), :mod:`.integrator` (BDF2, step-size controller, event trackers, the record),
:mod:`.run` (start state, run, the judged :class:`~.run.DropRun`), :mod:`.modes` (the float's
own mode).
"""
