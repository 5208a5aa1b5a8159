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
* checkpoints -- each finished chunk is written atomically (fsync, rename) to
  `.<output>.part/chunk-NNNNN.npz`: plain arrays, read back with ``allow_pickle=False`` so a
  crafted file cannot run code, and tied to the config digest, the run digest (solver
  settings and package version) and the chunk's grid points.  A re-run (or `--resume`)
  loads them and solves only the rest; a damaged or foreign chunk is re-solved with a
  one-line notice.  A different config into the same output is refused unless overwrite;
* safety -- one run per output at a time (a lock file `.<output>.lock`), temporary files
  of killed runs removed, the output folder checked before any work, and write failures
  (disk full) reported in one line with the checkpoints kept;
* assembly -- the dataset of docs/datasets.md (:mod:`leidensweep.store`), written under a
  temporary name and renamed into place.  Failed points are stored with converged = 0,
  NaN values and their message.  An output made by another package version or other
  solver settings (its `run_digest`) is stale and solved again.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import math
import os
import shutil
import sys
import tempfile
import time
from concurrent.futures import as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__, kernels, mesh
from .api import solve  # imported here, so forked workers start warm
from .config import Config
from .errors import ParameterError
from .executors import default_workers, executor
from .scales import Material
from .store import PROFILES, SCALARS, encode, fsync_replace, provenance, record, write_atomic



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


@dataclass
class Plan:
    """A config's grid points with what each solve depends on (computed once per point)."""

    points: list[dict]
    lams: np.ndarray
    scales: list | None       # Scales per point (dimensional sweeps), else None
    keys: list[tuple]         # solve keys; equal keys share one solve


def finite_size_matters(scene) -> bool:
    """Whether a solve depends on l_H/R and nu beyond lambda: the finite sphere, and `auto`
    on the sphere (it picks fem where the half-space models' finite-size error is too large)."""
    return scene.model == "fem" or (scene.model == "auto" and "fem" in scene.geo.models)


def plan(cfg: Config) -> Plan:
    """Grid points, their lambda (refused outside the accepted range before any work), their
    scales, and their solve keys: (lambda, l_H/R, nu) for the finite sphere (model fem),
    lambda alone (and zeros) for every half-space model."""
    pts = cfg.points()
    if not cfg.dimensional:
        lams = np.array([p["lam"] for p in pts])
        return Plan(pts, lams, None, [(lam_key(v), 0.0, 0.0) for v in lams])
    g = cfg.scene.geo
    mats = [Material(**{**cfg.material, **p}) for p in pts]
    sc = [g.checked_scales(m) for m in mats]
    lams = np.array([s.lam for s in sc])
    if finite_size_matters(cfg.scene):
        keys = [(lam_key(s.lam), float(f"{s.lH_over_R:.12e}"), float(m.nu)) for s, m in zip(sc, mats)]
    else:
        keys = [(lam_key(v), 0.0, 0.0) for v in lams]
    return Plan(pts, lams, sc, keys)


def plan_chunks(unique_keys) -> list[list[tuple]]:
    """Contiguous runs of the solve keys sorted by lambda from large to small (independent of
    workers, so an interrupted run can be resumed with another worker count)."""
    lams = sorted(unique_keys, reverse=True)
    n = len(lams)
    size = min(10, max(1, math.ceil(n / 8)))
    return [lams[i : i + size] for i in range(0, n, size)]


def key_has_size(tasks) -> bool:
    """A dimensional plan's keys carry l_H/R (> 0); a lam sweep's are (lam, 0, 0)."""
    return bool(tasks) and tasks[0][1] > 0


def solve_chunk(tasks: list[tuple], scene, settings, reuse: bool = True) -> list[dict]:
    """Solve a contiguous run of lambdas with continuation (runs in a worker).

    reuse=False solves every point cold (no guess, empty mesh and operator caches): the
    baseline that the sweep benchmark compares against.
    """
    out = []
    prev = None
    finite = finite_size_matters(scene) and key_has_size(tasks)
    for key in tasks:
        lam = key[0]
        extra = {"lH_over_R": key[1], "nu": key[2]} if finite else {}
        if not reuse:
            kernels.clear_cache()
            mesh._make_mesh.cache_clear()
        try:
            sol = solve(lam, scene=scene, settings=settings, guess=prev, **extra)
        except Exception as e:  # a solver crash is a failed point, not a dead sweep
            out.append({"lam": lam, "key": list(key), "converged": False,
                        "message": f"{type(e).__name__}: {e}"})
            continue
        rec = record(sol)
        rec.update(lam=lam, key=list(key))
        if sol.converged and sol.model == "halfspace" and reuse:
            prev = sol
        out.append(rec)
    return out


