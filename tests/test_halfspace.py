"""The halfspace solver: analytic limits, neck laws, robustness, mesh and truncation convergence."""

import math
from dataclasses import replace

import numpy as np
import pytest

from leidensweep import solve
from leidensweep.mesh import MeshSpec
from leidensweep.laws import hertz, rigid
from leidensweep.halfspace import solve_halfspace
from leidensweep.settings import PRESETS, SolverSettings

from conftest import loglog_slope


def test_cold_start_log_grid():
    """30 lambdas over [1e-12, 1e6], each from a cold start: converged, balanced, h > 0
    (60 in the slow set's sweeps)."""
    lams = np.geomspace(1e-12, 1e6, 30)
    hc = []
    for lam in lams:
        s = solve(lam=lam)
        assert s.converged, (lam, s.message)
        assert s.force_error < 1e-8
        assert np.all(s.h > 0)
        assert s.mass_error < 2e-3
        hc.append(s.h_center)
    assert np.all(np.diff(hc) > 0)


def test_rigid_limit_rate():
    """Relative deviation from the rigid closed form shrinks with lambda; rate measured."""
    # fine preset: the deviation must stay well above the mesh error (~2e-5 here)
    lams = np.geomspace(1.0, 1e2, 5)
    dev = [abs(solve(lam=lam, preset="fine").h_center / rigid.h0_rigid(lam) - 1) for lam in lams]
    rate, se = loglog_slope(lams, dev)
    print("rigid deviation", dev, "rate", rate, "+-", se)
    # Deflection/gap ~ (P l)/h ~ lam^(-1/2 + 1/4 - 1/2) = lam^(-3/4)
    assert rate == pytest.approx(-0.75, abs=0.03)
    assert dev[-1] < 3e-3


def test_hertz_limit():
    lams = [1e-4, 1e-6, 1e-8, 1e-10, 1e-12]
    dp, dc, dh = [], [], []
    for lam in lams:
        s = solve(lam=lam)
        away = s.r < 0.9  # outside the neck for every lambda here but the first
        dp.append(np.max(np.abs(s.p[away] - hertz.pressure(s.r[away]))))
        dc.append(abs(s.h_center / lam**0.25 - 6**0.25))
        core = s.r < 0.8
        dh.append(np.max(np.abs(s.h[core] / lam**0.25 - hertz.h_contact(s.r[core]))))
    print("pressure dev", dp, "centre dev", dc, "contact profile dev", dh)
    assert dp[-1] < 0.01 * dp[0] and dp[-1] < 1e-3
    assert dc[-1] < 0.05 * dc[0] and dc[-1] < 1e-3
    assert dh[-1] < 0.05 * dh[0] and dh[-1] < 2e-3
    # the approach need not be monotone, but the trend over each 4 decades must be down
    assert dc[2] < dc[0] and dc[4] < dc[2]


def test_neck_exponents():
    """h_neck ~ lam^(9/32), P~ neck ~ lam^(3/32), |r_neck - 1| ~ lam^(3/16) over [1e-12, 1e-7].

    The straight-line fit is biased by the slow correction to scaling; a fit with the
    leading correction term C lam^a (1 + b lam^w) removes the bias for the neck height.
    """
    from scipy.optimize import curve_fit

    lams = np.geomspace(1e-12, 1e-7, 9)
    sols = [solve(lam=lam) for lam in lams]
    hn = np.array([s.h_neck for s in sols])
    off = np.array([1 - s.r_neck for s in sols])
    pn = np.array([s.p_neck for s in sols])
    a_h, se_h = loglog_slope(lams, hn)
    a_o, se_o = loglog_slope(lams, off)
    a_p, se_p = loglog_slope(lams, pn)

    def model(x, lnC, a, b, w):
        return lnC + a * x + np.log1p(b * np.exp(w * x))

    p, _ = curve_fit(model, np.log(lams), np.log(hn), p0=[0.5, 0.28, -0.1, 0.1], maxfev=20000)
    print(f"neck height line {a_h:.5f}+-{se_h:.5f}, corrected {p[1]:.5f} (w={p[3]:.3f});"
          f" offset {a_o:.5f}+-{se_o:.5f}; pressure {a_p:.5f}+-{se_p:.5f}")
    assert abs(a_h - 9 / 32) < 0.003           # the line: within 1 % of 9/32 ...
    assert abs(a_h - 9 / 32) > 3 * se_h        # ... but measurably biased
    assert abs(p[1] - 9 / 32) < 3e-4           # the correction removes the bias
    assert abs(a_p - 3 / 32) < 0.006
    assert abs(a_o - 3 / 16) < 0.008
    assert np.all(off > 0)                     # the neck sits inside the contact rim


