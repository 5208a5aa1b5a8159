"""Reports: what `leidensweep fit`, `figures` and `power` write (tables, the figure
catalogue, the experiment-design grid), as functions over datasets that the CLI calls, and
the text that `solve`, `drop` and `infer` print.

Computation lives in :mod:`leidensweep.fit` and :mod:`leidensweep.power`, drawing in
:mod:`leidensweep.figures`; this module decides which tables and figures a run produces,
under which names.
"""

from __future__ import annotations

import json
import math
from concurrent.futures import as_completed
from pathlib import Path

import numpy as np

from . import drop_figures, executors, figures, fit_figures, plotting, power, ringing_figures
from .errors import ParameterError
from .regimes import FitRegime
from .fit import fit_dataset, invalid_points, table_markdown
from .models import registry
from .models.auto import finite_strain_table
from .store import open_result
from .checkpoints import OutputError, part_dir

#: The experiment-design grid of Fig S2: dataset sizes and height noise [m].
POWER_NS = np.arange(4, 61, 2)
POWER_SIGMAS = np.round(np.geomspace(0.1e-6, 5e-6, 25), 12)


def infer_report(obs, res, outdir) -> list[Path]:
    """What `infer -o DIR` writes: infer.json (the JSON contract) and, when the fit has a
    prediction, the data-vs-model figure infer.png/pdf."""
    out = Path(outdir)
    target = out / "infer.json"
    try:
        out.mkdir(parents=True, exist_ok=True)
        target.write_text(json.dumps(res.asdict(), indent=2))
        written = [target]
        if res.predicted is not None:
            target = out / "infer.png"
            fit_figures.infer_figure(obs, res, outdir)
            written.append(target)
    except OSError as e:  # disk full, permissions: name the file, keep the fit's text on stdout
        raise OutputError(f"cannot write {target}: {e.strerror or e} (the fit itself finished; its result"
                          " is printed above)") from None
    return written


def open_dataset(path):
    """A leidensweep dataset, or ParameterError (one line) for anything else."""
    try:
        return open_result(path)
    except ValueError as e:
        raise ParameterError("DATA", str(path), "a leidensweep netCDF dataset", hint=str(e)) from None


def fit_report(ds, outdir, stem: str, window: str | None = None, settle: float = 0.02,
               include_invalid: bool = False, mesh_check: bool = True, figure: bool = True,
               progress=None) -> tuple[str, str]:
    """Exponent table of a 1-D sweep as CSV, JSON and Markdown, and (figure) its overview figure.
    Returns (the Markdown table, a note on the points left out as invalid); progress, a
    callable(str), hears of the mesh check's re-solves."""
    rows = fit_dataset(ds, window=window, settle=settle, include_invalid=include_invalid, mesh_check=mesh_check,
                       progress=progress)
    n_bad = invalid_points(ds)
    note = ""
    if n_bad:
        note = (f"{n_bad} converged point(s) outside the validity of their model "
                + ("kept (--include-invalid)" if include_invalid else "left out (--include-invalid keeps them)"))
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    import pandas as pd  # pandas only for the tables

    df = pd.DataFrame([r.asdict() for r in rows])
    df.to_csv(out / f"{stem}_fit.csv", index=False)
    (out / f"{stem}_fit.json").write_text(df.to_json(orient="records", indent=2))
    md = table_markdown(rows)
    (out / f"{stem}_fit.md").write_text(f"# Exponents of {stem}\n\n" + (f"{note}.\n\n" if note else "") + f"{md}\n")
    if figure:
        fit_figures.fit_overview(ds, rows, out, f"{stem}_fit")
    return md, note


def _fig2a_fig3(d, out):
    ds = d("fig3")
    fem = d("fig3_fem", required=False)
    return figures.fig2a(ds, out) + figures.fig3(ds, out, fem=fem) + figures.fig3_detail(ds, out, fem=fem)


def _figS3(d, out):
    ds = d("figS3")
    rows = [r for r in fit_dataset(ds, mesh_check=False) if r.quantity == "h_neck_m" and r.fit == "line" and r.regime == FitRegime.HERTZ]
    return figures.figS3(ds, out, rows[0] if rows else None)


def _figS4(d, out):
    return figures.figS4(d("figS4"), d("fig3", required=False), out)


