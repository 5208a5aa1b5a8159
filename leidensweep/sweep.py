"""Sweeps: plan a config's grid, solve it in parallel with continuation, checkpoint, assemble.

Owns the execution of `leidensweep run`:

* planning -- grid points map to lambda (:mod:`leidensweep.scales`); points that share a
  lambda (to 12 digits) share one solve (for the finite sphere, model = fem, the key is
  (lambda, l_H/R, nu)); the unique keys, sorted by lambda from large to small,
  are cut into contiguous chunks, so inside a chunk every solve starts from its
  neighbour's solution (continuation) and neighbours share band meshes and cached
  deflection operators (:func:`leidensweep.mesh.make_mesh`);
* execution -- chunks go to one :func:`leidensweep.executors.executor` (process pool or
  dask.distributed); a progress bar on a terminal, plain log lines otherwise;
* checkpoints -- each finished chunk is written atomically to `.<output>.part/` beside the
  output, with a manifest holding the config digest; a re-run (or `--resume`) loads them and
  solves only the rest; a different config into the same output is refused unless
  overwrite;
* assembly -- the dataset of SPEC section 3 (:mod:`leidensweep.store`), written under a
  temporary name and renamed into place.  Failed points are stored with converged = 0,
  NaN values and their message.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import shutil
import sys
import time
from concurrent.futures import as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from . import api as _api  # noqa: F401  (imported here so forked workers start warm)
from .config import Config, solver_settings
from .errors import ParameterError
from .executors import default_workers, executor
from .scales import Material, scales_for

SCALARS = ("lam", "h_center", "h_neck", "r_neck", "h0", "p_max", "iterations", "wall_time_s",
           "residual", "force_error", "mass_error")
PROFILES = ("r", "h", "p")


class OutputConflict(Exception):
    """The output (or its checkpoints) belongs to a different config."""


@dataclass
class RunReport:
    path: Path
    n_points: int
    n_unique: int
    n_chunks: int
    n_solved: int = 0          # solves done by this run
    n_from_checkpoint: int = 0  # solves loaded from an interrupted run
    up_to_date: bool = False
    wall_time_s: float = 0.0
    failures: list = field(default_factory=list)  # (lam, message)

    @property
    def exit_code(self) -> int:
        return 3 if self.failures else 0


def lam_key(lam: float) -> float:
    return float(f"{lam:.12e}")


def point_lambdas(cfg: Config) -> tuple[list[dict], np.ndarray]:
    """Grid points and their lambda."""
    pts = cfg.points()
    if not cfg.dimensional:
        return pts, np.array([p["lam"] for p in pts])
    geo = cfg.scene.get("geometry", "sphere")
    return pts, np.array([scales_for(Material(**{**cfg.material, **p}), geo).lam for p in pts])


def point_keys(cfg: Config, pts, lams) -> list[tuple]:
    """What a solve depends on: (lambda, l_H/R, nu) for the finite sphere (model fem), lambda
    alone (and zeros) for every half-space model.  Equal keys share one solve."""
    if cfg.scene.get("model") != "fem" or not cfg.dimensional:
        return [(lam_key(v), 0.0, 0.0) for v in lams]
    out = []
    for p, v in zip(pts, lams):
        m = Material(**{**cfg.material, **p})
        out.append((lam_key(v), float(f"{scales_for(m).lH_over_R:.12e}"), float(m.nu)))
    return out


def plan_chunks(unique_keys) -> list[list[tuple]]:
    """Contiguous runs of the solve keys sorted by lambda from large to small (independent of
    workers, so an interrupted run can be resumed with another worker count)."""
    lams = sorted(unique_keys, reverse=True)
    n = len(lams)
    size = min(10, max(1, math.ceil(n / 8)))
    return [lams[i : i + size] for i in range(0, n, size)]


def solve_chunk(tasks: list[tuple], model: str, geometry: str, settings, reuse: bool = True,
                accuracy: float = 1e-3) -> list[dict]:
    """Solve a contiguous run of lambdas with continuation (runs in a worker).

    reuse=False solves every point cold (no guess, empty mesh and operator caches): the
    baseline that the sweep benchmark compares against.
    """
    from . import kernels, mesh
    from .api import solve

    out = []
    prev = None
    for key in tasks:
        lam = key[0]
        extra = {"lH_over_R": key[1], "nu": key[2]} if model == "fem" else {}
        if not reuse:
            kernels.clear_cache()
            mesh._make_mesh.cache_clear()
        try:
            sol = solve(lam, model=model, geometry=geometry, settings=settings,
                        guess=prev if model != "fem" else None, accuracy=accuracy, **extra)
        except Exception as e:  # a solver crash is a failed point, not a dead sweep
            out.append({"lam": lam, "key": list(key), "converged": False,
                        "message": f"{type(e).__name__}: {e}"})
            continue
        rec = {k: float(getattr(sol, k)) for k in SCALARS}
        rec.update(converged=bool(sol.converged), message=sol.message,
                   r=sol.r, h=sol.h, p=sol.p, model_used=sol.settings.get("rung", sol.model))
        rec["lam"] = lam
        rec["key"] = list(key)
        if sol.converged and sol.model == "halfspace" and reuse:
            prev = sol
        out.append(rec)
    return out


# -- checkpoints ---------------------------------------------------------------------------
def part_dir(path: Path) -> Path:
    return path.with_name(f".{path.name}.part")


def _write_chunk(pdir: Path, idx: int, records: list[dict]) -> None:
    """Checkpoint one finished chunk atomically (write a temporary file, then rename).

    Pickle, not netCDF: these files are private to the run, read back only by
    :func:`_read_chunk`, and pickling is ~50x cheaper than an npz of many small arrays on
    the main process, which shares the cores with the workers.
    """
    tmp = pdir / f"chunk-{idx:05d}.tmp"
    with open(tmp, "wb") as fh:
        pickle.dump({"version": __version__, "records": records}, fh, protocol=5)
    os.replace(tmp, pdir / f"chunk-{idx:05d}.pkl")


def _read_chunk(file: Path) -> list[dict]:
    with open(file, "rb") as fh:
        return pickle.load(fh)["records"]


def _existing_digest(path: Path) -> str | None:
    import xarray as xr

    try:
        with xr.open_dataset(path) as ds:
            return ds.attrs.get("config_digest")
    except (OSError, ValueError):
        return None


# -- the run -------------------------------------------------------------------------------
class _Progress:
    def __init__(self, total: int, quiet: bool, label: str):
        self.total, self.quiet, self.label = total, quiet, label
        self.done = 0
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.bar = None
        if not quiet and sys.stderr.isatty():
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="solve", desc=label, file=sys.stderr)
            except ImportError:  # pragma: no cover
                self.bar = None

    def update(self, n: int):
        self.done += n
        if self.quiet:
            return
        if self.bar is not None:
            self.bar.update(n)
            return
        now = time.perf_counter()
        if now - self.last > 10.0 or self.done == self.total:
            self.last = now
            el = now - self.t0
            rate = self.done / el if el > 0 else float("nan")
            eta = (self.total - self.done) / rate if rate > 0 else float("nan")
            print(f"[{self.label}] {self.done}/{self.total} solves ({100 * self.done / self.total:.0f} %),"
                  f" {rate:.1f}/s, ETA {eta:.0f} s", file=sys.stderr, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def run(cfg: Config, out: str | os.PathLike | None = None, *, workers: int | None = None,
        executor_kind: str = "process", scheduler: str | None = None, resume: bool = False,
        overwrite: bool = False, quiet: bool = False, reuse: bool = True) -> RunReport:
    """Run a sweep; see the module docstring.  Returns a :class:`RunReport`."""
    t0 = time.perf_counter()
    path = Path(out) if out is not None else Path("data") / f"{cfg.name}.nc"
    workers = workers or default_workers()
    if workers < 1:
        raise ParameterError("workers", workers, ">= 1")
    settings = solver_settings(cfg.scene)
    digest = cfg.digest()
    pts, lams = point_lambdas(cfg)
    keys = point_keys(cfg, pts, lams)
    unique = sorted(set(keys))
    chunks = plan_chunks(unique)
    report = RunReport(path=path, n_points=len(pts), n_unique=len(unique), n_chunks=len(chunks))

    pdir = part_dir(path)
    if path.exists() and not overwrite:
        d = _existing_digest(path)
        if d != digest:
            raise OutputConflict(f"{path} holds a different sweep (config digest {d}, this config"
                                 f" {digest}); choose another -o or pass --overwrite")
        report.up_to_date = True
        report.wall_time_s = time.perf_counter() - t0
        _failures_from(path, report)
        return report
    if pdir.exists():
        try:
            man = json.loads((pdir / "manifest.json").read_text())
        except (OSError, ValueError):
            man = {}
        if man.get("digest") != digest:
            if not overwrite:
                raise OutputConflict(f"{pdir} holds checkpoints of a different sweep; pass --overwrite"
                                     " to discard them")
            shutil.rmtree(pdir)
        elif overwrite:
            shutil.rmtree(pdir)
    pdir.mkdir(parents=True, exist_ok=True)
    (pdir / "manifest.json").write_text(json.dumps({"digest": digest, "n_chunks": len(chunks),
                                                    "version": __version__}))

    results: dict[float, dict] = {}
    todo = []
    for i, ch in enumerate(chunks):
        f = pdir / f"chunk-{i:05d}.pkl"
        if f.exists():
            recs = _read_chunk(f)
            for rec in recs:
                results[tuple(rec["key"])] = rec
            report.n_from_checkpoint += len(recs)
        else:
            todo.append((i, ch))
    model, geometry = cfg.scene["model"], cfg.scene["geometry"]
    prog = _Progress(sum(len(c) for _, c in todo), quiet, cfg.name)
    if todo:
        with executor(executor_kind, workers, scheduler) as ex:
            # Smallest lambdas first: they cost the most, and starting the longest jobs
            # first keeps workers from idling at the end (longest-processing-time order).
            acc = cfg.scene.get("accuracy", 1e-3)
            futs = {ex.submit(solve_chunk, ch, model, geometry, settings, reuse, acc): i
                    for i, ch in reversed(todo)}
            try:
                for fut in as_completed(futs):
                    recs = fut.result()
                    _write_chunk(pdir, futs[fut], recs)
                    for rec in recs:
                        results[tuple(rec["key"])] = rec
                    report.n_solved += len(recs)
                    prog.update(len(recs))
            except KeyboardInterrupt:
                for f in futs:
                    f.cancel()
                raise
            finally:
                prog.close()
    ds = assemble(cfg, pts, keys, results, settings, digest)
    from .store import write_atomic

    write_atomic(ds, path)
    shutil.rmtree(pdir, ignore_errors=True)
    report.failures = [(k[0], results[k]["message"]) for k in unique if not results[k]["converged"]]
    report.wall_time_s = time.perf_counter() - t0
    return report


def _failures_from(path: Path, report: RunReport) -> None:
    import xarray as xr

    with xr.open_dataset(path) as ds:
        bad = ds.converged.values.ravel() == 0
        if bad.any():
            lam = np.broadcast_to(ds.lam.values, ds.converged.shape).ravel()[bad]
            msg = np.broadcast_to(ds.message.values, ds.converged.shape).ravel()[bad]
            report.failures = sorted({(float(a), str(b)) for a, b in zip(lam, msg)})


def assemble(cfg: Config, pts, keys, results, settings, digest):
    """The sweep dataset (SPEC section 3)."""
    import xarray as xr

    from .store import annotate, provenance

    shape = cfg.shape
    dims = cfg.dims
    n = len(pts)
    nodes = max((results[k]["r"].size for k in set(keys) if "r" in results[k]), default=1)
    data = {k: np.full(n, np.nan) for k in SCALARS}
    conv = np.zeros(n, dtype=np.int8)
    msg = np.empty(n, dtype=object)
    used = np.empty(n, dtype=object)
    prof = {k: np.full((n, nodes), np.nan) for k in PROFILES}
    for i, key in enumerate(keys):
        rec = results[key]
        conv[i] = rec["converged"]
        msg[i] = rec.get("message", "")
        used[i] = rec.get("model_used", "")
        if rec["converged"]:
            for k in SCALARS:
                data[k][i] = rec[k]
            for k in PROFILES:
                prof[k][i, : rec[k].size] = rec[k]
        else:
            data["iterations"][i] = rec.get("iterations", np.nan)
            data["wall_time_s"][i] = rec.get("wall_time_s", np.nan)
            data["residual"][i] = rec.get("residual", np.nan)
        data["lam"][i] = float(key[0])
    coords = {}
    if cfg.mode == "product":
        for a in cfg.axes:
            coords[a.name] = (a.name, a.values)
    else:
        for a in cfg.axes:
            coords[a.name] = ("point", a.values)
    var = {}
    for k in SCALARS:
        if k == "lam" and not cfg.dimensional:
            continue  # lam is the coordinate itself
        var[k] = (dims, data[k].reshape(shape))
    var["converged"] = (dims, conv.reshape(shape))
    var["message"] = (dims, msg.reshape(shape).astype(str))
    var["model_used"] = (dims, used.reshape(shape).astype(str))
    for k in PROFILES:
        var[k] = (dims + ("node",), prof[k].reshape(shape + (nodes,)))
    if cfg.dimensional:
        sc = [scales_for(Material(**{**cfg.material, **p}), cfg.scene.get("geometry", "sphere")) for p in pts]
        for k in ("l_H", "delta_H", "P_H"):
            var[k] = (dims, np.array([getattr(s, k) for s in sc]).reshape(shape))
        var["h_center_m"] = (dims, data["h_center"].reshape(shape) * var["delta_H"][1])
        var["h_neck_m"] = (dims, data["h_neck"].reshape(shape) * var["delta_H"][1])
        var["lH_over_R"] = (dims, np.array([s.lH_over_R for s in sc]).reshape(shape))
        swept = {a.name for a in cfg.axes}
        for k, v in Material(**cfg.material).asdict().items():
            if k not in swept:
                var[k] = ((), float(v))
    ds = xr.Dataset(var, coords=coords)
    ds.attrs.update(provenance(cfg.scene["model"], settings.asdict()))
    ds.attrs.update(config_text=cfg.text, config_digest=digest, config_name=cfg.name,
                    grid_mode=cfg.mode, geometry=cfg.scene["geometry"],
                    preset=str(cfg.scene["preset"]))
    ds = annotate(ds)
    if "lH_over_R" in ds:
        ds["lH_over_R"].attrs.update(units="1", long_name="finite-size parameter l_H / R")
    return ds
