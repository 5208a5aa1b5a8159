"""Speed-accuracy benchmark: Pareto curves, the model ladder, the Picard baseline, N-scaling.

Usage:  python scripts/bench_models.py [--quick]

Writes docs/benchmarks_models.md, plots in docs/img/, and the measured ladder errors that
`model = "auto"` uses (leidensweep/data/ladder.json).  Every timing is a median of repeats
measured side by side in this run, with one BLAS thread.
"""

from __future__ import annotations


# No thread settings here: the product pins BLAS to one thread per solve and per worker
# (leidensweep.threads), and the benchmarks measure what users get.

import argparse  # noqa: E402
import cProfile  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import pstats  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from pathlib import Path  # noqa: E402

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from leidensweep import cache, kernels, mesh  # noqa: E402
from leidensweep import __version__  # noqa: E402
from leidensweep.geometry import SPHERE  # noqa: E402
from leidensweep.settings import presets_digest  # noqa: E402
from leidensweep.mesh import MeshSpec  # noqa: E402
from leidensweep.laws import hertz, rigid  # noqa: E402
from leidensweep.halfspace import solve_halfspace
from leidensweep.settings import PRESETS, SolverSettings  # noqa: E402
from leidensweep.picard import solve_picard  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def med_time(fn, k=5):
    ts = []
    out = None
    for _ in range(k):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), out


def solve_ref(lam, refine):
    s = solve_halfspace(lam, SolverSettings(mesh=MeshSpec(refine=refine)))
    assert s.converged, (lam, refine, s.message)
    return s


def profile_err(s, ref, lam):
    """Max pointwise relative gap error at the solution's own nodes with r < 2a (the fine
    reference interpolated there, so interpolation error stays out of the measure)."""
    a = SPHERE.lateral_scale(lam)
    m = s.r < 2 * a
    href = np.interp(s.r[m], ref.r, ref.h)
    return float(np.max(np.abs(s.h[m] - href) / href))


def pareto(lams, refines, out):
    lines = ["## Error vs wall time (halfspace, cached operator)", "",
             "The reference for each lambda is a refine-6 solve. Its own error is estimated by Richardson extrapolation"
             " from refine 1.5, 3 and 6, with the observed order p.", "",
             "| lambda | reference nodes | observed order p (h_center, h_neck) | Richardson error estimate of the reference (h_center, h_neck) |",
             "|---|---|---|---|"]
    fig, axs = plt.subplots(1, len(lams), figsize=(4 * len(lams), 3.6), squeeze=False)
    table = ["", "| lambda | refine | nodes | cached median [s] | err h_center | err h_neck | err profile (max pointwise relative, r < 2a) |",
             "|---|---|---|---|---|---|---|"]
    for ax, lam in zip(axs[0], lams):
        f = {rf: solve_ref(lam, rf) for rf in (1.5, 3, 6)}
        ref = f[6]
        orders, rich = [], []
        for q in ("h_center", "h_neck"):
            d1 = abs(getattr(f[1.5], q) - getattr(f[3], q))
            d2 = abs(getattr(f[3], q) - getattr(f[6], q))
            p = math.log2(d1 / d2) if d2 > 0 else float("nan")
            orders.append(p)
            rich.append(d2 / (2**p - 1) / abs(getattr(ref, q)) if np.isfinite(p) and p > 0 else float("nan"))
        lines.append(f"| {lam:g} | {ref.n_nodes} | {orders[0]:.2f}, {orders[1]:.2f} | {rich[0]:.1e}, {rich[1]:.1e} |")
        T, E = [], {"h_center": [], "h_neck": [], "profile": []}
        for rf in refines:
            st = SolverSettings(mesh=MeshSpec(refine=rf))
            solve_halfspace(lam, st)  # warm the operator cache
            t, s = med_time(lambda: solve_halfspace(lam, st), 3)
            ec = abs(s.h_center / ref.h_center - 1)
            en = abs(s.h_neck / ref.h_neck - 1)
            ep = profile_err(s, ref, lam)
            T.append(t)
            E["h_center"].append(ec)
            E["h_neck"].append(en)
            E["profile"].append(ep)
            table.append(f"| {lam:g} | {rf:g} | {s.n_nodes} | {t:.4f} | {ec:.1e} | {en:.1e} | {ep:.1e} |")
        for k, mk in (("h_center", "o-"), ("h_neck", "^-"), ("profile", "s--")):
            ax.loglog(T, E[k], mk, ms=4, label=k)
        ax.set(xlabel="cached solve time [s]", ylabel="relative error", title=f"lambda = {lam:g}")
        ax.legend(fontsize=7)
        print(lines[-1], flush=True)
    fig.tight_layout()
    fig.savefig(out / "img" / "pareto.png", dpi=120)
    plt.close(fig)
    return lines + table + ["", "![Pareto](img/pareto.png)", ""]


