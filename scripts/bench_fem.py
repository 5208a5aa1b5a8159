"""Benchmark of the finite sphere: the corrected path against the reference path (Pareto).

Usage:  python scripts/bench_fem.py [-o docs/benchmarks_fem.md] [--ratios | --gauge]
(--ratios: the cold ratios alone; the whole run also measures the independent scenes)

For three scenes (the worked sphere, Fig S4's softest sphere, and l_H/R = 0.26 at
lambda = 1e-8), measured side by side in this run with the product's settings (one BLAS
thread): the reference path (`--preset reference`, the film on the FE mesh's own nodes) and
the corrected path for several FE resolutions and load-mode strides, each as the relative
error in h_center, h_neck, r_neck and the profile (max over r < 2) against the reference,
and its cold wall time (no cached operator or correction); the cold halfspace solve of the
same scene; and the in-sweep time (correction and operators cached, a continuation guess).
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from pathlib import Path

import numpy as np

from leidensweep import cache
from leidensweep.coupling import condensed, steady
from leidensweep.solid import material
from leidensweep.halfspace import solve_halfspace
from leidensweep.threads import pinned

SCENES = [(1.648e-5, 0.148, "worked sphere (R 7 mm, E 50 kPa)"), (1e-4, 0.38, "l_H/R 0.38"),
          (1e-8, 0.26, "l_H/R 0.26, lambda 1e-8")]
VARIANTS = [condensed.CorrectionSpec(n_contact=12, stride=4), condensed.CorrectionSpec(n_contact=16, stride=6),
            condensed.FAST, condensed.CorrectionSpec(n_contact=24, stride=6)]


def cold():
    cache.clear_all()


def cold_run(fn):
    """(seconds, result) of fn() with every cache cleared first."""
    cold()
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def timed(fn, repeats=3):
    runs = [cold_run(fn) for _ in range(repeats)]
    return float(np.median([t for t, _ in runs])), runs[-1][1]


def interleaved_ratios(repeats: int = 7) -> list[str]:
    """The default fem cold solve against the halfspace cold solve of each scene, the two
    alternated `repeats` times (so that a drift of the machine's speed hits both): medians
    and the ratio of the medians."""
    out = ["| scene | halfspace cold [s] | fem cold [s] | ratio of medians | per-pair ratios |",
           "|---|---|---|---|---|"]
    for lam, rc, name in SCENES:
        th, tf = [], []
        for _ in range(repeats):
            th.append(cold_run(lambda: solve_halfspace(lam))[0])
            tf.append(cold_run(lambda: steady.solve_fem(lam, rc, 0.5, start=solve_halfspace(lam)))[0])
        mh, mf = float(np.median(th)), float(np.median(tf))
        pairs = sorted(f / h for f, h in zip(tf, th))
        out.append(f"| {name} | {mh:.3f} | {mf:.3f} | {mf / mh:.1f} | {pairs[0]:.1f}-{pairs[-1]:.1f} |")
        print(out[-1], flush=True)
    return out


#: scenes apart from SCENES (lambda, l_H/R, nu): the mesh's depth grading judged away from the
#: scenes it was tuned on
INDEPENDENT = [(1e-10, 0.05, 0.5), (1e-6, 0.1, 0.5), (1e-3, 0.2, 0.5), (1e-11, 0.3, 0.5), (1e-8, 0.45, 0.5),
               (1e-5, 0.55, 0.5), (1e-7, 0.2, 0.3)]


def independent_rows(repeats: int = 5) -> list[str]:
    """The default fem path with and without its mesh's depth grading on INDEPENDENT: dofs,
    cold cost over a cold halfspace solve (the three alternated, medians) and the errors
    against the reference path."""
    from dataclasses import replace

    flat = replace(condensed.FAST, depth_grading=0.0)
    out = ["| lambda | l_H/R | nu | FE dofs (no depth grading -> default) | cold / halfspace cold |"
           " errors, no depth grading (h_center, h_neck, r_neck, profile) | errors, default |", "|---|---|---|---|---|---|---|"]
    for lam, rc, nu in INDEPENDENT:
        ref = steady.solve_fem(lam, rc, nu, spec=condensed.REFERENCE, start=solve_halfspace(lam))
        th, tn, to = [], [], []
        for _ in range(repeats):
            th.append(cold_run(lambda: solve_halfspace(lam))[0])
            t, new = cold_run(lambda: steady.solve_fem(lam, rc, nu, start=solve_halfspace(lam)))
            tn.append(t)
            t, old = cold_run(lambda: steady.solve_fem(lam, rc, nu, spec=flat, start=solve_halfspace(lam)))
            to.append(t)
        mh = float(np.median(th))
        dofs = lambda s: s.message.split(" FE dofs")[0].split(", ")[-1]
        out.append(f"| {lam:g} | {rc} | {nu} | {dofs(old)} -> {dofs(new)} | {np.median(to) / mh:.1f}x -> {np.median(tn) / mh:.1f}x"
                   " | " + " ".join(f"{e:.1e}" for e in errors(old, ref)) + " | " + " ".join(f"{e:.1e}" for e in errors(new, ref))
                   + " |")
        print(out[-1], flush=True)
    return out


def errors(s, ref):
    m = ref.r < 2.0
    prof = float(np.max(np.abs(np.interp(ref.r[m], s.r, s.h) / ref.h[m] - 1)))
    return (abs(s.h_center / ref.h_center - 1), abs(s.h_neck / ref.h_neck - 1),
            abs(s.r_neck / ref.r_neck - 1), prof)


def sweep_rows() -> list[str]:
    """The 45-point Fig 2c grid with model = auto (accuracy 1e-3) against halfspace, 2 workers,
    run as a user would (`leidensweep run`)."""
    import subprocess
    import sys
    import tempfile

    import xarray as xr

    root = Path(__file__).resolve().parent.parent
    grid = (root / "configs" / "fig2c.toml").read_text()
    out = ["## The Fig 2c grid (45 radii, E = 50 kPa) with `model = \"auto\"`, 2 workers", "",
           "| model | wall time [s] | points by the model used | invalid points |", "|---|---|---|---|"]
    with tempfile.TemporaryDirectory() as tmp:
        for model in ("halfspace", "auto"):
            cfg = Path(tmp) / f"{model}.toml"
            cfg.write_text(grid.replace('model = "halfspace"', f'model = "{model}"'))
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "leidensweep.cli", "run", str(cfg), "-o", str(Path(tmp) / f"{model}.nc"),
                            "--workers", "2", "--quiet"], check=True)
            dt = time.perf_counter() - t
            with xr.open_dataset(Path(tmp) / f"{model}.nc") as ds:
                used = Counter(str(m).split(":")[0] for m in ds.model_used.values)
                n_bad = int((ds.valid == 0).sum())
            out.append(f"| {model} | {dt:.1f} | {', '.join(f'{k} {n}' for k, n in used.most_common())} | {n_bad} |")
    return out + [""]


#: the deflection in the top-pole gauge, h_center - h0 [delta_H]: an independent curved
#: (isoparametric) Taylor-Hood FE sphere's value for the worked sphere
WORKED_DEFLECTION_INDEPENDENT = 0.970890


def gauge_rows() -> list[str]:
    """h_center - h0 (the sphere's compression in the top-pole gauge, which the drop model
    reads as the sphere's position): the default preset against a converged reference."""
    from leidensweep.scales import Material, scales

    sc = scales(Material(R=12e-3, E=20e3, nu=0.3))
    out = ["## Load balance: h_center - h0 [delta_H] in the top-pole gauge", "",
           "| scene | default preset | reference | difference |", "|---|---|---|---|"]
    s = steady.solve_fem(1.648e-5, 0.148, 0.5)
    ref = WORKED_DEFLECTION_INDEPENDENT
    out.append(f"| worked sphere (lambda 1.648e-5, l_H/R 0.148, nu 0.5) | {s.h_center - s.h0:.6f} |"
               f" {ref:.6f} (independent curved Taylor-Hood FE) | {s.h_center - s.h0 - ref:+.1e} |")
    s = steady.solve_fem(sc.lam, sc.lH_over_R, 0.3)
    refs = []
    for n in (12, 16, 24):
        r = steady.solve_fem(sc.lam, sc.lH_over_R, 0.3, condensed.FemSpec(n_contact=n, n_neck=10 * n / 16))
        refs.append(r.h_center - r.h0)
    out.append(f"| R 12 mm, E 20 kPa, nu 0.3 (lambda {sc.lam:.3g}, l_H/R {sc.lH_over_R:.3f}) |"
               f" {s.h_center - s.h0:.6f} | {refs[-1]:.6f} (reference path, n_contact 12/16/24:"
               f" {', '.join(f'{x:.6f}' for x in refs)}) | {s.h_center - s.h0 - refs[-1]:+.1e} |")
    return out + [""]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("-o", "--out", default="docs/benchmarks_fem.md")
    ap.add_argument("--gauge", action="store_true", help="print only the load-balance table")
    ap.add_argument("--ratios", action="store_true", help="print only the cold fem / halfspace ratios, the two"
                    " solves alternated")
    args = ap.parse_args()
    if args.gauge:
        print("\n".join(gauge_rows()))
        return
    if args.ratios:
        interleaved_ratios()
        return
    lines = ["# Benchmarks: the finite sphere (`model = \"fem\"`)", "",
             "Generated by `python scripts/bench_fem.py` (part of `make bench`); one BLAS thread;"
             " cold times are medians of 3 (no cached mesh, operator or correction), the reference of 1.", "",
             "Errors are relative to the reference path (`--preset reference`: every FE film node a load,"
             " neck-resolving FE mesh; a 1.5x finer FE mesh moves it by <= 3e-5). The halfspace row is"
             " the finite-size effect itself: what the half-space model gets wrong.", ""]
    for lam, rc, name in SCENES:
        t_hs, hs = timed(lambda: solve_halfspace(lam))
        cold()
        t = time.perf_counter()
        ref = steady.solve_fem(lam, rc, 0.5, spec=condensed.REFERENCE, start=hs)
        t_ref = time.perf_counter() - t
        lines += [f"## {name}: lambda = {lam:g}, l_H/R = {rc}", "",
                  "| path | FE dofs | load modes | cold [s] | / halfspace cold | h_center | h_neck | r_neck | profile |",
                  "|---|---|---|---|---|---|---|---|---|",
                  f"| halfspace | | | {t_hs:.3f} | 1 | " + " | ".join(f"{e:.1e}" for e in errors(hs, ref)) + " |",
                  f"| reference | {ref.message.split(' dofs')[0].split(', ')[-1]} | every film node | {t_ref:.1f} |"
                  f" {t_ref / t_hs:.0f} | 0 | 0 | 0 | 0 |"]
        for v in VARIANTS:
            tf, s = timed(lambda: steady.solve_fem(lam, rc, 0.5, spec=v, start=solve_halfspace(lam)))
            dofs = s.message.split(" FE dofs")[0].split(", ")[-1]
            modes = s.message.split(" FE load modes")[0].split(", ")[-1]
            tag = " (default)" if v == condensed.FAST else ""
            lines.append(f"| corrected n_contact={v.n_contact:g}, stride={v.stride}{tag} | {dofs} | {modes} |"
                         f" {tf:.2f} | {tf / t_hs:.1f} | " + " | ".join(f"{e:.1e}" for e in errors(s, ref)) + " |")
        # the next point of a sweep at fixed (l_H/R, nu): lambda 5 % on, in the same band,
        # correction and operators cached, the previous solution as the guess (both models)
        lam2 = lam * 1.05
        steady.solve_fem(lam2, rc, 0.5, start=hs)
        solve_halfspace(lam2, guess=hs)
        ts, th = [], []
        for _ in range(5):
            t = time.perf_counter()
            steady.solve_fem(lam2, rc, 0.5, start=hs)
            ts.append(time.perf_counter() - t)
            t = time.perf_counter()
            solve_halfspace(lam2, guess=hs)
            th.append(time.perf_counter() - t)
        t_sw, t_hsw = float(np.median(ts)), float(np.median(th))
        lines += ["", f"Next point of a sweep at fixed (l_H/R, nu) (lambda 5 % on; correction and operators"
                  f" cached; the previous solution as guess): fem {t_sw * 1e3:.1f} ms, halfspace"
                  f" {t_hsw * 1e3:.1f} ms ({t_sw / t_hsw:.1f}x).", ""]
        print("\n".join(lines[-12:]), flush=True)
    lines += ["## Cold fem against cold halfspace, the two alternated", "",
              "`python scripts/bench_fem.py --ratios`: 7 pairs per scene, one BLAS thread.", ""]
    lines += interleaved_ratios() + [""]
    lines += ["## Independent scenes: the mesh with and without its depth grading", ""] + independent_rows() + [""]
    lines += gauge_rows() + sweep_rows()
    Path(args.out).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    with pinned():
        main()