def _cylinder(d, out):
    ds = d("cylinder")
    return figures.cylinder(ds, out, fit_dataset(ds, mesh_check=False))


def _exponents(d, out):
    ds = d("crossover")
    cyl = d("cylinder", required=False)
    dR = d("fig2c", required=False)
    return figures.effective_exponents(ds, fit_dataset(ds, mesh_check=False), out, cyl,
                                       fit_dataset(cyl, mesh_check=False) if cyl is not None else None,
                                       dR, fit_dataset(dR, mesh_check=False) if dR is not None else None)


#: The figure catalogue: (dataset it needs, drawing function) in drawing order.
CATALOGUE = [
    ("fig3", _fig2a_fig3),
    ("fig2b", lambda d, out: figures.height_vs_axis(d("fig2b"), out, "fig2b", "E", "E [Pa]", title="R = 40 mm",
                                                    fem=d("fig2b_fem", required=False), legend_loc="outside",
                                                    nh=d("fig2b_neohookean", required=False))),
    ("fig2b", lambda d, out: figures.finite_strain(finite_strain_table(), out)),
    ("fig2c", lambda d, out: figures.height_vs_axis(d("fig2c"), out, "fig2c", "R", "R [mm]", xscale=1e3,
                                                    title="E = 50 kPa", fem=d("fig2c_fem", required=False),
                                                    legend_loc="outside")),
    ("figS3", _figS3),
    ("crossover", lambda d, out: figures.crossover(d("crossover"), out)),
    ("figS4", _figS4),
    ("cylinder", _cylinder),
    ("crossover", _exponents),
    ("drop_phase", lambda d, out: drop_figures.drop_phase(d("drop_phase"), out)),
    ("deposition", lambda d, out: drop_figures.deposition(d("deposition"), d("deposition_ablation"), out)
     + drop_figures.string_approach(d("deposition"), d("deposition_ablation"), out)),
    ("drop_phase_dynamic", lambda d, out: ringing_figures.phase_restitution(d("drop_phase_dynamic"), out)),
    ("impact", lambda d, out: ringing_figures.impact_spacetime(d("impact"), out)),
    ("bounces_hot_3mm", lambda d, out: ringing_figures.bounce_heights(
        {f"from {h[:-2]} mm, {'hot' if hot else 'cold'} plate": (d(f"bounces_{'hot' if hot else 'cold'}_{h}"), hot)
         for h in ("3mm", "15mm") for hot in (True, False)}, out)),
]


def _dataset_reader(d: Path):
    def dataset(name, required=True):
        p = d / f"{name}.nc"
        if not p.exists() and not required:
            return None
        return open_dataset(p)
    return dataset


def _draw_entry(i: int, datadir: str, outdir: str) -> tuple[list[Path], dict]:
    """CATALOGUE[i]'s figures from the datasets in datadir: (paths, their layout checks)."""
    d = Path(datadir)
    name, draw = CATALOGUE[i]
    try:
        new = draw(_dataset_reader(d), outdir)
    except ParameterError:
        raise
    except (KeyError, IndexError, ValueError, TypeError) as e:
        # a dataset of that name that is not the sweep the figure's config makes
        raise ParameterError(f"{d / name}.nc", "not the dataset of this figure",
                             f"the sweep configs/{name}.toml makes (leidensweep run configs/{name}.toml"
                             f" -o {d / name}.nc)", hint=f"{type(e).__name__}: {str(e)[:120]}") from None
    return new, {p.stem: plotting.CHECKS[p.stem] for p in new if p.stem in plotting.CHECKS}


