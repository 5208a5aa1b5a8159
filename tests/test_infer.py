"""`leidensweep infer`: material parameters from synthetic measurements.

The synthetic data are direct solves of the halfspace model at each sphere's own
parameters (no table, no interpolation: the data sit on the solver's own nodes), with
Gaussian noise of known sigma; the fit evaluates the model through its lambda table, so
recovering the truth also checks the table against independent solves.
"""

import json

import numpy as np
import pytest

from leidensweep import solve
from leidensweep.infer import infer
from leidensweep.lambda_table import LambdaTable
from leidensweep.measurements import Observations
from leidensweep.scene import Scene

E0, DT0 = 30e3, 140.0
SIG_H = 0.1e-6      # heights: 0.1 um on 8-25 um
SIG_P = 0.3e-6      # profiles
R_H = np.geomspace(2e-3, 20e-3, 20)
R_P = np.geomspace(3e-3, 15e-3, 10)


@pytest.fixture(scope="module")
def truth_heights():
    sols = [solve(R=float(r), E=E0, delta_T=DT0, model="halfspace") for r in R_H]
    return np.array([s.h_center_m for s in sols]), np.array([s.h_neck_m for s in sols])


@pytest.fixture(scope="module")
def truth_profiles():
    sph, r, h = [], [], []
    for j, Rj in enumerate(R_P):
        s = solve(R=float(Rj), E=E0, delta_T=DT0, model="halfspace")
        k = np.nonzero(s.r < 1.4)[0][::8]  # every 8th node up to 1.4 l_H: ~40 points
        sph += [j] * k.size
        r += list(s.r[k] * s.l_H)
        h += list(s.h[k] * s.delta_H)
    return np.array(sph), np.array(r), np.array(h)


def heights_obs(hc, hn, rng, which=("h_center", "h_neck"), sigma=SIG_H):
    sph, q, y = [], [], []
    for name, v in (("h_center", hc), ("h_neck", hn)):
        if name in which:
            sph += list(range(R_H.size))
            q += [name] * R_H.size
            y += list(v + sigma * rng.standard_normal(v.size))
    n = len(y)
    return Observations("heights", R_H, tuple(map(str, range(R_H.size))), np.array(sph), np.array(q),
                        np.full(n, np.nan), np.array(y), np.full(n, sigma))


def profile_obs(sph, r, h, rng, sigma=SIG_P):
    return Observations("profiles", R_P, tuple(map(str, range(R_P.size))), sph, np.full(sph.size, "h"), r,
                        h + sigma * rng.standard_normal(h.size), np.full(h.size, sigma))


def test_table_matches_direct_solves():
    """The lambda table (continuation, cubic splines in ln lambda) against independent solves
    between its nodes: heights to 1e-5, profiles to 2e-3 (the default preset's own mesh
    error: the solver's nodes depend on its starting guess)."""
    t = LambdaTable(Scene(model="halfspace"), profiles=True)
    for lam in (3.3e-9, 4.7e-6, 2.2e-3):
        s = solve(lam)
        hc, hn = t.heights(np.array([lam]))
        assert abs(hc[0] / s.h_center - 1) < 1e-5 and abs(hn[0] / s.h_neck - 1) < 1e-5
        k = s.r < 2
        assert np.max(np.abs(t.profile(lam, s.r[k]) / s.h[k] - 1)) < 2e-3


@pytest.mark.parametrize("lam", [10 ** 19.97, 10 ** -19.97])
def test_the_table_stays_inside_the_lambda_range_at_its_ends(lam):
    """Within the table's padding of either end of the accepted lambda range (1e-20 ... 1e20)
    the table solves no node outside it (before, its padding asked for lambda > 1e20 and the fit
    was refused with "set --start"), and its one-sided end interval still meets direct solves."""
    t = LambdaTable(Scene(model="halfspace"), profiles=False)
    hc, hn = t.heights(np.array([lam]))
    assert all(-320 <= k <= 320 for k in t.nodes)   # nodes at 10^(k/16): 1e-20 ... 1e20
    s = solve(lam)
    assert abs(hc[0] / s.h_center - 1) < 1e-4 and abs(hn[0] / s.h_neck - 1) < 1e-4


