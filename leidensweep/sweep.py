"""Sweeps: plan a config's grid, solve it in parallel with continuation, checkpoint, assemble.

Owns the execution of `leidensweep run`:

* planning -- grid points map to the model's points (:meth:`Model.point
  <leidensweep.models.registry.Model.point>`); points with the same key (lambda and the
  model's named point parameters, to 12 digits: lambda alone for the half-space models,
  (lambda, l_H/R, nu) for the finite sphere) share one solve; the unique keys, sorted by
  lambda from large to small,
  are cut into contiguous chunks, so inside a chunk every solve starts from its
  neighbour's solution (continuation) and neighbours share band meshes and cached
  deflection operators (:func:`leidensweep.mesh.make_mesh`);
* execution -- chunks go to one :func:`leidensweep.executors.executor` (process pool or
  dask.distributed); a progress bar on a terminal, plain log lines otherwise;
* checkpoints -- each finished chunk is written atomically (fsync, rename) to
  `.<output>.part/chunk-NNNNN.npz`: plain arrays, read back with ``allow_pickle=False`` so a
  crafted file cannot run code, and tied to the config digest, the run digest (solver
  settings and package version), the names of the point keys and the chunk's grid points.  A re-run (or `--resume`)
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
import stat
import sys
import tempfile
import time
from concurrent.futures import as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__, cache, code_digest
from .config import Config
from .errors import ParameterError
from .executors import check_workers, connect_timeout, default_workers, executor
from .models import registry
from .scales import Material
from .checkpoints import OutputError, chunk_file, part_dir, read_chunk, remove_entry, write_chunk
from .store import encode, provenance, record, write_atomic
from .threads import pinned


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


lam_key = registry.lam_key


@dataclass
class Plan:
    """A config's grid points with what each solve depends on (computed once per point)."""

    points: list[dict]
    lams: np.ndarray
    scales: list | None       # Scales per point (dimensional sweeps), else None
    keys: list[tuple]         # solve keys; equal keys share one solve
    key_names: tuple = ("lam",)  # what each key entry is: lambda, then the model's point parameters


def plan(cfg: Config) -> Plan:
    """Grid points, their model points (lambda refused outside the accepted range before any
    work), their scales, and their solve keys (:meth:`Model.key
    <leidensweep.models.registry.Model.key>`)."""
    pts = cfg.points()
    model, g = cfg.scene.model_obj, cfg.scene.geo
    if cfg.dimensional:
        free = {q.name for q in model.params(g) if q.free}
        points = [model.point(params={**cfg.point, **{k: v for k, v in p.items() if k in free}},
                              material={**cfg.material, **{k: v for k, v in p.items() if k not in free}},
                              geometry=g, support_fraction=cfg.scene.support_fraction) for p in pts]
    else:
        points = [model.point(p["lam"], geometry=g) for p in pts]
    sc = [q.scales for q in points] if cfg.dimensional else None
    return Plan(pts, np.array([q.lam for q in points]), sc, [model.key(q) for q in points], model.key_names(g))


def plan_chunks(unique_keys, least: int = 1) -> list[list[tuple]]:
    """Contiguous runs of the solve keys sorted by lambda from large to small (independent of
    workers, so an interrupted run can be resumed with another worker count), at least
    `least` keys a run where there are that many (the model's ``chunk_least``)."""
    lams = sorted(unique_keys, reverse=True)
    n = len(lams)
    size = min(10, max(least, math.ceil(n / 8)))
    return [lams[i : i + size] for i in range(0, n, size)]


