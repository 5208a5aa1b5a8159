"""Command line (click): a thin layer over the Python API.

Bad input never produces a traceback: every error is one line on stderr that names the
field and the allowed range, and the exit code is 2.
"""

from __future__ import annotations

import json
import math
import os
import signal
import sys
from pathlib import Path

import click

from . import __version__, measurements, reports, store, sweep, threads
from . import config as cfgmod
from .config import parse_quantity
from .infer import MAX_TIME_S as MAX_INFER_S, infer
from .api import drop, solve
from .config import ConfigError
from .errors import ParameterError
from .executors import check_workers, workers_killed
from .models import drop as drop_model
from .models import registry
from .scales import Material
from .scene import GEOMETRIES, METHODS, MODELS, PRESET_NAMES, Scene, check_field
from .sweep import OutputBusy, OutputConflict, OutputError, check_writable

_MATERIAL_OPTS = {
    "R": ("--R", "sphere radius [m]"),
    "E": ("--E", "Young's modulus [Pa]"),
    "nu": ("--nu", "Poisson ratio, -1 < nu <= 0.5"),
    "rho_solid": ("--rho-solid", "solid density [kg/m^3]"),
    "g": ("--g", "gravity [m/s^2]"),
    "eta": ("--eta", "vapour viscosity [Pa s]"),
    "kappa": ("--kappa", "vapour thermal conductivity [W/m/K]"),
    "latent_heat": ("--latent-heat", "latent heat [J/kg]"),
    "rho_vapor": ("--rho-vapor", "vapour density [kg/m^3]"),
    "delta_T": ("--delta-T", "plate superheat [K]"),
}


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="leidensweep")
@click.option("--blas-threads", type=int, default=None,
              help="BLAS threads per solving process (default 1; 0: the library's default;"
                   " also LEIDENSWEEP_BLAS_THREADS)")
def cli(blas_threads):
    """Steady elastic Leidenfrost floating of soft spheres (Binysh et al.)."""
    if blas_threads is not None:
        threads.check_threads(blas_threads, "blas-threads")
        # through the environment, so pool workers and dask's local workers inherit it
        os.environ[threads.ENV] = str(blas_threads)
    threads.blas_threads()  # a bad LEIDENSWEEP_BLAS_THREADS is refused here, not in every worker


def _material_options(f):
    for name, (flag, help_) in reversed(list(_MATERIAL_OPTS.items())):
        default = getattr(Material(), name)
        f = click.option(flag, name, type=float, default=None,
                         help=f"{help_} (default {default:g})")(f)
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
def solve_cmd(lam, model, geometry, preset, method, accuracy, refine, tol, relax, lh_over_r, support_fraction, fmt,
              save, overwrite, **mat):
    """Solve one scene: --lambda L, or dimensional --R/--E/... (Table S2 defaults)."""
    material = {k: v for k, v in mat.items() if v is not None}
    if save is not None:
        check_writable(Path(save), "save", overwrite=overwrite)
        companion = Path(save).with_suffix(".displacement.nc")   # a FE field may go beside it
        if companion.exists() or companion.is_symlink():
            check_writable(companion, "save", overwrite=overwrite)
    scene = Scene(model=model, geometry=geometry, preset=preset, method=method, accuracy=accuracy,
                  refine=refine, tol=tol, relax=relax, support_fraction=support_fraction)
    if lam is None and not material:
        raise click.UsageError("give --lambda, or dimensional parameters such as --R and --E")
    sol = solve(lam, scene=scene, lH_over_R=lh_over_r, **material)
    if fmt == "json":
        click.echo(json.dumps(sol.summary(), indent=2))
    else:
        click.echo(_text(sol))
    if save:  # after the result is printed: a full disk loses the file, not the solve
        paths = _saved(save, lambda: store.save_solution(sol, save))
        if len(paths) > 1:  # on stderr: --format json keeps stdout pure JSON
            click.echo(f"wrote {' and '.join(map(str, paths))}", err=True)
    if not sol.converged:
        sys.exit(3)


