"""The neo-Hookean sphere's speed-accuracy table (docs/neohookean.md): each mesh preset's cold
solve time and its distance from the fine preset in h_center and h_neck, over l_H/R and lambda.

Usage:  python scripts/neohookean_pareto.py [--lr 0.5 0.975] [--lam 1e-4 1e-8 4.7e-11] [--presets fast default fine]
                                            [-o leidensweep/data/neohookean_pareto.json]

Each (l_H/R, lambda, preset) is one cold solve (nu = 0.5, one BLAS thread), written as it ends,
so that two runs (say, one for the fine preset and one for the others) can share the two cores
and merge into the same file; the table is printed from what the file holds.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from leidensweep import __version__
from leidensweep.coupling.tangent import PRESET_MESHES, solve_neohookean
from leidensweep.settings import Preset, SolverSettings
from leidensweep.threads import pinned

ST = SolverSettings(max_time_s=1800.0)


def load(path: Path) -> dict:
    return json.loads(path.read_text()) if path.exists() else {"version": __version__, "rows": []}


def solve_row(lr: float, lam: float, preset: str) -> dict:
    t = time.perf_counter()
    s = solve_neohookean(lam, lr, 0.5, spec=PRESET_MESHES[Preset(preset)], settings=ST)
    return {"lH_over_R": lr, "lam": lam, "preset": preset, "seconds": time.perf_counter() - t, "converged": s.converged,
            "h_center": s.h_center, "h_neck": s.h_neck, "fe_dofs": s.extras.get("fe_dofs"),
            "outer_passes": s.extras.get("outer_passes"), "message": s.message}


def table(rows: list[dict]) -> str:
    ref = {(r["lH_over_R"], r["lam"]): r for r in rows if r["preset"] == "fine" and r["converged"]}
    out = ["| l_H/R | lambda | preset | FE dofs | cold solve [s] | h_center vs fine | h_neck vs fine |",
           "|---|---|---|---|---|---|---|"]
    order = {"fast": 0, "default": 1, "fine": 2}
    for r in sorted(rows, key=lambda r: (r["lH_over_R"], -r["lam"], order[r["preset"]])):
        f = ref.get((r["lH_over_R"], r["lam"]))
        errs = [f"{abs(r[q] / f[q] - 1):.1e}" if f and r["converged"] and r["preset"] != "fine" else "-" for q in ("h_center", "h_neck")]
        out.append(f"| {r['lH_over_R']} | {r['lam']:.2g} | {r['preset']} | {r['fe_dofs']} | {r['seconds']:.1f}"
                   f"{'' if r['converged'] else ' (not converged)'} | {errs[0]} | {errs[1]} |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lr", type=float, nargs="+", default=[0.5, 0.975])
    ap.add_argument("--lam", type=float, nargs="+", default=[1e-4, 1e-8, 4.7e-11])
    ap.add_argument("--presets", nargs="+", default=["fast", "default", "fine"])
    ap.add_argument("-o", default="leidensweep/data/neohookean_pareto.json")
    a = ap.parse_args()
    path = Path(a.o)
    with pinned():
        for lr in a.lr:
            for lam in a.lam:
                for preset in a.presets:
                    row = solve_row(lr, lam, preset)
                    print(f"l_H/R {lr} lambda {lam:g} {preset}: {row['seconds']:.1f} s, h_center {row['h_center']:.7g},"
                          f" h_neck {row['h_neck']:.7g}, converged {row['converged']}", flush=True)
                    data = load(path)   # the other run may have written meanwhile
                    data["rows"] = [r for r in data["rows"] if (r["lH_over_R"], r["lam"], r["preset"]) != (lr, lam, preset)] + [row]
                    path.write_text(json.dumps(data, indent=1))
    print(table(load(path)["rows"]))


if __name__ == "__main__":
    main()
