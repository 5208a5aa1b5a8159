"""The geometries' asymptotes (the laws the figures draw) against independent solves: the
half-space solver at the end of each regime, not the formulas restated."""

import pytest

from leidensweep import solve
from leidensweep.geometry import REGISTRY


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_contact_law_is_the_small_lambda_limit_of_the_solver(name):
    g = REGISTRY[name]
    err = {lam: solve(lam=lam, geometry=name, preset="fast").h_center / float(g.asymptotes(lam)["contact"]) - 1
           for lam in (1e-8, 1e-10)}
    assert abs(err[1e-10]) < 1e-3 and abs(err[1e-8]) < 1e-3  # measured: <= 3e-4 for both geometries


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_rigid_law_is_the_large_lambda_limit_of_the_solver(name):
    g = REGISTRY[name]
    lam = 1e6
    assert solve(lam=lam, geometry=name).h_center / float(g.asymptotes(lam)["rigid"]) == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_neck_law_approaches_the_solver(name):
    g = REGISTRY[name]
    err = {lam: abs(solve(lam=lam, geometry=name, preset="fast").h_neck / float(g.asymptotes(lam)["neck"]) - 1)
           for lam in (1e-8, 1e-12)}
    assert err[1e-12] < 0.015 and err[1e-12] < err[1e-8]
