"""`model = "neohookean"`: the large-deformation sphere on its vapour film
(docs/neohookean.md).  The finite-strain FE core (:class:`NeoHookeanBody`), its checks without
a film (:func:`compress_between_plates`) and the film coupling (:func:`solve_neohookean`).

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
Loads: dead loads (a body force per reference volume, a traction per reference area) and
follower loads (the film's pressure on the deformed surface, :class:`FilmLoad`), whose
stiffness enters the tangent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

#: At or below this Poisson ratio the displacement form is used (as in models/fem.py).
MIXED_NU_MIN = 0.1
#: Newton refactorises the tangent when a step with the kept factorisation reduced the
#: residual by less than this factor (modified Newton otherwise).
REFACTOR_RATIO = 0.2
#: l_H/R above which the coupled solve is continued in l_H/R from this value, in steps
CONTINUE_FROM, CONTINUE_STEP = 0.5, 0.1
#: Below this lambda that continuation runs at it, then lambda is continued down (by decades,
#: halved when a step fails) at the target l_H/R
LAM_CONTINUE = 1e-4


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

    def _equations(self, X, load, tangent=True, follower=None, t=1.0):
        """internal(X) - load - t follower(X), with an inverted element (J <= 0) giving nan, not
        an error; the tangent includes the follower load's stiffness -t dF/dX."""
        with np.errstate(invalid="ignore", divide="ignore"):
            R, K = self.internal(X, tangent)
            if follower is not None:
                Fl, D = follower(X, tangent)
                R = R - t * Fl
                if tangent:
                    K = (K - t * D).tocsr()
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
              max_halvings: int = 6, follower=None) -> tuple[np.ndarray, NewtonReport]:
        """Equilibrium internal(X) = load with X[fixed] = values, by Newton with load (and
        prescribed-displacement) continuation in `steps` equal increments; a step whose
        Newton fails is halved, at most max_halvings times.  tol: residual norm relative to
        the load's, or the reactions' when there is no load (a prescribed displacement).
        follower: a configuration-dependent load, follower(X, tangent) -> (F, dF/dX or None),
        scaled with the continuation like `load`."""
        fixed = np.asarray(fixed, int)
        values = np.zeros(fixed.size) if values is None else np.asarray(values, float)
        free = np.setdiff1d(np.arange(self.n), fixed)
        key = hash(fixed.tobytes())
        X = np.zeros(self.n) if X0 is None else np.array(X0, float)
        start = X[fixed].copy()
        scale = np.linalg.norm(load[free])
        if follower is not None:
            scale = np.hypot(scale, np.linalg.norm(follower(X, False)[0][free]))
        scale = max(scale, 1e-300)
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
                R, _ = self._equations(Y, t * load, False, follower, t)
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
                    K = self._equations(Y, t * load, True, follower, t)[1]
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
                        K = self._equations(Y, t * load, True, follower, t)[1]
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