def draw_figures(datadir, outdir, progress=None, workers: int | None = None) -> list[Path]:
    """Every figure of the catalogue whose dataset is in datadir, on `workers` processes (None:
    every core; 1: in this process); progress, a callable(Path), hears of each file as it is
    written.  The layout checks of every figure land in plotting.CHECKS of this process.  The
    entries are independent, and each file is the same to the byte on any number of workers;
    on 2 cores the whole catalogue took 10.3 and 11.5 s on two workers, 18.8 and 22.2 s on one."""
    d = Path(datadir)
    todo = [i for i, (name, _) in enumerate(CATALOGUE) if (d / f"{name}.nc").exists()]
    if not todo:
        raise ParameterError("data", str(datadir), "a folder holding sweep datasets (run `make figures`)")
    workers = executors.check_workers(workers) or executors.default_workers()
    drawn: dict[int, list[Path]] = {}

    def done(i, new, checks):
        plotting.CHECKS.update(checks)
        drawn[i] = new
        for p in new if progress else ():
            progress(p)

    if workers == 1 or len(todo) == 1:
        for i in todo:
            done(i, *_draw_entry(i, str(d), str(outdir)))
    else:
        # the catalogue's order puts its longest entry (Fig 3 with Fig 2a) first
        with executors.executor("process", workers=min(workers, len(todo))) as ex:
            futs = {ex.submit(_draw_entry, i, str(d), str(outdir)): i for i in todo}
            for f in as_completed(futs):
                done(futs[f], *f.result())
    return [p for i in todo for p in drawn[i]]


def power_report(ds, outdir, figdir, n_sims: int = 20000, seed: int = 0, progress=None) -> list[str]:
    """Fig S2 and results/power.{csv,md} from a dimensional R sweep; returns the summary lines.
    progress, a callable(str), hears when the Monte-Carlo starts (once the inputs are checked)."""
    if not (100 <= n_sims <= 1_000_000):
        raise ParameterError("n-sims", n_sims, "100 <= n-sims <= 1000000")
    if seed < 0:
        raise ParameterError("seed", seed, ">= 0")
    if "R" not in ds.dims or "h_neck_m" not in ds:
        raise ParameterError("DATA", "a dataset without an R axis", "a dimensional R sweep (configs/figS2.toml)")
    R, h = power.truth_from_dataset(ds)
    power.check_coverage(R)
    ns, sigmas = POWER_NS, POWER_SIGMAS
    if progress is not None:
        progress(f"{n_sims} synthetic datasets for each of {ns.size} x {sigmas.size} (n, sigma) cells"
                 f" (about {12 * n_sims / 20000:.0f} s on 2 cores: 12 s per 20000)")
    res = power.power_grid(R, h, ns, sigmas, n_sims=n_sims, seed=seed)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    rows = [{"n": int(n), "sigma_m": float(s), "Sigma": float(res.Sigma[i, j]), "mean_slope": float(res.mean[i, j]),
             "std_slope": float(res.std[i, j]), "dropped_fraction": float(res.dropped[i, j])}
            for i, n in enumerate(ns) for j, s in enumerate(sigmas)]
    import pandas as pd

    pd.DataFrame(rows).to_csv(out / "power.csv", index=False)
    power.figure(res, R, h, figdir)
    lines = [f"ground-truth neck slope over R = 2-20 mm: {res.truth_slope:.4f} (43/96 = {43 / 96:.4f};"
             " the range is pre-asymptotic)",
             f"{n_sims} synthetic datasets per (n, sigma); Sigma = |mean slope - 7/12| / std"]
    for s in (0.5e-6, 1e-6, 2e-6):
        j = int(np.argmin(np.abs(sigmas - s)))
        need = res.n_needed(s)
        lines.append(f"sigma = {sigmas[j] * 1e6:.2f} um: " + (f"n >= {need} for 3 Sigma" if need else
                     f"3 Sigma not reached for n <= {ns[-1]}"))
    (out / "power.md").write_text("# Experiment design (Fig S2)\n\n" + "\n".join(f"- {ln}" for ln in lines) + "\n")
    return lines


def num(v, spec: str, scale: float = 1.0, unit: str = "") -> str:
    """A number as printed, or "n/a" where there is none (None in JSON, NaN, inf): a result
    without a value prints as one, never fails to print."""
    if v is None or not math.isfinite(v):
        return "n/a"
    return format(v * scale, spec) + unit


