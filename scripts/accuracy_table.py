"""Measure each rung's own error per reported quantity (what `Solution.accuracy` reports).

Usage:  python scripts/accuracy_table.py [-o leidensweep/data/accuracy.json] [--keep-fem | --fem-only]

* halfspace presets (fast, default, fine): the relative error of h_center, h_neck, r_neck and
  p_max against a refine-4 solve, 8 lambdas per decade over [1e-12, 1e6] (two processes),
  and for the record p_neck's and h0's (h0's against max(|h0|, h_center): h0 crosses zero);
* the finite sphere (fem at the default preset, the corrected path, and the reference
  path): per quantity, the largest relative error over a set of scenes against the
  reference path on a 1.5x finer FE mesh (n_contact 24), whose own change from the
  reference mesh is recorded too; and the same rows at two scenes below lambda 1e-8
  (`fem_small_lambda`), where the corrected path's error grows.

The lateral coupling (the film on the deformed surface) is a model error, measured apart
(scripts/lateral_map.py, leidensweep/data/lateral.json).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from leidensweep import __version__
from leidensweep.coupling import condensed, steady
from leidensweep.solid import material
from leidensweep.halfspace import solve_halfspace
from leidensweep.scales import Material, scales
from leidensweep.settings import PRESETS, SolverSettings, presets_digest
from leidensweep.threads import pinned

QUANTITIES = ("h_center", "h_neck", "r_neck", "p_max")
#: measured with them for the record (not read by `auto`): the neck pressure, and the offset
#: h0 against the larger of |h0| and the gap h_center (h0 crosses zero near lambda = 0.05)
EXTRA = ("p_neck", "h0")
#: 8 per decade: the film meshes change in half-decade bands of lambda, and the error varies
#: within a band, so a half-decade grid would sample one position of every band only
LAMS = [float(x) for x in 10.0 ** np.arange(-12, 6.001, 0.125)]
#: (lambda, l_H/R, nu, name): the benchmark scenes and the one an independent check used
FEM_SCENES = [(1.648e-5, 0.148, 0.5, "worked sphere"), (1e-4, 0.38, 0.5, "l_H/R 0.38"),
              (1e-8, 0.26, 0.5, "l_H/R 0.26, lambda 1e-8")]
FEM_DIMENSIONAL = [(18.46e-3, 22.7e3, 0.35, "R 18.46 mm, E 22.7 kPa, nu 0.35")]
#: below the scenes' smallest lambda (1e-8) the corrected path's error grows (the neck is
#: thinner than its FE mesh resolves): measured apart, and read by `auto` only there
FEM_SMALL_LAMBDA = [(1e-10, 0.05, 0.5, "lambda 1e-10, l_H/R 0.05"), (1e-11, 0.3, 0.5, "lambda 1e-11, l_H/R 0.3")]
FINER = condensed.FemSpec(n_contact=24.0, n_neck=15.0)


def rel(a, b, k):
    x, y = getattr(a, k), getattr(b, k)
    return float(abs(x / y - 1.0)) if y else float(abs(x - y))


def _halfspace_row(lam):
    """Each preset's relative error per quantity at lam against a refine-4 solve.  The
    reference's own error is 1/16 of the default's (second order, docs/benchmarks.md), so the
    difference is scaled by 16/15 to bound the preset's error against the converged value."""
    with pinned():
        ref = solve_halfspace(lam, SolverSettings(mesh=replace(PRESETS["default"], refine=4.0)))
        out = {}
        for p in PRESETS:
            s = solve_halfspace(lam, SolverSettings(mesh=PRESETS[p]))
            out[p] = {k: rel(s, ref, k) * 16.0 / 15.0 for k in QUANTITIES + ("p_neck",)}
            out[p]["h0"] = abs(s.h0 - ref.h0) / max(abs(ref.h0), ref.h_center) * 16.0 / 15.0   # h0 crosses zero
        return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("-o", "--out", default="leidensweep/data/accuracy.json")
    ap.add_argument("--keep-fem", action="store_true", help="re-measure the halfspace presets only, keeping the"
                    " fem rows of the existing table")
    ap.add_argument("--fem-only", action="store_true", help="re-measure the fem rows only, keeping the"
                    " halfspace rows of the existing table")
    args = ap.parse_args()
    t0 = time.perf_counter()
    if args.fem_only:
        old = json.loads(Path(args.out).read_text())
        rows, fem_err, small = _fem_tables()
        out = {**old, "fem": fem_err, "fem_scenes": rows, "fem_small_lambda": small,
               "fem_reference_mesh": FINER.__dict__, "version": __version__}
        Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
        print("wrote the fem rows of", args.out, f"in {time.perf_counter() - t0:.1f} s")
        return
    hs = {p: {k: [] for k in QUANTITIES + EXTRA} for p in PRESETS}
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2) as ex:
        for lam, row in zip(LAMS, ex.map(_halfspace_row, LAMS)):
            for p in PRESETS:
                for k in QUANTITIES + EXTRA:
                    hs[p][k].append(row[p][k])
            print(lam, {p: {k: f"{v:.1e}" for k, v in q.items()} for p, q in row.items()}, flush=True)
    if args.keep_fem:
        old = json.loads(Path(args.out).read_text())
        rows, fem_err, small = old["fem_scenes"], old["fem"], old.get("fem_small_lambda", [])
    else:
        rows, fem_err, small = _fem_tables()
    out = {"quantities": list(QUANTITIES), "recorded": list(EXTRA), "lam": LAMS, "halfspace": hs, "presets_digest": presets_digest(),
           "fem": fem_err, "fem_scenes": rows, "fem_small_lambda": small, "fem_reference_mesh": FINER.__dict__,
           "version": __version__, "wall_time_s": round(time.perf_counter() - t0, 1)}
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print("wrote", args.out, f"in {out['wall_time_s']} s")


def _fem_tables():
    """(the benchmark scenes' rows, their largest errors per path, the small-lambda rows)."""
    rows, fem_err = _fem_rows()
    return rows, fem_err, _fem_rows(FEM_SMALL_LAMBDA, [])[0]


def _fem_rows(scenes=FEM_SCENES, dimensional=FEM_DIMENSIONAL):
    scenes = list(scenes)
    for R, E, nu, name in dimensional:
        sc = scales(Material(R=R, E=E, nu=nu))
        scenes.append((sc.lam, sc.lH_over_R, nu, name))
    rows = []
    # a measurement, not a user's solve: the finer mesh's 60 s default cap is too tight on a
    # busy machine, and a capped solve must stop the table, never enter it as NaN
    st = SolverSettings(max_time_s=1800.0)
    for lam, rc, nu, name in scenes:
        finest, ref, dflt = (steady.solve_fem(lam, rc, nu, spec, st)
                             for spec in (FINER, condensed.REFERENCE, condensed.FAST))
        for s in (finest, ref, dflt):
            if not s.converged:
                raise SystemExit(f"{name}: a solve did not converge ({s.message})")
        row = {"scene": name, "lam": lam, "lH_over_R": rc, "nu": nu,
               "default": {k: rel(dflt, finest, k) for k in QUANTITIES},
               "reference": {k: rel(ref, finest, k) for k in QUANTITIES}}
        rows.append(row)
        print(row, flush=True)
    fem_err = {path: {k: max(r[path][k] for r in rows) for k in QUANTITIES} for path in ("default", "reference")}
    return rows, fem_err


if __name__ == "__main__":
    with pinned():
        main()