# four of the five lambdas in make test-all / make bench (2-3 s each): a convergence study
@pytest.mark.parametrize("lam", [pytest.param(1e-10, marks=pytest.mark.slow), pytest.param(1e-6, marks=pytest.mark.slow), 1e-3,
                                 pytest.param(1.0, marks=pytest.mark.slow), pytest.param(1e4, marks=pytest.mark.slow)])
def test_mesh_convergence(lam):
    """Default mesh within 1e-4 of a 4x refined one; observed order from 1x, 2x, 4x."""
    out = {}
    for ref in (1, 2, 4):
        s = solve_halfspace(lam, SolverSettings(mesh=MeshSpec(refine=ref)))
        assert s.converged
        out[ref] = (s.h_center, s.h_neck)
    for k, name in enumerate(("h_center", "h_neck")):
        e1 = abs(out[1][k] / out[4][k] - 1)
        e12 = abs(out[1][k] - out[2][k])
        e24 = abs(out[2][k] - out[4][k])
        order = math.log2(e12 / e24) if e24 > 0 else float("inf")
        print(f"lam={lam:g} {name}: default vs 4x {e1:.2e}, observed order {order:.2f}")
        assert e1 < 1e-4
        if e1 > 1e-5:  # below that, competing error terms make the order pre-asymptotic
            assert order > 1.5


@pytest.mark.parametrize("lam", [1e-8, 1e4])
def test_truncation_independence(lam):
    """The answer does not depend on the truncation radius (300 vs 1000 lateral scales)."""
    base = solve_halfspace(lam, SolverSettings(mesh=MeshSpec(trunc=300)))
    far = solve_halfspace(lam, SolverSettings(mesh=MeshSpec(trunc=1000)))
    near = solve_halfspace(lam, SolverSettings(mesh=MeshSpec(trunc=10)))
    assert abs(far.h_center / base.h_center - 1) < 1e-6
    assert abs(far.h_neck / base.h_neck - 1) < 1e-6
    # ... while a truncation at 10 lateral scales is measurably off in the rigid regime
    if lam > 1:
        assert abs(near.h_center / base.h_center - 1) > 1e-5


def test_worked_example():
    s = solve(R=7e-3, E=50e3)
    assert s.converged
    assert 1e-5 <= s.lam <= 3e-5
    assert s.h_center_m == pytest.approx(15e-6, abs=1e-6)
    assert s.h_neck_m == pytest.approx(12e-6, abs=1e-6)


def test_same_lambda_same_solution():
    """Two dimensional scenes with one lambda share the non-dimensional solution."""
    a = solve(R=7e-3, E=50e3)
    # E' = E/(1-nu^2) and R enter lambda; change nu and E together keeping E/(1-nu^2).
    b = solve(R=7e-3, E=50e3 * (1 - 0.0**2) / (1 - 0.5**2), nu=0.0)
    assert b.lam == pytest.approx(a.lam, rel=1e-12)
    assert b.h_center == pytest.approx(a.h_center, rel=1e-9)
    assert b.delta_H == pytest.approx(a.delta_H, rel=1e-12)


def test_nonconvergence_is_reported():
    s = solve_halfspace(1e-8, SolverSettings(max_iter=1))
    assert not s.converged and s.message


def test_continuation_guess_is_used():
    a = solve(lam=1e-6)
    b = solve(lam=1.2e-6, guess=a)
    assert b.converged and b.iterations < a.iterations


@pytest.mark.parametrize("lam", [1e-9, 0.021, 2.7, 880.0])
def test_the_default_mesh_meets_1e4_in_every_reported_quantity(lam):
    """The default family's own error, estimated by Richardson from a refine-2 solve of the
    same family (second order: e ~ (q_1 - q_2) * 4/3), is below 1e-4 in h_center, h_neck,
    p_max, p_neck and h0 (against the larger of |h0| and the gap h_center: h0 crosses zero near
    lambda = 0.05).
    lambda = 0.021, 2.7 and 880 are where p_max missed it with far_growth 0.06 (1.3-1.5e-4 by
    this estimate); 1e-9 puts p_neck on the neck's steep flank, the Hertz side."""
    s = solve_halfspace(lam)
    fine = solve_halfspace(lam, SolverSettings(mesh=replace(PRESETS["default"], refine=2.0)))
    assert s.converged and fine.converged
    for q in ("h_center", "h_neck", "p_max", "p_neck"):
        err = abs(getattr(s, q) / getattr(fine, q) - 1.0) * 4.0 / 3.0
        assert err < 1e-4, (q, err)
    assert abs(s.h0 - fine.h0) / max(abs(fine.h0), fine.h_center) * 4.0 / 3.0 < 1e-4