def extended_hertz_plate_force(delta: float, nu: float) -> float:
    """The plate force of a *linear* elastic sphere squeezed between two frictionless rigid
    plates, each moved in by `delta` (units of R, force in E R^2): Hertz's theory with a
    finite-sphere ("extensive") term, the construction of Tatara's theory of rubber spheres
    (J. Eng. Mater. Technol. 113, 285 (1991), whose nonlinear elasticity is left out here).
    The plates' approach is the two contacts' Hertz approach less the half-space's own
    displacement at the opposite pole (Boussinesq's point-load solution at depth 2R, the
    load as a ring at the contact radius a),

        2 delta = 2 a^2 / R - u_B,   a^3 = 3 (1 - nu^2) F R / (4 E),
        u_B = (1 + nu) F / (2 pi E) [2 (1 - nu) / s + 4 R^2 / s^3],   s = sqrt(a^2 + 4 R^2).

    For a -> 0 the force is Hertz's times 1 + (3 - 2 nu) a / (4 pi (1 - nu) R) (a / (pi R) at
    nu = 0.5).  Linear elasticity with a finite-sphere correction, no finite strain: the
    neo-Hookean sphere of :func:`compress_between_plates` is compared with it
    (docs/neohookean.md)."""
    from scipy.optimize import brentq

    if not (0.0 < delta < 1.0 and -1.0 < nu <= 0.5):
        raise ValueError(f"delta must be in (0, 1) R and nu in (-1, 0.5], got delta={delta!r}, nu={nu!r}")
    es = 1.0 / (1.0 - nu**2)

    def half_approach(f):
        a = (3.0 * f / (4.0 * es)) ** (1.0 / 3.0)
        s = math.sqrt(a * a + 4.0)
        return a * a - 0.5 * (1.0 + nu) * f / (2.0 * math.pi) * (2.0 * (1.0 - nu) / s + 4.0 / s**3)

    f_hertz = 4.0 / 3.0 * es * delta**1.5
    f_hi = f_hertz
    while half_approach(f_hi) < delta:  # the correction lowers the approach: F is above Hertz's
        f_hi *= 2.0
    return float(brentq(lambda f: half_approach(f) - delta, 0.5 * f_hertz, f_hi, xtol=1e-15 * f_hertz, rtol=1e-13))


# -- the film on the neo-Hookean sphere ------------------------------------------------------

@dataclass(frozen=True)
class NeoHookeanSpec:
    """FE mesh and coupling settings of `model = "neohookean"` (sizes as :class:`fem.FemSpec`:
    elements per contact radius l_H/R, per neck width; the film truncated at reference radius
    film_max R, which must reach past the flattened contact at large l_H/R)."""

    n_contact: float = 8.0
    n_neck: float = 6.0
    grading: float = 0.25
    film_max: float = 0.97
    tol: float = 1e-8          # outer convergence: max |gap - h0 - deformed surface| / gap
    max_outer: int = 30

    def fem_spec(self):
        from .fem import FemSpec

        return FemSpec(n_contact=self.n_contact, n_neck=self.n_neck, grading=self.grading,
                       film_max=self.film_max, mixed=True, neck=True)


def hermite(x_new: np.ndarray, x_old: np.ndarray, y: np.ndarray, outside: float | None = None) -> np.ndarray:
    """C1 piecewise-cubic interpolation of y (axis 0) on x_old at x_new, the nodal slopes by
    np.gradient (so linear in y); beyond x_old the value `outside`, or extrapolated.

    Why not np.interp: the film's plate nodes are the film vertices' reference radii, so a
    material point sits a tiny u_r away from a node, exactly where a piecewise-linear
    interpolant's derivative jumps; Newton on the coupling then converges only linearly."""
    from scipy.interpolate import CubicHermiteSpline

    f = CubicHermiteSpline(x_old, y, np.gradient(y, x_old, axis=0), axis=0, extrapolate=outside is None)
    out = f(x_new)
    if outside is not None:
        out = np.where(np.isnan(out), outside, out)
    return out


def hermite_matrix(x_new: np.ndarray, x_old: np.ndarray, outside: float | None = None) -> np.ndarray:
    """The (len(x_new), len(x_old)) weights of :func:`hermite`: A @ y = hermite(x_new, x_old, y)."""
    return hermite(x_new, x_old, np.eye(x_old.size), outside)


def principal_stretches(body: NeoHookeanBody, X: np.ndarray) -> tuple[float, float]:
    """(largest, smallest) principal stretch over the quadrature points: the singular values of
    F's in-plane block and the hoop stretch 1 + u_r / r; the smallest is negative where an
    element is inverted (det of the block or the hoop stretch below 0)."""
    uk = body.ub.interpolate(X[: body.nu_dofs])
    r = np.asarray(body.ub.global_coordinates())[0]
    F, F22, *_ = _kinematics(uk, r)
    a, b, c, d = (f.ravel() for f in F)
    # singular values of [[a, b], [c, d]], the smaller one signed by det (negative: inverted)
    s1 = np.hypot(a + d, c - b)
    s2 = np.hypot(a - d, c + b)
    hi, lo = 0.5 * (s1 + s2), 0.5 * np.abs(s1 - s2) * np.sign(a * d - b * c)
    return float(max(hi.max(), F22.max())), float(min(lo.min(), F22.min()))


