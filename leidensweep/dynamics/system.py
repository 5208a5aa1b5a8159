"""The drop system: the squeeze film with evaporation, the elastic gap, the sphere's inertia
and its support, as residual and exact Jacobian of one implicit step (docs/dynamics.md).

In Hertzian units (r~ = r/l_H, h~ = h/delta_H, P~ = P/P_H, time in T):

    film     dh~/dt~ = (1/r~) d/dr~ (r~ h~^3/12 dP~/dr~) + e lam / h~   (Eq. 2 with storage),
    sphere   h0~'' = Gamma (3 int r~ P~ dr~ - 1 + s),
    ablation a~' = eps lam / h~,

the Reynolds rows of the steady problem (:class:`leidensweep.film.FilmProblem`) plus the
storage, the kinematics h0' = V and the force balance (without inertia, the force balance
alone).  Each step is a chord Newton with the exact Jacobian, refreshed when it stalls or the
step's BDF coefficient has moved; the ablated depth is lagged inside it (its coupling is of
order eps = rho_v / rho_s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..coupling.compliance import Gap
from ..film import reynolds_jacobian
from .scene import DropSettings, NDScene


#: LAPACK's dense LU and solve, called directly: scipy.linalg's lu_factor and lu_solve wrap
#: every call for batched arrays (scipy >= 1.15), about 30 us a call, and a step makes five.
_GETRF, _GETRS = sla.get_lapack_funcs(("getrf", "getrs"), (np.empty((1, 1)),))


def dense_lu(J: np.ndarray):
    """The LU factors of the square J (overwritten), as scipy.linalg.lu_factor gives them;
    LinAlgError where a pivot is exactly zero."""
    lu, piv, info = _GETRF(J, overwrite_a=True)
    if info != 0:
        raise sla.LinAlgError(f"getrf: info = {info} (a zero pivot)")
    return lu, piv


def dense_solve(factors, b: np.ndarray) -> np.ndarray:
    """The solution of J x = b from :func:`dense_lu`'s factors (b overwritten)."""
    x, _ = _GETRS(factors[0], factors[1], b, overwrite_b=True)
    return x


@dataclass(frozen=True)
class History:
    """What a BDF step needs of the past: the last state and the increments of the step
    before it, with the step's coefficients y' ~ c0 (y - y_n) - c2 (y_n - y_{n-1})."""

    c0: float
    c2: float
    P: np.ndarray
    h0: float
    V: float
    a: np.ndarray
    dh: np.ndarray
    dh0: float
    dV: float
    da: np.ndarray
    q: np.ndarray = None      # the solid's own state (a ringing sphere), empty otherwise
    dq: np.ndarray = None


