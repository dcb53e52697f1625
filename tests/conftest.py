"""Tests by layer (markers in pyproject.toml): ``pytest -m "not fmu"`` runs the core's and the build's
unit tests without building anything (about 15 s); ``make test`` runs everything.

A test is marked ``fmu`` here when it uses the ``built_fmus`` fixture (the FMUs, and with them the
surrogate's table), ``host`` when it runs the FMUs in native hosts (libcosim, ecos, a C host).
"""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

from harness.constants import GF  # noqa: E402,F401 -- N per gram-force, for the tests (one definition)


@pytest.fixture(autouse=True)
def _build_products_need_the_fmu_mark(request, monkeypatch):
    """A test without the fmu mark may not build the surrogate's table (a minute): it fails at once
    instead, so that ``pytest -m "not fmu"`` stays the quick unit layer and the marks stay right. One that
    builds the FMUs in a subprocess (a command that calls ensure_fmus) fails after it, naming the cause."""
    if request.node.get_closest_marker("fmu") is not None:
        yield
        return
    import harness.fmus.core
    import tubular_dea_build.fmus

    def refuse():
        raise RuntimeError("this test needs the surrogate's table, a build product: mark it pytest.mark.fmu")

    monkeypatch.setattr(tubular_dea_build.fmus, "surrogate_table", refuse)
    monkeypatch.setattr(harness.fmus.core, "surrogate_table", refuse)
    dist = ROOT / "dist"
    had_dist = dist.exists()
    yield
    assert had_dist or not dist.exists(), "this test built the FMUs into dist/: mark it pytest.mark.fmu"


def pytest_collection_modifyitems(config, items):
    for item in items:
        if "built_fmus" in item.fixturenames:
            item.add_marker(pytest.mark.fmu)
        if item.module.__name__.endswith("test_hosts"):
            item.add_marker(pytest.mark.host)


@pytest.fixture(scope="session")
def built_fmus():
    """Build the FMUs once per test session into dist/, in a separate process.

    (pythonfmu's builder imports the model module in-process; keeping it out of
    the test process keeps the FMUs' embedded-Python state independent of it.)
    """
    subprocess.run([sys.executable, str(ROOT / "build_fmu.py")], check=True, cwd=ROOT,
                   stdout=subprocess.DEVNULL)
    return ROOT / "dist" / "TubularDEA.fmu", ROOT / "dist" / "TubularDEA_fmi3.fmu"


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


@pytest.fixture(scope="module")
def table_path():
    """The surrogate's table file (a build product: the test needs the fmu mark)."""
    from tubular_dea_build.fmus import surrogate_table

    return surrogate_table()


@pytest.fixture(scope="module")
def table(table_path):
    from tubular_dea.surrogate_table import SurrogateTable

    return SurrogateTable.load(table_path)


@pytest.fixture(scope="module")
def native_surrogate(table_path, tmp_path_factory):
    """dea_surrogate.c compiled with the generated dea_table.h and dea_variables.h into a library of its own
    (ctypes), its functions typed: the C surrogate against the Python one."""
    import ctypes
    import shutil

    from tubular_dea_build import native
    from tubular_dea_fmu import NATIVE

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    d = tmp_path_factory.mktemp("native_surrogate")
    for f in ("dea_surrogate.c", "dea_surrogate.h"):
        shutil.copy(NATIVE / f, d / f)
    (d / "dea_table.h").write_text(native.table_header(table_path))
    (d / "dea_variables.h").write_text(native.variables_header())
    lib = d / "libdea_surrogate.so"
    subprocess.run([cc, *native.CFLAGS, "-fvisibility=default", "-shared", f"-I{d}", str(d / "dea_surrogate.c"), "-o", str(lib), "-lm"],
                   check=True)
    so = ctypes.CDLL(str(lib))
    so.dea_surrogate_new.restype = ctypes.c_void_p
    so.dea_surrogate_new.argtypes = [ctypes.c_double]
    so.dea_surrogate_free.argtypes = [ctypes.c_void_p]
    out = ctypes.POINTER(ctypes.c_double)
    so.dea_surrogate_k.restype = so.dea_surrogate_c.restype = so.dea_surrogate_rho.restype = ctypes.c_int
    so.dea_surrogate_k.argtypes = [ctypes.c_void_p, ctypes.c_double, out]
    so.dea_surrogate_c.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, out]
    so.dea_surrogate_rho.argtypes = [ctypes.c_void_p, ctypes.c_double, out]
    return so