@pinned()  # BLAS on one thread per worker (leidensweep.threads)
def solve_chunk(tasks: list[tuple], scene, settings, reuse: bool = True) -> list[dict]:
    """Solve a contiguous run of keys with continuation (runs in a worker).

    reuse=False solves every point cold (no guess, empty caches): the baseline that the
    sweep benchmark compares against.
    """
    out = []
    prev = None
    model = scene.model_obj
    for key in tasks:
        if not reuse:
            cache.clear_all()
        try:
            sol = registry.solve_point(model, model.point_of_key(key, scene.geo), scene, settings, prev)
        except Exception as e:  # a solver crash is a failed point, not a dead sweep
            out.append({"lam": key[0], "key": list(key), "converged": False,
                        "message": f"{type(e).__name__}: {e}"})
            continue
        rec = record(sol)
        rec.update(lam=key[0], key=list(key))
        if sol.converged and registry.get(sol.model).continues and reuse:
            prev = sol
        out.append(rec)
    return out


def run_digest(cfg: Config, settings) -> str:
    """What a stored result depends on beyond the config: the solver settings that the
    presets expand to and the package version (a change of either makes it stale)."""
    blob = json.dumps({"config": cfg.digest(), "settings": settings.asdict(), "version": __version__,
                       "code": code_digest()},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _existing_attrs(path: Path) -> dict | None:
    import xarray as xr  # xarray (slow to import) only where a dataset is read

    try:
        with xr.open_dataset(path) as ds:
            return dict(ds.attrs)
    except Exception:  # not a netCDF we can read: treat as a foreign file
        return None


class OutputBusy(Exception):
    """Another run is writing the same output."""


@contextlib.contextmanager
def _locked(path: Path):
    """Hold an exclusive lock on `.<output>.lock` for the duration of a run."""
    lock = path.with_name(f".{path.name}.lock")
    try:  # never through a link: the lock file is ours, created here
        fh = os.fdopen(os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK, 0o644), "a+")
    except OSError as e:
        raise OutputError(f"cannot create the lock file {lock}: {e.strerror or e} (a link or not a"
                          " regular file there? remove it)") from None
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


def check_writable(path: Path, what: str = "output", *, overwrite: bool = True, inputs: tuple = ()) -> None:
    """Refuse, before any work, an output that cannot or must not be replaced: a folder,
    a device, FIFO, socket or symbolic link (never replaced), one of the command's own
    inputs, an existing file without `overwrite`, or one whose folder cannot be written."""
    path = Path(path)
    if str(path) in ("", "."):
        raise ParameterError(what, str(path), "a file name")
    if path.is_dir():
        raise ParameterError(what, str(path), "a file name, not a folder")
    try:
        st = path.lstat()
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise ParameterError(what, str(path), "a file in a writable folder", hint=e.strerror or str(e)) from None
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            kind = "a symbolic link" if stat.S_ISLNK(st.st_mode) else "not a regular file"
            raise ParameterError(what, str(path), "a regular file or a new name", hint=f"it is {kind}")
        for src in inputs:
            try:
                same = os.path.samefile(path, src)
            except OSError:
                same = False
            if same:
                raise ParameterError(what, str(path), "a file other than the command's input")
        if not overwrite:
            raise ParameterError(what, str(path), "a new file", hint="it exists: pass --overwrite to replace it")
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
    workers = check_workers(workers) or default_workers()
    if executor_kind == "dask":
        connect_timeout()   # a bad LEIDENSWEEP_CONNECT_TIMEOUT_S is refused before anything is planned or said
    check_writable(path, inputs=tuple(p for p in (cfg.source,) if p and Path(p).exists()))
    settings = cfg.scene.settings()
    digest, rdigest = cfg.digest(), run_digest(cfg, settings)
    pl = plan(cfg)
    unique = sorted(set(pl.keys))
    chunks = plan_chunks(unique, cfg.scene.model_obj.chunk_least)
    report = RunReport(path=path, n_points=len(pl.points), n_unique=len(unique), n_chunks=len(chunks))
    meta = {"config_digest": digest, "run_digest": rdigest, "version": __version__, "code": code_digest(),
            "key_names": list(pl.key_names)}
    with _locked(path):
        _clean_stale_temps(path)
        if _up_to_date(path, digest, rdigest, overwrite, quiet):
            report.up_to_date = True
            report.wall_time_s = time.perf_counter() - t0
            _failures_from(path, report)
            return report
        pdir = part_dir(path)
        fresh = _prepare_checkpoints(pdir, digest, meta, len(chunks), overwrite)
        results, todo = _load_checkpoints(pdir, chunks, meta, report)
        if todo:
            with _drop_if_empty(pdir, fresh):
                _solve_chunks(cfg, todo, settings, reuse, meta, pdir, results, report,
                              workers=workers, executor_kind=executor_kind, scheduler=scheduler, quiet=quiet)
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


