"""`hertz` rung: the asymptotic lambda -> 0 solution (SM section II).

* Contact region (r~ < 1):  P~ = sqrt(1 - r~^2)  (Eq. S16) and
  h~ = lam^(1/4) h_c(r~),  h_c = [6 (1 - r^2)^(2/3) 2F1(1/6, 4/3; 7/3; r^2)]^(1/4)  (Eq. S18),
  so h~(0) = (6 lam)^(1/4).
* Outer region (r~ > 1): the dry Hertz gap  h_o = -1 + r^2/2 + [(2 - r^2) asin(1/r)
  + r sqrt(1 - 1/r^2)]/pi  (Eq. S23), P~ = O(lam).
* Neck (Eq. S30): width lam^(3/16), height h_neck = C_h lam^(9/32), position
  r_neck = 1 + C_r lam^(3/16), pressure C_p lam^(3/32).  The prefactors are measured
  from halfspace solves (``scripts/neck_prefactors.py``, fit over lam in [1e-12, 1e-7]
  with the leading correction term), not derived: the asymptotics only give the powers.

The profile returned is the composite max(contact/outer piece, C_h lam^(9/32)); it is
accurate in the contact and outer regions and only indicative inside the neck.
Valid for lam << 1 and away from the neck.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import hyp2f1

from ..solution import Solution

# Neck prefactors measured with the halfspace solver (scripts/neck_prefactors.py, default
# preset, 11 lambdas over [1e-12, 1e-7], exponent fixed at its theory value with a fitted
# correction b lam^w): h_neck = 1.742 lam^(9/32), P~(r_neck) = 1.065 lam^(3/32).  The neck
# offset approaches lam^(3/16) too slowly for such a fit (local slope 0.183 in that window);
# 1 - r_neck = 1.08 lam^(3/16) is its mean over the window (within 3 %).
NECK_H = 1.742
NECK_R = -1.08
NECK_P = 1.065


def h_contact(r: np.ndarray) -> np.ndarray:
    """h_c(r) of Eq. S18 for 0 <= r <= 1."""
    r2 = np.clip(np.asarray(r, dtype=float) ** 2, 0.0, 1.0)
    return (6.0 * (1.0 - r2) ** (2.0 / 3.0) * hyp2f1(1.0 / 6.0, 4.0 / 3.0, 7.0 / 3.0, r2)) ** 0.25


def h_outer(r: np.ndarray) -> np.ndarray:
    """Dry Hertz gap h_o(r) of Eq. S23 for r >= 1 (zero at r = 1)."""
    r = np.maximum(np.asarray(r, dtype=float), 1.0)
    return -1.0 + 0.5 * r**2 + ((2.0 - r**2) * np.arcsin(1.0 / r) + r * np.sqrt(1.0 - 1.0 / r**2)) / math.pi


def deflection(r: np.ndarray) -> np.ndarray:
    """Half-space deflection under the Hertz pressure sqrt(1 - r^2): 1 - r^2/2 inside,
    h_o(r) + 1 - r^2/2 outside (Johnson 1985, in Hertzian units)."""
    r = np.asarray(r, dtype=float)
    return np.where(r <= 1.0, 1.0 - 0.5 * r**2, h_outer(r) + 1.0 - 0.5 * r**2)


def pressure(r: np.ndarray) -> np.ndarray:
    return np.sqrt(np.clip(1.0 - np.asarray(r, dtype=float) ** 2, 0.0, None))


def neck(lam: float) -> dict:
    """Neck scalings of Eq. S30 with the measured prefactors."""
    d = lam ** (3.0 / 16.0)
    return {
        "h_neck": NECK_H * lam ** (9.0 / 32.0),
        "r_neck": 1.0 + NECK_R * d,
        "p_neck": NECK_P * lam ** (3.0 / 32.0),
        "width": d,
    }


def profile(r: np.ndarray, lam: float) -> np.ndarray:
    """Composite gap profile (see module docstring)."""
    r = np.asarray(r, dtype=float)
    piece = np.where(r < 1.0, lam**0.25 * h_contact(np.minimum(r, 1.0)), h_outer(r))
    return np.maximum(piece, neck(lam)["h_neck"])


class HertzSolution(Solution):
    """Solution whose neck values are the Eq. S30 scalings rather than the profile minimum."""

    @property
    def _neck(self):
        n = neck(self.lam)
        if n["r_neck"] <= 0.0:  # lam >~ 0.66: the neck law has left its range; no neck
            return float(self.h[0]), 0.0
        return n["h_neck"], n["r_neck"]


def solve_hertz(lam: float, r: np.ndarray | None = None) -> Solution:
    if r is None:
        r = np.concatenate((np.linspace(0.0, 0.9, 91), 1.0 - np.geomspace(0.1, 1e-6, 200)[1:],
                            1.0 + np.geomspace(1e-6, 5.0, 200)))
    r = np.asarray(r, dtype=float)
    hc = (6.0 * lam) ** 0.25
    msg = "asymptotic (lam -> 0)"
    if neck(lam)["r_neck"] <= 0.0:
        msg += "; far outside its validity (lam << 1): no neck, use model = rigid or halfspace"
    return HertzSolution(
        lam=lam, r=r, h=profile(r, lam), p=pressure(r), h0=hc - 1.0, model="hertz",
        message=msg,
    )
