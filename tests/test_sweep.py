"""Sweeps: equality with direct solves (process and dask), interrupts, dataset contract."""

import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from leidensweep import checkpoints, solve
from leidensweep.config import loads
from leidensweep.sweep import OutputConflict, part_dir, run

DIM_CFG = """
[scene]
model = "halfspace"
preset = "fast"
[material]
E = "50 kPa"
[grid]
R = { log = ["2 mm", "20 mm"], num = 4 }
nu = [0.0, 0.5]
"""


def test_product_sweep_matches_direct_solves(tmp_path):
    cfg = loads(DIM_CFG, name="dim")
    rep = run(cfg, tmp_path / "dim.nc", workers=2, quiet=True)
    assert rep.exit_code == 0 and rep.n_solved == 8
    ds = xr.open_dataset(tmp_path / "dim.nc")
    assert ds.h_center.dims == ("R", "nu") and ds.h.dims == ("R", "nu", "node")
    for R in ds.R.values:
        for nu in ds.nu.values:
            s = solve(R=float(R), E=5e4, nu=float(nu), preset="fast")
            got = ds.sel(R=R, nu=nu)
            assert float(got.h_center) == pytest.approx(s.h_center, rel=1e-8)
            assert float(got.h_neck_m) == pytest.approx(s.h_neck_m, rel=1e-8)
            assert float(got.lam) == pytest.approx(s.lam, rel=1e-11)
    # slicing by name, as users do
    assert ds.h_center.sel(nu=0.5).shape == (4,)
    assert ds.h.sel(R=7e-3, method="nearest").dims == ("nu", "node")
    ds.close()


def test_dask_local_cluster_matches_direct(tmp_path):
    distributed = pytest.importorskip("distributed")
    cfg = loads("[scene]\nmodel = \"halfspace\"\npreset = \"fast\"\n[grid]\nlam = [1e-8, 1e-4, 1.0, 1e3]\n", name="lam")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        rep = run(cfg, tmp_path / "lam.nc", executor_kind="dask", scheduler=cluster.scheduler_address,
                  quiet=True)
    assert rep.exit_code == 0
    ds = xr.open_dataset(tmp_path / "lam.nc")
    for lam in ds.lam.values:
        s = solve(lam=float(lam), preset="fast")
        assert float(ds.h_center.sel(lam=lam)) == pytest.approx(s.h_center, rel=1e-8)
    ds.close()


def test_shared_lambda_is_solved_once(tmp_path):
    # E/(1 - nu^2) is what enters lambda: (E, nu) = (3e4, 0.5) and (4e4, 0) coincide.
    cfg = loads("[scene]\nmodel = \"halfspace\"\npreset = \"fast\"\n[grid]\nmode = \"zip\"\nE = [3e4, 4e4]\n"
                "nu = [0.5, 0.0]\n", name="z")
    rep = run(cfg, tmp_path / "z.nc", workers=1, quiet=True)
    assert rep.n_points == 2 and rep.n_unique == 1 and rep.n_solved == 1
    ds = xr.open_dataset(tmp_path / "z.nc")
    assert ds.h_center.dims == ("point",)
    # each point against its own direct solve (its own lambda): the shared solve is right for both
    for i, (E, nu) in enumerate([(3e4, 0.5), (4e4, 0.0)]):
        direct = solve(R=7e-3, E=E, nu=nu, preset="fast")
        assert float(ds.h_neck_m[i]) == pytest.approx(direct.h_neck_m, rel=1e-9)
    ds.close()


