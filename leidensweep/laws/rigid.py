"""`rigid` rung: the undeformed parabola h~ = h0 + r~^2/2 floating on its vapour film.

Closed form (Hertzian units, no deflection term in Eq. S12).  With h = h0 + r^2/2 the
vapour flux through radius r is  r h^3/12 P' = -lam int_0^r r'/h dr' = -lam ln(h/h0),
and since dh = r dr,

    P(r) = (6 lam / h0^3) f(h/h0),   f(y) = int_y^inf ln x / ((x - 1) x^3) dx.

Partial fractions, 1/((x-1)x^3) = 1/(x-1) - 1/x - 1/x^2 - 1/x^3, give
f(y) = pi^2/6 - Phi(y) with Phi(x) = -Li2(1 - x) - ln^2 x / 2 + (ln x + 1)/x
+ (2 ln x + 1)/(4 x^2)  (Li2(1 - x) = scipy.special.spence(x)); for y > 3 the convergent
series f(y) = sum_{k>=4} y^(1-k) [ln y/(k-1) + 1/(k-1)^2] avoids the cancellation.
Force balance int r P dr = int_{h0}^inf P dh = (6 lam/h0^2) int_1^inf ln x/x^3 dx
= 3 lam / (2 h0^2) = 1/3  gives

    h0 = 3 sqrt(lam / 2),   h~(0) = h0  (the rigid law h ~ lam^(1/2), i.e. R^(-1/2)).

Valid for lam >> 1, where the film pressure is too weak to deform the solid.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import spence

from ..solution import Solution

_PI2_6 = math.pi**2 / 6.0


def f_tail(y: np.ndarray) -> np.ndarray:
    """f(y) = int_y^inf ln x/((x-1) x^3) dx for y >= 1 (see module docstring)."""
    y = np.asarray(y, dtype=float)
    out = np.empty_like(y)
    lo = y <= 3.0
    x = y[lo]
    lx = np.log(x)
    phi = -spence(x) - 0.5 * lx**2 + (lx + 1.0) / x + (2.0 * lx + 1.0) / (4.0 * x**2)
    out[lo] = _PI2_6 - phi
    x = y[~lo]
    if x.size:
        lx = np.log(x)
        k = np.arange(4, 64)[:, None]
        out[~lo] = np.sum(x ** (1.0 - k) * (lx / (k - 1.0) + 1.0 / (k - 1.0) ** 2), axis=0)
    return out


def h0_rigid(lam: float) -> float:
    """h0 = 3 sqrt(lam/2): the rigid sphere's film thickness at the centre."""
    return float(h0_rigid_array(lam))


def h0_rigid_array(lam: np.ndarray) -> np.ndarray:
    """Vectorised h0_rigid."""
    return 3.0 * np.sqrt(np.asarray(lam, dtype=float) / 2.0)


def pressure(r: np.ndarray, lam: float) -> np.ndarray:
    """Closed-form rigid pressure P~(r~)."""
    h0 = h0_rigid(lam)
    return 6.0 * lam / h0**3 * f_tail(1.0 + np.asarray(r) ** 2 / (2.0 * h0))


def solve_rigid(lam: float, r: np.ndarray | None = None) -> Solution:
    """The rigid rung on nodes r (default: 400 nodes out to 30 lateral scales)."""
    h0 = h0_rigid(lam)
    if r is None:
        a = math.sqrt(2.0 * h0)
        r = a * np.concatenate(([0.0], np.geomspace(1e-3, 30.0, 399)))
    r = np.asarray(r, dtype=float)
    return Solution(
        lam=lam, r=r, h=h0 + 0.5 * r**2, p=pressure(r, lam), h0=h0, model="rigid",
        message="closed form",
    )
