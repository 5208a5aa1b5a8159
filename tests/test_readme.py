"""The README's numbers and the shipped results/ are regression tests: regenerated here from
the same commands, they must print the same digits (the way scikit-fem runs its docs)."""

import os
import re
from pathlib import Path

import pytest

from leidensweep.cli import main

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def _example_command() -> list[str]:
    """The arguments of `make example`, read from the Makefile."""
    mk = (ROOT / "Makefile").read_text()
    line = re.search(r"^example:.*\n\t\$\(LS\) (.+)$", mk, re.M).group(1)
    return line.split()


def test_make_example_prints_the_readme_numbers(capsys):
    assert main(_example_command()) == 0
    out = capsys.readouterr().out
    m = re.search(r"contact height ([\d.]+) um, neck height ([\d.]+) um", out)
    lam = float(re.search(r"lambda = ([\d.e+-]+):", out).group(1))
    claim = re.search(r"contact height\s+([\d.]+) um, neck ([\d.]+) um, lambda = ([\d.e+-]+)\.", README)
    assert claim, "the README's worked example sentence moved"
    assert f"{float(m.group(1)):.1f}" == claim.group(1)
    assert f"{float(m.group(2)):.1f}" == claim.group(2)
    assert float(f"{lam:.3g}") == float(claim.group(3))


@pytest.fixture(scope="module")
def fig2c_table(tmp_path_factory):
    """The README's two commands, as typed, in a scratch folder (tests/test_docs.py runs the
    README's other commands)."""
    tmp = tmp_path_factory.mktemp("fig2c")
    (tmp / "configs").symlink_to(ROOT / "configs")
    here = os.getcwd()
    os.chdir(tmp)
    try:
        assert main(["run", "configs/fig2c.toml", "--workers", "2"]) == 0
        assert main(["fit", "data/fig2c.nc", "-o", "out"]) == 0
    finally:
        os.chdir(here)
    return (tmp / "out" / "fig2c_fit.md").read_text()


def _cells(table: str):
    return [[c.strip() for c in ln.strip("|").split("|")] for ln in table.splitlines() if ln.startswith("| ")]


def _same_to_printed_digits(a: str, b: str) -> bool:
    """Equal, or numbers within one unit of their last printed digit (round-off of the
    BLAS kernel can move the last digit of an ill-conditioned fit, nothing more)."""
    if a == b:
        return True
    try:
        x, y = float(a.split()[0]), float(b.split()[0])
    except ValueError:
        return False
    dec = len(a.split()[0].split(".")[1]) if "." in a.split()[0] else 0
    return abs(x - y) <= 1.01 * 10.0**-dec


def test_shipped_fit_table_is_what_the_code_computes(fig2c_table):
    shipped = _cells((ROOT / "results" / "fig2c_fit.md").read_text())
    got = _cells(fig2c_table)
    assert len(got) == len(shipped)
    for row_s, row_g in zip(shipped, got):
        assert all(_same_to_printed_digits(a, b) for a, b in zip(row_s, row_g)), (row_s, row_g)


def test_readme_exponent_table_matches_the_fit(fig2c_table):
    rows = re.findall(r"^\| (h_\w+) \| (Hertzian|rigid) \| (line|corrected|asymptotic)[^|]*\| ([\d.e+-]+\.\.[\d.e+-]+) \|"
                      r" (\d+) \| (-?[\d.]+) \| ([\d.]+) \|", README, re.M)
    assert len(rows) >= 3
    for q, regime, fit, window, n, exponent, stderr in rows:
        regime = "hertz" if regime == "Hertzian" else "rigid"
        line = f"| {q} | R | {regime} | {fit} | {window} | {n} | {exponent} | {stderr} |"
        assert line in fig2c_table, line


def test_infer_worked_example_halfspace_row():
    """docs/infer.md's half-space row of the worked example, regenerated from the shipped
    synthetic data (the finite-sphere rows take a minute each: make test-all runs them
    through tests/test_infer.py instead)."""
    import json

    from leidensweep.infer import infer
    from leidensweep.measurements import read

    res = infer(read(ROOT / "data" / "synthetic_heights.csv"), ["E", "delta_T"], model="halfspace")
    e, t = res.parameters["E"], res.parameters["delta_T"]
    row = (f"| {e.value / 1e3:.1f} +- {e.stderr / 1e3:.1f} | {t.value:.1f} +- {t.stderr:.1f} |"
           f" {res.correlation['E']['delta_T']:+.4f} | {res.chi2:.1f} / {res.dof} |")
    doc = (ROOT / "docs" / "infer.md").read_text()
    assert row in doc, row
    json.dumps(res.asdict())  # serialisable as the CLI writes it


def _worked(model_args, capsys):
    assert main(["solve", "--R", "7e-3", "--E", "50e3", *model_args]) == 0
    m = re.search(r"contact height ([\d.]+) um, neck height ([\d.]+) um", capsys.readouterr().out)
    return f"{float(m.group(1)):.3f} / {float(m.group(2)):.3f} um"


def test_readme_finite_sphere_numbers(capsys):
    claim = re.search(r"finite sphere gives ([\d.]+ / [\d.]+ um)", README)
    assert claim and _worked(["--model", "fem"], capsys) == claim.group(1)


@pytest.mark.slow  # 40 s: the deformed-surface solve
def test_readme_deformed_surface_numbers(capsys):
    claim = re.search(r"deformed surface, as the paper's FE model has it, it\s+gives ([\d.]+ / [\d.]+ um)", README)
    assert claim and _worked(["--model", "fem", "--preset", "deformed"], capsys) == claim.group(1)