#: Largest share of the weight the top pole's support may carry in a converged solve.  The
#: film's load on the FE surface is scaled to the weight (FilmLoad.follower), so at the
#: solution the support carries nothing up to the FE Newton's tolerance; a larger share means
#: the sphere is not in equilibrium under its loads.
PIN_LOAD_TOL = 1e-3
#: Largest error of the load transfer in a converged solve: |the film's unscaled vertical load
#: on the FE surface / the weight - 1|.  The plate pressure balances the weight exactly; what
#: the FE surface receives of it differs by the transfer's discretisation error (measured
#: 1e-5..1e-3, docs/neohookean.md), or by much more where the film's load falls past the FE
#: film's end (film_max): the error that the scale would otherwise hide.  Held to the size of
#: the coarsest preset's own mesh error at the top of the range.
TRANSFER_TOL = 1e-2


def pin_load(body: NeoHookeanBody, el, X: np.ndarray, load: "FilmLoad", P: np.ndarray, lH_over_R: float,
             nu: float, balanced: bool = True) -> float:
    """|vertical support reaction| / weight at dofs X under the film pressure P (Hertzian
    units), the film's load scaled to the weight as the solve applies it (balanced) or not.
    A uniform vertical translation is a rigid mode, so the internal forces sum to zero over
    the vertical dofs and the reaction is the sum of the external loads there."""
    from . import fem

    f = fem.hertzian_factors(lH_over_R, nu)
    grav = el.gravity_load(f["grav"])
    z = load.zdofs
    weight = -float(np.sum(grav[z]))
    film, _ = load.follower(P * f["PH"], weight if balanced else None)(X, False)
    return float(abs(np.sum(grav[z] + film[z])) / weight)


def transfer_error(body: NeoHookeanBody, el, X: np.ndarray, load: "FilmLoad", P: np.ndarray,
                   lH_over_R: float, nu: float) -> float:
    """|the film's unscaled vertical load on the FE surface / the weight - 1| at dofs X under
    the plate pressure P (Hertzian units): the load transfer's error (TRANSFER_TOL)."""
    from . import fem

    f = fem.hertzian_factors(lH_over_R, nu)
    weight = -float(np.sum(el.gravity_load(f["grav"])[load.zdofs]))
    return abs(load.transfer(X, P * f["PH"], weight) - 1.0)


DEFAULT = NeoHookeanSpec()
#: the FE mesh of each accuracy preset (the mesh study of docs/neohookean.md)
PRESET_MESHES = {"fast": NeoHookeanSpec(n_contact=6.0, n_neck=4.5), "default": DEFAULT,
         "fine": NeoHookeanSpec(n_contact=12.0, n_neck=9.0)}


def _film_load_matrices(el, vertices):
    """(Mz, Mr): load vectors of unit per-reference-plate-area tractions, vertical and radial,
    in hats (linear in r) on the lower-arc film vertices: int phi_j v r dr on the reference
    lower surface (a straight facet's dr is -n_z ds)."""
    from skfem import BilinearForm, ElementTriP1, FacetBasis, asm

    mesh = el.mesh
    lowf = el.film_facets()
    fu = FacetBasis(mesh, el.ub.elem, facets=lowf, intorder=6)
    fp = FacetBasis(mesh, ElementTriP1(), facets=lowf, intorder=6)

    def form(k):
        @BilinearForm
        def m(phi, v, w):
            return phi * v[k] * (-w.n[1]) * w.x[0]
        return m

    # a P1 vertex hat restricted to a straight lower facet is linear in r there: the same hat
    # np.interp builds on the film vertices
    Mz = asm(form(1), fp, fu).tocsc()[:, vertices]
    Mr = asm(form(0), fp, fu).tocsc()[:, vertices]
    pad = el.K.shape[0] - el.nu_dofs
    if pad:
        Mz, Mr = (sp.vstack([M, sp.csc_matrix((pad, M.shape[1]))]).tocsc() for M in (Mz, Mr))
    return Mz, Mr


