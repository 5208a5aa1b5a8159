"""Command line (click): a thin layer over the Python API.

Bad input never produces a traceback: every error is one line on stderr that names the
field and the allowed range, and the exit code is 2.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import click

from . import __version__, measurements, reports, store, sweep, threads
from . import config as cfgmod
from .infer import MAX_TIME_S as MAX_INFER_S, check_options, infer
from .api import drop, solve
from .errors import ParameterError
from .executors import Terminated, check_workers, interruptible, workers_killed
from .dynamics.scene import DROP_PARAMS, Outcome
from .models import registry
from .scales import LONG_NAMES, UNITS, Material
from .scene import GEOMETRIES, METHODS, MODELS, PRESET_NAMES, SCENE_FIELDS, Scene
from .checkpoints import OutputError
from .sweep import OutputBusy, OutputConflict, check_writable

@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="leidensweep")
@click.option("--blas-threads", type=int, default=None,
              help="BLAS threads per solving process (default 1; 0: the library's default;"
                   " also LEIDENSWEEP_BLAS_THREADS)")
@click.pass_context
def cli(ctx, blas_threads):
    """Elastic Leidenfrost floating of soft spheres, steady and in time (Binysh et al.)."""
    ctx.with_resource(interruptible())   # SIGTERM and an inherited-ignored SIGINT: every command
    if blas_threads is not None:
        threads.check_threads(blas_threads, "blas-threads")
        # through the environment, so pool workers and dask's local workers inherit it
        os.environ[threads.ENV] = str(blas_threads)
    threads.blas_threads()  # a bad LEIDENSWEEP_BLAS_THREADS is refused here, not in every worker


def _material_options(f):
    """--R, --E, ... --delta-T: every Material field, its long name and SI unit (scales)."""
    for name in reversed(Material.names()):
        f = click.option(f"--{name.replace('_', '-')}", name, type=float, default=None,
                         help=f"{LONG_NAMES[name]} [{UNITS[name]}] (default {getattr(Material(), name):g})")(f)
    return f


@cli.command("solve")
@click.option("--lambda", "lam", type=float, default=None,
              help="elastic Leidenfrost number (non-dimensional solve)")
@_material_options
@click.option("--model", type=click.Choice(MODELS), default="halfspace", show_default=True)
@click.option("--geometry", type=click.Choice(GEOMETRIES), default="sphere", show_default=True)
@click.option("--preset", type=click.Choice(PRESET_NAMES), default="default", show_default=True,
              help="accuracy preset of the halfspace solver")
@click.option("--method", type=click.Choice(METHODS), default="newton",
              show_default=True, help="newton (the solver) or picard (the paper's scheme)")
@click.option("--accuracy", type=float, default=1e-3, show_default=True,
              help="relative accuracy target of --model auto")
@click.option("--refine", type=float, default=None,
              help="extra uniform mesh refinement on top of the preset (halfspace)")
@click.option("--tol", type=float, default=None, help="Newton tolerance on the scaled residual")
@click.option("--max-time", "max_time_s", type=float, default=None,
              help="wall-time cap of the solve [s] (default: the model's; not converged past it)")
@click.option("--relax", type=float, default=None,
              help="under-relaxation of --method picard (default 0.5: converges for lambda >= 0.1;"
                   " 0.05 reaches 1e-4)")
@click.option("--lH-over-R", "lh_over_r", type=float, default=None,
              help="finite-size parameter l_H/R for a non-dimensional --model fem or neohookean solve")
@click.option("--support-fraction", "support_fraction", type=float, default=0.0, show_default=True,
              help="a support carries this fraction of the weight (0 <= F < 1): the steady float under (1 - F) W")
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text",
              show_default=True)
@click.option("--save", type=click.Path(dir_okay=False), default=None,
              help="write r, h, p (with units) to this netCDF file")
@click.option("--overwrite", is_flag=True, help="replace an existing --save file")
def solve_cmd(lam, lh_over_r, fmt, save, overwrite, **options):
    """Solve one scene: --lambda L, or dimensional --R/--E/... (Table S2 defaults)."""
    material = {k: v for k, v in options.items() if k not in SCENE_FIELDS and v is not None}
    if save is not None:
        check_writable(Path(save), "save", overwrite=overwrite)
        companion = Path(save).with_suffix(".displacement.nc")   # a FE field may go beside it
        if companion.exists() or companion.is_symlink():
            check_writable(companion, "save", overwrite=overwrite)
    scene = Scene(**{k: v for k, v in options.items() if k in SCENE_FIELDS})
    if lam is None and not material:
        raise click.UsageError("give --lambda, or dimensional parameters such as --R and --E")
    sol = solve(lam, scene=scene, lH_over_R=lh_over_r, **material)
    if fmt == "json":
        click.echo(json.dumps(sol.summary(), indent=2))
    else:
        click.echo(reports.solution_text(sol))
    if save:  # after the result is printed: a full disk loses the file, not the solve
        paths = _saved(save, lambda: store.save_solution(sol, save, overwrite))
        if len(paths) > 1:  # on stderr: --format json keeps stdout pure JSON
            click.echo(f"wrote {' and '.join(map(str, paths))}", err=True)
    if not sol.converged:
        sys.exit(3)


def _drop_options(f):
    """`leidensweep drop`'s options, one per row of the drop table (DROP_PARAMS): the same
    names, defaults and help as the API's keywords and configs (the table validates)."""
    for p in reversed([p for p in DROP_PARAMS if p.cli]):
        if p.flag:
            opt = click.option(f"--{p.flag_name}/--no-{p.flag_name}", p.name, default=p.default, show_default=True,
                               help=p.help)
        elif p.choices:
            opt = click.option(f"--{p.flag_name}", p.name, type=click.Choice(p.choices), default=p.default,
                               show_default=True, help=p.help)
        else:
            opt = click.option(f"--{p.flag_name}", p.name, type=float, default=p.default,
                               show_default=p.default is not None, help=p.help)
        f = opt(f)
    return f


