"""Every FMU answers every call sequence with the standard's status and a message (issue 37, items 2-3, 7; issue
38, item 3), driven through fmpy's FMI 2.0 and 3.0 classes and the binaries' own functions (another host than
the project's C one):

* the misuse table: each call of :data:`CALLS` in each phase (instantiated, initialization, running,
  terminated, failed) on each interface the FMU has, against ``tubular_dea_fmu/calls.py``'s table
  (:func:`expected`): an allowed call answers OK; a refused one Error with the table's message naming the
  call, and nothing changed. The same table for the native FMUs and the Python FMUs; where a Python FMU's
  wrapper answers differently (the call never reaches Python, or the wrapper cannot return Error), the case
  is marked in :data:`WRAPPER` with the reason and its answer asserted;
* fmi2Instantiate with an fmuType that is neither: refused (NULL);
* directional derivatives outside the model's domain: NaN and Discard, as the derivatives answer there;
* doStep from a communication point that is not the FMU's time (NaN, -1, 1e300): Error, the time kept;
* after a refused initialization every getter answers Error and writes NaN (0, false, "").

Each expectation is the FMI standard's or the FMU's documented rule (tubular_dea_fmu/calls.py), not a
recording of what the code answered.
"""
from __future__ import annotations

import ctypes
import math
from ctypes import POINTER, c_bool, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p, pointer

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model, FMU3Slave

from harness.fmus.runner import CoSimFMU
from tubular_dea_fmu.calls import BOTH, CS, ME, PHASES, RULES, VALUE_GETTERS, allowed, refusal
from tubular_dea_fmu.variables import STATES

pytestmark = pytest.mark.fmu

#: kind -> the FMU's file
FILES = {"native_fmi2": "TubularDEA_native_fmi2.fmu", "native_fmi3": "TubularDEA_native_fmi3.fmu",
         "python_fmi2": "TubularDEA.fmu", "python_fmi3": "TubularDEA_fmi3.fmu"}
OK, DISCARD, ERROR = 0, 2, 3


@pytest.fixture(scope="module")
def fmus(built_fmus, tmp_path_factory):
    from fmpy import extract

    out = {}
    for kind, name in FILES.items():
        path = built_fmus[0].parent / name
        md = read_model_description(str(path))
        out[kind] = (md, extract(str(path), str(tmp_path_factory.mktemp(kind))),
                     {v.name: v.valueReference for v in md.modelVariables})
    return out


def _version(kind):
    return 3 if kind.endswith("fmi3") else 2


def _open(fmus, kind, me, params=None, init=True, log=None):
    """An instance of ``kind`` (model exchange if ``me``), its messages appended to ``log``."""
    md, unzip, vr = fmus[kind]
    log = [] if log is None else log

    def logger(*args):  # fmpy's: (env, [name,] status, category, message)
        log.append(args[-1].decode(errors="replace") if isinstance(args[-1], bytes) else str(args[-1]))

    identifier = (md.modelExchange if me else md.coSimulation).modelIdentifier
    if _version(kind) == 2:
        f = (FMU2Model if me else FMU2Slave)(guid=md.guid, unzipDirectory=unzip, modelIdentifier=identifier,
                                             instanceName="hardening")
        f.instantiate(loggingOn=True, callbacks=CoSimFMU._fmi2_callbacks(logger))
    else:
        f = (FMU3Model if me else FMU3Slave)(guid=md.instantiationToken, unzipDirectory=unzip,
                                             modelIdentifier=identifier, instanceName="hardening")
        f.instantiate(loggingOn=True, logMessage=logger)
    f.log = log
    if init:
        _init(f, _version(kind), vr, params or {})
    return f, vr


def _set(f, vr, params):
    for name, value in params.items():
        if isinstance(value, str):
            f.setString([vr[name]], [value])
        else:
            (f.setReal if hasattr(f, "setReal") else f.setFloat64)([vr[name]], [value])


