"""Structural counts of the package (the layering's yardsticks, enforced by tests/test_layers.py).

    python scripts/code_metrics.py [--json]

Counts, by reading the source with :mod:`ast` (nothing is imported):

* model-name comparisons outside the registry (`leidensweep/models/registry.py` and its
  interface `models/base.py`): a string literal naming a model or a solver method (the names
  are read from the registry's model classes, ``name = "..."``, and from settings.METHODS),
  or a module constant holding one, in a comparison (``==``, ``!=``, ``in``, ``not in``, also
  inside a tuple/list/set), a dict literal keyed by model names (dispatch), and
  ``partition(":")`` / ``split(":")`` calls (the "rung:preset" labels parsed back);
* function-local imports of the package's own modules (lazy imports of heavy optional
  libraries are listed separately: they are fine);
* imports that go upward in the layer table of the README (:data:`LAYERS`), or, inside a
  layer, to a module listed after the importer;
* the longest functions (nested functions counted inside their parent), the longest modules,
  and the length of ``cli.py``.

Limits: :data:`MAX_FUNCTION_LINES`, :data:`MAX_MODULE_LINES`, :data:`MAX_CLI_LINES`.
"""

from __future__ import annotations

import ast
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "leidensweep"

REGISTRY_FILES = {"models/registry.py", "models/base.py"}
MAX_FUNCTION_LINES = 60
MAX_MODULE_LINES = 600
MAX_CLI_LINES = 350


