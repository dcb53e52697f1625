"""The native FMI 2.0 FMU (C99, issue 12): valid, self-contained, the Python FMUs' numbers, the standard's statuses."""
import math
import re
import subprocess
import zipfile

import numpy as np
import pytest

from tubular_dea import TABLE3, analytic_linearization

from harness.runner import CoSimFMU, StepDiscarded


@pytest.fixture(scope="module")
def native(built_fmus):
    return built_fmus[0].parent / "TubularDEA_native_fmi2.fmu"


def _run(path, params, drive, n, h=1e-3):
    with CoSimFMU(path, params, {"u": drive(0)}) as f:
        xs = []
        for k in range(n):
            f.set(u=drive(k * h))
            f.step(h)
            xs.append(f.get("x1"))
    return np.array(xs)


def test_valid_and_needs_only_libc_and_libm(native, tmp_path):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(native)) == []
    with zipfile.ZipFile(native) as z:
        z.extractall(tmp_path)
        names = z.namelist()
    assert {"sources/dea_model.c", "sources/fmi2.c", "sources/dea_table.h"} <= set(names)
    libs = subprocess.run(["ldd", str(tmp_path / "binaries/linux64/TubularDEA_native.so")], capture_output=True,
                          text=True, check=True).stdout
    linked = set(re.findall(r"^\s*(\S+)", libs, re.M))
    assert linked <= {"linux-vdso.so.1", "libm.so.6", "libc.so.6", "/lib64/ld-linux-x86-64.so.2"}, linked


def test_model_description_has_enumerations_and_minimal_dependencies(native):
    from fmpy import read_model_description

    md = read_model_description(str(native))
    var = {v.name: v for v in md.modelVariables}
    assert var["shape_model"].type == "Enumeration"
    assert [it.name for it in var["shape_model"].declaredType.items] == ["cylinder", "uniaxial", "surrogate", "exact"]
    assert var["shape_model"].start in ("3", 3)  # the surrogate, as in the Python FMUs
    deps = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    assert deps["x1"] == {"x1"} and deps["stretch"] == {"x1"}  # no direct feedthrough from u to x1
    assert "u" not in deps["v"]
    assert md.modelExchange.providesDirectionalDerivative and md.coSimulation.canSerializeFMUstate
    assert {u.name for u in md.unitDefinitions if u.name == "m"} and var["x1"].displayUnit == "mm"


@pytest.mark.parametrize("shape", ["cylinder", "uniaxial", "surrogate"])
def test_agrees_with_the_python_fmu(built_fmus, native, shape):
    step = lambda t: 2000.0 if t >= 0.05 else 0.0  # noqa: E731
    sine = lambda t: 6000.0 + 5000.0 * math.sin(math.pi * t)  # noqa: E731, the 0.5 Hz sine 6 +- 5 kV
    for drive in (step, sine):
        py = _run(built_fmus[0], {"shape_model": shape}, drive, 600)
        c = _run(native, {"shape_model": shape}, drive, 600)
        assert np.ptp(py) > 1e-4
        assert np.max(np.abs(py - c)) <= 1e-12


def test_model_exchange_under_cvode_agrees_with_co_simulation(native):
    from fmpy import simulate_fmu

    start = {"u": 2000.0, "shape_model": 1, "init_equilibrium": False, "x1_0": 0.0826, "phi_0": 0.0}
    me = simulate_fmu(str(native), fmi_type="ModelExchange", solver="CVode", stop_time=1.0, output_interval=1e-3,
                      start_values=start, relative_tolerance=1e-10, output=["x1"])
    cs = simulate_fmu(str(native), fmi_type="CoSimulation", stop_time=1.0, output_interval=1e-3,
                      start_values=start, output=["x1"])
    assert np.ptp(cs["x1"]) > 1e-4
    assert np.max(np.abs(np.interp(cs["time"], me["time"], me["x1"]) - cs["x1"])) < 2e-8


def _slave(path, params):
    f = CoSimFMU(path, params, {"u": 2000.0})
    return f, {v.name: v.valueReference for v in f.md.modelVariables}


