"""The drop system of a sphere that rings: the squeeze film with evaporation on the modal finite
sphere (:class:`leidensweep.coupling.modal.ModalGap`), its rigid fall, and the plate's contact
law, as residual and exact Jacobian of one implicit step (docs/dynamics.md, "The ringing
sphere").

In Hertzian units (gap in delta_H, r in l_H, pressure in P_H, time in T), with p = P + Pc the
load on the underbelly (film and contact pressure):

    film      the Reynolds rows of :class:`leidensweep.dynamics.system.DropSystem`, on
              h = D + base + A y + G_res p + a (or P = 0 for a dry impact: no vapour),
    sphere    D' = V,  V' / Gamma = w.p / target - 1 + s,
    modes     y' = Omega u,  u' + 2 zeta Omega u + Omega y = (B p) / Omega,
    contact   Pc = k_c (h_c - h)^2 / h  where h < h_c, else 0,

with u = v / Omega the modal rates in units of amplitude (every modal row is then of the size
of y), zeta the gel's modal damping ratio and k_c = hardness E delta_H / (h_c P_H): a
repulsion that is C1 at the contact height (no kick at touchdown) and grows without bound as
the gap closes (the gap stays positive, so the film rows stay defined).  Its stiffness is a
numerical parameter: results converge as it grows (measured in docs/dynamics.md).

Each step is a chord Newton with the exact Jacobian, refreshed when it stalls or the step's BDF
coefficient has moved; the ablated depth is lagged inside it, as in the quasi-static system.
"""

from __future__ import annotations

import numpy as np

from ..coupling.modal import ModalGap
from .scene import DropSettings, NDScene
from .system import ChordNewton, History


def contact_pressure(h: np.ndarray, hc: float, kc: float) -> tuple[np.ndarray, np.ndarray]:
    """(Pc, dPc/dh) of the contact law k_c (h_c - h)^2 / h below h_c (zero above)."""
    on = h < hc
    if not on.any():  # the usual case, in flight and on the vapour
        return np.zeros(h.shape), np.zeros(h.shape)
    hh = np.where(on, np.maximum(h, 1e-150), hc)
    d = np.where(on, hc - hh, 0.0)
    return kc * d * d / hh, np.where(on, -kc * (hc * hc - hh * hh) / (hh * hh), 0.0)


