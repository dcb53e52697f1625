"""The tree's layout, read from the source with ``ast`` (issue 25, items 4 and 5): nothing is imported or run.

* no import cycle among the modules of ``harness/`` (every import counted, at any level, so that a cycle
  cannot hide behind a function-level import);
* no function-level import of a project module in ``harness/`` (lazy imports are for heavy optional
  third-party dependencies only);
* no module over :data:`MAX_LINES` lines in ``harness/``, ``fmu_src/`` or ``tests/`` (``tests/data`` aside);
* no ``sys.path`` manipulation in ``harness/`` or ``tests/``: the project is installed (``build_fmu.py``
  at the top level keeps its fallback for a checkout without an install).
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HARNESS = ROOT / "harness"
MAX_LINES = 600
#: The project's own top-level packages: an import of one of these inside a function is a layout defect.
PROJECT = ("harness", "tubular_dea", "tubular_dea_fmu", "tubular_dea_build")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules():
    """{dotted name: (path, parsed tree)} of every module of the harness package."""
    return {_module_name(p): (p, ast.parse(p.read_text(), str(p))) for p in sorted(HARNESS.rglob("*.py"))}


def _rel(path: Path, root=ROOT) -> str:
    return str(path.relative_to(root)) if path.is_relative_to(root) else str(path)


def _absolute(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    """The absolute module an ``from ... import`` names (relative levels resolved against ``module``)."""
    if not node.level:
        return node.module or ""
    base = module.split(".")
    base = base if is_package else base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imported(node, module, is_package, known):
    """The harness modules an import statement loads: the named module, the submodules it names, and the
    packages above them that the importer is not already inside (their ``__init__`` runs first)."""
    if isinstance(node, ast.Import):
        targets = [a.name for a in node.names]
    else:
        base = _absolute(node, module, is_package)
        targets = [base] + [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in known]
    out = set()
    for t in targets:
        parts = t.split(".")
        for i in range(1, len(parts) + 1):
            name = ".".join(parts[:i])
            inside = module == name or module.startswith(name + ".")
            if name in known and not inside:
                out.add(name)
    return out


def import_graph(modules=None):
    """{module: set of harness modules it imports} from the source, every import at any level."""
    modules = modules if modules is not None else _modules()
    graph = {}
    for name, (path, tree) in modules.items():
        is_package = path.name == "__init__.py"
        graph[name] = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                graph[name] |= _imported(node, name, is_package, modules) - {name}
    return graph


def find_cycle(graph):
    """One import cycle as a list of modules (first = last), or None."""
    state, stack = {}, []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def function_level_project_imports(modules=None):
    """['path:line: statement'] of each import of a project module inside a function or a class body."""
    modules = modules if modules is not None else _modules()
    found = []
    for name, (path, tree) in modules.items():
        for scope in ast.walk(tree):
            if not isinstance(scope, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
                continue
            for node in ast.walk(scope):
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom):
                    names = ["." * node.level + (node.module or "")]
                else:
                    continue
                if any(n.startswith(".") or n.split(".")[0] in PROJECT for n in names):
                    found.append(f"{_rel(path)}:{node.lineno}: {ast.unparse(node)}")
    return sorted(set(found))


def long_modules(limit=MAX_LINES, root=ROOT):
    """['path: N lines'] of the modules over ``limit`` lines in harness/, fmu_src/ and tests/ (not tests/data)."""
    out = []
    for top in ("harness", "fmu_src", "tests"):
        for p in sorted((root / top).rglob("*.py")):
            rel = p.relative_to(root)
            if rel.parts[:2] == ("tests", "data") or ".egg-info" in str(rel):
                continue
            n = len(p.read_text().splitlines())
            if n > limit:
                out.append(f"{rel}: {n} lines")
    return out


def _is_sys_path(node):
    return (isinstance(node, ast.Attribute) and node.attr == "path" and isinstance(node.value, ast.Name)
            and node.value.id == "sys")


def sys_path_changes(root=ROOT):
    """['path:line: statement'] of each change of sys.path (insert, append, ..., assignment, site.addsitedir)
    in harness/ and tests/."""
    out = []
    for top in ("harness", "tests"):
        for p in sorted((root / top).rglob("*.py")):
            tree = ast.parse(p.read_text(), str(p))
            for node in ast.walk(tree):
                bad = False
                if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
                    f = node.func
                    bad = (_is_sys_path(f.value) and f.attr in ("insert", "append", "extend", "remove", "pop",
                                                                   "clear", "__setitem__")) or \
                          (f.attr == "addsitedir" and isinstance(f.value, ast.Name) and f.value.id == "site")
                elif isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
                    targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                    bad = any(_is_sys_path(t) or (isinstance(t, ast.Subscript) and _is_sys_path(t.value))
                              for t in targets)
                if bad:
                    out.append(f"{_rel(p, root)}:{node.lineno}: {ast.unparse(node)}")
    return out


# -- the checks ---------------------------------------------------------------------------------
def test_the_harness_has_no_import_cycle():
    graph = import_graph()
    assert len(graph) > 20  # the harness was found and read
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_fmu_src_has_no_import_cycle_either():
    # the core, the shipped glue and the build (fmu_src/ is the import root there)
    src = ROOT / "fmu_src"
    modules = {}
    for p in sorted(src.rglob("*.py")):
        parts = list(p.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = (p, ast.parse(p.read_text(), str(p)))
    graph = import_graph(modules)
    assert len(graph) > 20 and "tubular_dea.stepping" in graph["tubular_dea"]
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_no_function_level_import_of_a_project_module_in_the_harness():
    found = function_level_project_imports()
    assert not found, "function-level imports of project modules (move them to the module's top):\n" + \
        "\n".join(found)


def test_no_module_over_600_lines():
    found = long_modules()
    assert not found, f"modules over {MAX_LINES} lines:\n" + "\n".join(found)


def test_no_sys_path_manipulation_in_the_harness_or_the_tests():
    found = sys_path_changes()
    assert not found, "sys.path changed (the project is installed: import it):\n" + "\n".join(found)


# -- the checks find what they are for (small sources, so that a check that finds nothing cannot pass) --------
def _fake(sources):
    return {name: (Path(f"/fake/{name.replace('.', '/')}.py"), ast.parse(src)) for name, src in sources.items()}


def test_the_cycle_check_sees_a_cycle_behind_a_function_level_import():
    mods = _fake({"harness": "", "harness.a": "from . import b\n",
                  "harness.b": "def f():\n    from .a import g\n"})
    assert find_cycle(import_graph(mods)) == ["harness.a", "harness.b", "harness.a"]
    assert find_cycle(import_graph(_fake({"harness": "", "harness.a": "from . import b\n", "harness.b": ""}))) is None


def test_the_function_level_check_sees_project_imports_and_spares_third_party_ones():
    mods = _fake({"harness.a": "import numpy\ndef f():\n    import matplotlib\n    from tubular_dea import TABLE3\n"
                               "    from .b import c\n"})
    found = function_level_project_imports(mods)
    assert [f.split(": ", 1)[1] for f in found] == ["from tubular_dea import TABLE3", "from .b import c"]


@pytest.mark.parametrize("src", ["import sys\nsys.path.insert(0, 'x')\n", "import sys\nsys.path += ['x']\n",
                                 "import sys\nsys.path[:0] = ['x']\n", "import site\nsite.addsitedir('x')\n"])
def test_the_sys_path_check_sees_each_form_and_spares_a_read(tmp_path, src):
    for top in ("harness", "tests"):
        (tmp_path / top).mkdir()
    (tmp_path / "harness" / "m.py").write_text(src)
    (tmp_path / "tests" / "t.py").write_text("import sys\nsite_packages = [p for p in sys.path if p]\n")
    assert len(sys_path_changes(tmp_path)) == 1


def test_the_length_check_counts_lines_and_spares_tests_data(tmp_path):
    for top in ("harness", "fmu_src", "tests/data"):
        (tmp_path / top).mkdir(parents=True)
    (tmp_path / "fmu_src" / "long.py").write_text("x = 1\n" * 601)
    (tmp_path / "tests" / "data" / "cases.py").write_text("x = 1\n" * 900)
    (tmp_path / "harness" / "short.py").write_text("x = 1\n" * 600)
    assert long_modules(root=tmp_path) == ["fmu_src/long.py: 601 lines"]
