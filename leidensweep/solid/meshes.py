"""Meshes of the unit sphere's meridian (r >= 0; lengths in R) and the named parts of their
boundary (:class:`Surface`: the film's lower arc, the axis, the poles).

* :func:`sphere_mesh`: the whole meridian (a half disk), graded towards the bottom pole, and
  optionally refined at a rim of contact of given width (the film's neck);
* :func:`hemisphere_mesh`: its lower half (a quarter disk), for the plate-contact checks;
* :func:`refine_meridian`: the size-driven refinement both use, arc vertices snapped back on
  the circle each round.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import Delaunay
from skfem import MeshTri

#: the largest element, in units of R (the far side of the sphere carries no load to resolve)
MAX_SIZE = 0.2


def refine_meridian(m, target, check=None, max_rounds: int = 80):
    """Refine a meridian mesh of the unit sphere (r >= 0) until every element is no larger
    than target(centroids), snapping the new vertices on the arc (r > 0, |x| > 1/2, not on a
    hemisphere's flat side z = 0) back onto the circle each round."""
    for _ in range(max_rounds):
        if check is not None:
            check()
        c = m.p[:, m.t].mean(axis=1)
        size = np.max([np.linalg.norm(m.p[:, m.t[i]] - m.p[:, m.t[(i + 1) % 3]], axis=0) for i in range(3)], axis=0)
        mark = np.nonzero(size > target(c))[0]
        if mark.size == 0:
            break
        m = m.refined(mark)
        p = m.p.copy()
        bv = np.unique(m.facets[:, m.boundary_facets()])
        on_equator = (np.abs(p[1, bv]) < 1e-12) & (p[0, bv] < 1.0 - 1e-12)  # a hemisphere's flat side
        arc = bv[(p[0, bv] > 1e-12) & (np.hypot(p[0, bv], p[1, bv]) > 0.5) & ~on_equator]
        p[:, arc] /= np.hypot(p[0, arc], p[1, arc])
        m = MeshTri(p, m.t)
    return m


@dataclass(frozen=True)
class MeridianSpec:
    """Element sizes of :func:`sphere_mesh`, in units of the contact radius rho_c."""

    n_contact: float = 16.0   # elements per contact radius in the contact zone
    n_neck: float = 10.0      # elements per neck width at the rim of contact
    grading: float = 0.25     # growth of the element size with distance
    neck: bool = True         # refine at the rim at all
    depth_grading: float = 0.0  # growth of the element size with depth below the surface


def _seed(angles: np.ndarray, extra: list) -> MeshTri:
    pts = np.vstack([[0.0, 0.0], np.c_[np.cos(angles), np.sin(angles)], extra])
    return MeshTri(pts.T.copy(), Delaunay(pts).simplices.T.copy())


def sphere_mesh(rho_c: float, d_neck: float, spec: MeridianSpec = MeridianSpec(), check=None):
    """Half-disk (r >= 0, unit radius, centre at the origin) refined towards the bottom pole.

    Target size: the smallest of  rho_c / n_contact + grading * max(d - 1.5 rho_c, 0)
    + depth_grading * max(depth - rho_c / 2, 0)  (d the distance to the bottom pole, depth the
    distance below the sphere's surface) and, near the rim of contact, d_neck / n_neck + grading
    * |distance to the rim point (rho_c, -sqrt(1 - rho_c^2))|, capped at MAX_SIZE.  d_neck is
    the width to resolve at the rim [R] (no rim refinement when it is half rho_c or more).
    check(): called each round (a wall-time cap).

    depth_grading: a surface compliance is made in a layer about a contact radius deep, so
    the contact zone's fine elements need not fill the sphere's inside below it (measured on
    the corrected sphere at 0.25: 40 % fewer dofs, its errors unchanged, docs/fem.md).
    """
    m = _seed(np.linspace(-np.pi / 2, np.pi / 2, 13), [[0.0, -0.5], [0.0, 0.5]])
    rim = np.array([rho_c, -np.sqrt(max(1.0 - rho_c**2, 0.0))])

    def target(c):
        d = np.hypot(c[0], c[1] + 1.0)
        t = rho_c / spec.n_contact + spec.grading * np.maximum(d - 1.5 * rho_c, 0.0)
        if spec.depth_grading > 0.0:
            t = t + spec.depth_grading * np.maximum(1.0 - np.hypot(c[0], c[1]) - 0.5 * rho_c, 0.0)
        if spec.neck and d_neck < 0.5 * rho_c:
            dr = np.hypot(c[0] - rim[0], c[1] - rim[1])
            t = np.minimum(t, d_neck / spec.n_neck + spec.grading * np.maximum(dr - 2 * d_neck, 0.0))
        return np.minimum(t, MAX_SIZE)

    return refine_meridian(m, target, check, max_rounds=60)


def uniform_sphere_mesh(size: float = 0.1):
    """The whole meridian (a half disk), every element no larger than `size` [R]: the free
    sphere's vibration, which has no contact to resolve."""
    m = _seed(np.linspace(-np.pi / 2, np.pi / 2, 13), [[0.0, -0.5], [0.0, 0.5]])
    return refine_meridian(m, lambda c: np.full(c.shape[1], size), max_rounds=60)


def hemisphere_mesh(rho_c: float, n_contact: float = 12.0, grading: float = 0.25, max_size: float = MAX_SIZE):
    """The lower half of the unit sphere's meridian (r >= 0, z <= 0: a quarter disk), graded
    towards the bottom pole: element size rho_c / n_contact within 1.5 rho_c of it, growing
    by `grading` per unit distance beyond.  Arc vertices are snapped to the circle."""
    m = _seed(np.linspace(-np.pi / 2, 0.0, 9), [[0.0, -0.5], [0.5, 0.0]])
    return refine_meridian(m, lambda c: np.minimum(rho_c / n_contact + grading
                                                   * np.maximum(np.hypot(c[0], c[1] + 1.0) - 1.5 * rho_c, 0.0),
                                                   max_size))


@dataclass(frozen=True)
class Surface:
    """The named boundary parts of a whole-sphere meridian mesh (vertex indices, facets).

    film_vertices: the lower arc's vertices sorted by r (where a film acts); film_facets: the
    lower arc's boundary facets; axis_facets: the facets on r = 0; top, bottom: the pole
    vertices."""

    film_vertices: np.ndarray
    film_r: np.ndarray
    film_facets: np.ndarray
    axis_facets: np.ndarray
    top: int
    bottom: int

    @classmethod
    def of(cls, mesh) -> "Surface":
        p = mesh.p
        bv = np.unique(mesh.facets[:, mesh.boundary_facets()])
        low = bv[(p[1, bv] < 0) & (np.abs(np.hypot(p[0, bv], p[1, bv]) - 1.0) < 1e-9)]
        film = low[np.argsort(p[0, low])]
        facets = mesh.facets_satisfying(lambda x: (x[1] < 1e-12) & (np.hypot(x[0], x[1]) > 0.5) & (x[0] > 0),
                                        boundaries_only=True)
        axis = mesh.facets_satisfying(lambda x: np.abs(x[0]) < 1e-12, boundaries_only=True)
        return cls(film_vertices=film, film_r=p[0, film], film_facets=facets, axis_facets=axis,
                   top=int(np.argmin(np.hypot(p[0], p[1] - 1.0))),
                   bottom=int(np.argmin(np.hypot(p[0], p[1] + 1.0))))
