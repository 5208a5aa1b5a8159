"""The package's layering and size limits, so that they cannot regress: the README's layer
table (scripts/code_metrics.py holds it, order inside each layer included), no import cycle
(function-local imports included), no package-internal function-local import, no geometry
or model name compared outside its registry (the names read from the registry), no function
over 60 lines, no module over 600, cli.py at most 350 lines, and `import leidensweep` loads
no solver."""

import ast
import re
import subprocess
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / "leidensweep"


def _module(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _graph() -> dict[str, set[str]]:
    mods = {_module(p): p for p in PKG.rglob("*.py")}
    g = {m: set() for m in mods}
    for m, p in mods.items():
        pkg = m if p.name == "__init__.py" else m.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = pkg.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
                names = [f"{target}.{a.name}" for a in node.names]
                for t in [target] + names:
                    if t in mods and t != m:
                        g[m].add(t)
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name in mods and a.name != m:
                        g[m].add(a.name)
    return g


def test_no_import_cycle():
    g = _graph()
    # a package's __init__ importing its own submodules is not a dependency of those
    for m in g:
        g[m] = {t for t in g[m] if not (m.startswith(t + ".") and t in g)}
    state, stack = {}, []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(g[m]):
            if state.get(t) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(t):] + [t]))
            if t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m)


def _metrics():
    import importlib.util

    spec = importlib.util.spec_from_file_location("code_metrics", PKG.parent / "scripts" / "code_metrics.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_layer_table_is_enforced():
    """Every module is in the README's layer table and imports nothing from a later layer."""
    assert _metrics().upward_imports() == []


def test_no_package_internal_function_local_import():
    own, _ = _metrics().local_imports()
    assert own == [], own


def test_no_function_over_the_limit():
    m = _metrics()
    assert m.long_functions() == [], (m.MAX_FUNCTION_LINES, m.long_functions())


def test_no_module_over_the_limit():
    m = _metrics()
    assert m.long_modules() == [], (m.MAX_MODULE_LINES, m.long_modules())


def test_the_command_line_is_thin():
    m = _metrics()
    assert len((PKG / "cli.py").read_text().splitlines()) <= m.MAX_CLI_LINES


def test_the_model_names_are_read_from_the_registry():
    """Every registered model and solver method is a name the comparison rule looks for, and
    a comparison through a module constant is seen (a planted one, in a scratch copy)."""
    from leidensweep.models import registry
    from leidensweep.settings import METHODS

    m = _metrics()
    assert set(registry.NAMES) | set(METHODS) <= m.MODEL_NAMES
    import ast

    tree = ast.parse('NAME = "neohookean"\n\ndef f(x):\n    return x.model == NAME\n')
    consts = m._model_constants(tree)
    cmp = next(n for n in ast.walk(tree) if isinstance(n, ast.Compare))
    assert any(m._is_model_literal(x, consts) for x in [cmp.left, *cmp.comparators])


def test_model_names_are_compared_only_in_the_registry():
    """No `== "fem"`, `in ("halfspace", ...)`, dict dispatch on model names or `rung:preset`
    parsing outside models/registry.py and its interface models/base.py."""
    assert _metrics().model_comparisons() == []


def test_geometry_names_are_compared_only_in_the_registry():
    pat = re.compile(r"""[=!]=\s*["'](sphere|cylinder)["']|["'](sphere|cylinder)["']\s*[=!]=""")
    hits = [f"{p.name}:{i}" for p in PKG.rglob("*.py") if p.name != "geometry.py"
            for i, line in enumerate(p.read_text().splitlines(), 1) if pat.search(line)]
    assert not hits, hits


def test_importing_the_package_loads_no_solver():
    code = ("import sys, leidensweep.scales; "
            "print(sorted(m for m in sys.modules if m.startswith('leidensweep')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "halfspace" not in out and "fem" not in out and "matplotlib" not in out, out


def test_the_readme_layer_table_is_the_enforced_one():
    """The README's layout table lists the layers of scripts/code_metrics.py, with the same
    modules in the same order (the package's own __init__ files aside)."""
    readme = (PKG.parent / "README.md").read_text()
    section = readme[readme.index("## Layout"):]
    rows = [ln for ln in section.splitlines() if ln.startswith("| ") and "`" in ln.split("|")[2]
            and not ln.startswith("| layer |")]
    table = [(r.split("|")[1].strip(), re.findall(r"`([\w/*]+)(?:\.py)?`", r.split("|")[2])) for r in rows]
    want = [(name, [m for m in mods if not m.endswith("__init__")]) for name, mods in _metrics().LAYERS]
    got = [(name, [m[:-3] if m.endswith(".py") else m for m in mods]) for name, mods in table]
    assert got == want