@cli.command("drop")
@_material_options
@_drop_options
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text", show_default=True)
@click.option("--save", type=click.Path(dir_okay=False), default=None,
              help="write the time series and profiles (netCDF, SI units) here")
@click.option("--overwrite", is_flag=True, help="replace an existing --save file")
@click.option("--quiet", is_flag=True, help="no progress lines on stderr (a long run tells its time every 5 s)")
def drop_cmd(fmt, save, overwrite, quiet, **options):
    """The sphere in time: released (or lowered on a string) above the plate, until it
    touches, settles on its film, or --t-end (docs/dynamics.md).  Exit status: 0 float, touch
    or running (--t-end came first), 2 bad input, 3 the integration failed, 4 stopped at a
    cap (--max-time, --max-steps) with the state it reached."""
    keywords = {k: v for k, v in options.items() if v is not None}
    if save is not None:
        check_writable(Path(save), "save", overwrite=overwrite)
    run = drop(progress=None if quiet else (lambda msg: click.echo(f"leidensweep drop: {msg}", err=True)),
               **keywords)
    # printed before the file is written: a full disk loses the file, not the result
    click.echo(json.dumps(run.summary(), indent=2) if fmt == "json" else reports.drop_text(run))
    if save:
        _saved(save, lambda: store.write_atomic(store.drop_dataset(run), save, overwrite))
    sys.exit({Outcome.FAILED: 3, Outcome.STOPPED: 4}.get(run.outcome, 0))


@cli.command("run")
@click.argument("config_path", metavar="CONFIG.toml", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="output netCDF (default data/<config name>.nc)")
@click.option("--workers", type=int, default=None, help="parallel workers (default: all cores)")
@click.option("--executor", "executor_kind", type=click.Choice(["process", "dask"]),
              default="process", show_default=True)
@click.option("--scheduler", default=None,
              help="dask scheduler address (default: start a LocalCluster on loopback)")
@click.option("--resume", is_flag=True,
              help="continue an interrupted run, keeping its checkpoints (a plain re-run of the same"
                   " config does too); refused with --overwrite")
@click.option("--overwrite", is_flag=True, help="replace an output that belongs to another config")
@click.option("--quiet", is_flag=True, help="no progress bar or log lines")
@click.option("--max-points", type=int, default=None,
              help="largest grid accepted (default: what this machine's memory and the output's disk hold)")
def run_cmd(config_path, output, workers, executor_kind, scheduler, resume, overwrite, quiet, max_points):
    """Run the sweep described by CONFIG.toml (reference: docs/configs.md).

    Exit status: 0 all points converged; 1 an output could not be written (checkpoints are
    kept); 2 bad input; 3 some points failed (stored with converged = 0 and their message);
    130 interrupted by SIGINT, 143 by SIGTERM (finished chunks are kept: re-run to continue).
    """
    check_workers(workers)
    if resume and overwrite:
        raise ParameterError("resume", True, "not with --overwrite (--resume keeps the checkpoints that"
                             " --overwrite discards)")
    if max_points is not None and max_points < 1:
        raise ParameterError("max-points", max_points, ">= 1")
    cfg = cfgmod.load(config_path, max_points=max_points, folder=Path(output).parent if output else "data")
    try:
        rep = sweep.run(cfg, output, workers=workers, executor_kind=executor_kind,
                        scheduler=scheduler, overwrite=overwrite, quiet=quiet)
    except KeyboardInterrupt as e:
        click.echo(reports.interrupted_text(Path(output or f"data/{cfg.name}.nc"), isinstance(e, Terminated)),
                   err=True)
        sys.exit(143 if isinstance(e, Terminated) else 130)
    click.echo(reports.run_text(rep))
    sys.exit(rep.exit_code)


