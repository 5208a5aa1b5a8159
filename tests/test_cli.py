"""The command line: contracts of SPEC section 3 and one-line errors without tracebacks."""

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
    p = run("solve", "--lambda", "1e-6", "--format", "json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert KEYS <= set(d) and d["converged"] and d["model"] == "halfspace"
    assert d["lam"] == 1e-6


@pytest.mark.parametrize("model", ["rigid", "hertz", "halfspace"])
def test_json_dimensional(model):
    p = run("solve", "--R", "7e-3", "--E", "50e3", "--model", model, "--format", "json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert (KEYS | DIM_KEYS) <= set(d)
    assert d["h_center_m"] == pytest.approx(d["h_center"] * d["delta_H"])


def test_text_summary_in_micrometres():
    p = run("solve", "--R", "7e-3", "--E", "50e3")
    assert p.returncode == 0
    assert "contact height" in p.stdout and " um" in p.stdout


@pytest.mark.parametrize(
    "args,field",
    [(["--R", "7e-3", "--E", "-5"], "E"), (["--R", "7e-3", "--nu", "0.6"], "nu"),
     (["--lambda", "0"], "lambda"), (["--lambda", "-1"], "lambda"),
     (["--lambda", "1", "--model", "foo"], "--model"), (["--lambda", "abc"], "--lambda"),
     (["--lambda", "1", "--R", "1e-3"], "lambda"), (["--lambda", "1", "--preset", "x"], "--preset")],
)
def test_bad_input_one_line(args, field):
    p = run("solve", *args)
    assert p.returncode != 0
    assert "Traceback" not in p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, p.stderr
    assert field in lines[0]
    assert p.stdout == ""


def test_save_profile(tmp_path):
    import xarray as xr

    out = tmp_path / "profile.nc"
    p = run("solve", "--R", "7e-3", "--E", "50e3", "--save", str(out))
    assert p.returncode == 0, p.stderr
    ds = xr.open_dataset(out)
    for v in ("r", "h", "p", "h_center", "l_H", "E", "R"):
        assert "units" in ds[v].attrs and "long_name" in ds[v].attrs
    assert ds.h.dims == ("node",)
    assert ds.attrs["model"] == "halfspace" and "leidensweep_version" in ds.attrs
    assert float(ds.h_center) == pytest.approx(float(ds.h[0]))
    ds.close()


def test_help():
    for args in (["--help"], ["solve", "--help"]):
        p = run(*args)
        assert p.returncode == 0 and "Usage" in p.stdout
