"""`halfspace` model: the film problem of Eq. S12 with the half-space compliance, by Newton.

The discrete system and the Newton iteration are :mod:`leidensweep.film`
(:meth:`FilmProblem.halfspace` with the geometry's kernel, :func:`leidensweep.film.newton`);
this module is the driver: mesh, first guess, continuation, the coarse pre-solve and the
wall-time cap that bounds all of them.

The first guess comes from the rigid rung at max(lam, LAM_START); below it the solve walks
down in lambda (at most PATH_FACTOR per step), on a half-resolution mesh first when the
target mesh is large, and finishes on the target mesh from the interpolated solution.
`method = "picard"` hands the same problem to the paper's fixed-point scheme instead
(:mod:`leidensweep.picard`).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from . import geometry as geo
from .film import FilmProblem, SolveResult, newton
from .kernels import DeadlineExceeded
from .mesh import make_mesh
from .settings import Method, SolverSettings
from . import picard
from .solution import Solution

#: the name this driver's results carry (`Solution.model`)
NAME = "halfspace"

#: The rigid closed form is an accurate enough first guess down to this lambda; below it the
#: solve starts here and continues in lambda (a numerical choice, not a regime boundary).
LAM_START = 1e-2
#: Largest ratio between consecutive lambdas of the continuation path (measured: Newton
#: converges from the lam = 1e-2 solution to any lam >= 1e-12 in <= 24 iterations).
PATH_FACTOR = 1e6
#: Meshes larger than this first solve on a mesh of half the resolution (see solve_halfspace).
COARSE_NODES = 150


def _capped(lam, r, geometry, msg, t0, st) -> Solution:
    """A solve stopped before it had a state: NaN profiles, converged = False."""
    nan = np.full(np.asarray(r).size, np.nan)
    return Solution(lam=lam, r=np.asarray(r, dtype=float).copy(), h=nan, p=nan.copy(), h0=float("nan"),
                    model=NAME, geometry=geometry.name, converged=False, iterations=0,
                    residual=float("nan"), force_error=float("nan"),
                    wall_time_s=time.perf_counter() - t0, message=msg, settings=st.asdict())


def _continuation(prob: FilmProblem, lam, st, t_end, factor) -> SolveResult:
    """Solve from the rigid guess at max(lam, LAM_START), then walk down to lam."""
    lam0 = max(lam, LAM_START)
    n_steps = int(math.ceil(math.log(lam0 / lam) / math.log(factor) - 1e-9))
    path = [lam0] + [lam0 * (lam / lam0) ** (k / n_steps) for k in range(1, n_steps + 1)]
    s = prob.guess(lam0)
    total = 0
    # Intermediate points are only first guesses for the next: a loose tolerance will do.
    loose = replace(st, tol=max(st.tol, 1e-4), step_tol=max(st.step_tol, 1e-4))
    for k, lam_k in enumerate(path):
        res = newton(prob, s, lam_k, st if k == len(path) - 1 else loose, t_end)
        total += res.iterations
        s = res.state
        if not res.converged:
            msg = res.message if k == len(path) - 1 else f"continuation failed at lam = {lam_k:.3g}: {res.message}"
            return SolveResult(s, total, res.residual, False, msg)
    msg = res.message
    if len(path) > 1:
        msg = f"{msg} ({len(path) - 1}-step continuation from lam = {lam0:g})"
    return SolveResult(s, total, res.residual, True, msg)


def solve_halfspace(
    lam: float,
    settings: SolverSettings = SolverSettings(),
    r: np.ndarray | None = None,
    guess: Solution | None = None,
    geometry: "str | geo.Geometry" = "sphere",
) -> Solution:
    """Solve Eq. S12 at one lambda.

    r: mesh nodes (default :func:`leidensweep.mesh.make_mesh` for this lambda);
    guess: an earlier solution to start from (continuation), else the analytic rungs.
    Non-convergence is reported in the result (converged=False, message), never raised.
    """
    t0 = time.perf_counter()
    st = settings
    g = geo.get(geometry)
    if st.method is Method.PICARD:
        return picard.solve_picard(lam, st, r=r, geometry=g)
    # One wall-time cap for everything below: operator builds, the coarse pre-solve, Newton.
    t_end = t0 + st.max_time_s
    if r is None:
        r = make_mesh(lam, st.mesh, g)
    try:
        prob = FilmProblem.halfspace(r, g, deadline=t_end)
    except DeadlineExceeded as e:
        return _capped(lam, r, g, f"time cap of {st.max_time_s} s reached while {e}", t0, st)
    res = None
    extra_it = 0
    note = ""
    from_coarse = False
    if guess is None and lam < LAM_START and prob.n > COARSE_NODES:
        # Walk the continuation path on a mesh of half the resolution (an eighth of the LU
        # cost), then finish here from the interpolated solution.
        left = max(t_end - time.perf_counter(), 1e-3)
        half = replace(st, mesh=replace(st.mesh, refine=0.5 * st.mesh.refine), max_time_s=left)
        coarse = solve_halfspace(lam, half, geometry=g)
        if coarse.converged:
            guess, from_coarse = coarse, True
    if guess is not None:
        res = newton(prob, prob.from_solution(guess), lam, st, t_end)
        extra_it = res.iterations
        if res.converged and from_coarse:
            extra_it += guess.iterations
            note = f" (started from a {guess.n_nodes}-node solution)"
    if res is None or not res.converged:
        total = extra_it
        for factor in (PATH_FACTOR, 10.0):  # a short path first, a careful one as fallback
            res = _continuation(prob, lam, st, t_end, factor)
            total += res.iterations
            if res.converged or time.perf_counter() > t_end:
                break
        extra_it, note = total, ""
    res = replace(res, iterations=extra_it, message=res.message + note)
    return prob.solution(res, lam, t0, st.asdict(), NAME)
