"""The paper authors' fixed-point scheme, kept as the benchmark baseline (`method = "picard"`).

As described in SM section VI (after Hamrock & Dowson 1976), on the same mesh and the same
operators as the Newton solver (:class:`leidensweep.film.FilmProblem`):

* inner loop: for the current gap h, a fresh pressure solve of the (linear in P)
  Reynolds equation; a new gap h* = h0 + r^2/2 + G P; under-relaxation h <- h + 0.5 (h* - h),
  floored at h/10 (the usual positivity safeguard);
* outer loop: a multiplicative update of the gap level by the force ratio,
  h(0) <- h(0) (3 w.P)^(1/4) (a film pressure P ~ h^-4 carries a load ~ h^-4),
  implemented as a shift of h0.

First guess: the rigid closed form, or for lam < 1e-2 the geometry's hertz rung where it
has one (the sphere's: its best start).
It stops when the relative change of h in a sweep and the force error are both below tol,
and reports failure (non-positive gap, NaN, iteration or time cap) like every solver here.

Where it works (default mesh, measured; docs/benchmarks_models.md): the paper's relaxation
0.5 converges for lam >= 0.1; 0.2 down to lam = 1e-2; 0.05 down to lam = 1e-4; below that
no fixed relaxation we tried converges within the caps (the Newton solver does).  The
relaxation is `SolverSettings.relax` (CLI `--relax`).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.linalg import solve_banded

from . import geometry as geo
from .film import FilmProblem, SolveResult, State
from .mesh import make_mesh


def pressure_for_gap(prob, h: np.ndarray, lam: float) -> np.ndarray:
    """Solve D(h, P) = -lam A / h for P (P_N = 0): a tridiagonal system."""
    rey = prob.rey
    m = prob.m
    c = rey.coef
    h3 = h**3
    cf = c * (h3[:-1] + h3[1:])
    lo = np.concatenate(([0.0], cf[: m - 1]))
    diag = -(cf[:m] + lo)
    ab = np.zeros((3, m))
    ab[0, 1:] = cf[: m - 1]         # super-diagonal
    ab[1] = diag
    ab[2, :-1] = cf[: m - 1]        # sub-diagonal: row i+1 couples to P_i via face i+1/2
    rhs = -lam * rey.area[:m] / h[:m]
    P = np.zeros(prob.n)
    P[:m] = solve_banded((1, 1), ab, rhs)
    return P


def solve_picard(lam, settings, r=None, callback=None, relax=None, max_inner=200,
                 geometry="sphere"):
    """Fixed-point solve; `callback(state_h, P, h0, iteration)` is called every sweep.

    relax: under-relaxation (default settings.relax).  A diverging iteration overflows on
    the way; that is reported in the result's message, not as floating-point warnings.
    """
    with np.errstate(all="ignore"):
        return _solve_picard(lam, settings, r, callback, settings.relax if relax is None else relax,
                             max_inner, geometry)


def _start(prob, g, s, lam):
    """(gap, offset) to start from: the rigid guess, or below lam = 1e-2 the baseline's best
    start, the hertz rung's composite gap and pressure."""
    start = g.hertz_guess(prob.r, lam) if lam < 1e-2 else None
    if start is None:
        return s.h.copy(), s.h0
    P0 = prob.balanced(start[0])
    h = start[1]
    return h, float(h[0] - prob.G[0] @ P0)


def _solve_picard(lam, settings, r, callback, relax, max_inner, geometry):
    t0 = time.perf_counter()
    st = settings
    g = geo.get(geometry)
    if r is None:
        r = make_mesh(lam, st.mesh, g)
    prob = FilmProblem.halfspace(r, g)
    s = prob.guess(lam)
    h, h0 = _start(prob, g, s, lam)
    tol = max(st.tol, 1e-12)
    it = 0
    ok, msg = False, ""
    P = s.P
    max_total = st.max_iter * max_inner
    while it < max_total:
        if time.perf_counter() - t0 > st.max_time_s:
            msg = f"time cap of {st.max_time_s} s reached"
            break
        dh = np.inf
        for _ in range(max_inner):
            it += 1
            P = pressure_for_gap(prob, h, lam)
            h_star = prob.gap(P, h0)
            h_new = h + relax * (h_star - h)
            if not np.all(np.isfinite(h_new)):
                msg = "the fixed-point iteration diverged (NaN)"
                break
            # Usual safeguard of such schemes: a relaxed gap may shrink by at most 10x.
            h_new = np.maximum(h_new, 0.1 * h)
            dh = float(np.max(np.abs(h_new - h)) / np.max(h_new))
            h = h_new
            if callback is not None:
                callback(h, P, h0, it)
            if dh < tol:
                break
        if msg:
            break
        F = (prob.w @ P) / prob.target
        if abs(F - 1.0) < tol and dh < tol:
            ok, msg = True, "converged"
            break
        # multiplicative update of the central gap by the force ratio
        shift = h[0] * (F**0.25 - 1.0)
        h0 += shift
        h = h + shift
    else:
        msg = f"iteration cap of {max_total} reached"
    P = pressure_for_gap(prob, h, lam) if np.all(h > 0) else P
    state = State(P=P, h=h, h0=h0)
    R = prob.residual(state, lam)
    ok = bool(ok and np.all(h > 0) and np.all(np.isfinite(R)))
    if not ok:
        msg += f" (relax = {relax:g}; smaller relaxations reach smaller lambda: see --relax)"
    res = SolveResult(state, it, float(np.max(np.abs(R))), ok, f"picard: {msg}")
    return prob.solution(res, lam, t0, {**st.asdict(), "method": "picard", "relax": relax}, "halfspace")
