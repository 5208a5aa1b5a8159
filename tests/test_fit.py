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
    rows = {(r.quantity, r.regime, r.fit): r for r in fit_dataset(r_sweep, include_invalid=True, mesh_check=False)}  # the fit rule is tested here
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
    rows = fit_dataset(r_sweep, window="lam<1e-7", include_invalid=True, mesh_check=False)
    assert rows and all(r.regime == "hertz" for r in rows)  # no rigid point has lam < 1e-7


# -- asymptotic exponents: lambda -> 0 with the leading correction -----------------------
@pytest.mark.parametrize("a,b,w,lo,hi", [(9 / 32, -0.3, 0.1, 1e-14, 1e-6), (9 / 32, 0.5, 0.2, 1e-12, 1e-5),
                                         (3 / 32, 1.0, 0.15, 1e-14, 1e-6), (0.25, -0.2, 0.3, 1e-10, 1e-4),
                                         (0.25, 0.05, 0.5, 1e-14, 1e-8)])
def test_asymptotic_exponent_recovers_synthetic_law(a, b, w, lo, hi):
    """h = C lam^a (1 + b lam^w): the extrapolated limit recovers a, and its error bar
    covers it, for several corrections and windows."""
    from leidensweep.fit import asymptotic_exponent

    lam = np.geomspace(lo, hi, 25)
    h = 1.7 * lam**a * (1 + b * lam**w)
    asy = asymptotic_exponent(lam, h, "hertz")
    assert np.isfinite(asy.exponent), asy.note
    assert abs(asy.exponent - a) < max(2 * asy.stderr, 1e-6), (asy.exponent, asy.stderr)
    assert asy.stderr < 0.02


def test_asymptotic_exponent_rigid_end_and_refusals():
    from leidensweep.fit import asymptotic_exponent

    lam = np.geomspace(1e2, 1e8, 20)
    h = 2.1 * lam**0.5 * (1 + 0.7 * lam**-0.75)
    asy = asymptotic_exponent(lam, h, "rigid")
    assert abs(asy.exponent - 0.5) < max(2 * asy.stderr, 1e-6)
    few = asymptotic_exponent(lam[:4], h[:4], "rigid")
    assert np.isnan(few.exponent) and "cannot extrapolate" in few.note
    # a window far from its asymptote: the correction dominates at its near end
    lam2 = np.geomspace(1e-3, 1e-1, 12)
    far = asymptotic_exponent(lam2, lam2**0.25 * (1 + 5 * lam2**0.05), "hertz")
    assert np.isnan(far.exponent) and "cannot extrapolate" in far.note


def test_rigid_regime_has_no_neck_rows(r_sweep):
    rows = fit_dataset(r_sweep, include_invalid=True, mesh_check=False)
    assert not [r for r in rows if r.regime == "rigid" and r.quantity != "h_center" and r.quantity != "h_center_m"]
    assert any(r.regime == "rigid" and r.fit == "asymptotic" for r in rows)


@pytest.fixture(scope="module")
def hertz_sweeps(tmp_path_factory):
    from leidensweep.config import loads
    from leidensweep.sweep import run

    tmp = tmp_path_factory.mktemp("asy")
    run(loads("[scene]\nmodel = \"halfspace\"\n[grid]\nlam = { log = [1e-14, 1e-6], num = 25 }\n", name="l"),
        tmp / "l.nc", workers=2, quiet=True)

    def r_sweep():  # every point physically valid: E = 5 MPa, R = 0.3-3 m, l_H/R 0.11-0.24
        run(loads("[scene]\nmodel = \"halfspace\"\n[material]\nE = \"5 MPa\"\n[grid]\nR = { log = [\"0.3 m\", \"3 m\"], num = 25 }\n",
                  name="r"), tmp / "r.nc", workers=2, quiet=True)
        return xr.open_dataset(tmp / "r.nc")

    return (lambda: xr.open_dataset(tmp / "l.nc")), r_sweep


# both slow (11 s and more with their sweeps): the asymptotic rows are recomputed in make test
# by tests/test_readme.py (the shipped fit tables)
@pytest.mark.slow
@pytest.mark.parametrize("which", [0, 1])
def test_asymptotic_rows_on_solver_data(hertz_sweeps, which):
    """lambda -> 0 limits of the halfspace solution: contact within 5e-4 of its law, neck
    within 1.5e-3, neck pressure within 4e-3, each inside 2 of its total errors."""
    ds = hertz_sweeps[which]()
    if which == 1:
        assert int(ds.valid.sum()) == ds.valid.size
    rows = {r.quantity: r for r in fit_dataset(ds) if r.fit == "asymptotic" and r.regime == "hertz"}
    for q, tol in (("h_center", 5e-4), ("h_neck", 1.5e-3), ("p_neck", 4e-3)):
        r = rows[q]
        assert r.compare and abs(r.bias) < tol, (q, r.bias)
        assert abs(r.bias) <= 2 * r.stderr, (q, r.bias, r.stderr)
        assert r.stderr == pytest.approx(np.hypot(r.stat_err, r.sys_err))
        assert "mesh:" in r.note


@pytest.mark.slow  # 10 s, a 30-point sweep (the shipped tables' asymptotic rows: tests/test_readme.py)
def test_r_axis_contact_error_covers_the_law(tmp_path):
    """An R sweep at E = 2 MPa (R 0.1-2 m, lambda 5e-14..2e-8): the local exponent of the
    contact height still drifts there and no power-law correction resolves it (w runs to
    its bound), so the asymptotic row's error includes that drift; before, it reported
    0.58320 +- 3.2e-5 against 7/12 (4 sigma)."""
    from leidensweep.config import loads
    from leidensweep.sweep import run

    run(loads("[scene]\nmodel = \"halfspace\"\n[material]\nE = \"2 MPa\"\n[grid]\n"
              "R = { log = [\"0.1 m\", \"2 m\"], num = 30 }\n", name="r2"), tmp_path / "r.nc", workers=2, quiet=True)
    with xr.open_dataset(tmp_path / "r.nc") as ds:
        rows = {r.quantity: r for r in fit_dataset(ds, include_invalid=True)
                if r.fit == "asymptotic" and r.regime == "hertz"}
    r = rows["h_center_m"]
    assert r.theory == pytest.approx(7 / 12)
    assert abs(r.bias) <= 2 * r.stderr, (r.exponent, r.stderr, r.note)
    assert "at its bound" in r.note and r.stderr < 3e-4


def test_an_axis_with_non_positive_coordinates_is_refused(tmp_path):
    """A Poisson-ratio sweep through zero has no log-log slope: one line naming the axis and
    exit status 2, not a NaN table and exit 0."""
    from leidensweep.cli import main
    from leidensweep.config import loads
    from leidensweep.sweep import run

    out = tmp_path / "nu.nc"
    cfg = loads('[scene]\nmodel = "halfspace"\npreset = "fast"\n[material]\nR = "7 mm"\n[grid]\nnu = [-0.2, 0.0, 0.3]\n',
                name="nu")
    assert run(cfg, out, workers=1, quiet=True).exit_code == 0
    assert main(["fit", str(out), "-o", str(tmp_path / "res"), "--quiet"]) == 2
