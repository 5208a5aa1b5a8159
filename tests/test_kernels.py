"""Deflection operator and Reynolds discretisation against exact results."""

import warnings

import numpy as np
import pytest
from scipy.integrate import IntegrationWarning, quad
from scipy.special import ellipe, ellipk

from leidensweep import kernels
from leidensweep.geometry import CYLINDER, SPHERE
from leidensweep.mesh import make_mesh
from leidensweep.laws import hertz


def uniform_mesh(n):
    """Uniform nodes on [0, 4] with a node at r = 1 (where both test pressures are singular)."""
    return np.linspace(0.0, 4.0, 4 * n + 1)


def test_entries_against_adaptive_quadrature():
    """Element integrals (regular and log-singular) against scipy quad, independently."""
    r = make_mesh(1e-10)
    G = kernels.deflection_matrix_uncached(r)
    i0 = int(np.argmin(abs(r - 1)))
    rng = np.random.default_rng(1)
    picks = [(0, 1), (1, 1), (2, 1), (5, 0), (i0, i0), (i0, i0 + 1), (i0 + 1, i0), (i0, i0 + 3),
             (i0, 3), (len(r) - 2, i0)] + [tuple(rng.integers(1, len(r) - 1, 2)) for _ in range(10)]
    for i, j in picks:
        ri = r[i]

        def f(x, lo, hi, left):
            phi = (x - lo) / (hi - lo) if left else (hi - x) / (hi - lo)
            return kernels.kernel(ri, x) * phi

        val = 0.0
        # quad reports round-off on the log-singular elements (its tolerance is below what
        # double precision gives there); the 1e-8 agreement asserted below is the check.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IntegrationWarning)
            if j > 0:
                val += quad(f, r[j - 1], r[j], args=(r[j - 1], r[j], True), limit=200,
                            epsabs=1e-15, epsrel=1e-12)[0]
            if j < len(r) - 1:
                val += quad(f, r[j], r[j + 1], args=(r[j], r[j + 1], False), limit=200,
                            epsabs=1e-15, epsrel=1e-12)[0]
        assert G[i, j] == pytest.approx(val, rel=1e-8, abs=1e-15)


def test_hertz_pressure_gives_hertz_deflection():
    """sqrt(1-r^2) -> u = 1 - r^2/2 inside and the Hertz outer profile outside; order >= 1.5."""
    errs, hs = [], []
    for n in (50, 100, 200, 400):
        r = uniform_mesh(n)
        G = kernels.deflection_matrix_uncached(r)
        u = G @ hertz.pressure(r)
        e = np.abs(u - hertz.deflection(r))
        errs.append(np.max(e))
        hs.append(np.max(e[np.abs(r - 1) > 0.25]))
    orders = np.log(np.array(errs[:-1]) / np.array(errs[1:])) / np.log(2)
    orders_away = np.log(np.array(hs[:-1]) / np.array(hs[1:])) / np.log(2)
    print("Hertz deflection max error", errs, "observed orders", orders,
          "away from the rim", hs, orders_away)
    assert errs[-1] < 2e-4
    assert np.all(orders > 1.3)  # sqrt edge singularity: 1.5 asymptotically
    assert np.all(orders_away > 1.4)  # the rim element pollutes globally (non-local kernel)


def test_uniform_disc():
    """P = 1 on r < 1 (node at r = 1): u = (8/pi^2) E(r^2) inside, closed form outside."""
    errs = []
    for n in (50, 100, 200, 400):
        r = uniform_mesh(n)
        G = kernels.deflection_matrix_uncached(r)
        P = (r <= 1.0).astype(float)
        u = G @ P
        inside = r < 1
        exact = np.empty_like(r)
        exact[inside] = 8 / np.pi**2 * ellipe(r[inside] ** 2)
        ro = np.maximum(r[~inside], 1.0 + 1e-12)
        exact[~inside] = 8 / np.pi**2 * ro * (ellipe(1 / ro**2) - (1 - 1 / ro**2) * ellipk(1 / ro**2))
        # The nodal P ramps to zero over the element after r = 1; the missing sliver is
        # first order in the element size, so compare away from the rim where it is smooth.
        far = np.abs(r - 1) > 0.2
        errs.append(np.max(np.abs(u - exact)[far]))
    orders = np.log(np.array(errs[:-1]) / np.array(errs[1:])) / np.log(2)
    print("uniform disc max error (|r-1|>0.2)", errs, "orders", orders)
    assert errs[-1] < 2.5e-3
    assert np.all((orders > 0.9) & (orders < 1.2))  # the rim sliver is first order


def test_force_weights_exact():
    r = make_mesh(1e-6)
    w = kernels.force_weights(r)
    assert w @ np.ones_like(r) == pytest.approx(r[-1] ** 2 / 2, rel=1e-13)
    assert w @ r == pytest.approx(r[-1] ** 3 / 3, rel=1e-13)


def test_reynolds_exact_for_constant_gap():
    """Analytic solution: for a constant gap H, P = (3 lam / H^4)(r_max^2 - r^2) solves
    (1/r)(r H^3/12 P')' = -lam/H; the finite volumes reproduce it exactly on any mesh
    (face fluxes of a quadratic are exact at face midpoints), so every residual vanishes."""
    r = make_mesh(1e-3)[:150].copy()
    rey = kernels.Reynolds(r)
    lam, H = 1e-3, 0.37
    h = np.full(r.size, H)
    P = 3 * lam / H**4 * (r[-1] ** 2 - r**2)
    np.testing.assert_allclose(rey.residual(h, P, lam), 0.0, atol=1e-11)
    # and a perturbed pressure is not a solution: the check can fail
    assert np.max(np.abs(rey.residual(h, P * 1.01, lam))) > 5e-3


def test_reynolds_conservation_and_jacobian():
    r = make_mesh(1e-3)[:120].copy()
    rey = kernels.Reynolds(r)
    rng = np.random.default_rng(0)
    h = 0.1 + r**2 / 2 + 0.01 * rng.random(r.size)
    P = np.exp(-r**2) + 0.01 * rng.random(r.size)
    lam = 1e-3
    (pl, pd, pu), (hl, hd, hu) = rey.derivatives(h, P, lam)
    R0 = rey.residual(h, P, lam)
    eps = 1e-7
    for j in (0, 1, 5, 60, 118):
        for X, (lo, di, up) in ((P, (pl, pd, pu)), (h, (hl, hd, hu))):
            Xp = X.copy()
            Xp[j] += eps * max(abs(X[j]), 1e-3)
            args = (h, Xp) if X is P else (Xp, P)
            fd = (rey.residual(*args, lam) - R0) / (Xp[j] - X[j])
            col = np.zeros(r.size - 1)
            if j < r.size - 1:
                col[j] = di[j]
            if j - 1 >= 0 and j - 1 < r.size - 1:
                col[j - 1] = up[j - 1]
            if j + 1 < r.size - 1:
                col[j + 1] = lo[j + 1]
            np.testing.assert_allclose(col, fd, rtol=2e-5, atol=1e-6 * np.max(np.abs(fd)))


def test_cache_reuses_operator():
    kernels.clear_cache()
    r = make_mesh(1e-5)
    a = SPHERE.deflection_matrix(r)
    b = SPHERE.deflection_matrix(np.array(r))
    assert a is b and (kernels.OPERATORS.hits, kernels.OPERATORS.misses) == (1, 1)
    c = CYLINDER.deflection_matrix(r)  # the same mesh, another geometry: another operator
    assert c is not a and kernels.OPERATORS.misses == 2
    assert not a.flags.writeable
