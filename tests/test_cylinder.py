"""The line contact: 2-D operator, rigid and Hertz limits, scaling laws (docs/cylinder.md)."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from leidensweep import kernels, solve
from leidensweep.config import loads
from leidensweep.fit import fit_dataset, line_fit
from leidensweep.laws import cylinder as cy
from leidensweep.scales import Material, cylinder_scales
from leidensweep.sweep import run


def test_line_operator_exact_hertz_and_order():
    errs = []
    for n in (50, 100, 200, 400):
        x = np.linspace(0, 4, 4 * n + 1)
        u = kernels.line_deflection_matrix_uncached(x) @ cy.hertz_pressure(x)
        errs.append(np.max(np.abs(u - cy.hertz_deflection(x))))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert errs[-1] < 1e-4 and np.all(orders > 1.2)


def test_line_operator_entries_against_quad():
    x = np.concatenate(([0.0], np.geomspace(1e-3, 5.0, 40)))
    G = kernels.line_deflection_matrix_uncached(x)
    for i, j in [(0, 0), (0, 5), (5, 5), (5, 6), (20, 19), (40, 3), (12, 30)]:
        def f(t, lo, hi, left):
            phi = (t - lo) / (hi - lo) if left else (hi - t) / (hi - lo)
            return -(np.log(abs(x[i] - t)) + np.log(x[i] + t)) / np.pi * phi
        v = 0.0
        if j > 0:
            v += quad(f, x[j - 1], x[j], args=(x[j - 1], x[j], True), points=[x[i]] if x[j - 1] < x[i] < x[j] else None)[0]
        if j < x.size - 1:
            v += quad(f, x[j], x[j + 1], args=(x[j], x[j + 1], False), points=[x[i]] if x[j] < x[i] < x[j + 1] else None)[0]
        assert G[i, j] == pytest.approx(v, rel=1e-7, abs=1e-12)


def test_outer_gap_is_dry_hertz():
    x = np.array([1.2, 2.0, 5.0])
    h = 0.5 * x**2 + cy.hertz_deflection(x) - cy.hertz_deflection(np.array([0.0]))[0]
    np.testing.assert_allclose(h, cy.h_outer(x), rtol=1e-12)
    d = np.array([1e-6, 1e-5])
    np.testing.assert_allclose(cy.h_outer(1 + d), 2 * math.sqrt(2) / 3 * d**1.5, rtol=1e-4)


@pytest.mark.parametrize("lam", [1e-2, 1.0, 1e3])
def test_rigid_closed_form(lam):
    force = quad(lambda s: cy.rigid_pressure(np.array([s]), lam)[0], 0, np.inf, limit=200)[0]
    assert force == pytest.approx(math.pi / 4, rel=1e-9)
    h0 = float(cy.h0_rigid(lam))
    x = np.linspace(0.1, 4 * math.sqrt(2 * h0), 4001)
    dx = x[1] - x[0]
    P = cy.rigid_pressure(x, lam)
    xf = 0.5 * (x[1:] + x[:-1])
    q = (h0 + xf**2 / 2) ** 3 / 12 * np.diff(P) / dx
    np.testing.assert_allclose(np.diff(q) / dx, -lam / (h0 + x[1:-1] ** 2 / 2), rtol=2e-4)


def test_contact_profile_solves_its_ode():
    """g^3 x/(12 sqrt(1-x^2)) = int_0^x dx'/g (flux balance with the Hertz pressure)."""
    x = np.linspace(0.05, 0.95, 30)
    g = cy.h_contact(x)
    for xi, gi in zip(x, g):
        rhs = quad(lambda s: 1 / cy.h_contact(np.array([s]))[0], 0, xi)[0]
        assert gi**3 * xi / (12 * math.sqrt(1 - xi**2)) == pytest.approx(rhs, rel=1e-6)


def test_rigid_limit_of_solver():
    dev = [abs(solve(lam=lam, geometry="cylinder").h_center / float(cy.h0_rigid(lam)) - 1)
           for lam in (1e2, 1e3, 1e4)]
    assert dev[0] > dev[1] > dev[2] and dev[2] < 5e-3


def test_hertz_limit_of_solver():
    dc, dp = [], []
    for lam in (1e-4, 1e-8, 1e-12):
        s = solve(lam=lam, geometry="cylinder")
        assert s.converged and s.force_error < 1e-8
        dc.append(abs(s.h_center / (12 * lam) ** 0.25 - 1))
        core = s.r < 0.8
        dp.append(np.max(np.abs(s.p[core] - cy.hertz_pressure(s.r[core]))))
    assert dc[2] < 1e-3 and dc[2] < dc[1] < dc[0]
    assert dp[2] < 1e-3 and dp[2] < dp[0]


def test_neck_exponent_in_lambda():
    lams = np.geomspace(1e-12, 1e-8, 6)
    hn = [solve(lam=lam, geometry="cylinder").h_neck for lam in lams]
    assert line_fit(lams, hn).slope == pytest.approx(9 / 32, abs=0.002)


def test_scales_and_lambda():
    m = Material()
    s = cylinder_scales(m)
    W = 1000 * 9.81 * math.pi * 7e-3**2
    assert s.F == pytest.approx(W)
    assert s.l_H == pytest.approx(math.sqrt(4 * W * 7e-3 / (math.pi * 50e3 / 0.75)))
    # the alternative form  pi Pi0 R^4 / (2 W b^5)
    assert s.lam == pytest.approx(math.pi * s.Pi0 * 7e-3**4 / (2 * W * s.l_H**5), rel=1e-12)


def test_dimensional_r_sweep_gives_five_eighths(tmp_path):
    cfg = loads('[scene]\nmodel = "halfspace"\ngeometry = "cylinder"\npreset = "fast"\n[material]\nE = "50 kPa"\n'
                '[grid]\nR = { log = ["0.3 mm", "1000 mm"], num = 30 }\n', name="cyl")
    run(cfg, tmp_path / "c.nc", workers=2, quiet=True)
    import xarray as xr

    ds = xr.open_dataset(tmp_path / "c.nc")
    rows = {(r.quantity, r.regime, r.fit): r for r in fit_dataset(ds, window="lam<1e-9", include_invalid=True, mesh_check=False)}
    c = rows[("h_center_m", "hertz", "line")]
    assert c.theory == pytest.approx(5 / 8) and abs(c.exponent - 5 / 8) < 5e-4
    n = rows[("h_neck_m", "hertz", "corrected")]
    assert n.theory == pytest.approx(29 / 64) and abs(n.exponent - 29 / 64) < 3e-3
    rg = {(r.quantity, r.regime, r.fit): r for r in fit_dataset(ds, include_invalid=True, mesh_check=False)}[("h_center_m", "rigid", "line")]
    assert rg.theory == pytest.approx(-1 / 5) and abs(rg.exponent + 0.2) < 0.015
    ds.close()
