"""Every figure renders from datasets alone (PNG and PDF), and `leidensweep fit` writes its tables."""

import json
import shutil

import numpy as np
import pytest

from leidensweep.config import loads
from leidensweep.sweep import run

CONFIGS = {
    "fig3": "[scene]\nmodel = \"halfspace\"\npreset = \"fast\"\n[grid]\nlam = [1e-2, 1e-5, 1e-8]\n",
    "crossover": "[scene]\nmodel = \"halfspace\"\npreset = \"fast\"\n[grid]\nlam = { log = [1e-10, 1e5], num = 16 }\n",
    "fig2b": "[scene]\nmodel = \"halfspace\"\npreset = \"fast\"\n[material]\nR = \"40 mm\"\n[grid]\nE = { log = [1e3, 1e14], num = 12 }\n",
    "fig2c": "[scene]\nmodel = \"halfspace\"\npreset = \"fast\"\n[grid]\nR = { log = [\"0.05 mm\", \"100 mm\"], num = 12 }\n",
    "figS3": "[scene]\nmodel = \"halfspace\"\npreset = \"fast\"\n[grid]\nR = { log = [\"1 mm\", \"100 mm\"], num = 10 }\n",
}


@pytest.fixture(scope="module")
def datadir(tmp_path_factory):
    d = tmp_path_factory.mktemp("data")
    for name, text in CONFIGS.items():
        run(loads(text, name=name), d / f"{name}.nc", workers=2, quiet=True)
    return d


def test_figures_command(datadir, tmp_path, capsys):
    """`leidensweep figures` (in this process) draws every figure, and each passes the layout
    check: no data point or curve vertex inside the axes under a legend or a text box, no two
    boxes overlapping (plotting.layout_problems)."""
    from leidensweep import plotting
    from leidensweep.cli import main

    plotting.CHECKS.clear()
    assert main(["figures", "--data", str(datadir), "-o", str(tmp_path)]) == 0
    for name in ("fig2a", "fig2b", "fig2c", "fig3", "fig3_detail", "figS3", "crossover", "exponents"):
        for ext in ("png", "pdf"):
            f = tmp_path / f"{name}.{ext}"
            assert f.exists() and f.stat().st_size > 1000, f
    assert {"fig2a", "fig3", "fig3_detail", "fig2b", "fig2c", "figS3", "crossover", "exponents"} <= set(plotting.CHECKS)
    bad = {k: v for k, v in plotting.CHECKS.items() if any(v.values())}
    assert not bad, bad


def _subset(datadir, tmp_path, names, as_names=None):
    d = tmp_path / "data"
    d.mkdir()
    for name, as_name in zip(names, as_names or names):
        shutil.copy(datadir / f"{name}.nc", d / f"{as_name}.nc")
    return d


def test_figures_on_two_workers_are_the_serial_ones(datadir, tmp_path):
    """The catalogue drawn on two worker processes gives the same files, byte for byte, and
    the same layout checks (sent back to this process) as drawn here, one after the other."""
    from leidensweep import plotting
    from leidensweep.reports import draw_figures

    d = _subset(datadir, tmp_path, ["fig2c", "figS3"])
    out, checks = {}, {}
    for w in (1, 2):
        plotting.CHECKS.clear()
        paths = draw_figures(d, tmp_path / f"w{w}", workers=w)
        out[w] = {p.name: p.read_bytes() for p in paths if p.suffix == ".png"}
        checks[w] = dict(plotting.CHECKS)
    assert set(out[1]) == {"fig2c.png", "figS3.png"}
    assert out[1] == out[2]
    assert checks[1] == checks[2] and set(checks[1]) == {"fig2c", "figS3"}


def test_wrong_dataset_in_a_worker_is_one_line(datadir, tmp_path, capsys):
    """A dataset under a figure's name that is not its sweep (a lambda sweep as fig2c) is
    refused in one line naming the file, from inside a pool worker."""
    from leidensweep.cli import main

    d = _subset(datadir, tmp_path, ["fig3", "figS3"], ["fig2c", "figS3"])
    assert main(["figures", "--data", str(d), "-o", str(tmp_path / "out"), "--workers", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fig2c.nc" in err[0] and "not the dataset of this figure" in err[0], err


def test_fit_command_tables(datadir, tmp_path, capsys):
    """`leidensweep fit` (in this process) writes the three tables and its overview figure,
    which passes the layout check."""
    from leidensweep import plotting
    from leidensweep.cli import main

    plotting.CHECKS.clear()
    assert main(["fit", str(datadir / "fig2c.nc"), "-o", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "fig2c_fit.json").read_text())
    keys = {"quantity", "axis", "regime", "window", "n", "exponent", "stderr", "theory", "deviation_sigma"}
    assert rows and keys <= set(rows[0])
    assert (tmp_path / "fig2c_fit.csv").exists() and (tmp_path / "fig2c_fit.md").exists()
    assert "| h_center_m | R | hertz |" in capsys.readouterr().out
    for ext in ("png", "pdf"):
        assert (tmp_path / f"fig2c_fit.{ext}").stat().st_size > 1000
    assert not any(plotting.CHECKS["fig2c_fit"].values()), plotting.CHECKS["fig2c_fit"]


def test_fit_bad_window_one_line(datadir, capsys):
    from leidensweep.cli import main

    assert main(["fit", str(datadir / "fig2c.nc"), "--window", "lam"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "window" in err



def test_layout_check_can_fail():
    from leidensweep import plotting

    fig, ax = plotting.subplots(figsize=(3, 3))
    ax.plot(np.linspace(0, 1, 50), np.linspace(0, 1, 50), "o", label="data under its own legend")
    ax.legend(loc="center", fontsize=20)
    assert plotting.layout_problems(fig)["under_legend"] > 0


def test_inset_check_can_fail():
    """An inset over the data is counted (fig3 draws its collapses as insets)."""
    from leidensweep import plotting

    fig, ax = plotting.subplots(figsize=(3, 3))
    ax.plot(np.linspace(0, 1, 50), np.linspace(0, 1, 50), "-")
    ax.inset_axes([0.3, 0.3, 0.4, 0.4])
    assert plotting.layout_problems(fig)["under_inset"] > 0
