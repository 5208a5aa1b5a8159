"""The Hertz rung: Eq. S18 solves its ODE (Eq. S17); limits and expansions of the SM."""

import numpy as np
import pytest
from scipy.special import gamma

from leidensweep.laws import hertz


def test_contact_profile_solves_bernoulli_ode():
    """v = h_c^4 satisfies v' + 4(2-r^2)/(3r(1-r^2)) v = 16 sqrt(1-r^2)/r (Eq. S17)."""
    r = np.linspace(0.05, 0.95, 400)
    dr = 1e-6
    v = hertz.h_contact(r) ** 4
    dv = (hertz.h_contact(r + dr) ** 4 - hertz.h_contact(r - dr) ** 4) / (2 * dr)
    rhs = 16 * np.sqrt(1 - r**2) / r - 4 * (2 - r**2) / (3 * r * (1 - r**2)) * v
    np.testing.assert_allclose(dv, rhs, rtol=1e-6, atol=1e-6)


def test_contact_centre_and_rim_expansion():
    assert hertz.h_contact(np.array([0.0]))[0] == pytest.approx(6 ** 0.25, rel=1e-14)
    A = gamma(5 / 6) * gamma(7 / 3) / gamma(13 / 6)
    x = np.array([1e-6, 1e-7])  # 1 - r
    r = 1 - x
    lead = (6 * A) ** 0.25 * (2 * x) ** (1 / 6)
    np.testing.assert_allclose(hertz.h_contact(r), lead, rtol=2e-3)


def test_outer_profile_limits():
    dr = np.array([1e-6, 1e-5])
    np.testing.assert_allclose(hertz.h_outer(1 + dr), 8 * np.sqrt(2) / (3 * np.pi) * dr**1.5, rtol=1e-3)
    r = np.array([50.0, 100.0])  # far away: point-load deflection (8/pi^2)(pi/2)(1/3)/r
    np.testing.assert_allclose(hertz.h_outer(r) - (r**2 / 2 - 1), 4 / (3 * np.pi * r), rtol=1e-3)


def test_hertz_rung_against_the_halfspace_solve():
    """The rung's contact height and offset against an independent halfspace solve: h~(0)
    to 1e-3 at lam = 1e-10, and the Hertz identity h~(0) = h0 + 1 (the contact is flattened
    by exactly the parabola's depth at r~ = 1) holds for the rung to round-off and for the
    solver to within 1e-3 at lam = 1e-12."""
    from leidensweep import solve

    s, ref = hertz.solve_hertz(1e-10), solve(lam=1e-10)
    assert s.h_center / ref.h_center == pytest.approx(1.0, abs=1e-3)
    for lam in (1e-12, 1e-6, 1e-3):
        r = hertz.solve_hertz(lam)
        assert r.h0 + 1.0 == pytest.approx(r.h_center, rel=1e-12)
    ref = solve(lam=1e-12)
    assert ref.h_center - ref.h0 == pytest.approx(1.0, abs=1e-3)
    assert s.p_max == pytest.approx(ref.p_max, rel=3e-2) and np.all(s.h > 0)


def test_neck_rung_approaches_the_halfspace_solution():
    """The rung's measured neck law against independent halfspace solves: within 1 % at
    lam = 1e-12 and closer there than at 1e-8 (the law is the lam -> 0 asymptote)."""
    from leidensweep import solve

    err = {lam: abs(hertz.solve_hertz(lam).h_neck / solve(lam=lam).h_neck - 1) for lam in (1e-12, 1e-8)}
    assert err[1e-12] < 0.01 and err[1e-12] < err[1e-8]
