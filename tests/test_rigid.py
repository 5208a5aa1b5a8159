"""The rigid closed form against independent quadrature and its own ODE."""

import mpmath
import numpy as np
import pytest
from scipy.integrate import quad

from leidensweep.laws import rigid


@pytest.mark.parametrize("y", [1.0, 1.5, 2.999, 3.001, 10.0, 1e3, 1e6])
def test_tail_function_against_quadrature(y):
    """Both branches (dilogarithm for y <= 3, series beyond) against 30-digit quadrature.
    (A float quad loses everything at y = 1e6, where f ~ 5e-18, and approx's implicit
    abs=1e-12 would hide it: hence mpmath and abs=0.)"""
    with mpmath.workdps(30):
        ref = float(mpmath.quad(lambda x: mpmath.log(x) / ((x - 1) * x**3), [y, 2 * y, mpmath.inf]))
    assert rigid.f_tail(np.array([y]))[0] == pytest.approx(ref, rel=1e-10, abs=0)


@pytest.mark.parametrize("lam", [1e-3, 1.0, 1e4])
def test_force_balance_and_reynolds(lam):
    h0 = rigid.h0_rigid(lam)
    a = np.sqrt(2 * h0)
    force = quad(lambda r: r * rigid.pressure(np.array([r]), lam)[0], 0, np.inf, limit=400,
                 epsrel=1e-11)[0]
    assert force == pytest.approx(1 / 3, rel=1e-9)
    # (1/r)(r h^3/12 P')' + lam/h = 0 by central differences on a fine grid.
    r = np.linspace(0.2 * a, 3 * a, 2001)
    dr = r[1] - r[0]
    P = rigid.pressure(r, lam)
    h = h0 + r**2 / 2
    rf = 0.5 * (r[1:] + r[:-1])
    hf = h0 + rf**2 / 2
    q = rf * hf**3 / 12 * np.diff(P) / dr
    lhs = np.diff(q) / dr / r[1:-1]
    np.testing.assert_allclose(lhs, -lam / h[1:-1], rtol=1e-4)

