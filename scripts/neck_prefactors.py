"""Measure the neck laws of the halfspace model and the prefactors used by the hertz rung.

Usage:  python scripts/neck_prefactors.py [--fine] [--cylinder]

Solves lambda on a log grid over [1e-12, 1e-7], then fits
    q(lam) = C lam^a                      (straight line in log-log), and
    q(lam) = C lam^a (1 + b lam^w)        (leading correction to scaling, w fitted),
for q = h_neck, 1 - r_neck and P~(r_neck), and prints the exponents with standard errors
next to the theory (9/32, 3/16, 3/32).  With the exponent fixed at its theory value the
fit gives the prefactor C quoted in leidensweep/laws/hertz.py.
"""

from __future__ import annotations

import sys

import numpy as np
from scipy.optimize import curve_fit

from leidensweep import solve
from leidensweep.fit import corrected_fit, line_fit

THEORY = {"h_neck": 9 / 32, "offset": 3 / 16, "p_neck": 3 / 32}


def neck_data(lams, preset="default", geometry="sphere"):
    rows = []
    for lam in lams:
        s = solve(lam=lam, preset=preset, geometry=geometry)
        assert s.converged, s.message
        rows.append((s.h_neck, 1.0 - s.r_neck, s.p_neck))
    return np.array(rows)


def fits(lams, q, theory):
    """Straight line and corrected fit (leidensweep.fit), plus the prefactor at fixed exponent."""
    lf = line_fit(lams, q)
    cf = corrected_fit(lams, q, lams, lf.slope)
    corr = cf if cf is not None else (float("nan"),) * 3

    def fixed(x, lnC, b, w):
        return lnC + theory * x + np.log1p(b * np.exp(w * x))

    pf, pfc = curve_fit(fixed, np.log(lams), np.log(q), p0=[lf.intercept, 0.1, 0.15], maxfev=20000)
    return (lf.slope, lf.stderr), corr, (np.exp(pf[0]), np.exp(pf[0]) * np.sqrt(pfc[0, 0]), pf[1], pf[2])


def main():
    preset = "fine" if "--fine" in sys.argv else "default"
    geometry = "cylinder" if "--cylinder" in sys.argv else "sphere"
    lams = np.geomspace(1e-12, 1e-7, 11)
    data = neck_data(lams, preset, geometry)
    print(f"{geometry}: C at the smallest lambda: h {data[0, 0] / lams[0] ** (9 / 32):.4f},"
          f" offset {data[0, 1] / lams[0] ** (3 / 16):.4f}, p {data[0, 2] / lams[0] ** (3 / 32):.4f}")
    for k, (name, th) in enumerate(THEORY.items()):
        line, corr, fixed = fits(lams, data[:, k], th)
        print(f"{name:8s} theory {th:.5f} | line {line[0]:.5f} +- {line[1]:.5f}"
              f" | with correction {corr[0]:.5f} +- {corr[1]:.5f} (w = {corr[2]:.3f})"
              f" | C (exponent fixed) = {fixed[0]:.5f} +- {fixed[1]:.5f}, b = {fixed[2]:.3g}, w = {fixed[3]:.3f}")


if __name__ == "__main__":
    main()
