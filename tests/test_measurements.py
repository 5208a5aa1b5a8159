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


# -- hostile inputs --------------------------------------------------------------------------
def test_devices_and_fifos_are_refused_without_reading(tmp_path):
    """/dev/zero reports size 0 and never ends; a FIFO blocks: only regular files are read."""
    import os

    from leidensweep.errors import ParameterError
    from leidensweep.measurements import read

    with pytest.raises(ParameterError, match="regular file"):
        read("/dev/zero")
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    with pytest.raises(ParameterError, match="regular file"):
        read(fifo)   # returns at once: nothing opens the FIFO


def test_infinite_height_is_an_error_not_a_missing_cell(tmp_path):
    from leidensweep.errors import ParameterError
    from leidensweep.measurements import read

    f = tmp_path / "h.csv"
    f.write_text("R [mm],h_center [um],sigma [um]\n7,15,0.1\n8,inf,0.1\n")
    with pytest.raises(ParameterError, match="line 3, column h_center"):
        read(f)


def test_duplicate_column_found_in_a_huge_header():
    from leidensweep.errors import ParameterError
    from leidensweep.measurements import parse_csv

    cols = ",".join(f"c{i}" for i in range(100_000))
    with pytest.raises(ParameterError, match="each column once"):
        parse_csv(f"R,{cols},c5\n")


def _profiles_nc(path, h, **attrs):
    import netCDF4

    with netCDF4.Dataset(path, "w") as nc:
        nc.createDimension("sphere", h.shape[0])
        nc.createDimension("point", h.shape[1])
        R = nc.createVariable("R", "f8", ("sphere",))
        R[:] = np.full(h.shape[0], 7e-3)
        R.units = "m"
        r = nc.createVariable("r", "f8", ("point",))
        r[:] = np.linspace(0, 1e-3, h.shape[1])
        r.units = "m"
        dtype = attrs.pop("dtype", "f8")
        fill = attrs.pop("fill_value", None)
        hv = nc.createVariable("h", dtype, ("sphere", "point"), fill_value=fill)
        hv.set_auto_maskandscale(True)
        for k, v in attrs.items():
            setattr(hv, k, v)
        hv.units = "m"
        hv[:] = h
        s = nc.createVariable("sigma", "f8", ("sphere",))
        s[:] = np.full(h.shape[0], 1e-7)
        s.units = "m"


def test_netcdf_fill_values_are_missing_points(tmp_path):
    """netCDF's fill padding (here the default fill of an unwritten tail) is a missing
    point, not a gap of 9.97e36 m."""
    from leidensweep.measurements import read

    h = np.ma.masked_all((1, 6))
    h[0, :4] = [15e-6, 15.1e-6, 15.3e-6, 16e-6]
    f = tmp_path / "p.nc"
    _profiles_nc(f, h)
    obs = read(f)
    assert obs.n == 4 and np.all(obs.y < 1e-4)


def test_netcdf_packed_heights_are_unpacked(tmp_path):
    """int16 heights with scale_factor (1e-8 m per count) are read in metres."""
    from leidensweep.measurements import read

    h = np.array([[15e-6, 15.1e-6, 15.3e-6]])
    f = tmp_path / "p.nc"
    _profiles_nc(f, h, dtype="i2", scale_factor=1e-8, add_offset=0.0)
    obs = read(f)
    np.testing.assert_allclose(obs.y, h[0], atol=1e-8)


def test_netcdf_wrong_shape_is_one_error(tmp_path):
    import netCDF4

    from leidensweep.errors import ParameterError
    from leidensweep.measurements import read

    f = tmp_path / "bad.nc"
    with netCDF4.Dataset(f, "w") as nc:
        for d, n in (("a", 2), ("b", 3), ("c", 4)):
            nc.createDimension(d, n)
        nc.createVariable("h", "f8", ("a", "b", "c"))[:] = 1e-5
        nc.createVariable("r", "f8", ("c",))[:] = 1e-4
        nc.createVariable("sigma", "f8", ("a",))[:] = 1e-7
    with pytest.raises(ParameterError, match="variable h"):
        read(f)


def test_greek_mu_is_the_micro_sign():
    from leidensweep.config import parse_quantity

    assert parse_quantity("3 \u03bcm", "R") == parse_quantity("3 \u00b5m", "R") == pytest.approx(3e-6)


def test_a_numeric_units_attribute_is_bad_data_not_an_internal_error(tmp_path):
    """A netCDF `units` attribute that is a number (hostile-input testing: an AttributeError
    before): one ParameterError naming the variable and what a unit must be."""
    import xarray as xr

    ds = xr.Dataset({"R": ("sphere", [7e-3]), "r": (("sphere", "point"), [[0.0, 1e-4]]),
                     "h": (("sphere", "point"), [[1e-5, 1.1e-5]]), "sigma": (("sphere", "point"), [[1e-7, 1e-7]])})
    ds["h"].attrs["units"] = np.float64(3.0)
    ds.to_netcdf(tmp_path / "units.nc")
    with pytest.raises(ParameterError, match="variable h.*units string"):
        read(tmp_path / "units.nc")


def test_the_numeric_fast_path_reads_what_the_line_reader_reads():
    """An all-numeric block is read by numpy (10^6 rows: 1 s and no object per cell); the
    same rows with a comment among them go through the line-by-line reader.  Both give
    bit-identical observations, and a bad cell in a numeric block is still named by its line."""
    from leidensweep.measurements import parse_csv

    rows = ["2, 8.08077 ,7.92108,0.1", "2.25768,8.66892,nan,0.1", "1.5e1,2.1E1,2.0e+01,1e-1",
            " 3 ,9.5,9.25,0.125"]
    head = "R [mm],h_center [um],h_neck [um],sigma [um]"
    fast = parse_csv("\n".join([head, *rows]))
    slow = parse_csv("\n".join([head, rows[0], "# a comment: the line reader", *rows[1:]]))
    for k in ("R", "sphere", "quantity", "y", "sigma"):
        assert np.array_equal(getattr(fast, k), getattr(slow, k)), k
    assert fast.n == 7 and fast.R[2] == 15e-3 and fast.label[0] == "line 2" and slow.label[1] == "line 4"
    with pytest.raises(ParameterError) as e:
        parse_csv("\n".join([head, *rows, "4,9.9,9.8,0.1", "5,x,9.9,0.1"]))
    assert e.value.field == "line 7, column h_center"
