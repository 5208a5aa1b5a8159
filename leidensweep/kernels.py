"""Discrete operators of the axisymmetric half-space problem (Eq. S9 / S12), in Hertzian units.

Owns:

* :func:`deflection_matrix_uncached` -- the elastic deflection operator of Eq. S12,
  u(r) = (8/pi^2) int P(r') r'/(r + r') K(m) dr',  m = 4 r r' / (r + r')^2,
  for a pressure that is piecewise linear on the radial mesh, evaluated at the nodes.
  K has a logarithmic singularity at r' = r (K ~ ln 4 - ln(1-m)/2); elements that touch the
  collocation node are integrated after the substitution xi = s^q, which turns the
  integrand's ln|r - r'| into s^(q-1) ln s and restores Gauss-Legendre's fast convergence.
  K is evaluated through ``scipy.special.ellipkm1(1 - m)`` with 1 - m = ((r - r')/(r + r'))^2
  formed directly, so no digits are lost next to the singularity.
* :func:`force_weights` -- exact weights w with  int r P dr = w . P  for piecewise-linear P.
* :class:`Reynolds` -- the finite-volume (conservative) discretisation of
  (1/r) d/dr (r h^3/12 dP/dr) = -lambda/h  on vertex-centred control volumes, with its
  derivatives with respect to P and h (used to build the exact Newton Jacobian).

Operators are cached per mesh (:func:`cached_operator`, keyed by the node coordinates), so
a sweep that reuses a mesh pays the O(N^2) construction once.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.special import ellipkm1, roots_legendre

from .cache import Cache

_C = 8.0 / np.pi**2  # prefactor of the non-dimensional deflection integral (Eq. S12)

# Quadrature rules on [0, 1]
_XG, _WG = roots_legendre(8)
_XG = 0.5 * (_XG + 1.0)
_WG = 0.5 * _WG
_XS, _WS = roots_legendre(16)
_XS = 0.5 * (_XS + 1.0)
_WS = 0.5 * _WS
_Q = 5  # power of the singular substitution xi = s^q


def kernel(r, rp, diff=None):
    """(8/pi^2) r'/(r + r') K(m), m = 4 r r'/(r + r')^2 (broadcasting, r' > 0).

    diff = r - r' when the caller knows it more accurately than the subtraction (next to
    the singularity r' lies within a few ulps of r and r - r' would round to zero).
    """
    s = r + rp
    d = (r - rp) if diff is None else diff
    p = (d / s) ** 2  # 1 - m, formed without cancellation
    return _C * (rp / s) * ellipkm1(p)


def _element_integrals(ri, a, L, xi, wi):
    """Integrals of the two hat functions of elements [a, a+L] against the kernel at ri.

    Shapes broadcast: ri (n,1,1), a/L (1,E,1), xi/wi (1,1,g) or (n,E,g).  Returns the
    contributions (left node, right node), each of shape (n, E).
    """
    rp = a + L * xi
    k = kernel(ri, rp) * wi * L
    return np.sum(k * (1.0 - xi), axis=-1), np.sum(k * xi, axis=-1)


class DeadlineExceeded(Exception):
    """An operator build ran past the solve's wall-time cap (``max_time_s``)."""


def check_deadline(deadline: float | None, what: str) -> None:
    """Raise DeadlineExceeded when the wall-time cap `deadline` (perf_counter) has passed,
    between the stages of a build that cannot be interrupted inside."""
    if deadline is not None and time.perf_counter() > deadline:
        raise DeadlineExceeded(f"stopped while {what}")