class FilmLoad:
    """The film's load on the sphere as a function of its configuration (a follower load).

    At film vertex k (reference radius r_k, height z_k above the pole) the surface sits at
    rho_k = r_k + u_r, Z_k = z_k + u_z; the plate pressure there acts, per unit plate area, as
    (F_r, F_z) = (-P Z', P), carried to reference area by (rho / r) d rho / d r.  Its derivative
    in the vertex displacements (for Newton's tangent) is by central differences: each
    vertex moves only its own and its neighbours' loads."""

    def __init__(self, rv, sv, ir, iz, rho_n, Mz, Mr, n, fd_step, zdofs):
        self.rv, self.sv, self.ir, self.iz, self.rho_n = rv, sv, ir, iz, rho_n
        self.M = sp.hstack([Mz, Mr]).tocsr()
        self.zdofs = zdofs
        self.mz = np.asarray(self.M[zdofs].sum(axis=0)).ravel()   # q -> the load's vertical total
        self.n, self.eps = n, fd_step
        self.axis = rv < 1e-12           # the pole vertex (its r is round-off, not 0)
        k = rv.size
        self.S = sp.csr_matrix((np.ones(2 * k), (np.arange(2 * k), np.r_[iz, ir])), shape=(2 * k, n))

    def _geometry(self, ur, uz):
        rho, Z = self.rv + ur, self.sv + uz
        jac = np.gradient(rho, self.rv)
        c = jac * np.divide(rho, self.rv, out=jac.copy(), where=~self.axis)
        c[-1] = 0.0                                # the truncation: no load on the last vertex
        return rho, c, np.gradient(Z, rho)

    def _q(self, ur, uz, P):
        rho, c, slope = self._geometry(ur, uz)
        pz = hermite(rho, self.rho_n, P, 0.0) * c
        return np.r_[pz, -slope * pz]

    def transfer(self, X, P, weight: float) -> float:
        """The vertical total of the film's load on the FE surface at X, relative to `weight`:
        1 up to the load transfer's discretisation error (the film's own force balance is on
        the plate, int P 2 pi rho d rho = weight)."""
        return float(self.mz @ self._q(X[self.ir], X[self.iz], P)) / weight

    def per_pressure(self, X, scale: float = 1.0) -> np.ndarray:
        """d F / d P: the load of each plate pressure hat (dense, columns), times `scale`."""
        rho, c, slope = self._geometry(X[self.ir], X[self.iz])
        A = hermite_matrix(rho, self.rho_n, 0.0) * (scale * c[:, None])
        return self.M @ np.vstack([A, -slope[:, None] * A])

    def follower(self, P, weight: float | None = None):
        """The load F(X) of the plate pressure P and its tangent.  With `weight`, F is scaled
        to that vertical total (self-equilibrated against gravity, whatever the transfer's
        error): the top pole's pin then carries nothing, where an unbalanced share of 1e-3 of
        the weight, a point force, distorts the pole's elements to stretches 0.37..1.84 at
        l_H/R = 0.93 (docs/neohookean.md).  The scale's own derivative (a rank-one term of
        relative size |1 - scale|) is left out of the tangent."""
        def f(X, tangent):
            ur, uz = X[self.ir], X[self.iz]
            q = self._q(ur, uz, P)
            total = float(self.mz @ q)
            scale = weight / total if weight is not None and total > 0.0 else 1.0   # no film: nothing to scale
            F = scale * (self.M @ q)
            if not tangent:
                return F, None
            k, e = ur.size, self.eps
            dq = np.zeros((2 * k, 2 * k))
            for j in range(k):              # columns: u_z of each vertex, then u_r
                # (u_r on the axis is held at 0: not a variable)
                for col, (a, b) in ((j, (0.0, e)),) + (((k + j, (e, 0.0)),) if not self.axis[j] else ()):
                    up, dn = ur.copy(), uz.copy()
                    up[j] += a
                    dn[j] += b
                    qp = self._q(up, dn, P)
                    up[j] -= 2 * a
                    dn[j] -= 2 * b
                    dq[:, col] = (qp - self._q(up, dn, P)) / (2 * e)
            return F, (self.M @ sp.csr_matrix(scale * dq)) @ self.S
        return f