# -- checkpoints ---------------------------------------------------------------------------
def part_dir(path: Path) -> Path:
    return path.with_name(f".{path.name}.part")


def chunk_file(pdir: Path, idx: int) -> Path:
    return pdir / f"chunk-{idx:05d}.npz"


def run_digest(cfg: Config, settings) -> str:
    """What a stored result depends on beyond the config: the solver settings that the
    presets expand to and the package version (a change of either makes it stale)."""
    blob = json.dumps({"config": cfg.digest(), "settings": settings.asdict(), "version": __version__},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _encode_chunk(records: list[dict], meta: dict) -> dict:
    """A chunk as plain arrays (no object arrays: it is read back with allow_pickle=False)."""
    n = len(records)
    arrs = {"meta": np.array(json.dumps(meta)), "keys": np.array([r["key"] for r in records], float).reshape(n, 3)}
    for k in SCALARS:
        arrs[k] = np.array([float(r.get(k, np.nan)) for r in records])
    arrs["converged"] = np.array([bool(r["converged"]) for r in records])
    arrs["message"] = np.array([str(r.get("message", "")) for r in records], dtype=str)
    arrs["model_used"] = np.array([str(r.get("model_used", "")) for r in records], dtype=str)
    sizes = np.array([r["r"].size if "r" in r else 0 for r in records], dtype=np.int64)
    arrs["sizes"] = sizes
    for k in PROFILES:
        parts = [np.asarray(r[k], float) for r in records if "r" in r]
        arrs[k] = np.concatenate(parts) if parts else np.zeros(0)
    return arrs


def _decode_chunk(z) -> list[dict]:
    out = []
    offs = np.concatenate(([0], np.cumsum(z["sizes"])))
    for i, key in enumerate(z["keys"]):
        rec = {k: float(z[k][i]) for k in SCALARS}
        rec.update(key=[float(v) for v in key], converged=bool(z["converged"][i]),
                   message=str(z["message"][i]), model_used=str(z["model_used"][i]))
        if z["sizes"][i] > 0:
            for k in PROFILES:
                rec[k] = np.array(z[k][offs[i] : offs[i + 1]])
        out.append(rec)
    return out


def _write_chunk(pdir: Path, idx: int, records: list[dict], meta: dict) -> None:
    """Checkpoint one finished chunk atomically: an npz of plain arrays, fsynced, renamed."""
    final = chunk_file(pdir, idx)
    tmp = final.with_suffix(".tmp")
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, **_encode_chunk(records, {**meta, "chunk": idx}))
        fsync_replace(tmp, final)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"cannot write checkpoint {final}: {e.strerror or e}; the chunks finished"
                          f" so far are kept in {pdir}: free space (or fix permissions) and re-run"
                          " the same command") from None


def _read_chunk(file: Path, meta: dict, keys: list[tuple]) -> list[dict] | None:
    """The records of a checkpoint, or None (with a one-line notice) when it is damaged or
    belongs to another run: other config, settings, package version or chunk plan."""
    why = None
    try:
        with np.load(file, allow_pickle=False) as z:
            got = json.loads(str(z["meta"][()]))
            if not isinstance(got, dict):
                why = "no run metadata"
            elif got.get("version") != meta["version"]:
                why = f"made by leidensweep {got.get('version')}, this is {meta['version']}"
            elif got.get("config_digest") != meta["config_digest"]:
                why = "it belongs to another config"
            elif got.get("run_digest") != meta["run_digest"]:
                why = "it was solved with other solver settings"
            elif got.get("chunk") != meta["chunk"]:
                why = f"it holds chunk {got.get('chunk')}, not {meta['chunk']}"
            if why is None:
                recs = _decode_chunk(z)
                if [tuple(r["key"]) for r in recs] != [tuple(k) for k in keys]:
                    why = "its grid points are not this chunk's"
    except Exception as e:  # damaged files come in every shape: zip, npy, json, key errors
        why = f"unreadable ({type(e).__name__})"
    if why is not None:
        print(f"leidensweep: notice: re-solving checkpoint {file}: {why}", file=sys.stderr, flush=True)
        file.unlink(missing_ok=True)
        return None
    return recs


