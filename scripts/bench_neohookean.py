"""The neo-Hookean sphere's benchmark and mesh study (docs/neohookean.md).

Usage:  python scripts/bench_neohookean.py [--part mesh|cost|plates|all] [--lr L ...] [-o results/neohookean_bench.json]

mesh: h_center and h_neck at lambda = 1e-4, nu = 0.5, l_H/R = 0.5, 0.9 and 0.975 on three FE meshes
      whose target sizes are refined by a constant factor 1.5 (elements per contact radius 6,
      9, 13.5 and per neck width 4.5, 6.75, 10.1).  The mesher bisects, so the meshes it makes
      are not refined by 1.5: the observed order p is solved from the changes on the meshes'
      own sizes, h_k = (FE dofs)^(-1/2), d12 / d23 = (h1^p - h2^p) / (h2^p - h3^p), with the
      Richardson-extrapolated value and the finest mesh's error estimate.
cost: cold solve time and iterations at l_H/R = 0.15, 0.5, 0.9 and 0.975 (default mesh) side by
      side with the linear fem (corrected and reference paths) and halfspace models of the same
      scene, in one run, BLAS threads as the product sets them (leidensweep.threads: one by
      default): REPEATS rounds, the models interleaved in each, every cache cleared before each
      solve (the fem correction is built in its time); medians, and the neo-Hookean / fem
      ratio's median over the rounds' pairs.
plates: the neo-Hookean sphere (nu = 0.5) squeezed between frictionless plates, no film, from
      a/R = 0.04 to about 0.6: the plate force against Hertz's and against the extended Hertz
      theory (extended_hertz_plate_force), on the 8-element mesh and, at two loads, on a
      1.5 times finer one.
All write to the JSON (merged with what is there, per l_H/R with --lr) that docs/neohookean.md quotes.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from dataclasses import replace
from pathlib import Path

from leidensweep import __version__, cache
from leidensweep.coupling import condensed, steady
from leidensweep.solid import material
from leidensweep.halfspace import solve_halfspace
from leidensweep.coupling.tangent import DEFAULT, solve_neohookean
from leidensweep.solid.contact import compress_between_plates, extended_hertz_plate_force
from leidensweep.settings import SolverSettings
from leidensweep.threads import pinned

LAM, NU = 1e-4, 0.5
FACTORS = (1.0, 1.5, 2.25)
ST = SolverSettings(max_time_s=1200.0)
MESH_LRS, COST_LRS = (0.5, 0.9, 0.975), (0.15, 0.5, 0.9, 0.975)
REPEATS = 3


def merged(old: list[dict], new: list[dict]) -> list[dict]:
    """Rows of `old` whose l_H/R is not in `new`, and `new`, ordered by l_H/R."""
    done = {r["lH_over_R"] for r in new}
    return sorted([r for r in old if r["lH_over_R"] not in done] + new, key=lambda r: r["lH_over_R"])


def mesh_study(lr: float) -> dict:
    rows = []
    for k in FACTORS:
        spec = replace(DEFAULT, n_contact=6.0 * k, n_neck=4.5 * k)
        t = time.perf_counter()
        s = solve_neohookean(LAM, lr, NU, spec=spec, settings=ST)
        rows.append({"n_contact": spec.n_contact, "n_neck": spec.n_neck, "h_center": s.h_center, "h_neck": s.h_neck,
                     "converged": s.converged, "seconds": time.perf_counter() - t, **s.extras})
        print(f"l_H/R {lr}: n_contact {spec.n_contact:g}: h_center {s.h_center:.7f} h_neck {s.h_neck:.7f}"
              f" ({rows[-1]['seconds']:.1f} s, {s.extras['fe_dofs']} dofs, converged {s.converged})", flush=True)
    return analyse({"lH_over_R": lr, "meshes": rows})


def analyse(study: dict) -> dict:
    """The observed order and Richardson limit of h_center and h_neck over a study's three
    meshes, on their own sizes h = (FE dofs)^(-1/2); no order where the changes alternate in
    sign or the ratio has no root for 0.05 < p < 30."""
    from scipy.optimize import brentq

    rows, out = study["meshes"], dict(study)
    h1, h2, h3 = (r["fe_dofs"] ** -0.5 for r in rows)
    for q in ("h_center", "h_neck"):
        f1, f2, f3 = (r[q] for r in rows)
        d12, d23 = f1 - f2, f2 - f3
        p = math.nan
        if d23 != 0 and d12 * d23 > 0:
            g = lambda p: (h1**p - h2**p) / (h2**p - h3**p) - d12 / d23
            if g(0.05) * g(30.0) < 0:
                p = brentq(g, 0.05, 30.0)
        ext = f3 - d23 * h3**p / (h2**p - h3**p) if math.isfinite(p) else math.nan
        out[q] = {"order": p, "extrapolated": ext, "finest_error": abs(f3 - ext) / abs(ext) if math.isfinite(ext) else math.nan,
                  "default_like_error": abs(f2 - ext) / abs(ext) if math.isfinite(ext) else math.nan}
        print(f"  l_H/R {study['lH_over_R']}, {q}: observed order {p:.2f}, extrapolated {ext:.7f}", flush=True)
    return out


def cost(lr: float, repeats: int = REPEATS) -> dict:
    row = {"lH_over_R": lr}
    runs = {
        "neohookean": lambda: solve_neohookean(LAM, lr, NU, settings=ST),
        "fem_reference": lambda: steady.solve_fem(LAM, lr, NU, spec=condensed.REFERENCE, settings=ST),
        "fem": lambda: steady.solve_fem(LAM, lr, NU, settings=ST),
        "halfspace": lambda: solve_halfspace(LAM, ST),
    }
    if lr >= 0.6:  # past the linear finite sphere's range
        runs = {k: v for k, v in runs.items() if not k.startswith("fem")}
    times: dict = {name: [] for name in runs}
    for _ in range(repeats):     # interleaved, every cache cleared before each solve
        for name, fn in runs.items():
            cache.clear_all()
            t = time.perf_counter()
            s = fn()
            times[name].append(time.perf_counter() - t)
            row[name] = {"iterations": s.iterations, "converged": s.converged, "h_center": s.h_center,
                         "h_neck": s.h_neck, **({k: s.extras[k] for k in ("outer_passes", "continuation_steps",
                                                                         "neohookean_iterations", "fe_dofs")}
                                                if s.extras else {})}
    for name in runs:
        row[name]["seconds"] = statistics.median(times[name])
        row[name]["seconds_all"] = times[name]
        print(f"l_H/R {lr}: {name}: median {row[name]['seconds']:.2f} s of {repeats}"
              f" ({min(times[name]):.2f}-{max(times[name]):.2f}), {row[name]['iterations']} iterations,"
              f" h_center {row[name]['h_center']:.6f}", flush=True)
    if "fem" in runs:
        ratios = [a / b for a, b in zip(times["neohookean"], times["fem"])]
        row["neohookean_over_fem"] = statistics.median(ratios)
        print(f"l_H/R {lr}: neohookean / fem: median {row['neohookean_over_fem']:.1f}x"
              f" ({min(ratios):.1f}-{max(ratios):.1f}x per pair)", flush=True)
    return row


def plates() -> list[dict]:
    rows = []
    es = 1.0 / (1.0 - NU**2)
    for delta, n in ((0.0016, 8.0), (0.01, 8.0), (0.04, 8.0), (0.1, 8.0), (0.1, 12.0), (0.2, 8.0), (0.3, 8.0),
                     (0.3, 12.0)):
        t = time.perf_counter()
        pc = compress_between_plates(delta, NU, n_contact=n, steps=max(1, int(delta / 0.01)))
        ref = extended_hertz_plate_force(delta, NU)
        rows.append({"delta": delta, "n_contact": n, "force": pc.force, "converged": pc.report.converged,
                     "hertz": 4.0 / 3.0 * es * delta**1.5, "extended_hertz": ref,
                     "a_extended_hertz": (3.0 * ref / (4.0 * es)) ** (1.0 / 3.0), "contact_radius": pc.contact_radius,
                     "active_set_iterations": pc.active_set_iterations, "seconds": time.perf_counter() - t})
        print(f"delta {delta}: n_contact {n:g}: F {pc.force:.6g}, F / F_Hertz {pc.force / rows[-1]['hertz']:.4f},"
              f" F / F_extended {pc.force / ref:.4f} ({rows[-1]['seconds']:.1f} s)", flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("mesh", "cost", "plates", "all"), default="all")
    ap.add_argument("--lr", type=float, nargs="+", help="only these l_H/R (mesh, cost)")
    ap.add_argument("-o", default="results/neohookean_bench.json")
    a = ap.parse_args()
    pick = (lambda lrs: [x for x in lrs if x in a.lr]) if a.lr else (lambda lrs: list(lrs))
    path = Path(a.o)
    data = json.loads(path.read_text()) if path.exists() else {}
    data["version"] = __version__
    with pinned():
        if a.part in ("mesh", "all"):
            data["mesh"] = [analyse(st) for st in merged(data.get("mesh", []), [mesh_study(lr) for lr in pick(MESH_LRS)])]
            path.write_text(json.dumps(data, indent=1))
        if a.part in ("cost", "all"):
            data["cost"] = merged(data.get("cost", []), [cost(lr) for lr in pick(COST_LRS)])
            path.write_text(json.dumps(data, indent=1))
        if a.part in ("plates", "all"):
            data["plates"] = plates()
    path.write_text(json.dumps(data, indent=1))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
