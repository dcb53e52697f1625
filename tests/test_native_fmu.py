"""The native FMUs (C99, FMI 2.0 and 3.0, issue 12): valid, self-contained, the Python FMUs' numbers, the standard's
statuses."""
import math
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tubular_dea import TABLE3, analytic_linearization

from harness.fmus.runner import CoSimFMU, StepDiscarded


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def native(built_fmus, request):
    return built_fmus[0].parent / f"TubularDEA_native_fmi{request.param}.fmu"


def _version(path):
    return 3 if path.name.endswith("fmi3.fmu") else 2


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

    v = _version(native)
    assert validate_fmu(str(native)) == []
    with zipfile.ZipFile(native) as z:
        z.extractall(tmp_path)
        names = z.namelist()
    assert {"sources/dea_model.c", f"sources/fmi{v}.c", "sources/dea_table.h"} <= set(names)
    if v == 3:
        assert "sources/buildDescription.xml" in names
    platform = "linux64" if v == 2 else "x86_64-linux"
    libs = subprocess.run(["ldd", str(tmp_path / f"binaries/{platform}/TubularDEA_native.so")], capture_output=True,
                          text=True, check=True).stdout
    linked = set(re.findall(r"^\s*(\S+)", libs, re.M))
    assert linked <= {"linux-vdso.so.1", "libm.so.6", "libc.so.6", "/lib64/ld-linux-x86-64.so.2"}, linked


def test_model_description_has_the_python_fmus_strings_and_minimal_dependencies(native, built_fmus):
    from fmpy import read_model_description

    md = read_model_description(str(native))
    var = {v.name: v for v in md.modelVariables}
    python = {v.name: v for v in read_model_description(str(built_fmus[0])).modelVariables}
    for name in ("shape_model", "electrical_model"):  # one spelling for every FMU and host (issue 30)
        assert var[name].type == python[name].type == "String"
        assert var[name].start == python[name].start
    assert var["shape_model"].start == "surrogate"
    deps = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    assert deps["x1"] == {"x1"} and deps["stretch"] == {"x1"}  # no direct feedthrough from u to x1
    assert "u" not in deps["v"]
    assert md.coSimulation.canSerializeFMUstate and md.modelExchange.canSerializeFMUstate
    with zipfile.ZipFile(native) as z:  # fmpy reads FMI 3's providesDirectionalDerivatives under FMI 2's name only
        xml = z.read("modelDescription.xml").decode()
    flag = "providesDirectionalDerivative" + ("s" if _version(native) == 3 else "")
    assert xml.count(f'{flag}="true"') == 2
    assert {u.name for u in md.unitDefinitions if u.name == "m"} and var["x1"].displayUnit == "mm"
    derivs = {d.variable.name for d in md.derivatives}
    assert derivs == {"der_x1", "der_v", "der_phi", *(f"der_visco_a{i}_{n}" for n in (1, 2, 3) for i in (1, 3))}
    assert all(d.dependencies is not None for d in md.outputs + md.derivatives)


def test_fmutool_check_is_clean(native):
    exe = shutil.which("fmutool") or str(Path(sys.executable).with_name("fmutool"))
    if not Path(exe).exists():
        pytest.skip("fmu-manipulation-toolbox not installed")
    out = subprocess.run([exe, "-input", str(native), "-check"], capture_output=True, text=True, timeout=120)
    text = out.stdout + out.stderr
    assert out.returncode == 0 and "No semantic error" in text and f"compliant with FMI-{_version(native)}.0" in text


