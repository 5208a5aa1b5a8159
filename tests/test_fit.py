"""Fits: estimates and standard errors on synthetic power laws, windows, real sweeps."""

import numpy as np
import pytest
import xarray as xr

from leidensweep.errors import ParameterError
from leidensweep.fit import auto_window, corrected_fit, fit_dataset, line_fit, parse_window


def test_slope_and_stderr_coverage():
    """Over many seeds the 1-sigma interval covers the true exponent ~68 % of the time."""
    rng = np.random.default_rng(0)
    x = np.geomspace(1e-3, 1e2, 25)
    a_true, hits, ests = 0.37, 0, []
    for _ in range(2000):
        y = 2.0 * x**a_true * np.exp(0.05 * rng.standard_normal(x.size))
        f = line_fit(x, y)
        ests.append(f.slope)
        hits += abs(f.slope - a_true) < f.stderr
    cover = hits / 2000
    assert 0.65 < cover < 0.71
    assert abs(np.mean(ests) - a_true) < 3 * np.std(ests) / np.sqrt(2000)
    # the reported stderr matches the spread of the estimates
    assert np.std(ests) == pytest.approx(np.mean([line_fit(x, 2.0 * x**a_true * np.exp(0.05 * rng.standard_normal(x.size))).stderr
                                                  for _ in range(200)]), rel=0.1)


def test_window_on_synthetic_crossover():
    """y = (lam^(1/2 p) + lam^(1/4 p))^(1/p): the Hertz window must stop where the local
    slope leaves 1/4 by more than the tolerance, and the fit inside it recovers 1/4."""
    lam = np.geomspace(1e-12, 1e8, 121)
    y = (lam**1.0 + (6 * lam) ** 0.5) ** 0.5  # -> (6 lam)^(1/4) below, lam^(1/2) above
    m = auto_window(lam, y, "low", settle=0.02)
    local = np.gradient(np.log(y), np.log(lam))
    assert m[0] and not m[-1]
    edge = lam[m].max()
    assert np.all(np.abs(local[lam < edge * 0.5] - 0.25) < 0.02)
    assert np.abs(np.interp(edge * 10, lam, local) - 0.25) > 0.02  # beyond the edge: not settled
    f = line_fit(lam[m], y[m])
    assert f.slope == pytest.approx(0.25, abs=0.005)
    mh = auto_window(lam, y, "high", settle=0.02)
    assert mh[-1] and not mh[0]
    assert np.all(np.abs(local[mh][1:] - 0.5) < 0.021)  # every interior window point settled
    assert line_fit(lam[mh], y[mh]).slope == pytest.approx(0.5, abs=0.02)


def test_corrected_fit_removes_correction_bias():
    lam = np.geomspace(1e-12, 1e-6, 12)
    y = 1.7 * lam ** (9 / 32) * (1 - 0.3 * lam**0.1)
    line = line_fit(lam, y).slope
    a, se, w = corrected_fit(lam, y, lam, line)
    assert abs(line - 9 / 32) > 1e-3
    assert a == pytest.approx(9 / 32, abs=1e-6) and w == pytest.approx(0.1, abs=1e-4)


@pytest.mark.parametrize("expr,out", [("lam<1e-6", ("lam", -np.inf, 1e-6)),
                                      ("1e-10<lam<1e-6", ("lam", 1e-10, 1e-6)),
                                      ("R>5e-3", ("R", 5e-3, np.inf))])
def test_parse_window(expr, out):
    w = parse_window(expr)
    assert (w.name, w.lo, w.hi) == out


def test_window_bounds_inclusive_only_when_asked():
    v = np.array([1.0, 10.0, 100.0, 1000.0])
    assert parse_window("lam>=100").mask(v).tolist() == [False, False, True, True]
    assert parse_window("lam>100").mask(v).tolist() == [False, False, False, True]
    assert parse_window("10<=lam<=100").mask(v).tolist() == [False, True, True, False]
    assert parse_window("10<lam<100").mask(v).tolist() == [False, False, False, False]


@pytest.mark.parametrize("expr", ["1e-3<lam<1e-6", "lam", "1<lam>2"])
def test_window_empty_or_malformed_is_refused(expr):
    with pytest.raises(ParameterError, match="window"):
        parse_window(expr)


def test_parse_window_rejects():
    with pytest.raises(ParameterError, match="window"):
        parse_window("lam")


@pytest.fixture(scope="module")
def r_sweep(tmp_path_factory):
    from leidensweep.config import loads
    from leidensweep.sweep import run

    out = tmp_path_factory.mktemp("fit") / "r.nc"
    cfg = loads('[scene]\nmodel = \"halfspace\"\npreset = "fast"\n[material]\nE = "50 kPa"\n[grid]\n'
                'R = { log = ["0.05 mm", "200 mm"], num = 40 }\n', name="r")
    run(cfg, out, workers=2, quiet=True)
    return xr.open_dataset(out)


def test_dimensional_exponents_from_r_sweep(r_sweep):
    rows = {(r.quantity, r.regime, r.fit): r for r in fit_dataset(r_sweep, include_invalid=True)}  # the fit rule, not validity, is tested here
    c = rows[("h_center_m", "hertz", "line")]
    assert c.theory == pytest.approx(7 / 12)
    assert abs(c.exponent - 7 / 12) < 0.005  # finite-lambda bias documented in docs/fitting.md
    n = rows[("h_neck_m", "hertz", "corrected")]
    assert n.theory == pytest.approx(43 / 96) and abs(n.exponent - 43 / 96) < 0.006
    rg = rows[("h_center_m", "rigid", "line")]
    assert rg.theory == pytest.approx(-0.5) and abs(rg.exponent + 0.5) < 3e-3
    # the line fit of the neck sits above 43/96 (biased), the corrected one closer
    nl = rows[("h_neck_m", "hertz", "line")]
    assert abs(n.exponent - 43 / 96) < abs(nl.exponent - 43 / 96)


def test_window_override(r_sweep):
    rows = fit_dataset(r_sweep, window="lam<1e-7", include_invalid=True)
    assert rows and all(r.regime == "hertz" for r in rows)  # no rigid point has lam < 1e-7