class ChordNewton:
    """One implicit step's Newton solve, shared by the drop systems: a chord Newton with the
    exact Jacobian, refreshed when it stalls or the step's BDF coefficient has moved, the
    ablated depth lagged inside it (its coupling is O(eps)), and every gap kept positive.

    A system provides evaluate (residual, gap, gap rate, row scales), jacobian_of, gap,
    increment, and the unknowns' layout (P[:m], h0, V, then its solid state q)."""

    def solve_step(self, y0, t, k: "History", tol: float):
        """Newton for one step from the guess y0 = (P, h0, V, q) to the scaled residual tol
        (DropSettings.newton_tol_for); returns (P, h0, V, q, a, h, hdot, iterations) or None
        when it fails (q: empty without a solid state)."""
        P, h0, V, q = y0
        st, m = self.st, self.m
        a = k.a
        step_rel = np.inf
        rn_prev = None
        # accepted short of tol only where Newton has stalled at round-off, or ran out
        # of iterations, and then no looser than 1e-5
        fallback = max(tol, min(math.sqrt(tol), 1e-5))
        for it in range(1, st.max_newton + 1):
            if self.ablation:  # lagged: a's coupling to the step is O(eps)
                h = self.gap(P, h0, a, q)
                a = k.a + (self.eps * self.lam * self.e / np.maximum(h, 1e-300) + k.c2 * k.da) / k.c0
            R, h, hdot, scale = self.evaluate(P, h0, V, q, a, t, k)
            if not np.all(np.isfinite(R)) or np.any(h <= 0):
                return None
            rn = float(np.max(np.abs(R) / scale))
            if rn < tol or (step_rel < 1e-13 and rn < fallback):
                self.last_residual = rn
                return P, h0, V, q, a, h, hdot, it - 1
            # chord Newton: the last factorisation while it converges fast and the step's c0 is
            # close to the one it was made with; a fresh exact Jacobian otherwise
            fresh = (self._lu is None or abs(self._lu[1] / k.c0 - 1.0) > 0.3
                     or (rn_prev is not None and rn > 0.3 * rn_prev))
            if fresh:
                try:
                    J = self.jacobian_of(P, h0, q, a, t, k, h, hdot)
                    self._lu = (dense_lu(J), k.c0)
                except (ValueError, sla.LinAlgError):
                    return None
            rn_prev = rn
            dx = dense_solve(self._lu[0], -R)
            dP = np.zeros_like(P)
            dP[:m] = dx[:m]
            dq = dx[m + 2:]
            dh = self.increment(dP, dx[m], dq, 0.0)
            alpha = 1.0
            neg = dh < 0
            if np.any(neg):  # positivity: a gap may shrink by at most half in one iteration
                alpha = min(1.0, float(np.min(0.5 * h[neg] / -dh[neg])))
            P, h0, V, q = P + alpha * dP, h0 + alpha * dx[m], V + alpha * dx[m + 1], q + alpha * dq
            step_rel = alpha * float(np.max(np.abs(dh) / h))
        R, h, hdot, scale = self.evaluate(P, h0, V, q, a, t, k)
        ok = bool(np.all(np.isfinite(R)) and np.all(h > 0))
        self.last_residual = float(np.max(np.abs(R) / scale)) if ok else math.inf
        ok = ok and self.last_residual < fallback
        return (P, h0, V, q, a, h, hdot, st.max_newton) if ok else None


