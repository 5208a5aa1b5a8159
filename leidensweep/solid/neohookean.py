"""The finite-strain (neo-Hookean) unit sphere: residual, exact tangent, dead loads and the
principal stretches (docs/neohookean.md); its static Newton is :mod:`.newton`.

Axisymmetric, total Lagrangian, lengths in R and stresses in E.  Deformation gradient,
components (r, z, theta), of the displacement u = (u_r, u_z) on reference coordinates (r, z):

    F = [[1 + du_r/dr, du_r/dz, 0], [du_z/dr, 1 + du_z/dz, 0], [0, 0, 1 + u_r/r]],
    J = det F,   I1 = tr(F^T F).

Compressible neo-Hookean strain energy per reference volume

    W = mu/2 (I1 - 3 - 2 ln J) + lam_L/2 (ln J)^2,
    mu = 1 / (2 (1 + nu)),  lam_L = nu / ((1 + nu)(1 - 2 nu))   (E = 1),

solved in the mixed Taylor-Hood form (P2 displacement, P1 solid pressure p = lam_L ln J, a
perturbed Lagrangian) as scikit-fem's ex36 does, so that nu = 0.5 (1/lam_L = 0: J = 1) does not
lock:

    Pi(u, p) = int [mu/2 (I1 - 3 - 2 ln J) + p ln J - p^2 / (2 lam_L)] r dr dz - (loads).

At or below MIXED_NU_MIN the displacement form (p eliminated) is used.  First Piola stress
S = mu F + (p - mu) F^-T, and its exact linearisation

    dS = mu dF - (p - mu) F^-T dF^T F^-T + dp F^-T

is Newton's tangent.  For small strains S reduces to the linear elasticity of
:mod:`leidensweep.solid.linear` (tests/test_neohookean.py measures the order of the difference).
Loads: dead loads (a body force per reference volume, a traction per reference area) and
follower loads (the film's pressure on the deformed surface, :class:`FilmLoad`), whose
stiffness enters the tangent.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from skfem import Basis, BilinearForm, ElementTriP1, ElementTriP2, ElementVector, FacetBasis, LinearForm, asm

from .material import check_nu, inverse_lambda, lame, uses_mixed_form
from .newton import KeptFactor, NewtonReport, equilibrium
from .sparse import minus

__all__ = ["NeoHookeanBody", "NewtonReport", "principal_stretches", "lame"]


def _kinematics(uk, r):
    """F's in-plane block (F00, F01, F10, F11), its hoop stretch F22, the entries of F^-T
    (G, same layout) and ln J, at the quadrature points."""
    gu, u0 = uk.grad, uk[0]
    F = (1.0 + gu[0, 0], gu[0, 1], gu[1, 0], 1.0 + gu[1, 1])
    F22 = 1.0 + u0 / r
    d2 = F[0] * F[3] - F[1] * F[2]
    G = (F[3] / d2, -F[2] / d2, -F[1] / d2, F[0] / d2)
    # ln J as ln d2 + ln F22: an element inverted in its plane *and* through the axis
    # (d2 < 0, F22 < 0) has J > 0, and ln(d2 F22) would accept it as a solution (met at
    # l_H/R = 0.975: a hoop stretch of -0.56 near the top pole); NaN sends Newton back
    with np.errstate(invalid="ignore", divide="ignore"):
        lnJ = np.log(d2) + np.log(F22)
    return F, F22, G, 1.0 / F22, lnJ


def _dF(v, r):
    """The variation of F for a test/trial function v: in-plane block and hoop entry."""
    g = v.grad
    return (g[0, 0], g[0, 1], g[1, 0], g[1, 1]), v[0] / r


def _GdFtG(G, G22, dF, dF22):
    """F^-T dF^T F^-T, block by block (the hoop entry decouples)."""
    g00, g01, g10, g11 = G
    a00, a01, a10, a11 = dF
    # (G dF^T)_ik = sum_l G_il dF_kl
    m00 = g00 * a00 + g01 * a01
    m01 = g00 * a10 + g01 * a11
    m10 = g10 * a00 + g11 * a01
    m11 = g10 * a10 + g11 * a11
    return ((m00 * g00 + m01 * g10, m00 * g01 + m01 * g11, m10 * g00 + m11 * g10, m10 * g01 + m11 * g11),
            G22 * dF22 * G22)


def _dot(A, A22, B, B22):
    return A[0] * B[0] + A[1] * B[1] + A[2] * B[2] + A[3] * B[3] + A22 * B22


def _state(uk, pk, r, mu: float, lam_L: float, mixed: bool) -> dict:
    """What the forms need at the quadrature points, computed once per assembly (a form's
    kernel runs once per local basis function, 12 of them, or per pair, 144): the first Piola
    stress S = mu F + (p - mu) F^-T (in-plane block and hoop entry, stacked), F^-T (same
    layout), p - mu and ln J."""
    F, F22, G, G22, lnJ = _kinematics(uk, r)
    p = np.asarray(pk) if mixed else lam_L * lnJ
    S = [mu * F[i] + (p - mu) * G[i] for i in range(4)] + [mu * F22 + (p - mu) * G22]
    return {"S": np.stack(S), "G": np.stack([*G, G22]), "c": p - mu, "lnJ": lnJ}


def _displacement_forms(mu: float, lam_L: float, mixed: bool):
    """The displacement block: residual S : dF(v) and its exact linearisation."""
    @LinearForm
    def res_u(v, w):
        r = w.x[0]
        S = w["S"]
        dF, dF22 = _dF(v, r)
        return _dot(S[:4], S[4], dF, dF22) * r

    @BilinearForm
    def tan_uu(du, v, w):
        r = w.x[0]
        G = w["G"]
        A, A22 = _dF(du, r)
        B, B22 = _dF(v, r)
        M, M22 = _GdFtG(G[:4], G[4], A, A22)
        out = mu * _dot(A, A22, B, B22) - w["c"] * _dot(M, M22, B, B22)
        if not mixed:  # the displacement form: p = lam_L ln J, dp = lam_L F^-T : dF
            out = out + lam_L * _dot(G[:4], G[4], A, A22) * _dot(G[:4], G[4], B, B22)
        return out * r

    return res_u, tan_uu


def _pressure_forms(c: float):
    """The solid-pressure block (c = 1 / lam_L): ln J - c p = 0 and its linearisation."""
    @LinearForm
    def res_p(q, w):
        return (w["lnJ"] - c * w["pk"]) * q * w.x[0]

    @BilinearForm
    def tan_pu(du, q, w):
        r = w.x[0]
        G = w["G"]
        A, A22 = _dF(du, r)
        return _dot(G[:4], G[4], A, A22) * q * r

    @BilinearForm
    def tan_pp(dp, q, w):
        return -c * dp * q * w.x[0]

    return res_p, tan_pu, tan_pp


class NeoHookeanBody:
    """Residual and exact tangent of the mixed neo-Hookean problem on an axisymmetric mesh
    (reference coordinates x[0] = r >= 0, x[1] = z); :meth:`solve` is its static Newton."""

    def __init__(self, mesh, nu: float, mixed: bool = True, intorder: int = 4):
        check_nu(nu)
        self.mesh, self.nu = mesh, nu
        self.mixed = uses_mixed_form(nu, mixed)
        self.mu, self.lam_L = lame(nu)
        self.ub = Basis(mesh, ElementVector(ElementTriP2()), intorder=intorder)
        self.pb = Basis(mesh, ElementTriP1(), intorder=intorder) if self.mixed else None
        self.nu_dofs = self.ub.N
        self.n = self.ub.N + (self.pb.N if self.mixed else 0)
        self._u_forms = _displacement_forms(self.mu, self.lam_L, self.mixed)
        self._p_forms = _pressure_forms(inverse_lambda(nu)) if self.mixed else None
        self.kept = KeptFactor()   # the kept factorisation of the free tangent (Newton's)
        self._r = np.asarray(self.ub.global_coordinates())[0]   # r at the quadrature points

    # -- the discrete equations ------------------------------------------------------------
    def _fields(self, X):
        uk = self.ub.interpolate(X[: self.nu_dofs])
        pk = self.pb.interpolate(X[self.nu_dofs:]) if self.mixed else None
        return uk, pk

    def internal(self, X, tangent: bool = True) -> tuple[np.ndarray, sp.csr_matrix | None]:
        """Internal force vector (dPi_int/dX) and (unless tangent=False) its exact Jacobian at
        dofs X."""
        uk, pk = self._fields(X)
        res_u, tan_uu = self._u_forms
        with np.errstate(invalid="ignore", divide="ignore"):
            kw = _state(uk, pk, self._r, self.mu, self.lam_L, self.mixed)
        if self.mixed:
            kw["pk"] = pk
        Ru = asm(res_u, self.ub, **kw)
        Kuu = asm(tan_uu, self.ub, **kw) if tangent else None
        if not self.mixed:
            return Ru, (Kuu.tocsr() if tangent else None)
        res_p, tan_pu, tan_pp = self._p_forms
        Rp = asm(res_p, self.pb, **kw)
        if not tangent:
            return np.concatenate([Ru, Rp]), None
        B = asm(tan_pu, self.ub, self.pb, **kw)
        K = sp.bmat([[Kuu, B.T], [B, asm(tan_pp, self.pb)]], format="csr")
        return np.concatenate([Ru, Rp]), K

    def equations(self, X, load, tangent=True, follower=None, t=1.0):
        """internal(X) - load - t follower(X), with an inverted element (J <= 0) giving nan, not
        an error; the tangent includes the follower load's stiffness -t dF/dX (a
        :class:`.sparse.RankOne` when the follower's is)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            R, K = self.internal(X, tangent)
            if follower is not None:
                Fl, D = follower(X, tangent)
                R = R - t * Fl
                if tangent:
                    K = minus(K, t, D)
        return R - load, K

    def body_load(self, force) -> np.ndarray:
        """Load vector of a dead body force per reference volume: force(r, z) -> (f_r, f_z)."""
        @LinearForm
        def f(v, w):
            fr, fz = force(w.x[0], w.x[1])
            return (fr * v[0] + fz * v[1]) * w.x[0]

        return self._pad(asm(f, self.ub))

    def traction_load(self, traction, facets) -> np.ndarray:
        """Load vector of a dead traction per reference area on the given boundary facets:
        traction(r, z, n_r, n_z) -> (t_r, t_z)."""
        fb = FacetBasis(self.mesh, self.ub.elem, facets=facets, intorder=6)

        @LinearForm
        def t(v, w):
            tr, tz = traction(w.x[0], w.x[1], w.n[0], w.n[1])
            return (tr * v[0] + tz * v[1]) * w.x[0]

        return self._pad(asm(t, fb))

    def _pad(self, F):
        return np.concatenate([F, np.zeros(self.n - self.nu_dofs)]) if self.mixed else F

    def solve(self, load, fixed, values=None, X0=None, steps=1, tol=1e-10, max_iter=25, max_halvings=6,
              follower=None) -> tuple[np.ndarray, NewtonReport]:
        """Equilibrium under `load` with X[fixed] = values (:func:`.newton.equilibrium`)."""
        return equilibrium(self, load, fixed, values, X0, steps, tol, max_iter, max_halvings, follower)

    def displacement(self, X):
        """Nodal (u_r, u_z) at the mesh vertices."""
        return X[self.ub.nodal_dofs[0]], X[self.ub.nodal_dofs[1]]


def principal_stretches(body: NeoHookeanBody, X: np.ndarray) -> tuple[float, float]:
    """(largest, smallest) principal stretch over the quadrature points: the singular values of
    F's in-plane block and the hoop stretch 1 + u_r / r; the smallest is negative where an
    element is inverted (det of the block or the hoop stretch below 0)."""
    F, F22, *_ = _kinematics(body.ub.interpolate(X[: body.nu_dofs]), body._r)
    a, b, c, d = (f.ravel() for f in F)
    # singular values of [[a, b], [c, d]], the smaller one signed by det (negative: inverted)
    s1 = np.hypot(a + d, c - b)
    s2 = np.hypot(a - d, c + b)
    hi, lo = 0.5 * (s1 + s2), 0.5 * np.abs(s1 - s2) * np.sign(a * d - b * c)
    return float(max(hi.max(), F22.max())), float(min(lo.min(), F22.min()))
