"""`model = "fem"`: the finite elastic sphere on its vapour film (the paper's finite-element
model, solved for its steady state directly).

Elasticity: axisymmetric linear elasticity of the whole sphere with scikit-fem, quadratic
elements (P2) on a half-disk mesh graded strongly towards the underbelly, in units of R
(lengths) and E (stresses).  Weak form, r-weighted, with the hoop strain u_r / r:

    a(u, v) = int [lam_L tr e(u) tr e(v) + 2 mu e(u):e(v)] r dr dz,
    e = (du_r/dr, du_z/dz, u_r/r, (du_r/dz + du_z/dr)/2),

or, for nu up to and including 0.5, the Taylor-Hood mixed form (P2 displacement, P1 solid
pressure p):  int 2 mu e(u):e(v) r - int p div v r - int q div u r - int p q / lam_L r = 0
(div u = du_r/dr + u_r/r + du_z/dz; 1/lam_L = 0 at nu = 0.5: no locking).
Boundary conditions: u_r = 0 on the axis, u_z = 0 at the top pole (the vertical rigid
mode), gravity as a body force, the film pressure as a normal traction on the lower
hemisphere, the upper hemisphere traction-free.

Coupling: elasticity is linear, so the displacement and solid-pressure unknowns are
eliminated exactly (static condensation): one sparse LU of the stiffness matrix and one
solve per film-pressure basis function give the sphere's *surface compliance* G_fem (the
vertical displacement of the film nodes per unit nodal pressure) and the gravity sag u_g.
The steady problem is then the halfspace system with G replaced by G_fem and the parabola
by the exact sphere s(r) = R - sqrt(R^2 - r^2) + u_g: the same Reynolds finite volumes
(s and r interchangeable, as in the SM), force balance as an equation, and the same
globalised Newton with its exact Jacobian, started from the halfspace solution.  At the
solution the film force balances the weight, so the top-pole constraint carries no load.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Optional

import numpy as np
import scipy.sparse.linalg as spla

from .. import kernels
from ..cache import Cache
from ..film import FilmProblem, State, newton
from ..geometry import SPHERE
from ..kernels import DeadlineExceeded
from ..mesh import band, make_mesh, neck_width, refine_meridian
from ..settings import SolverSettings
from .halfspace import solve_halfspace
from ..solution import Solution


@dataclass(frozen=True)
class FemSpec:
    """FE mesh family: sizes in units of the contact radius rho_c = l_H / R (see sphere_mesh)."""

    n_contact: float = 16.0   # elements per contact radius in the contact zone
    n_neck: float = 10.0      # elements per neck width (lam^(3/16) rho_c) at the neck
    grading: float = 0.25     # growth of the element size with distance
    film_max: float = 0.9     # the film is truncated at r = film_max R (P = 0 there)
    mixed: bool = True        # Taylor-Hood u-p (required at nu = 0.5)
    neck: bool = True         # refine the FE mesh at the neck (the direct path needs it)


#: The reference path (`preset = "fine"`): the film problem on the FE mesh's own film nodes.
REFERENCE = FemSpec()


@dataclass(frozen=True)
class CorrectionSpec:
    """The corrected path (the default): half-space kernel on the halfspace mesh plus the
    smooth finite-size correction from a coarse FE mesh (see :func:`finite_size_correction`)."""

    n_contact: float = 16.0   # FE elements per contact radius
    n_neck: float = 2.0       # FE elements per neck width at the rim (0: no neck refinement)
    grading: float = 0.25
    stride: int = 4           # a load mode on every stride-th FE film vertex
    film_max: float = 0.9
    mixed: bool = True

    def fem_spec(self) -> FemSpec:
        return FemSpec(n_contact=self.n_contact, n_neck=max(self.n_neck, 1e-9), grading=self.grading,
                       film_max=self.film_max, mixed=self.mixed, neck=self.n_neck > 0)


FAST = CorrectionSpec()


def _check(deadline: float | None, what: str) -> None:
    """Raise DeadlineExceeded when the solve's wall-time cap has passed (between FE stages)."""
    if deadline is not None and time.perf_counter() > deadline:
        raise DeadlineExceeded(f"stopped while {what}")