@cli.command("fit")
@click.argument("data", metavar="DATA.nc", type=click.Path(dir_okay=False))
@click.option("-o", "--outdir", type=click.Path(file_okay=False), default="results", show_default=True)
@click.option("--window", default=None, help='override the automatic window, e.g. "lam<1e-6"')
@click.option("--settle", type=float, default=0.02, show_default=True,
              help="local-slope tolerance of the automatic window rule")
@click.option("--include-invalid", is_flag=True,
              help="keep points outside the validity of their model (left out by default)")
@click.option("--no-mesh-check", is_flag=True,
              help="skip re-solving the regimes on another mesh preset (the mesh part of the"
                   " asymptotic rows' systematic error)")
@click.option("--no-figure", is_flag=True, help="write the tables only (no overview figure)")
@click.option("--quiet", is_flag=True, help="no progress lines on stderr")
def fit_cmd(data, outdir, window, settle, include_invalid, no_mesh_check, no_figure, quiet):
    """Fit scaling exponents (with standard errors) of a 1-D sweep; tables + figure in OUTDIR."""
    stem = Path(data).stem
    progress = None if quiet else (lambda msg: click.echo(f"leidensweep fit {stem}: {msg}", err=True))
    md, note = reports.fit_report(reports.open_dataset(data), outdir, stem, window=window, settle=settle,
                                  include_invalid=include_invalid, mesh_check=not no_mesh_check,
                                  figure=not no_figure, progress=progress)
    if note:
        click.echo(f"leidensweep: notice: {note}", err=True)
    click.echo(md)
    click.echo(f"wrote {outdir}/{stem}_fit.{{csv,md,json{'' if no_figure else ',png,pdf'}}}")


@cli.command("figures")
@click.option("--data", "datadir", type=click.Path(file_okay=False), default="data", show_default=True)
@click.option("-o", "--outdir", type=click.Path(file_okay=False), default="figures", show_default=True)
@click.option("--workers", type=int, default=None, help="parallel workers (default: all cores)")
def figures_cmd(datadir, outdir, workers):
    """Draw every paper figure whose dataset exists in DATA (run the configs first)."""
    reports.draw_figures(datadir, outdir, progress=lambda p: click.echo(f"wrote {p}"), workers=workers)


@cli.command("power")
@click.argument("data", metavar="DATA.nc", type=click.Path(dir_okay=False))
@click.option("-o", "--outdir", type=click.Path(file_okay=False), default="results", show_default=True)
@click.option("--figdir", type=click.Path(file_okay=False), default="figures", show_default=True)
@click.option("--n-sims", type=int, default=20000, show_default=True, help="synthetic datasets per (n, sigma)")
@click.option("--seed", type=int, default=0, show_default=True)
def power_cmd(data, outdir, figdir, n_sims, seed):
    """Fig S2: Monte-Carlo power to tell the neck law R^(43/96) from the contact law R^(7/12)."""
    lines = reports.power_report(reports.open_dataset(data), outdir, figdir, n_sims=n_sims, seed=seed,
                                 progress=lambda msg: click.echo(f"leidensweep power: {msg}", err=True))
    click.echo("\n".join(lines))
    click.echo(f"wrote {outdir}/power.csv, {outdir}/power.md, {figdir}/figS2.png")


def _saved(path, write):
    """Run a --save write; a failure (disk full, permissions) is one line naming the file."""
    try:
        return write()
    except FileExistsError:
        raise OutputError(f"cannot write {path}: it was created meanwhile (by another run?); nothing was replaced"
                          " (--overwrite replaces it)") from None
    except OSError as e:
        raise OutputError(f"cannot write {path}: {e.strerror or e}") from None


@cli.command("infer")
@click.argument("data", metavar="DATA", type=click.Path(dir_okay=False))
@click.option("--fit", "fit", required=True, help="parameters to fit, comma-separated (e.g. E,delta_T)")
@click.option("--fixed", multiple=True, help="NAME=VALUE held fixed (SI or with a unit: R=7mm); repeatable")
@click.option("--start", multiple=True, help="NAME=VALUE starting value of a fitted parameter (default Table S2)")
@click.option("--model", type=click.Choice(MODELS), default="auto", show_default=True,
              help="the model (auto: the finite sphere where it matters)")
@click.option("--accuracy", type=float, default=None,
              help="model accuracy for --model auto (default: a third of the smallest relative noise)")