def _init(f, version, vr, params):
    _set(f, vr, params)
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
    fn.restype = c_int
    fn.argtypes = [c_void_p] + [type(a) for a in args]
    return fn(f.component, *args)


def _get(f, vr, name):
    return (f.getReal if hasattr(f, "getReal") else f.getFloat64)([vr[name]])[0]


# -- the misuse table -------------------------------------------------------------------------------------
N = len(STATES)
#: model exchange's states set by the cases: a tube's x1 (m), at rest, the branches unstrained
STATE = [0.082, 0.0, 0.0] + [1.0] * (N - 3)


def _vrs(*refs):
    return (c_uint * len(refs))(*refs)


def _fmu_state(f, name, free):
    s = c_void_p()
    status = _raw(f, name, pointer(s))
    if status == OK and s.value:
        _raw(f, free, pointer(s))
    return status


def _directional(f, vr, version):
    unknown = _vrs(vr.get("der_v", vr["x1"]))
    known, seed, sens = _vrs(vr["x1"]), (c_double * 1)(1.0), (c_double * 1)()
    if version == 2:
        return _raw(f, "fmi2GetDirectionalDerivative", unknown, c_size_t(1), known, c_size_t(1), seed, sens)
    return _raw(f, "fmi3GetDirectionalDerivative", unknown, c_size_t(1), known, c_size_t(1), seed, c_size_t(1),
                sens, c_size_t(1))


def _bools(n):
    return [pointer(c_bool()) for _ in range(n)]


