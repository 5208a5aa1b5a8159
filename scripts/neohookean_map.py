"""Measure where the linear finite sphere stops being good enough: the neo-Hookean sphere
against the linear one over (nu, lambda, l_H/R).

Usage:  python scripts/neohookean_map.py [-o leidensweep/data/neohookean.json]

Each neo-Hookean solve (:func:`leidensweep.coupling.tangent.solve_neohookean`, default FE
mesh) also solves the linear finite sphere on the same FE mesh (the fem reference path: the
film on the undeformed surface), so one solve per point gives the relative change
effect = h_neohookean / h_linear - 1 of h_center and h_neck, with the largest and smallest
principal stretch.  The table is what `auto` reads to leave the linear sphere where its error
exceeds the accuracy asked for (leidensweep.models.auto.finite_strain_error), and what the
finite-strain figure draws (docs/neohookean.md).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


from leidensweep import __version__
from leidensweep.coupling.tangent import DEFAULT, solve_neohookean
from leidensweep.settings import SolverSettings
from leidensweep.threads import pinned

GRID = {0.5: (0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 0.975), 0.3: (0.1, 0.3, 0.5)}
LAMS = (1e-8, 1e-4)
ST = SolverSettings(max_time_s=1200.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", default="leidensweep/data/neohookean.json")
    a = ap.parse_args()
    t0 = time.perf_counter()
    rows = []
    with pinned():
        for nu, ratios in GRID.items():
            for lam in LAMS:
                for lr in ratios:
                    t = time.perf_counter()
                    s = solve_neohookean(lam, lr, nu, settings=ST)
                    x = s.extras
                    row = {"nu": nu, "lam": lam, "lH_over_R": lr, "converged": bool(s.converged),
                           "h_center": s.h_center, "h_neck": s.h_neck,
                           "linear_h_center": x["linear_h_center"], "linear_h_neck": x["linear_h_neck"],
                           "effect_h_center": s.h_center / x["linear_h_center"] - 1.0,
                           "effect_h_neck": s.h_neck / x["linear_h_neck"] - 1.0,
                           "max_stretch": x["max_stretch"], "min_stretch": x["min_stretch"],
                           "loaded_slope": x["loaded_slope"], "equilibrium_residual": x["equilibrium_residual"], "transfer_error": x["transfer_error"],
                           "seconds": time.perf_counter() - t,
                           "outer_passes": x["outer_passes"], "continuation_steps": x["continuation_steps"]}
                    rows.append(row)
                    print(f"nu {nu} lam {lam:g} l_H/R {lr}: h_center {100 * row['effect_h_center']:+.2f} %,"
                          f" h_neck {100 * row['effect_h_neck']:+.2f} %, stretches {row['min_stretch']:.3f}.."
                          f"{row['max_stretch']:.3f} ({row['seconds']:.0f} s, converged {s.converged})", flush=True)
    out = {"rows": rows, "fe_mesh": dict(DEFAULT.__dict__), "version": __version__,
           "wall_time_s": round(time.perf_counter() - t0, 1)}
    Path(a.o).write_text(json.dumps(out, indent=1))
    print(f"wrote {a.o} in {out['wall_time_s']} s")


if __name__ == "__main__":
    main()