def test_many_rows_of_few_spheres_cost_what_the_spheres_cost(truth_heights):
    """Each of 20 spheres measured 500 times, with sigma sqrt(500) each: the same chi^2 as the
    20 rows, so the same estimate, error and solves; spheres of one radius are one scene,
    solved once (10^6 rows of 20 radii: 30 s, against over 300 s before)."""
    hc, hn = truth_heights
    one = heights_obs(hc, hn, np.random.default_rng(7))
    k = 500
    idx = np.concatenate([np.nonzero(one.sphere == j)[0] for j in range(R_H.size)])
    copies = np.repeat(idx, k)                         # each measured value k times, sphere j*k + c
    new_sphere = one.sphere[copies] * k + np.tile(np.arange(k), idx.size)
    many = Observations("heights", np.repeat(R_H, k), tuple(map(str, range(R_H.size * k))), new_sphere,
                        one.quantity[copies], one.r[copies], one.y[copies], one.sigma[copies] * np.sqrt(k))
    a = infer(one, ["E"], {"delta_T": DT0}, model="halfspace", intervals=False)
    b = infer(many, ["E"], {"delta_T": DT0}, model="halfspace", intervals=False)
    assert b.converged and b.dof == 2 * R_H.size * k - 1
    assert b.parameters["E"].value == pytest.approx(a.parameters["E"].value, rel=1e-7)
    assert b.parameters["E"].stderr == pytest.approx(a.parameters["E"].stderr, rel=1e-6)
    assert b.chi2 == pytest.approx(a.chi2, rel=1e-6) and b.model_used == {"halfspace:default": R_H.size * k}


def test_recovers_E_heights(truth_heights):
    """delta_T fixed: E within its error bar, chi^2/dof near 1, Jacobian error near the
    profile-likelihood half-width (one parameter, nearly linear)."""
    hc, hn = truth_heights
    res = infer(heights_obs(hc, hn, np.random.default_rng(7)), ["E"], {"delta_T": DT0}, model="halfspace")
    p = res.parameters["E"]
    assert res.converged and res.dof == 39
    assert abs(p.value - E0) < 3 * p.stderr
    lo, hi = p.interval
    assert lo < p.value < hi and (hi - lo) / 2 == pytest.approx(p.stderr, rel=0.1)
    assert 0.5 < res.chi2_per_dof < 1.6  # 39 dof: 1 +- 0.23
    assert res.model_used == {"halfspace:default": 20}  # the rung label, as solve and sweeps name it


def test_wrong_fixed_parameter_shows_in_chi2(truth_heights):
    """delta_T fixed 30 % off: the fit cannot absorb it into E (contact and neck scale
    differently with the two), and chi^2/dof >> 1, with a warning."""
    hc, hn = truth_heights
    res = infer(heights_obs(hc, hn, np.random.default_rng(7)), ["E"], {"delta_T": 0.7 * DT0}, model="halfspace")
    from scipy.stats import chi2

    assert res.chi2_per_dof > 3 and chi2.sf(res.chi2, res.dof) < 1e-9  # correct model: 1 +- 0.23
    assert any("chi^2/dof" in w for w in res.warnings)


def test_contact_alone_degenerate_neck_breaks_it(truth_heights):
    """E and delta_T together: from contact heights alone nearly degenerate (reported);
    contact and neck heights together give finite intervals that cover the truth."""
    hc, hn = truth_heights
    rng = np.random.default_rng(11)
    only = infer(heights_obs(hc, hn, rng, which=("h_center",), sigma=0.3e-6), ["E", "delta_T"], model="halfspace")
    rho_only = only.correlation["E"]["delta_T"]
    assert abs(rho_only) > 0.99
    assert any("degenerate" in w or "identifiable" in w for w in only.warnings)
    both = infer(heights_obs(hc, hn, rng), ["E", "delta_T"], model="halfspace")
    assert abs(both.correlation["E"]["delta_T"]) < abs(rho_only)
    for k, true in (("E", E0), ("delta_T", DT0)):
        p = both.parameters[k]
        assert not any(p.interval_open) and np.isfinite(p.stderr)
        lo, hi = p.interval
        assert lo - 1.5 * (hi - lo) < true < hi + 1.5 * (hi - lo)  # covered within 2.5 sigma


def test_profiles_identify_both(truth_profiles):
    """Whole profiles fix l_H (the contact radius) and the film: E and delta_T with small
    errors and little correlation, intervals covering the truth within 3 sigma."""
    sph, r, h = truth_profiles
    res = infer(profile_obs(sph, r, h, np.random.default_rng(5)), ["E", "delta_T"], model="halfspace")
    assert res.converged
    assert abs(res.correlation["E"]["delta_T"]) < 0.9
    for k, true in (("E", E0), ("delta_T", DT0)):
        p = res.parameters[k]
        assert abs(p.value - true) < 3 * p.stderr
    assert 0.7 < res.chi2_per_dof < 1.3


