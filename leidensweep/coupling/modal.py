"""The finite sphere's elastodynamics on its film nodes, in modal form with a static
correction (docs/dynamics.md, "The ringing sphere").

The free linear sphere M u'' + C u' + K u = f is split mass-orthogonally into its rigid
vertical translation D (the drop's offset, the position of the undeformed lowest point that
moves with the centre of mass) and its elastic motion.  The elastic motion is the N lowest
axisymmetric free modes (solid.modes, omega_k up to a cutoff) plus the quasi-static response
of all the others (the static correction), so that the slow limit is the quasi-static finite
sphere exactly.  In the drop's Hertzian units (gap in delta_H, r in l_H, pressure in P_H,
time in the film time T):

    h = D + base + A y + G_res p + a,                         (the gap at the film nodes)
    y_k'' + 2 zeta Omega_k y_k' + Omega_k^2 y_k = (B p)_k,    (each kept mode)

with p the load on the underbelly (film and contact pressure), A the modes' vertical
displacement at the film nodes, B = beta A^T diag(w) the modal forces of nodal pressures
(the film's own force weights w, so that the film's power on the sphere is sum w p dh/dt /
target exactly), Omega_k = omega_k T / tau (tau = R sqrt(rho_s / E)) and

    G_res = G_free - A diag(1 / Omega^2) B,

G_free the quasi-static compliance of the free sphere: the corrected finite sphere's
(coupling.condensed, with each FE load mode balanced by its share of the weight, so that the
top pole's pin reacts to nothing) less the shift of the centre of mass that the top-pole
gauge puts in D (from the same FE solves).  Modes and correction share one FE mesh, and the
film ends at 0.5 R: there the residual is positive (a smooth mismatch of either sign, from
two meshes or from the steep flank, let the film pump energy into the sphere), and only the
modes whose static part the compliance holds are kept.  The collocated G_free is not
symmetric in the force pairing diag(w) (4 % in the contact zone; `asymmetry`), nor is the
half-space collocation itself; it is kept as it is, so that the slow limit is the
quasi-static sphere exactly.  The elastic energy 1/2 p.diag(w) G_res p / target is then its
symmetric part; the load's work through the antisymmetric part (about 1 % of the energy of an
impact) is counted apart, as the collocation's work (dynamics.elastic), and the energy balance
closes to the integrator's error (measured in docs/dynamics.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..cache import Cache
from ..errors import ParameterError
from ..mesh import band, neck_width
from ..settings import SolverSettings
from ..solid.linear import SphereElasticity
from ..solid.material import hertzian_factors, lame
from ..solid.modes import free_modes
from ..film import FilmProblem
from ..geometry import SPHERE
from .compliance import Gap, sphere_base
from .condensed import FAST, Correction, CorrectionSpec, corrected_problem, fe_mesh, finite_size_correction

#: the corrected sphere's finite-size correction with balanced load modes (no pin offset),
#: on a mesh that keeps the contact zone's elements through the sphere's inside: the free
#: modes are computed on it too, and every figure of the ringing sphere was measured so
BALANCED = replace(FAST, balanced=True, film_max=0.5, depth_grading=0.0)


@dataclass(frozen=True)
class ModalSpec:
    """The modal sphere's numerical choices (docs/dynamics.md measures each).

    fe: the FE sphere's mesh and load modes (the corrected sphere's, graded to the contact,
    its load modes balanced, the film to 0.5 R); eta_max: modes with omega R / c_s below
    this are kept (the rest are the static correction); max_modes: at most this many;
    per_lH: film nodes per l_H in the uniform core, which reaches `reach` times the largest
    expected contact radius (Hertz at the impact speed)."""

    fe: CorrectionSpec = BALANCED
    eta_max: float = 10.0
    max_modes: int = 40
    per_lH: float = 40.0
    reach: float = 1.4


@dataclass(frozen=True)
class ModalGap(Gap):
    """A finite sphere that rings: the quasi-static gap of its film nodes (problem, G_res as
    the instantaneous compliance) plus the kept modes (see the module docstring).  State:
    the modal amplitudes y and rates v (state_size = 2 N)."""

    A: np.ndarray = field(default=None, repr=False)       # (n, N) modal u_z at the film nodes
    B: np.ndarray = field(default=None, repr=False)       # (N, n) modal force per nodal pressure
    Omega: np.ndarray = field(default=None, repr=False)   # (N,) [1/T]
    eta: np.ndarray = field(default=None, repr=False)     # (N,) omega R / c_s
    degree: np.ndarray = field(default=None, repr=False)  # (N,) each mode's Legendre degree
    G_res: np.ndarray = field(default=None, repr=False)   # (n, n) the static correction
    energy_factor: float = 1.0     # modal energy 1/2 (v^2 + Omega^2 y^2) in units of W delta_H
    asymmetry: float = 0.0         # max |diag(w) G_free - its transpose| / max |diag(w) G_free|
    n_dofs: int = 0

    def __post_init__(self):
        object.__setattr__(self, "G", self.G_res)

    @property
    def modes(self) -> int:
        return int(self.Omega.size)

    def gap(self, P: np.ndarray, h0: float, a: np.ndarray, y: np.ndarray | None = None) -> np.ndarray:
        h = h0 + self.problem.base + self.G_res @ P + a
        return h if y is None else h + self.A @ y

    def quasi_static(self) -> np.ndarray:
        """G_free: the compliance of the slow limit (the modes at their static amplitude)."""
        return self.G_res + self.A @ (self.B / self.Omega[:, None] ** 2)


def contact_reach(rho_c: float, nu: float, material, speed: float) -> float:
    """The Hertz contact radius of an impact at `speed` [m/s], in l_H: a = sqrt(R delta_max),
    delta_max = (15 m v^2 / (16 E* R^(1/2)))^(2/5); at least the float's own (1)."""
    m = material
    E_star = m.E / (1.0 - nu**2)
    mass = 4.0 / 3.0 * math.pi * m.rho_solid * m.R**3
    delta = (15.0 * mass * speed**2 / (16.0 * E_star * math.sqrt(m.R))) ** 0.4
    return max(1.0, math.sqrt(m.R * delta) / (rho_c * m.R))


