"""The Picard baseline: the same film problem as Newton, so the same answer where it converges;
a reported failure (never a warning or a NaN number) where it does not."""

import numpy as np
import pytest

from leidensweep.halfspace import solve_halfspace
from leidensweep.picard import solve_picard
from leidensweep.settings import SolverSettings


@pytest.mark.parametrize("lam,relax", [(1.0, 0.5), (1e-2, 0.2), (1e-4, 0.05)])
def test_converges_to_the_newton_solution(lam, relax):
    newton = solve_halfspace(lam)
    seen = []
    p = solve_picard(lam, SolverSettings(method="picard", max_time_s=30), relax=relax,
                     callback=lambda h, P, h0, it: seen.append(it))
    assert p.converged, p.message
    assert seen and seen[-1] == p.iterations  # the callback sees every sweep
    assert p.h_center == pytest.approx(newton.h_center, rel=1e-6)
    assert p.h_neck == pytest.approx(newton.h_neck, rel=1e-6)
    assert p.force_error < 1e-8 and np.isfinite(p.mass_error)


def test_divergence_is_a_reported_failure():
    p = solve_picard(1e-4, SolverSettings(method="picard"))  # the paper's 0.5 at lam = 1e-4
    assert not p.converged
    assert "diverged" in p.message and "relax" in p.message
    assert np.isnan(p.force_error) and np.isnan(p.mass_error)  # no diagnostic of a non-result


def test_method_picard_through_the_halfspace_entry():
    st = SolverSettings(method="picard", relax=0.2)
    a = solve_halfspace(1e-2, st)
    b = solve_picard(1e-2, st)
    assert a.converged and a.h_center == b.h_center and a.settings["relax"] == 0.2