def _coverage(make, n_seeds=200):
    """(fraction of seeds whose interval covers E0, the same for the Jacobian error bar,
    mean chi^2 / its expectation dof, its standard error)."""
    inside = inside_se = 0
    chi2, dof = [], None
    for seed in range(n_seeds):
        res = infer(make(np.random.default_rng(1000 + seed)), ["E"], {"delta_T": DT0}, model="halfspace")
        p = res.parameters["E"]
        inside += p.interval[0] <= E0 <= p.interval[1]
        inside_se += abs(p.value - E0) <= p.stderr
        chi2.append(res.chi2)
        dof = res.dof
    return inside / n_seeds, inside_se / n_seeds, np.mean(chi2) / dof, np.sqrt(2.0 / dof / n_seeds)


@pytest.mark.slow
def test_coverage_heights(truth_heights):
    """The 1-sigma profile-likelihood interval (and the Jacobian error bar) covers the truth
    in 68 +- 5 % of 200 seeds, and chi^2/dof averages to 1 within 3 of its standard errors."""
    hc, hn = truth_heights
    frac, frac_se, chi, se = _coverage(lambda rng: heights_obs(hc, hn, rng))
    assert 0.63 <= frac <= 0.73 and 0.63 <= frac_se <= 0.73, (frac, frac_se)
    assert abs(chi - 1) < 3 * se, (chi, se)


@pytest.mark.slow
def test_coverage_profiles(truth_profiles):
    sph, r, h = truth_profiles
    frac, frac_se, chi, se = _coverage(lambda rng: profile_obs(sph, r, h, rng))
    assert 0.63 <= frac <= 0.73 and 0.63 <= frac_se <= 0.73, (frac, frac_se)
    assert abs(chi - 1) < 3 * se, (chi, se)


def test_cli_json_and_figure(truth_heights, tmp_path, capsys):
    hc, hn = truth_heights
    rng = np.random.default_rng(3)
    lines = ["R [mm],h_center [um],h_neck [um],sigma [um]"]
    for R, a, b in zip(R_H, hc + SIG_H * rng.standard_normal(20), hn + SIG_H * rng.standard_normal(20)):
        lines.append(f"{R * 1e3:.9g},{a * 1e6:.9g},{b * 1e6:.9g},{SIG_H * 1e6:.9g}")
    (tmp_path / "h.csv").write_text("\n".join(lines) + "\n")
    from leidensweep.cli import main

    code = main(["infer", str(tmp_path / "h.csv"), "--fit", "E", "--fixed", f"delta_T={DT0}", "--model", "halfspace",
                 "--format", "json", "-o", str(tmp_path / "out")])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    out = json.loads(cap.out)
    assert {"parameters", "correlation", "chi2", "dof", "converged", "model_used"} <= set(out)
    e = out["parameters"]["E"]
    assert {"value", "stderr", "interval"} <= set(e) and abs(e["value"] - E0) < 4 * e["stderr"]
    assert (tmp_path / "out" / "infer.png").stat().st_size > 1000
    assert json.loads((tmp_path / "out" / "infer.json").read_text())["dof"] == out["dof"]


@pytest.mark.parametrize("kind", ["heights", "profiles"])
def test_figure_layout(kind, truth_heights, truth_profiles, tmp_path):
    """The data-vs-model figure passes the layout check (nothing hidden under its legend)."""
    from leidensweep import fit_figures, plotting

    rng = np.random.default_rng(2)
    obs = heights_obs(*truth_heights, rng) if kind == "heights" else profile_obs(*truth_profiles, rng)
    res = infer(obs, ["E"], {"delta_T": DT0}, model="halfspace", intervals=False)
    fit_figures.infer_figure(obs, res, tmp_path, name=f"infer_{kind}")
    assert not any(plotting.CHECKS[f"infer_{kind}"].values()), plotting.CHECKS[f"infer_{kind}"]


@pytest.mark.slow
def test_auto_uses_the_finite_sphere_and_recovers_E():
    """Data from direct finite-sphere solves (l_H/R ~ 0.15, where the half-space error is
    ~1 %): `auto` picks fem for every sphere and recovers E within its error, while the
    halfspace model, fitted to the same data, is biased by many standard errors."""
    R = np.geomspace(4e-3, 12e-3, 4)
    sols = [solve(R=float(r), E=E0, delta_T=DT0, model="fem") for r in R]
    rng = np.random.default_rng(4)
    sig = 0.02e-6  # a precise experiment: the half-space model's ~1 % bias is then ~10 sigma
    y = np.r_[[s.h_center_m for s in sols], [s.h_neck_m for s in sols]] + sig * rng.standard_normal(8)
    obs = Observations("heights", R, tuple(map(str, range(4))), np.r_[np.arange(4), np.arange(4)],
                       np.array(["h_center"] * 4 + ["h_neck"] * 4), np.full(8, np.nan), y, np.full(8, sig))
    fem = infer(obs, ["E"], {"delta_T": DT0}, model="auto", intervals=False, workers=2)
    assert fem.model_used == {"fem": 4} and fem.converged
    p = fem.parameters["E"]
    assert abs(p.value - E0) < 3 * p.stderr
    hs = infer(obs, ["E"], {"delta_T": DT0}, model="halfspace", intervals=False)
    assert abs(hs.parameters["E"].value - E0) > 5 * hs.parameters["E"].stderr