#: name -> how a case calls it, (instance, value references) -> status: valid arguments, so that an allowed call
#: answers OK. Every name is a key of calls.RULES.
CALLS = {
    # -- FMI 2.0
    "fmi2SetupExperiment": lambda f, vr: _raw(f, "fmi2SetupExperiment", c_int(0), c_double(0.0), c_double(0.0),
                                              c_int(0), c_double(0.0)),
    "fmi2EnterInitializationMode": lambda f, vr: _raw(f, "fmi2EnterInitializationMode"),
    "fmi2ExitInitializationMode": lambda f, vr: _raw(f, "fmi2ExitInitializationMode"),
    "fmi2Terminate": lambda f, vr: _raw(f, "fmi2Terminate"),
    "fmi2SetDebugLogging": lambda f, vr: _raw(f, "fmi2SetDebugLogging", c_int(1), c_size_t(0), POINTER(c_char_p)()),
    "fmi2GetReal": lambda f, vr: _raw(f, "fmi2GetReal", _vrs(vr["x1"]), c_size_t(1), (c_double * 1)()),
    "fmi2GetInteger": lambda f, vr: _raw(f, "fmi2GetInteger", _vrs(vr["n_shape_solves"]), c_size_t(1), (c_int * 1)()),
    "fmi2GetBoolean": lambda f, vr: _raw(f, "fmi2GetBoolean", _vrs(vr["init_equilibrium"]), c_size_t(1),
                                         (c_int * 1)()),
    "fmi2GetString": lambda f, vr: _raw(f, "fmi2GetString", _vrs(vr["shape_model"]), c_size_t(1), (c_char_p * 1)()),
    "fmi2SetReal": lambda f, vr: _raw(f, "fmi2SetReal", _vrs(vr["u"]), c_size_t(1), (c_double * 1)(1000.0)),
    "fmi2GetFMUstate": lambda f, vr: _fmu_state(f, "fmi2GetFMUstate", "fmi2FreeFMUstate"),
    "fmi2GetDirectionalDerivative": lambda f, vr: _directional(f, vr, 2),
    "fmi2DoStep": lambda f, vr: _raw(f, "fmi2DoStep", c_double(0.0), c_double(1e-3), c_int(1)),
    # fmi2LastSuccessfulTime (2), fmi2Terminated (3)
    "fmi2GetRealStatus": lambda f, vr: _raw(f, "fmi2GetRealStatus", c_int(2), pointer(c_double())),
    "fmi2GetBooleanStatus": lambda f, vr: _raw(f, "fmi2GetBooleanStatus", c_int(3), pointer(c_int())),
    "fmi2SetTime": lambda f, vr: _raw(f, "fmi2SetTime", c_double(0.0)),
    "fmi2SetContinuousStates": lambda f, vr: _raw(f, "fmi2SetContinuousStates", (c_double * N)(*STATE), c_size_t(N)),
    "fmi2GetContinuousStates": lambda f, vr: _raw(f, "fmi2GetContinuousStates", (c_double * N)(), c_size_t(N)),
    "fmi2GetDerivatives": lambda f, vr: _raw(f, "fmi2GetDerivatives", (c_double * N)(), c_size_t(N)),
    "fmi2GetNominalsOfContinuousStates": lambda f, vr: _raw(f, "fmi2GetNominalsOfContinuousStates",
                                                            (c_double * N)(), c_size_t(N)),
    "fmi2GetEventIndicators": lambda f, vr: _raw(f, "fmi2GetEventIndicators", (c_double * 1)(), c_size_t(0)),
    "fmi2EnterEventMode": lambda f, vr: _raw(f, "fmi2EnterEventMode"),
    "fmi2EnterContinuousTimeMode": lambda f, vr: _raw(f, "fmi2EnterContinuousTimeMode"),
    "fmi2CompletedIntegratorStep": lambda f, vr: _raw(f, "fmi2CompletedIntegratorStep", c_int(1), pointer(c_int()),
                                                      pointer(c_int())),
    # -- FMI 3.0
    "fmi3EnterInitializationMode": lambda f, vr: _raw(f, "fmi3EnterInitializationMode", c_bool(False), c_double(0.0),
                                                      c_double(0.0), c_bool(False), c_double(0.0)),
    "fmi3ExitInitializationMode": lambda f, vr: _raw(f, "fmi3ExitInitializationMode"),
    "fmi3Terminate": lambda f, vr: _raw(f, "fmi3Terminate"),
    "fmi3SetDebugLogging": lambda f, vr: _raw(f, "fmi3SetDebugLogging", c_bool(True), c_size_t(0),
                                              POINTER(c_char_p)()),
    "fmi3GetFloat64": lambda f, vr: _raw(f, "fmi3GetFloat64", _vrs(vr["x1"]), c_size_t(1), (c_double * 1)(),
                                         c_size_t(1)),
    "fmi3GetInt32": lambda f, vr: _raw(f, "fmi3GetInt32", _vrs(vr["n_shape_solves"]), c_size_t(1),
                                       (ctypes.c_int32 * 1)(), c_size_t(1)),
    "fmi3GetBoolean": lambda f, vr: _raw(f, "fmi3GetBoolean", _vrs(vr["init_equilibrium"]), c_size_t(1),
                                         (c_bool * 1)(), c_size_t(1)),
    "fmi3GetString": lambda f, vr: _raw(f, "fmi3GetString", _vrs(vr["shape_model"]), c_size_t(1), (c_char_p * 1)(),
                                        c_size_t(1)),
    "fmi3SetFloat64": lambda f, vr: _raw(f, "fmi3SetFloat64", _vrs(vr["u"]), c_size_t(1), (c_double * 1)(1000.0),
                                         c_size_t(1)),
    "fmi3GetFMUState": lambda f, vr: _fmu_state(f, "fmi3GetFMUState", "fmi3FreeFMUState"),
    "fmi3GetDirectionalDerivative": lambda f, vr: _directional(f, vr, 3),
    "fmi3GetNumberOfContinuousStates": lambda f, vr: _raw(f, "fmi3GetNumberOfContinuousStates", pointer(c_size_t())),
    "fmi3GetNumberOfEventIndicators": lambda f, vr: _raw(f, "fmi3GetNumberOfEventIndicators", pointer(c_size_t())),
    "fmi3EnterStepMode": lambda f, vr: _raw(f, "fmi3EnterStepMode"),
    "fmi3DoStep": lambda f, vr: _raw(f, "fmi3DoStep", c_double(0.0), c_double(1e-3), c_bool(True), *_bools(3),
                                     pointer(c_double())),
    "fmi3EnterEventMode": lambda f, vr: _raw(f, "fmi3EnterEventMode"),
    "fmi3UpdateDiscreteStates": lambda f, vr: _raw(f, "fmi3UpdateDiscreteStates", *_bools(5), pointer(c_double())),
    "fmi3EnterContinuousTimeMode": lambda f, vr: _raw(f, "fmi3EnterContinuousTimeMode"),
    "fmi3CompletedIntegratorStep": lambda f, vr: _raw(f, "fmi3CompletedIntegratorStep", c_bool(True), *_bools(2)),
    "fmi3SetTime": lambda f, vr: _raw(f, "fmi3SetTime", c_double(0.0)),
    "fmi3SetContinuousStates": lambda f, vr: _raw(f, "fmi3SetContinuousStates", (c_double * N)(*STATE), c_size_t(N)),
    "fmi3GetContinuousStates": lambda f, vr: _raw(f, "fmi3GetContinuousStates", (c_double * N)(), c_size_t(N)),
    "fmi3GetContinuousStateDerivatives": lambda f, vr: _raw(f, "fmi3GetContinuousStateDerivatives", (c_double * N)(),
                                                            c_size_t(N)),
    "fmi3GetNominalsOfContinuousStates": lambda f, vr: _raw(f, "fmi3GetNominalsOfContinuousStates", (c_double * N)(),
                                                            c_size_t(N)),
    "fmi3GetEventIndicators": lambda f, vr: _raw(f, "fmi3GetEventIndicators", (c_double * 1)(), c_size_t(0)),
}


