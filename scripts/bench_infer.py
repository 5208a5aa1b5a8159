"""Benchmark of `leidensweep infer`: two parameters from 20 spheres' heights and from 10 profiles.

Usage:  python scripts/bench_infer.py [-o docs/benchmarks_infer.md] [--repeats 3]

Runs the installed console script as a user would (`leidensweep infer DATA --fit E,delta_T
--format json`), on the synthetic data of scripts/synthetic_measurements.py (written to a
temporary folder first, so the benchmark does not depend on files in data/), for each
model: `halfspace` (the lambda table alone) and the default `auto` (which picks the finite
sphere for every one of these spheres, l_H/R 0.12-0.2).  Reported: the median wall time of
the command (including Python start-up), the model evaluations (least-squares and
profile-likelihood residual calls), the solver calls (table nodes and fem solves), and the
estimates against the truth E = 30 kPa, delta_T = 140 K.  Rows are interleaved, so both
models see the same machine load.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
LS = shutil.which("leidensweep", path=str(Path(sys.executable).parent)) or "leidensweep"
sys.path.insert(0, str(ROOT / "scripts"))
import synthetic_measurements as synth  # noqa: E402


def run(args):
    t = time.perf_counter()
    p = subprocess.run([LS, "infer", *args, "--format", "json"], capture_output=True, text=True, timeout=900)
    dt = time.perf_counter() - t
    if p.returncode != 0:
        raise SystemExit(f"{args}: exit {p.returncode}: {p.stderr[-300:]}")
    return dt, json.loads(p.stdout)


def chi(last, i, model):
    o = [v for (c, m), v in last.items() if m == model][i]
    return o["chi2"] / o["dof"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("-o", "--out", default="docs/benchmarks_infer.md")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        synth.main(["-o", tmp])
        cases = {"20 spheres, contact + neck heights": Path(tmp) / "synthetic_heights.csv",
                 "10 profiles, 40 points each": Path(tmp) / "synthetic_profiles.csv"}
        times = {(c, m): [] for c in cases for m in ("halfspace", "auto")}
        last = {}
        for _ in range(args.repeats):
            for c, f in cases.items():
                for m in ("halfspace", "auto"):
                    dt, out = run([str(f), "--fit", "E,delta_T", "--model", m])
                    times[c, m].append(dt)
                    last[c, m] = out
    lines = ["# Benchmark: `leidensweep infer`", "",
             f"`python scripts/bench_infer.py` on {platform.machine()} ({platform.python_version()}),"
             f" {time.strftime('%Y-%m-%d')}; medians of {args.repeats} runs of the installed command, interleaved.",
             "Data: scripts/synthetic_measurements.py (finite-sphere truth E = 30 kPa, delta_T = 140 K, Gaussian"
             " noise of sigma 0.1 um on heights, 0.3 um on profiles).", "",
             "| data | model | wall time [s] | model evaluations | solver calls | E [kPa] | delta_T [K] |"
             " corr. | chi^2 / dof |",
             "|---|---|---|---|---|---|---|---|---|"]
    for (c, m), ts in times.items():
        o = last[c, m]
        pe, pt = o["parameters"]["E"], o["parameters"]["delta_T"]
        used = ", ".join(f"{k} x{v}" for k, v in o["model_used"].items())
        lines.append(f"| {c} | {m} ({used}) | {np.median(ts):.1f} | {o['nfev']} | {o['model_solves']} |"
                     f" {pe['value'] / 1e3:.2f} +- {pe['stderr'] / 1e3:.2f} | {pt['value']:.1f} +- {pt['stderr']:.1f} |"
                     f" {o['correlation']['E']['delta_T']:+.3f} | {o['chi2']:.1f} / {o['dof']} |")
    ratio = {c: np.median(times[c, "auto"]) / np.median(times[c, "halfspace"]) for c in cases}
    lines += ["", "auto / halfspace wall time: " + "; ".join(f"{c}: {r:.0f}x" for c, r in ratio.items()) + ".", "",
              "The halfspace rows are the lambda table alone (16 solves per decade of lambda, continuation, then"
              " interpolation): a fit costs about a hundred residual evaluations that each cost microseconds per"
              " sphere. The auto rows add one finite-sphere solve per sphere per finite-size pass (2-4 passes,"
              " on all cores); each solve builds the sphere's finite-size correction (about 1 s). The halfspace"
              " estimates are biased by the neglected finite size (about 1 % in the heights at these l_H/R)."
              " From heights, chi^2/dof does not reveal it"
              f" ({chi(last, 0, 'halfspace'):.2f} against {chi(last, 0, 'auto'):.2f} with the finite sphere);"
              f" from profiles it does ({chi(last, 1, 'halfspace'):.2f} against {chi(last, 1, 'auto'):.2f})."
              " That is why `auto` is the default.", ""]
    Path(args.out).write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