def sphere_mesh(rho_c: float, lam: float, spec: FemSpec = FemSpec(), deadline: float | None = None):
    """Half-disk (r >= 0, unit radius, centre at the origin) refined towards the bottom pole.

    Target size: the smallest of  rho_c / n_contact + grading * max(d - 1.5 rho_c, 0)  (d the
    distance to the bottom pole) and, near the rim of contact, delta rho_c / n_neck + grading
    * |distance to the rim point (rho_c, -sqrt(1 - rho_c^2))|.  Arc vertices are snapped to
    the circle after every refinement.
    """
    from scipy.spatial import Delaunay
    from skfem import MeshTri

    ang = np.linspace(-np.pi / 2, np.pi / 2, 13)
    pts = np.vstack([[0.0, 0.0], np.c_[np.cos(ang), np.sin(ang)], [[0.0, -0.5], [0.0, 0.5]]])
    m = MeshTri(pts.T.copy(), Delaunay(pts).simplices.T.copy())
    d_neck = neck_width(lam) * rho_c
    rim = np.array([rho_c, -np.sqrt(max(1.0 - rho_c**2, 0.0))])

    def target(c):
        d = np.hypot(c[0], c[1] + 1.0)
        t = rho_c / spec.n_contact + spec.grading * np.maximum(d - 1.5 * rho_c, 0.0)
        if spec.neck and d_neck < 0.5 * rho_c:
            dr = np.hypot(c[0] - rim[0], c[1] - rim[1])
            t = np.minimum(t, d_neck / spec.n_neck + spec.grading * np.maximum(dr - 2 * d_neck, 0.0))
        return np.minimum(t, 0.2)

    return refine_meridian(m, target, lambda: _check(deadline, "meshing the sphere"), max_rounds=60)


#: Seconds of one sparse LU of the stiffness at 75,000 dofs on one core (the cap's estimate).
LU_SECONDS_75K = 5.0

#: At or below this Poisson ratio the displacement form is used (the mixed form's 1/lam_L
#: is singular at nu = 0; there is no locking to avoid).
MIXED_NU_MIN = 0.1


def _forms(nu: float, mixed: bool):
    from skfem import BilinearForm
    from skfem.helpers import grad

    mu = 1.0 / (2.0 * (1.0 + nu))
    lam_L = nu / ((1.0 + nu) * (1.0 - 2.0 * nu)) if nu < 0.5 else np.inf

    def strains(u, r):
        du = grad(u)
        return du[0, 0], du[1, 1], u[0] / r, 0.5 * (du[0, 1] + du[1, 0])

    @BilinearForm
    def a(u, v, w):
        r = w.x[0]
        eu, ev = strains(u, r), strains(v, r)
        dev = eu[0] * ev[0] + eu[1] * ev[1] + eu[2] * ev[2] + 2.0 * eu[3] * ev[3]
        out = 2.0 * mu * dev
        if not mixed:
            out = out + lam_L * (eu[0] + eu[1] + eu[2]) * (ev[0] + ev[1] + ev[2])
        return out * r

    @BilinearForm
    def b(u, q, w):
        r = w.x[0]
        eu = strains(u, r)
        return -(eu[0] + eu[1] + eu[2]) * q * r

    @BilinearForm
    def c(p, q, w):
        return -(0.0 if not np.isfinite(lam_L) else 1.0 / lam_L) * p * q * w.x[0]

    return a, b, c


