"""The theory exponents, defined once (docs/physics.md), and the chain rule that carries a
law in lambda to a dimensional axis.

Non-dimensional laws (Hertzian units), per (quantity, regime): contact h~(0) ~ lambda^(1/4),
neck h~_min ~ lambda^(9/32), neck offset |r~_neck - 1| ~ lambda^(3/16), neck pressure
~ lambda^(3/32) (Eq. S30); rigid h~ ~ lambda^(1/2) (the sphere; the cylinder's rigid law is
its geometry's ``rigid_exponent``).  With lambda ~ R^(-13/3) E^(4/3) and delta_H ~ R^(5/3)
E^(-2/3) at fixed density (Table S1, Eq. 4) they give the dimensional laws: contact
h ~ R^(7/12) E^(-1/3), neck h ~ R^(43/96) E^(-7/24), rigid h ~ R^(-1/2) (independent of E);
the cylinder's contact law is R^(5/8).
"""

from __future__ import annotations

#: exponent of lambda per (quantity, regime)
LAMBDA = {
    ("h_center", "hertz"): 1 / 4,
    ("h_neck", "hertz"): 9 / 32,
    ("neck_offset", "hertz"): 3 / 16,
    ("p_neck", "hertz"): 3 / 32,
    ("h_center", "rigid"): 1 / 2,
    ("h_neck", "rigid"): 1 / 2,
}
CONTACT = LAMBDA[("h_center", "hertz")]
NECK = LAMBDA[("h_neck", "hertz")]
NECK_OFFSET = LAMBDA[("neck_offset", "hertz")]
NECK_PRESSURE = LAMBDA[("p_neck", "hertz")]

#: d ln lambda / d ln R and d ln delta_H / d ln R for a sphere at fixed E and density
SPHERE_DLAM_DR = 8 / 3 - 7
SPHERE_DDELTA_DR = 5 / 3


def chain(a_lam: float, dlam: float = 1.0, ddelta: float = 0.0) -> float:
    """The exponent along an axis x of a quantity q ~ lambda^a_lam (times delta_H for a
    height in metres): a_lam d ln lambda/d ln x + d ln delta_H/d ln x."""
    return a_lam * dlam + ddelta


#: the sphere's dimensional laws in R at fixed E (= chain(CONTACT or NECK, SPHERE_DLAM_DR,
#: SPHERE_DDELTA_DR), which tests/test_exponents.py checks; written as the exact fractions)
CONTACT_R = 7 / 12
NECK_R = 43 / 96
RIGID_R = -1 / 2
#: the cylinder's contact law in R (docs/cylinder.md)
CYLINDER_CONTACT_R = 5 / 8
