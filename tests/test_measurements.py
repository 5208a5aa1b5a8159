"""Measurement files: units in headers, and one clear line for every kind of bad data."""

import numpy as np
import pytest

from leidensweep.errors import ParameterError
from leidensweep.measurements import parse_csv, read


def test_units_in_header_are_converted():
    o = parse_csv("R [mm],h_center (um),h_neck [nm],sigma [um]\n7,15,12000,0.1\n10,17,13000,0.1\n")
    assert o.kind == "heights" and o.R == pytest.approx([7e-3, 10e-3])
    assert o.y[o.quantity == "h_center"] == pytest.approx([15e-6, 17e-6])
    assert o.y[o.quantity == "h_neck"] == pytest.approx([12e-6, 13e-6])
    assert o.sigma == pytest.approx([1e-7] * 4)


def test_per_value_errors_and_missing_cells():
    o = parse_csv("R,h_center,h_center_err,h_neck,h_neck_err\n0.007,1.5e-5,1e-7,nan,nan\n0.01,1.7e-5,2e-7,1.3e-5,3e-7\n")
    assert o.n == 3 and sorted(o.sigma) == pytest.approx([1e-7, 2e-7, 3e-7])


def test_profiles_csv_grouped_by_sphere():
    o = parse_csv("sphere,R [mm],r [mm],h [um],sigma [um]\na,7,0,15,0.1\na,7,0.5,14,0.1\nb,7,0,15.2,0.1\n")
    assert o.kind == "profiles" and o.R.size == 2 and list(o.sphere) == [0, 0, 1]


def test_profiles_netcdf(tmp_path):
    import xarray as xr

    h = np.array([[15.0, 14.0, np.nan], [16.0, 15.0, 14.5]])
    ds = xr.Dataset({"R": ("sphere", [7.0, 9.0], {"units": "mm"}),
                     "r": (("sphere", "point"), [[0, 0.4, 0.8], [0, 0.4, 0.8]], {"units": "mm"}),
                     "h": (("sphere", "point"), h, {"units": "um"}),
                     "sigma": ((), 0.1, {"units": "um"})})
    ds.to_netcdf(tmp_path / "p.nc")
    o = read(tmp_path / "p.nc")
    assert o.kind == "profiles" and o.n == 5 and o.R == pytest.approx([7e-3, 9e-3])
    assert o.y.max() == pytest.approx(16e-6)


BAD = {
    "negative height": ("R,h_center,sigma\n0.007,1.5e-5,1e-7\n0.01,-1e-6,1e-7\n", "line 3, column h_center"),
    "neck above contact": ("R,h_center,h_neck,sigma\n0.007,1.5e-5,1.6e-5,1e-7\n", "line 2, column h_neck"),
    "missing R": ("h_center,sigma\n1.5e-5,1e-7\n", "column R"),
    "missing heights": ("R,sigma\n0.007,1e-7\n", "h_center or h_neck"),
    "missing sigma": ("R,h_center\n0.007,1.5e-5\n", "sigma"),
    "unit of a pressure": ("R [kPa],h_center,sigma\n7,1.5e-5,1e-7\n", "pressure"),
    "unit of a time": ("R,h_center [s],sigma\n0.007,1.5e-5,1e-7\n", "time"),
    "not a number": ("R,h_center,sigma\n0.007,abc,1e-7\n", "line 2, column h_center"),
    "zero sigma": ("R,h_center,sigma\n0.007,1.5e-5,0\n", "line 2, column sigma"),
    "short row": ("R,h_center,sigma\n0.007,1.5e-5\n", "line 2"),
    "negative profile radius": ("R,r,h,sigma\n0.007,-1e-3,1e-5,1e-7\n", "line 2, column r"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_data_one_error(case):
    text, where = BAD[case]
    with pytest.raises(ParameterError) as e:
        parse_csv(text)
    assert where in str(e.value) and "\n" not in str(e.value)


class _Run:
    def __init__(self, code, err):
        self.returncode, self.stderr = code, err


@pytest.fixture
def _cli(capsys):
    """`leidensweep infer ARGS` in this process (the console script's own entry, main)."""
    from leidensweep.cli import main

    def run(*args):
        code = main(["infer", *args])
        return _Run(code, capsys.readouterr().err)
    return run


@pytest.mark.parametrize("case", ["negative height", "neck above contact", "unit of a pressure", "missing R"])
def test_cli_bad_data_exit_2_one_line(case, tmp_path, _cli):
    f = tmp_path / "d.csv"
    f.write_text(BAD[case][0])
    p = _cli(str(f), "--fit", "E")
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and BAD[case][1] in p.stderr, p.stderr


def test_cli_fewer_data_than_parameters(tmp_path, _cli):
    f = tmp_path / "d.csv"
    f.write_text("R,h_center,sigma\n0.007,1.5e-5,1e-7\n")
    p = _cli(str(f), "--fit", "E,delta_T")
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and ">= 2" in p.stderr, p.stderr


@pytest.mark.parametrize("args,field", [(["--fit", "Q"], "fit"), (["--fit", "E", "--fixed", "nu"], "fixed"),
                                        (["--fit", "E", "--fixed", "E=3"], "fixed"),
                                        (["--fit", "E", "--model", "exact"], "model"),
                                        (["--fit", "E", "--fixed", "nu=0.7"], "nu")])
def test_cli_bad_options(args, field, tmp_path, _cli):
    f = tmp_path / "d.csv"
    f.write_text("R,h_center,sigma\n0.007,1.5e-5,1e-7\n0.01,1.7e-5,1e-7\n")
    p = _cli(str(f), *args)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and field in p.stderr, p.stderr