class SphereElasticity:
    """Assembled and factorised elasticity of the unit sphere (E = 1), with its dof maps."""

    def __init__(self, mesh, nu: float, mixed: bool = True, deadline: float | None = None):
        from scipy.sparse import bmat
        from skfem import Basis, ElementTriP1, ElementTriP2, ElementVector, asm

        # The mixed form is for near-incompressible solids (it adds -p q / lam_L, and lam_L = 0
        # at nu = 0); at and below MIXED_NU_MIN nothing locks and the displacement form is exact.
        mixed = bool(mixed and nu > MIXED_NU_MIN)
        self.mesh, self.nu, self.mixed = mesh, nu, mixed
        self.ub = Basis(mesh, ElementVector(ElementTriP2()), intorder=4)
        a, b, c = _forms(nu, mixed)
        K = asm(a, self.ub)
        if mixed:
            self.pb = Basis(mesh, ElementTriP1(), intorder=4)
            B = asm(b, self.ub, self.pb)
            C = asm(c, self.pb)
            K = bmat([[K, B.T], [B, C]], format="csr")
        self.K = K.tocsr()
        self.nu_dofs = self.ub.N
        # Dirichlet: u_r = 0 on the axis (vertex and edge dofs), u_z = 0 at the top pole.
        p = mesh.p
        axis_f = mesh.facets_satisfying(lambda x: np.abs(x[0]) < 1e-12, boundaries_only=True)
        dofs = self.ub.get_dofs(axis_f)
        fixed = [dofs.nodal["u^1"], dofs.facet["u^1"]]
        top = int(np.argmin(np.hypot(p[0], p[1] - 1.0)))
        fixed.append(np.array([self.ub.nodal_dofs[1, top]]))
        self.fixed = np.unique(np.concatenate(fixed))
        self.free = np.setdiff1d(np.arange(self.K.shape[0]), self.fixed)
        self.deadline = deadline
        _check(deadline, "assembling the sphere's stiffness")
        # the factorisation cannot be interrupted: not started when it would end past the cap
        # (measured on one core: ~5 s at 75k dofs, growing like n^1.5)
        n = self.free.size
        t_lu = LU_SECONDS_75K * (n / 75e3) ** 1.5
        if deadline is not None and time.perf_counter() + 0.5 * t_lu > deadline:
            raise DeadlineExceeded(f"stopped before factorising the sphere's stiffness ({n} dofs, about"
                                   f" {t_lu:.2g} s on one core)")
        self.lu = spla.splu(self.K[self.free][:, self.free].tocsc())
        _check(deadline, "factorising the sphere's stiffness")
        # the film: lower-arc vertices sorted by r, and the lower-arc facets
        bv = np.unique(mesh.facets[:, mesh.boundary_facets()])
        low = bv[(p[1, bv] < 0) & (np.abs(np.hypot(p[0, bv], p[1, bv]) - 1.0) < 1e-9)]
        self.film_vertices = low[np.argsort(p[0, low])]
        self.film_r = p[0, self.film_vertices]

    def solve(self, F: np.ndarray) -> np.ndarray:
        """Displacement (and solid pressure) for load vectors F (columns), fixed dofs = 0."""
        F = np.atleast_2d(F.T).T
        X = np.zeros((self.K.shape[0], F.shape[1]))
        for j in range(0, F.shape[1], 32):  # in batches: the wall-time cap is checked between them
            _check(self.deadline, "solving for the sphere's compliance")
            X[self.free, j:j + 32] = self.lu.solve(np.ascontiguousarray(F[self.free, j:j + 32]))
        return X

    def field(self, X: np.ndarray, lH_over_R: float, nu: float) -> "FemField":
        """The displacement field of these dofs on the mesh's vertices (plain arrays)."""
        ub = self.ub
        return FemField(r=self.mesh.p[0].copy(), z=self.mesh.p[1].copy(), u_r=X[ub.nodal_dofs[0]].copy(),
                        u_z=X[ub.nodal_dofs[1]].copy(), triangles=self.mesh.t.T.astype(np.int32),
                        lH_over_R=lH_over_R, nu=nu)

    def uz_film(self, X: np.ndarray) -> np.ndarray:
        return X[self.ub.nodal_dofs[1, self.film_vertices]]

    def traction_loads(self, r_nodes: np.ndarray) -> np.ndarray:
        """Load vectors of unit hat pressures on nodes r_nodes (lower hemisphere), -P n."""
        from skfem import FacetBasis, LinearForm, asm
        from skfem.helpers import dot

        fb = FacetBasis(self.mesh, self.ub.elem, facets=self.film_facets(), intorder=6)
        cols = []
        for j in range(r_nodes.size):
            if j % 16 == 0:
                _check(self.deadline, "assembling the film loads")
            e = np.zeros(r_nodes.size)
            e[j] = 1.0

            @LinearForm
            def trac(v, w, e=e):
                P = np.interp(w.x[0], r_nodes, e, right=0.0)
                return -P * dot(w.n, v) * w.x[0]

            cols.append(asm(trac, fb))
        F = np.array(cols).T
        if self.mixed:
            F = np.vstack([F, np.zeros((self.K.shape[0] - self.nu_dofs, F.shape[1]))])
        return F

    def film_facets(self) -> np.ndarray:
        """The boundary facets of the lower hemisphere's arc (where the film acts)."""
        return self.mesh.facets_satisfying(lambda x: (x[1] < 1e-12) & (np.hypot(x[0], x[1]) > 0.5) & (x[0] > 0),
                                           boundaries_only=True)

    @property
    def volume(self) -> float:
        """int r dr dz over the (straight-sided) mesh; 2/3 for the exact unit half-disk."""
        from skfem import Functional, asm

        return float(asm(Functional(lambda w: w.x[0]), self.ub))

    def gravity_load(self, f: float) -> np.ndarray:
        """Load vector of a downward body force of density f (units E / R), scaled so that
        its total is the exact sphere's weight (4 pi / 3) f.

        Why: the straight-sided mesh misses a sliver of the sphere (volume 3.7e-4 short on the
        default mesh) while the film force, the pressure integrated over the polygonal lower
        surface, is exactly int P r dr (a straight facet's n_z ds is its dr).  Unscaled, the
        film force would exceed the discrete weight and the pinned top pole would carry the
        difference as a point reaction, whose displacement grows without bound as the top
        elements are refined and shifts the deflection in the top-pole gauge (0.35 % at the
        worked sphere).  Scaled, the load is self-equilibrated on the discrete mesh whenever
        the film balances the weight, and the pin carries nothing.
        """
        from skfem import LinearForm, asm

        f_eff = f * (2.0 / 3.0) / self.volume

        @LinearForm
        def grav(v, w):
            return -f_eff * v[1] * w.x[0]

        F = asm(grav, self.ub)
        if self.mixed:
            F = np.concatenate([F, np.zeros(self.K.shape[0] - self.nu_dofs)])
        return F


