"""The film's load on the sphere's deformed surface, and the map between the plate's radius
rho and the surface's reference radius r (docs/neohookean.md, docs/fem.md).

The surface point of reference radius r (height z above the pole) sits at rho = r + u_r(r),
Z = z + u_z(r).  The film's pressure P(rho) acts there per unit plate area as
(F_r, F_z) = (-P Z', P), Z'(rho) the deformed slope, carried to reference area by
(rho / r) d rho / d r.  :class:`FilmLoad` is that load as a function of the configuration
(a follower load, with its stiffness for Newton's tangent); the film on the deformed surface
of the linear sphere (`preset = "deformed"`) applies it as a dead load at the last pass's
configuration, the neo-Hookean coupling as a follower.  :func:`hermite` carries values
between the two radii.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from skfem import BilinearForm, ElementTriP1, FacetBasis, asm

from ..solid.sparse import RankOne

#: Largest error of the load transfer in a converged solve: |the film's unscaled vertical load
#: on the FE surface / the weight - 1|.  The plate pressure balances the weight exactly; what
#: the FE surface receives of it differs by the transfer's discretisation error (measured
#: 1e-5..1e-3, docs/neohookean.md), or by much more where the film's load falls past the FE
#: film's end (film_max): the error that the scale would otherwise hide.  Held to the size of
#: the coarsest preset's own mesh error at the top of the range.
TRANSFER_TOL = 1e-2


def hermite(x_new: np.ndarray, x_old: np.ndarray, y: np.ndarray, outside: float | None = None) -> np.ndarray:
    """C1 piecewise-cubic interpolation of y (axis 0) on x_old at x_new, the nodal slopes by
    np.gradient (so linear in y); beyond x_old the value `outside`, or extrapolated.

    Why not np.interp: the film's plate nodes are the film vertices' reference radii, so a
    material point sits a tiny u_r away from a node, exactly where a piecewise-linear
    interpolant's derivative jumps; Newton on the coupling then converges only linearly."""
    from scipy.interpolate import CubicHermiteSpline  # scipy.interpolate: ~0.25 s to import

    f = CubicHermiteSpline(x_old, y, np.gradient(y, x_old, axis=0), axis=0, extrapolate=outside is None)
    out = f(x_new)
    if outside is not None:
        out = np.where(np.isnan(out), outside, out)
    return out


def hermite_matrix(x_new: np.ndarray, x_old: np.ndarray, outside: float | None = None) -> np.ndarray:
    """The (len(x_new), len(x_old)) weights of :func:`hermite`: A @ y = hermite(x_new, x_old, y)."""
    return hermite(x_new, x_old, np.eye(x_old.size), outside)


def film_load_matrices(el, vertices):
    """(Mz, Mr): load vectors of unit per-reference-plate-area tractions, vertical and radial,
    in hats (linear in r) on the lower-arc film vertices: int phi_j v r dr on the reference
    lower surface (a straight facet's dr is -n_z ds)."""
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

    def per_pressure(self, X, P=None, weight: float | None = None, rows=None) -> np.ndarray:
        """d F / d P at X (dense, a column per plate pressure hat; only the dofs `rows` if
        given).  With `weight`, of the load balanced to it at the plate pressure P (as
        :meth:`follower` applies it), its scale's own derivative included:
        scale M (A - q mz^T A / total), q = A P, total = mz q."""
        rho, c, slope = self._geometry(X[self.ir], X[self.iz])
        A = hermite_matrix(rho, self.rho_n, 0.0) * c[:, None]
        A = np.vstack([A, -slope[:, None] * A])
        if weight is not None:
            q = A @ P
            total = float(self.mz @ q)
            if total > 0.0:
                A = (weight / total) * (A - np.outer(q, self.mz @ A) / total)
        return (self.M if rows is None else self.M[rows]) @ A

    def follower(self, P, weight: float | None = None):
        """The load F(X) of the plate pressure P and its tangent.  With `weight`, F is scaled
        to that vertical total (self-equilibrated against gravity, whatever the transfer's
        error): the top pole's pin then carries nothing, where an unbalanced share of 1e-3 of
        the weight, a point force, distorts the pole's elements to stretches 0.37..1.84 at
        l_H/R = 0.93 (docs/neohookean.md).  The tangent is the balanced load's exact
        derivative: the scale's own (a rank-one term of relative size |1 - scale|) included,
        as a :class:`leidensweep.solid.sparse.RankOne` (so the LU stays sparse)."""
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
            D = (self.M @ sp.csr_matrix(scale * dq)) @ self.S
            if weight is None or not total > 0.0:
                return F, D
            # d scale = -scale (mz . dq S) / total: a rank-one term, kept apart from the band
            return F, RankOne(D, -(scale / total) * (self.M @ q), self.S.T @ (dq.T @ self.mz))
        return f



    @classmethod
    def on(cls, el, keep: np.ndarray, rho_n: np.ndarray, fd_step: float) -> "FilmLoad":
        """The film's load on the film vertices `keep` of the linear sphere `el`'s mesh (the
        finite-strain body on the same mesh numbers its dofs alike), the plate nodes rho_n [R]."""
        verts = el.film_vertices[keep]
        rv = el.film_r[keep]
        Mz, Mr = film_load_matrices(el, verts)
        return cls(rv, 1.0 - np.sqrt(1.0 - rv**2), el.ub.nodal_dofs[0, verts], el.ub.nodal_dofs[1, verts], rho_n,
                   Mz, Mr, el.n, fd_step, np.concatenate([el.ub.nodal_dofs[1], el.ub.facet_dofs[1]]))

    def surface(self, X) -> tuple[np.ndarray, np.ndarray]:
        """(rho, Z): where the film vertices sit at dofs X [R], and their height above the pole."""
        return self.rv + X[self.ir], self.sv + X[self.iz]

    def weight(self, gravity: np.ndarray) -> float:
        """The weight a gravity load vector carries (its vertical total, downward positive)."""
        return -float(np.sum(gravity[self.zdofs]))


def transfer_error(load: FilmLoad, X: np.ndarray, P_plate: np.ndarray, weight: float) -> float:
    """|the film's unscaled vertical load on the FE surface / the weight - 1| at dofs X under
    the plate pressure P_plate [E]: the load transfer's error (TRANSFER_TOL)."""
    return abs(load.transfer(X, P_plate, weight) - 1.0)


def loaded_slope(load: FilmLoad, X: np.ndarray, P: np.ndarray) -> float:
    """The steepest deformed surface |Z'(rho)| inside the plate radius that carries 99 % of the
    film force (P on the plate nodes): lubrication's premise, a near-horizontal surface where
    the film carries the load (NaN with no film force)."""
    rho_n = load.rho_n
    rho_v, z_v = load.surface(X)
    slope_n = np.abs(hermite(rho_n, rho_v, np.gradient(z_v, rho_v)))
    force = np.concatenate([[0.0], np.cumsum(0.5 * (P[1:] * rho_n[1:] + P[:-1] * rho_n[:-1]) * np.diff(rho_n))])
    if not force[-1] > 0:
        return float("nan")
    loaded = rho_n <= rho_n[np.searchsorted(force, 0.99 * force[-1])]
    return float(np.max(slope_n[loaded]))

