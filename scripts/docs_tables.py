"""The exponent tables that docs/ quote, generated from the shipped fits (results/*_fit.json).

`make figures` runs this after the fits, so a doc never quotes a slope the results no longer
give; `python scripts/docs_tables.py --check` (tests/test_docs.py) fails when a block differs.
A block in a Markdown file is

    <!-- slopes results/crossover_fit.json h_center:hertz h_neck:hertz -->
    (the generated table)
    <!-- /slopes -->

naming the fit file and the (quantity:regime) rows, in the table's order.  docs/neohookean.md's
measured tables are blocks of the same kind, `<!-- map|mesh|cost|plates|pareto: written from FILE.json -->`
(scripts/neohookean_map.py, scripts/bench_neohookean.py, scripts/neohookean_pareto.py write the
files; the pareto table is that script's own).
"""

from __future__ import annotations

import argparse
import json
import re
import runpy
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "docs" / "fitting.md", ROOT / "docs" / "cylinder.md", ROOT / "docs" / "neohookean.md"]
NH_BLOCK = re.compile(r"(<!-- (map|mesh|cost|plates|pareto): written from (\S+) -->\n)(.*?)(<!-- /\2 -->)", re.S)
BLOCK = re.compile(r"(<!-- slopes (\S+)((?: [\w:]+)+) -->\n)(.*?)(<!-- /slopes -->)", re.S)
LABELS = {"h_center": "contact h(0)", "h_center_m": "contact h(0) [m]", "h_neck": "neck height",
          "h_neck_m": "neck height [m]", "neck_offset": "neck offset", "p_neck": "neck pressure"}


def _pm(row, digits=5) -> str:
    if row is None or row.get("exponent") is None:
        return ""
    return f"{row['exponent']:.{digits}f} +- {row['stderr']:.{digits}f}"


def table(fit_json: Path, wanted: list[str]) -> str:
    """The Markdown table of the straight-line, corrected and extrapolated exponents of the
    named (quantity:regime) rows of one fit file."""
    rows = json.loads(Path(fit_json).read_text())
    by = {(r["quantity"], r["regime"], r["fit"]): r for r in rows}
    out = ["| law | axis, window | straight line | with correction | limit (compare) | theory |",
           "|---|---|---|---|---|---|"]
    for item in wanted:
        q, regime = item.split(":") if ":" in item else (item, "hertz")
        line, corr, lim = (by.get((q, regime, f)) for f in ("line", "corrected", "asymptotic"))
        ref = line or lim
        if ref is None:
            raise SystemExit(f"{fit_json}: no {q} row in the {regime} regime")
        axis = "lambda" if ref["axis"] == "lam" else ref["axis"]
        limit = _pm(lim)
        if limit:
            limit += f" ({lim['deviation_sigma']:+.1f} sigma)"
        out.append(f"| {LABELS.get(q, q)}, {regime} | {axis} {ref['window']} | {_pm(line)} | {_pm(corr)} | {limit}"
                   f" | {ref['theory']:.5f} |")
    return "\n".join(out) + "\n"


def _pct(v) -> str:
    return f"{100 * v:+.2f} %"