def _quiet_newton(prob, state, lam, st, t_end):
    """The film's Newton on a blended trial problem: a trial that fails is halved by the
    caller and reported if it stays failed, so its singular-matrix and overflow warnings on
    the way are not the user's."""
    import warnings

    from scipy.linalg import LinAlgWarning

    from ..film import newton

    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", LinAlgWarning)
        return newton(prob, state, lam, st, t_end)


def solve_neohookean(lam: float, lH_over_R: float, nu: float = 0.5, spec: NeoHookeanSpec = DEFAULT,
                     settings=None, deadline: float | None = None):
    """Steady floating state of the neo-Hookean sphere at (lambda, l_H/R, nu); returns a
    :class:`leidensweep.models.fem.FemSolution` whose ``extras`` carry the evidence of the
    coupling and the strain measures (docs/neohookean.md).

    The film equation (Reynolds, Eq. 2) is solved on the plate's coordinate rho, on the
    reference radii of the FE film vertices read as plate radii.  The gap at rho is the
    height above the plate of the deformed surface point that sits at rho:

        h(rho) = h0 + z(r) + u_z(r)   where   r + u_r(r) = rho   (z the undeformed height),

    and the film's force on the material point of reference radius r is the pressure at its
    current rho acting on the deformed surface: per unit plate area (F_r, F_z) = (-P Z', P),
    Z'(rho) the deformed slope, carried to reference area by (rho / r) d rho / d r.

    Coupling: Newton on the film with the sphere's *tangent* surface compliance.  Each pass
    (1) solves the neo-Hookean sphere under the film's current pressure, the load following
    the surface (Newton from the last pass, the follower load's stiffness in its tangent);
    (2) factorises that tangent and solves for the Eulerian gap change per plate pressure hat,
    G_T = d h(rho) / d P = B (du_z - Z' du_r); (3) solves the film problem
    h = h0 + h_def + G_T (P - P_now) by the film's Newton (the new surface blended in by
    halved steps when a full one fails).  G_T is the exact derivative of the deformed gap, so
    the passes converge quadratically (3-5 passes to a gap mismatch of 1e-8).  Started from the
    linear finite sphere on the same mesh, whose solution is returned alongside (extras:
    linear_h_center, linear_h_neck); above l_H/R = CONTINUE_FROM continued in l_H/R on this
    mesh from CONTINUE_FROM in steps of CONTINUE_STEP (halved when one fails), at
    max(lambda, LAM_CONTINUE), then in lambda down to the target.

    Not converged (time cap, a failed FE Newton, a folded surface, the pass cap): returned
    with converged = False and the reason in ``message``.
    """
    import time

    from ..kernels import DeadlineExceeded
    from ..settings import SolverSettings
    from . import fem

    if not (-1.0 < nu <= 0.5):
        raise ValueError(f"nu = {nu}: allowed -1 < nu <= 0.5")
    st = settings or SolverSettings()
    t0 = time.perf_counter()
    t_end = deadline if deadline is not None else t0 + st.max_time_s
    try:
        return _solve(lam, lH_over_R, nu, spec, st, t0, t_end)
    except DeadlineExceeded as e:   # the FE build or a pre-solve ran past the cap
        nan = np.full(2, np.nan)
        return fem.FemSolution(lam=lam, r=np.array([0.0, 1.0]), h=nan, p=nan.copy(), h0=float("nan"),
                               model="neohookean", converged=False, iterations=0, residual=float("nan"),
                               force_error=float("nan"), wall_time_s=time.perf_counter() - t0, settings=st.asdict(),
                               message=f"time cap of {st.max_time_s:g} s: {e} (raise max_time_s)")


