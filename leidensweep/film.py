"""The steady film problem, apart from its solvers (as py-pde keeps PDEs apart from solvers).

:class:`FilmProblem` is the discrete system of Eq. S12 on a fixed radial mesh (Hertzian
units), for any linear compliance of the solid:

* Reynolds (finite volumes, :class:`leidensweep.kernels.Reynolds`), scaled rows
  R_i = h_i D_i / (lam A_i) + 1 = 0;
* elasticity, linear:  h = h0 + base + G P, with G the compliance (the half-space kernel of
  the geometry, or the finite sphere's surface compliance, :mod:`leidensweep.coupling.condensed`)
  and base the undeformed gap (the parabola, or the exact sphere plus its gravity sag);
* force balance:  w . P / target - 1 = 0  (w: exact weights of int r P dr).

Unknowns: nodal pressures P_0..P_{N-1} (P_N = 0 at the truncation radius), the offset h0,
and the gap h carried as its own state (so a first guess may prescribe h and P
independently; the elastic residual is linear, so one full Newton step removes it).

Solvers over it: :func:`newton` (exact Jacobian J = T_P + T_h [G | 1], dense LU, a
positivity cap on each step and Armijo backtracking; the halfspace and fem models) and the
Picard baseline (:mod:`leidensweep.picard`).  :meth:`FilmProblem.solution` is the one
place a :class:`~leidensweep.solution.Solution` is built from a solver's state.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .geometry import Geometry
from .kernels import Reynolds
from .solution import Solution
from .settings import SolverSettings


@dataclass
class State:
    """A solver state: nodal pressures P (P_N = 0), gap h, offset h0."""

    P: np.ndarray
    h: np.ndarray
    h0: float


@dataclass
class SolveResult:
    """What a solver returns: the final state and the evidence of how it got there."""

    state: State
    iterations: int
    residual: float
    converged: bool
    message: str


class FilmProblem:
    """The discrete film system on nodes r with compliance G and undeformed gap `base`."""

    def __init__(self, r: np.ndarray, G: np.ndarray, base: np.ndarray, geometry: Geometry):
        self.r = np.asarray(r, dtype=float)
        self.geometry = geometry
        self.n = self.r.size
        self.m = self.n - 1  # number of pressure unknowns (P_N = 0)
        self.G = G
        self.base = np.asarray(base, dtype=float)
        self.w = geometry.force_weights(self.r)
        self.target = geometry.force_target
        self.rey = Reynolds(self.r, planar=geometry.planar)

    @classmethod
    def halfspace(cls, r: np.ndarray, geometry: Geometry, deadline: float | None = None) -> "FilmProblem":
        """The half-space problem of a geometry: its kernel and the parabola (may raise
        :class:`leidensweep.kernels.DeadlineExceeded` while building the operator)."""
        r = np.asarray(r, dtype=float)
        return cls(r, geometry.deflection_matrix(r, deadline), geometry.base(r), geometry)

    # elasticity ------------------------------------------------------------------------
    def gap(self, P: np.ndarray, h0: float) -> np.ndarray:
        return h0 + self.base + self.G @ P

    def residual(self, s: State, lam: float) -> np.ndarray:
        R = np.empty(self.m + 1)
        R[: self.m] = self.rey.residual(s.h, s.P, lam)
        R[self.m] = (self.w @ s.P) / self.target - 1.0
        return R

    def newton_step(self, s: State, lam: float, R: np.ndarray):
        """The Newton correction (dP, dh0, dh) from the exact Jacobian."""
        m = self.m
        dP, (hl, hd, hu) = self.rey.derivatives(s.h, s.P, lam)
        G = self.G
        J = np.empty((m + 1, m + 1))
        reynolds_jacobian(J, dP, (hl, hd, hu), G)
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

    # first guesses ----------------------------------------------------------------------
    def balanced(self, P: np.ndarray) -> np.ndarray:
        """P with P_N = 0, scaled to carry the load exactly."""
        P = np.array(P, dtype=float)
        P[-1] = 0.0
        return P * (self.target / (self.w @ P))

    def guess(self, lam: float) -> State:
        """First guess from the rigid rung: closed-form P and gap h0_rigid + base."""
        P = self.balanced(self.geometry.rigid_pressure(self.r, lam))
        h = self.geometry.h0_rigid(lam) + self.base
        return State(P=P, h=h, h0=float(h[0] - (self.G[0] @ P)))

    def from_solution(self, sol: Solution) -> State:
        """Interpolate an earlier solution (continuation) onto this mesh."""
        P = self.balanced(np.interp(self.r, sol.r, sol.p, right=0.0))
        h = np.interp(self.r, sol.r, sol.h)
        far = self.r > sol.r[-1]
        h[far] = sol.h0 + self.base[far]
        return State(P=P, h=np.maximum(h, 1e-300), h0=sol.h0)

    # diagnostics -----------------------------------------------------------------------
    def diagnostics(self, s: State, lam: float) -> dict:
        """Force balance and an independent vapour-mass balance.

        The finite volumes conserve mass exactly by construction, so the mass check
        compares the discrete outflow through the face nearest r = 2 a (just outside the
        underbelly, a the lateral scale) with the evaporation lam int_0^r r/h dr integrated
        by 4-point Gauss on the piecewise-linear gap: their mismatch measures the
        discretisation error of the source, not round-off.  (The total source grows like
        ln r_max, so the far field is left out of the check.)
        """
        faces = self.rey.faces
        k = int(np.argmin(np.abs(faces - 2.0 * self.geometry.lateral_scale(lam))))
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

    def solution(self, res: SolveResult, lam: float, t0: float, settings: dict, model: str,
                 message: str | None = None, cls=Solution, **extra) -> Solution:
        """The one builder of a Solution from a solver's result (diagnostics included; a
        state with a non-positive or non-finite gap is never reported as converged)."""
        s = res.state
        finite = bool(np.all(np.isfinite(s.h)) and np.all(np.isfinite(s.P)) and np.all(s.h > 0))
        ok = bool(res.converged and finite)
        if finite:
            with np.errstate(all="ignore"):
                d = self.diagnostics(s, lam)
        else:
            d = {"force_error": float("nan"), "mass_error": float("nan")}
        return cls(
            lam=lam, r=self.r.copy(), h=np.array(s.h, dtype=float), p=np.array(s.P, dtype=float),
            h0=float(s.h0), model=model, geometry=self.geometry.name, converged=ok,
            iterations=int(res.iterations), residual=float(res.residual),
            force_error=float(d["force_error"]), mass_error=float(d["mass_error"]),
            wall_time_s=time.perf_counter() - t0, message=res.message if message is None else message,
            settings=settings, **extra,
        )


def reynolds_jacobian(J: np.ndarray, dP: tuple, dh: tuple, G: np.ndarray) -> None:
    """Fill the Reynolds rows of a Jacobian in place: J[:m, :m] = T_P + T_h G and the
    offset column J[:m, m] = T_h 1 (every gap moves with h0), T_P and T_h the tridiagonal
    derivatives (lower, diag, upper) of the rows in P and in the gap h = h0 + base + G P
    (m = the number of pressure unknowns).  Built in place: this O(N^2) step rivals the LU."""
    (pl, pd, pu), (hl, hd, hu) = dP, dh
    m = pd.size
    Gc = G[:, :m]
    TG = J[:m, :m]
    np.multiply(hd[:, None], Gc[:m], out=TG)
    TG += hu[:, None] * Gc[1 : m + 1]
    TG[1:] += hl[1:, None] * Gc[: m - 1]
    idx = np.arange(m)
    J[idx, idx] += pd
    J[idx[1:], idx[:-1]] += pl[1:]
    J[idx[:-1], idx[1:]] += pu[:-1]
    col = hl + hd + hu
    col[0] -= hl[0]
    J[:m, m] = col


def newton(prob: FilmProblem, s: State, lam: float, st: SolverSettings, t_end: float) -> SolveResult:
    """Damped Newton from state s (see the module docstring).

    Converged when max |R| < tol, or when the Newton correction has fallen to round-off
    (relative change of h below step_tol) with max |R| < sqrt(tol): on strongly graded
    meshes the scaled residual of the smallest control volumes has a round-off floor
    of order eps * (flux / local source) that no iteration can beat.
    """
    R = prob.residual(s, lam)
    rn = float(np.max(np.abs(R)))
    step_rel = np.inf

    def done():
        return rn < st.tol or (step_rel < st.step_tol and rn < math.sqrt(st.tol))

    for it in range(1, st.max_iter + 1):
        if done():
            return SolveResult(s, it - 1, rn, True, "converged")
        if time.perf_counter() > t_end:
            return SolveResult(s, it - 1, rn, False, f"time cap of {st.max_time_s} s reached")
        dP, dh0, dh = prob.newton_step(s, lam, R)
        # Positivity: the gap may shrink by at most the factor h_floor in one step.
        neg = dh < 0
        alpha = 1.0
        if np.any(neg):
            alpha = min(1.0, float(np.min((1.0 - st.h_floor) * s.h[neg] / -dh[neg])))
        phi0 = float(R @ R)
        accepted = False
        for _ in range(40):
            trial = State(P=s.P + alpha * dP, h=s.h + alpha * dh, h0=s.h0 + alpha * dh0)
            Rt = prob.residual(trial, lam)
            phit = float(Rt @ Rt)
            if np.isfinite(phit) and phit <= (1.0 - 1e-4 * alpha) * phi0:
                accepted = True
                break
            alpha *= 0.5
        step_rel = float(np.max(np.abs(dh) / s.h))
        if not accepted:
            if step_rel < 1e3 * st.step_tol and rn < math.sqrt(st.tol):
                return SolveResult(s, it, rn, True, "converged (round-off floor)")
            return SolveResult(s, it, rn, False, f"line search stalled (max residual {rn:.1e},"
                               f" relative Newton step {step_rel:.1e})")
        step_rel *= alpha
        s, R = trial, Rt
        rn = float(np.max(np.abs(R)))
    if done():
        return SolveResult(s, st.max_iter, rn, True, "converged")
    return SolveResult(s, st.max_iter, rn, False, f"iteration cap of {st.max_iter} reached")
