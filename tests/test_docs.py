"""Every command README.md and docs/ show is run here as a user would type it (the way
scikit-fem runs its examples), in a scratch folder, never over the repository's tracked
files; and the slopes the docs quote must be the shipped results' (scripts/docs_tables.py).

Commands under ~3 s run in `make test`; the longer ones (listed in SLOW with their cost on
2 cores) in `make test-all`.  `make` targets are checked to exist (CI runs `make test`;
`scripts/readme_times.py` runs `make test` and `make figures` from a clean clone), and each
`python scripts/...` command is run by `make bench`.
"""

import json
import re
import runpy
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

from _docs_commands import ROOT, commands
from leidensweep.cli import main

#: Commands that take more than ~3 s, by the start of the command (measured on 2 cores).
SLOW = {
    "leidensweep solve --R 7e-3 --E 50e3 --model fem --preset deformed": "13-40 s: the deformed-surface solve",
    "leidensweep run configs/drop_phase.toml": "75 s: 144 drops",
    "leidensweep run configs/fig2b.toml --executor dask": "a dask cluster and the Fig 2b sweep",
    "leidensweep fit data/crossover.nc": "10 s: the mesh check re-solves 50 points",
    "leidensweep power data/figS2.nc": "12 s: 14.5 million synthetic fits",
    "leidensweep figures": "6 s, after two more sweeps",
    "leidensweep infer data/": "40-60 s: finite-sphere fits",
    "leidensweep infer my.csv": "40 s",
    "leidensweep infer profiles.csv": "36 s",
    "leidensweep infer heights.csv --fit E,delta_T --model halfspace": "6 s; tests/test_infer.py fits E and delta_T on the halfspace model",
    "leidensweep drop --velocity 0.1 --stop-at settle": "2-3 min: 25 bounces on the vapour to t_end",
    "leidensweep drop --velocity 0.1": "5 s",
    "leidensweep drop --support-fraction 0.3": "5 s",
    "leidensweep drop --save run.nc": "5 s",
    "leidensweep run configs/fig2c.toml": "3 s; the README's form of it runs in tests/test_readme.py",
    "leidensweep fit data/fig2c.nc -o out --include-invalid": "4 s with the sweep it reads",
    "leidensweep solve --lambda 1e-4 --model neohookean": "10-25 s: the large-deformation sphere",
    "leidensweep solve --R 40e-3 --E 1e3 --model neohookean": "30-60 s: Fig 2b's softest point on the default mesh",
    "leidensweep drop --elasticity dynamic --velocity 0.3": "8-20 s: one impact of the ringing sphere",
    "leidensweep drop --elasticity dynamic --height 15e-3": "1-4 min: six bounces of the ringing sphere",
    "leidensweep drop --elasticity dynamic --rtol 1e-3 --bounces 50": "5 min: fifty bounces of the ringing sphere",
    "leidensweep drop --elasticity auto --velocity 0.3": "8-20 s: one impact of the ringing sphere",
    "leidensweep run configs/drop_phase_dynamic.toml": "160 s: 48 ringing drops",
    "leidensweep run configs/fig2b_neohookean.toml": "30-60 s: six neo-Hookean solves; tests/test_sweep.py continues a coarse chunk",
}
#: Commands run by tests/test_readme.py, which also checks the numbers they print.
ELSEWHERE = {
    "leidensweep run configs/fig2c.toml --workers 2": "fig2c_table",
    "leidensweep fit data/fig2c.nc -o out": "fig2c_table",
    "leidensweep solve --R 7e-3 --E 50e3 --model fem": "test_readme_finite_sphere_numbers",
}
#: A documented file name stands for the user's own data: the shipped synthetic files here.
INPUTS = {"my.csv": "synthetic_heights.csv", "heights.csv": "synthetic_heights.csv",
          "profiles.csv": "synthetic_profiles.csv"}
#: Sweeps that the commands read (data/<name>.nc), made by the configs of the same name.
NEEDS = {"data/crossover.nc": "crossover", "data/figS2.nc": "figS2", "data/fig2c.nc": "fig2c"}
#: `figures --data data` draws what it finds: two of the paper's sweeps.
NEEDS["data"] = ["crossover", "fig2c"]

ALL = commands()
CLI = [argv for _, argv in ALL if argv[0] == "leidensweep"]


def _slow(argv) -> bool:
    line = shlex.join(argv)
    return any(line.startswith(k) for k in SLOW)


def _elsewhere(argv) -> bool:
    return shlex.join(argv) in ELSEWHERE


@pytest.fixture(scope="module")
def shared_data(tmp_path_factory):
    """A data/ folder holding the shipped measurements; sweeps are added on demand."""
    d = tmp_path_factory.mktemp("docs") / "data"
    d.mkdir()
    for f in ("synthetic_heights.csv", "synthetic_profiles.csv"):
        shutil.copy(ROOT / "data" / f, d / f)
    return d