def _solve(lam, lH_over_R, nu, spec, st, t0, t_end):
    import time
    from dataclasses import replace

    from ..film import FilmProblem, State, newton
    from ..geometry import SPHERE
    from . import fem
    from .halfspace import solve_halfspace

    fp = fem.FemProblem(lam, lH_over_R, nu, spec.fem_spec(), t_end)
    prob0, el, keep = fp.prob, fp.el, fp.keep
    verts = el.film_vertices[keep]
    rv = el.film_r[keep]
    sv = 1.0 - np.sqrt(1.0 - rv**2)
    iz, ir = el.ub.nodal_dofs[1, verts], el.ub.nodal_dofs[0, verts]
    rho_n = prob0.r * lH_over_R                     # the plate nodes [R]
    Mz, Mr = _film_load_matrices(el, verts)
    body = NeoHookeanBody(el.mesh, nu, mixed=el.mixed)
    free = el.free
    load = FilmLoad(rv, sv, ir, iz, rho_n, Mz, Mr, body.n, fd_step=1e-6 * lH_over_R**2,
                    zdofs=np.concatenate([body.ub.nodal_dofs[1], body.ub.facet_dofs[1]]))
    ug1 = (prob0.base - sv / lH_over_R**2) / lH_over_R   # gravity sag per (l_H/R)^3, in R, / l_H/R^2

    def linear_problem(lr):
        """The linear finite sphere on this mesh at l_H/R = lr (its compliance and sag rescaled)."""
        return FilmProblem(rho_n / lr, prob0.G * (lH_over_R / lr), sv / lr**2 + ug1 * lr, SPHERE)

    def couple(lr, state, X, lam_k):
        """The coupled passes at (lam_k, l_H/R = lr) from a film state and sphere dofs (None: at rest)."""
        f = fem.hertzian_factors(lr, nu)
        Fg = el.gravity_load(f["grav"])
        weight = -float(np.sum(Fg[load.zdofs]))
        res, passes, its, err = state, 0, 0, np.inf
        while res.converged:
            # (1) the sphere under the film's pressure, the load following the deformed surface
            follower = load.follower(res.state.P * f["PH"], weight)
            X1, rep = body.solve(Fg, el.fixed, X0=X, steps=4 if X is None else 1, follower=follower)
            its += rep.iterations
            if not rep.converged:
                return res, X, passes, its, err, f"neo-Hookean sphere: {rep.message}"
            X = X1
            passes += 1
            rho_v, z_v = rv + X[ir], sv + X[iz]
            if np.any(np.diff(rho_v) <= 0):
                return res, X, passes, its, err, "the deformed lower surface folds over (rho not increasing with r)"
            B = hermite_matrix(rho_n, rho_v)
            h_def = B @ z_v / f["deltaH"]          # deformed surface above the pole at the plate nodes
            s = res.state
            err = float(np.max(np.abs(s.h0 + h_def - s.h) / s.h))
            if err < spec.tol:
                return res, X, passes, its, err, ""
            if passes >= spec.max_outer or time.perf_counter() > t_end:
                return res, X, passes, its, err, f"coupling not converged after {passes} passes (gap mismatch {err:.1e})"
            # (2) the tangent surface compliance at this state: follower stiffness included, so
            # G_T is the exact derivative of the deformed gap in the plate pressure
            K = body._equations(X, Fg, True, follower)[1]
            lu = spla.splu(K[free][:, free].tocsc())
            # the balanced load's derivative, its scale held (as in the FE tangent)
            L = load.per_pressure(X, 1.0 / load.transfer(X, res.state.P * f["PH"], weight)) * f["PH"]
            dX = np.zeros((body.n, L.shape[1]))
            dX[free] = lu.solve(np.ascontiguousarray(L[free]))
            slope = np.gradient(z_v, rho_v)
            G_T = B @ (dX[iz] - slope[:, None] * dX[ir]) / f["deltaH"]
            # (3) the film with the linearised sphere about this state.  The new deformed
            # surface is blended in, gap = (h - h0) + w (h_def - h + h0) + G_T (P - P_now), w up
            # to 1 in halved steps when a full one fails: at small lambda the surface moves by
            # more than the gap (from the linear sphere's to the neo-Hookean's)
            done_w, dw, gap_now = 0.0, 1.0, s.h - s.h0
            while done_w < 1.0:
                w = min(1.0, done_w + dw)
                prob = FilmProblem(rho_n / lr, G_T, gap_now + w * (h_def - gap_now) - G_T @ s.P, SPHERE)
                s1 = res.state
                # started on the consistent gap: the film's Newton tests Reynolds and the force only
                trial = _quiet_newton(prob, State(P=s1.P, h=np.maximum(prob.gap(s1.P, s1.h0), 1e-300), h0=s1.h0),
                                      lam_k, st, t_end)
                if trial.converged:
                    res, done_w = trial, w
                elif dw < 1.0 / 64 or time.perf_counter() > t_end:
                    res = trial
                    break
                else:
                    dw *= 0.5
        return res, X, passes, its, err, res.message

    hs = solve_halfspace(lam, replace(st, max_time_s=max(t_end - time.perf_counter(), 1e-3)))
    lin = newton(prob0, prob0.from_solution(hs), lam, st, t_end)
    lin_sol = prob0.solution(lin, lam, t0, {}, "fem")
    # continuation in l_H/R on this mesh past CONTINUE_FROM: each step starts from the last
    # (the film state in Hertzian units at the same plate radius), halved when it fails.  At
    # small lambda it runs at LAM_CONTINUE: the intermediate necks sit where this mesh (refined
    # at the target's rim) is coarse, and there only a wide neck is resolved; lambda is then
    # continued down at the target l_H/R, where the mesh resolves the neck.
    lr, step = min(lH_over_R, CONTINUE_FROM), CONTINUE_STEP
    lam_c = lam if (lr == lH_over_R or lam >= LAM_CONTINUE) else LAM_CONTINUE
    if lr == lH_over_R:
        state = lin
    else:
        hs_c = hs if lam_c == lam else solve_halfspace(lam_c, replace(st, max_time_s=max(t_end - time.perf_counter(), 1e-3)))
        state = newton(linear_problem(lr), linear_problem(lr).from_solution(hs_c), lam_c, st, t_end)
    X, passes, nh_its, err, message, steps, lam_steps = None, 0, 0, np.inf, "", [], []
    while True:
        res, X1, p_, i_, err, message = couple(lr, state, X, lam_c)
        passes, nh_its = passes + p_, nh_its + i_
        ok_step = not message and err < spec.tol
        if ok_step:
            steps.append(lr)
            X, state = X1, res
            if lr >= lH_over_R:
                break
            prev, lr = lr, min(lH_over_R, lr + step)
        else:
            if not steps or step < CONTINUE_STEP / 16 or time.perf_counter() > t_end:
                X = X1 if X is None else X
                break
            step *= 0.5
            lr = steps[-1] + step
            prev = steps[-1]
        # the film state carried to the next l_H/R in Hertzian units (similar profiles)
        s = state.state
        P = np.interp(rho_n / lr, rho_n / prev, s.P, right=0.0)
        h = np.interp(rho_n / lr, rho_n / prev, s.h)
        pr = linear_problem(lr)
        state = type(state)(state=State(P=pr.balanced(P), h=h, h0=s.h0), iterations=0, residual=np.nan,
                            converged=True, message="")
    lam_k, decades = lam_c, 1.0
    while steps and steps[-1] == lH_over_R and not message and lam_k > lam:
        nxt = max(lam, lam_k * 10.0 ** -decades)
        g = (nxt / lam_k) ** 0.25                # the contact gap's Hertzian law, h ~ lambda^(1/4)
        s = state.state
        guess = type(state)(state=State(P=s.P, h=s.h * g, h0=s.h0 + (g - 1.0) * s.h[0]), iterations=0,
                            residual=np.nan, converged=True, message="")
        res, X1, p_, i_, err, msg_k = couple(lH_over_R, guess, X, nxt)
        passes, nh_its = passes + p_, nh_its + i_
        if not msg_k and err < spec.tol:
            X, state, lam_k = X1, res, nxt
            lam_steps.append(nxt)
        elif decades < 1.0 / 8 or time.perf_counter() > t_end:
            message = f"{msg_k or res.message} (continuation in lambda stopped at {lam_k:.3g})"
            break
        else:
            decades *= 0.5
    ok = bool(res.converged and err < spec.tol and not message and steps and steps[-1] == lH_over_R and lam_k <= lam)
    if not message:
        message = res.message if not res.converged else "converged"
    if steps and steps[-1] < lH_over_R:
        message += f" (continuation in l_H/R stopped: converged up to {steps[-1]:.3g})"
    fin = res.state
    prob = FilmProblem(prob0.r, prob0.G, fin.h - fin.h0 - prob0.G @ fin.P, SPHERE)
    lam_max, lam_min = principal_stretches(body, X) if X is not None else (np.nan, np.nan)
    pin = pin_load(body, el, X, load, fin.P, lH_over_R, nu) if X is not None else np.nan
    transfer = transfer_error(body, el, X, load, fin.P, lH_over_R, nu) if X is not None else np.nan
    if ok and not (lam_min > 0.0):
        ok, message = False, "an element is inverted (a principal stretch <= 0)"
    elif ok and not (transfer <= TRANSFER_TOL):
        ok, message = False, (f"the FE surface receives the film's load with an error of {transfer:.1e} of the weight"
                              f" (allowed {TRANSFER_TOL:g}): film past the FE film's end?")
    elif ok and not (pin <= PIN_LOAD_TOL):
        ok, message = False, (f"the pole's support carries {pin:.1e} of the weight (allowed {PIN_LOAD_TOL:g}):"
                              " the film's load on the FE surface does not balance it")
    loaded_slope = np.nan
    if X is not None:
        # the steepest deformed surface inside the radius that carries 99 % of the film force:
        # lubrication's premise, a near-horizontal surface where the film carries the load
        rho_v, z_v = rv + X[ir], sv + X[iz]
        slope_n = np.abs(hermite(rho_n, rho_v, np.gradient(z_v, rho_v)))
        force = np.concatenate([[0.0], np.cumsum(0.5 * (fin.P[1:] * rho_n[1:] + fin.P[:-1] * rho_n[:-1])
                                                 * np.diff(rho_n))])
        if force[-1] > 0:
            loaded = rho_n <= rho_n[np.searchsorted(force, 0.99 * force[-1])]
            loaded_slope = float(np.max(slope_n[loaded]))
    extras = {"outer_passes": passes, "continuation_steps": len(steps) + len(lam_steps), "neohookean_iterations": nh_its, "coupling_error": err,
              "max_stretch": lam_max, "min_stretch": lam_min, "loaded_slope": loaded_slope, "pin_load": pin, "transfer_error": transfer,
              "linear_h_center": lin_sol.h_center, "linear_h_neck": lin_sol.h_neck,
              "fe_dofs": int(body.n), "film_nodes": int(prob0.n)}
    msg = (f"{message} (neo-Hookean sphere: {passes} coupling passes, gap mismatch {err:.1e},"
           f" {nh_its} FE Newton iterations, {body.n} FE dofs, stretches {lam_min:.3f}..{lam_max:.3f})")
    out = type(res)(state=fin, iterations=res.iterations, residual=res.residual, converged=ok, message=msg)
    return prob.solution(out, lam, t0, {"neohookean": dict(spec.__dict__), **st.asdict()}, "neohookean",
                         message=msg, cls=fem.FemSolution, field=el.field(X, lH_over_R, nu) if X is not None else None,
                         extras=extras)