def test_sources_compile_on_a_host_without_the_binary(native, tmp_path):
    """What a user on another platform does: fmpy compiles the shipped sources (cmake), and the result runs."""
    from fmpy import extract
    from fmpy.build import build_platform_binary

    if shutil.which("cmake") is None:
        pytest.skip("cmake not installed")
    d = Path(extract(str(native), str(tmp_path / "fmu")))
    shutil.rmtree(d / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(d, build_dir=tmp_path / "build")
    rebuilt = shutil.make_archive(str(tmp_path / "rebuilt"), "zip", d)
    rebuilt = Path(rebuilt).rename(tmp_path / native.name)
    drive = lambda t: 2000.0  # noqa: E731
    assert np.array_equal(_run(rebuilt, {}, drive, 50), _run(native, {}, drive, 50))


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

    start = {"u": 2000.0, "shape_model": "cylinder", "init_equilibrium": False, "x1_0": 0.0826, "phi_0": 0.0}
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
        if f.fmi3:
            get, put, ser, de = (f.fmu.getFMUState, f.fmu.setFMUState, f.fmu.serializeFMUState,
                                 f.fmu.deserializeFMUState)
        else:
            get, put, ser, de = (f.fmu.getFMUstate, f.fmu.setFMUstate, f.fmu.serializeFMUstate,
                                 f.fmu.deSerializeFMUstate)
        state = get()
        data = ser(state)

        def run():
            out = []
            for k in range(30):
                f.set(u=1500.0 * math.sin(0.3 * k) + 3000.0)
                f.step(1e-3 if k % 2 else 2.5e-4)
                out.append(f.get("x1", "v", "phi", "F_el"))
            return out

        t0 = f.time
        first = run()
        put(state)
        f.time = t0
        assert run() == first
        put(de(data))
        f.time = t0
        assert run() == first
        (f.fmu.freeFMUState if f.fmi3 else f.fmu.freeFMUstate)(state)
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
    from fmpy.fmi3 import FMU3Slave

    cls = FMU3Slave if _version(native) == 3 else FMU2Slave
    md = read_model_description(str(native))
    d = extract(str(native), str(tmp_path / "x"))
    bad = cls(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=d,
              modelIdentifier=md.coSimulation.modelIdentifier)
    with pytest.raises(Exception):
        bad.instantiate()
    f = cls(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier)
    f.instantiate()
    with pytest.raises(Exception):  # doStep before initialization: Error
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


def test_runs_in_libcosim(built_fmus):
    """libcosimpy loads FMI 1.0 and 2.0 FMUs: the FMI 2.0 one."""
    pytest.importorskip("libcosimpy")
    native = built_fmus[0].parent / "TubularDEA_native_fmi2.fmu"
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


@pytest.mark.parametrize("shape", ["cylinder", "uniaxial", "surrogate"])
def test_directional_derivatives_agree_with_central_differences(native, shape):
    """The analytic directional derivatives of the derivatives against central differences of the FMU's own
    model-exchange derivatives (a second method), at a deflected state."""
    from ctypes import c_double

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model

    md = read_model_description(str(native))
    d = extract(str(native))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    cls = FMU3Model if _version(native) == 3 else FMU2Model
    fmu = cls(guid=md.guid, unzipDirectory=d, modelIdentifier=md.modelExchange.modelIdentifier)
    fmu.instantiate()
    if _version(native) == 2:
        fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setString([vr["shape_model"]], [shape])
    (fmu.setFloat64 if _version(native) == 3 else fmu.setReal)([vr["u"]], [3000.0])
    fmu.exitInitializationMode()
    if _version(native) == 2:
        fmu.enterContinuousTimeMode()
    else:
        fmu.enterContinuousTimeMode()
    nx = len(md.derivatives)  # x1, v, phi and the (off) viscoelastic branches' states, held
    x = (c_double * nx)()
    fmu.getContinuousStates(x, nx)
    rest = list(x[3:])
    x0 = [x[0] * 1.01, 0.002, 3500.0]  # off the equilibrium: every term of eqs 29-31 is active
    der = (c_double * nx)()

    def f(xs):
        x[:] = list(xs) + rest
        fmu.setContinuousStates(x, nx)
        (fmu.getContinuousStateDerivatives if _version(native) == 3 else fmu.getDerivatives)(der, nx)
        return np.array(der[:3])

    steps = [1e-7 * x0[0], 1e-7, 1e-4]
    for j, name in enumerate(("x1", "v", "phi")):
        xp, xm = list(x0), list(x0)
        xp[j] += steps[j]
        xm[j] -= steps[j]
        fd = (f(xp) - f(xm)) / (2 * steps[j])
        f(x0)
        dd = np.array(fmu.getDirectionalDerivative([vr["der_x1"], vr["der_v"], vr["der_phi"]], [vr[name]], [1.0]))
        np.testing.assert_allclose(dd, fd, rtol=1e-7, atol=1e-9 * np.max(np.abs(fd)))
    fmu.terminate()
    fmu.freeInstance()


def test_1000_instantiate_free_cycles_do_not_grow_memory(native, rss_kib):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(native))
    d = extract(str(native))
    cls = FMU3Slave if _version(native) == 3 else FMU2Slave

    def cycle():  # fmpy unloads the library in freeInstance: a new wrapper each time
        fmu = cls(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier)
        fmu.instantiate()
        if _version(native) == 2:
            fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()  # the default: the surrogate, its patches made at initialization
        fmu.doStep(0.0, 1e-3)
        fmu.terminate()
        fmu.freeInstance()

    for _ in range(200):
        cycle()
    before = rss_kib()
    for _ in range(800):
        cycle()
    # an instance's surrogate patches are about 0.5 MB: a leak of them would be 400 MB here; what the
    # Python side of the loop (fmpy's wrappers) leaves in the heap stays well under 20 KiB a cycle
    assert rss_kib() - before < 16 * 1024