def _workdir(tmp_path, data: Path, argv) -> Path:
    """A scratch folder as a user's checkout looks to the command: configs/ and data/ (shared
    between commands, so a fit finds the sweep a run made), plus the inputs it names."""
    (tmp_path / "configs").symlink_to(ROOT / "configs")
    (tmp_path / "data").symlink_to(data)
    for a in argv:
        if a in INPUTS:
            shutil.copy(data / INPUTS[a], tmp_path / a)
        for name in ([NEEDS[a]] if isinstance(NEEDS.get(a), str) else NEEDS.get(a, [])):
            if not (data / f"{name}.nc").exists():
                assert main(["run", f"configs/{name}.toml", "-o", str(data / f"{name}.nc"), "--quiet"]) == 0
    return tmp_path


def _run(argv, tmp_path, data, monkeypatch, capsys, subst=None):
    args = [subst.get(a, a) if subst else a for a in argv[1:]]
    monkeypatch.chdir(_workdir(tmp_path, data, argv))
    tracked_before = _tracked_state()
    code = main(args)
    out = capsys.readouterr()
    assert code == 0, (shlex.join(argv), out.err[-2000:])
    if "--format" in args and args[args.index("--format") + 1] == "json":
        json.loads(out.out)  # pure JSON on stdout
    assert _tracked_state() == tracked_before, "a documented command changed a tracked file"
    return out


def _tracked_state() -> str:
    # `git status` of the checkout (absent in an sdist: then nothing to compare)
    try:
        return subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                              capture_output=True, text=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError):
        return ""


@pytest.mark.parametrize("argv", [pytest.param(a, id=shlex.join(a)[12:70],
                                               marks=[pytest.mark.slow] if _slow(a) else [])
                                  for a in CLI if not _elsewhere(a) and "--executor" not in a])
def test_documented_command_runs(argv, tmp_path, shared_data, monkeypatch, capsys):
    _run(argv, tmp_path, shared_data, monkeypatch, capsys)


@pytest.mark.slow
def test_documented_dask_command_runs(tmp_path, shared_data, monkeypatch, capsys):
    """The README's dask command, against a scheduler started here (the documented
    tcp://host:8786 stands for the user's)."""
    from dask.distributed import LocalCluster

    argv = next(a for a in CLI if "--executor" in a)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        _run(argv + ["-o", "fig2b.nc"], tmp_path, shared_data, monkeypatch, capsys,
             subst={"tcp://host:8786": cluster.scheduler_address})


def test_commands_run_elsewhere_are_run_there():
    src = (ROOT / "tests" / "test_readme.py").read_text()
    for line, name in ELSEWHERE.items():
        assert any(shlex.join(a) == line for a in CLI), f"no longer documented: {line}"
        assert re.search(rf"def {name}\(", src), name
        assert all(w in src for w in shlex.split(line)[1:3]), line


def test_documented_make_targets_exist():
    targets = {a[1] for _, a in ALL if a[0] == "make"}
    assert {"figures", "test", "example", "bench"} <= targets
    mk = (ROOT / "Makefile").read_text()
    for t in targets:
        assert re.search(rf"^{re.escape(t)}:", mk, re.M), f"make {t}: no such target"


#: Scripts that a test here runs (the others write tracked tables by design and are run by
#: `make bench`).
SCRIPT_TESTS = {"scripts/neck_prefactors.py": "test_neck_prefactor_script_gives_the_cylinder_doc_numbers",
                "scripts/synthetic_measurements.py": "test_synthetic_measurements_are_the_shipped_files"}


def test_documented_scripts_are_run():
    """Each `python scripts/...` command is run by `make bench` or by a test here, and each
    flag it names is one the script reads."""
    bench = re.search(r"^bench:.*?(?=^\S|\Z)", (ROOT / "Makefile").read_text(), re.M | re.S).group(0)
    here = Path(__file__).read_text()
    for _, argv in ALL:
        if argv[0] != "python":
            continue
        script = ROOT / argv[1]
        assert script.is_file(), argv[1]
        assert (f"python {argv[1]}" in bench or f"def {SCRIPT_TESTS.get(argv[1], '?')}(" in here), \
            f"{argv[1]} is run neither by make bench nor by a test"
        for flag in argv[2:]:
            assert flag in script.read_text(), (argv[1], flag)


def _script(*args, cwd=ROOT) -> str:
    import sys

    r = subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