def deflection_matrix_uncached(r: np.ndarray, chunk: int = 64, deadline: float | None = None) -> np.ndarray:
    """Matrix G (N x N) with u_i = sum_j G_ij P_j for P piecewise linear on nodes r.

    Regular element/node pairs use 8-point Gauss-Legendre (the nearest log singularity is
    at least one element away on a smoothly graded mesh); the two elements touching node i
    use the singular substitution with 16 points.  Vectorised over chunks of target nodes.
    """
    r = np.asarray(r, dtype=float)
    n = r.size
    a = r[:-1]
    L = np.diff(r)
    E = a.size
    G = np.zeros((n, n))
    xg = _XG[None, None, :]
    wg = _WG[None, None, :]
    for start in range(0, n, chunk):
        if deadline is not None and time.perf_counter() > deadline:
            raise DeadlineExceeded(f"building the {n}-node deflection operator")
        idx = np.arange(start, min(n, start + chunk))
        ri = r[idx][:, None, None]
        left, right = _element_integrals(ri, a[None, :, None], L[None, :, None], xg, wg)
        # Overwrite the singular pairs: element idx-1 (node at its right end) and element
        # idx (node at its left end).
        for which, e_of in (("right_end", idx - 1), ("left_end", idx)):
            ok = (e_of >= 0) & (e_of < E)
            rows = np.nonzero(ok)[0]
            e = e_of[ok]
            s = _XS[None, :]
            ws = _WS[None, :] * _Q * s ** (_Q - 1)
            xi = s**_Q if which == "left_end" else 1.0 - s**_Q
            rp = a[e][:, None] + L[e][:, None] * xi
            # the distance to the node, exactly: L s^q (r' is within ulps of r for small s)
            d = L[e][:, None] * s**_Q * (-1.0 if which == "left_end" else 1.0)
            k = kernel(r[idx[rows]][:, None], rp, d) * ws * L[e][:, None]
            left[rows, e] = np.sum(k * (1.0 - xi), axis=-1)
            right[rows, e] = np.sum(k * xi, axis=-1)
        G[idx, :-1] += left
        G[idx, 1:] += right
    return G


def force_weights(r: np.ndarray) -> np.ndarray:
    """Weights w such that int_0^r_N r P dr = w . P exactly for piecewise-linear P."""
    r = np.asarray(r, dtype=float)
    a, b = r[:-1], r[1:]
    L = b - a
    w = np.zeros_like(r)
    # int_a^b r (b - r)/L dr and int_a^b r (r - a)/L dr
    w[:-1] += L * (2 * a + b) / 6.0
    w[1:] += L * (a + 2 * b) / 6.0
    return w


def _key(r: np.ndarray) -> str:
    return hashlib.sha1(np.ascontiguousarray(r, dtype=float).tobytes()).hexdigest()


#: deflection operators by (operator name, mesh digest): the last few meshes of a sweep
OPERATORS = Cache("operators", 8)


def cached_operator(name: str, r: np.ndarray, build) -> np.ndarray:
    """The operator `name` on mesh r, from the LRU cache over the last few meshes, else
    `build()` (then cached).  The returned array is shared and read-only.  Each geometry
    (:mod:`leidensweep.geometry`) caches its deflection operator here under its own name.
    """
    return OPERATORS.get((name, _key(r)), build)