def hertzian_factors(rho_c: float, nu: float) -> dict:
    """Unit-sphere (R = 1, E = 1) values of the Hertzian scales for l_H / R = rho_c:
    P_H / E = 2 rho_c / (pi (1 - nu^2)), gravity density rho g R / E = rho_c^3 / (pi (1 - nu^2)),
    delta_H / R = rho_c^2 (Table S1 with F eliminated through l_H)."""
    k = np.pi * (1.0 - nu**2)
    return {"PH": 2.0 * rho_c / k, "grav": rho_c**3 / k, "deltaH": rho_c**2}


class FemProblem:
    """The steady film problem on the finite sphere, in Hertzian units (see module docstring):
    a :class:`leidensweep.film.FilmProblem` whose compliance is the sphere's surface
    compliance and whose undeformed gap is the exact sphere plus its gravity sag."""

    def __init__(self, lam: float, rho_c: float, nu: float, spec: FemSpec = FemSpec(),
                 deadline: float | None = None):
        t0 = time.perf_counter()
        self.mesh = sphere_mesh(rho_c, lam, spec, deadline)
        self.el = SphereElasticity(self.mesh, nu, spec.mixed, deadline)
        fr = self.el.film_r
        keep = fr <= spec.film_max
        r_nodes = fr[keep]
        f = hertzian_factors(rho_c, nu)
        X = self.el.solve(self.el.traction_loads(r_nodes))
        C = self.el.uz_film(X)[keep]                       # unit-sphere u_z per unit hat pressure
        Xg = self.el.solve(self.el.gravity_load(f["grav"]))[:, 0]
        ug = self.el.uz_film(Xg[:, None])[keep, 0]
        self.build_time_s = time.perf_counter() - t0
        base = (1.0 - np.sqrt(1.0 - r_nodes**2)) / f["deltaH"] + ug / f["deltaH"]
        self.prob = FilmProblem(r_nodes / rho_c, C * (f["PH"] / f["deltaH"]), base, SPHERE)
        self.rho_c, self.nu, self.lam = rho_c, nu, lam
        self.X_unit, self.Xg, self.keep = X, Xg, keep

    def displacement(self, P: np.ndarray) -> np.ndarray:
        """Unit-sphere displacement (and solid pressure) dofs for nodal film pressure P~."""
        f = hertzian_factors(self.rho_c, self.nu)
        return self.X_unit @ (P * f["PH"]) + self.Xg

    def field(self, P: np.ndarray) -> "FemField":
        """The displacement field of the unit sphere under film pressure P~ (plain arrays)."""
        return self.el.field(self.displacement(P), self.rho_c, self.nu)