class ElasticDropSystem(ChordNewton):
    """The drop system on a ringing sphere (see the module docstring).

    Unknowns of a step: P (m film pressures), D, V, then the solid state q = (y, u, Pc): the
    N modal amplitudes, their rates and the contact pressure on the first mc nodes (where the
    film mesh is uniform; a contact that spreads beyond them is reported by the run)."""

    def __init__(self, gap: ModalGap, lam: float, Gamma: float, eps: float, nd: NDScene, st: DropSettings,
                 zeta: float, hardness: float, contact_nodes: int, film: bool = True):
        prob = gap.problem
        self.gapmodel, self.prob, self.lam, self.Gamma, self.eps = gap, prob, lam, Gamma, eps
        self.nd, self.st, self.zeta, self.film = nd, st, float(zeta), bool(film)
        self.m, self.n = prob.m, prob.n
        self.N = gap.modes
        self.mc = int(min(contact_nodes, prob.m))
        self.G = gap.G_res
        self.A, self.Om = gap.A, gap.Omega
        self.Bs = gap.B / gap.Omega[:, None] ** 2       # (B p) / Omega^2: the static amplitude per load
        self.area = prob.rey.area
        self.e = 1.0 if nd.evaporation else 0.0
        self.inertia = True
        self.ablation = nd.ablation
        self.hc = nd.contact_height
        self.kc = hardness * nd.contact_modulus / nd.contact_height
        self.wt = prob.w / prob.target
        # the antisymmetric part of the collocated compliance in the force pairing: the load's
        # work through it is not stored as elastic energy (collocation_work)
        WG = self.wt[:, None] * self.G
        self.G_skew = 0.5 * (WG - WG.T)
        self.nq = 2 * self.N + self.mc
        self._lu = None
        self.last_residual = 0.0
        # the gap's derivative in the unknowns (P, D, V, y, u, Pc): constant (the system is
        # linear in its elasticity); the film rows multiply it by their tridiagonal dR/dh
        N, m, mc = self.N, self.m, self.mc
        H = np.zeros((self.n, m + 2 + 2 * N + mc))
        H[:, :m] = self.G[:, :m]
        H[:, m] = 1.0
        H[:, m + 2:m + 2 + N] = self.A
        H[:, m + 2 + 2 * N:] = self.G[:, :mc]
        self.Hx = H

    # the state ----------------------------------------------------------------------------
    def split(self, q):
        N = self.N
        return q[:N], q[N:2 * N], q[2 * N:]

    def load(self, P, q) -> np.ndarray:
        p = P.copy()
        p[: self.mc] += q[2 * self.N:]
        return p

    def gap(self, P, h0, a, q):
        return self.gapmodel.gap(self.load(P, q), h0, a, q[: self.N])

    def increment(self, dP, dh0, dq, da) -> np.ndarray:
        """h - h_n from the increments of the unknowns (without cancellation far out)."""
        return dh0 + self.G @ self.load(dP, dq) + self.A @ dq[: self.N] + da

    def force(self, P, q=None) -> float:
        return float(self.wt @ (P if q is None else self.load(P, q)))

    def support(self, t: float, h0: float) -> tuple[float, float]:
        nd = self.nd
        if not nd.string:
            return nd.support_fraction, 0.0
        s = 1.0 + nd.string_stiffness * (nd.height - nd.string_speed * t - h0)
        return (s, -nd.string_stiffness) if s > 0 else (0.0, 0.0)

    def contact(self, h):
        return contact_pressure(h[: self.mc], self.hc, self.kc)

    # energies (units of W delta_H) ----------------------------------------------------------
    def modal_energy(self, q) -> float:
        y, u, _ = self.split(q)
        return 0.5 * self.gapmodel.energy_factor * float(np.sum(self.Om**2 * (y * y + u * u)))

    def residual_energy(self, P, q) -> float:
        """1/2 p.diag(w) G_res p / target: the static correction's stored energy."""
        p = self.load(P, q)
        return 0.5 * float((self.wt * p) @ (self.G @ p))

    def collocation_work(self, P_old, q_old, P_new, q_new) -> float:
        """The load's work through the antisymmetric part K of diag(w) G_res / target over a
        step, p_old.K.p_new: the trapezoid of the load's work on the static correction's
        displacement is the change of its stored energy 1/2 p.S.p (S the symmetric part)
        plus exactly this.  A non-conservative residue of the collocation (the compliance is
        not symmetric in the force pairing), not of the physics; the energy balance counts
        it apart, so that what is left of the balance is the integrator's."""
        return float(self.load(P_old, q_old) @ (self.G_skew @ self.load(P_new, q_new)))

    def damping_power(self, q) -> float:
        u = q[self.N:2 * self.N]
        return self.gapmodel.energy_factor * 2.0 * self.zeta * float(np.sum(self.Om**3 * u * u))

    def free_flight(self, q, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """(q, dh/dt of the modes) after tau [T] of flight without load (no film, no contact):
        each mode a free damped oscillator, y'' + 2 zeta Omega y' + Omega^2 y = 0, solved
        exactly (zeta < 1)."""
        N, Om = self.N, self.Om
        y0, v0 = q[:N], Om * q[N:2 * N]
        sig, wd = self.zeta * Om, Om * np.sqrt(1.0 - self.zeta**2)
        e, c, s = np.exp(-sig * tau), np.cos(wd * tau), np.sin(wd * tau)
        y = e * (y0 * c + (v0 + sig * y0) / wd * s)
        yd = e * (v0 * c - (sig * v0 + Om**2 * y0) / wd * s)
        return np.concatenate((y, yd / Om, np.zeros(self.mc))), self.A @ yd

    # the step -------------------------------------------------------------------------------
    def rates(self, P, h0, V, q, a, k: History):
        dh = self.increment(P - k.P, h0 - k.h0, q - k.q, a - k.a)
        dq = q - k.q
        return (k.c0 * dh - k.c2 * k.dh, k.c0 * (h0 - k.h0) - k.c2 * k.dh0, k.c0 * (V - k.V) - k.c2 * k.dV,
                k.c0 * dq - k.c2 * k.dq)

    def residual(self, P, h0, V, q, a, t, k: History):
        m, N, lam = self.m, self.N, self.lam
        h = self.gap(P, h0, a, q)
        hdot, h0dot, Vdot, qdot = self.rates(P, h0, V, q, a, k)
        y, u, Pc = self.split(q)
        yd, ud = qdot[:N], qdot[N:2 * N]
        p = self.load(P, q)
        R = np.empty(m + 2 + self.nq)
        if self.film:
            R[:m] = self.prob.rey.residual(h, P, lam) - (1.0 - self.e) - h[:m] * hdot[:m] / lam
        else:
            R[:m] = P[:m]
        R[m] = h0dot - V
        s, _ = self.support(t, h0)
        R[m + 1] = Vdot / self.Gamma - (float(self.wt @ p) - 1.0 + s)
        Om = self.Om
        R[m + 2:m + 2 + N] = yd / Om - u
        R[m + 2 + N:m + 2 + 2 * N] = ud / Om + 2.0 * self.zeta * u + y - self.Bs @ p
        R[m + 2 + 2 * N:] = Pc - self.contact(h)[0]
        return R, h, hdot, qdot

    def jacobian(self, P, h0, q, a, t, k: History, h, hdot):
        m, N, mc, lam, c0 = self.m, self.N, self.mc, self.lam, k.c0
        nx = m + 2 + self.nq
        J = np.zeros((nx, nx))
        Hx = self.Hx
        if self.film:
            (pl, pd, pu), (hl, hd, hu) = self.prob.rey.derivatives(h, P, lam)
            hd = hd - (c0 * h[:m] + hdot[:m]) / lam
            J[:m] = hd[:, None] * Hx[:m] + hu[:, None] * Hx[1:m + 1]
            J[1:m] += hl[1:, None] * Hx[:m - 1]
            idx = np.arange(m)
            J[idx, idx] += pd
            J[idx[1:], idx[:-1]] += pl[1:]
            J[idx[:-1], idx[1:]] += pu[:-1]
        else:
            J[np.arange(m), np.arange(m)] = 1.0
        J[m, m], J[m, m + 1] = c0, -1.0
        _, ds = self.support(t, h0)
        J[m + 1, m] = -ds
        J[m + 1, m + 1] = c0 / self.Gamma
        J[m + 1, :m] = -self.wt[:m]
        J[m + 1, m + 2 + 2 * N:] = -self.wt[:mc]
        iy = m + 2 + np.arange(N)
        iu = iy + N
        J[iy, iy] = c0 / self.Om
        J[iy, iu] = -1.0
        J[iu, iu] = c0 / self.Om + 2.0 * self.zeta
        J[iu, iy] = 1.0
        J[iu, :m] = -self.Bs[:, :m]
        J[iu, m + 2 + 2 * N:] = -self.Bs[:, :mc]
        ic = m + 2 + 2 * N + np.arange(mc)
        _, dpc = self.contact(h)
        J[ic] = -dpc[:, None] * Hx[:mc]
        J[ic, ic] += 1.0
        return J

    def row_scale(self, h, P, q, hdot, qdot) -> np.ndarray:
        """Each row's own terms (see DropSystem.row_scale): a residual is judged against them."""
        m, N, lam = self.m, self.N, self.lam
        out = np.ones(m + 2 + self.nq)
        if self.film:
            qf = np.abs(self.prob.rey.fluxes(h, P))
            flux = np.concatenate(([0.0], qf))[:m] + qf[:m]
            out[:m] = 1.0 + h[:m] * (flux / self.area[:m] + np.abs(hdot[:m])) / lam
        Pc = q[2 * N:]
        size = max(float(np.max(np.abs(q[:2 * N]), initial=0.0)), 1e-6)   # y and u
        out[m + 2:m + 2 + 2 * N] = size
        out[m + 2 + 2 * N:] = 1.0 + np.abs(Pc)
        return out

    def error(self, dq, pred, q, q_old, rtol: float, C: float) -> float:
        """The local error of the modal state (the gap's error covers A y), relative to the
        largest modal amplitude."""
        N = self.N
        scale = max(float(np.max(np.abs(q[:2 * N]), initial=0.0)), float(np.max(np.abs(q_old[:2 * N]), initial=0.0)),
                    1e-3)
        return C * float(np.max(np.abs(dq[:2 * N] - pred[:2 * N]), initial=0.0)) / (rtol * scale)

    def evaluate(self, P, h0, V, q, a, t, k: History):
        """(residual, gap, gap rate, row scales) of a state (ChordNewton's interface)."""
        R, h, hdot, qdot = self.residual(P, h0, V, q, a, t, k)
        return R, h, hdot, self.row_scale(h, P, q, hdot, qdot)

    def jacobian_of(self, P, h0, q, a, t, k: History, h, hdot):
        return self.jacobian(P, h0, q, a, t, k, h, hdot)
