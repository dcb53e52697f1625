"""Tests by layer (markers in pyproject.toml): ``pytest -m "not fmu"`` runs the core's and the build's
unit tests without building anything (about 15 s); ``make test`` runs everything, on every core
(pytest-xdist: the Makefile gives ``-n auto --dist loadgroup``; plain ``pytest`` runs in one process).

A test is marked ``fmu`` here when it uses the ``built_fmus`` fixture (the FMUs, and with them the
surrogate's table), ``host`` when it runs the FMUs in native hosts (libcosim, ecos, a C host). Every ``fmu``
test gets ``built_fmus`` before it runs, so that the build products exist before any test uses them.

Each build product is made once per test run, however many workers (:func:`_once_per_run`). No test asserts
on wall time: a hang is caught by pytest-timeout's ``timeout`` (pyproject.toml), a generous bound.
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

from harness.constants import GF  # noqa: E402,F401 -- N per gram-force, for the tests (one definition)


@pytest.fixture(autouse=True)
def _build_products_need_the_fmu_mark(request, monkeypatch, tmp_path_factory):
    """A test without the fmu mark may not build the surrogate's table (a minute): it fails at once
    instead, so that ``pytest -m "not fmu"`` stays the quick unit layer and the marks stay right. One that
    builds the FMUs in a subprocess (a command that calls ensure_fmus) fails after it, naming the cause: its
    subprocesses look for the FMUs in a folder of their own (TUBULAR_DEA_DIST), which must stay absent (dist/
    itself may appear meanwhile, built by another worker). A test with the mark gets the FMUs first."""
    if request.node.get_closest_marker("fmu") is not None:
        request.getfixturevalue("built_fmus")
        yield
        return
    import harness.fmus.core
    import tubular_dea_build.fmus

    def refuse():
        raise RuntimeError("this test needs the surrogate's table, a build product: mark it pytest.mark.fmu")

    monkeypatch.setattr(tubular_dea_build.fmus, "surrogate_table", refuse)
    monkeypatch.setattr(harness.fmus.core, "surrogate_table", refuse)
    dist = tmp_path_factory.getbasetemp() / "no-fmus-without-the-fmu-mark"
    monkeypatch.setenv("TUBULAR_DEA_DIST", str(dist))
    yield
    built = dist.exists()
    shutil.rmtree(dist, ignore_errors=True)
    assert not built, "this test built the FMUs (a subprocess's ensure_fmus): mark it pytest.mark.fmu"


#: Modules whose tests share a costly module-scoped fixture: each runs in one pytest-xdist worker (``--dist
#: loadgroup``, make test), which makes the fixture once; the other modules' tests go to any worker, one by one
#: (their module fixtures are cheap: a path, an unzip, a short solve). Measured: the docs' build about 170 s, the
#: hosts' table about 40 s, the viscoelastic study about 35 s, identify's fit about 13 s, the pip install 6 s; the
#: sanitized builds and the hosts compiled for every platform (zig).
ONE_WORKER = {"test_docs", "test_hosts", "test_viscoelastic_study", "test_identify", "test_installed",
              "test_sanitizers", "test_platforms"}


@pytest.hookimpl(tryfirst=True)  # before pytest-xdist's, which reads the xdist_group marks
def pytest_collection_modifyitems(config, items):
    grouped = config.pluginmanager.hasplugin("xdist")
    for item in items:
        if "built_fmus" in item.fixturenames:
            item.add_marker(pytest.mark.fmu)
        module = item.module.__name__.rpartition(".")[2]
        if module == "test_hosts":
            item.add_marker(pytest.mark.host)
        if grouped and module in ONE_WORKER:
            item.add_marker(pytest.mark.xdist_group(module))


def _once_per_run(tmp_path_factory, name, make):
    """``make()``'s answer (a str), made once per test run. Without pytest-xdist: at once (the fixture that
    asks is session-scoped). With it every worker asks: the first makes it, holding a lock in the run's own
    temporary folder (shared by its workers, new for every run), and writes the answer there; the others
    wait for the lock and read it. A make that raised leaves no answer: the next worker tries again."""
    if "PYTEST_XDIST_WORKER" not in os.environ:
        return make()
    import fcntl

    shared = tmp_path_factory.getbasetemp().parent
    with open(shared / "build-products.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes, or the worker dies
        done = shared / f"{name}.done"
        if not done.exists():
            answer = make()
            done.write_text(answer)
        return done.read_text()


def _build_fmus():
    subprocess.run([sys.executable, str(ROOT / "build_fmu.py")], check=True, cwd=ROOT,
                   stdout=subprocess.DEVNULL)
    return str(ROOT / "dist")


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory):
    """Build the FMUs once per test run into dist/, in a separate process (:func:`_once_per_run`: one
    build for all the workers).

    (pythonfmu's builder imports the model module in-process; keeping it out of
    the test process keeps the FMUs' embedded-Python state independent of it.)
    """
    dist = Path(_once_per_run(tmp_path_factory, "built_fmus", _build_fmus))
    return dist / "TubularDEA.fmu", dist / "TubularDEA_fmi3.fmu"


@pytest.fixture(scope="module")
def native_fmi2(built_fmus):
    """The native FMI 2.0 FMU unzipped once per module: (model description, folder, value references)."""
    import shutil

    from fmpy import extract, read_model_description

    fmu = built_fmus[0].parent / "TubularDEA_native_fmi2.fmu"
    md = read_model_description(str(fmu))
    unzip = extract(str(fmu))
    yield md, unzip, {v.name: v.valueReference for v in md.modelVariables}
    shutil.rmtree(unzip, ignore_errors=True)


def _rss_kib():
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


@pytest.fixture
def rss_kib():
    """The test process's resident memory (KiB), read from /proc: for the instantiate/free cycle tests."""
    return _rss_kib


@pytest.fixture(scope="session")
def table_path(built_fmus):
    """The surrogate's table file (a build product: the test gets the fmu mark), built with the FMUs: one
    build of it for all the workers."""
    from tubular_dea_build.fmus import surrogate_table

    return surrogate_table()


@pytest.fixture(scope="module")
def table(table_path):
    from tubular_dea.surrogate_table import SurrogateTable

    return SurrogateTable.load(table_path)


def _compile_native_surrogate(cc, table_path, tmp_path_factory):
    from tubular_dea_build import native
    from tubular_dea_fmu import NATIVE

    d = tmp_path_factory.mktemp("native_surrogate")
    for f in ("dea_surrogate.c", "dea_surrogate.h"):
        shutil.copy(NATIVE / f, d / f)
    (d / "dea_table.h").write_text(native.table_header(table_path))
    (d / "dea_variables.h").write_text(native.variables_header())
    lib = d / "libdea_surrogate.so"
    subprocess.run([cc, *native.CFLAGS, "-fvisibility=default", "-shared", f"-I{d}", str(d / "dea_surrogate.c"), "-o", str(lib), "-lm"],
                   check=True)
    return str(lib)


@pytest.fixture(scope="session")
def native_surrogate(table_path, tmp_path_factory):
    """dea_surrogate.c compiled with the generated dea_table.h and dea_variables.h into a library of its own
    (ctypes), its functions typed: the C surrogate against the Python one. Compiled once per test run
    (:func:`_once_per_run`)."""
    import ctypes

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    lib = _once_per_run(tmp_path_factory, "native_surrogate",
                        lambda: _compile_native_surrogate(cc, table_path, tmp_path_factory))
    so = ctypes.CDLL(lib)
    so.dea_surrogate_new.restype = ctypes.c_void_p
    so.dea_surrogate_new.argtypes = [ctypes.c_double]
    so.dea_surrogate_free.argtypes = [ctypes.c_void_p]
    out = ctypes.POINTER(ctypes.c_double)
    so.dea_surrogate_k.restype = so.dea_surrogate_c.restype = so.dea_surrogate_rho.restype = ctypes.c_int
    so.dea_surrogate_k.argtypes = [ctypes.c_void_p, ctypes.c_double, out]
    so.dea_surrogate_c.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, out]
    so.dea_surrogate_rho.argtypes = [ctypes.c_void_p, ctypes.c_double, out]
    return so
