"""Measure the lateral coupling: what taking the film on the *deformed* surface changes.

Usage:  python scripts/lateral_map.py [-o leidensweep/data/lateral.json]

The linear models (halfspace, fem) evaluate the gap at the undeformed radius and load the
undeformed surface; the surface also moves sideways (by u_r, of order (1 - 2 nu) l_H^2 / R).
For each (nu, lambda, l_H/R) of the grid this solves the reference fem path both ways
(:func:`leidensweep.coupling.steady.solve_fem_deformed`, on one FE mesh) and records the relative
change of h_center, h_neck, r_neck and p_max, and the largest |u_r| / l_H in the contact.
The table is what `auto` and the fem/halfspace validity read (leidensweep.models.auto.
lateral_error); docs/fem.md quotes it.  A mesh check at the worked sphere (two FE meshes)
is written with it.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from leidensweep import __version__
from leidensweep.coupling import condensed, steady
from leidensweep.solid import material
from leidensweep.threads import pinned

NUS = (0.3, 0.4, 0.5)
LAMS = (1e-8, 1.648e-5, 1e-2)
RATIOS = (0.05, 0.1, 0.2, 0.3)
QUANTITIES = ("h_center", "h_neck", "r_neck", "p_max")
SPEC = condensed.FemSpec(n_contact=10, n_neck=6)


def effect(lam, rc, nu, spec=SPEC):
    a = steady.solve_fem(lam, rc, nu, spec)
    b, info = steady.solve_fem_deformed(lam, rc, nu, spec)
    if not (a.converged and b.converged):
        return None, info
    # relative change; r_neck is 0 where there is no neck: its absolute change [l_H] then
    return {k: float(getattr(b, k) / getattr(a, k) - 1.0 if getattr(a, k) else getattr(b, k) - getattr(a, k))
            for k in QUANTITIES}, info


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("-o", "--out", default="leidensweep/data/lateral.json")
    args = ap.parse_args()
    t0 = time.perf_counter()
    table = {k: np.full((len(NUS), len(LAMS), len(RATIOS)), np.nan) for k in QUANTITIES}
    ur = np.full((len(NUS), len(LAMS), len(RATIOS)), np.nan)
    for a, nu in enumerate(NUS):
        for b, lam in enumerate(LAMS):
            for c, rc in enumerate(RATIOS):
                eff, info = effect(lam, rc, nu)
                ur[a, b, c] = info["max_ur_over_lH"]
                if eff is not None:
                    for k in QUANTITIES:
                        table[k][a, b, c] = eff[k]
                print(nu, lam, rc, eff, info, flush=True)
    check = {}
    for name, spec in (("n_contact 10", SPEC), ("reference mesh (n_contact 16)", condensed.REFERENCE)):
        check[name] = {str(nu): effect(1.648e-5, 0.148, nu, spec)[0] for nu in (0.3, 0.5)}
    out = {"nu": list(NUS), "lam": list(LAMS), "lH_over_R": list(RATIOS),
           "effect": {k: np.where(np.isfinite(v), v, None).tolist() for k, v in table.items()},
           "max_ur_over_lH": ur.tolist(), "mesh_check_worked_sphere": check,
           "fe_mesh": SPEC.__dict__, "version": __version__,
           "wall_time_s": round(time.perf_counter() - t0, 1)}
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print("wrote", args.out, f"in {out['wall_time_s']} s")


if __name__ == "__main__":
    with pinned():
        main()