@cli.command("drop")
@_material_options
@click.option("--height", type=float, default=1e-3, show_default=True,
              help="release height of the sphere's lowest point above the plate [m]")
@click.option("--velocity", type=float, default=0.0, show_default=True, help="downward velocity at release [m/s]")
@click.option("--support-fraction", type=float, default=0.0, show_default=True,
              help="constant fraction of the weight carried by a support, 0 <= F < 1")
@click.option("--string-speed", type=float, default=None, help="lower the sphere on a string at this speed [m/s]")
@click.option("--string-stiffness", type=float, default=None, help="stiffness of that string [N/m]")
@click.option("--ablation/--no-ablation", default=False, show_default=True,
              help="the gel surface recedes at the local evaporative mass flux")
@click.option("--t-end", type=float, default=1.0, show_default=True, help="end time [s]")
@click.option("--contact-height", type=float, default=1e-6, show_default=True,
              help="touchdown when the min gap falls below this [m] (a roughness scale)")
@click.option("--compliance", type=click.Choice(tuple(drop_model.COMPLIANCES)), default="halfspace",
              show_default=True, help="elastic compliance of the underbelly")
@click.option("--preset", type=click.Choice(registry.MESH_PRESETS), default="default", show_default=True,
              help="film mesh preset")
@click.option("--rtol", type=float, default=1e-4, show_default=True, help="local error per time step")
@click.option("--stop-at", type=click.Choice(("settle", "apex")), default="settle", show_default=True,
              help="decide a float when settled, or at the first rebound apex")
@click.option("--settle-tol", type=float, default=1e-5, show_default=True,
              help="settled: force balance and rates below this (0: never, run to --t-end)")
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text", show_default=True)
@click.option("--save", type=click.Path(dir_okay=False), default=None,
              help="write the time series and profiles (netCDF, SI units) here")
@click.option("--overwrite", is_flag=True, help="replace an existing --save file")
@click.option("--quiet", is_flag=True, help="no progress lines on stderr (a long run tells its time every 5 s)")
def drop_cmd(height, velocity, support_fraction, string_speed, string_stiffness, ablation, t_end, contact_height,
             compliance, preset, rtol, stop_at, settle_tol, fmt, save, overwrite, quiet, **mat):
    """The sphere in time: released (or lowered on a string) above the plate, until it
    touches, settles on its film, or --t-end (docs/dynamics.md).  Exit status: 0 float, touch
    or running (--t-end came first), 2 bad input, 3 the integration failed."""
    material = {k: v for k, v in mat.items() if v is not None}
    if save is not None:
        check_writable(Path(save), "save", overwrite=overwrite)
    run = drop(height=height, velocity=velocity, support_fraction=support_fraction, string_speed=string_speed,
               string_stiffness=string_stiffness, ablation=ablation, t_end=t_end, contact_height=contact_height,
               compliance=compliance, preset=preset, rtol=rtol, stop_at=stop_at, settle_tol=settle_tol,
               progress=None if quiet else (lambda msg: click.echo(f"leidensweep drop: {msg}", err=True)),
               **material)
    if save:
        _saved(save, lambda: store.write_atomic(store.drop_dataset(run), save))
    if fmt == "json":
        click.echo(json.dumps(run.summary(), indent=2))
    else:
        click.echo(_drop_text(run))
    if run.outcome == "failed":
        sys.exit(3)