@dataclass(frozen=True)
class FemField:
    """Vertices, connectivity and displacement of the FE mesh, in units of R (unit sphere)."""

    r: np.ndarray
    z: np.ndarray
    u_r: np.ndarray
    u_z: np.ndarray
    triangles: np.ndarray
    lH_over_R: float
    nu: float


@dataclass(frozen=True)
class FemSolution(Solution):
    """A fem result: a :class:`Solution` plus the displacement field of the whole sphere."""

    field: Optional[FemField] = None


@dataclass(frozen=True)
class Correction:
    """The finite-size correction dK(r, r') = (sphere - half-space compliance kernel) on a
    coarse grid, in Hertzian units, and the gravity sag u_g(r); see finite_size_correction."""

    r_target: np.ndarray      # FE film vertices (targets), Hertzian units
    r_mode: np.ndarray        # load-mode nodes (a subset of the targets)
    dK: np.ndarray            # (targets, modes): correction per unit load int phi r' dr'
    ug: np.ndarray            # gravity sag at the targets [delta_H]
    r_max: float              # end of the film (P = 0 beyond), Hertzian units
    build_time_s: float
    n_dofs: int

    def matrix(self, r: np.ndarray, w: np.ndarray) -> np.ndarray:
        """The correction to the compliance of hats on nodes r (force weights w)."""
        from scipy.interpolate import RegularGridInterpolator

        f = RegularGridInterpolator((self.r_target, self.r_mode), self.dK, bounds_error=False, fill_value=None)
        R, Rp = np.meshgrid(np.minimum(r, self.r_target[-1]), np.minimum(r, self.r_mode[-1]), indexing="ij")
        return f((R, Rp)) * w[None, :]