def test_directional_derivatives_are_eq_34s_linearization_for_the_cylinder(native):
    f, vr = _slave(native, {"shape_model": "cylinder"})
    try:
        x1 = f.get("x1")
        lin = analytic_linearization(TABLE3, x1 / TABLE3.L, 2000.0)
        dd = f.fmu.getDirectionalDerivative
        f1 = dd([vr["der_v"]], [vr["x1"]], [1.0])[0]
        f2 = dd([vr["der_v"]], [vr["v"]], [1.0])[0]
        f3 = dd([vr["der_v"]], [vr["phi"]], [1.0])[0]
        inv_rc = -dd([vr["der_phi"]], [vr["phi"]], [1.0])[0]
        assert f1 == pytest.approx(lin.f1, rel=1e-10) and f2 == pytest.approx(lin.f2, rel=1e-12)
        assert f3 == pytest.approx(lin.f3, rel=1e-10) and inv_rc == pytest.approx(lin.inv_rc, rel=1e-12)
        assert dd([vr["x1"]], [vr["u"]], [1.0])[0] == 0.0  # no feedthrough
    finally:
        f.close()


def test_fmu_state_replays_bit_for_bit_also_serialized(native):
    f, _ = _slave(native, {"shape_model": "surrogate"})
    try:
        f.step(1e-3)
        state = f.fmu.getFMUstate()
        data = f.fmu.serializeFMUstate(state)

        def run():
            out = []
            for k in range(30):
                f.set(u=1500.0 * math.sin(0.3 * k) + 3000.0)
                f.step(1e-3 if k % 2 else 2.5e-4)
                out.append(f.get("x1", "v", "phi", "F_el"))
            return out

        t0 = f.time
        first = run()
        f.fmu.setFMUstate(state)
        f.time = t0
        assert run() == first
        f.fmu.setFMUstate(f.fmu.deSerializeFMUstate(data))
        f.time = t0
        assert run() == first
        f.fmu.freeFMUstate(state)
    finally:
        f.close()


def test_bad_input_gets_the_standards_status(native):
    for name, value in (("mu", -1.0), ("L", 0.0), ("tau", float("nan"))):
        with pytest.raises(Exception):  # fmi2Error from exitInitializationMode
            CoSimFMU(native, {name: value})
    f = CoSimFMU(native, {"shape_model": "cylinder"}, {"u": 0.0})
    try:
        f.step(1e-3)
        before = f.get("x1", "v", "phi")
        f.set(u=float("nan"))
        with pytest.raises(StepDiscarded) as err:
            f.step(1e-3)
        assert err.value.status == 2 and f.get("x1", "v", "phi") == before
        f.set(u=1000.0)
        f.step(1e-3)  # the instance stays usable
        with pytest.raises(Exception):  # a fixed parameter after initialization: fmi2Error
            f.set(L=0.12)
        assert f.get("stretch") == pytest.approx(f.get("x1") / TABLE3.L)
    finally:
        f.close()
    messages = []
    with pytest.raises(Exception):
        CoSimFMU(native, {"shape_model": "exact"}, logger=messages.append)
    assert any("Python FMUs" in m for m in messages)


def test_wrong_guid_and_calls_in_the_wrong_state(native, tmp_path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(native))
    d = extract(str(native), str(tmp_path / "x"))
    bad = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=d,
                    modelIdentifier=md.coSimulation.modelIdentifier)
    with pytest.raises(Exception):
        bad.instantiate()
    f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier)
    f.instantiate()
    with pytest.raises(Exception):  # doStep before initialization: fmi2Error
        f.doStep(0.0, 1e-3)
    f.freeInstance()


def test_instances_are_independent_and_free_cleanly(native):
    a = CoSimFMU(native, {"m": 0.02, "shape_model": "cylinder"}, {"u": 2000.0}, instance_name="a")
    b = CoSimFMU(native, {"m": 0.05, "shape_model": "cylinder"}, {"u": 0.0}, instance_name="b")
    xa = []
    for _ in range(100):
        a.step(1e-3)
        b.step(1e-3)
        xa.append(a.get("x1"))
    a.close()
    b.close()
    alone = _run(native, {"m": 0.02, "shape_model": "cylinder"}, lambda t: 2000.0, 100)
    np.testing.assert_array_equal(xa, alone)


def test_runs_in_libcosim(built_fmus, native):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(step_size=10 ** 6)
    idx = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(native), instance_name="dea"))
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    ex.real_initial_value(idx, vr["u"], 2000.0)
    assert ex.simulate_until(5 * 10 ** 8)
    py = _run(built_fmus[0], {}, lambda t: 2000.0, 500)
    assert obs.last_real_values(idx, [vr["x1"]])[0] == pytest.approx(py[-1], abs=1e-12)