def _drop_text(run) -> str:
    d, f = run.summary(), run.final()
    ms = lambda v: "n/a" if v is None else f"{v * 1e3:.4g} ms"  # noqa: E731
    lines = [f"drop ({run.compliance} compliance), lambda = {d['lam']:.4g}: {run.outcome} [{d['message']};"
             f" {d['steps']} steps, {d['rejected_steps']} rejected, {d['wall_time_s']:.2f} s]",
             f"  touchdown {ms(d['t_touch'])}, settled {ms(d['t_settle'])}, apexes "
             + (", ".join(ms(t) for t in d["t_apex"]) or "none") + f"; min gap {d['min_gap_m'] * 1e6:.3f} um",
             f"  final: contact {f['h_center_m'] * 1e6:.3f} um, neck {f['h_neck_m'] * 1e6:.3f} um, the film carries"
             f" {100 * f['supported_fraction']:.2f} % of the weight, the support {100 * f['support_fraction']:.2f} %",
             f"  evidence: max vapour mass-balance error {d['mass_error_max']:.1e}, energy balance"
             f" {d['energy_error']:.1e}, film time / elastic transit {d['quasi_static_ratio']:.3g}"]
    lines += [f"  warning: {w}" for w in run.warnings]
    return "\n".join(lines)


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
              help="largest grid accepted (default: what this machine's memory and free disk hold)")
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
    cfg = cfgmod.load(config_path, max_points=max_points)
    # SIGTERM (kill, a batch scheduler) stops a run the way Ctrl-C does: workers killed,
    # finished chunks kept, one line.  SIGINT too, even when the run was started with it
    # ignored (a background job of a script, some CI runners): `kill -INT` is then the
    # user's only interrupt, and a run that ignores it would finish and exit 0.
    previous = signal.signal(signal.SIGTERM, _terminated)
    previous_int = signal.getsignal(signal.SIGINT)
    if previous_int is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        rep = sweep.run(cfg, output, workers=workers, executor_kind=executor_kind,
                        scheduler=scheduler, overwrite=overwrite, quiet=quiet)
    except KeyboardInterrupt as e:
        out = output or f"data/{cfg.name}.nc"
        how = "terminated" if isinstance(e, _Terminated) else "interrupted"
        click.echo(f"leidensweep: {how}; finished chunks are kept beside {out}:"
                   " re-run the same command (or add --resume) to continue", err=True)
        code = 143 if isinstance(e, _Terminated) else 130
        if workers_killed():  # the interpreter's exit could hang on the killed pool
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
        sys.exit(code)
    finally:
        signal.signal(signal.SIGTERM, previous)
        signal.signal(signal.SIGINT, previous_int)
    if rep.up_to_date:
        click.echo(f"{rep.path}: up to date ({rep.n_points} points, nothing to solve)")
    else:
        click.echo(f"{rep.path}: {rep.n_points} points, {rep.n_unique} distinct lambdas in"
                   f" {rep.n_chunks} chunks; solved {rep.n_solved} this run,"
                   f" {rep.n_from_checkpoint} from checkpoints; {rep.wall_time_s:.1f} s")
    if rep.failures:
        click.echo(f"{len(rep.failures)} lambda(s) failed to converge:")
        for lam, msg in rep.failures[:20]:
            click.echo(f"  lam = {lam:.6g}: {msg}")
    sys.exit(rep.exit_code)


class _Terminated(KeyboardInterrupt):
    """SIGTERM, delivered as an interrupt so that the same clean-up runs."""


def _terminated(signum, frame):
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # one clean-up, however many signals
    raise _Terminated()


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
@click.option("--quiet", is_flag=True, help="no progress lines on stderr")
def fit_cmd(data, outdir, window, settle, include_invalid, no_mesh_check, quiet):
    """Fit scaling exponents (with standard errors) of a 1-D sweep; tables + figure in OUTDIR."""
    stem = Path(data).stem
    progress = None if quiet else (lambda msg: click.echo(f"leidensweep fit {stem}: {msg}", err=True))
    md, note = reports.fit_report(reports.open_dataset(data), outdir, stem, window=window, settle=settle,
                                  include_invalid=include_invalid, mesh_check=not no_mesh_check,
                                  progress=progress)
    if note:
        click.echo(f"leidensweep: notice: {note}", err=True)
    click.echo(md)
    click.echo(f"wrote {outdir}/{stem}_fit.{{csv,md,json,png,pdf}}")