def drop_text(run) -> str:
    """`leidensweep drop`'s text: outcome, events, final state, evidence, warnings."""
    d, f = run.summary(), run.final()
    ms = lambda v: num(v, ".4g", 1e3, " ms")  # noqa: E731
    um = lambda v: num(v, ".3f", 1e6, " um")  # noqa: E731
    lines = [f"drop ({run.compliance} compliance), lambda = {num(d['lam'], '.4g')}: {run.outcome} [{d['message']};"
             f" {d['steps']} steps, {d['rejected_steps']} rejected, {d['wall_time_s']:.2f} s]",
             f"  touchdown {ms(d['t_touch'])}, settled {ms(d['t_settle'])}, apexes "
             + (", ".join(ms(t) for t in d["t_apex"]) or "none") + f"; min gap {um(d['min_gap_m'])}",
             f"  final: contact {um(f['h_center_m'])}, neck {um(f['h_neck_m'])}, the film carries"
             f" {num(f['supported_fraction'], '.2f', 100, ' %')} of the weight, the support"
             f" {num(f['support_fraction'], '.2f', 100, ' %')}",
             f"  evidence: max vapour mass-balance error {num(d['mass_error_max'], '.1e')}, energy balance"
             f" {num(d['energy_error'], '.1e')}"
             + (f" (the collocation's work, counted apart: {num(d['collocation_work'], '.1e')})"
                if d.get("collocation_work") else "")
             + f", film time / elastic transit {num(d['quasi_static_ratio'], '.3g')}"]
    lines.insert(1, f"  elasticity: {d['elasticity']} ({d['elasticity_reason']})")
    for b in d["bounces"] if run.result.history.elastic.any() else ():   # a ringing sphere's
        lines.append(f"  bounce {b['bounce']}: {'touched' if b['touched'] else 'on vapour'}, impact"
                     f" {num(b['impact_velocity'], '.4g')} m/s, restitution {num(b['restitution'], '.4f')}, contact"
                     f" {ms(b['contact_time'])}, compression {um(b['max_compression_m'])}, min gap"
                     f" {um(b['min_gap_m'])}, apex {num(b['apex_height_m'], '.4g', 1e3, ' mm')},"
                     f" {num(b['frequency_hz'], '.0f')} Hz")
    lines += [f"  warning: {w}" for w in run.warnings]
    return "\n".join(lines)


def infer_text(obs, res, fixed) -> str:
    """`leidensweep infer`'s text: the data, the model, the parameters and their evidence."""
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


def solution_text(sol) -> str:
    """`leidensweep solve`'s text: the result, its evidence, scales, strains and warnings."""
    status = "converged" if sol.converged else "NOT CONVERGED"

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
                     f" deformed slope under the load {num(x['loaded_slope'], '.3f')}, FE equilibrium residual"
                     f" {num(x.get('equilibrium_residual', math.nan), '.1e')}, load transfer error"
                     f" {num(x.get('transfer_error', math.nan), '.1e')}; linear sphere on the same"
                     f" mesh: h~(0) = {num(x['linear_h_center'], '.6g')}, h~_neck = {num(x['linear_h_neck'], '.6g')}")
    if sol.accuracy:
        lines.append("  measured error: " + ", ".join(f"{k} {v:.1e}" for k, v in sol.accuracy.items())
                     + " (relative; docs/physics.md)")
    lines += [f"  warning: {w}" for w in sol.warnings]
    return "\n".join(lines)


def run_text(rep) -> str:
    """`leidensweep run`'s summary of a sweep (a :class:`leidensweep.sweep.RunReport`)."""
    if rep.up_to_date:
        lines = [f"{rep.path}: up to date ({rep.n_points} points, nothing to solve)"]
    else:
        lines = [f"{rep.path}: {rep.n_points} points, {rep.n_unique} distinct lambdas in {rep.n_chunks} chunks;"
                 f" solved {rep.n_solved} this run, {rep.n_from_checkpoint} from checkpoints; {rep.wall_time_s:.1f} s"]
    if rep.failures:
        lines.append(f"{len(rep.failures)} lambda(s) failed to converge:")
        lines += [f"  lam = {lam:.6g}: {msg}" for lam, msg in rep.failures[:20]]
    return "\n".join(lines)


def interrupted_text(out: Path, terminated: bool) -> str:
    """What an interrupted `run` says of its checkpoints: what is on disk, not what should be."""
    how = "terminated" if terminated else "interrupted"
    pdir = part_dir(out)
    n = len(list(pdir.glob("chunk-*.npz"))) if pdir.is_dir() else 0
    if n == 0:
        return f"leidensweep: {how}; no finished chunk is kept ({pdir} holds none): a re-run starts again"
    return (f"leidensweep: {how}; {n} finished chunk(s) are kept in {pdir}: re-run the same command (or add"
            " --resume) to continue")

