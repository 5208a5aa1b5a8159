"""The line-contact scene: an elastic cylinder floating on its side (SM section VIII).

Per unit length: load W = rho_solid g pi R^2 [N/m], plane-strain modulus E' = E/(1 - nu^2).
Hertz line-contact scales (Johnson 1985):  half-width b = sqrt(4 W R / (pi E')),
peak pressure p0 = 2 W / (pi b), height scale delta_c = b^2 / R.  In x~ = x/b, h~ = h/delta_c,
P~ = P/p0 the steady system is (derivation: docs/cylinder.md)

    d/dx (h^3/12 dP/dx) = -Lam / h,
    h = h0 + x^2/2 - (1/pi) int P(x') ln|x - x'| dx'      (the additive constant of 2-D
                                                          elasticity is part of h0),
    int P dx = pi/2  (pi/4 on x >= 0 by symmetry),

with the single parameter  Lam = Pi0 b^2 / (p0 delta_c^4) = pi Pi0 R^4 / (2 W b^5),
the cylinder's elastic Leidenfrost number (same construction as Eq. S13).

Rigid rung (derived here): h = h0 + x^2/2, flux h^3/12 P' = -Lam sqrt(2/h0) atan(x/sqrt(2 h0)),
P(x) = 24 Lam h0^-3 J(atan(x / sqrt(2 h0))) with J(theta) = int_theta^(pi/2) t cos^4 t dt in
closed form, and the force balance gives  h0 = (9 sqrt(2) Lam / 2)^(2/5)  (h ~ Lam^(2/5)).

Hertz rung: P = sqrt(1 - x^2); contact h = Lam^(1/4) g(x) with
g = G^(1/3) (12 sqrt(1 - x^2) / x)^(1/3),  G = [(2/3) 12^(-1/3) B(x^2; 2/3, 5/6)]^(3/4)
(B the incomplete beta function), so h~(0) = (12 Lam)^(1/4); outer dry gap
h_o = [x sqrt(x^2 - 1) - acosh x] / 2.  The neck matching of the SM carries over unchanged
(contact edge h ~ (1-x)^(1/6), outer h ~ (x-1)^(3/2)): width Lam^(3/16), height Lam^(9/32),
pressure Lam^(3/32).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import beta, betainc

from . import exponents
from .hertz import HertzSolution
from ..solution import Solution

FORCE_TARGET = math.pi / 4.0  # int_0^inf P dx in Hertzian units


def h0_rigid(lam):
    return (4.5 * math.sqrt(2.0) * np.asarray(lam, dtype=float)) ** 0.4


def _J(theta):
    """int_theta^(pi/2) t cos^4 t dt."""
    def F(t):
        return (3 * t**2 / 16 + t * np.sin(2 * t) / 4 + np.cos(2 * t) / 8 + t * np.sin(4 * t) / 32
                + np.cos(4 * t) / 128)
    return F(math.pi / 2) - F(theta)


def rigid_pressure(x, lam):
    h0 = float(h0_rigid(lam))
    theta = np.arctan(np.asarray(x, dtype=float) / math.sqrt(2.0 * h0))
    return 24.0 * lam / h0**3 * _J(theta)


def lateral_scale(lam: float) -> float:
    """max(1, sqrt(2 h0_rigid)): contact half-width or rigid film scale (Hertzian units)."""
    return max(1.0, math.sqrt(2.0 * float(h0_rigid(lam))))


def hertz_pressure(x):
    return np.sqrt(np.clip(1.0 - np.asarray(x, dtype=float) ** 2, 0.0, None))


def h_contact(x):
    """g(x) of the module docstring, 0 <= x < 1 (g(0) = 12^(1/4))."""
    x = np.clip(np.asarray(x, dtype=float), 1e-300, 1.0)
    G = (2.0 / 3.0 * 12 ** (-1 / 3) * betainc(2 / 3, 5 / 6, x**2) * beta(2 / 3, 5 / 6)) ** 0.75
    g = G ** (1 / 3) * (12.0 * np.sqrt(np.clip(1 - x**2, 0, None)) / x) ** (1 / 3)
    return np.where(x < 1e-6, 12 ** 0.25, g)


def h_outer(x):
    x = np.maximum(np.asarray(x, dtype=float), 1.0)
    return 0.5 * (x * np.sqrt(x**2 - 1.0) - np.arccosh(x))


def hertz_deflection(x):
    """-(1/pi) int sqrt(1-t^2) ln|x - t| dt (exact), for the operator tests."""
    x = np.abs(np.asarray(x, dtype=float))
    inside = -0.5 * (x**2 - 0.5 - math.log(2.0))
    xo = np.maximum(x, 1.0)
    s = np.sqrt(xo**2 - 1.0)
    outside = -0.5 * (xo**2 - 0.5 - math.log(2.0) - xo * s + np.log(xo + s))
    return np.where(x <= 1.0, inside, outside)


# Neck prefactors measured with the halfspace solver (`scripts/neck_prefactors.py --cylinder`,
# default preset, 11 lambdas over [1e-12, 1e-7], exponent fixed, correction fitted):
# h_neck = 2.135 lam^(9/32), P~(r_neck) = 1.238 lam^(3/32); 1 - r_neck ~ 1.47 lam^(3/16)
# (the offset's approach is slow, as for the sphere).
NECK_H = 2.135
NECK_R = -1.47

class CylinderHertzSolution(HertzSolution):
    """The cylinder's Hertz rung: neck values from the measured Lam^(9/32), Lam^(3/16) laws."""

    @property
    def _neck(self):
        return NECK_H * self.lam ** exponents.NECK, 1.0 + NECK_R * self.lam ** exponents.NECK_OFFSET


def solve_rigid(lam: float, x=None):
    """Rigid rung for the cylinder (closed form)."""
    h0 = float(h0_rigid(lam))
    if x is None:
        a = math.sqrt(2.0 * h0)
        x = a * np.concatenate(([0.0], np.geomspace(1e-3, 30.0, 399)))
    x = np.asarray(x, dtype=float)
    return Solution(lam=lam, r=x, h=h0 + 0.5 * x**2, p=rigid_pressure(x, lam), h0=h0, model="rigid",
                    geometry="cylinder", message="closed form")


def solve_hertz(lam: float, x=None):
    """Hertz rung for the cylinder: contact lam^(1/4) g, outer h_o, neck floor."""
    if x is None:
        x = np.concatenate((np.linspace(0.0, 0.9, 91), 1.0 - np.geomspace(0.1, 1e-6, 200)[1:],
                            1.0 + np.geomspace(1e-6, 5.0, 200)))
    x = np.asarray(x, dtype=float)
    piece = np.where(x < 1.0, lam**0.25 * h_contact(np.minimum(x, 1.0)), h_outer(x))
    h = np.maximum(piece, NECK_H * lam ** exponents.NECK)
    hc = (12.0 * lam) ** 0.25
    sol = CylinderHertzSolution(lam=lam, r=x, h=h, p=hertz_pressure(x), h0=hc - 0.25 - math.log(2) / 2,
                                model="hertz", geometry="cylinder", message="asymptotic (lam -> 0)")
    return sol