def expected(call, interface, phase):
    """The table's answer (tubular_dea_fmu/calls.py): OK where the call is allowed, else Error; a getter after a
    refused initialization: Error (no values)."""
    if not allowed(call, interface, phase) or (phase == "failed" and call in VALUE_GETTERS):
        return ERROR
    return OK


_PY2 = ("pythonfmu 0.7.0's FMI 2.0 wrapper turns any Python exception into fmi2Fatal: the adapter logs the "
        "table's refusal as an Error and answers")
_PY2_OWN = "pythonfmu 0.7.0's FMI 2.0 wrapper answers this call itself, in every phase (src/pythonfmu/fmi2.cpp):"
_PY3_OWN = "pythonfmu3 0.3.4's wrapper answers this call itself, in every phase and interface (fmi_functions.cpp):"


def _python_fmi2(call, interface, phase):
    """None where the call reaches the adapter, which answers the table's status; else (status, reason, whether
    the table's message is logged): pythonfmu's FMI 2.0 wrapper answers otherwise (status None: no such call)."""
    own = {"fmi2SetDebugLogging": OK, "fmi2GetDirectionalDerivative": ERROR, "fmi2GetRealStatus": OK,
           "fmi2GetBooleanStatus": OK}
    if call in own:
        return own[call], f"{_PY2_OWN} {'OK' if own[call] == OK else 'Error (not supported)'}", False
    if RULES[call][0] == (ME,):
        return None, "pythonfmu's FMI 2.0 library has no model-exchange functions: the call cannot be made", False
    if expected(call, interface, phase) == ERROR:  # reaches Python, which refuses it
        return (DISCARD if call == "fmi2DoStep" else OK), f"{_PY2} {'Discard' if call == 'fmi2DoStep' else 'OK'}", True
    return None