def _up_to_date(path: Path, digest: str, rdigest: str, overwrite: bool, quiet: bool) -> bool:
    """True when `path` already holds this sweep, solved as this run would; OutputConflict
    when it holds another config (unless overwrite)."""
    if not path.exists() or overwrite:
        return False
    attrs = _existing_attrs(path)
    d = (attrs or {}).get("config_digest")
    if d != digest:
        raise OutputConflict(f"{path} holds a different sweep (config digest {d}, this config"
                             f" {digest}); choose another -o or pass --overwrite")
    if attrs.get("run_digest") == rdigest:
        return True
    if not quiet:
        print(f"leidensweep: notice: {path} was made by another package version or solver"
              " settings; solving it again", file=sys.stderr, flush=True)
    return False


def _prepare_checkpoints(pdir: Path, digest: str, meta: dict, n_chunks: int, overwrite: bool) -> bool:
    """The checkpoint folder of this run (kept when it holds this config's chunks); returns
    whether it was made fresh."""
    if (pdir.exists() or pdir.is_symlink()) and (not pdir.is_dir() or pdir.is_symlink()):
        # a file or link where the checkpoint folder goes (ours by name): it holds no chunks
        print(f"leidensweep: notice: removing {pdir}: not a checkpoint folder", file=sys.stderr, flush=True)
        remove_entry(pdir)
    if pdir.exists():
        mf = pdir / "manifest.json"
        try:
            if not mf.is_file() or mf.stat().st_size > (1 << 20):  # a manifest is a few hundred bytes
                raise ValueError("not a manifest")
            man = json.loads(mf.read_text())
        except (OSError, ValueError):
            man = {}
        if not isinstance(man, dict) or man.get("digest") != digest:
            if not overwrite:
                raise OutputConflict(f"{pdir} holds checkpoints of a different sweep; pass --overwrite"
                                     " to discard them")
            shutil.rmtree(pdir)
        elif overwrite:
            shutil.rmtree(pdir)
    fresh = not pdir.exists()
    try:
        pdir.mkdir(parents=True, exist_ok=True)
        (pdir / "manifest.json").write_text(json.dumps({"digest": digest, "n_chunks": n_chunks, **meta}))
    except OSError as e:
        raise OutputError(f"cannot write checkpoints into {pdir}: {e.strerror or e}") from None
    return fresh


def _load_checkpoints(pdir: Path, chunks: list, meta: dict, report: RunReport) -> tuple[dict, list]:
    """(records by key from the chunks already solved, the (index, chunk) pairs still to do)."""
    results: dict[tuple, dict] = {}
    todo = []
    for i, ch in enumerate(chunks):
        f = chunk_file(pdir, i)
        recs = read_chunk(f, {**meta, "chunk": i}, ch) if (f.exists() or f.is_symlink()) else None
        if recs is None:
            todo.append((i, ch))
            continue
        for rec in recs:
            results[tuple(rec["key"])] = rec
        report.n_from_checkpoint += len(recs)
    return results, todo