def ladder(lams, out):
    """Errors of every rung against a refine-4 halfspace reference; cost of each rung."""
    rungs = ["rigid", "hertz"] + [f"halfspace:{p}" for p in PRESETS]
    err = {k: [] for k in rungs}
    cost = {k: [] for k in rungs}
    for lam in lams:
        ref = solve_ref(lam, 4)
        for k in rungs:
            if k == "rigid":
                t, s = med_time(lambda: rigid.solve_rigid(lam), 5)
            elif k == "hertz":
                t, s = med_time(lambda: hertz.solve_hertz(lam), 5)
            else:
                st = SolverSettings(mesh=PRESETS[k.split(":")[1]])
                solve_halfspace(lam, st)
                t, s = med_time(lambda: solve_halfspace(lam, st), 3)
            e = max(abs(s.h_center / ref.h_center - 1), abs(s.h_neck / ref.h_neck - 1))
            err[k].append(e)
            cost[k].append(t)
        print(f"ladder lam={lam:.1e} " + " ".join(f"{k}={err[k][-1]:.1e}" for k in rungs), flush=True)
    data = {"lam": [float(v) for v in lams], "error": err, "cost_s": cost,
            "reference": "halfspace refine 4 (default mesh family)",
            "error_definition": "max(|h_center/ref - 1|, |h_neck/ref - 1|)",
            "presets_digest": presets_digest(), "leidensweep_version": __version__}
    (ROOT / "leidensweep" / "data" / "ladder.json").write_text(json.dumps(data, indent=1))
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for k in rungs:
        ax.loglog(lams, np.maximum(err[k], 1e-12), "o-", ms=3, label=k)
    for y in (1e-2, 1e-3):
        ax.axhline(y, color="0.6", lw=0.8, ls=":")
    ax.set(xlabel="lambda", ylabel="relative error vs reference", title="model ladder")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "img" / "ladder.png", dpi=120)
    plt.close(fig)

    def ranges(e, tol):
        ok = np.asarray(e) <= tol
        if not ok.any():
            return "nowhere on the grid"
        segs, start = [], None
        for i, v in enumerate(ok):
            if v and start is None:
                start = i
            if (not v or i == len(ok) - 1) and start is not None:
                end = i if v else i - 1
                segs.append(f"[{lams[start]:.0e}, {lams[end]:.0e}]")
                start = None
        return " and ".join(segs)

    lines = ["## Model ladder", "",
             "Error = max(|h_center/ref - 1|, |h_neck/ref - 1|) against a refine-4 halfspace solve;"
             " the shipped table leidensweep/data/ladder.json is what `model = \"auto\"` reads.", "",
             "| rung | within 1e-2 for lambda in | within 1e-3 for lambda in | median cost [s] |", "|---|---|---|---|"]
    for k in rungs:
        lines.append(f"| {k} | {ranges(err[k], 1e-2)} | {ranges(err[k], 1e-3)} | {np.median(cost[k]):.2e} |")
    fast = np.asarray(err["halfspace:fast"])
    lines += ["", f"fast preset: worst error over lambda in [1e-12, 1e6] = {fast.max():.2e};"
                  f" worst median cached time = {max(cost['halfspace:fast']) * 1e3:.1f} ms.", "",
              "![ladder](img/ladder.png)", ""]
    return lines