def _python_fmi3(call, interface, phase):
    """None where the call reaches the adapter; else (status, reason, False): pythonfmu3's (rebuilt) wrapper
    answers the call itself."""
    own = {"fmi3SetDebugLogging": OK, "fmi3EnterStepMode": OK, "fmi3EnterEventMode": OK,
           "fmi3EnterContinuousTimeMode": OK, "fmi3CompletedIntegratorStep": OK,
           "fmi3GetDirectionalDerivative": ERROR}
    if call in own:
        return own[call], f"{_PY3_OWN} {'OK' if own[call] == OK else 'Error (not supported)'}", False
    return None


#: kind -> (call, interface, phase) -> None where the FMU's own code answers (the table's status and message);
#: else (the wrapper's status, or None where the call cannot be made; the reason; whether the table's message
#: is logged): a Python FMU's wrapper answers, marked with the reason
WRAPPER = {"native_fmi2": lambda *case: None, "native_fmi3": lambda *case: None,
           "python_fmi2": _python_fmi2, "python_fmi3": _python_fmi3}


#: How the failed phase's instances' refusal (mu = -1) begins: the refusals after it repeat it (each FMU's words).
FAILED_WHY = "initialization failed: parameter mu"


def _phase(fmus, kind, interface, phase):
    """An instance in ``phase`` (the cylinder: a fast initialization; mu = -1 for the refused one)."""
    version = _version(kind)
    f, vr = _open(fmus, kind, me=interface == ME, init=False)
    _set(f, vr, {"shape_model": "cylinder", **({"mu": -1.0} if phase == "failed" else {})})
    if phase != "instantiated":
        if version == 2:
            f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
    if phase in ("running", "terminated", "failed"):
        status = _raw(f, f"fmi{version}ExitInitializationMode")
        assert status == (OK if phase != "failed" or kind == "python_fmi2" else ERROR), (phase, status, f.log)
    if phase == "terminated":
        f.terminate()
    return f, vr


CASES = [(kind, interface, phase) for kind in FILES for interface in BOTH for phase in PHASES
         if not (kind == "python_fmi2" and interface == ME)]  # pythonfmu's FMI 2.0 FMU: co-simulation only


@pytest.mark.parametrize("kind, interface, phase", CASES, ids=["-".join(c) for c in CASES])
def test_the_misuse_table(fmus, kind, interface, phase):
    """Each call of the FMU's standard, alone on a fresh instance in ``phase``: the table's status (a refusal
    with the table's message, nothing changed), or the marked wrapper's (:data:`WRAPPER`, with its reason)."""
    version = _version(kind)
    wrong, marked = [], []
    for call, make in CALLS.items():
        if not call.startswith(f"fmi{version}"):
            continue
        table = want = expected(call, interface, phase)
        wrapper = WRAPPER[kind](call, interface, phase)
        if wrapper is not None:
            want, reason, said = wrapper
            if want != table:
                marked.append(f"{call}: {reason}")
            if want is None:
                continue
        f, vr = _phase(fmus, kind, interface, phase)
        try:
            readable = phase in ("running", "terminated")
            before = _get(f, vr, "x1") if readable else None
            got = make(f, vr)
            if got != want:
                wrong.append(f"{call}: {got}, the {'wrapper' if want != table else 'table'} says {want}; log {f.log}")
                continue
            if table != ERROR:
                continue
            # a refusal: said in the table's words (after the refused initialization, with its reason), nothing changed
            why = next((line[line.index(FAILED_WHY):].rstrip("'\")") for line in f.log if FAILED_WHY in line), "")
            message = refusal(call, interface, phase, why if phase == "failed" else "")
            if (wrapper is None or said) and not any(message in line for line in f.log):
                wrong.append(f"{call}: refused without the table's message {message!r}; log {f.log}")
            if readable and _get(f, vr, "x1") != before:
                wrong.append(f"{call}: refused, but x1 moved")
            if readable and phase == "running" and interface == CS and _status(f.doStep, 0.0, 1e-3) != OK:
                wrong.append(f"{call}: refused, but the next doStep from t = 0 did not go through; log {f.log}")
        finally:
            f.freeInstance()
    print(f"{kind} {interface} {phase}: answered by the wrapper, otherwise than the table: {marked}")
    assert not wrong, "\n".join(wrong)