@cli.command("figures")
@click.option("--data", "datadir", type=click.Path(file_okay=False), default="data", show_default=True)
@click.option("-o", "--outdir", type=click.Path(file_okay=False), default="figures", show_default=True)
def figures_cmd(datadir, outdir):
    """Draw every paper figure whose dataset exists in DATA (run the configs first)."""
    reports.draw_figures(datadir, outdir, progress=lambda p: click.echo(f"wrote {p}"))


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
    except OSError as e:
        raise OutputError(f"cannot write {path}: {e.strerror or e}") from None


def _assignments(items, option: str) -> dict:
    """NAME=VALUE pairs (SI, or with a unit: R=7mm, E=30 kPa) into a dict of SI floats."""
    out = {}
    for item in items:
        for part in item.split(","):
            name, eq, value = part.partition("=")
            name = name.strip()
            if not eq or not name or not value.strip():
                raise ParameterError(option, part, "NAME=VALUE, e.g. nu=0.5 or R=7mm")
            if name not in Material.names():
                raise ParameterError(option, name, "a parameter among " + ", ".join(Material.names()))
            try:
                out[name] = parse_quantity(value.strip(), name)
            except ValueError as e:
                raise ParameterError(f"{option} {name}", value.strip(), "a number, SI or with a unit", hint=str(e)) from None
    return out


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
    fixed_d, start_d = _assignments(fixed, "fixed"), _assignments(start, "start")
    if accuracy is not None:
        check_field("accuracy", accuracy)
    check_workers(workers)
    if not (math.isfinite(max_time) and max_time > 0):
        raise ParameterError("--max-time", max_time, "a finite number of seconds > 0")
    bad = sorted(set(start_d) - set(names))
    if bad:
        raise ParameterError("start", bad[0], "a fitted parameter (" + ", ".join(names) + ")")
    if outdir is not None:
        check_writable(Path(outdir) / "infer.json", "outdir")
    obs = measurements.read(data, fixed_R=fixed_d.get("R"))
    res = infer(obs, names, fixed_d, model=model, accuracy=accuracy, start=start_d, preset=preset,
                intervals=not no_intervals, workers=workers, max_time_s=max_time,
                progress=None if quiet else (lambda line: click.echo(line, err=True)))
    if fmt == "json":
        click.echo(json.dumps(res.asdict(), indent=2))
    else:
        click.echo(_infer_text(obs, res, fixed_d))
    # written after the result is printed: a full disk loses the files, not the fit
    written = reports.infer_report(obs, res, outdir) if outdir is not None else []
    if written:
        click.echo("wrote " + ", ".join(map(str, written)), err=fmt == "json")
    if not res.converged:
        sys.exit(3)


def _infer_text(obs, res, fixed) -> str:
    lines = [f"data: {obs.summary()} from {obs.source}",
             "fixed: " + (", ".join(f"{k} = {v:g}" for k, v in fixed.items()) or "none"),
             "Table S2 defaults: " + ", ".join(f"{k} = {v:g}" for k, v in res.defaults.items()),
             "model: " + ", ".join(f"{k} ({v} sphere(s))" for k, v in res.model_used.items())
             + f", accuracy {res.accuracy:.2g}",
             f"{'converged' if res.converged else 'NOT CONVERGED'}: {res.message}"]
    for k, p in res.parameters.items():
        iv = "".join(("(" if not p.interval_open[0] else "(open ") + f"{p.interval[0]:.5g}, {p.interval[1]:.5g}"
                     + (")" if not p.interval_open[1] else " open)"))
        lines.append(f"  {k} = {p.value:.5g} +- {p.stderr:.2g}   68 % profile-likelihood interval {iv}")
    if len(res.parameters) > 1:
        names = list(res.parameters)
        lines.append("  correlation: " + ", ".join(f"{a}-{b} {res.correlation[a][b]:+.4f}"
                                                  for i, a in enumerate(names) for b in names[i + 1:]))
    lines.append(f"  chi^2 = {res.chi2:.4g} for {res.dof} degrees of freedom (chi^2/dof = {res.chi2_per_dof:.3g});"
                 f" {res.nfev} model evaluations, {res.model_solves} solves, {res.wall_time_s:.2f} s")
    lines += [f"  warning: {w}" for w in res.warnings]
    return "\n".join(lines)


