"""The sphere's material constants, once: Lame constants of E = 1, the mixed form's
threshold, and the Hertzian load factors of the unit sphere (Table S1 with F eliminated
through l_H)."""

from __future__ import annotations

import numpy as np

#: At or below this Poisson ratio the displacement form is used: the mixed form's 1/lam_L is
#: singular at nu = 0, and there is no locking to avoid.
MIXED_NU_MIN = 0.1


def lame(nu: float) -> tuple[float, float]:
    """(mu, lam_L) at E = 1: mu = 1 / (2 (1 + nu)), lam_L = nu / ((1 + nu)(1 - 2 nu));
    lam_L = inf at nu = 0.5."""
    mu = 1.0 / (2.0 * (1.0 + nu))
    lam_L = nu / ((1.0 + nu) * (1.0 - 2.0 * nu)) if nu < 0.5 else np.inf
    return mu, lam_L


def inverse_lambda(nu: float) -> float:
    """1 / lam_L: 0 at nu = 0.5 (the incompressible limit of the mixed form), inf at nu = 0
    (where the mixed form is not used, MIXED_NU_MIN)."""
    lam_L = lame(nu)[1]
    if not np.isfinite(lam_L):
        return 0.0
    return 1.0 / lam_L if lam_L != 0.0 else np.inf


def uses_mixed_form(nu: float, mixed: bool = True) -> bool:
    """Whether the Taylor-Hood (u, p) form is used: asked for, and nu above MIXED_NU_MIN."""
    return bool(mixed and nu > MIXED_NU_MIN)


def hertzian_factors(rho_c: float, nu: float) -> dict:
    """Unit-sphere (R = 1, E = 1) values of the Hertzian scales for l_H / R = rho_c:
    P_H / E = 2 rho_c / (pi (1 - nu^2)), gravity density rho g R / E = rho_c^3 / (pi (1 - nu^2)),
    delta_H / R = rho_c^2 (Table S1 with F eliminated through l_H)."""
    k = np.pi * (1.0 - nu**2)
    return {"PH": 2.0 * rho_c / k, "grav": rho_c**3 / k, "deltaH": rho_c**2}


def check_nu(nu: float) -> None:
    if not (-1.0 < nu <= 0.5):
        raise ValueError(f"nu = {nu}: allowed -1 < nu <= 0.5")
