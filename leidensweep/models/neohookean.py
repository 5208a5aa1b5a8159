"""Finite-strain elasticity of a neo-Hookean axisymmetric body: the FE core of the
large-deformation sphere (issue: `model = "neohookean"`).  Not yet a registered model: the
film coupling, `auto`'s map and the figures are built on this core next.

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
:mod:`leidensweep.models.fem` (tests/test_neohookean.py measures the order of the difference).
Loads here are dead loads: a body force per reference volume and a traction per reference
area (the film's follower pressure is added with the coupling).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

#: At or below this Poisson ratio the displacement form is used (as in models/fem.py).
MIXED_NU_MIN = 0.1
#: Newton refactorises the tangent when a step with the kept factorisation reduced the
#: residual by less than this factor (modified Newton otherwise).
REFACTOR_RATIO = 0.2


def lame(nu: float) -> tuple[float, float]:
    """(mu, lam_L) at E = 1; lam_L = inf at nu = 0.5."""
    mu = 1.0 / (2.0 * (1.0 + nu))
    lam_L = nu / ((1.0 + nu) * (1.0 - 2.0 * nu)) if nu < 0.5 else np.inf
    return mu, lam_L


def _kinematics(uk, r):
    """F's in-plane block (F00, F01, F10, F11), its hoop stretch F22, the entries of F^-T
    (G, same layout) and ln J, at the quadrature points."""
    gu, u0 = uk.grad, uk[0]
    F = (1.0 + gu[0, 0], gu[0, 1], gu[1, 0], 1.0 + gu[1, 1])
    F22 = 1.0 + u0 / r
    d2 = F[0] * F[3] - F[1] * F[2]
    G = (F[3] / d2, -F[2] / d2, -F[1] / d2, F[0] / d2)
    return F, F22, G, 1.0 / F22, np.log(d2 * F22)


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


@dataclass
class NewtonReport:
    converged: bool
    iterations: int            # Newton iterations over all load steps
    residual: float            # final residual norm, relative to the load's
    steps: int                 # load steps taken
    message: str = ""


class NeoHookeanBody:
    """Residual and exact tangent of the mixed neo-Hookean problem on an axisymmetric mesh
    (reference coordinates x[0] = r >= 0, x[1] = z), with Newton and load continuation."""

    def __init__(self, mesh, nu: float, mixed: bool = True, intorder: int = 4):
        from skfem import Basis, ElementTriP1, ElementTriP2, ElementVector

        if not (-1.0 < nu <= 0.5):
            raise ValueError(f"nu = {nu}: allowed -1 < nu <= 0.5")
        self.mesh, self.nu = mesh, nu
        self.mixed = bool(mixed and nu > MIXED_NU_MIN)
        self.mu, self.lam_L = lame(nu)
        self.ub = Basis(mesh, ElementVector(ElementTriP2()), intorder=intorder)
        self.pb = Basis(mesh, ElementTriP1(), intorder=intorder) if self.mixed else None
        self.nu_dofs = self.ub.N
        self.n = self.ub.N + (self.pb.N if self.mixed else 0)
        self._lu, self._lu_key = None, None   # the kept factorisation of the free tangent

    # -- the discrete equations ------------------------------------------------------------
    def _fields(self, X):
        uk = self.ub.interpolate(X[: self.nu_dofs])
        pk = self.pb.interpolate(X[self.nu_dofs:]) if self.mixed else None
        return uk, pk

    def internal(self, X, tangent: bool = True) -> tuple[np.ndarray, sp.csr_matrix | None]:
        """Internal force vector (dPi_int/dX) and (unless tangent=False) its exact Jacobian at
        dofs X."""
        from skfem import BilinearForm, LinearForm, asm

        mu, lam_L, mixed = self.mu, self.lam_L, self.mixed
        uk, pk = self._fields(X)

        @LinearForm
        def res_u(v, w):
            r = w.x[0]
            F, F22, G, G22, lnJ = _kinematics(w["uk"], r)
            p = w["pk"] if mixed else lam_L * lnJ
            S = tuple(mu * F[i] + (p - mu) * G[i] for i in range(4))
            S22 = mu * F22 + (p - mu) * G22
            dF, dF22 = _dF(v, r)
            return _dot(S, S22, dF, dF22) * r

        @BilinearForm
        def tan_uu(du, v, w):
            r = w.x[0]
            F, F22, G, G22, lnJ = _kinematics(w["uk"], r)
            A, A22 = _dF(du, r)
            B, B22 = _dF(v, r)
            M, M22 = _GdFtG(G, G22, A, A22)
            p = w["pk"] if mixed else lam_L * lnJ
            out = mu * _dot(A, A22, B, B22) - (p - mu) * _dot(M, M22, B, B22)
            if not mixed:  # the displacement form: p = lam_L ln J, dp = lam_L F^-T : dF
                out = out + lam_L * _dot(G, G22, A, A22) * _dot(G, G22, B, B22)
            return out * r

        kw = {"uk": uk}
        if mixed:
            kw["pk"] = pk
        Ru = asm(res_u, self.ub, **kw)
        Kuu = asm(tan_uu, self.ub, **kw) if tangent else None
        if not mixed:
            return Ru, (Kuu.tocsr() if tangent else None)

        @LinearForm
        def res_p(q, w):
            r = w.x[0]
            *_, lnJ = _kinematics(w["uk"], r)
            c = 0.0 if not np.isfinite(lam_L) else 1.0 / lam_L
            return (lnJ - c * w["pk"]) * q * r

        @BilinearForm
        def tan_pu(du, q, w):
            r = w.x[0]
            F, F22, G, G22, lnJ = _kinematics(w["uk"], r)
            A, A22 = _dF(du, r)
            return _dot(G, G22, A, A22) * q * r

        @BilinearForm
        def tan_pp(dp, q, w):
            c = 0.0 if not np.isfinite(lam_L) else 1.0 / lam_L
            return -c * dp * q * w.x[0]

        Rp = asm(res_p, self.pb, **kw)
        if not tangent:
            return np.concatenate([Ru, Rp]), None
        B = asm(tan_pu, self.ub, self.pb, **kw)
        C = asm(tan_pp, self.pb)
        K = sp.bmat([[Kuu, B.T], [B, C]], format="csr")
        return np.concatenate([Ru, Rp]), K

    def _equations(self, X, load, tangent=True):
        """internal(X) - load, with an inverted element (J <= 0) giving nan, not an error."""
        with np.errstate(invalid="ignore", divide="ignore"):
            R, K = self.internal(X, tangent)
        return R - load, K

    def body_load(self, force) -> np.ndarray:
        """Load vector of a dead body force per reference volume: force(r, z) -> (f_r, f_z)."""
        from skfem import LinearForm, asm

        @LinearForm
        def f(v, w):
            fr, fz = force(w.x[0], w.x[1])
            return (fr * v[0] + fz * v[1]) * w.x[0]

        return self._pad(asm(f, self.ub))

    def traction_load(self, traction, facets) -> np.ndarray:
        """Load vector of a dead traction per reference area on the given boundary facets:
        traction(r, z, n_r, n_z) -> (t_r, t_z)."""
        from skfem import FacetBasis, LinearForm, asm

        fb = FacetBasis(self.mesh, self.ub.elem, facets=facets, intorder=6)

        @LinearForm
        def t(v, w):
            tr, tz = traction(w.x[0], w.x[1], w.n[0], w.n[1])
            return (tr * v[0] + tz * v[1]) * w.x[0]

        return self._pad(asm(t, fb))

    def _pad(self, F):
        return np.concatenate([F, np.zeros(self.n - self.nu_dofs)]) if self.mixed else F

    # -- solving ---------------------------------------------------------------------------
    def solve(self, load: np.ndarray, fixed: np.ndarray, values: np.ndarray | None = None,
              X0: np.ndarray | None = None, steps: int = 1, tol: float = 1e-10, max_iter: int = 25,
              max_halvings: int = 6) -> tuple[np.ndarray, NewtonReport]:
        """Equilibrium internal(X) = load with X[fixed] = values, by Newton with load (and
        prescribed-displacement) continuation in `steps` equal increments; a step whose
        Newton fails is halved, at most max_halvings times.  tol: residual norm relative to
        the load's, or the reactions' when there is no load (a prescribed displacement)."""
        fixed = np.asarray(fixed, int)
        values = np.zeros(fixed.size) if values is None else np.asarray(values, float)
        free = np.setdiff1d(np.arange(self.n), fixed)
        key = hash(fixed.tobytes())
        X = np.zeros(self.n) if X0 is None else np.array(X0, float)
        start = X[fixed].copy()
        scale = max(np.linalg.norm(load[free]), 1e-300)
        its, done, s, ds, halvings = 0, 0.0, 0, 1.0 / steps, 0
        res = np.inf
        while done < 1.0 - 1e-12:
            t = min(1.0, done + ds)
            Y = X.copy()
            # the prescribed increment enters through the tangent (a predictor): imposed on the
            # boundary alone it would invert the elements next to it
            step_fixed = start + t * (values - start) - X[fixed]
            ok, k, prev, dY, backtracks, res_prev = False, 0, None, None, 0, np.inf
            while k < max_iter:
                R, _ = self._equations(Y, t * load, tangent=False)
                if not np.isfinite(R[free]).all():
                    # the step inverted an element (J <= 0: ln J undefined): halve it
                    if prev is None or backtracks >= 12:
                        break
                    backtracks += 1
                    dY = 0.5 * dY
                    Y = prev.copy()
                    Y[free] += dY
                    continue
                K = None
                if k == 0 and np.any(step_fixed != 0):
                    K = self._equations(Y, t * load)[1]
                    R = R + K[:, fixed] @ step_fixed
                # relative to the load, or to the reactions where the loading is a prescribed
                # displacement (no load at all)
                res = np.linalg.norm(R[free]) / max(scale, np.linalg.norm(R[fixed]))
                if k > 0 and res < tol:
                    ok = True
                    break
                # modified Newton: the kept factorisation (from an earlier iterate, step or
                # call) while it contracts the residual by REFACTOR_RATIO per step; a
                # factorisation costs ~50 of its solves
                if K is not None or self._lu is None or self._lu_key != key or res > REFACTOR_RATIO * res_prev:
                    if K is None:
                        K = self._equations(Y, t * load)[1]
                    try:
                        self._lu, self._lu_key = spla.splu(K[free][:, free].tocsc()), key
                    except RuntimeError:
                        break
                res_prev = res
                dY = self._lu.solve(-R[free])
                if not np.all(np.isfinite(dY)):
                    break
                if k == 0:
                    Y[fixed] += step_fixed
                prev, backtracks = Y.copy(), 0
                Y[free] += dY
                k += 1
                its += 1
            if ok:
                X, done, s = Y, t, s + 1
                continue
            halvings += 1
            if halvings > max_halvings:
                return X, NewtonReport(False, its, float(res), s, f"Newton failed at load fraction {t:.3g}")
            ds *= 0.5
        return X, NewtonReport(True, its, float(res), s)

    def displacement(self, X):
        """Nodal (u_r, u_z) at the mesh vertices."""
        return X[self.ub.nodal_dofs[0]], X[self.ub.nodal_dofs[1]]


def hemisphere_mesh(rho_c: float, n_contact: float = 12.0, grading: float = 0.25, max_size: float = 0.2):
    """The lower half of the unit sphere's meridian (r >= 0, z <= 0: a quarter disk), graded
    towards the bottom pole: element size rho_c / n_contact within 1.5 rho_c of it, growing
    by `grading` per unit distance beyond.  Arc vertices are snapped to the circle."""
    from scipy.spatial import Delaunay
    from skfem import MeshTri

    from ..mesh import refine_meridian

    ang = np.linspace(-np.pi / 2, 0.0, 9)
    pts = np.vstack([[0.0, 0.0], np.c_[np.cos(ang), np.sin(ang)], [[0.0, -0.5], [0.5, 0.0]]])
    m = MeshTri(pts.T.copy(), Delaunay(pts).simplices.T.copy())
    return refine_meridian(m, lambda c: np.minimum(rho_c / n_contact + grading
                                                   * np.maximum(np.hypot(c[0], c[1] + 1.0) - 1.5 * rho_c, 0.0),
                                                   max_size))


@dataclass
class PlateCompression:
    """A sphere squeezed between two frictionless rigid plates, each moved in by `delta`
    (units of R; forces in E R^2)."""

    delta: float
    force: float               # plate force (2 pi int of the contact reactions)
    contact_radius: float      # reference radius of the outermost contact dof
    active: int                # contact dofs in contact
    report: NewtonReport
    active_set_iterations: int


def compress_between_plates(delta: float, nu: float, mesh=None, n_contact: float = 12.0,
                            steps: int = 1, max_active_iter: int = 30) -> PlateCompression:
    """Frictionless contact of the neo-Hookean unit sphere with a rigid plate, by symmetry on
    the lower hemisphere: u_z = 0 on the equator, u_r = 0 on the axis, and on the lower arc
    the unilateral condition z + u_z >= -1 + delta, solved by a primal active set on the
    arc's (vertex and mid-edge) dofs: a dof in contact is held on the plate, released when
    its reaction pulls, added when it penetrates."""
    if mesh is None:
        mesh = hemisphere_mesh(np.sqrt(max(delta, 1e-12)), n_contact)
    body = NeoHookeanBody(mesh, nu)
    ub = body.ub
    eq = ub.get_dofs(mesh.facets_satisfying(lambda x: np.abs(x[1]) < 1e-12, boundaries_only=True))
    ax = ub.get_dofs(mesh.facets_satisfying(lambda x: np.abs(x[0]) < 1e-12, boundaries_only=True))
    arc_f = mesh.facets_satisfying(lambda x: (x[1] < -1e-12) & (np.hypot(x[0], x[1]) > 0.999), boundaries_only=True)
    arc = ub.get_dofs(arc_f)
    base = np.unique(np.concatenate([eq.nodal["u^2"], eq.facet["u^2"], ax.nodal["u^1"], ax.facet["u^1"]]))
    cz = np.concatenate([arc.nodal["u^2"], arc.facet["u^2"]])
    xz = ub.doflocs[:, cz]
    order = np.argsort(xz[0])
    cz, xz = cz[order], xz[:, order]
    plate = -1.0 + delta
    # start from the geometric overlap (the undeformed arc below the plate), pole included
    active = xz[1] <= plate
    active[0] = True
    X = np.zeros(body.n)
    load = np.zeros(body.n)
    for k in range(max_active_iter):
        fixed = np.concatenate([base, cz[active]])
        values = np.concatenate([np.zeros(base.size), plate - xz[1, active]])
        X, rep = body.solve(load, fixed, values=values, X0=X, steps=steps, tol=1e-8)
        R, _ = body.internal(X, tangent=False)  # the reactions at the contact dofs
        if not rep.converged:
            break
        reaction = R[cz]
        gap = xz[1] + X[cz] - plate
        new = active.copy()
        new[active & (reaction < 0)] = False
        new[~active & (gap < -1e-12 * max(delta, 1e-300))] = True
        if np.array_equal(new, active):
            break
        active = new
    force = 2.0 * np.pi * float(np.sum(R[cz[active]]))
    return PlateCompression(delta=delta, force=force,
                            contact_radius=float(xz[0, active].max()) if active.any() else 0.0,
                            active=int(active.sum()), report=rep, active_set_iterations=k + 1)