def _existing_attrs(path: Path) -> dict | None:
    import xarray as xr  # xarray (slow to import) only where a dataset is read

    try:
        with xr.open_dataset(path) as ds:
            return dict(ds.attrs)
    except Exception:  # not a netCDF we can read: treat as a foreign file
        return None


class OutputBusy(Exception):
    """Another run is writing the same output."""


class OutputError(Exception):
    """An output or checkpoint could not be written (disk full, permissions)."""


@contextlib.contextmanager
def _locked(path: Path):
    """Hold an exclusive lock on `.<output>.lock` for the duration of a run."""
    lock = path.with_name(f".{path.name}.lock")
    fh = open(lock, "a+")
    try:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputBusy(f"{path} is busy: another leidensweep run is writing it; wait for it"
                             " to finish or choose another -o") from None
        yield
    finally:
        fh.close()


def _clean_stale_temps(path: Path) -> None:
    """Remove `.<output>.tmp-PID` files left by a run that was killed while writing."""
    for tmp in path.parent.glob(f".{path.name}.tmp-*"):
        try:
            pid = int(tmp.name.rsplit("-", 1)[1])
            os.kill(pid, 0)
            alive = pid != os.getpid()
        except (ValueError, ProcessLookupError):
            alive = False
        except PermissionError:
            alive = True
        if not alive:
            tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def _drop_if_empty(pdir: Path, fresh: bool):
    """A run that fails before its first checkpoint (e.g. no scheduler) leaves no folder."""
    try:
        yield
    except BaseException:
        if fresh and not any(pdir.glob("chunk-*.npz")):
            shutil.rmtree(pdir, ignore_errors=True)
        raise


def check_writable(path: Path, what: str = "output") -> None:
    """Refuse, before any work, an output whose folder cannot be created or written."""
    if str(path) in ("", "."):
        raise ParameterError(what, str(path), "a file name")
    if path.is_dir():
        raise ParameterError(what, str(path), "a file name, not a folder")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path.parent):
            pass
    except OSError as e:
        raise ParameterError(what, str(path), "a file in a writable folder", hint=e.strerror or str(e)) from None