def _class_names(path: Path) -> set[str]:
    """The ``name = "..."`` class attributes of a module (the models it defines)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ClassDef):
            for st in node.body:
                if (isinstance(st, ast.Assign) and any(getattr(t, "id", "") == "name" for t in st.targets)
                        and isinstance(st.value, ast.Constant) and isinstance(st.value.value, str)):
                    out.add(st.value.value)
    return out


def _methods() -> set[str]:
    """The values of settings.Method (the solver methods, an Enum of strings)."""
    for node in ast.walk(ast.parse((PKG / "settings.py").read_text())):
        if isinstance(node, ast.ClassDef) and node.name == "Method":
            return {st.value.value for st in node.body if isinstance(st, ast.Assign)
                    and isinstance(st.value, ast.Constant) and isinstance(st.value.value, str)}
    return set()


#: every model name of the registry and every solver method
MODEL_NAMES = (_class_names(PKG / "models" / "rungs.py") | _class_names(PKG / "models" / "registry.py")
               | _methods())

#: The README's layer table, lowest first: a module may import only from its own layer or
#: the ones before it (module paths relative to the package, '*' a whole subpackage).
LAYERS = [
    ("parameters", ["__init__", "errors", "regimes", "scales"]),
    ("caches", ["cache"]),
    ("operators and closed forms", ["kernels", "solution", "laws/*"]),
    ("geometries", ["geometry", "validity"]),
    ("numerics", ["threads", "mesh", "settings"]),
    ("solid", ["solid/__init__", "solid/material", "solid/meshes", "solid/sparse", "solid/linear", "solid/newton",
               "solid/neohookean", "solid/contact", "solid/modes"]),
    ("the film problem", ["film", "picard", "halfspace"]),
    ("coupling", ["coupling/__init__", "coupling/surface", "coupling/condensed", "coupling/compliance",
                  "coupling/modal", "coupling/steady", "coupling/tangent"]),
    ("dynamics", ["dynamics/__init__", "dynamics/scene", "dynamics/system", "dynamics/elastic",
                  "dynamics/integrator", "dynamics/bounces", "dynamics/modes", "dynamics/run"]),
    ("models", ["models/__init__", "models/auto", "models/base", "models/rungs", "models/registry"]),
    ("scene and API", ["scene", "api"]),
    ("execution and storage", ["config", "executors", "store", "checkpoints", "measurements", "sweep"]),
    ("analysis and output", ["plotting", "fit", "figures", "fit_figures", "drop_figures", "ringing_figures", "power", "likelihood",
                             "lambda_table", "infer",
                             "reports"]),
    ("command line", ["cli"]),
]


def module_name(path: Path) -> str:
    """The module's path relative to the package without .py ('solid/__init__' for a
    subpackage's __init__, '__init__' for the package's)."""
    return path.relative_to(PKG).with_suffix("").as_posix()


def layer_of(mod: str) -> int | None:
    pos = position_of(mod)
    return None if pos is None else pos[0]


def position_of(mod: str) -> tuple[int, int] | None:
    """(layer, place in the layer) of a module; a '*' entry gives its modules one place."""
    for i, (_, mods) in enumerate(LAYERS):
        for j, m in enumerate(mods):
            if m == mod or (m.endswith("/*") and (mod == m[:-2] or mod.startswith(m[:-1]))):
                return i, j
    return None


def _files():
    return sorted(p for p in PKG.rglob("*.py"))


def _rel(p: Path) -> str:
    return p.relative_to(PKG).as_posix()


def _is_model_literal(node, constants=frozenset()) -> bool:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value in MODEL_NAMES or node.value.split(":")[0] in MODEL_NAMES and ":" in node.value
    if isinstance(node, ast.Name) and node.id in constants:
        return True   # a module constant that holds a model name
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return any(_is_model_literal(e, constants) for e in node.elts)
    return False


def _model_constants(tree) -> frozenset:
    """Module-level names bound to a model-name string (NAME = "halfspace")."""
    out = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and _is_model_literal(node.value) and isinstance(node.value, ast.Constant):
            out |= {t.id for t in node.targets if isinstance(t, ast.Name)}
    return frozenset(out)


def _names_a_regime(node) -> bool:
    name = node.id if isinstance(node, ast.Name) else node.attr if isinstance(node, ast.Attribute) else ""
    return "regime" in name


def model_comparisons() -> list[str]:
    hits = []
    for p in _files():
        if _rel(p) in REGISTRY_FILES:
            continue
        tree = ast.parse(p.read_text())
        consts = _model_constants(tree)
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
                if any(_is_model_literal(x, consts) for x in ops):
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
    """Imports (anywhere in a module) of a module in a later layer of LAYERS, or listed after
    the importer in its own layer (a package's __init__ may import its own modules)."""
    out = []
    for p in _files():
        me = module_name(p)
        pm = position_of(me)
        for node in ast.walk(ast.parse(p.read_text())):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            for t in _targets(p, node):
                pt = position_of(t)
                if t == me or me == "__init__" or (me.endswith("/__init__") and t.startswith(me[:-8])):
                    continue
                if pm is None or pt is None:
                    out.append(f"{_rel(p)}:{node.lineno} {me} -> {t} (not in the layer table)")
                elif pt[0] > pm[0]:
                    out.append(f"{_rel(p)}:{node.lineno} {me} ({LAYERS[pm[0]][0]}) -> {t} ({LAYERS[pt[0]][0]})")
                elif pt[0] == pm[0] and pt[1] > pm[1]:
                    out.append(f"{_rel(p)}:{node.lineno} {me} -> {t} (later in the layer {LAYERS[pm[0]][0]})")
    return sorted(set(out))


def long_modules(limit: int = MAX_MODULE_LINES) -> list[tuple[int, str]]:
    """Modules over `limit` lines."""
    return sorted(((n, _rel(p)) for p in _files() if (n := len(p.read_text().splitlines())) > limit), reverse=True)


def long_functions(limit: int = MAX_FUNCTION_LINES) -> list[tuple[int, str]]:
    """Functions (methods, nested functions inside their parent's count) over `limit` lines."""
    return [row for row in longest_functions(10**6) if row[0] > limit]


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
        "functions_over_limit": long_functions(),
        "modules_over_limit": long_modules(),
        "longest_modules": sorted(((len(p.read_text().splitlines()), _rel(p)) for p in _files()), reverse=True)[:8],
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
    print(f"functions over {MAX_FUNCTION_LINES} lines: {len(m['functions_over_limit'])}")
    print("longest functions:")
    for n, name in m["longest_functions"]:
        print(f"    {n:4d}  {name}")
    print(f"modules over {MAX_MODULE_LINES} lines: {len(m['modules_over_limit'])}")
    print("longest modules:")
    for n, name in m["longest_modules"]:
        print(f"    {n:4d}  {name}")
    print(f"cli.py lines: {m['cli_lines']}")


if __name__ == "__main__":
    main()