def film_settings(settings: SolverSettings, reach: float, spec: ModalSpec) -> SolverSettings:
    """The film mesh of a ringing sphere: uniform to `reach` l_H (the neck moves with the
    contact, so no fixed neck refinement), graded beyond."""
    mesh = replace(settings.mesh, n_core=spec.per_lH, core_hertz=reach, core=max(reach, settings.mesh.core),
                   n_neck=max(neck_width(1e-12), 1e-3) * spec.per_lH)
    return replace(settings, mesh=mesh)


@dataclass(frozen=True)
class ModalSphere:
    """One scene's FE sphere (the corrected sphere's mesh, graded to its contact): its
    balanced finite-size correction (coupling.condensed) and its kept free modes on the
    lower surface: the surface vertices' radii [R], each mode's u_z there (M-normalised per
    radian, E = 1, density 1), omega R / c_s and Legendre degree.  Modes and correction come
    from one discretisation, so that the static correction G_free - (the modes' static part)
    is the positive residual of the higher modes (two meshes would leave a smooth mismatch
    of either sign in it, and an unstable film)."""

    correction: Correction
    film_r: np.ndarray
    uz: np.ndarray          # (vertices, N)
    eta: np.ndarray
    degree: np.ndarray
    n_dofs: int

    def sample(self, rho: np.ndarray) -> np.ndarray:
        """Each mode's u_z at radii rho [R] of the lower surface (linear between the FE
        vertices: the kept modes are smooth on the element scale)."""
        return np.stack([np.interp(rho, self.film_r, self.uz[:, k]) for k in range(self.uz.shape[1])], axis=1)


def _build_modal_sphere(lam_band: tuple, rho_c: float, nu: float, spec: ModalSpec) -> ModalSphere:
    fs = spec.fe.fem_spec()
    el = SphereElasticity(fe_mesh(rho_c, lam_band[0], fs), nu, fs.mixed)
    corr = finite_size_correction(lam_band[0], rho_c, nu, spec.fe, el=el)
    # shift-invert about the middle of the kept band; more modes until one lies beyond it
    shift = (0.6 * spec.eta_max) ** 2 * lame(nu)[0]
    count = min(16, spec.max_modes)
    while True:
        try:
            modes = free_modes(el, count, shift=shift)
        except ValueError:      # the band missed the lowest modes: a wider one
            modes = None
        if modes is not None and (modes[-1].eta > spec.eta_max or count >= spec.max_modes):
            break
        if count >= spec.max_modes:
            modes = free_modes(el, count)   # from the bottom (slower, always the lowest)
            break
        count = min(2 * count, spec.max_modes)
    modes = [m for m in modes if m.eta <= spec.eta_max]
    Phi = np.column_stack([m.vector for m in modes])
    return ModalSphere(correction=corr, film_r=el.film_r.copy(), uz=Phi[el.ub.nodal_dofs[1, el.film_vertices]].copy(),
                       eta=np.array([m.eta for m in modes]), degree=np.array([m.degree for m in modes]), n_dofs=el.n)


