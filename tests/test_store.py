"""Storage: the one encoder, round trips through netCDF, failed points, foreign files."""

import numpy as np
import pytest
import xarray as xr

from leidensweep import solve
from leidensweep.store import VARIABLES, encode, open_result, record, solution_to_dataset, write_atomic


def test_solution_round_trip(tmp_path):
    sol = solve(R=7e-3, E=50e3)
    path = write_atomic(solution_to_dataset(sol), tmp_path / "s.nc")
    assert not list(tmp_path.glob(".*tmp*"))  # the temporary name is gone
    with open_result(path) as ds:
        np.testing.assert_array_equal(ds.h.values, sol.h)
        for k in ("h_center", "h_neck", "r_neck", "p_neck", "h_center_m"):
            assert float(ds[k]) == getattr(sol, k), k
        assert float(ds.lH_over_R) == sol.scales.lH_over_R
        for v in ds.variables:
            assert ds[v].attrs.get("units") is not None and ds[v].attrs.get("long_name"), v


def test_grid_encoding_pads_profiles_and_blanks_failures(tmp_path):
    a, b = solve(lam=1e-2, preset="fast"), solve(lam=1e2, preset="fast")
    failed = {"lam": 1e-8, "converged": False, "message": "iteration cap", "iterations": 5.0,
              "h_center": 0.123}  # a failed record's number must not be written
    recs = [{**record(a), "lam": a.lam}, {**record(b), "lam": b.lam}, failed]
    ds = encode(recs, dims=("lam",), shape=(3,), coords={"lam": ("lam", np.array([1e-2, 1e2, 1e-8]))})
    assert ds.h.shape == (3, max(a.r.size, b.r.size))
    assert np.isnan(ds.h.values[1, b.r.size:]).all() and not np.isnan(ds.h.values[1, : b.r.size]).any()
    assert np.isnan(float(ds.h_center[2])) and float(ds.iterations[2]) == 5.0
    assert int(ds.converged[2]) == 0 and str(ds.message.values[2]) == "iteration cap"
    write_atomic(ds, tmp_path / "g.nc")
    back = xr.open_dataset(tmp_path / "g.nc")
    xr.testing.assert_identical(ds.load(), back.load())
    back.close()


def test_every_variable_has_units():
    for name, (units, long_name) in VARIABLES.items():
        assert isinstance(units, str) and long_name, name


def test_open_result_refuses_foreign_files(tmp_path):
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(tmp_path / "f.nc")
    (tmp_path / "g.nc").write_bytes(b"\x89HDF garbage")
    for p in ("f.nc", "g.nc", "missing.nc"):
        with pytest.raises(ValueError, match="not a"):
            open_result(tmp_path / p)


def test_a_save_never_replaces_a_file_created_meanwhile(tmp_path, monkeypatch, capsys):
    """Two `--save` calls racing for one new name: the existence check passes for both, and
    the second publish must not replace the first's file.  The write without --overwrite
    publishes only if the name is still free (atomically); the CLI then says so in one line,
    after the result is printed, and the other file is untouched."""
    import xarray as xr

    from leidensweep import cli, store

    p = tmp_path / "a.nc"
    store.write_atomic(xr.Dataset({"x": ("i", [1.0])}), p, overwrite=False)
    with pytest.raises(FileExistsError):
        store.write_atomic(xr.Dataset({"x": ("i", [2.0])}), p, overwrite=False)
    with xr.open_dataset(p) as ds:
        assert float(ds.x[0]) == 1.0
    assert not list(tmp_path.glob(".a.nc.tmp-*"))     # no temporary left behind
    target = tmp_path / "b.nc"

    def check_then_race(path, *args, **kwargs):       # the other run creates it after the check
        target.write_bytes(b"the other run's file")

    monkeypatch.setattr(cli, "check_writable", check_then_race)
    assert cli.main(["solve", "--lambda", "1e-2", "--save", str(target)]) == 1
    out, err = capsys.readouterr()
    assert "h~(0)" in out and "created meanwhile" in err and len(err.strip().splitlines()) == 1
    assert target.read_bytes() == b"the other run's file"


def _full_disk(monkeypatch, free=0):
    """netCDF-C's answer to a full disk: the write raises RuntimeError("NetCDF: HDF error")
    (as measured on a filled 200 kB tmpfs), and the disk reports `free` bytes."""
    import shutil

    real = shutil.disk_usage

    def to_netcdf(self, path, *args, **kwargs):
        with open(path, "wb") as fh:
            fh.write(b"\x89HDF half a file")   # what it leaves behind
        raise RuntimeError("NetCDF: HDF error")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", to_netcdf)
    monkeypatch.setattr(shutil, "disk_usage", lambda p: real(p)._replace(free=free))


def test_a_full_disk_at_a_save_is_one_line_after_the_result(tmp_path, monkeypatch, capsys):
    """`solve --save` on a full disk: the result is printed, then one line that names the file
    and the full disk (exit 1), and no temporary is left; before, the HDF error was an
    "internal error"."""
    import errno

    from leidensweep import cli

    _full_disk(monkeypatch)
    with pytest.raises(OSError) as e:
        write_atomic(xr.Dataset({"x": ("i", [1.0])}), tmp_path / "a.nc")
    assert e.value.errno == errno.ENOSPC and e.value.filename == str(tmp_path / "a.nc")
    assert cli.main(["solve", "--lambda", "1e-2", "--save", str(tmp_path / "s.nc")]) == 1
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert "h~(0)" in out and len(lines) == 1 and "s.nc" in lines[0] and "disk is full" in lines[0], err
    assert not list(tmp_path.iterdir())


def test_a_full_disk_at_a_sweeps_dataset_keeps_its_chunks(tmp_path, monkeypatch, capsys):
    """The sweep's final dataset on a full disk: one line, exit 1, every chunk kept, and the
    re-run (space freed) only assembles them."""
    from leidensweep.checkpoints import part_dir
    from leidensweep.cli import main

    cfg = tmp_path / "c.toml"
    cfg.write_text("[scene]\nmodel = \"rigid\"\n[grid]\nlam = [1.0, 2.0, 3.0]\n")
    out = tmp_path / "c.nc"
    with monkeypatch.context() as m:
        _full_disk(m, free=10_000_000)   # room for the grid limit, not for the dataset
        assert main(["run", str(cfg), "-o", str(out), "--workers", "1", "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "disk is full" in err[0] and "kept" in err[0], err
    assert list(part_dir(out).glob("chunk-*.npz")) and not out.exists()
    assert main(["run", str(cfg), "-o", str(out), "--workers", "1", "--quiet"]) == 0
    with open_result(out) as ds:
        assert int(ds.converged.sum()) == 3