@pytest.mark.slow
def test_exact_degeneracy_E_nu(truth_heights):
    """E and nu enter only through E / (1 - nu^2): nu is not bounded (open interval, a
    warning), and E's profile interval is the range that nu in [-0.99, 0.5] can
    compensate, E* (1 - 0.5^2) .. E* (nu = 0): a ratio of 4/3 (the Jacobian error is
    meaningless here)."""
    hc, hn = truth_heights
    res = infer(heights_obs(hc, hn, np.random.default_rng(8)), ["E", "nu"], {"delta_T": DT0}, model="halfspace")
    assert all(res.parameters["nu"].interval_open)
    lo, hi = res.parameters["E"].interval
    assert hi / lo == pytest.approx(4 / 3, rel=0.02)
    assert any("not separately identifiable" in w for w in res.warnings)


# -- hostile inputs --------------------------------------------------------------------------
@pytest.mark.parametrize("start,field", [({"E": 0.0}, "--start E"), ({"E": -5.0}, "--start E"),
                                         ({"E": float("inf")}, "--start E")])
def test_start_outside_the_domain_is_refused(truth_heights, start, field):
    from leidensweep.errors import ParameterError

    hc, hn = truth_heights
    with pytest.raises(ParameterError) as e:
        infer(heights_obs(hc, hn, np.random.default_rng(1)), ["E"], {"delta_T": DT0}, model="halfspace", start=start)
    assert e.value.field == field


def test_start_of_nu_outside_its_range_is_refused_not_clipped(truth_heights):
    from leidensweep.errors import ParameterError

    hc, hn = truth_heights
    with pytest.raises(ParameterError, match="-0.99 <= nu <= 0.5"):
        infer(heights_obs(hc, hn, np.random.default_rng(1)), ["nu"], {"delta_T": DT0, "E": E0},
              model="halfspace", start={"nu": 0.7})


def test_estimate_at_the_search_box_is_not_converged(truth_heights):
    """Started at E = 5 Pa the search box (a factor 1e3 each way) ends at 5 kPa, short of
    the truth (30 kPa): the estimate sits on the box's edge, and the result says it is not
    converged and why, instead of reporting the box as the answer."""
    hc, hn = truth_heights
    res = infer(heights_obs(hc, hn, np.random.default_rng(2)), ["E"], {"delta_T": DT0}, model="halfspace",
                start={"E": 5.0}, intervals=False)
    assert res.parameters["E"].value == pytest.approx(5e3, rel=1e-3)
    assert not res.converged and "edge of the search box" in res.message


def test_work_estimate_and_cap(truth_heights):
    """A fit says what it read before any model work, estimates its work from a timed model
    evaluation before fitting, prints it, and refuses (one error naming --max-time) when it
    exceeds the cap."""
    from leidensweep.errors import ParameterError

    hc, hn = truth_heights
    lines = []
    obs = heights_obs(hc, hn, np.random.default_rng(3))
    with pytest.raises(ParameterError) as e:
        infer(obs, ["E"], {"delta_T": DT0}, model="halfspace", max_time_s=1e-9)
    assert e.value.field == "--max-time" and "model evaluations" in str(e.value)
    res = infer(obs, ["E"], {"delta_T": DT0}, model="halfspace", progress=lines.append, intervals=False)
    assert res.converged
    assert lines[0].startswith("infer: read 20 sphere(s)") and "20 distinct radii" in lines[0]
    assert lines[1].startswith("infer: 20 sphere(s)") and "estimated" in lines[1]
    assert any("fitted in" in ln for ln in lines[2:])


def test_infer_refuses_a_model_without_a_steady_gap():
    """A drop's result is where a run ended, not a steady state: infer refuses model drop in
    one line, before reading the data."""
    from leidensweep.errors import ParameterError
    from leidensweep.infer import check_options

    with pytest.raises(ParameterError, match="steady model"):
        check_options(["E"], {}, model="drop")
