"""The native FMUs' model in C (fmu_src/native/dea_model.c) against the Python core, its oracle.

Compiled here with the system C compiler and called through ctypes: the
cylinder (eq 34), free uniaxial and surrogate springs, the RC circuit and the
Dormand-Prince 5(4) step must give the Python core's numbers.
"""
import ctypes
import math
import shutil
import subprocess

import numpy as np
import pytest

from tubular_dea import TABLE3, Plant

from harness.common import core_model

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
from tubular_dea_fmu import NATIVE


class DeaModel(ctypes.Structure):  # dea_model.h
    _fields_ = [(n, ctypes.c_double) for n in ("R", "H", "L", "mu", "eps", "m", "c", "tau", "g")] + [
        ("shape_model", ctypes.c_int), ("electrical_model", ctypes.c_int), ("init_equilibrium", ctypes.c_int)] + [
        (n, ctypes.c_double) for n in ("x1_0", "v_0", "phi_0", "cs_tolerance", "shape_rtol", "u", "F_ext",
                                       "x1", "v", "phi", "substep")] + [
        ("has_substep", ctypes.c_int), ("fsal", ctypes.c_double * 5), ("has_fsal", ctypes.c_int)] + [
        (n, ctypes.c_double) for n in ("fs", "k_e", "inv_L", "inv_m", "inv_tau", "voltage_scale")] + [
        ("sur", ctypes.c_void_p), ("message", ctypes.c_char * 512)]


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    from tubular_dea_build import fmus as fmu_build
    from tubular_dea_build import native as native_build

    d = tmp_path_factory.mktemp("native")
    (d / "dea_variables.h").write_text(native_build.variables_header())
    (d / "dea_table.h").write_text(native_build.table_header(fmu_build.surrogate_table()))
    so = d / "libdea.so"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-O2", "-ffp-contract=off", "-shared", "-fPIC", f"-I{d}", f"-I{NATIVE}",
                    str(NATIVE / "dea_model.c"), str(NATIVE / "dea_surrogate.c"), "-o", str(so), "-lm"], check=True)
    lib = ctypes.CDLL(str(so))
    for name in ("dea_initialize", "dea_step"):
        getattr(lib, name).restype = ctypes.c_int
    lib.dea_step.argtypes = [ctypes.POINTER(DeaModel), ctypes.c_double]
    return lib


def _native(lib, shape, electrical, u0):
    m = DeaModel()
    lib.dea_defaults(ctypes.byref(m))
    m.shape_model = {"cylinder": 1, "uniaxial": 2, "surrogate": 3}[shape]
    m.electrical_model = {"rc": 1, "ideal": 2}[electrical]
    m.u = u0
    assert lib.dea_initialize(ctypes.byref(m)) == 0, m.message
    return m


def _drive(k):
    t = k * 1e-3
    return 6000.0 + 5000.0 * math.sin(math.pi * t), (0.02 if 100 <= k < 110 else 0.0)


@pytest.mark.parametrize("shape, electrical", [("cylinder", "rc"), ("cylinder", "ideal"), ("uniaxial", "rc"),
                                               ("surrogate", "rc"), ("surrogate", "ideal")])
def test_native_step_agrees_with_the_python_core(lib, shape, electrical):
    m = _native(lib, shape, electrical, 1000.0)
    dm = core_model(shape, TABLE3, electrical)
    x0 = dm.equilibrium(1000.0)
    assert m.x1 == pytest.approx(x0, abs=1e-15)  # the same equilibrium (by other root finders)
    plant = Plant(dm, m.x1, 0.0, m.phi, tolerance=1e-8)  # from the native start, so that steps compare exactly
    xs_c, xs_p = [], []
    for k in range(1000):
        m.u, m.F_ext = _drive(k)
        assert lib.dea_step(ctypes.byref(m), 1e-3) == 0, m.message
        plant.step(1e-3, *_drive(k))
        xs_c.append(m.x1)
        xs_p.append(plant.x1)
    assert np.ptp(xs_p) > 1e-3  # the large sine moves the disk by millimetres
    assert np.max(np.abs(np.array(xs_c) - np.array(xs_p))) <= 1e-12


def test_native_refuses_what_it_cannot_do(lib):
    m = DeaModel()
    lib.dea_defaults(ctypes.byref(m))
    m.shape_model = 4  # exact
    assert lib.dea_initialize(ctypes.byref(m)) == 4  # DEA_INVALID
    assert b"Python FMUs" in m.message
    m = _native(lib, "cylinder", "ideal", 0.0)
    x1 = m.x1
    m.u = 1.01 * TABLE3.voltage_scale  # A <= 0: eq 24 has no positive root
    assert lib.dea_step(ctypes.byref(m), 1e-3) == 1  # DEA_DOMAIN, state kept
    assert m.x1 == x1 and b"no positive root" in m.message
    m.u = float("nan")
    assert lib.dea_step(ctypes.byref(m), 1e-3) == 2  # DEA_INPUT


def test_native_surrogate_serves_other_geometries_and_refuses_outside_its_table(lib):
    from tubular_dea import TABLE1

    m = DeaModel()
    lib.dea_defaults(ctypes.byref(m))  # the FMUs' default: the surrogate
    assert m.shape_model == 3
    m.R, m.H, m.L, m.mu = TABLE1.R, TABLE1.H, TABLE1.L, TABLE1.mu
    assert lib.dea_initialize(ctypes.byref(m)) == 0, m.message
    # the paper's Table 1 strain at 20.04 gf, 0 V (section 2.3), from the native surrogate
    assert m.x1 / TABLE1.L - 1.0 == pytest.approx(0.03846, abs=5e-6)
    assert m.x1 == pytest.approx(core_model("surrogate", TABLE1).equilibrium(0.0), abs=1e-15)
    m.L = 25.0 * m.R
    assert lib.dea_initialize(ctypes.byref(m)) == 4 and b"outside the surrogate's table" in m.message
    lib.dea_free(ctypes.byref(m))
