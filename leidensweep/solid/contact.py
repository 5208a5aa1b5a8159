"""Dry contact of the unit sphere with rigid plates: validation problems of the solid layer
(docs/neohookean.md).

* :func:`compress_between_plates`: the neo-Hookean sphere squeezed between two frictionless
  plates, by a primal active set on the lower arc's dofs;
* :func:`extended_hertz_plate_force`: the linear sphere's plate force (Hertz plus the
  finite-sphere term), the reference it is compared with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .meshes import hemisphere_mesh
from .neohookean import NeoHookeanBody
from .newton import NewtonReport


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
    from scipy.optimize import brentq  # scipy.optimize only here (~0.2 s to import)

    return float(brentq(lambda f: half_approach(f) - delta, 0.5 * f_hertz, f_hi, xtol=1e-15 * f_hertz, rtol=1e-13))