def clear_cache() -> None:
    OPERATORS.clear()


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Reynolds:
    """Vertex-centred finite volumes for (1/r)(r h^3/12 P')' = -lam/h on nodes r_0 = 0..r_N
    (planar = True: the line contact's (h^3/12 P')' = -lam/h, r read as x, the r-weights
    below replaced by 1).

    Control volume i spans [r_{i-1/2}, r_{i+1/2}] (face midpoints, r_{-1/2} = 0).  With
    face flux  q_{i+1/2} = r_{i+1/2} (h_i^3 + h_{i+1}^3)/24 (P_{i+1} - P_i)/(r_{i+1} - r_i)
    the balance of volume i is  D_i = q_{i+1/2} - q_{i-1/2} = -lam A_i / h_i,
    A_i = (r_{i+1/2}^2 - r_{i-1/2}^2)/2.  The discrete fluxes telescope, so the scheme
    conserves vapour mass exactly: the outflow through the last face equals the summed
    sources.  P_N = 0 closes the system at the truncation radius.

    The residual used by the solver is  R_i = h_i D_i / (lam A_i) + 1  (i < N): multiplied
    by h_i to remove the pole at h = 0 and divided by the source so every row is O(1).
    """

    r: np.ndarray
    planar: bool = False

    # the mesh's own arrays, computed once (a time step evaluates the residual many times);
    # read-only, as the mesh is
    @cached_property
    def faces(self) -> np.ndarray:
        return _frozen(0.5 * (self.r[:-1] + self.r[1:]))

    @cached_property
    def coef(self) -> np.ndarray:
        """r_{i+1/2} / (24 (r_{i+1} - r_i)), so q = coef (h_i^3 + h_{i+1}^3)(P_{i+1} - P_i)."""
        w = 1.0 if self.planar else self.faces
        return _frozen(w / (24.0 * np.diff(self.r)))

    @cached_property
    def area(self) -> np.ndarray:
        f = self.faces
        lo = np.concatenate(([0.0], f))
        hi = np.concatenate((f, [self.r[-1]]))
        return _frozen((hi - lo) if self.planar else 0.5 * (hi**2 - lo**2))

    def fluxes(self, h, P):
        """Face fluxes q_{i+1/2}, i = 0..N-1 (positive inward; the vapour flows outward)."""
        h3 = h**3
        return self.coef * (h3[:-1] + h3[1:]) * np.diff(P)

    def divergence(self, h, P):
        q = self.fluxes(h, P)
        return np.concatenate((q, [0.0])) - np.concatenate(([0.0], q))

    def residual(self, h, P, lam):
        """R_i = h_i D_i/(lam A_i) + 1 for i = 0..N-1 (the last node carries P_N = 0)."""
        D = self.divergence(h, P)[:-1]
        return h[:-1] * D / (lam * self.area[:-1]) + 1.0

    def derivatives(self, h, P, lam):
        """Tridiagonal derivatives of R (rows i = 0..N-1).

        Returns (dP, dh), each a tuple (lower, diag, upper) of length-N arrays: the
        dependence of R_i on X_{i-1}, X_i, X_{i+1} (lower[0] is unused and zero).
        """
        m = self.r.size - 1
        c = self.coef
        h2 = h**2
        dPf = np.diff(P)
        cf = c * (h2 * h)[:-1] + c * (h2 * h)[1:]  # conductance of face i+1/2, i = 0..m-1
        scale = h[:m] / (lam * self.area[:m])
        zero = np.zeros(1)
        cf_lo = np.concatenate((zero, cf[:-1]))  # face i-1/2 (none for i = 0)
        dP = (scale * cf_lo, -scale * (cf + cf_lo), scale * cf)
        g = 3.0 * c * dPf  # dq_f / d(h^3) times 3
        g_lo = np.concatenate((zero, g[:-1]))
        h2_lo = np.concatenate((zero, h2[: m - 1]))
        D = cf * dPf - np.concatenate((zero, (cf * dPf)[:-1]))
        dh = (
            -scale * g_lo * h2_lo,
            scale * (g - g_lo) * h2[:m] + D / (lam * self.area[:m]),
            scale * g * h2[1:],
        )
        return dP, dh


# -- the line contact (cylinder) -----------------------------------------------------------
def _xlog_antiderivatives(t):
    """A0 = int ln|t| dt = t ln|t| - t,  A1 = int t ln|t| dt = t^2 ln|t|/2 - t^2/4 (0 at t=0)."""
    at = np.abs(t)
    lt = np.log(np.where(at > 0, at, 1.0))
    return np.where(at > 0, t * lt, 0.0) - t, np.where(at > 0, 0.5 * t * t * lt, 0.0) - 0.25 * t * t


def line_deflection_matrix_uncached(x: np.ndarray) -> np.ndarray:
    """G with u_i = sum_j G_ij P_j, u(x) = -(1/pi) int_0^inf P(x') [ln|x - x'| + ln(x + x')] dx'
    for P piecewise linear on nodes 0 = x_0 < ... (the even extension to x < 0).

    The element integrals of linear functions against ln|.| are done exactly with the
    antiderivatives t ln|t| - t and t^2 ln|t|/2 - t^2/4: no quadrature at all.
    """
    x = np.asarray(x, dtype=float)
    a, b = x[:-1], x[1:]
    L = b - a
    G = np.zeros((x.size, x.size))
    xi = x[:, None]
    # t = x' + s x: s = -1 gives ln|x' - x|, s = +1 the image term ln(x' + x); x' = t - s x.
    for s in (-1.0, 1.0):
        A0a, A1a = _xlog_antiderivatives(a[None, :] + s * xi)
        A0b, A1b = _xlog_antiderivatives(b[None, :] + s * xi)
        I0 = A0b - A0a                   # int ln|t| over the element
        Ix = (A1b - A1a) - s * xi * I0   # int x' ln|t|
        G[:, :-1] += (b[None, :] * I0 - Ix) / L[None, :]  # hat of the element's left node
        G[:, 1:] += (Ix - a[None, :] * I0) / L[None, :]   # hat of its right node
    return -G / np.pi


def line_force_weights(x: np.ndarray) -> np.ndarray:
    """Weights w with int_0^x_N P dx = w . P exactly for piecewise-linear P (trapezoid)."""
    x = np.asarray(x, dtype=float)
    L = np.diff(x)
    w = np.zeros_like(x)
    w[:-1] += 0.5 * L
    w[1:] += 0.5 * L
    return w
