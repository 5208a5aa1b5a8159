"""Where is the steady float unstable?  The sphere's mode of the linearised drop problem
(leidensweep.dynamics.modes.sphere_mode) over R x E at three superheats.

Usage:  python scripts/stability_map.py [-o docs/stability_map.md]

Each entry is Re(mu)/|mu| of the sphere's mode (negative: a damped oscillation, the float is
stable; positive: a self-excited oscillation), from the halfspace solution on the fast
mesh; "*" marks scenes outside the half-space model's range (l_H/R > 0.3).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from leidensweep import solve
from leidensweep.coupling.compliance import HALFSPACE
from leidensweep.dynamics.modes import sphere_mode
from leidensweep.dynamics.scene import Units
from leidensweep.scales import Material, scales
from leidensweep.settings import settings_for

ROOT = Path(__file__).resolve().parent.parent
RS = (2e-3, 5e-3, 10e-3, 20e-3, 40e-3)
ES = (1e4, 3e4, 1e5, 3e5, 1e6)
DTS = (20.0, 115.0, 300.0)


def entry(R, E, dT, st):
    m = Material(R=R, E=E, delta_T=dT)
    sc = scales(m)
    u = Units.of(m, sc)
    s = solve(R=R, E=E, delta_T=dT, preset="fast")
    gap = HALFSPACE.build(sc.lam, sc.lH_over_R, m.nu, st)
    mu = sphere_mode(gap, sc.lam, u.Gamma, s.p, s.h0)
    return mu.real / abs(mu), sc.lam, sc.lH_over_R


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("-o", "--out", default=str(ROOT / "docs" / "stability_map.md"))
    out = Path(ap.parse_args().out)
    st = settings_for("fast")
    lines = ["# Stability of the steady float (scripts/stability_map.py)", "",
             "Re(mu)/|mu| of the sphere's mode about the steady float (negative: stable, a damped",
             "oscillation; positive, in bold: a self-excited oscillation). * : l_H/R > 0.3, outside the",
             "half-space model's range. Rows R, columns E; Table S2 otherwise.", ""]
    unstable = []
    for dT in DTS:
        lines += [f"## delta_T = {dT:g} K", "", "| R \\ E | " + " | ".join(f"{E / 1e3:g} kPa" for E in ES) + " |",
                  "|---" * (len(ES) + 1) + "|"]
        for R in RS:
            cells = []
            for E in ES:
                q, lam, lr = entry(R, E, dT, st)
                c = f"{q:+.1e}" + ("*" if lr > 0.3 else "")
                if q > 0:
                    c = f"**{c}**"
                    unstable.append((R, E, dT, lam, q))
                cells.append(c)
            lines.append(f"| {R * 1e3:g} mm | " + " | ".join(cells) + " |")
        lines.append("")
    lines.append("Unstable: " + ("; ".join(f"R {R * 1e3:g} mm, E {E / 1e3:g} kPa, delta_T {dT:g} K"
                                            f" (lambda {lam:.2g}, Re/|mu| {q:+.2g})" for R, E, dT, lam, q in unstable)
                                 or "none") + ".")
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
