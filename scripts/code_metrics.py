"""Structural counts of the package (the model-registry refactor's yardsticks).

    python scripts/code_metrics.py [--json]

Counts, by reading the source with :mod:`ast` (nothing is imported):

* model-name comparisons outside the registry (`leidensweep/models/registry.py`): a string
  literal naming a model in a comparison (``==``, ``!=``, ``in``, ``not in``, also inside a
  tuple/list/set), a dict literal keyed by model names (dispatch), and ``partition(":")`` /
  ``split(":")`` calls (the old "rung:preset" strings parsed back);
* function-local imports of the package's own modules (lazy imports of heavy optional
  libraries are listed separately: they are fine);
* imports that go upward in the layer table of the README (:data:`LAYERS`);
* the longest functions, and the length of ``cli.py``.

The layer table is also what ``tests/test_layers.py`` enforces.
"""

from __future__ import annotations

import ast
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "leidensweep"

MODEL_NAMES = {"rigid", "hertz", "halfspace", "auto", "fem"}
REGISTRY_FILES = {"models/registry.py"}

#: The README's layer table, lowest first: a module may import only from its own layer or
#: the ones before it (module paths relative to the package, '*' a whole subpackage).
LAYERS = [
    ("parameters", ["__init__", "errors", "scales", "regimes"]),
    ("caches", ["cache"]),
    ("operators and closed forms", ["kernels", "solution", "laws/*"]),
    ("geometries", ["geometry"]),
    ("numerics", ["mesh", "settings", "threads"]),
    ("the film problem", ["film"]),
    ("models", ["validity", "models/*"]),
    ("scene and API", ["scene", "api"]),
    ("execution and storage", ["config", "executors", "store", "sweep", "measurements"]),
    ("analysis and output", ["fit", "power", "infer", "figures", "reports"]),
    ("command line", ["cli"]),
]


def module_name(path: Path) -> str:
    rel = path.relative_to(PKG).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    return "/".join(parts)


def layer_of(mod: str) -> int | None:
    for i, (_, mods) in enumerate(LAYERS):
        for m in mods:
            if m == mod or (m.endswith("/*") and (mod == m[:-2] or mod.startswith(m[:-1]))):
                return i
    return None


def _files():
    return sorted(p for p in PKG.rglob("*.py"))


def _rel(p: Path) -> str:
    return p.relative_to(PKG).as_posix()


def _is_model_literal(node) -> bool:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value in MODEL_NAMES or node.value.split(":")[0] in MODEL_NAMES and ":" in node.value
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return any(_is_model_literal(e) for e in node.elts)
    return False


def _names_a_regime(node) -> bool:
    name = node.id if isinstance(node, ast.Name) else node.attr if isinstance(node, ast.Attribute) else ""
    return "regime" in name


def model_comparisons() -> list[str]:
    hits = []
    for p in _files():
        if _rel(p) in REGISTRY_FILES:
            continue
        tree = ast.parse(p.read_text())
        regime_dicts = {id(n.value) for n in ast.walk(tree) if isinstance(n, ast.Assign)
                        and any(_names_a_regime(t) or "REGIME" in getattr(t, "id", "") for t in n.targets)}
        for node in ast.walk(tree):
            where = f"{_rel(p)}:{getattr(node, 'lineno', 0)}"
            if id(node) in regime_dicts:
                continue  # a table of fit regimes ("hertz", "rigid"), not of models
            if isinstance(node, ast.Compare):
                ops = [node.left, *node.comparators]
                if any(_names_a_regime(x) for x in ops):
                    continue  # "hertz" / "rigid" as a fit regime, not a model
                if any(_is_model_literal(x) for x in ops):
                    hits.append(where)
            elif isinstance(node, ast.Dict):
                if sum(1 for k in node.keys if isinstance(k, ast.Constant) and _is_model_literal(k)) >= 2:
                    hits.append(where + " (dict dispatch)")
            elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
                if node.func.attr in ("partition", "split") and node.args and \
                        isinstance(node.args[0], ast.Constant) and node.args[0].value == ":":
                    hits.append(where + f" ({node.func.attr}(':'))")
    return hits


