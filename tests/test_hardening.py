"""The native FMUs answer every call sequence with the standard's status and a message (issue 37, items 2-3, 7),
driven through fmpy's low-level FMI 2.0 and 3.0 classes (another host than the project's C one):

* a call of the other interface (doStep on a model-exchange instance, the continuous states on a
  co-simulation one) or in the wrong phase: Error with a message naming the call, and nothing changed;
* fmi2Instantiate with an fmuType that is neither: refused (NULL);
* directional derivatives outside the model's domain: NaN and Discard, as the derivatives answer there;
* doStep from a communication point that is not the FMU's time (NaN, -1, 1e300): Error, the time kept;
* after a refused initialization every getter answers Error and writes NaN.

Each expectation is the FMI standard's or the FMU's documented rule (tubular_dea_fmu/calls.py), not a
recording of what the code answered.
"""
from __future__ import annotations

import ctypes
import math

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model, FMU3Slave

pytestmark = pytest.mark.fmu


@pytest.fixture(scope="module")
def fmus(built_fmus, tmp_path_factory):
    from fmpy import extract

    out = {}
    for version in (2, 3):
        path = built_fmus[0].parent / f"TubularDEA_native_fmi{version}.fmu"
        md = read_model_description(str(path))
        out[version] = (md, extract(str(path), str(tmp_path_factory.mktemp(f"h{version}"))),
                        {v.name: v.valueReference for v in md.modelVariables})
    return out


class Log:
    def __init__(self):
        self.lines = []

    def __call__(self, *args):  # fmpy's logger: (env, [name,] status, category, message)
        self.lines.append(args[-1].decode() if isinstance(args[-1], bytes) else str(args[-1]))


def _open(fmus, version, me, params=None, init=True):
    md, unzip, vr = fmus[version]
    log = Log()
    if version == 2:
        cls = FMU2Model if me else FMU2Slave
        f = cls(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="hardening", fmiCallLogger=None)
        f.instantiate(loggingOn=True)
    else:
        cls = FMU3Model if me else FMU3Slave
        f = cls(guid=md.instantiationToken, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="hardening")
        f.instantiate(loggingOn=True)
    messages = []
    f._messages = messages
    if init:
        _init(f, version, vr, params or {})
    return f, vr


def _init(f, version, vr, params):
    for name, value in params.items():
        if isinstance(value, str):
            f.setString([vr[name]], [value])
        else:
            (f.setReal if hasattr(f, "setReal") else f.setFloat64)([vr[name]], [value])
    if version == 2:
        f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()


def _status(call, *args):
    """The status a call answered (0 OK ... 3 Error): fmpy raises on Discard and above."""
    try:
        call(*args)
    except FMICallException as exc:
        return int(exc.status)
    return 0


def _raw(f, name, *args):
    """A call through the binary itself (fmpy binds only its interface's functions): its status."""
    fn = getattr(f.dll, name)
    fn.restype = ctypes.c_int
    fn.argtypes = [ctypes.c_void_p] + [type(a) for a in args]
    return fn(f.component, *args)


def _get(f, vr, name):
    return (f.getReal if hasattr(f, "getReal") else f.getFloat64)([vr[name]])[0]


# -- the interface and the phase ---------------------------------------------------------------------------
@pytest.mark.parametrize("version", [2, 3])
def test_co_simulation_calls_on_a_model_exchange_instance_are_errors_and_change_nothing(fmus, version):
    f, vr = _open(fmus, version, me=True)
    x1 = _get(f, vr, "x1")
    d = ctypes.c_double
    if version == 2:
        assert _raw(f, "fmi2DoStep", d(0.0), d(1e-3), ctypes.c_int(1)) == 3
    else:
        b = ctypes.c_bool()
        assert _raw(f, "fmi3EnterStepMode") == 3
        assert _raw(f, "fmi3DoStep", d(0.0), d(1e-3), ctypes.c_bool(True), ctypes.pointer(b), ctypes.pointer(b),
                    ctypes.pointer(b), ctypes.pointer(d())) == 3
    assert _get(f, vr, "x1") == x1
    f.terminate()
    f.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
def test_model_exchange_calls_on_a_co_simulation_instance_are_errors_and_change_nothing(fmus, version):
    f, vr = _open(fmus, version, me=False)
    n = 9
    x = (ctypes.c_double * n)(*([0.07] + [0.0] * (n - 1)))
    der = (ctypes.c_double * n)()
    x1 = _get(f, vr, "x1")
    size, d = ctypes.c_size_t, ctypes.c_double
    p = f"fmi{version}"
    calls = [(f"{p}SetContinuousStates", x, size(n)),
             (f"{p}GetDerivatives" if version == 2 else "fmi3GetContinuousStateDerivatives", der, size(n)),
             (f"{p}SetTime", d(5.0))]
    for name, *args in calls:
        assert _raw(f, name, *args) == 3, name
    assert _get(f, vr, "x1") == x1  # the co-simulation's state was not changed
    f.doStep(0.0, 1e-3)  # and its time neither: the next step starts where the FMU is
    f.terminate()
    f.freeInstance()