def test_the_misuse_table_refuses_in_every_phase_and_interface():
    """The table is not vacuous: in each phase and interface some call of each standard is refused, and some
    answers (the cases above can fail both ways)."""
    for version in (2, 3):
        names = [n for n in CALLS if n.startswith(f"fmi{version}")]
        assert set(names) <= set(RULES)
        for interface in BOTH:
            for phase in PHASES:
                answers = [expected(n, interface, phase) for n in names]
                assert ERROR in answers, (version, interface, phase)
                assert OK in answers or phase == "failed", (version, interface, phase)


def test_fmi2_instantiate_with_an_unknown_fmu_type_is_refused(fmus):
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    md, unzip, _ = fmus["native_fmi2"]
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


# -- no OK without an answer ---------------------------------------------------------------------------------
@pytest.mark.parametrize("version", [2, 3])
def test_directional_derivatives_outside_the_domain_are_nan_and_discard(fmus, version):
    """A model-exchange state past the surrogate's table: GetDerivatives answers Discard there, and so must the
    directional derivatives (never OK with a zero gradient)."""
    kind = f"native_fmi{version}"
    f, vr = _open(fmus, kind, me=True, params={"electrical_model": "ideal", "u": 12000.0})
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
    f, vr = _open(fmus, f"native_fmi{version}", me=False, params={"shape_model": "cylinder"})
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


@pytest.mark.parametrize("kind", FILES)
def test_after_a_refused_initialization_every_getter_answers_error_and_nan(fmus, kind):
    """NaN (0, false, "") and Error from every getter: the table's rule for the failed phase (calls.NO_VALUES).
    pythonfmu's FMI 2.0 wrapper cannot answer Error (any exception is fmi2Fatal): NaN and OK there, the
    refusal logged; doStep is refused with its Discard."""
    version = _version(kind)
    f, vr = _phase(fmus, kind, CS, "failed")
    p = f"fmi{version}"
    refs = (c_uint * 2)(vr["x1"], vr["u"])
    values = (c_double * 2)(1.0, 2.0)
    integer = (c_int * 1)(7) if version == 2 else (ctypes.c_int32 * 1)(7)
    boolean = (c_int * 1)(1) if version == 2 else (c_bool * 1)(True)
    string = (c_char_p * 1)(b"x")
    tail = () if version == 2 else (c_size_t(1),)
    answers = {
        "Real": _raw(f, p + ("GetReal" if version == 2 else "GetFloat64"), refs, c_size_t(2), values,
                     *(() if version == 2 else (c_size_t(2),))),
        "Integer": _raw(f, p + ("GetInteger" if version == 2 else "GetInt32"), _vrs(vr["n_shape_solves"]),
                        c_size_t(1), integer, *tail),
        "Boolean": _raw(f, p + "GetBoolean", _vrs(vr["init_equilibrium"]), c_size_t(1), boolean, *tail),
        "String": _raw(f, p + "GetString", _vrs(vr["shape_model"]), c_size_t(1), string, *tail)}
    want = OK if kind == "python_fmi2" else ERROR
    assert answers == dict.fromkeys(answers, want), (answers, f.log)
    assert all(math.isnan(v) for v in values)
    assert (integer[0], bool(boolean[0]), string[0] or b"") == (0, False, b"")
    # the refusal names the initialization's reason too (mu = -1 here): a host showing one message sees why
    assert any("after a refused initialization (" in line and "no values (NaN)" in line and "parameter mu" in line
               for line in f.log), f.log
    assert _status(f.doStep, 0.0, 1e-3) == (DISCARD if kind == "python_fmi2" else ERROR)
    f.freeInstance()