def nh_table(kind: str, data: dict) -> str:
    """docs/neohookean.md's tables: the finite-strain map, the mesh study, the cost table, the
    plate compression and the presets' speed and accuracy."""
    if kind == "pareto":
        return runpy.run_path(str(ROOT / "scripts" / "neohookean_pareto.py"))["table"](data["rows"]) + "\n"
    if kind == "map":
        out = ["| nu | lambda | l_H/R | h_center | h_neck | principal stretches | solve |", "|---|---|---|---|---|---|---|"]
        for r in data["rows"]:
            out.append(f"| {r['nu']:g} | {r['lam']:g} | {r['lH_over_R']:g} | {_pct(r['effect_h_center'])} |"
                       f" {_pct(r['effect_h_neck'])} | {r['min_stretch']:.3f}..{r['max_stretch']:.3f} |"
                       f" {r['seconds']:.0f} s |")
        return "\n".join(out) + f"\n\n(FE mesh: the default preset; {data['wall_time_s']:.0f} s in all.)\n"
    if kind == "mesh":
        out = ["| l_H/R | elements per contact radius | FE dofs | h_center | h_neck | solve |", "|---|---|---|---|---|---|"]
        for st in data["mesh"]:
            for m in st["meshes"]:
                out.append(f"| {st['lH_over_R']:g} | {m['n_contact']:g} | {m['fe_dofs']} | {m['h_center']:.7f} |"
                           f" {m['h_neck']:.7f} | {m['seconds']:.0f} s |")
        out.append("")
        for st in data["mesh"]:
            for q in ("h_center", "h_neck"):
                hs = [m[q] for m in st["meshes"]]
                d12, d23 = hs[0] - hs[1], hs[1] - hs[2]
                o = st[q]["order"]
                ordtxt = (f"observed order {o:.2f}, extrapolated {st[q]['extrapolated']:.7f}, finest mesh"
                          f" {st[q]['finest_error']:.1e} from it" if o == o else
                          "the changes alternate in sign (no order)")
                out.append(f"- l_H/R = {st['lH_over_R']:g}, {q}: changes {d12 / hs[2]:+.1e} and {d23 / hs[2]:+.1e}"
                           f" (relative; the two coarser meshes {abs(hs[0] / hs[2] - 1):.1e} and"
                           f" {abs(hs[1] / hs[2] - 1):.1e} from the finest); {ordtxt}.")
        return "\n".join(out) + "\n"
    if kind == "plates":
        out = ["| plate travel delta/R | a/R (extended Hertz) | elements per contact radius | F / F_Hertz |"
               " F / F_extended Hertz | solve |", "|---|---|---|---|---|---|"]
        for r in data["plates"]:
            out.append(f"| {r['delta']:g} | {r['a_extended_hertz']:.3f} | {r['n_contact']:g} |"
                       f" {r['force'] / r['hertz']:.4f} | {r['force'] / r['extended_hertz']:.4f} |"
                       f" {r['seconds']:.0f} s |")
        return "\n".join(out) + "\n"
    out = ["| l_H/R | model | cold solve | Newton iterations | h_center |", "|---|---|---|---|---|"]
    for row in data["cost"]:
        for name in ("neohookean", "fem_reference", "fem", "halfspace"):
            r = row.get(name)
            if r is None:
                continue
            its = (f"{r['outer_passes']} coupling passes ({r['continuation_steps']} l_H/R steps),"
                   f" {r['neohookean_iterations']} FE" if "outer_passes" in r else f"{r['iterations']} film")
            t = f"{r['seconds']:.2f} s"
            if name == "neohookean" and "neohookean_over_fem" in row:
                t += f" ({row['neohookean_over_fem']:.1f}x fem, median of the pairs)"
            out.append(f"| {row['lH_over_R']:g} | {name.replace('_', ' ')} | {t} | {its} |"
                       f" {r['h_center']:.6f} |")
    return "\n".join(out) + "\n"


def sync(path: Path, check: bool) -> bool:
    """Regenerate the blocks of one doc; with check, only say whether they are current."""
    text = path.read_text()

    def render(m):
        return m.group(1) + table(ROOT / m.group(2), m.group(3).split()) + m.group(5)

    def render_nh(m):
        return m.group(1) + nh_table(m.group(2), json.loads((ROOT / m.group(3)).read_text())) + m.group(5)

    new = NH_BLOCK.sub(render_nh, BLOCK.sub(render, text))
    if new != text and not check:
        path.write_text(new)
    return new == text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="fail if a doc differs from the results")
    args = ap.parse_args(argv)
    stale = [p for p in DOCS if not sync(p, args.check)]
    for p in stale:
        print(f"{p.relative_to(ROOT)}: " + ("quotes slopes the results do not give (run make figures)"
                                             if args.check else "slope tables regenerated"), file=sys.stderr)
    return 1 if (stale and args.check) else 0


if __name__ == "__main__":
    sys.exit(main())