def test_dataset_contract_round_trip(tmp_path):
    cfg = loads(DIM_CFG, name="dim")
    run(cfg, tmp_path / "d.nc", workers=1, quiet=True)
    ds = xr.open_dataset(tmp_path / "d.nc")
    need = ["lam", "h_center", "h_neck", "r_neck", "h0", "p_max", "converged", "iterations",
            "wall_time_s", "r", "h", "p", "l_H", "delta_H", "P_H", "E", "R", "nu", "eta",
            "kappa", "latent_heat", "rho_vapor", "rho_solid", "g", "delta_T"]
    for v in need:
        assert v in ds.variables, v
        assert "units" in ds[v].attrs and "long_name" in ds[v].attrs, v
    for a in ("config_text", "leidensweep_version", "model", "solver_settings", "created", "config_digest"):
        assert a in ds.attrs
    assert "R = { log" in ds.attrs["config_text"]
    ds.to_netcdf(tmp_path / "copy.nc")
    back = xr.open_dataset(tmp_path / "copy.nc")
    xr.testing.assert_identical(ds.load(), back.load())
    ds.close()
    back.close()


def test_failed_point_is_recorded(tmp_path):
    # A 5-iteration cap: the rigid-regime points converge in <= 4 iterations, lam = 1e-8 cannot.
    cfg = loads("[scene]\nmodel = \"halfspace\"\nmax_iter = 5\n[grid]\nlam = [1e-8, 1e2, 1e4]\n", name="f")
    rep = run(cfg, tmp_path / "f.nc", workers=1, quiet=True)
    assert rep.exit_code == 3 and len(rep.failures) == 1 and rep.failures[0][0] == pytest.approx(1e-8)
    ds = xr.open_dataset(tmp_path / "f.nc")
    bad = ds.sel(lam=1e-8)
    assert int(bad.converged) == 0 and np.isnan(float(bad.h_center)) and "cap" in str(bad.message.values)
    for lam in (1e2, 1e4):
        good = ds.sel(lam=lam)
        assert int(good.converged) == 1
        assert float(good.h_center) == pytest.approx(solve(lam=lam).h_center, rel=1e-8)
    ds.close()


def test_refuses_other_config_unless_overwrite(tmp_path):
    out = tmp_path / "o.nc"
    run(loads("[scene]\nmodel = \"halfspace\"\npreset = \"fast\"\n[grid]\nlam = [1.0]\n"), out, workers=1, quiet=True)
    again = run(loads("[scene]\nmodel = \"halfspace\"\npreset = \"fast\"\n[grid]\nlam = [1.0]\n"), out, workers=1, quiet=True)
    assert again.up_to_date and again.n_solved == 0
    other = loads("[scene]\nmodel = \"halfspace\"\npreset = \"fast\"\n[grid]\nlam = [2.0]\n")
    with pytest.raises(OutputConflict):
        run(other, out, workers=1, quiet=True)
    assert run(other, out, workers=1, quiet=True, overwrite=True).n_solved == 1


# -- interrupts ----------------------------------------------------------------------------
#: a sweep of 32 points in chunks: the tests pause it at a checkpoint (_paused_run.py), so it
#: need not be slow, and the fast preset keeps it cheap (was the default preset: 5-10 s a test)
SWEEP_CFG = """
[scene]
model = "halfspace"
preset = "fast"
[grid]
lam = { log = [1e-10, 1e-3], num = 32 }
"""


