"""Experiment design: the vectorised Monte Carlo against the delta-method slope error."""


import numpy as np
import pytest

from leidensweep import power


def test_slope_spread_matches_delta_method():
    R_t = np.geomspace(1e-3, 3e-2, 50)
    h_t = 12e-6 * (R_t / 7e-3) ** (43 / 96)
    rng = np.random.default_rng(3)
    n, sigma = 20, 0.2e-6
    th, dropped = power.slopes(R_t, h_t, n, sigma, 20000, rng)
    R = np.geomspace(2e-3, 20e-3, n)
    h = 12e-6 * (R / 7e-3) ** (43 / 96)
    x = np.log(R) - np.log(R).mean()
    predicted = np.sqrt(np.sum(x**2 * (sigma / h) ** 2)) / np.sum(x**2)
    assert dropped == 0
    assert th.std() == pytest.approx(predicted, rel=0.03)
    assert th.mean() == pytest.approx(43 / 96, abs=3 * predicted / np.sqrt(th.size) + 2e-4)


def test_power_grid_monotone():
    R_t = np.geomspace(1e-3, 3e-2, 50)
    h_t = 12e-6 * (R_t / 7e-3) ** (43 / 96)
    res = power.power_grid(R_t, h_t, ns=[5, 10, 20, 40], sigmas=[0.3e-6, 1e-6, 3e-6], n_sims=4000)
    assert np.all(np.diff(res.Sigma, axis=0) > 0)   # more points, more power
    assert np.all(np.diff(res.Sigma, axis=1) < 0)   # more noise, less power
    # the Monte-Carlo slopes are unbiased where the noise is small (log nearly linear):
    # the mean sits within 4 standard errors of the true exponent
    j = 0
    for i in range(len(res.ns)):
        assert abs(res.mean[i, j] - 43 / 96) < 4 * res.std[i, j] / np.sqrt(4000)
    assert res.n_needed(0.3e-6) is not None


def test_power_cli(tmp_path, capsys):
    from leidensweep.cli import main
    from leidensweep.config import loads
    from leidensweep.sweep import run

    data = tmp_path / "s2.nc"
    run(loads('[scene]\nmodel = \"halfspace\"\npreset = "fast"\n[grid]\nR = { log = ["2 mm", "20 mm"], num = 8 }\n', name="s2"),
        data, workers=1, quiet=True)
    code = main(["power", str(data), "-o", str(tmp_path / "res"), "--figdir", str(tmp_path / "fig"), "--n-sims", "500"])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert (tmp_path / "res" / "power.csv").exists() and (tmp_path / "fig" / "figS2.png").stat().st_size > 1000
    assert "3 Sigma" in out.out
