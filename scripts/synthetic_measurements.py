"""Synthetic interferometry data for `leidensweep infer` (the worked example of docs/infer.md).

Usage:  python scripts/synthetic_measurements.py [-o data]

Writes, for hydrogel spheres with E = 30 kPa and delta_T = 140 K (other parameters Table S2),
solved by the finite sphere (model fem: at these sizes l_H/R ~ 0.12-0.2, where the
half-space models are off by about 1 %), with Gaussian noise of a fixed seed:

* `synthetic_heights.csv`: 20 spheres, R = 2-20 mm, contact and neck heights, sigma 0.1 um;
* `synthetic_profiles.csv`: 10 spheres, R = 3-15 mm, h(r) at 40 radii up to 1.3 l_H, sigma 0.3 um.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from leidensweep import solve

E, DELTA_T, SEED = 30e3, 140.0, 2026


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--outdir", default="data")
    out = Path(ap.parse_args(argv).outdir)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(SEED)
    sig = 0.1
    lines = [f"# synthetic: model fem, E = {E:g} Pa, delta_T = {DELTA_T:g} K, Table S2 otherwise; noise sigma",
             "R [mm],h_center [um],h_neck [um],sigma [um]"]
    for R in np.geomspace(2e-3, 20e-3, 20):
        s = solve(R=float(R), E=E, delta_T=DELTA_T, model="fem")
        hc, hn = s.h_center_m * 1e6 + sig * rng.standard_normal(), s.h_neck_m * 1e6 + sig * rng.standard_normal()
        lines.append(f"{R * 1e3:.6g},{hc:.5f},{hn:.5f},{sig:g}")
    (out / "synthetic_heights.csv").write_text("\n".join(lines) + "\n")
    sig = 0.3
    lines = [lines[0], "sphere,R [mm],r [mm],h [um],sigma [um]"]
    for j, R in enumerate(np.geomspace(3e-3, 15e-3, 10)):
        s = solve(R=float(R), E=E, delta_T=DELTA_T, model="fem")
        r = np.linspace(0.0, 1.3, 40)
        h = np.exp(CubicSpline(s.r, np.log(s.h))(r)) * s.delta_H * 1e6 + sig * rng.standard_normal(r.size)
        lines += [f"s{j},{R * 1e3:.6g},{ri * s.l_H * 1e3:.6g},{hi:.5f},{sig:g}" for ri, hi in zip(r, h)]
    (out / "synthetic_profiles.csv").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'synthetic_heights.csv'} and {out / 'synthetic_profiles.csv'}")


if __name__ == "__main__":
    main()