def test_model_exchange_refuses_states_outside_the_model(native):
    """A NaN state, x1 <= 0 (through the top disk) or x1 past 100 L: Error, and the states are kept."""
    from ctypes import c_double

    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model

    md = read_model_description(str(native))
    fmu = (FMU3Model if _version(native) == 3 else FMU2Model)(
        guid=md.guid, unzipDirectory=extract(str(native)), modelIdentifier=md.modelExchange.modelIdentifier)
    fmu.instantiate()
    if _version(native) == 2:
        fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.enterContinuousTimeMode()
    nx = len(md.derivatives)
    x, kept = (c_double * nx)(), (c_double * nx)()
    fmu.getContinuousStates(kept, nx)
    branches = [1.0] * (nx - 3)
    for bad in ([float("nan"), 0.0, 0.0] + branches, [0.0, 0.0, 0.0] + branches, [-0.01, 0.0, 0.0] + branches,
                [1e308, 0.0, 0.0] + branches, [kept[0], 0.0, 0.0, 0.0] + branches[1:],
                [kept[0], 0.0, 0.0] + branches[:-1] + [-1.0],  # a branch's A_n not positive definite
                [kept[0], 0.0, 0.0] + branches[:-1] + [1e308]):  # nor of a tube's deformation
        x[:] = bad
        with pytest.raises(FMICallException) as err:
            fmu.setContinuousStates(x, nx)
        assert err.value.status == 3
        fmu.getContinuousStates(x, nx)
        assert x[:] == kept[:]
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("kind", ["fmi2", "fmi3", "native", "native_fmi3"])
def test_the_structural_parameters_have_one_spelling_on_fmpys_command_line(built_fmus, kind, tmp_path):
    # issue 30: the native FMUs declared an Enumeration, and `fmpy simulate --start-values shape_model
    # cylinder` failed with "invalid literal for int()"; now every FMU takes the item's name
    from harness.fmus.catalog import FMU_PATHS
    from harness.fmus.core import core_model

    out = tmp_path / "out.csv"
    p = subprocess.run([str(Path(sys.executable).with_name("fmpy")), "simulate", str(FMU_PATHS[kind]),
                        "--start-values", "shape_model", "cylinder", "electrical_model", "ideal", "u", "2000",
                        "--stop-time", "0.05", "--output-file", str(out)], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr[-1500:]
    x1 = float(out.read_text().strip().splitlines()[-1].split(",")[1])
    assert x1 == pytest.approx(core_model("cylinder").equilibrium(2000.0), abs=1e-12)  # rests there from t = 0


def test_an_unknown_structural_parameter_is_refused_with_the_choices(native):
    from fmpy.fmi1 import FMICallException

    messages = []
    with pytest.raises(FMICallException):
        CoSimFMU(native, {"shape_model": "spline"}, logger=messages.append)
    assert any("shape_model = 'spline' is not one of cylinder, uniaxial, surrogate, exact" in m for m in messages)
