"""Stability at the extremes: converged with sound diagnostics, or a clear failure; never a
silent NaN, never a hang (every solve has an iteration and a time cap)."""

import itertools
import math

import numpy as np
import pytest

from leidensweep import solve
from leidensweep.mesh import make_mesh, neck_width
from leidensweep.halfspace import solve_halfspace
from leidensweep.settings import SolverSettings


def check(sol):
    if sol.converged:
        assert np.all(np.isfinite(sol.h)) and np.all(sol.h > 0)
        assert np.all(np.isfinite(sol.p))
        assert sol.force_error < 1e-8
        assert math.isfinite(sol.h_center) and math.isfinite(sol.h_neck)
    else:
        assert sol.message and "converged" not in sol.message.split(";")[-1].strip()[:9]


@pytest.mark.parametrize("lam", [1e-14, 1e-13, 3e6, 1e7, 1e8])
def test_lambda_extremes(lam):
    s = solve(lam=lam)
    check(s)
    assert s.converged, s.message


@pytest.mark.parametrize("lam", [1e-14, 1e-10, 1e-6, 1e-4])
def test_nodes_across_neck(lam):
    r = make_mesh(lam)
    d = neck_width(lam)
    s = solve(lam=lam)
    in_neck = np.sum(np.abs(r - s.r_neck) <= d / 2)
    assert in_neck >= 20


CORNERS = list(itertools.product([1e-5, 0.5], [100.0, 1e11], [-0.9, 0.0, 0.5], [1.0, 500.0]))


@pytest.mark.parametrize("R,E,nu,dT", CORNERS)
def test_dimensional_corners(R, E, nu, dT):
    s = solve(R=R, E=E, nu=nu, delta_T=dT, settings=SolverSettings(max_time_s=30))
    check(s)
    assert s.wall_time_s < 60
    if s.converged:
        assert s.h_center_m > 0 and math.isfinite(s.h_neck_m)


def test_caps_end_a_solve():
    s = solve_halfspace(1e-12, SolverSettings(max_time_s=0.01))
    assert not s.converged and "cap" in s.message
    s = solve_halfspace(1e-12, SolverSettings(max_iter=2))
    assert not s.converged and s.message


@pytest.mark.parametrize("lam", [1e-20, 1e20])
def test_accepted_range_ends_converge(lam):
    from leidensweep.scales import LAM_MAX, LAM_MIN

    assert lam in (LAM_MIN, LAM_MAX)
    s = solve(lam=lam)
    check(s)
    assert s.converged, s.message


@pytest.mark.parametrize("kw", [{"lam": 1e-100}, {"lam": 1e-21}, {"lam": 1e300}, {"E": 1e-60},
                                {"lam": 1e-300, "model": "rigid"}])
def test_outside_range_refused_before_any_work(kw):
    from leidensweep.errors import ParameterError

    with pytest.raises(ParameterError, match="lambda"):
        solve(**kw)


def test_time_cap_covers_operator_build():
    """A mesh whose operator alone takes longer than the cap stops at the cap."""
    from leidensweep.mesh import MeshSpec

    st = SolverSettings(max_time_s=0.3, mesh=MeshSpec(refine=16.0))
    s = solve_halfspace(1e-8, st)
    assert not s.converged and "time cap" in s.message and "operator" in s.message
    assert s.wall_time_s < 0.3 + 2.0  # the cap plus at most one 64-row block of the build
    assert np.all(np.isnan(s.h))      # no state: nothing that could be mistaken for a result
