"""`halfspace` model: the coupled system Eq. S12 solved by globalised Newton.

Unknowns (Hertzian units): nodal pressures P_0..P_{N-1} (P_N = 0 at the truncation
radius) and the offset h0.  Equations:

* Reynolds (finite volumes, :class:`leidensweep.kernels.Reynolds`), scaled rows
  R_i = h_i D_i / (lam A_i) + 1 = 0;
* elasticity, linear:  h = h0 + r^2/2 + G P  (G: :func:`leidensweep.kernels.deflection_matrix`);
* force balance (Eq. S12, third line):  3 w . P - 1 = 0  (w: exact weights of int r P dr).

Newton's method uses the exact Jacobian  J = T_P + T_h [G | 1]  (T_P, T_h tridiagonal
derivatives of the Reynolds rows), solved densely by LU.  The gap h is carried as its own
state so a first guess may prescribe h and P independently (the elastic residual
e = h0 + r^2/2 + G P - h is linear, so one full step removes it).  Globalisation: the step
is capped so the gap never falls below a fraction of its current value (h > 0 always),
then backtracked on the residual norm (Armijo); if that stalls, the solve restarts along a
continuation path in lambda from a regime where the guess is accurate.

The first guess comes from the rigid rung at max(lam, 1e-2); below 1e-2 the solve walks
down in lambda (at most six decades per step), on a half-resolution mesh first when the
target mesh is large, and finishes on the target mesh from the interpolated solution.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np
import scipy.linalg as sla

from .. import kernels
from ..mesh import MeshSpec, lateral_scale, make_mesh
from . import rigid
from .result import Solution


@dataclass(frozen=True)
class SolverSettings:
    """Numerical settings of the halfspace solver.

    tol, step_tol: Newton stops when max |R_i| < tol, or when the relative change of h in
    a step is below step_tol and max |R_i| < sqrt(tol) (round-off floor, see newton);
    max_iter / max_time_s: hard caps (a capped solve is returned with converged=False);
    mesh: the mesh family (:class:`leidensweep.mesh.MeshSpec`); method: "newton" (the
    solver) or "picard" (the paper's fixed-point scheme, kept as a benchmark baseline).
    """

    tol: float = 1e-9
    step_tol: float = 1e-11
    max_iter: int = 80
    max_time_s: float = 60.0
    mesh: MeshSpec = field(default_factory=MeshSpec)
    method: str = "newton"
    h_floor: float = 0.2  # a step may shrink the gap to at most this fraction
    relax: float = 0.5    # method = "picard" only: under-relaxation of the gap update

    def asdict(self) -> dict:
        return asdict(self)


#: Named accuracy presets (mesh families).  Measured accuracy and cost: docs/benchmarks.md.
PRESETS = {
    "fast": MeshSpec(n_core=40.0, n_neck=12.0, grading=0.12, far_growth=0.12, trunc=200.0),
    "default": MeshSpec(),
    "fine": MeshSpec(refine=2.0),
}


def settings_for(preset: str = "default", **overrides) -> SolverSettings:
    """SolverSettings for a named preset; keyword overrides go to SolverSettings."""
    from ..errors import ParameterError

    if preset not in PRESETS:
        raise ParameterError("preset", preset, "one of " + ", ".join(PRESETS))
    st = SolverSettings(mesh=PRESETS[preset], **overrides)
    if st.method not in ("newton", "picard"):
        raise ParameterError("method", st.method, "one of newton, picard")
    if not (0 < st.relax <= 1):
        raise ParameterError("relax", st.relax, "0 < relax <= 1")
    return st


@dataclass
class _State:
    P: np.ndarray
    h: np.ndarray
    h0: float


class HalfspaceProblem:
    """Discrete system on a fixed mesh: residuals, Jacobian, Newton iteration."""

    def __init__(self, r: np.ndarray, geometry: str = "sphere", deadline: float | None = None):
        self.r = np.asarray(r, dtype=float)
        self.geometry = geometry
        self.n = self.r.size
        self.m = self.n - 1  # number of pressure unknowns (P_N = 0)
        self.G = kernels.deflection_matrix(self.r, geometry, deadline=deadline)
        planar = geometry == "cylinder"
        if planar:
            from . import cylinder

            self.w = kernels.line_force_weights(self.r)
            self.target = cylinder.FORCE_TARGET
        else:
            self.w = kernels.force_weights(self.r)
            self.target = 1.0 / 3.0
        self.rey = kernels.Reynolds(self.r, planar=planar)
        self.base = 0.5 * self.r**2

    # elasticity ------------------------------------------------------------------------
    def gap(self, P: np.ndarray, h0: float) -> np.ndarray:
        return h0 + self.base + self.G @ P

    def residual(self, s: _State, lam: float) -> np.ndarray:
        R = np.empty(self.m + 1)
        R[: self.m] = self.rey.residual(s.h, s.P, lam)
        R[self.m] = (self.w @ s.P) / self.target - 1.0
        return R

    def newton_step(self, s: _State, lam: float, R: np.ndarray):
        m = self.m
        (pl, pd, pu), (hl, hd, hu) = self.rey.derivatives(s.h, s.P, lam)
        G = self.G
        # T_h @ G restricted to rows 0..m-1 and columns 0..m-1 (P_N is fixed).
        J = np.empty((m + 1, m + 1))
        Gc = G[:, :m]
        # J_P = T_P + T_h @ G, built in place (this O(N^2) step rivals the LU in cost).
        TG = J[:m, :m]
        np.multiply(hd[:, None], Gc[:m], out=TG)
        TG += hu[:, None] * Gc[1 : m + 1]
        TG[1:] += hl[1:, None] * Gc[: m - 1]
        idx = np.arange(m)
        J[idx, idx] += pd
        J[idx[1:], idx[:-1]] += pl[1:]
        J[idx[:-1], idx[1:]] += pu[:-1]
        J[:m, m] = hl + hd + hu  # d/dh0 (every node's gap moves with h0)
        J[:m, m][0] -= hl[0]
        J[m, :m] = self.w[:m] / self.target
        J[m, m] = 0.0
        e = self.gap(s.P, s.h0) - s.h  # elastic residual of the current state
        Te = hd * e[:m] + hu * e[1 : m + 1]
        Te[1:] += hl[1:] * e[: m - 1]
        rhs = -R.copy()
        rhs[:m] -= Te
        dx = sla.lu_solve(sla.lu_factor(J, overwrite_a=True, check_finite=False), rhs, check_finite=False)
        dP = np.zeros(self.n)
        dP[:m] = dx[:m]
        dh0 = dx[m]
        dh = e + dh0 + G[:, :m] @ dx[:m]
        return dP, dh0, dh

    def newton(self, s: _State, lam: float, st: SolverSettings, t_end: float):
        """Damped Newton from state s.  Returns (state, iterations, residual, converged, msg).

        Converged when max |R| < tol, or when the Newton correction has fallen to round-off
        (relative change of h below step_tol) with max |R| < sqrt(tol): on strongly graded
        meshes the scaled residual of the smallest control volumes has a round-off floor
        of order eps * (flux / local source) that no iteration can beat.
        """
        R = self.residual(s, lam)
        rn = float(np.max(np.abs(R)))
        step_rel = np.inf

        def done():
            return rn < st.tol or (step_rel < st.step_tol and rn < math.sqrt(st.tol))

        for it in range(1, st.max_iter + 1):
            if done():
                return s, it - 1, rn, True, "converged"
            if time.perf_counter() > t_end:
                return s, it - 1, rn, False, f"time cap of {st.max_time_s} s reached"
            dP, dh0, dh = self.newton_step(s, lam, R)
            # Positivity: the gap may shrink by at most the factor h_floor in one step.
            neg = dh < 0
            alpha = 1.0
            if np.any(neg):
                alpha = min(1.0, float(np.min((1.0 - st.h_floor) * s.h[neg] / -dh[neg])))
            phi0 = float(R @ R)
            accepted = False
            for _ in range(40):
                trial = _State(P=s.P + alpha * dP, h=s.h + alpha * dh, h0=s.h0 + alpha * dh0)
                Rt = self.residual(trial, lam)
                phit = float(Rt @ Rt)
                if np.isfinite(phit) and phit <= (1.0 - 1e-4 * alpha) * phi0:
                    accepted = True
                    break
                alpha *= 0.5
            step_rel = float(np.max(np.abs(dh) / s.h))
            if not accepted:
                if step_rel < 1e3 * st.step_tol and rn < math.sqrt(st.tol):
                    return s, it, rn, True, "converged (round-off floor)"
                return s, it, rn, False, f"line search stalled (max residual {rn:.1e}, relative Newton step {step_rel:.1e})"
            step_rel *= alpha
            s, R = trial, Rt
            rn = float(np.max(np.abs(R)))
        if done():
            return s, st.max_iter, rn, True, "converged"
        return s, st.max_iter, rn, False, f"iteration cap of {st.max_iter} reached"

    # first guesses ----------------------------------------------------------------------
    def guess(self, lam: float) -> _State:
        """First guess from the rigid rung: closed-form P and gap h0_rigid + r^2/2."""
        if self.geometry == "cylinder":
            from . import cylinder

            P = cylinder.rigid_pressure(self.r, lam)
            h = float(cylinder.h0_rigid(lam)) + self.base
        else:
            P = rigid.pressure(self.r, lam)
            h = rigid.h0_rigid(lam) + self.base
        P[-1] = 0.0
        P *= self.target / (self.w @ P)  # exact force balance from the start
        h0 = float(h[0] - (self.G[0] @ P))
        return _State(P=P, h=h, h0=h0)

    def from_solution(self, sol: Solution) -> _State:
        """Interpolate an earlier solution (continuation) onto this mesh."""
        P = np.interp(self.r, sol.r, sol.p, right=0.0)
        P[-1] = 0.0
        P *= self.target / (self.w @ P)
        h = np.interp(self.r, sol.r, sol.h)
        far = self.r > sol.r[-1]
        h[far] = sol.h0 + self.base[far]
        return _State(P=P, h=np.maximum(h, 1e-300), h0=sol.h0)

    # diagnostics -----------------------------------------------------------------------
    def diagnostics(self, s: _State, lam: float) -> dict:
        """Force balance and an independent vapour-mass balance.

        The finite volumes conserve mass exactly by construction, so the mass check
        compares the discrete outflow through the face nearest r = 2 a (just outside the
        underbelly) with the evaporation lam int_0^r r/h dr integrated by 4-point Gauss on
        the piecewise-linear gap: their mismatch measures the discretisation error of the
        source, not round-off.  (The total source grows like ln r_max, so the far field
        is left out of the check.)
        """
        faces = self.rey.faces
        k = int(np.argmin(np.abs(faces - 2.0 * lateral_scale(lam, self.geometry))))
        q_out = -self.rey.fluxes(s.h, s.P)[k]
        x, w = np.polynomial.legendre.leggauss(4)
        x = 0.5 * (x + 1.0)
        w = 0.5 * w
        a_, b_ = self.r[:-1], self.r[1:]
        rr = a_[:, None] + (b_ - a_)[:, None] * x
        hh = s.h[:-1, None] + (s.h[1:] - s.h[:-1])[:, None] * x
        wr = (lambda v: np.ones_like(v)) if self.rey.planar else (lambda v: v)
        el = np.sum(w * wr(rr) / hh, axis=1) * (b_ - a_)
        # elements 0..k-1 lie fully inside the face; element k up to its midpoint
        xm = 0.5 * x
        rm = a_[k] + (b_[k] - a_[k]) * xm
        hm = s.h[k] + (s.h[k + 1] - s.h[k]) * xm
        src = lam * (np.sum(el[:k]) + np.sum(0.5 * w * wr(rm) / hm) * (b_[k] - a_[k]))
        return {
            "force_error": abs((self.w @ s.P) / self.target - 1.0),
            "mass_error": abs(q_out - src) / src,
        }


def _solution(prob, s, lam, it, rn, ok, msg, t0, st) -> Solution:
    d = prob.diagnostics(s, lam)
    if not (ok and np.all(s.h > 0) and np.all(np.isfinite(s.P))):
        ok = False
    return Solution(
        lam=lam, r=prob.r.copy(), h=s.h.copy(), p=s.P.copy(), h0=float(s.h0), model="halfspace",
        geometry=prob.geometry,
        converged=bool(ok), iterations=int(it), residual=float(rn),
        force_error=float(d["force_error"]), mass_error=float(d["mass_error"]),
        wall_time_s=time.perf_counter() - t0, message=msg, settings=st.asdict(),
    )


def _capped(lam, r, geometry, msg, t0, st) -> Solution:
    """A solve stopped before it had a state: NaN profiles, converged = False."""
    nan = np.full(np.asarray(r).size, np.nan)
    return Solution(lam=lam, r=np.asarray(r, dtype=float).copy(), h=nan, p=nan.copy(), h0=float("nan"),
                    model="halfspace", geometry=geometry, converged=False, iterations=0,
                    residual=float("nan"), force_error=float("nan"),
                    wall_time_s=time.perf_counter() - t0, message=msg, settings=st.asdict())


#: The rigid closed form is an accurate enough first guess down to this lambda; below it the
#: solve starts here and continues in lambda.
LAM_START = 1e-2
#: Largest ratio between consecutive lambdas of the continuation path (measured: Newton
#: converges from the lam = 1e-2 solution to any lam >= 1e-12 in <= 24 iterations).
PATH_FACTOR = 1e6
#: Meshes larger than this first solve on a mesh of half the resolution (see solve_halfspace).
COARSE_NODES = 150


def _continuation(prob, lam, st, t_end, factor):
    """Solve from the rigid guess at max(lam, LAM_START), then walk down to lam."""
    lam0 = max(lam, LAM_START)
    n_steps = int(math.ceil(math.log(lam0 / lam) / math.log(factor) - 1e-9))
    path = [lam0] + [lam0 * (lam / lam0) ** (k / n_steps) for k in range(1, n_steps + 1)]
    s = prob.guess(lam0)
    total = 0
    # Intermediate points are only first guesses for the next: a loose tolerance will do.
    loose = replace(st, tol=max(st.tol, 1e-4), step_tol=max(st.step_tol, 1e-4))
    for k, lam_k in enumerate(path):
        s, it, rn, ok, msg = prob.newton(s, lam_k, st if k == len(path) - 1 else loose, t_end)
        total += it
        if not ok:
            if k < len(path) - 1:
                msg = f"continuation failed at lam = {lam_k:.3g}: {msg}"
            return s, total, rn, False, msg
    if len(path) > 1:
        msg = f"{msg} ({len(path) - 1}-step continuation from lam = {lam0:g})"
    return s, total, rn, True, msg


def solve_halfspace(
    lam: float,
    settings: SolverSettings = SolverSettings(),
    r: np.ndarray | None = None,
    guess: Solution | None = None,
    geometry: str = "sphere",
) -> Solution:
    """Solve Eq. S12 at one lambda.

    r: mesh nodes (default :func:`leidensweep.mesh.make_mesh` for this lambda);
    guess: an earlier solution to start from (continuation), else the analytic rungs.
    Non-convergence is reported in the result (converged=False, message), never raised.
    """
    t0 = time.perf_counter()
    st = settings
    if st.method == "picard":
        from .picard import solve_picard

        return solve_picard(lam, st, r=r, geometry=geometry, relax=st.relax)
    # One wall-time cap for everything below: operator builds, the coarse pre-solve, Newton.
    t_end = t0 + st.max_time_s
    if r is None:
        r = make_mesh(lam, st.mesh, geometry)
    try:
        prob = HalfspaceProblem(r, geometry, deadline=t_end)
    except kernels.DeadlineExceeded as e:
        return _capped(lam, r, geometry, f"time cap of {st.max_time_s} s reached while {e}", t0, st)
    total_it = 0
    ok = False
    if guess is None and lam < LAM_START and prob.n > COARSE_NODES:
        # Walk the continuation path on a mesh of half the resolution (an eighth of the LU
        # cost), then finish here from the interpolated solution.
        left = max(t_end - time.perf_counter(), 1e-3)
        half = replace(st, mesh=replace(st.mesh, refine=0.5 * st.mesh.refine), max_time_s=left)
        coarse = solve_halfspace(lam, half, geometry=geometry)
        if coarse.converged:
            guess = coarse
    if guess is not None:
        s, total_it, rn, ok, msg = prob.newton(prob.from_solution(guess), lam, st, t_end)
        if ok and guess.model == "halfspace" and guess.lam == lam:
            total_it += guess.iterations
            msg = f"{msg} (started from a {guess.n_nodes}-node solution)"
    if not ok:
        for factor in (PATH_FACTOR, 10.0):  # a short path first, a careful one as fallback
            s, it, rn, ok, msg = _continuation(prob, lam, st, t_end, factor)
            total_it += it
            if ok or time.perf_counter() > t_end:
                break
    return _solution(prob, s, lam, total_it, rn, ok, msg, t0, st)