#: modal spheres by (lambda band, l_H/R, nu, spec): a sweep at fixed l_H/R builds one per band
MODAL_SPHERES = Cache("modal spheres", 4)


def modal_sphere(lam: float, rho_c: float, nu: float, spec: ModalSpec, band_decades: float) -> ModalSphere:
    """The (cached) FE sphere of a scene (see :class:`ModalSphere`)."""
    lam_band = band(lam, band_decades)
    return MODAL_SPHERES.get((lam_band, float(rho_c), float(nu), spec),
                             lambda: _build_modal_sphere(lam_band, float(rho_c), float(nu), spec))


def modal_gap(lam: float, rho_c: float, nu: float, material, T: float, settings: SolverSettings,
              zeta: float = 0.0, spec: ModalSpec = ModalSpec()) -> ModalGap:
    """The ringing finite sphere for a scene (lambda, l_H/R, nu, the material for the time
    scales, the film time T [s]) on the film mesh of `settings` (see :func:`film_settings`)."""
    if not math.isfinite(zeta) or zeta < 0:
        raise ParameterError("damping", zeta, "a modal damping ratio 0 <= zeta < 1")
    ms = modal_sphere(lam, rho_c, nu, spec, settings.mesh.band_decades)
    full, corr = corrected_problem(lam, rho_c, nu, settings, corr=ms.correction, spec=spec.fe)
    sphere = sphere_base(full.r, rho_c)
    prob = FilmProblem(full.r, full.G, sphere, SPHERE)            # G: each hat balanced by its share
    f = hertzian_factors(rho_c, nu)
    A = ms.sample(prob.r * rho_c)                                 # (n, N): R per unit q
    tau = material.R * math.sqrt(material.rho_solid / material.E)
    Omega = ms.eta * math.sqrt(lame(nu)[0]) * T / tau            # omega_k = eta_k c_s / R, in 1/T
    # y = q / (delta_H / R); B from the film's force weights: y'' = (T/tau)^2 (P_H/E) rho_c^2 / dH w a p
    beta = (T / tau) ** 2 * f["PH"] * rho_c**2 / f["deltaH"]
    w = prob.w
    B = beta * (A * w[:, None]).T
    # the slow limit: the corrected sphere less its gauge's shift of the centre of mass (per
    # unit load, from the same FE sphere; smooth in r: interpolated between its load modes)
    G_free = prob.G - (np.interp(prob.r, corr.r_mode, corr.shift) * w)[None, :]
    WG = w[:, None] * G_free
    asym = float(np.max(np.abs(WG - WG.T)) / np.max(np.abs(WG)))
    # keep the modes whose static part the compliance holds: a mode finer than the FE mesh
    # resolves (on the film) can exceed it, and a negative residual lets the film pump energy
    # into the sphere (measured: eta_max 20, 52 modes, blew up in 187 steps)
    N = Omega.size
    while True:
        G_res = G_free - A[:, :N] @ (B[:N] / Omega[:N, None] ** 2)
        S = w[:, None] * G_res
        ev = np.linalg.eigvalsh(0.5 * (S + S.T))
        if ev[0] >= -1e-9 * ev[-1] or N == 1:
            break
        N -= 1
    return ModalGap(problem=prob, sag=np.zeros(prob.n), state_size=2 * N, A=A[:, :N].copy(), B=B[:N].copy(),
                    Omega=Omega[:N].copy(), eta=ms.eta[:N].copy(), degree=ms.degree[:N].copy(), G_res=G_res,
                    energy_factor=1.0 / (prob.target * beta), asymmetry=asym, n_dofs=ms.n_dofs)