class DropSystem(ChordNewton):
    """The drop system on one film problem and compliance: its residual, exact Jacobian and
    one implicit step's Newton solve (the step's BDF coefficients in a :class:`History`).

    Unknowns of a step: the nodal pressures P, the offset h0 and its rate V; the gap follows
    from the compliance, h = h0 + base + G P + s sag + a (:class:`leidensweep.coupling.compliance.Gap`).
    A stateful (elastodynamic) compliance adds its state as further unknowns after V."""

    def __init__(self, gap: Gap, lam: float, Gamma: float, eps: float, nd: NDScene, st: DropSettings):
        if gap.state_size:
            raise ValueError("a stateful compliance needs the elastodynamic drop system")
        prob = gap.problem
        self.gapmodel, self.prob, self.lam, self.Gamma, self.eps = gap, prob, lam, Gamma, eps
        # the finite sphere's gravity sag enters as a rank-one part of the compliance (Gap):
        # the pole carries no load at any instant
        self.G = gap.derivative()
        self.nd, self.st = nd, st
        self.m = prob.m
        self.area = prob.rey.area
        self.e = 1.0 if nd.evaporation else 0.0
        self.inertia = nd.inertia
        self.ablation = nd.ablation
        self._lu = None  # (LU factors, c0): a chord Newton reuses them across iterations and steps
        self.last_residual = 0.0
        self.nq = 0      # no solid state: the elasticity is quasi-static

    def support(self, t: float, h0: float) -> tuple[float, float]:
        """(support force / W, its derivative in h0)."""
        nd = self.nd
        if not nd.string:
            return nd.support_fraction, 0.0
        s = 1.0 + nd.string_stiffness * (nd.height - nd.string_speed * t - h0)
        return (s, -nd.string_stiffness) if s > 0 else (0.0, 0.0)

    def gap(self, P, h0, a, q=None):
        return self.gapmodel.gap(P, h0, a)

    def increment(self, dP, dh0, dq, da) -> np.ndarray:
        """h - h_n from the increments of the unknowns (without cancellation far out)."""
        return dh0 + self.G @ dP + da

    def force(self, P, q=None) -> float:
        return float(self.prob.w @ P) / self.prob.target

    def load(self, P, q) -> np.ndarray:
        return P

    def modal_energy(self, q) -> float:
        return 0.0

    def residual_energy(self, P, q) -> float:
        return 0.0

    def damping_power(self, q) -> float:
        return 0.0

    def collocation_work(self, P_old, q_old, P_new, q_new) -> float:
        return 0.0

    def contact(self, h):
        return np.zeros(0), np.zeros(0)

    def error(self, dq, pred, q, q_old, rtol: float, C: float) -> float:
        return 0.0

    def rates(self, P, h0, V, a, t, k: "History"):
        """(dh/dt, dh0/dt, dV/dt) by the step's BDF formula, from the increments over the step
        (h - h_n = (h0 - h0_n) + G (P - P_n) + (a - a_n)): far out the gap is ~1e4 and
        differencing gaps would lose the increments to round-off."""
        dh = (h0 - k.h0) + self.G @ (P - k.P) + (a - k.a)
        return (k.c0 * dh - k.c2 * k.dh, k.c0 * (h0 - k.h0) - k.c2 * k.dh0, k.c0 * (V - k.V) - k.c2 * k.dV)

    def residual(self, P, h0, V, a, t, k: "History"):
        """Scaled residual: Reynolds rows with storage, the kinematics and the force balance."""
        prob, lam = self.prob, self.lam
        h = self.gap(P, h0, a)
        hdot, h0dot, Vdot = self.rates(P, h0, V, a, t, k)
        R = np.empty(self.m + 2)
        R[: self.m] = prob.rey.residual(h, P, lam) - (1.0 - self.e) - h[: self.m] * hdot[: self.m] / lam
        R[self.m] = h0dot - V
        s, _ = self.support(t, h0)
        R[self.m + 1] = (Vdot / self.Gamma if self.inertia else 0.0) - (self.force(P) - 1.0 + s)
        return R, h, hdot

    def jacobian(self, P, h0, a, t, k: "History", h, hdot):
        prob, lam, m, c0 = self.prob, self.lam, self.m, k.c0
        dP, (hl, hd, hu) = prob.rey.derivatives(h, P, lam)
        hd = hd - (c0 * h[:m] + hdot[:m]) / lam  # the storage term h dh/dt / lam
        J = np.zeros((m + 2, m + 2))
        reynolds_jacobian(J, dP, (hl, hd, hu), self.G)  # the steady rows, with the storage
        _, ds = self.support(t, h0)
        J[m, m], J[m, m + 1] = c0, -1.0     # h0' = V
        J[m + 1, :m] = -prob.w[:m] / prob.target
        J[m + 1, m] = -ds
        J[m + 1, m + 1] = c0 / self.Gamma if self.inertia else 0.0
        return J

    def row_scale(self, h, P, hdot) -> np.ndarray:
        """The size of each row's own terms: far out the gap is large and its flux and storage
        terms dwarf the O(1) evaporation term, so a residual is judged against them (row
        scaling changes no Newton step, only when a step counts as converged)."""
        m, lam = self.m, self.lam
        q = np.abs(self.prob.rey.fluxes(h, P))
        flux = np.concatenate(([0.0], q))[:m] + q[:m]
        out = np.ones(m + 2)
        out[:m] = 1.0 + h[:m] * (flux / self.area[:m] + np.abs(hdot[:m])) / lam
        return out

    def evaluate(self, P, h0, V, q, a, t, k: "History"):
        """(residual, gap, gap rate, row scales) of a state (ChordNewton's interface)."""
        R, h, hdot = self.residual(P, h0, V, a, t, k)
        return R, h, hdot, self.row_scale(h, P, hdot)

    def jacobian_of(self, P, h0, q, a, t, k: "History", h, hdot):
        return self.jacobian(P, h0, a, t, k, h, hdot)