def picard(lams, relaxes, out):
    lines = ["## Newton vs the paper's fixed-point scheme (method = picard)", "",
             "Same mesh and cached operator. Time to reach |h_center/h_ref - 1| < 1e-8, where h_ref is Newton's"
             " converged answer on that mesh. Picard runs with each under-relaxation (0.5 is the paper's; smaller"
             " values are more damped). The cap is 30 s per run.", "",
             "| lambda | Newton median [s] | " + " | ".join(f"Picard relax {r:g} [s]" for r in relaxes) +
             " | best ratio Picard/Newton |", "|---" * (3 + len(relaxes)) + "|"]
    for lam in lams:
        st = SolverSettings()
        solve_halfspace(lam, st)
        tn, ref = med_time(lambda: solve_halfspace(lam, st), 5)
        cells, best = [], math.inf
        for relax in relaxes:
            hit = {}
            t0 = time.perf_counter()

            def cb(h, P, h0, it):
                if "t" not in hit and abs(h[0] / ref.h_center - 1) < 1e-8:
                    hit["t"] = time.perf_counter() - t0

            p = solve_picard(lam, SolverSettings(method="picard", tol=1e-11, max_iter=200, max_time_s=30),
                             callback=cb, relax=relax, max_inner=5000)
            if "t" in hit and p.converged:
                cells.append(f"{hit['t']:.3f}")
                best = min(best, hit["t"])
            else:
                # the failure itself, without the relaxation hint the message ends with
                cells.append("fails: " + p.message.replace("picard: ", "").split(" (relax")[0].split(":")[0])
        ratio = f"{best / tn:.0f}x" if np.isfinite(best) else "Picard never converges"
        lines.append(f"| {lam:g} | {tn:.4f} | " + " | ".join(cells) + f" | {ratio} |")
        print(lines[-1], flush=True)
    return lines + [""]


def scaling(lam, refines):
    lines = ["## Time and memory vs number of nodes (lambda = %g)" % lam, "",
             "| refine | nodes | operator build [s] | cached solve [s] | Jacobian assembly [s] | LU [s] | peak memory of a solve [MiB] |",
             "|---|---|---|---|---|---|---|"]
    ns, ts = [], []
    for rf in refines:
        st = SolverSettings(mesh=MeshSpec(refine=rf))
        r = mesh.make_mesh(lam, st.mesh)
        tb, _ = med_time(lambda: kernels.deflection_matrix_uncached(r), 3)
        solve_halfspace(lam, st)
        tw, s = med_time(lambda: solve_halfspace(lam, st), 3)
        pr = cProfile.Profile()
        pr.enable()
        solve_halfspace(lam, st)
        pr.disable()
        stt = pstats.Stats(pr).stats
        tj = sum(v[2] for k, v in stt.items() if k[2] == "newton_step")
        tlu = sum(v[2] for k, v in stt.items() if k[2] in ("lu_factor", "_lu_solve", "lu_solve"))
        cache.clear_all()
        tracemalloc.start()
        solve_halfspace(lam, st)
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        ns.append(s.n_nodes)
        ts.append(tw)
        lines.append(f"| {rf:g} | {s.n_nodes} | {tb:.3f} | {tw:.3f} | {tj:.3f} | {tlu:.3f} | {peak:.0f} |")
        print(lines[-1], flush=True)
    k = np.polyfit(np.log(ns), np.log(ts), 1)[0]
    lines += ["", f"Cached solve time grows like N^{k:.2f} over this range. The dense LU is N^3, and the"
                  " O(N^2) Jacobian assembly still competes with it at these sizes."
                  " Memory grows like N^2: the dense operator and the Jacobian.", ""]
    return lines


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="coarser grids (for a smoke run)")
    args = ap.parse_args()
    out = ROOT / "docs"
    (out / "img").mkdir(parents=True, exist_ok=True)
    lines = ["# Benchmarks: speed-accuracy trade, model ladder, baseline", "",
             "Generated by `python scripts/bench_models.py` (part of `make bench`); one BLAS thread; medians.", ""]
    lam_ladder = np.geomspace(1e-12, 1e6, 10 if args.quick else 37)
    lines += ladder(lam_ladder, out)
    lines += picard([1e-1, 1e-2, 1e-4, 1e-6, 1e-8], [0.5, 0.1, 0.02, 0.005], out)
    lines += pareto([1e-10, 1e-6, 1e-3, 1.0, 1e3], [0.35, 0.5, 0.7, 1, 1.4, 2] if not args.quick else [0.5, 1], out)
    lines += scaling(1e-8, [0.5, 1, 2, 3] if not args.quick else [0.5, 1])
    (out / "benchmarks_models.md").write_text("\n".join(lines) + "\n")
    print("wrote docs/benchmarks_models.md")


if __name__ == "__main__":
    from leidensweep.threads import pinned

    with pinned():  # the solver internals called here get the setting solve() applies
        main()
