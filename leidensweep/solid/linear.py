"""The linear elastic unit sphere (R = 1, E = 1, density 1): stiffness, mass, loads and
factorisations taken on demand.

Axisymmetric linear elasticity with scikit-fem, quadratic elements (P2), r-weighted, with the
hoop strain u_r / r:

    a(u, v) = int [lam_L tr e(u) tr e(v) + 2 mu e(u):e(v)] r dr dz,
    e = (du_r/dr, du_z/dz, u_r/r, (du_r/dz + du_z/dr)/2),

or, for nu up to and including 0.5, the Taylor-Hood mixed form (P2 displacement, P1 solid
pressure p):  int 2 mu e(u):e(v) r - int p div v r - int q div u r - int p q / lam_L r = 0
(div u = du_r/dr + u_r/r + du_z/dz; 1/lam_L = 0 at nu = 0.5: no locking).  Mass:
m(u, v) = int u.v r dr dz (zero on the solid-pressure block), in units of rho R^3.

Constraints: u_r = 0 on the axis always; the static problems also pin u_z at the top pole
(the vertical rigid mode, :attr:`SphereElasticity.fixed`).  :meth:`SphereElasticity.factor`
factorises K + shift M on any constrained set, once per (shift, constraints): a shifted
matrix never reuses the factors of another.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.sparse import bmat, csr_matrix
from skfem import (Basis, BilinearForm, ElementTriP1, ElementTriP2, ElementVector, FacetBasis, Functional,
                   LinearForm, asm)
from skfem.helpers import dot, grad

from ..kernels import DeadlineExceeded, check_deadline
from .material import inverse_lambda, lame, uses_mixed_form
from .meshes import Surface
from .sparse import lu as sparse_lu
from .sparse import solve_columns

#: Seconds of one sparse LU of the stiffness at 75,000 dofs on one core (the cap's estimate).
LU_SECONDS_75K = 5.0


def _forms(nu: float, mixed: bool):
    mu, lam_L = lame(nu)
    inv = inverse_lambda(nu)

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
        return -inv * p * q * w.x[0]

    return a, b, c


@BilinearForm
def _mass(u, v, w):
    return dot(u, v) * w.x[0]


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

    def __post_init__(self):
        for k in ("r", "z", "u_r", "u_z", "triangles"):
            a = np.array(getattr(self, k))
            a.flags.writeable = False
            object.__setattr__(self, k, a)   # frozen with its result: read-only arrays


class Factor:
    """A factorisation of K + shift M on the free dofs of one constrained set."""

    def __init__(self, lu, free: np.ndarray, n: int, deadline: float | None):
        self.lu, self.free, self.n, self.deadline = lu, free, n, deadline

    def solve(self, F: np.ndarray) -> np.ndarray:
        """Solutions for load vectors F (columns), constrained dofs = 0."""
        F = np.atleast_2d(F.T).T
        X = np.zeros((self.n, F.shape[1]))
        X[self.free] = solve_columns(self.lu, F[self.free],
                                     lambda: check_deadline(self.deadline, "solving for the sphere's compliance"))
        return X


class SphereElasticity:
    """Assembled elasticity of the unit sphere (E = 1), its boundary parts and dof maps."""

    def __init__(self, mesh, nu: float, mixed: bool = True, deadline: float | None = None):
        # The mixed form is for near-incompressible solids (it adds -p q / lam_L, and lam_L = 0
        # at nu = 0); at and below MIXED_NU_MIN nothing locks and the displacement form is exact.
        mixed = uses_mixed_form(nu, mixed)
        self.mesh, self.nu, self.mixed, self.deadline = mesh, nu, mixed, deadline
        self.ub = Basis(mesh, ElementVector(ElementTriP2()), intorder=4)
        a, b, c = _forms(nu, mixed)
        K = asm(a, self.ub)
        if mixed:
            self.pb = Basis(mesh, ElementTriP1(), intorder=4)
            B = asm(b, self.ub, self.pb)
            K = bmat([[K, B.T], [B, asm(c, self.pb)]], format="csr")
        self.K = K.tocsr()
        self.nu_dofs = self.ub.N
        self.n = self.K.shape[0]
        self.surface = Surface.of(mesh)
        dofs = self.ub.get_dofs(self.surface.axis_facets)
        #: u_r on the axis (vertex and edge dofs): held at 0 in every problem
        self.axis_dofs = np.unique(np.concatenate([dofs.nodal["u^1"], dofs.facet["u^1"]]))
        #: u_z of the top pole: the static gauge of the vertical rigid mode
        self.pole_dof = int(self.ub.nodal_dofs[1, self.surface.top])
        self.fixed = np.unique(np.r_[self.axis_dofs, self.pole_dof])
        self.free = np.setdiff1d(np.arange(self.n), self.fixed)
        self._factors: dict = {}
        check_deadline(deadline, "assembling the sphere's stiffness")

    @property
    def film_vertices(self) -> np.ndarray:
        return self.surface.film_vertices

    @property
    def film_r(self) -> np.ndarray:
        return self.surface.film_r

    def film_facets(self) -> np.ndarray:
        """The boundary facets of the lower hemisphere's arc (where the film acts)."""
        return self.surface.film_facets

    @cached_property
    def M(self):
        """The consistent mass matrix (density 1), zero on the solid-pressure block."""
        Mu = asm(_mass, self.ub)
        if not self.mixed:
            return Mu.tocsr()
        return bmat([[Mu, None], [None, csr_matrix((self.pb.N, self.pb.N))]], format="csr")

    @cached_property
    def translation(self) -> np.ndarray:
        """The dofs of the rigid vertical translation u = (0, 1): every u_z dof (vertex and
        edge) at 1; M-norm^2 = the mass per radian, 2/3 on the exact unit sphere."""
        u = np.zeros(self.n)
        u[self.ub.nodal_dofs[1]] = 1.0
        u[self.ub.facet_dofs[1]] = 1.0
        return u

    def factor(self, shift: float = 0.0, fixed: np.ndarray | None = None) -> Factor:
        """The factorisation of K + shift M with `fixed` dofs held at 0 (default: the static
        gauge, :attr:`fixed`), computed on first use and kept, keyed by both."""
        fixed = self.fixed if fixed is None else np.unique(np.asarray(fixed, int))
        key = (float(shift), fixed.tobytes())
        if key not in self._factors:
            free = np.setdiff1d(np.arange(self.n), fixed)
            # the factorisation cannot be interrupted: not started when it would end past the
            # cap (measured on one core: ~5 s at 75k dofs, growing like n^1.5)
            t_lu = LU_SECONDS_75K * (free.size / 75e3) ** 1.5
            if self.deadline is not None and time.perf_counter() + 0.5 * t_lu > self.deadline:
                raise DeadlineExceeded(f"stopped before factorising the sphere's stiffness ({free.size} dofs,"
                                       f" about {t_lu:.2g} s on one core)")
            A = self.K if shift == 0.0 else (self.K + shift * self.M).tocsr()
            lu = sparse_lu(A[free][:, free])
            check_deadline(self.deadline, "factorising the sphere's stiffness")
            self._factors[key] = Factor(lu, free, self.n, self.deadline)
        return self._factors[key]

    def solve(self, F: np.ndarray) -> np.ndarray:
        """Static displacement (and solid pressure) for load vectors F (columns), in the
        top-pole gauge."""
        return self.factor().solve(F)

    def field(self, X: np.ndarray, lH_over_R: float, nu: float) -> FemField:
        """The displacement field of these dofs on the mesh's vertices (plain arrays)."""
        ub = self.ub
        return FemField(r=self.mesh.p[0].copy(), z=self.mesh.p[1].copy(), u_r=X[ub.nodal_dofs[0]].copy(),
                        u_z=X[ub.nodal_dofs[1]].copy(), triangles=self.mesh.t.T.astype(np.int32),
                        lH_over_R=lH_over_R, nu=nu)

    def uz_film(self, X: np.ndarray) -> np.ndarray:
        return X[self.ub.nodal_dofs[1, self.film_vertices]]

    def pad(self, F: np.ndarray) -> np.ndarray:
        """A displacement-block load vector (or columns) extended by zeros on the pressure block."""
        if not self.mixed:
            return F
        if F.ndim == 1:
            return np.concatenate([F, np.zeros(self.n - self.nu_dofs)])
        return np.vstack([F, np.zeros((self.n - self.nu_dofs, F.shape[1]))])

    def traction_loads(self, r_nodes: np.ndarray) -> np.ndarray:
        """Load vectors of unit hat pressures on nodes r_nodes (lower hemisphere), -P n: the
        hats of np.interp(r, r_nodes, e_j, right=0), r_nodes ascending film vertex radii (all
        of them up to a radius, or a subset).

        One assembly for all columns: on a straight facet r is linear along it, so such a hat
        is the P1 function of its values at the film vertices, and its load is the P1 vertex
        hats' load matrix times those values (up to round-off the same as one assembly per
        column; at 165 nodes 0.45 s less).  Only the facets up to the last node carry it (right
        = 0 past that vertex)."""
        surf = self.surface
        mesh = self.mesh
        r_last = r_nodes[-1] + 1e-12
        fr = mesh.p[0, mesh.facets[:, surf.film_facets]]
        facets = surf.film_facets[np.all(fr <= r_last, axis=0)]
        fu = FacetBasis(mesh, self.ub.elem, facets=facets, intorder=6)
        fp = FacetBasis(mesh, ElementTriP1(), facets=facets, intorder=6)

        @BilinearForm
        def trac(phi, v, w):
            return -phi * dot(w.n, v) * w.x[0]

        on = surf.film_r <= r_last
        hats = np.array([np.interp(surf.film_r[on], r_nodes, e, right=0.0) for e in np.eye(r_nodes.size)]).T
        check_deadline(self.deadline, "assembling the film loads")
        return self.pad(np.asarray(asm(trac, fp, fu).tocsc()[:, surf.film_vertices[on]] @ hats))

    @property
    def volume(self) -> float:
        """int r dr dz over the (straight-sided) mesh; 2/3 for the exact unit half-disk."""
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
        f_eff = f * (2.0 / 3.0) / self.volume

        @LinearForm
        def grav(v, w):
            return -f_eff * v[1] * w.x[0]

        return self.pad(asm(grav, self.ub))