def _text(sol) -> str:
    status = "converged" if sol.converged else "NOT CONVERGED"

    def num(v, fmt):
        return format(v, fmt) if v == v else "n/a"  # NaN: the solver produced no value

    lines = [
        f"model {sol.model} ({sol.geometry}), lambda = {sol.lam:.4g}: {status}"
        f" [{sol.message}; {sol.iterations} iterations, {sol.wall_time_s * 1e3:.1f} ms]",
        ("  " if sol.converged else "  last iterate, not a result: ")
        + f"h~(0) = {num(sol.h_center, '.6g')}   h~_neck = {num(sol.h_neck, '.6g')} at r~ ="
        f" {num(sol.r_neck, '.5g')}   h0 = {num(sol.h0, '.6g')}   P~max = {num(sol.p_max, '.5g')}",
    ]
    if registry.get(sol.model).reports_evidence:
        lines.append(f"  residual {num(sol.residual, '.1e')}, force-balance error {num(sol.force_error, '.1e')},"
                     f" mass-balance error {num(sol.mass_error, '.1e')}, {sol.n_nodes} nodes")
    if sol.scales is not None and sol.converged:
        lines.append(
            f"  contact height {sol.h_center_m * 1e6:.3f} um, neck height {sol.h_neck_m * 1e6:.3f} um"
            f"   (l_H = {sol.l_H * 1e3:.4g} mm, delta_H = {sol.delta_H * 1e6:.4g} um,"
            f" P_H = {sol.P_H:.4g} Pa, l_H/R = {sol.scales.lH_over_R:.3g})"
        )
    x = sol.extras
    if "max_stretch" in x:   # a finite-strain solve: its strains and the linear sphere beside it
        lines.append(f"  principal stretches {num(x['min_stretch'], '.4f')}..{num(x['max_stretch'], '.4f')},"
                     f" deformed slope under the load {num(x['loaded_slope'], '.3f')}, pole support"
                     f" {num(x.get('pin_load', math.nan), '.1e')} of the weight, load transfer error"
                     f" {num(x.get('transfer_error', math.nan), '.1e')}; linear sphere on the same"
                     f" mesh: h~(0) = {num(x['linear_h_center'], '.6g')}, h~_neck = {num(x['linear_h_neck'], '.6g')}")
    if sol.accuracy:
        lines.append("  measured error: " + ", ".join(f"{k} {v:.1e}" for k, v in sol.accuracy.items())
                     + " (relative; docs/physics.md)")
    lines += [f"  warning: {w}" for w in sol.warnings]
    return "\n".join(lines)


def main(argv=None) -> int:
    """Console-script entry: run click without its traceback/usage noise on bad input."""
    try:
        cli.main(args=argv, prog_name="leidensweep", standalone_mode=False)
    except ParameterError as e:
        click.echo(f"leidensweep: error: {e}", err=True)
        return 2
    except ConfigError as e:
        for line in e.problems:
            click.echo(f"leidensweep: error: {line}", err=True)
        return 2
    except (OutputConflict, OutputBusy) as e:
        click.echo(f"leidensweep: error: {e}", err=True)
        return 2
    except OutputError as e:
        click.echo(f"leidensweep: error: {e}", err=True)
        return 1
    except click.exceptions.Abort:
        click.echo("leidensweep: aborted", err=True)
        return 130
    except click.ClickException as e:
        click.echo(f"leidensweep: error: {e.format_message()}", err=True)
        return e.exit_code if e.exit_code else 2
    except SystemExit as e:  # sys.exit inside a command (e.g. non-convergence: 3)
        return int(e.code or 0)
    except KeyboardInterrupt:
        click.echo("leidensweep: interrupted", err=True)
        return 130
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
    sys.exit(main())


if __name__ == "__main__":
    _entry()