def _own_target(p: Path, node) -> str | None:
    """The package module an import statement names (None for outside libraries)."""
    if isinstance(node, ast.ImportFrom):
        if node.level:
            base = p.relative_to(PKG).parent.parts
            base = list(base[: len(base) - node.level + 1])
            return "/".join(base + (node.module.split(".") if node.module else [])) or "__init__"
        if node.module and node.module.split(".")[0] == "leidensweep":
            return "/".join(node.module.split(".")[1:]) or "__init__"
        return None
    if isinstance(node, ast.Import):
        for a in node.names:
            if a.name.split(".")[0] == "leidensweep":
                return "/".join(a.name.split(".")[1:]) or "__init__"
    return None


def _targets(p: Path, node) -> list[str]:
    t = _own_target(p, node)
    if t is None:
        return []
    out = [t]
    if isinstance(node, ast.ImportFrom):  # `from . import scales` names a module too
        out += [f"{t}/{a.name}" if t != "__init__" else a.name for a in node.names]
    mods = {module_name(q) for q in _files()}
    return [x for x in out if x in mods]


def local_imports() -> tuple[list[str], list[str]]:
    """(own-package imports inside functions, outside-library imports inside functions)."""
    own, lazy = [], []
    for p in _files():
        tree = ast.parse(p.read_text())
        for fn in ast.walk(tree):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                if isinstance(node, (ast.Import, ast.ImportFrom)):
                    where = f"{_rel(p)}:{node.lineno}"
                    if _own_target(p, node) is not None:
                        own.append(where)
                    else:
                        name = node.module if isinstance(node, ast.ImportFrom) else node.names[0].name
                        lazy.append(f"{where} {name}")
    return own, lazy


def upward_imports() -> list[str]:
    """Imports (anywhere in a module) of a module in a later layer of LAYERS."""
    out = []
    for p in _files():
        me = module_name(p)
        lm = layer_of(me)
        for node in ast.walk(ast.parse(p.read_text())):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            for t in _targets(p, node):
                lt = layer_of(t)
                if t == me or me == "__init__":
                    continue
                if lm is None or lt is None:
                    out.append(f"{_rel(p)}:{node.lineno} {me} -> {t} (not in the layer table)")
                elif lt > lm:
                    out.append(f"{_rel(p)}:{node.lineno} {me} ({LAYERS[lm][0]}) -> {t} ({LAYERS[lt][0]})")
    return sorted(set(out))


def longest_functions(n: int = 10) -> list[tuple[int, str]]:
    rows = []
    for p in _files():
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                rows.append((node.end_lineno - node.lineno + 1, f"{_rel(p)}:{node.lineno} {node.name}"))
    return sorted(rows, reverse=True)[:n]


def metrics() -> dict:
    own, lazy = local_imports()
    return {
        "model_name_comparisons": model_comparisons(),
        "function_local_own_imports": own,
        "function_local_library_imports": lazy,
        "upward_imports": upward_imports(),
        "longest_functions": longest_functions(),
        "cli_lines": len((PKG / "cli.py").read_text().splitlines()),
    }


def main() -> None:
    m = metrics()
    if "--json" in sys.argv:
        print(json.dumps(m, indent=1))
        return
    for k in ("model_name_comparisons", "function_local_own_imports", "upward_imports"):
        print(f"{k}: {len(m[k])}")
        for x in m[k]:
            print(f"    {x}")
    print(f"function_local_library_imports (lazy heavy libraries, fine): {len(m['function_local_library_imports'])}")
    print("longest functions:")
    for n, name in m["longest_functions"]:
        print(f"    {n:4d}  {name}")
    print(f"cli.py lines: {m['cli_lines']}")


if __name__ == "__main__":
    main()
