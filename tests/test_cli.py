"""The command line: contracts of docs/datasets.md and one-line errors without tracebacks."""

import json
import subprocess
import sys

import pytest

KEYS = {"lam", "h_center", "h_neck", "r_neck", "h0", "p_max", "converged", "iterations",
        "wall_time_s", "model"}
DIM_KEYS = {"l_H", "delta_H", "P_H", "h_center_m", "h_neck_m"}


def run(*args):
    return subprocess.run([sys.executable, "-m", "leidensweep.cli", *args],
                          capture_output=True, text=True, timeout=120)


def test_json_nondimensional():
    """Through the console script's module, in its own process (the other tests run the CLI
    in this process: no Python start-up each)."""
    p = run("solve", "--lambda", "1e-6", "--format", "json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert KEYS <= set(d) and d["converged"] and d["model"] == "halfspace"
    assert d["lam"] == 1e-6


@pytest.mark.parametrize("model", ["rigid", "hertz", "halfspace"])
def test_json_dimensional(model, cli):
    p = cli("solve", "--R", "7e-3", "--E", "50e3", "--model", model, "--format", "json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert (KEYS | DIM_KEYS) <= set(d)
    # Table S1 computed here, independently of the package: F, l_H, delta_H, P_H
    import math

    F = 4 * math.pi / 3 * 1000 * 9.81 * 7e-3**3
    l_H = (3 * (1 - 0.25) * F * 7e-3 / (4 * 50e3)) ** (1 / 3)
    assert d["l_H"] == pytest.approx(l_H, rel=1e-12)
    assert d["delta_H"] == pytest.approx(l_H**2 / 7e-3, rel=1e-12)
    assert d["P_H"] == pytest.approx(3 * F / (2 * math.pi * l_H**2), rel=1e-12)


def test_text_summary_in_micrometres(cli):
    p = cli("solve", "--R", "7e-3", "--E", "50e3")
    assert p.returncode == 0
    assert "contact height" in p.stdout and " um" in p.stdout


@pytest.mark.parametrize(
    "args,field",
    [(["--R", "7e-3", "--E", "-5"], "E"), (["--R", "7e-3", "--nu", "0.6"], "nu"),
     (["--lambda", "0"], "lambda"), (["--lambda", "-1"], "lambda"),
     (["--lambda", "1", "--model", "foo"], "--model"), (["--lambda", "abc"], "--lambda"),
     (["--lambda", "1", "--R", "1e-3"], "lambda"), (["--lambda", "1", "--preset", "x"], "--preset")],
)
def test_bad_input_one_line(args, field, cli):
    p = cli("solve", *args)
    assert p.returncode != 0
    assert "Traceback" not in p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, p.stderr
    assert field in lines[0]
    assert p.stdout == ""


def test_save_profile(tmp_path, cli):
    import xarray as xr

    out = tmp_path / "profile.nc"
    p = cli("solve", "--R", "7e-3", "--E", "50e3", "--save", str(out))
    assert p.returncode == 0, p.stderr
    ds = xr.open_dataset(out)
    for v in ("r", "h", "p", "h_center", "l_H", "E", "R"):
        assert "units" in ds[v].attrs and "long_name" in ds[v].attrs
    assert ds.h.dims == ("node",)
    assert ds.attrs["model"] == "halfspace" and "leidensweep_version" in ds.attrs
    # the profile read back from disk carries the weight: 3 int r P dr = 1 (trapezoid)
    import numpy as np

    r, p = ds.r.values, ds.p.values
    from scipy.integrate import trapezoid

    assert 3 * trapezoid(r * p, r) == pytest.approx(1.0, rel=2e-3)
    assert float(ds.p_neck) == pytest.approx(float(np.interp(float(ds.r_neck), r, p)), rel=1e-12)
    ds.close()


def test_help():
    for args in (["--help"], ["solve", "--help"]):
        p = run(*args)
        assert p.returncode == 0 and "Usage" in p.stdout


def one_line(p):
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert "Traceback" not in p.stderr and len(lines) == 1, p.stderr
    return lines[0]


class _Done:
    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


@pytest.fixture
def cli(capsys):
    """The CLI in this process (what `leidensweep ARGS` runs, without a Python start-up)."""
    from leidensweep.cli import main

    def call(*args):
        code = main(list(args))
        out = capsys.readouterr()
        return _Done(code, out.out, out.err)

    return call


@pytest.mark.parametrize("args", [["--lambda", "1e-100"], ["--E", "1e-60"], ["--lambda", "1e300"],
                                  ["--lambda", "1e-300", "--model", "rigid"],
                                  ["--lambda", "1e300", "--model", "hertz"]])
def test_lambda_outside_accepted_range_is_refused_at_once(args, cli):
    p = cli("solve", *args)  # before: a hang, an OverflowError, a ZeroDivisionError
    assert p.returncode == 2 and "1e-20 <= lambda <= 1e+20" in one_line(p)


def test_hertz_rung_far_outside_its_validity_has_no_neck(cli):
    p = cli("solve", "--lambda", "1e6", "--model", "hertz", "--format", "json")
    d = json.loads(p.stdout)
    assert d["r_neck"] == 0.0 and d["h_neck"] == d["h_center"] and "outside its validity" in d["message"]


def test_picard_divergence_is_a_message_not_a_warning(cli):
    # in this process every Python warning is an error (pyproject's filterwarnings)
    p = cli("solve", "--lambda", "1e-4", "--method", "picard")
    assert p.returncode == 3 and "Warning" not in p.stderr and "nan" not in p.stdout
    assert "NOT CONVERGED" in p.stdout and "--relax" in p.stdout and "not a result" in p.stdout
    p = cli("solve", "--lambda", "1e-4", "--method", "picard", "--relax", "0.05", "--format", "json")
    assert p.returncode == 0, p.stdout
    newton = json.loads(cli("solve", "--lambda", "1e-4", "--format", "json").stdout)
    assert json.loads(p.stdout)["h_center"] == pytest.approx(newton["h_center"], rel=1e-6)


def _cfg(tmp_path, text, name="c.toml"):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


def test_run_refusals_are_one_line(tmp_path, cli):
    ok = _cfg(tmp_path, "[scene]\nmodel = \"rigid\"\n[grid]\nlam = [1.0, 2.0]\n")
    (tmp_path / "afile").write_text("x")
    cases = [
        (["run", "/dev/zero"], "regular file"),
        (["run", ok, "-o", ""], "output"),
        (["run", ok, "-o", str(tmp_path / "afile" / "x.nc")], "output"),
        (["run", ok, "--max-points", "1"], "--max-points"),
        (["run", _cfg(tmp_path, "[grid]\nE = [5e23]\n", "hugeE.toml")], "lambda"),
        (["run", _cfg(tmp_path, "[scene]\nmodel = \"fem\"\ngeometry = \"cylinder\"\n[grid]\nR = [0.01]\n",
                      "cyl.toml")], "cylinder"),
        (["solve", "--lambda", "1", "--save", str(tmp_path / "afile" / "x.nc")], "save"),
    ]
    for args, word in cases:
        p = cli(*args)
        assert p.returncode == 2, (args, p.stderr)
        assert word in one_line(p), (args, p.stderr)
        assert not list(tmp_path.glob(".*.part")), args


def test_fit_figures_power_refuse_foreign_or_empty_data(tmp_path, cli):
    import numpy as np
    import xarray as xr

    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(foreign)
    garbage = tmp_path / "garbage.nc"
    garbage.write_bytes(b"not a netCDF")
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "fig2c.nc").write_bytes(foreign.read_bytes())
    # a real sweep whose points all failed (iteration cap 1), and a 2-point one
    failed = _cfg(tmp_path, "[scene]\nmodel = \"halfspace\"\nmax_iter = 1\n[grid]\nlam = [1e-8, 1e-9, 1e-10]\n", "f.toml")
    assert cli("run", failed, "-o", str(tmp_path / "failed.nc"), "--quiet").returncode == 3
    two = _cfg(tmp_path, "[scene]\nmodel = \"rigid\"\n[grid]\nlam = [1e3, 1e4]\n", "two.toml")
    assert cli("run", two, "-o", str(tmp_path / "two.nc"), "--quiet").returncode == 0
    narrow = _cfg(tmp_path, "[scene]\nmodel = \"hertz\"\n[grid]\nR = [5e-3, 6e-3, 7e-3, 8e-3]\n", "n.toml")
    assert cli("run", narrow, "-o", str(tmp_path / "narrow.nc"), "--quiet").returncode == 0
    cases = [
        (["fit", str(foreign)], "leidensweep netCDF dataset"),
        (["fit", str(garbage)], "leidensweep netCDF dataset"),
        (["figures", "--data", str(tmp_path / "d")], "leidensweep netCDF dataset"),
        (["fit", str(tmp_path / "failed.nc")], "0 converged of 3"),
        (["fit", str(tmp_path / "two.nc")], ">= 3 converged"),
        (["fit", str(tmp_path / "two.nc"), "--window", "1e-3<lam<1e-6"], "window"),
        (["power", str(tmp_path / "narrow.nc")], "covering R = 2-20 mm"),
        (["power", str(tmp_path / "narrow.nc"), "--seed", "-1"], "seed"),
        (["power", str(tmp_path / "narrow.nc"), "--n-sims", "1000000000"], "n-sims"),
    ]
    for args, word in cases:
        p = cli(*args, "-o", str(tmp_path / "res")) if args[0] != "figures" else cli(*args, "-o", str(tmp_path / "f"))
        assert p.returncode == 2, (args, p.stderr)
        assert word in one_line(p), (args, p.stderr)


def test_fit_window_bound_inclusive(tmp_path, cli):
    cfg = _cfg(tmp_path, "[scene]\nmodel = \"rigid\"\n[grid]\nlam = [1e2, 1e3, 1e4, 1e5]\n")
    assert cli("run", cfg, "-o", str(tmp_path / "r.nc"), "--quiet").returncode == 0
    p = cli("fit", str(tmp_path / "r.nc"), "-o", str(tmp_path / "res"), "--window", "lam>=1e3",
            "--no-figure")
    assert p.returncode == 0, p.stderr
    assert "| 3 |" in p.stdout  # 1e3, 1e4, 1e5: the bound itself is inside


def test_resume_with_overwrite_is_one_line(capsys):
    from leidensweep.cli import main

    assert main(["run", "configs/example.toml", "--resume", "--overwrite"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "resume" in err[0] and "overwrite" in err[0]


def test_json_stdout_is_only_json_when_a_field_is_saved(tmp_path, capsys, monkeypatch):
    """`solve --save X --format json` with a second file written (the reference fem path's FE
    field): the 'wrote' line goes to stderr, stdout stays one JSON document."""
    from leidensweep import store
    from leidensweep.cli import main

    real = store.save_solution
    monkeypatch.setattr(store, "save_solution", lambda sol, path, *a: real(sol, path, *a) + [tmp_path / "x.displacement.nc"])
    assert main(["solve", "--lambda", "1", "--model", "rigid", "--save", str(tmp_path / "x.nc"), "--format", "json"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["model"] == "rigid" and "wrote" in out.err


def test_save_refuses_an_existing_file_without_overwrite(tmp_path):
    from leidensweep.cli import main

    out = tmp_path / "s.nc"
    assert main(["solve", "--lambda", "1", "--model", "rigid", "--save", str(out)]) == 0
    before = out.read_bytes()
    assert main(["solve", "--lambda", "2", "--model", "rigid", "--save", str(out)]) == 2
    assert out.read_bytes() == before
    assert main(["solve", "--lambda", "2", "--model", "rigid", "--save", str(out), "--overwrite"]) == 0
    assert main(["solve", "--lambda", "2", "--model", "rigid", "--save", "/dev/null", "--overwrite"]) == 2
