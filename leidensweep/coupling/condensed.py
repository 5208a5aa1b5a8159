"""The linear finite sphere's compliance on its film, condensed (docs/fem.md).

Elasticity is linear, so the displacement and solid-pressure unknowns are eliminated exactly
(static condensation): one sparse LU of the stiffness matrix and one solve per film-pressure
basis function give the sphere's *surface compliance* G_fem (the vertical displacement of the
film nodes per unit nodal pressure) and the gravity sag u_g.  The steady problem is then the
half-space system with G replaced by G_fem and the parabola by the exact sphere
s(r) = R - sqrt(R^2 - r^2) + u_g, in Hertzian units (:class:`FemProblem`, the reference path).

The corrected path (the default) keeps the half-space kernel on the half-space mesh and adds
the smooth finite-size correction dK = (sphere - half-space kernel) from a coarse FE mesh
(:func:`finite_size_correction`, cached per lambda band by :func:`correction_for`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .. import kernels
from ..cache import Cache
from ..film import FilmProblem
from ..geometry import SPHERE
from ..kernels import check_deadline
from ..mesh import band, make_mesh, neck_width
from ..settings import SolverSettings
from ..solid.linear import FemField, SphereElasticity
from ..solid.material import hertzian_factors
from ..solid.meshes import MeridianSpec, sphere_mesh
from ..solution import Solution


@dataclass(frozen=True)
class FemSolution(Solution):
    """A finite-sphere result: a :class:`Solution` plus the displacement field of the whole sphere."""

    field: Optional[FemField] = None


@dataclass(frozen=True)
class FemSpec:
    """FE mesh family: sizes in units of the contact radius rho_c = l_H / R (see sphere_mesh)."""

    n_contact: float = 16.0   # elements per contact radius in the contact zone
    n_neck: float = 10.0      # elements per neck width (lam^(3/16) rho_c) at the neck
    grading: float = 0.25     # growth of the element size with distance
    film_max: float = 0.9     # the film is truncated at r = film_max R (P = 0 there)
    mixed: bool = True        # Taylor-Hood u-p (required at nu = 0.5)
    neck: bool = True         # refine the FE mesh at the neck (the direct path needs it)
    depth_grading: float = 0.0  # growth of the element size with depth below the surface

    def meridian(self) -> MeridianSpec:
        return MeridianSpec(n_contact=self.n_contact, n_neck=self.n_neck, grading=self.grading, neck=self.neck,
                            depth_grading=self.depth_grading)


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
    balanced: bool = False    # each load mode balanced by its share of the weight (see finite_size_correction)
    depth_grading: float = 0.25  # the FE elements grow with depth below the surface (sphere_mesh)

    def fem_spec(self) -> FemSpec:
        return FemSpec(n_contact=self.n_contact, n_neck=max(self.n_neck, 1e-9), grading=self.grading,
                       film_max=self.film_max, mixed=self.mixed, neck=self.n_neck > 0,
                       depth_grading=self.depth_grading)


FAST = CorrectionSpec()


def fe_mesh(rho_c: float, lam: float, spec: FemSpec, deadline: float | None = None):
    """The sphere's FE mesh for a contact of radius rho_c [R], refined at the rim to the
    film's neck width at lambda (Eq. S30: lambda^(3/16) l_H)."""
    return sphere_mesh(rho_c, neck_width(lam) * rho_c, spec.meridian(),
                       lambda: check_deadline(deadline, "meshing the sphere"))


class FemProblem:
    """The steady film problem on the finite sphere, in Hertzian units (see module docstring):
    a :class:`leidensweep.film.FilmProblem` whose compliance is the sphere's surface
    compliance and whose undeformed gap is the exact sphere plus its gravity sag."""

    def __init__(self, lam: float, rho_c: float, nu: float, spec: FemSpec = FemSpec(),
                 deadline: float | None = None):
        t0 = time.perf_counter()
        self.mesh = fe_mesh(rho_c, lam, spec, deadline)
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

    def field(self, P: np.ndarray) -> FemField:
        """The displacement field of the unit sphere under film pressure P~ (plain arrays)."""
        return self.el.field(self.displacement(P), self.rho_c, self.nu)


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
    shift: np.ndarray | None = None  # balanced modes: the centre of mass's shift per unit load int phi r' dr'

    def matrix(self, r: np.ndarray, w: np.ndarray) -> np.ndarray:
        """The correction to the compliance of hats on nodes r (force weights w)."""
        from scipy.interpolate import RegularGridInterpolator  # scipy.interpolate: ~0.25 s to import

        f = RegularGridInterpolator((self.r_target, self.r_mode), self.dK, bounds_error=False, fill_value=None)
        R, Rp = np.meshgrid(np.minimum(r, self.r_target[-1]), np.minimum(r, self.r_mode[-1]), indexing="ij")
        return f((R, Rp)) * w[None, :]


def finite_size_correction(lam: float, rho_c: float, nu: float, spec: CorrectionSpec = FAST,
                           deadline: float | None = None, el: SphereElasticity | None = None) -> Correction:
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

    spec.balanced: each mode is balanced by its share of the weight (the elastic load of a
    free sphere decelerated by its film), so that dK carries no top-pole reaction: the
    ringing sphere's compliance (coupling.modal), whose force-pairing symmetry the pin's
    large offset, interpolated, would spoil.
    """
    t0 = time.perf_counter()
    fs = spec.fem_spec()
    if el is None:   # (el: this scene's FE sphere, built by the caller, who uses it further)
        el = SphereElasticity(fe_mesh(rho_c, lam, fs, deadline), nu, fs.mixed, deadline)
    keep = el.film_r <= fs.film_max
    rv = el.film_r[keep]
    modes = np.unique(np.r_[np.arange(0, rv.size, spec.stride), rv.size - 1])
    f = hertzian_factors(rho_c, nu)
    F = np.column_stack([el.traction_loads(rv[modes]), el.gravity_load(f["grav"])])
    X = el.solve(F)
    shift = None
    if spec.balanced:
        # each mode with its share of the weight (by the load's own total) as a body force: the
        # top pole's pin then reacts to nothing, and its large, mesh-dependent offset, which
        # cancels only between columns, leaves dK (interpolated, it would spoil the symmetry);
        # and the shift of the centre of mass that the top-pole gauge gives each mode
        ez = el.translation
        Fz = ez @ F
        X[:, :-1] -= np.outer(X[:, -1], Fz[:-1] / Fz[-1])
        Mz = el.M @ ez
        shift = (Mz @ X[:, :-1]) / float(Mz @ ez) * (f["PH"] / f["deltaH"])
    U = el.uz_film(X)[keep]
    ug = U[:, -1] / f["deltaH"]

    r_t = rv / rho_c
    G_fem = U[:, :-1] * (f["PH"] / f["deltaH"])        # Hertzian units, modes as columns
    w = kernels.force_weights(r_t[modes])
    Phi = np.zeros((rv.size, modes.size))               # mode hats sampled at the vertices
    for k in range(modes.size):
        e = np.zeros(modes.size)
        e[k] = 1.0
        Phi[:, k] = np.interp(rv, rv[modes], e)
    G_hs = kernels.deflection_matrix_uncached(r_t) @ Phi
    dK = (G_fem - G_hs) / w[None, :]
    if shift is not None:
        shift = shift / w
    return Correction(r_target=r_t, r_mode=r_t[modes], dK=dK, ug=ug, r_max=float(r_t[-1]),
                      build_time_s=time.perf_counter() - t0, n_dofs=el.K.shape[0], shift=shift)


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