# -- the run -------------------------------------------------------------------------------
class _Progress:
    def __init__(self, total: int, quiet: bool, label: str):
        self.total, self.quiet, self.label = total, quiet, label
        self.done = 0
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.bar = None
        if not quiet and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="solve", desc=label, file=sys.stderr)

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
        executor_kind: str = "process", scheduler: str | None = None,
        overwrite: bool = False, quiet: bool = False, reuse: bool = True) -> RunReport:
    """Run a sweep; see the module docstring.  Returns a :class:`RunReport`.

    Everything that can be refused is refused before the first solve: the output location,
    a busy output (another run holds its lock), a lambda outside the accepted range, an
    unreachable scheduler.
    """
    t0 = time.perf_counter()
    path = Path(out) if out is not None else Path("data") / f"{cfg.name}.nc"
    workers = workers or default_workers()
    if workers < 1:
        raise ParameterError("workers", workers, ">= 1")
    check_writable(path)
    settings = cfg.scene.settings()
    digest = cfg.digest()
    rdigest = run_digest(cfg, settings)
    pl = plan(cfg)
    keys = pl.keys
    unique = sorted(set(keys))
    chunks = plan_chunks(unique)
    report = RunReport(path=path, n_points=len(pl.points), n_unique=len(unique), n_chunks=len(chunks))
    with _locked(path):
        _clean_stale_temps(path)
        pdir = part_dir(path)
        if path.exists() and not overwrite:
            attrs = _existing_attrs(path)
            d = (attrs or {}).get("config_digest")
            if d != digest:
                raise OutputConflict(f"{path} holds a different sweep (config digest {d}, this config"
                                     f" {digest}); choose another -o or pass --overwrite")
            if attrs.get("run_digest") == rdigest:
                report.up_to_date = True
                report.wall_time_s = time.perf_counter() - t0
                _failures_from(path, report)
                return report
            if not quiet:
                print(f"leidensweep: notice: {path} was made by another package version or solver"
                      " settings; solving it again", file=sys.stderr, flush=True)
        if pdir.exists():
            try:
                man = json.loads((pdir / "manifest.json").read_text())
            except (OSError, ValueError):
                man = {}
            if not isinstance(man, dict) or man.get("digest") != digest:
                if not overwrite:
                    raise OutputConflict(f"{pdir} holds checkpoints of a different sweep; pass --overwrite"
                                         " to discard them")
                shutil.rmtree(pdir)
            elif overwrite:
                shutil.rmtree(pdir)
        meta = {"config_digest": digest, "run_digest": rdigest, "version": __version__}
        fresh = not pdir.exists()
        try:
            pdir.mkdir(parents=True, exist_ok=True)
            (pdir / "manifest.json").write_text(json.dumps({"digest": digest, "n_chunks": len(chunks),
                                                            **meta}))
        except OSError as e:
            raise OutputError(f"cannot write checkpoints into {pdir}: {e.strerror or e}") from None

        results: dict[tuple, dict] = {}
        todo = []
        for i, ch in enumerate(chunks):
            f = chunk_file(pdir, i)
            recs = _read_chunk(f, {**meta, "chunk": i}, ch) if f.exists() else None
            if recs is None:
                todo.append((i, ch))
                continue
            for rec in recs:
                results[tuple(rec["key"])] = rec
            report.n_from_checkpoint += len(recs)
        n_todo = sum(len(c) for _, c in todo)
        if todo and not quiet:
            print(f"[{cfg.name}] {n_todo} solves in {len(todo)} chunks on {workers} {executor_kind}"
                  f" worker(s)" + (f", {report.n_from_checkpoint} from checkpoints" if report.n_from_checkpoint
                                   else ""), file=sys.stderr, flush=True)
        prog = _Progress(n_todo, quiet, cfg.name)
        if todo:
            with _drop_if_empty(pdir, fresh), executor(executor_kind, workers, scheduler) as ex:
                # Smallest lambdas first: they cost the most, and starting the longest jobs
                # first keeps workers from idling at the end (longest-processing-time order).
                futs = {ex.submit(solve_chunk, ch, cfg.scene, settings, reuse): i
                        for i, ch in reversed(todo)}
                try:
                    for fut in as_completed(futs):
                        recs = fut.result()
                        _write_chunk(pdir, futs[fut], recs, meta)
                        for rec in recs:
                            results[tuple(rec["key"])] = rec
                        report.n_solved += len(recs)
                        prog.update(len(recs))
                finally:
                    for f in futs:
                        f.cancel()
                    prog.close()
        ds = assemble(cfg, pl, results, settings, digest, rdigest)
        try:
            write_atomic(ds, path)
        except OSError as e:
            raise OutputError(f"cannot write {path}: {e.strerror or e}; every solved chunk is kept in"
                              f" {pdir}: free space (or fix permissions) and re-run the same command") from None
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


def assemble(cfg: Config, pl: Plan, results: dict, settings, digest: str, rdigest: str = ""):
    """The sweep dataset (docs/datasets.md), through the one encoder :func:`store.encode`."""
    if cfg.mode == "product":
        coords = {a.name: (a.name, a.values) for a in cfg.axes}
    else:
        coords = {a.name: ("point", a.values) for a in cfg.axes}
    records = [{**results[k], "lam": float(k[0])} for k in pl.keys]
    attrs = {**provenance(cfg.scene.model, settings.asdict()), "config_text": cfg.text,
             "config_digest": digest, "run_digest": rdigest, "config_name": cfg.name,
             "grid_mode": cfg.mode, "geometry": cfg.scene.geometry, "preset": cfg.scene.preset}
    material = None
    if cfg.dimensional:
        material = Material(**cfg.material).asdict()
    return encode(records, dims=cfg.dims, shape=cfg.shape, coords=coords, scales=pl.scales,
                  material=material, attrs=attrs, geometry=cfg.scene.geometry, model=cfg.scene.model)