@click.option("--preset", type=click.Choice(registry.MESH_PRESETS), default="default", show_default=True,
              help="mesh preset of the half-space table")
@click.option("--workers", type=int, default=None, help="processes for the finite-sphere solves (default: all cores)")
@click.option("--no-intervals", is_flag=True, help="skip the profile-likelihood intervals (faster)")
@click.option("--max-time", "max_time", type=float, default=MAX_INFER_S, show_default=True,
              help="refuse a fit whose estimated work exceeds this many seconds (printed at the start)")
@click.option("--quiet", is_flag=True, help="no progress lines on stderr")
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text", show_default=True)
@click.option("-o", "--outdir", type=click.Path(file_okay=False), default=None,
              help="write infer.json and the figure infer.png/pdf (data, model, residuals) here")
def infer_cmd(data, fit, fixed, start, model, accuracy, preset, workers, no_intervals, max_time, quiet, fmt,
              outdir):
    """Fit material parameters (e.g. E, delta_T) to measured gap heights or profiles.

    DATA: CSV with one row per sphere (R, h_center and/or h_neck, sigma or *_err) or per
    profile point (R, r, h, sigma), units in the header as in `R [mm]`; or a netCDF of
    profiles (docs/infer.md).  Exit status: 0 fitted, 2 bad data or options, 3 the fit did
    not converge.
    """
    names = [f.strip() for f in fit.split(",") if f.strip()]
    fixed_d, start_d = cfgmod.assignments(fixed, "fixed"), cfgmod.assignments(start, "start")
    check_options(names, start_d, model, accuracy, workers, max_time)   # before the data are read
    if outdir is not None:
        check_writable(Path(outdir) / "infer.json", "outdir")
    obs = measurements.read(data, fixed_R=fixed_d.get("R"))
    res = infer(obs, names, fixed_d, model=model, accuracy=accuracy, start=start_d, preset=preset,
                intervals=not no_intervals, workers=workers, max_time_s=max_time,
                progress=None if quiet else (lambda line: click.echo(line, err=True)))
    if fmt == "json":
        click.echo(json.dumps(res.asdict(), indent=2))
    else:
        click.echo(reports.infer_text(obs, res, fixed_d))
    # written after the result is printed: a full disk loses the files, not the fit
    written = reports.infer_report(obs, res, outdir) if outdir is not None else []
    if written:
        click.echo("wrote " + ", ".join(map(str, written)), err=fmt == "json")
    if not res.converged:
        sys.exit(3)


def main(argv=None) -> int:
    """Console-script entry: run click without its traceback/usage noise on bad input."""
    try:
        cli.main(args=argv, prog_name="leidensweep", standalone_mode=False)
    except ParameterError as e:
        click.echo(f"leidensweep: error: {e}", err=True)
        return 2
    except cfgmod.ConfigError as e:
        for line in e.problems:
            click.echo(f"leidensweep: error: {line}", err=True)
        return 2
    except (OutputConflict, OutputBusy) as e:
        click.echo(f"leidensweep: error: {e}", err=True)
        return 2
    except OutputError as e:
        click.echo(f"leidensweep: error: {e}", err=True)
        return 1
    except click.exceptions.Abort as e:   # click's form of an interrupt inside a command
        cause = e.__cause__
        word = "terminated" if isinstance(cause, Terminated) else "interrupted" if cause else "aborted"
        click.echo(f"leidensweep: {word}", err=True)
        return 143 if isinstance(cause, Terminated) else 130
    except click.ClickException as e:
        click.echo(f"leidensweep: error: {e.format_message()}", err=True)
        return e.exit_code if e.exit_code else 2
    except SystemExit as e:  # sys.exit inside a command (e.g. non-convergence: 3)
        return int(e.code or 0)
    except KeyboardInterrupt as e:
        click.echo(f"leidensweep: {'terminated' if isinstance(e, Terminated) else 'interrupted'}", err=True)
        return 143 if isinstance(e, Terminated) else 130
    except OSError as e:  # a file we were asked to read or write
        where = f" {e.filename}" if getattr(e, "filename", None) else ""
        click.echo(f"leidensweep: error:{where} {e.strerror or e}", err=True)
        return 1
    except Exception as e:  # a bug: still one line; LEIDENSWEEP_DEBUG=1 shows the traceback
        if os.environ.get("LEIDENSWEEP_DEBUG"):
            raise
        click.echo(f"leidensweep: internal error: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
                   " (set LEIDENSWEEP_DEBUG=1 for the traceback, and please report it)", err=True)
        return 1
    return 0


def _entry():
    code = main()
    if workers_killed():  # after any failure that killed a pool: the interpreter's exit could hang on it
        sys.stdout.flush(), sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    _entry()