def estimate(cfg: Config, keys: list, settings, workers: int) -> str:
    """The start line's cost estimate: each point resolved to its rung (auto's choice too),
    the rung's measured cost per point, and the builds the points share (the finite
    sphere's FE correction per lambda band, l_H/R and nu), shared over the workers."""
    model, per_rung, builds = cfg.scene.model_obj, {}, {}
    try:
        for key in keys:
            label, per, bkey, build = model.cost(model.point_of_key(key, cfg.scene.geo), cfg.scene, settings)
            n, t = per_rung.get(label, (0, 0.0))
            per_rung[label] = (n + 1, t + per)
            if bkey is not None:
                builds[(label, bkey)] = build
    except Exception as e:  # noqa: BLE001 - an estimate never stops a run
        return f"no estimate ({type(e).__name__})"
    total = (sum(t for _, t in per_rung.values()) + sum(builds.values())) / max(1, workers)
    parts = [f"{lab} {n}" for lab, (n, _) in per_rung.items()]
    kinds: dict = {}
    for (_, bkey), t in builds.items():
        n, _t = kinds.get(bkey[0], (0, 0.0))
        kinds[bkey[0]] = (n + 1, t)
    parts += [f"{n} {kind} build(s) of ~{t:.2g} s" for kind, (n, t) in kinds.items()]
    return f"estimated {total:.3g} s ({', '.join(parts)})"


def _solve_chunks(cfg: Config, todo: list, settings, reuse: bool, meta: dict, pdir: Path, results: dict,
                  report: RunReport, *, workers: int, executor_kind: str, scheduler, quiet: bool) -> None:
    """Solve the chunks still to do on the executor, checkpointing each as it finishes."""
    n_todo = sum(len(c) for _, c in todo)
    if not quiet:
        est = estimate(cfg, [k for _, c in todo for k in c], settings, workers)
        print(f"[{cfg.name}] {n_todo} solves in {len(todo)} chunks on {workers} {executor_kind}"
              f" worker(s)" + (f", {report.n_from_checkpoint} from checkpoints" if report.n_from_checkpoint
                               else "") + f"; {est}", file=sys.stderr, flush=True)
    prog = _Progress(n_todo, quiet, cfg.name)
    with executor(executor_kind, workers, scheduler) as ex:
        # Smallest lambdas first: they cost the most, and starting the longest jobs
        # first keeps workers from idling at the end (longest-processing-time order).
        futs = {ex.submit(solve_chunk, ch, cfg.scene, settings, reuse): i for i, ch in reversed(todo)}
        try:
            for fut in as_completed(futs):
                recs = fut.result()
                write_chunk(pdir, futs[fut], recs, meta)
                for rec in recs:
                    results[tuple(rec["key"])] = rec
                report.n_solved += len(recs)
                prog.update(len(recs))
        finally:
            for f in futs:
                f.cancel()
            prog.close()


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
    checks = None
    if pl.scales is not None and cfg.scene.model_obj.judges_itself:  # one solve per point, judged by it
        checks = [(rec.get("slenderness", np.nan), list(rec.get("warnings", []))) for rec in records]
    elif pl.scales is not None:  # validity per grid point: points sharing a solve differ in l_H/R
        checks = [registry.assess(rec.get("model_used") or cfg.scene.model, sc,
                                  rec.get("h_center", np.nan) if rec["converged"] else np.nan,
                                  rec["lam"], cfg.scene.geo)
                  for rec, sc in zip(records, pl.scales)]
    attrs = {**provenance(cfg.scene.model, settings.asdict()), "config_text": cfg.text,
             "config_digest": digest, "run_digest": rdigest, "config_name": cfg.name,
             "grid_mode": cfg.mode, "geometry": cfg.scene.geometry, "preset": cfg.scene.preset,
             **{k: v for k, v in cfg.point.items()}}  # the model's fixed point parameters ([point])
    material = None
    if cfg.dimensional:
        material = Material(**cfg.material).asdict()
    return encode(records, dims=cfg.dims, shape=cfg.shape, coords=coords, scales=pl.scales,
                  material=material, attrs=attrs, checks=checks)
