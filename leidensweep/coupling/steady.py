"""The linear finite sphere's steady state on its film (`model = "fem"`, docs/fem.md): the
condensed compliance (the reference path), the corrected half-space kernel (the default), and
the film on the *deformed* surface by a fixed point (`preset = "deformed"`).

Each solve starts from the half-space solution and finishes with the film's globalised Newton
(:func:`leidensweep.film.newton`) on the coupled compliance; at the solution the film force
balances the weight, so the top-pole gauge carries no load.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..film import FilmProblem, State, newton
from ..geometry import SPHERE
from ..halfspace import solve_halfspace
from ..kernels import DeadlineExceeded, check_deadline
from ..settings import Preset, SolverSettings
from ..solid.material import hertzian_factors
from ..solution import Solution
from .condensed import FAST, REFERENCE, Correction, CorrectionSpec, FemProblem, FemSolution, FemSpec, corrected_problem
from .surface import FilmLoad


def capped(model: str, lam: float, st: SolverSettings, t0: float, e: Exception) -> FemSolution:
    """A finite-sphere solve stopped by its wall-time cap before it had a state: NaN, not converged."""
    nan = np.full(2, np.nan)
    return FemSolution(lam=lam, r=np.array([0.0, 1.0]), h=nan, p=nan.copy(), h0=float("nan"), model=model,
                       converged=False, iterations=0, residual=float("nan"), force_error=float("nan"),
                       wall_time_s=time.perf_counter() - t0, settings=st.asdict(),
                       message=f"time cap of {st.max_time_s:g} s: {e} (raise max_time_s or --max-time)")


def solve_fem(lam: float, lH_over_R: float, nu: float = 0.5, spec: "FemSpec | CorrectionSpec" = FAST,
              settings: SolverSettings | None = None, start: Solution | None = None,
              correction: Correction | None = None) -> FemSolution:
    """Steady floating state of the finite sphere at (lambda, l_H/R, nu).

    spec: a :class:`CorrectionSpec` (default, the corrected path: halfspace mesh and kernel
    plus the finite-size correction; `correction` may pass one already built for the same
    (lambda band, l_H/R, nu)) or a :class:`FemSpec` (the reference path: the film on the FE
    mesh's own nodes, every film node a load; 100-1000x the cost).
    """
    t0 = time.perf_counter()
    st = settings or SolverSettings()
    t_end = t0 + st.max_time_s              # one cap for the whole solve: FE build included
    try:
        return _solve_fem(lam, lH_over_R, nu, spec, st, start, correction, t0, t_end)
    except DeadlineExceeded as e:
        return capped("fem", lam, st, t0, e)


def _solve_fem(lam, lH_over_R, nu, spec, st, start, correction, t0, t_end) -> FemSolution:
    hs = start if start is not None else solve_halfspace(lam, replace(st, max_time_s=max(t_end - t0, 1e-3)))
    check_deadline(t_end, "solving the half-space start")
    if isinstance(spec, CorrectionSpec):
        prob, corr = corrected_problem(lam, lH_over_R, nu, st, correction, spec, t_end)
        res = newton(prob, prob.from_solution(hs), lam, st, t_end)
        msg = (f"{res.message} (corrected finite sphere: {prob.n} film nodes, {corr.r_mode.size} FE load"
               f" modes, {corr.n_dofs} FE dofs; correction build {corr.build_time_s:.2f} s)")
        return prob.solution(res, lam, t0, {"fem": {"path": "corrected", **spec.__dict__}, **st.asdict()},
                             "fem", message=msg, cls=FemSolution)
    fp = FemProblem(lam, lH_over_R, nu, spec, t_end)
    prob = fp.prob
    res = newton(prob, prob.from_solution(hs), lam, st, t_end)
    msg = (f"{res.message} (FE mesh {fp.mesh.p.shape[1]} vertices, {fp.el.K.shape[0]} dofs;"
           f" elasticity build {fp.build_time_s:.1f} s)")
    return prob.solution(res, lam, t0, {"fem": {"path": Preset.REFERENCE.value, **spec.__dict__}, **st.asdict()}, "fem",
                         message=msg, cls=FemSolution, field=fp.field(res.state.P))


def _blend(prob0: FilmProblem, extra, new_extra, res, lam, st):
    """The film on prob0's gap plus an extra term moved from `extra` towards `new_extra`: the
    full step, or halved until the film's Newton converges from the last state (at small
    lambda the term is as large as the neck height).  Returns (term, result, step taken)."""
    omega, s0 = 1.0, res.state
    while True:
        trial = extra + omega * (new_extra - extra)
        prob = FilmProblem(prob0.r, prob0.G, prob0.base + trial, SPHERE)
        start = State(P=s0.P, h=np.maximum(prob.gap(s0.P, s0.h0), 1e-300), h0=s0.h0)
        res_t = newton(prob, start, lam, st, time.perf_counter() + st.max_time_s)
        if res_t.converged or omega < 1e-3:
            return trial, res_t, omega
        omega *= 0.5


def solve_fem_deformed(lam: float, lH_over_R: float, nu: float = 0.5, spec: FemSpec = REFERENCE,
                       settings: SolverSettings | None = None, tol: float = 1e-10,
                       max_outer: int = 80) -> tuple[FemSolution, dict]:
    """The reference path with the film acting on the *deformed* surface (lateral coupling).

    The models above evaluate the gap at the undeformed radius, h(r) = h0 + s(r) + u_z(r)
    with r read as the plate's coordinate, and load the undeformed surface with -P n_ref.
    Here the film equation is solved on the plate's coordinate rho with

        h(rho) = h0 + s(r) + u_z(r)  at  r + u_r(r) = rho,

    and the film's force is :class:`leidensweep.coupling.surface.FilmLoad`'s, (F_r, F_z) =
    (-P Z', P) per unit plate area on the deformed surface, applied as a dead load at the last
    pass's configuration.  u_r and u_z come from the same FE operator; the map is applied by
    a fixed point on an extra gap term, each pass one FE solve and one Newton solve of the film
    from the last state.

    Used to measure what the lateral coupling changes (`scripts/bench_fem.py`, docs/fem.md).
    Returns the solution (r its plate coordinate) and a dict: the largest |u_r| / l_H over
    r < 1.5 l_H, the outer passes and the last change of the extra term.
    """
    st = settings or SolverSettings()
    t0 = time.perf_counter()
    fp = FemProblem(lam, lH_over_R, nu, spec)
    prob0, el = fp.prob, fp.el
    f = hertzian_factors(lH_over_R, nu)
    rho_n = prob0.r * lH_over_R                     # plate radii of the film nodes [R]
    load = FilmLoad.on(el, fp.keep, rho_n, fd_step=1e-6 * lH_over_R**2)
    Fg = el.gravity_load(f["grav"])
    res = newton(prob0, prob0.from_solution(solve_halfspace(lam, st)), lam, st, time.perf_counter() + st.max_time_s)
    # started from the linear sphere under the film (the undeformed-radius model): its surface
    # slope, not the undeformed sphere's, is the first pass's
    extra, change, n_outer, X = np.zeros(prob0.n), np.inf, 0, fp.displacement(res.state.P)
    while n_outer < max_outer and res.converged:
        n_outer += 1
        X = el.solve(load.follower(res.state.P * f["PH"])(X, False)[0] + Fg)[:, 0]
        rho_v, z_v = load.surface(X)
        new_extra = np.interp(rho_n, rho_v, z_v / f["deltaH"]) - (prob0.base + prob0.G @ res.state.P)
        change = float(np.max(np.abs(new_extra - extra)))
        extra, res, omega = _blend(prob0, extra, new_extra, res, lam, st)
        if omega < 1.0:
            change = np.inf                             # not at the fixed point yet
        if change < tol:
            break
    ok = bool(res.converged and change < tol)
    prob = FilmProblem(prob0.r, prob0.G, prob0.base + extra, SPHERE)
    msg = (f"{res.message} (reference fem, film on the deformed surface: {n_outer} outer passes,"
           f" last change {change:.1e})")
    res = type(res)(state=res.state, iterations=res.iterations, residual=res.residual, converged=ok, message=msg)
    sol = prob.solution(res, lam, t0, {"fem": {"path": Preset.DEFORMED.value, **spec.__dict__}, **st.asdict()},
                        "fem", message=msg, cls=FemSolution, field=el.field(X, lH_over_R, nu))
    contact = load.rv <= 1.5 * lH_over_R
    return sol, {"max_ur_over_lH": float(np.max(np.abs(X[load.ir][contact])) / lH_over_R), "outer": n_outer,
                 "change": change}
