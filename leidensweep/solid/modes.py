"""The free sphere's axisymmetric vibration modes: the generalised eigenproblem
K phi = omega^2 M phi of the linear sphere (solid.linear, the same mixed form, so nothing locks
at nu -> 0.5), and Lamb's (1882) frequency equation for them, solved independently.

Units: R = 1, E = 1, density 1, so omega is in sqrt(E / (rho R^2)); the shear wave speed is
c_s = sqrt(mu) and modes are quoted as omega R / c_s.  The sphere is free: only u_r = 0 on the
axis is held, so the rigid vertical translation is a mode at omega = 0 (the drop's D(t)).

Lamb's spheroidal modes of degree n (surface displacement ~ P_n(cos theta)), with
eta = omega R / c_s and xi = omega R / c_p, are the roots of (n >= 1)

    | (n^2 - n - eta^2/2) j_n(xi) + 2 xi j_{n+1}(xi)    n(n+1) [(n - 1) j_n(eta) - eta j_{n+1}(eta)] |
    | (n - 1) j_n(xi) - xi j_{n+1}(xi)                  (n^2 - 1 - eta^2/2) j_n(eta) + eta j_{n+1}(eta) | = 0,

and for the breathing mode (n = 0) of the first entry alone, (lam_L + 2 mu) xi j_0(xi) =
4 mu j_1(xi) (spherical Bessel functions j_n, scipy.special).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse.linalg as spla
from scipy.special import eval_legendre, spherical_jn

from .material import lame


def _wave_ratio(nu: float) -> float:
    """c_p / c_s = sqrt(2 (1 - nu) / (1 - 2 nu)) (inf at nu = 0.5)."""
    return np.inf if nu >= 0.5 else float(np.sqrt(2.0 * (1.0 - nu) / (1.0 - 2.0 * nu)))


def lamb_determinant(eta, n: int, nu: float):
    """Lamb's frequency function of a free sphere's spheroidal modes of degree n at
    eta = omega R / c_s (zero at a mode; see the module docstring); eta may be an array."""
    xi = eta / _wave_ratio(nu)
    a11 = (n * n - n - eta**2 / 2.0) * spherical_jn(n, xi) + 2.0 * xi * spherical_jn(n + 1, xi)
    if n == 0:
        return a11
    a12 = n * (n + 1) * ((n - 1) * spherical_jn(n, eta) - eta * spherical_jn(n + 1, eta))
    a21 = (n - 1) * spherical_jn(n, xi) - xi * spherical_jn(n + 1, xi)
    a22 = (n * n - 1 - eta**2 / 2.0) * spherical_jn(n, eta) + eta * spherical_jn(n + 1, eta)
    return a11 * a22 - a12 * a21


@lru_cache(maxsize=64)
def lamb_roots(n: int, nu: float, eta_max: float = 12.0, samples: int = 4000) -> tuple[float, ...]:
    """The modes of degree n below eta_max, as omega R / c_s: sign changes of Lamb's function
    on a fine grid, each refined by Brent's method."""
    e = np.linspace(0.05, eta_max, samples)
    f = lamb_determinant(e, n, nu)
    from scipy.optimize import brentq  # scipy.optimize only here (~0.2 s to import)

    return tuple(brentq(lambda x: float(lamb_determinant(x, n, nu)), e[i], e[i + 1], xtol=1e-14)
                 for i in range(samples - 1) if f[i] * f[i + 1] < 0)


@dataclass(frozen=True)
class Mode:
    """One axisymmetric mode: omega R / c_s, its Legendre degree n (of the surface's normal
    displacement) and the share of that degree in it, and its dofs (M-normalised)."""

    eta: float
    degree: int
    purity: float
    vector: np.ndarray


def _degree(el, phi: np.ndarray, n_max: int = 8) -> tuple[int, float]:
    """The Legendre degree that dominates the normal displacement u.x on the sphere's surface
    (projections on P_n(cos theta) with the weight sin theta dtheta), and its share."""
    p = el.mesh.p
    bv = np.unique(el.mesh.facets[:, el.mesh.boundary_facets()])
    arc = bv[np.abs(np.hypot(p[0, bv], p[1, bv]) - 1.0) < 1e-9]
    theta = np.arctan2(p[0, arc], p[1, arc])
    o = np.argsort(theta)
    theta, arc = theta[o], arc[o]
    un = phi[el.ub.nodal_dofs[0, arc]] * p[0, arc] + phi[el.ub.nodal_dofs[1, arc]] * p[1, arc]
    c = np.array([np.trapezoid(un * eval_legendre(n, np.cos(theta)) * np.sin(theta), theta) * (2 * n + 1) / 2
                  for n in range(n_max + 1)])
    power = c**2 / (2 * np.arange(n_max + 1) + 1)   # each degree's share of int un^2 sin
    return int(np.argmax(power)), float(power.max() / max(power.sum(), 1e-300))


def free_modes(el, count: int = 12, shift: float = -0.05) -> list[Mode]:
    """The `count` lowest axisymmetric modes of the free sphere `el` (a solid.linear.
    SphereElasticity on a whole-meridian mesh), the rigid translation (omega = 0) left out,
    by shift-invert Lanczos about omega^2 = shift (below zero: the factorisation of
    K - shift M exists although K is singular; above it, Lanczos converges faster on a band
    of modes, and the set is the lowest only if it reaches down to the rigid translation,
    which is checked: ValueError otherwise).  Only u_r = 0 on the axis is held."""
    mu = lame(el.nu)[0]
    lu = el.factor(-shift, fixed=el.axis_dofs)
    free = lu.free
    K = el.K[free][:, free]
    M = el.M[free][:, free]
    op = spla.LinearOperator(K.shape, matvec=lambda x: lu.lu.solve(np.asarray(x, float)), dtype=float)
    # ARPACK's default start vector is random: the modes then differ at round-off from run to
    # run, and so does every ringing drop (its apexes by 1e-12 m).  A fixed one makes a run
    # reproducible, and each mode's sign is fixed below for the same reason.
    v0 = np.random.default_rng(0).standard_normal(K.shape[0])
    w2, V = spla.eigsh(K, k=count + 1, M=M, sigma=shift, which="LM", OPinv=op, v0=v0)
    if shift > 0 and not np.any(np.abs(w2) < 1e-8 * max(float(np.max(np.abs(w2))), 1.0)):
        raise ValueError(f"the {count + 1} modes nearest omega^2 = {shift:g} miss the rigid translation:"
                         " not the lowest; ask for more or shift lower")
    out = []
    for j in np.argsort(w2):
        if w2[j] < 1e-8:          # the rigid vertical translation
            continue
        phi = np.zeros(el.n)
        phi[free] = V[:, j] * np.sign(V[np.argmax(np.abs(V[:, j])), j])   # its largest entry positive
        n, purity = _degree(el, phi)
        out.append(Mode(float(np.sqrt(w2[j] / mu)), n, purity, phi))
    return out[:count]