def _cli(args, **kw):
    return subprocess.Popen([sys.executable, "-m", "leidensweep.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


@pytest.mark.parametrize("sig", [signal.SIGINT, pytest.param(signal.SIGKILL, marks=pytest.mark.slow)])
def test_interrupt_and_resume(tmp_path, sig, capsys):
    cfgfile = tmp_path / "slow.toml"
    cfgfile.write_text(SWEEP_CFG)
    out = tmp_path / "slow.nc"
    ready = tmp_path / "ready"
    # paused after its second checkpoint (tests/_paused_run.py): signalled in that state
    p = subprocess.Popen([sys.executable, str(Path(__file__).with_name("_paused_run.py")), str(ready), "2",
                          "run", str(cfgfile), "-o", str(out), "--workers", "1", "--quiet"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    pdir = part_dir(out)
    t0 = time.time()
    while not ready.exists() and p.poll() is None and time.time() - t0 < 300:
        time.sleep(0.05)
    assert ready.exists(), p.communicate(timeout=30)
    if sig == signal.SIGINT:
        os.kill(p.pid, signal.SIGINT)  # Ctrl-C of the main process
    else:
        os.killpg(p.pid, signal.SIGKILL)  # the whole job dies at once
    _, err = p.communicate(timeout=120)
    assert p.returncode != 0
    if sig == signal.SIGINT:
        assert p.returncode == 130 and "re-run" in err and "Traceback" not in err
    assert not out.exists()
    saved = len(list(pdir.glob("chunk-*.npz")))
    assert saved >= 2
    from leidensweep.cli import main

    assert main(["run", str(cfgfile), "-o", str(out), "--workers", "1", "--resume", "--quiet"]) == 0
    m = re.search(r"solved (\d+) this run, (\d+) from checkpoints", capsys.readouterr().out)
    solved, loaded = int(m.group(1)), int(m.group(2))
    assert solved + loaded == 32 and loaded >= 2 * 4 and solved < 32
    # uninterrupted reference: same chunk plan, so identical numbers
    ref = run(loads(SWEEP_CFG, name="slow"), tmp_path / "ref.nc", workers=2, quiet=True)
    assert ref.n_solved == 32
    a, b = xr.open_dataset(out), xr.open_dataset(tmp_path / "ref.nc")
    for v in ("h_center", "h_neck", "h", "p", "converged"):
        np.testing.assert_allclose(a[v].values, b[v].values, rtol=1e-12, equal_nan=True)
    a.close()
    b.close()
    assert not pdir.exists()


def test_auto_model_records_choice(tmp_path):
    cfg = loads("[scene]\nmodel = \"auto\"\naccuracy = 1e-3\n[grid]\nlam = [1e-8, 1e4]\n", name="a")
    assert cfg.scene.model == "auto"
    run(cfg, tmp_path / "a.nc", workers=1, quiet=True)
    ds = xr.open_dataset(tmp_path / "a.nc")
    used = {float(l): str(m) for l, m in zip(ds.lam.values, ds.model_used.values)}
    assert used[1e4] == "rigid" and used[1e-8].startswith("halfspace:")
    # the chosen rung's answer meets the requested accuracy against a fine solve
    for lam in (1e-8, 1e4):
        ref = solve(lam=lam, preset="fine")
        assert abs(float(ds.h_center.sel(lam=lam)) / ref.h_center - 1) < 1e-3
    ds.close()


# -- checkpoints are data, tied to their run ----------------------------------------------
FAST_CFG = "[scene]\nmodel = \"halfspace\"\npreset = \"fast\"\n[grid]\nlam = { log = [1e-6, 1e2], num = 9 }\n"


def _prepare_checkpoints(tmp_path, cfg_text=FAST_CFG):
    """A finished run's checkpoints, as an interrupted run leaves them."""
    import shutil

    from leidensweep import sweep

    out = tmp_path / "c.nc"
    real = shutil.rmtree
    keep = part_dir(out)
    try:  # run to the end but keep the part folder
        sweep.shutil.rmtree = lambda p, *a, **k: None if Path(p) == keep else real(p, *a, **k)
        run(loads(cfg_text, name="c"), out, workers=1, quiet=True)
    finally:
        sweep.shutil.rmtree = real
    out.unlink()
    return out, sorted(keep.glob("chunk-*.npz"))


class _Evil:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


def test_crafted_pickle_checkpoint_runs_no_code(tmp_path, capsys):
    import pickle

    out, files = _prepare_checkpoints(tmp_path)
    marker = tmp_path / "pwned"
    for f in files[:2]:
        f.write_bytes(pickle.dumps({"records": _Evil(marker)}))
    # an npz whose member is a pickled object array is refused too
    with open(files[2], "wb") as fh:
        np.savez(fh, meta=np.array([_Evil(marker)], dtype=object))
    rep = run(loads(FAST_CFG, name="c"), out, workers=1, quiet=True)
    assert not marker.exists()
    assert rep.exit_code == 0 and rep.n_solved == 6 and rep.n_from_checkpoint == 3  # chunks of 2,2,2,2,1
    err = capsys.readouterr().err
    assert err.count("re-solving checkpoint") == 3 and "Traceback" not in err


def test_damaged_checkpoints_are_resolved(tmp_path, capsys):
    out, files = _prepare_checkpoints(tmp_path)
    files[0].write_bytes(b"")                              # zero length, as a crash leaves it
    files[1].write_bytes(files[1].read_bytes()[:100])      # truncated
    files[2].write_bytes(os.urandom(500))                  # garbage
    files[3].write_bytes(files[4].read_bytes())            # another chunk's points
    rep = run(loads(FAST_CFG, name="c"), out, workers=1, quiet=True)
    assert rep.exit_code == 0 and rep.n_solved == 8 and rep.n_from_checkpoint == 1
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if "re-solving checkpoint" in ln]
    assert len(lines) == 4 and all(str(part_dir(out)) in ln for ln in lines)
    ref = run(loads(FAST_CFG, name="c"), tmp_path / "ref.nc", workers=1, quiet=True)
    assert ref.n_solved == 9
    a, b = xr.open_dataset(out), xr.open_dataset(tmp_path / "ref.nc")
    np.testing.assert_array_equal(a.h_center.values, b.h_center.values)
    a.close()
    b.close()


def test_checkpoint_of_other_settings_or_version_is_not_merged(tmp_path, capsys, monkeypatch):
    import leidensweep.sweep as sweep

    out, files = _prepare_checkpoints(tmp_path)
    # same config digest, other package version: stale, so every chunk is solved again
    monkeypatch.setattr(sweep, "__version__", "9.9.9")
    rep = run(loads(FAST_CFG, name="c"), out, workers=1, quiet=True)
    assert rep.n_solved == 9 and rep.n_from_checkpoint == 0
    from leidensweep import __version__

    assert capsys.readouterr().err.count(f"made by leidensweep {__version__}, this is 9.9.9") == len(files)
    monkeypatch.undo()
    # same config and version, other solver settings (a preset redefined): not merged either
    out, files = _prepare_checkpoints(tmp_path)
    from leidensweep.scene import Scene

    real = Scene.settings
    monkeypatch.setattr(Scene, "settings", lambda self: replace(real(self), tol=1e-10))
    rep = run(loads(FAST_CFG, name="c"), out, workers=1, quiet=True)
    assert rep.n_solved == 9 and rep.n_from_checkpoint == 0
    assert capsys.readouterr().err.count("other solver settings") == len(files)


def test_second_run_on_same_output_is_refused(tmp_path):
    from leidensweep.sweep import OutputBusy

    cfgfile = tmp_path / "slow.toml"
    cfgfile.write_text(SWEEP_CFG)
    out = tmp_path / "slow.nc"
    ready = tmp_path / "ready"
    # the first run paused after its first checkpoint (tests/_paused_run.py): it holds the output
    # until it is killed, however busy the machine is
    p = subprocess.Popen([sys.executable, str(Path(__file__).with_name("_paused_run.py")), str(ready), "1",
                          "run", str(cfgfile), "-o", str(out), "--workers", "1", "--quiet"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    t0 = time.time()
    while not ready.exists() and p.poll() is None and time.time() - t0 < 300:
        time.sleep(0.05)
    try:
        assert ready.exists()
        with pytest.raises(OutputBusy, match="busy"):
            run(loads(SWEEP_CFG, name="slow"), out, workers=1, quiet=True)
        r = subprocess.run([sys.executable, "-m", "leidensweep.cli", "run", str(cfgfile), "-o", str(out),
                            "--quiet"], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and "busy" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    finally:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate(timeout=30)


def test_stale_temp_of_a_killed_run_is_removed(tmp_path):
    out = tmp_path / "t.nc"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    stale = tmp_path / f".t.nc.tmp-{dead}"
    stale.write_bytes(b"half a netCDF")
    run(loads("[scene]\nmodel = \"rigid\"\n[grid]\nlam = [1.0]\n"), out, workers=1, quiet=True)
    assert out.exists() and not stale.exists()


@pytest.mark.parametrize("where", ["checkpoint", "final"])
def test_disk_full_keeps_finished_work(tmp_path, monkeypatch, where):
    import errno

    import leidensweep.sweep as sweep
    from leidensweep.sweep import OutputError

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    out = tmp_path / "d.nc"
    cfg = loads(FAST_CFG, name="d")
    with monkeypatch.context() as m:
        if where == "checkpoint":
            real = checkpoints.encode_chunk
            calls = []

            def encode(*a):  # the fourth checkpoint finds the disk full
                calls.append(1)
                if len(calls) == 4:
                    full()
                return real(*a)

            m.setattr(checkpoints, "encode_chunk", encode)
        else:
            m.setattr(sweep, "write_atomic", full)
        with pytest.raises(OutputError, match="No space left"):
            run(cfg, out, workers=1, quiet=True)
    assert not out.exists()
    chunks = list(part_dir(out).glob("chunk-*.npz"))
    assert len(chunks) == (3 if where == "checkpoint" else 5)
    kept = sum(np.load(f)["keys"].shape[0] for f in chunks)
    rep = run(cfg, out, workers=1, quiet=True)  # space freed: the same command finishes
    assert rep.exit_code == 0 and rep.n_from_checkpoint == kept and rep.n_solved == 9 - kept


def test_validity_is_stored_per_point_and_fit_drops_invalid(tmp_path, capsys):
    from leidensweep.cli import main

    cfg = loads("[scene]\nmodel = \"halfspace\"\npreset = \"fast\"\n[material]\nR = \"40 mm\"\n"
                "[grid]\nE = { log = [\"1 kPa\", \"100 MPa\"], num = 11 }\n", name="e")
    run(cfg, tmp_path / "e.nc", workers=1, quiet=True)
    ds = xr.open_dataset(tmp_path / "e.nc")
    for v in ("lH_over_R", "slenderness", "valid", "warning"):
        assert v in ds and "long_name" in ds[v].attrs
    e1 = ds.sel(E=1e3)
    assert float(e1.lH_over_R) == pytest.approx(0.974, abs=0.01) and int(e1.valid) == 0
    assert "l_H/R" in str(e1.warning.values)
    assert int(ds.sel(E=1e8).valid) == 1 and str(ds.sel(E=1e8).warning.values) == ""
    n_bad = int((ds.valid == 0).sum())
    ds.close()
    # (the mesh check re-solves on the fine preset: not what this test is about)
    assert main(["fit", str(tmp_path / "e.nc"), "-o", str(tmp_path / "r"), "--no-mesh-check", "--no-figure"]) == 0
    err = capsys.readouterr().err
    assert f"{n_bad} converged point(s) outside the validity of their model left out" in err
    assert (tmp_path / "r" / "e_fit.md").exists() and not (tmp_path / "r" / "e_fit.png").exists()
    assert main(["fit", str(tmp_path / "e.nc"), "-o", str(tmp_path / "r"), "--include-invalid", "--no-mesh-check", "--no-figure"]) == 0
    assert "kept (--include-invalid)" in capsys.readouterr().err


def test_lam_sweeps_stay_valid(tmp_path):
    run(loads("[scene]\nmodel = \"rigid\"\n[grid]\nlam = [1.0, 10.0]\n"), tmp_path / "l.nc", workers=1, quiet=True)
    ds = xr.open_dataset(tmp_path / "l.nc")
    assert (ds.valid == 1).all() and "lH_over_R" not in ds
    ds.close()


def test_checkpoint_with_the_old_fixed_keys_is_resolved(tmp_path, capsys):
    """A chunk of the fixed (lambda, l_H/R, nu) key format, with no key names in its
    metadata (the format before named point keys), is solved again with a notice."""
    import json as _json

    import numpy as _np

    out, files = _prepare_checkpoints(tmp_path)
    for f in files:
        with _np.load(f, allow_pickle=False) as z:
            arrs = {k: z[k] for k in z.files}
        meta = _json.loads(str(arrs["meta"][()]))
        meta.pop("key_names")
        n = arrs["keys"].shape[0]
        arrs["keys"] = _np.column_stack([arrs["keys"][:, 0], _np.zeros(n), _np.zeros(n)])
        arrs["meta"] = _np.array(_json.dumps(meta))
        with open(f, "wb") as fh:
            _np.savez(fh, **arrs)
    rep = run(loads(FAST_CFG, name="c"), out, workers=1, quiet=True)
    assert rep.n_solved == 9 and rep.n_from_checkpoint == 0
    assert capsys.readouterr().err.count("keyed by (lam, l_H/R, nu), this run's by (lam)") == len(files)


# -- hostile checkpoints and outputs -------------------------------------------------------
def test_non_regular_entries_at_checkpoint_paths_are_replaced(tmp_path, capsys):
    """A FIFO at a chunk path (would block), a folder at one (would wedge every re-run) and a
    file where the checkpoint folder goes: re-solved or replaced with a notice, no hang."""
    out, files = _prepare_checkpoints(tmp_path)
    files[0].unlink()
    os.mkfifo(files[0])
    files[1].unlink()
    files[1].mkdir()
    (files[1] / "x").write_text("x")
    rep = run(loads(FAST_CFG, name="c"), out, workers=1, quiet=True)
    assert rep.exit_code == 0 and rep.n_from_checkpoint == 5 and rep.n_solved == 4
    err = capsys.readouterr().err
    assert err.count("not a regular file") == 2
    out.unlink()
    pdir = part_dir(out)
    import shutil

    shutil.rmtree(pdir, ignore_errors=True)
    pdir.write_text("not a folder")
    rep = run(loads(FAST_CFG, name="c"), out, workers=1, quiet=True)
    assert rep.exit_code == 0 and rep.n_solved == 9
    assert "not a checkpoint folder" in capsys.readouterr().err


def test_mistyped_or_oversized_checkpoints_are_refused_before_decoding(tmp_path, capsys, monkeypatch):
    """A string 'False' in `converged` is not read as true; a member that would inflate past
    the bound is refused from the zip directory, before it is decompressed."""
    out, files = _prepare_checkpoints(tmp_path)
    with np.load(files[0], allow_pickle=False) as z:
        arrs = {k: z[k] for k in z.files}
    arrs["converged"] = np.array(["False"] * arrs["converged"].size)
    with open(files[0], "wb") as fh:
        np.savez(fh, **arrs)
    monkeypatch.setattr(checkpoints, "MAX_CHUNK_BYTES", 64)
    monkeypatch.setattr(checkpoints, "_CHUNK_BYTES_PER_POINT", 0)
    rep = run(loads(FAST_CFG, name="c"), out, workers=1, quiet=True)
    assert rep.n_from_checkpoint == 0 and rep.n_solved == 9
    err = capsys.readouterr().err
    assert err.count("inflate past") == len(files)   # the size check comes first, for every chunk
    monkeypatch.undo()
    out, files = _prepare_checkpoints(tmp_path / "b")
    with np.load(files[0], allow_pickle=False) as z:
        arrs = {k: z[k] for k in z.files}
    arrs["converged"] = np.array(["False"] * arrs["converged"].size)
    with open(files[0], "wb") as fh:
        np.savez(fh, **arrs)
    rep = run(loads(FAST_CFG, name="c"), out, workers=1, quiet=True)
    assert rep.n_from_checkpoint == 7 and rep.n_solved == 2
    assert "array converged is <U5, not of kind b" in capsys.readouterr().err


def test_checkpoint_of_other_code_is_not_merged(tmp_path, capsys, monkeypatch):
    """Results are tied to a digest of the code (the version string alone never moves)."""
    import leidensweep.sweep as sweep

    out, files = _prepare_checkpoints(tmp_path)
    monkeypatch.setattr(sweep, "code_digest", lambda: "0123456789abcdef")
    rep = run(loads(FAST_CFG, name="c"), out, workers=1, quiet=True)
    assert rep.n_solved == 9 and rep.n_from_checkpoint == 0
    assert capsys.readouterr().err.count("made by other code") == len(files)


def test_outputs_never_replace_devices_links_or_the_input(tmp_path):
    from leidensweep.errors import ParameterError
    from leidensweep.sweep import check_writable

    cfgfile = tmp_path / "c.toml"
    cfgfile.write_text("[scene]\nmodel = \"rigid\"\n[grid]\nlam = [1.0]\n")
    from leidensweep.config import load

    with pytest.raises(ParameterError, match="other than the command's input"):
        run(load(cfgfile), cfgfile, workers=1, quiet=True, overwrite=True)
    assert cfgfile.read_text().startswith("[scene]")
    with pytest.raises(ParameterError, match="not a regular file"):
        check_writable(Path("/dev/null"), "save")
    target = tmp_path / "t.nc"
    target.write_text("keep")
    link = tmp_path / "l.nc"
    link.symlink_to(target)
    with pytest.raises(ParameterError, match="symbolic link"):
        check_writable(link, "save")
    with pytest.raises(ParameterError, match="pass --overwrite"):
        check_writable(target, "save", overwrite=False)
    assert target.read_text() == "keep"
    lock = tmp_path / ".o.nc.lock"
    lock.symlink_to(target)
    from leidensweep.sweep import OutputError

    with pytest.raises(OutputError, match="lock file"):
        run(loads("[scene]\nmodel = \"rigid\"\n[grid]\nlam = [1.0]\n"), tmp_path / "o.nc", workers=1, quiet=True)
    assert target.read_text() == "keep"


def test_start_line_estimates_the_cost_of_the_chosen_rungs(tmp_path, capsys):
    """The start line resolves each point to its rung (auto's choice) and counts the builds
    the points share: four radii at E = 10 kPa are four finite-sphere FE builds (at an
    accuracy the linear sphere meets there), or four neo-Hookean solves at 1e-3, each on the
    mesh auto chooses for its point (default at R = 20, 22 mm, fine at 24, 26 mm, where the
    table's rows at l_H/R 0.15 and 0.5 put the default mesh's claim past 1e-3)."""
    from collections import Counter

    from leidensweep import sweep
    from leidensweep.models import auto, registry

    grid = "[material]\nE = \"10 kPa\"\n[grid]\nR = [\"20 mm\", \"22 mm\", \"24 mm\", \"26 mm\"]\n"
    cfg = loads("[scene]\nmodel = \"auto\"\naccuracy = 0.06\n" + grid)
    line = sweep.estimate(cfg, sweep.plan(cfg).keys, cfg.scene.settings(), 2)
    assert line.startswith("estimated") and "fem 4" in line and "4 FE build(s)" in line
    cfg = loads("[scene]\nmodel = \"auto\"\n" + grid)
    line = sweep.estimate(cfg, sweep.plan(cfg).keys, cfg.scene.settings(), 2)
    rungs = Counter(auto.choose(pt.lam, 1e-3, pt.lH_over_R, 0.5)[0] for pt in
                    (registry.AUTO.point(material=dict(R=R, E=10e3)) for R in (20e-3, 22e-3, 24e-3, 26e-3)))
    assert sum(rungs.values()) == 4 and all(k.startswith("neohookean:") for k in rungs), rungs
    for k, n in rungs.items():
        assert f"{k} {n}" in line, (rungs, line)
    lam_cfg = loads("[scene]\nmodel = \"rigid\"\n[grid]\nlam = [1.0, 2.0]\n")
    run(lam_cfg, tmp_path / "r.nc", workers=1, quiet=False)
    assert "; estimated" in capsys.readouterr().err


def test_a_pickled_checkpoint_is_refused_without_suggesting_pickle(tmp_path, capsys):
    """A crafted chunk that holds a Python object is solved again with a notice; the notice
    never relays numpy's hint to load it with allow_pickle."""
    out, files = _prepare_checkpoints(tmp_path)
    with np.load(files[0], allow_pickle=False) as z:
        arrs = {k: z[k] for k in z.files}
    arrs["message"] = np.array([object()] * arrs["message"].size, dtype=object)
    with open(files[0], "wb") as fh:
        np.savez(fh, **arrs)
    rep = run(loads(FAST_CFG, name="c"), out, workers=1, quiet=True)
    assert rep.n_solved >= 1 and rep.n_solved + rep.n_from_checkpoint == rep.n_points and rep.exit_code == 0
    err = capsys.readouterr().err
    assert "Python objects" in err and "allow_pickle" not in err


def test_a_bad_dask_timeout_is_refused_before_anything_is_planned(tmp_path, capsys, monkeypatch):
    from leidensweep.errors import ParameterError

    monkeypatch.setenv("LEIDENSWEEP_CONNECT_TIMEOUT_S", "inf")
    with pytest.raises(ParameterError, match="CONNECT_TIMEOUT"):
        run(loads(FAST_CFG, name="d"), tmp_path / "d.nc", workers=1, executor_kind="dask")
    captured = capsys.readouterr()
    assert captured.out == "" and "solve" not in captured.err and not (tmp_path / "d.nc").exists()


def test_an_interrupted_run_reports_the_checkpoints_on_disk(tmp_path):
    """The interrupt's line counts the chunks that are there: none when the folder is gone
    (it said "kept" before), and the number when they are."""
    from leidensweep.reports import interrupted_text

    out = tmp_path / "x.nc"
    assert "no finished chunk" in interrupted_text(out, False)
    part_dir(out).mkdir()
    (part_dir(out) / "chunk-00000.npz").write_bytes(b"")
    (part_dir(out) / "chunk-00001.npz").write_bytes(b"")
    line = interrupted_text(out, True)
    assert line.startswith("leidensweep: terminated; 2 finished chunk(s) are kept") and "re-run" in line


def test_a_full_disk_at_a_checkpoint_with_chunks_queued_exits(tmp_path):
    """The disk fills at the second checkpoint of a 2-worker run while later chunks are still
    queued: one line naming the checkpoint, exit status 1, and the process ends.  (Reported to
    hang at exit 4 times in 5 when only interrupts left by the pool-safe path; the old path did
    not hang in 5 tries on this machine, so this guards the contract, not the race itself.)"""
    cfgfile = tmp_path / "slow.toml"
    cfgfile.write_text(SWEEP_CFG)
    out = tmp_path / "slow.nc"
    for _ in range(3):
        r = subprocess.run([sys.executable, str(Path(__file__).with_name("_full_disk_run.py")), "2", "run",
                            str(cfgfile), "-o", str(out), "--workers", "2", "--quiet", "--overwrite"],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 1 and "No space left" in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_a_neohookean_chunk_continues_from_its_neighbour_and_matches_cold_solves(monkeypatch):
    """Inside a sweep's chunk a neo-Hookean point starts from its neighbour's film (the
    worker's continuation, as checkpointed): the points after the first are solved warm, and
    every height is the cold solve's to the coupling's tolerance (gap mismatch 1e-8).  On a
    coarse mesh in place of the fast preset's (the test's time)."""
    from leidensweep.coupling import tangent
    from leidensweep.scene import Scene
    from leidensweep.settings import Preset
    from leidensweep.sweep import solve_chunk

    monkeypatch.setitem(tangent.PRESET_MESHES, Preset.FAST, tangent.NeoHookeanSpec(n_contact=3.0, n_neck=2.0))
    scene = Scene(model="neohookean", preset="fast")
    keys = [(lam, 0.15, 0.5) for lam in (1e-3, 5e-4, 2.5e-4)]
    warm = solve_chunk(keys, scene, scene.settings())
    cold = solve_chunk(keys, scene, scene.settings(), reuse=False)
    assert [w["x_warm_start"] for w in warm] == [-1, 1, 1]
    assert [c["x_warm_start"] for c in cold] == [-1, -1, -1]
    for w, c in zip(warm, cold):
        assert w["converged"] and c["converged"]
        for q in ("h_center", "h_neck", "h0", "p_max"):
            assert w[q] == pytest.approx(c[q], rel=1e-7, abs=1e-9), q