def test_fmi2_instantiate_with_an_unknown_fmu_type_is_refused(fmus):
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    md, unzip, _ = fmus[2]
    f = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier)
    fn = f.dll.fmi2Instantiate
    fn.restype = ctypes.c_void_p
    seen = []
    logger = fmi2CallbackLoggerTYPE(lambda env, name, status, cat, msg: seen.append(msg.decode()))
    cb = fmi2CallbackFunctions()
    cb.logger = logger
    c = fn(b"x", 7, md.guid.encode(), b"", ctypes.byref(cb), 0, 0)
    assert not c
    assert any("fmuType 7" in m for m in seen), seen


@pytest.mark.parametrize("version", [2, 3])
def test_calls_in_the_wrong_phase_are_errors(fmus, version):
    f, vr = _open(fmus, version, me=False, init=False)
    assert _status(f.doStep, 0.0, 1e-3) == 3  # before initialization
    assert _status(f.terminate) == 3
    f.freeInstance()


# -- no OK without an answer ---------------------------------------------------------------------------------
@pytest.mark.parametrize("version", [2, 3])
def test_directional_derivatives_outside_the_domain_are_nan_and_discard(fmus, version):
    """A model-exchange state past the surrogate's table: GetDerivatives answers Discard there, and so must the
    directional derivatives (never OK with a zero gradient)."""
    f, vr = _open(fmus, version, me=True, params={"electrical_model": "ideal", "u": 12000.0})
    (f.setReal if version == 2 else f.setFloat64)([vr["u"]], [14000.0])
    n = 9
    x = (ctypes.c_double * n)()
    (f.fmi2GetContinuousStates if version == 2 else f.fmi3GetContinuousStates)(f.component, x, n)
    x[0] = 1.9 * 0.08  # stretch 1.9 at 14 kV: beyond the table's upper end
    (f.fmi2SetContinuousStates if version == 2 else f.fmi3SetContinuousStates)(f.component, x, n)
    der = (ctypes.c_double * n)()
    get_der = f.fmi2GetDerivatives if version == 2 else f.fmi3GetContinuousStateDerivatives
    assert _status(get_der, f.component, der, n) == 2
    unknown = (ctypes.c_uint * 2)(vr["der_v"], vr["F_el"])
    known = (ctypes.c_uint * 1)(vr["x1"])
    seed = (ctypes.c_double * 1)(1.0)
    sens = (ctypes.c_double * 2)(123.0, 456.0)
    if version == 2:
        status = _status(f.fmi2GetDirectionalDerivative, f.component, unknown, 2, known, 1, seed, sens)
    else:
        status = _status(f.fmi3GetDirectionalDerivative, f.component, unknown, 2, known, 1, seed, 1, sens, 2)
    assert status == 2
    assert all(math.isnan(s) for s in sens)
    f.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("t", [math.nan, -1.0, 1e300])
def test_do_step_from_a_communication_point_that_is_not_the_fmus_time_is_refused(fmus, version, t):
    f, vr = _open(fmus, version, me=False, params={"shape_model": "cylinder"})
    f.doStep(0.0, 1e-3)
    x1 = _get(f, vr, "x1")
    assert _status(f.doStep, t, 1e-3) == 3
    assert _get(f, vr, "x1") == x1
    if version == 2:
        last = ctypes.c_double()
        f.fmi2GetRealStatus(f.component, 2, ctypes.byref(last))  # fmi2LastSuccessfulTime
        assert last.value == pytest.approx(1e-3, abs=1e-15)
    f.doStep(1e-3, 1e-3)  # from the FMU's own time it goes on
    f.terminate()
    f.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
def test_after_a_refused_initialization_every_getter_answers_error_and_nan(fmus, version):
    f, vr = _open(fmus, version, me=False, init=False)
    (f.setReal if version == 2 else f.setFloat64)([vr["mu"]], [-1.0])
    if version == 2:
        f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    assert _status(f.exitInitializationMode) == 3
    get = f.fmi2GetReal if version == 2 else f.fmi3GetFloat64
    refs = (ctypes.c_uint * 2)(vr["x1"], vr["u"])
    values = (ctypes.c_double * 2)(1.0, 2.0)
    args = (f.component, refs, 2, values) if version == 2 else (f.component, refs, 2, values, 2)
    assert _status(get, *args) == 3
    assert all(math.isnan(v) for v in values)
    assert _status(f.doStep, 0.0, 1e-3) == 3
    f.freeInstance()