def finite_size_correction(lam: float, rho_c: float, nu: float, spec: CorrectionSpec = FAST,
                           deadline: float | None = None) -> Correction:
    """The smooth part of the finite sphere's surface compliance, from a coarse FE mesh.

    The half-space kernel already carries the singular (logarithmic) part of the sphere's
    surface compliance exactly, so the difference sphere - half-space is smooth at the scale
    of the contact and can come from an FE mesh that does not resolve the neck and from a
    handful of load modes: hats on every `stride`-th film vertex of that mesh.  For each
    mode k the FE response u_k at the film vertices minus the exact half-space response of
    the same hat (G_hs of the vertex hats times the mode's vertex values) gives
    dK(r_v, r_k) = (u_k - u_hs,k)(r_v) / int phi_k r' dr'; on any fine mesh the correction
    to the compliance of hat j is dK(r_i, r_j) w_j (bilinear interpolation).  One LU of the
    stiffness matrix, one solve with all modes (and gravity) as right-hand sides.
    """
    t0 = time.perf_counter()
    fs = spec.fem_spec()
    mesh = sphere_mesh(rho_c, lam, fs, deadline)
    el = SphereElasticity(mesh, nu, fs.mixed, deadline)
    keep = el.film_r <= fs.film_max
    rv = el.film_r[keep]
    modes = np.unique(np.r_[np.arange(0, rv.size, spec.stride), rv.size - 1])
    f = hertzian_factors(rho_c, nu)
    F = np.column_stack([el.traction_loads(rv[modes]), el.gravity_load(f["grav"])])
    X = el.solve(F)
    U = el.uz_film(X)[keep]
    ug = U[:, -1] / f["deltaH"]
    r_t = rv / rho_c
    G_fem = U[:, :-1] * (f["PH"] / f["deltaH"])        # Hertzian units, modes as columns
    Phi = np.zeros((rv.size, modes.size))               # mode hats sampled at the vertices
    for k in range(modes.size):
        e = np.zeros(modes.size)
        e[k] = 1.0
        Phi[:, k] = np.interp(rv, rv[modes], e)
    G_hs = kernels.deflection_matrix_uncached(r_t) @ Phi
    w = kernels.force_weights(r_t[modes])
    dK = (G_fem - G_hs) / w[None, :]
    return Correction(r_target=r_t, r_mode=r_t[modes], dK=dK, ug=ug, r_max=float(r_t[-1]),
                      build_time_s=time.perf_counter() - t0, n_dofs=el.K.shape[0])


#: finite-size corrections by (lambda band, l_H/R, nu, spec): read-only, shared in a process
CORRECTIONS = Cache("fem corrections", 8)


def correction_for(lam: float, rho_c: float, nu: float, spec: CorrectionSpec = FAST,
                   band_decades: float = 0.5, deadline: float | None = None) -> Correction:
    """The (cached) finite-size correction for a lambda band, l_H/R and nu.

    The FE mesh depends on lambda only through the neck width at the rim: one correction
    serves a band of lambda (the band of the halfspace meshes), so a sweep at fixed
    (l_H/R, nu) builds it once."""
    lam_band = band(lam, band_decades)
    key = (lam_band, float(rho_c), float(nu), spec)
    return CORRECTIONS.get(key, lambda: finite_size_correction(lam_band[0], float(rho_c), float(nu), spec, deadline))


def corrected_problem(lam: float, rho_c: float, nu: float, settings: SolverSettings,
                      corr: Correction | None = None, spec: CorrectionSpec = FAST, deadline: float | None = None):
    """The finite sphere's film problem on the halfspace mesh: G = G_hs + dG, base = the
    exact sphere plus the gravity sag (delta_H units).  Returns (problem, correction)."""
    corr = corr or correction_for(lam, rho_c, nu, spec, settings.mesh.band_decades, deadline)
    r_hs = make_mesh(lam, settings.mesh, SPHERE)
    r = np.r_[r_hs[r_hs < corr.r_max], corr.r_max]
    G = SPHERE.deflection_matrix(r) + corr.matrix(r, SPHERE.force_weights(r))
    rho = r * rho_c
    base = (1.0 - np.sqrt(1.0 - rho**2)) / rho_c**2 + np.interp(r, corr.r_target, corr.ug)
    return FilmProblem(r, G, base, SPHERE), corr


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
        nan = np.full(2, np.nan)
        return FemSolution(lam=lam, r=np.array([0.0, 1.0]), h=nan, p=nan.copy(), h0=float("nan"), model="fem",
                           converged=False, iterations=0, residual=float("nan"), force_error=float("nan"),
                           wall_time_s=time.perf_counter() - t0, settings=st.asdict(),
                           message=f"time cap of {st.max_time_s:g} s: {e} (raise max_time_s)")


