"""The times the README quotes, measured as a new user meets them: a clean clone of HEAD,
`make test`, then `make figures`, then the README's longer commands in that clone with its
installed CLI.  Writes docs/times.md and the README's block between the `times` markers
(tests/test_docs.py checks that the two agree and that every timed command is documented).

Usage:  python scripts/readme_times.py [--skip-make] [--clone DIR]

--clone DIR keeps the clean clone there (a new folder) instead of a temporary one, so that
`git -C DIR status` afterwards shows which tracked results and figures `make figures`
changed.
Run it on a quiet machine: the load average before and after is part of the table.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BEGIN, END = "<!-- times: written by scripts/readme_times.py -->", "<!-- /times -->"

#: (what, command) timed in the clone after `make figures`; the commands are the README's.
COMMANDS = [
    ("the worked sphere, half-space model", "leidensweep solve --R 7e-3 --E 50e3"),
    ("the worked sphere, finite sphere", "leidensweep solve --R 7e-3 --E 50e3 --model fem"),
    ("the worked sphere, film on the deformed surface",
     "leidensweep solve --R 7e-3 --E 50e3 --model fem --preset deformed"),
    ("a slow deposition on a string, with ablation",
     "leidensweep drop --height 300e-6 --string-speed 1e-3 --string-stiffness 50 --ablation --save run.nc"),
    ("the bounce-to-float phase diagram (144 drops)", "leidensweep run configs/drop_phase.toml -o phase.nc"),
    ("infer E, delta_T from 20 spheres' heights (auto)",
     "leidensweep infer data/synthetic_heights.csv --fit E,delta_T"),
    ("infer E, delta_T from 10 profiles (auto)",
     "leidensweep infer data/synthetic_profiles.csv --fit E,delta_T -o out"),
]


def load() -> str:
    return " / ".join(f"{x:.1f}" for x in os.getloadavg())


def timed(cmd: str, cwd: Path, env: dict) -> tuple[float, str, str]:
    before = load()
    t0 = time.perf_counter()
    # its own process group, killed with this script (Ctrl-C, kill): no orphaned make or pytest
    p = subprocess.Popen(cmd, shell=True, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, start_new_session=True)
    try:
        _, err = p.communicate()
    except BaseException:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()
        raise
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"{cmd}: exit {p.returncode}\n{err[-3000:]}")
    return wall, before, load()


def fmt(s: float) -> str:
    return f"{s:.1f} s" if s < 60 else f"{int(s // 60)} min {s % 60:02.0f} s"


def table(rows: list[tuple[str, str, float, str, str]], header: str) -> str:
    out = [header, "", "| what | command | wall time | load before / after (1, 5, 15 min) |", "|---|---|---|---|"]
    out += [f"| {w} | `{c}` | {fmt(t)} | {b}; {a} |" for w, c, t, b, a in rows]
    return "\n".join(out) + "\n"


def write(text: str) -> None:
    (ROOT / "docs" / "times.md").write_text("# What the README's commands take\n\n" + text)
    readme = (ROOT / "README.md").read_text()
    block = re.compile(re.escape(BEGIN) + r"\n.*?" + re.escape(END), re.S)
    if not block.search(readme):
        raise SystemExit("README.md has no times block")
    (ROOT / "README.md").write_text(block.sub(lambda m: f"{BEGIN}\n{text}{END}", readme))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-make", action="store_true", help="time only the commands (make figures already run)")
    ap.add_argument("--clone", default=None, help="keep the clean clone in this new folder")
    args = ap.parse_args(argv)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    rows = []
    keep = Path(args.clone).resolve() if args.clone else None
    if keep is not None and keep.exists():
        raise SystemExit(f"--clone {keep}: exists; give a new folder")
    with (contextlib.nullcontext(str(keep.parent)) if keep else tempfile.TemporaryDirectory()) as tmp:
        clone = keep if keep else Path(tmp) / "leidensweep"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
        env["PATH"] = f"{clone / '.venv' / 'bin'}{os.pathsep}{env.get('PATH', '')}"
        steps = [] if args.skip_make else [("install and run the test suite", "make test"),
                                             ("then every figure, table and dataset", "make figures")]
        if args.skip_make:
            steps.append(("install", "make install"))
        for what, cmd in steps + COMMANDS:
            wall, before, after = timed(cmd, clone, env)
            print(f"{fmt(wall):>12}  {cmd}", flush=True)
            if cmd != "make install":
                rows.append((what, cmd, wall, before, after))
    cores = os.cpu_count()
    header = (f"Measured by `python scripts/readme_times.py` (run by `make bench`) on {date.today():%Y-%m-%d},"
              f" commit {commit}, a clean clone on {cores} cores, out of the box (one after the other, in this"
              " order" + ("; commands only: make test and make figures not run" if args.skip_make else "") + ").")
    write(table(rows, header))
    print("wrote docs/times.md and the README's times block", file=sys.stderr)
    return 0


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # a kill cleans up like Ctrl-C
    sys.exit(main())
