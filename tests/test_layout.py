"""The tree's layout, read from the source with ``ast`` (issues 25 and 38): nothing is imported or run.

* no import cycle among the modules of ``harness/``, nor among those of ``fmu_src/`` (every import counted,
  at any level, so that a cycle cannot hide behind a function-level import);
* no import cycle among packages (:func:`package_graph`): the directories with ``__init__.py`` under
  ``harness/`` and ``fmu_src/``, with the loose modules of a package beside its subpackages. A package
  depends on another when any module in it imports any module in the other, function-level imports
  included: a lazy import still makes the one package need the other (it only defers when), and the
  lazy-import rule below leaves none between project modules anyway;
* no function-level import of a project module in ``harness/`` or ``fmu_src/`` (lazy imports are for heavy
  optional third-party dependencies only; the core's all load with ``tubular_dea/__init__.py`` anyway);
* no module over :data:`MAX_LINES` lines in ``harness/``, ``fmu_src/`` or ``tests/`` (``tests/data``
  aside), Python or C (``.c``, ``.h``), but for the C files of :data:`LONG_C_FILES` and the generated
  modules of :data:`LONG_GENERATED_FILES`;
* no module name in ``harness/`` that repeats another's in the harness or the core (``__init__``,
  ``__main__`` aside): a study of the core's ``viscoelastic`` is ``viscoelastic_study``;
* no ``sys.path`` manipulation in ``harness/`` or ``tests/``: the project is installed (``build_fmu.py``
  at the top level keeps its fallback for a checkout without an install).
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HARNESS = ROOT / "harness"
FMU_SRC = ROOT / "fmu_src"
MAX_LINES = 600
#: The C files allowed over :data:`MAX_LINES` today: {path: why, and which issue splits it}. Every other C
#: file keeps the rule; a file here that is back under it may leave the list with its split.
LONG_C_FILES = {
    "fmu_src/tubular_dea_fmu/native/dea_model.c":
        "the lumped model's formulas typed by hand (forces, branches, Jacobian, gradients): issue 38 item 1 "
        "generates them, and the hand-written C keeps only the integrator and the table lookup",
    "tests/hosts/fmi_check.c":
        "the portable test host of issues 36 and 37 (conformance cases, state fuzz, threads, heap in one "
        "file, as the cross builds compile one source): no issue splits it yet",
}
#: The generated modules allowed over :data:`MAX_LINES` (``tubular_dea_build/generate.py`` writes them; nobody
#: edits or reads them whole, a traceback points into one line): {path: why}.
LONG_GENERATED_FILES = {
    "fmu_src/tubular_dea/generated/integrators.py":
        "generated: 15 unrolled integrators of 100-180 lines each (one per count of states, with and without the "
        "charge circuit, stepping.INTEGRATOR_SHAPES), straight-line code by design; split, the parts would be "
        "as long",
    "fmu_src/tubular_dea/generated/lumped.py":
        "generated: every kernel of the lumped model (tubular_dea_build/lumped.py) with its documented arguments, "
        "the Jacobians and gradients of three electrical models and the hot paths' closures; one module, as C "
        "has one dea_lumped.h",
}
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


def _fmu_src_modules():
    """{dotted name: (path, parsed tree)} of every module under fmu_src/ (the import root there)."""
    modules = {}
    for p in sorted(FMU_SRC.rglob("*.py")):
        if ".egg-info" in str(p):
            continue
        parts = list(p.relative_to(FMU_SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = (p, ast.parse(p.read_text(), str(p)))
    return modules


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


def package_graph(modules, packages):
    """{node: set of nodes it imports} among siblings: for each module-level import a -> b, the children of
    the innermost package holding both that contain a and b (a subpackage, or a loose module of that
    package). ``packages`` are the dotted names of the directories with ``__init__.py``. An import between
    a package's ``__init__`` and a module inside it is the package's own business (the module-level check
    sees a cycle there); everything else lands on one pair of siblings, so a cycle found is a cycle among
    the subpackages (and loose modules) of one package, or among the top-level packages."""
    graph = {}
    for a, targets in import_graph(modules).items():
        for b in targets:
            pa, pb = a.split("."), b.split(".")
            i = 0
            while i < min(len(pa), len(pb)) and pa[i] == pb[i]:
                i += 1
            if i == len(pa) or i == len(pb):  # one is the other's ancestor package
                continue
            if i and ".".join(pa[:i]) not in packages:
                continue  # a folder without __init__.py (harness/perf/floor): no package
            graph.setdefault(".".join(pa[:i + 1]), set()).add(".".join(pb[:i + 1]))
    return graph


def _packages(modules):
    return {name for name, (path, _) in modules.items() if path.name == "__init__.py"}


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


def long_modules(limit=MAX_LINES, root=ROOT, exceptions=()):
    """['path: N lines'] of the modules (Python and C: .py, .c, .h) over ``limit`` lines in harness/, fmu_src/
    and tests/ (not tests/data, not egg-info), but for the paths in ``exceptions``."""
    out = []
    for top in ("harness", "fmu_src", "tests"):
        for p in sorted(q for ext in ("py", "c", "h") for q in (root / top).rglob(f"*.{ext}")):
            rel = p.relative_to(root)
            if rel.parts[:2] == ("tests", "data") or ".egg-info" in str(rel) or str(rel) in exceptions:
                continue
            n = len(p.read_text().splitlines())
            if n > limit:
                out.append(f"{rel}: {n} lines")
    return sorted(out)


def repeated_module_names(harness=HARNESS, core=FMU_SRC / "tubular_dea"):
    """['name: path, path, ...'] of the module names in the harness that repeat another's in the harness or the
    physics core (``__init__`` and ``__main__`` aside)."""
    by_name = {}
    for top in (harness, core):
        for p in sorted(top.rglob("*.py")):
            if p.stem not in ("__init__", "__main__"):
                by_name.setdefault(p.stem, []).append(p)
    return [f"{name}: " + ", ".join(_rel(p) for p in paths) for name, paths in sorted(by_name.items())
            if len(paths) > 1 and any(p.is_relative_to(harness) for p in paths)]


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
    graph = import_graph(_fmu_src_modules())
    assert len(graph) > 20 and "tubular_dea.stepping" in graph["tubular_dea"]
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_no_package_level_import_cycle_in_the_harness_or_fmu_src():
    # one graph over both trees: the harness imports the core, never the other way round
    modules = {**_modules(), **_fmu_src_modules()}
    graph = package_graph(modules, _packages(modules))
    assert "harness.analysis" in graph and "tubular_dea" in graph["harness"]  # both trees read
    assert "tubular_dea" in graph["tubular_dea_fmu"]
    cycle = find_cycle(graph)
    assert cycle is None, "package-level import cycle: " + " -> ".join(cycle)


def test_no_function_level_import_of_a_project_module_in_the_harness():
    found = function_level_project_imports()
    assert not found, "function-level imports of project modules (move them to the module's top):\n" + \
        "\n".join(found)


def test_no_function_level_import_of_a_project_module_in_fmu_src():
    found = function_level_project_imports(_fmu_src_modules())
    assert not found, "function-level imports of project modules (move them to the module's top):\n" + \
        "\n".join(found)


def test_no_module_over_600_lines():
    found = long_modules(exceptions={**LONG_C_FILES, **LONG_GENERATED_FILES})
    assert not found, f"modules over {MAX_LINES} lines:\n" + "\n".join(found)


def test_the_long_c_files_allowed_are_files_of_the_tree():
    # a misspelt or moved entry would allow nothing and say nothing
    missing = [f for f in LONG_C_FILES if not (ROOT / f).is_file()]
    assert not missing, f"LONG_C_FILES names files that are not there: {missing}"


def test_the_long_generated_files_allowed_are_generated_files_of_the_tree():
    # only what tubular_dea_build/generate.py writes (its header says so) may be long for being generated
    for f in LONG_GENERATED_FILES:
        assert (ROOT / f).is_file(), f"LONG_GENERATED_FILES names a file that is not there: {f}"
        assert (ROOT / f).read_text().startswith("# Generated by tubular_dea_build/generate.py from "), f


def test_no_module_name_of_the_harness_repeats_another():
    found = repeated_module_names()
    assert not found, "module names that say nothing of their layer (rename the harness's):\n" + "\n".join(found)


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


def test_the_package_check_sees_a_cycle_among_packages_and_spares_a_package_and_its_modules():
    mods = _fake({"harness": "", "harness.common": "", "harness.a": "",
                  "harness.a.x": "from ..common import y\nfrom ..b import m\n", "harness.b": "",
                  "harness.b.m": "def f():\n    from ..a.x import z\n", "harness.cli": "from .a import x\n"})
    packages = {"harness", "harness.a", "harness.b"}
    graph = package_graph(mods, packages)
    assert graph == {"harness.a": {"harness.b", "harness.common"}, "harness.b": {"harness.a"},
                     "harness.cli": {"harness.a"}}
    assert find_cycle(graph) == ["harness.a", "harness.b", "harness.a"]
    mods["harness.b.m"] = (mods["harness.b.m"][0], ast.parse("from ..common import y\n"))
    assert find_cycle(package_graph(mods, packages)) is None  # a -> b -> common, and the cli above: no cycle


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


def test_the_length_check_reads_c_and_spares_only_the_files_named(tmp_path):
    for top in ("harness", "fmu_src/native", "tests"):
        (tmp_path / top).mkdir(parents=True)
    (tmp_path / "fmu_src" / "native" / "old.c").write_text("int x;\n" * 700)
    (tmp_path / "fmu_src" / "native" / "new.c").write_text("int x;\n" * 601)
    (tmp_path / "fmu_src" / "native" / "new.h").write_text("int x;\n" * 602)
    (tmp_path / "fmu_src" / "native" / "ok.c").write_text("int x;\n" * 600)
    assert long_modules(root=tmp_path, exceptions={"fmu_src/native/old.c": "why"}) == \
        ["fmu_src/native/new.c: 601 lines", "fmu_src/native/new.h: 602 lines"]


def test_the_name_check_sees_a_study_named_as_a_core_module(tmp_path):
    (tmp_path / "harness" / "studies").mkdir(parents=True)
    (tmp_path / "core").mkdir()
    for p in ("core/viscoelastic.py", "core/__init__.py", "harness/__init__.py", "harness/studies/__init__.py",
              "harness/studies/viscoelastic.py", "harness/studies/accuracy.py", "core/shape.py"):
        (tmp_path / p).write_text("")
    found = repeated_module_names(tmp_path / "harness", tmp_path / "core")
    assert len(found) == 1 and found[0].startswith("viscoelastic: ")
