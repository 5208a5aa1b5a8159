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
    """The README's two commands, as typed but for --no-figure (the fit's figure is drawn and
    checked by tests/test_figures.py), in a scratch folder (tests/test_docs.py runs the
    README's other commands)."""
    tmp = tmp_path_factory.mktemp("fig2c")
    (tmp / "configs").symlink_to(ROOT / "configs")
    here = os.getcwd()
    os.chdir(tmp)
    try:
        assert main(["run", "configs/fig2c.toml", "--workers", "2"]) == 0
        assert main(["fit", "data/fig2c.nc", "-o", "out", "--no-figure"]) == 0
    finally:
        os.chdir(here)
    return (tmp / "out" / "fig2c_fit.md").read_text()


def _cells(table: str):
    return [[c.strip() for c in ln.strip("|").split("|")] for ln in table.splitlines() if ln.startswith("| ")]


def test_shipped_fit_table_is_what_the_code_computes(fig2c_table):
    shipped = _cells((ROOT / "results" / "fig2c_fit.md").read_text())
    got = _cells(fig2c_table)
    assert len(got) == len(shipped)
    header = shipped[0]
    assert got[0] == header
    for row_s, row_g in zip(shipped[1:], got[1:]):
        for col, a, b in zip(header, row_s, row_g):
            assert _agree(col, a, b, _row_stderr(header, row_s)), (col, a, b, row_s, row_g)


_NUM = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")
#: An error estimate carries one or two significant digits; a relative change of 1e-3 of it
#: is round-off of an ill-conditioned statistic (BLAS kernels, library versions), not a result.
ERROR_REL = 1e-3
#: A value carries its standard error: it may move by this fraction of it (and by one unit of
#: its last printed digit) before the result has changed.
VALUE_OF_STDERR = 1e-3
#: Numbers inside notes (fitted weights, mesh differences) are diagnostics: 1 % relative.
NOTE_REL = 1e-2


def _unit(text: str) -> float:
    """One unit of the last printed digit of a number as printed."""
    mant = text.lower().split("e")[0]
    dec = len(mant.split(".")[1]) if "." in mant else 0
    exp = int(text.lower().split("e")[1]) if "e" in text.lower() else 0
    return 10.0 ** (exp - dec)


def _row_stderr(header, row) -> float:
    try:
        return float(row[header.index("std. err.")])
    except (ValueError, IndexError):
        return 0.0


def _close(a: str, b: str, tol: float) -> bool:
    return abs(float(a) - float(b)) <= 1.01 * _unit(a) + tol


def _agree(col: str, a: str, b: str, stderr: float) -> bool:
    """Equal text, and numbers equal within what each carries (see the constants above)."""
    if a == b:
        return True
    na, nb = _NUM.findall(a), _NUM.findall(b)
    if _NUM.sub("#", a) != _NUM.sub("#", b) or len(na) != len(nb) or not na:
        return False
    if col in ("std. err.", "stat. err.", "sys. err."):
        return all(_close(x, y, ERROR_REL * abs(float(x))) for x, y in zip(na, nb))
    if col == "prefactor C":  # "C +- dC": C carries dC
        (c, dc), (c2, dc2) = na, nb
        return _close(c, c2, VALUE_OF_STDERR * float(dc)) and _close(dc, dc2, ERROR_REL * float(dc))
    if col in ("exponent", "bias", "theory", "dev. [sigma]"):
        tol = VALUE_OF_STDERR * stderr * (1.0 if col != "dev. [sigma]" else 1.0 / max(stderr, 1e-300))
        return all(_close(x, y, tol) for x, y in zip(na, nb))
    return all(_close(x, y, NOTE_REL * abs(float(x))) for x, y in zip(na, nb))


def test_the_table_comparison_is_tied_to_each_number():
    """The rule above, on cells it must accept and reject."""
    assert _agree("std. err.", "0.32378", "0.32376", 0.32378)          # 6e-5 relative: round-off
    assert not _agree("std. err.", "0.32378", "0.32000", 0.32378)      # 1 % of an error: changed
    assert _agree("exponent", "-0.40519", "-0.40530", 0.32378)         # 1e-4 of a 0.32 error
    assert not _agree("exponent", "0.58037", "0.58040", 0.00056)       # 3e-5 of a 5.6e-4 error: changed
    assert _agree("prefactor C", "0.0004571 +- 1e-06", "0.0004571 +- 1e-06", 0)
    assert not _agree("fit", "line", "corrected", 0)
    assert not _agree("note", "w = 1.3 fitted", "w = 1.5 fitted", 0)


def test_readme_exponent_table_matches_the_fit(fig2c_table):
    """Each README row is a row of the fit (same window and count), its exponent and error
    equal within what they carry (the rule of _agree: a printed digit is not compared)."""
    rows = re.findall(r"^\| (h_\w+) \| (Hertzian|rigid) \| (line|corrected|asymptotic)[^|]*\| ([\d.e+-]+\.\.[\d.e+-]+) \|"
                      r" (\d+) \| (-?[\d.]+) \| ([\d.]+) \|", README, re.M)
    assert len(rows) >= 3
    got = {tuple(c[:6]): c for c in _cells(fig2c_table)}
    for q, regime, fit, window, n, exponent, stderr in rows:
        regime = "hertz" if regime == "Hertzian" else "rigid"
        row = got.get((q, "R", regime, fit, window, n))
        assert row is not None, (q, regime, fit, window, n)
        assert _agree("exponent", exponent, row[6], float(stderr)), (exponent, row)
        assert _agree("std. err.", stderr, row[7], float(stderr)), (stderr, row)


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
