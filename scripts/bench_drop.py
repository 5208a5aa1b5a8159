"""Drop benchmark: what `leidensweep drop` and the phase-diagram sweep cost, out of the box.

Usage:  python scripts/bench_drop.py [-o docs/benchmarks_drop.md] [--repeats 3]

Measured side by side in one run, with the README's commands and defaults:
* one slow deposition to a settled float (the worked sphere, R = 7 mm, E = 50 kPa, lowered
  from 50 um at 1 mm/s on a 50 N/m string, halfspace compliance, default preset): wall time
  (median of --repeats, one BLAS thread: the product's default) and steps;
* the same with the finite sphere's compliance (--compliance fem);
* one free drop at 0.1 m/s from 1 mm to its first rebound apex (fast preset, as the phase
  diagram runs it);
* the bounce-to-float phase diagram, configs/drop_phase.toml (12 x 12 points), on 2 workers.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from leidensweep import drop
from leidensweep.config import load
from leidensweep.sweep import run

ROOT = Path(__file__).resolve().parent.parent
DEPOSIT = dict(R=7e-3, E=50e3, height=50e-6, string_speed=1e-3, string_stiffness=50.0, t_end=1.5)


def timed(fn, repeats):
    times, last = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        last = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), last


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("-o", "--out", default=str(ROOT / "docs" / "benchmarks_drop.md"))
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    rows = []
    for label, kw in (("slow deposition, halfspace compliance", {}),
                      ("slow deposition, fem compliance", {"compliance": "fem"})):
        t, r = timed(lambda: drop(**DEPOSIT, **kw), a.repeats)
        rows.append((label, f"{t:.2f} s", r.result.steps, r.outcome, f"settled at {r.t_settle * 1e3:.0f} ms"))
    t, r = timed(lambda: drop(R=7e-3, E=50e3, height=1e-3, velocity=0.1, stop_at="apex", preset="fast", rtol=1e-3),
                 a.repeats)
    rows.append(("free drop at 0.1 m/s to its apex (fast preset)", f"{t:.2f} s", r.result.steps, r.outcome,
                 f"min gap {r.min_gap_m * 1e6:.2f} um"))
    cfg = load(ROOT / "configs" / "drop_phase.toml")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rep = run(cfg, Path(tmp) / "phase.nc", workers=2, quiet=True)
        tp = time.perf_counter() - t0
    rows.append((f"phase diagram, {rep.n_points} drops on 2 workers", f"{tp:.1f} s", "", "",
                 f"{tp / rep.n_points * 2:.2f} s per drop per worker"))
    lines = ["# Drop benchmarks (scripts/bench_drop.py, `make bench`)", "",
             "Out of the box (one BLAS thread per solve), this machine (2 cores); medians of"
             f" {a.repeats} for the single runs, one run of the sweep.", "",
             "| run | wall time | steps | outcome | note |", "|---|---|---|---|---|"]
    lines += [f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]} |" for r in rows]
    text = "\n".join(lines) + "\n"
    Path(a.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