def test_neck_prefactor_script_gives_the_cylinder_doc_numbers():
    """docs/cylinder.md quotes the non-dimensional neck exponents and prefactors that
    `python scripts/neck_prefactors.py --cylinder` prints, each to half its last printed digit
    plus the fit's standard error (a rounding boundary is no change of the result)."""
    out = _script("scripts/neck_prefactors.py", "--cylinder")
    doc = (ROOT / "docs" / "cylinder.md").read_text()
    num = r"([\d.]+)(?: \+- ([\d.]+))?"
    h = re.search(rf"h_neck\s+theory [\d.]+ \| line {num} .*? with correction {num} .*?C \(exponent fixed\) = {num}", out)
    p = re.search(rf"p_neck\s+theory [\d.]+ \| line [\d.]+ .*? with correction {num} .*?C \(exponent fixed\) = {num}", out)
    assert h and p, out
    quoted = re.search(r"height: line ([\d.]+), with the correction term ([\d.]+) .*?pressure: with the correction"
                       r" term ([\d.]+) .*?h_neck = ([\d.]+) Lam\^\(9/32\), P = ([\d.]+) Lam\^\(3/32\)", doc, re.S)
    assert quoted, "docs/cylinder.md no longer quotes the neck exponents"
    computed = [h.group(1, 2), h.group(3, 4), p.group(1, 2), h.group(5, 6), p.group(3, 4)]
    for text, (value, err) in zip(quoted.groups(), computed):
        digits = len(text.split(".")[1])
        assert abs(float(text) - float(value)) <= 0.5 * 10.0 ** -digits + float(err or 0), (text, value, err)


@pytest.mark.slow  # 45 s: 30 finite-sphere solves
def test_synthetic_measurements_are_the_shipped_files(tmp_path):
    """The shipped data/synthetic_*.csv are what the script writes (its noise has a fixed
    seed), to 1 % of that noise: the model may have moved by less since they were made."""
    import numpy as np
    import pandas as pd

    _script("scripts/synthetic_measurements.py", "-o", str(tmp_path))
    for name, sigma in (("synthetic_heights.csv", 0.1), ("synthetic_profiles.csv", 0.3)):
        new, old = (pd.read_csv(d / name, comment="#") for d in (tmp_path, ROOT / "data"))
        assert list(new.columns) == list(old.columns) and len(new) == len(old)
        num = [c for c in new.columns if c != "sphere"]
        assert np.max(np.abs(new[num].to_numpy() - old[num].to_numpy())) < 0.01 * sigma, name


def test_docs_quote_the_shipped_slopes():
    docs_tables = runpy.run_path(str(ROOT / "scripts" / "docs_tables.py"))
    assert docs_tables["main"](["--check"]) == 0


def test_readme_exponents_are_the_shipped_results():
    """Every 'a +- s' the README's quick start quotes is a row of results/*_fit.json, to the
    printed digits (the paper's own numbers excepted)."""
    text = (ROOT / "README.md").read_text()
    quick = text[text.index("## Quick start"):text.index("## Use")]
    rows = [r for f in sorted((ROOT / "results").glob("*_fit.json")) for r in json.loads(f.read_text())
            if r.get("exponent") is not None]
    sentences = re.split(r"(?<=[.;])\s+(?=[A-Z(])", quick)
    pairs = [(m, s) for s in sentences for m in re.finditer(r"(-?\d+\.\d+) \+- (\d+\.\d+)", s)]
    assert len(pairs) >= 5
    for m, sentence in pairs:
        if "paper" in sentence.lower():
            continue
        a, s = m.group(1), m.group(2)
        da, ds = len(a.split(".")[1]), len(s.split(".")[1])
        hit = [r for r in rows if abs(r["exponent"] - float(a)) <= 0.51 * 10.0**-da
               and abs(r["stderr"] - float(s)) <= 0.51 * 10.0**-ds]
        assert hit, f"README quotes {a} +- {s}, which no shipped fit gives"


def test_readme_times_are_the_measured_table():
    """The README's times are the table scripts/readme_times.py measured (docs/times.md),
    and each timed command is one the README documents."""
    readme_times = runpy.run_path(str(ROOT / "scripts" / "readme_times.py"))
    begin, end = readme_times["BEGIN"], readme_times["END"]
    text = (ROOT / "README.md").read_text()
    block = text[text.index(begin) + len(begin) + 1:text.index(end)]
    measured = (ROOT / "docs" / "times.md").read_text()
    assert block.strip() and block in measured
    timed = re.findall(r"^\| [^|]+ \| `([^`]+)` \| (\d+(?:\.\d+)? s|\d+ min \d+ s) \|", block, re.M)
    # every command the script times; `make test` and `make figures` too unless the table says
    # it was a commands-only run (--skip-make; the table is always of an earlier commit)
    made = {"make test", "make figures"} if "commands only" not in block else set()
    assert {c for c, _ in timed} == made | {c for _, c in readme_times["COMMANDS"]}
    documented = {shlex.join(a) for _, a in ALL}
    for cmd, _ in timed:
        bare = re.sub(r" -o \S+$", "", cmd)
        assert bare in documented or cmd in documented, f"timed but not documented: {cmd}"