def _solve_fem(lam, lH_over_R, nu, spec, st, start, correction, t0, t_end) -> FemSolution:
    hs = start if start is not None else solve_halfspace(lam, replace(st, max_time_s=max(t_end - t0, 1e-3)))
    _check(t_end, "solving the half-space start")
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
    return prob.solution(res, lam, t0, {"fem": {"path": "reference", **spec.__dict__}, **st.asdict()}, "fem",
                         message=msg, cls=FemSolution, field=fp.field(res.state.P))


def solve_fem_deformed(lam: float, lH_over_R: float, nu: float = 0.5, spec: FemSpec = REFERENCE,
                       settings: SolverSettings | None = None, tol: float = 1e-10,
                       max_outer: int = 80, tangential: bool = True) -> tuple[FemSolution, dict]:
    """The reference path with the film acting on the *deformed* surface (lateral coupling).

    The models above evaluate the gap at the undeformed radius, h(r) = h0 + s(r) + u_z(r)
    with r read as the plate's coordinate, and load the undeformed surface with -P n_ref.
    The surface point of reference radius r sits at rho = r + u_r(r), so here the film
    equation is solved on the plate's coordinate rho with

        h(rho) = h0 + s(r) + u_z(r)  at  r + u_r(r) = rho,

    and the film's force on the ring d rho of the deformed surface z = Z(rho) (normal
    (Z', -1) / |.|) is (F_r, F_z) = (-P Z', P) rho d rho: vertical P per unit plate area, plus
    the tangential part from the *deformed* slope Z' = h'(rho), not the sphere's own slope
    (in the flattened contact Z' ~ 0, where -P n_ref would push the surface inwards).  The
    force is applied to the material points it touches (reference radius r(rho)).  u_r and
    u_z come from the same FE operator; the map is applied by a fixed point on an extra gap
    term, each pass one FE solve and one Newton solve of the film from the last state.

    Used to measure what the lateral coupling changes (`scripts/bench_fem.py`,
    docs/fem.md).  Returns the solution (r its plate coordinate) and a dict: the largest
    |u_r| / l_H over r < 1.5 l_H, the outer passes and the last change of the extra term.
    """
    from skfem import FacetBasis, LinearForm, asm

    st = settings or SolverSettings()
    t0 = time.perf_counter()
    fp = FemProblem(lam, lH_over_R, nu, spec)
    prob0, el, keep = fp.prob, fp.el, fp.keep
    f = hertzian_factors(lH_over_R, nu)
    rv = el.film_r[keep]                            # reference radii of the film vertices [R]
    sv = 1.0 - np.sqrt(1.0 - rv**2)                 # undeformed height above the bottom pole [R]
    iz = el.ub.nodal_dofs[1, el.film_vertices[keep]]
    ir = el.ub.nodal_dofs[0, el.film_vertices[keep]]
    fb = FacetBasis(el.mesh, el.ub.elem, facets=el.film_facets(), intorder=6)
    Fg = el.gravity_load(f["grav"])
    pad = el.K.shape[0] - el.nu_dofs

    def film_load(Pz, Pr):
        """-(Pr, -Pz) per unit plate area on the reference facets, nodal values at rv [E]."""
        @LinearForm
        def trac(v, w):
            dr = -w.n[1]                            # a lower facet's projected length per ds
            fz = np.interp(w.x[0], rv, Pz, right=0.0)
            fr = np.interp(w.x[0], rv, Pr, right=0.0)
            return (fz * v[1] + fr * v[0]) * dr * w.x[0]

        F = asm(trac, fb)
        return np.concatenate([F, np.zeros(pad)]) if pad else F

    hs = solve_halfspace(lam, st)
    res = newton(prob0, prob0.from_solution(hs), lam, st, time.perf_counter() + st.max_time_s)
    extra = np.zeros(prob0.n)
    change, n_outer, ur = np.inf, 0, np.zeros_like(rv)
    X = None
    while n_outer < max_outer and res.converged:
        n_outer += 1
        P = res.state.P * f["PH"]                       # plate pressure at the film nodes [E]
        rho_n = prob0.r * lH_over_R                     # plate radii of the film nodes [R]
        slope = np.gradient(res.state.h, rho_n) * f["deltaH"]  # deformed surface slope Z'(rho)
        rho = rv + ur                                   # where each film vertex sits now [R]
        jac = np.gradient(rho, rv)
        ratio = np.divide(rho, rv, out=jac.copy(), where=rv > 0)
        Pz = np.interp(rho, rho_n, P, right=0.0) * ratio * jac   # per unit reference (r dr) area
        Pr = -np.interp(rho, rho_n, P * slope, right=0.0) * ratio * jac * tangential
        Pz[-1] = Pr[-1] = 0.0
        X = el.solve(film_load(Pz, Pr) + Fg)[:, 0]
        ur = X[ir]
        z = (sv + X[iz]) / f["deltaH"]                  # deformed surface above the pole [delta_H]
        gap_def = np.interp(rho_n, rv + ur, z)
        new_extra = gap_def - (prob0.base + prob0.G @ res.state.P)
        change = float(np.max(np.abs(new_extra - extra)))
        # under-relaxed when a full step would fail: at small lambda the term is as large as
        # the neck height, and the film Newton must follow it from the last state
        omega, s0 = 1.0, res.state
        while True:
            trial = extra + omega * (new_extra - extra)
            prob = FilmProblem(prob0.r, prob0.G, prob0.base + trial, SPHERE)
            start = State(P=s0.P, h=np.maximum(prob.gap(s0.P, s0.h0), 1e-300), h0=s0.h0)
            res_t = newton(prob, start, lam, st, time.perf_counter() + st.max_time_s)
            if res_t.converged or omega < 1e-3:
                break
            omega *= 0.5
        extra, res = trial, res_t
        if omega < 1.0:
            change = np.inf                             # not at the fixed point yet
        if change < tol:
            break
    ok = bool(res.converged and change < tol)
    prob = FilmProblem(prob0.r, prob0.G, prob0.base + extra, SPHERE)
    msg = (f"{res.message} (reference fem, film on the deformed surface: {n_outer} outer passes,"
           f" last change {change:.1e})")
    res = type(res)(state=res.state, iterations=res.iterations, residual=res.residual, converged=ok, message=msg)
    field = el.field(X, lH_over_R, nu) if X is not None else None
    sol = prob.solution(res, lam, t0, {"fem": {"path": "deformed", **spec.__dict__}, **st.asdict()},
                        "fem", message=msg, cls=FemSolution, field=field)
    contact = rv <= 1.5 * lH_over_R
    info = {"max_ur_over_lH": float(np.max(np.abs(ur[contact])) / lH_over_R), "outer": n_outer,
            "change": change}
    return sol, info


def displacement_dataset(sol):
    """The displacement field of a fem solution (vertices of the FE mesh), dimensional when
    the solve was dimensional, else in units of R; written by `solve --model fem --save`."""
    import xarray as xr

    f = sol.field
    R = sol.material.R if sol.material is not None else 1.0
    E = sol.material.E if sol.material is not None else 1.0
    unit = "m" if sol.material is not None else "R"
    ds = xr.Dataset(
        {"r": ("vertex", f.r * R, {"units": unit, "long_name": "radius of the mesh vertex"}),
         "z": ("vertex", f.z * R, {"units": unit, "long_name": "height above the sphere centre"}),
         "u_r": ("vertex", f.u_r * R, {"units": unit, "long_name": "radial displacement"}),
         "u_z": ("vertex", f.u_z * R, {"units": unit, "long_name": "vertical displacement (top pole fixed)"}),
         "triangles": (("triangle", "corner"), f.triangles, {"units": "1", "long_name": "mesh connectivity"})},
        attrs={"lam": sol.lam, "lH_over_R": f.lH_over_R, "nu": f.nu, "E_scale_Pa": E},
    )
    return ds
