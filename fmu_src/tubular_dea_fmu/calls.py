"""Which FMI call is allowed on which interface and in which phase of an instance (issue 37, item 2).

One table, as Reference-FMUs keep it (a mask per function and one check): the native FMUs' C is generated
from it (``dea_calls.h``, by tubular_dea_build/native.py), and a call outside its row answers Error with a
message naming the call, the interface or the phase, and what is allowed, changing nothing.

The phases are the instance's (dea_instance.h's ``DiPhase``): ``running`` is everything between the end
of initialization and terminate (FMI's step mode, event mode and continuous-time mode: the model has no
events, so they are not told apart). ``failed`` is the phase after a refused initialization: there only
freeInstance and reset (and freeing FMU states) are allowed; the getters answer Error and write NaN, so
that a host that ignores statuses shows NaN, not a plausible value.

The Python FMUs consult the same table (issue 38, item 3): ``TubularDEAModel.check_call`` looks the call up
in :data:`ALLOWED` (one set per interface and phase: a set lookup on the OK path) and words a refusal with
:func:`refusal`, whose formats (:data:`REFUSED_INTERFACE` ...) the C's ``di_call`` prints too
(``dea_calls.h`` carries them). Which calls pythonfmu's and pythonfmu3's wrappers answer without asking
Python is said in the adapters (``TubularDEA.py``, ``TubularDEA_fmi3.py``).
"""
from __future__ import annotations

PHASES = ("instantiated", "initialization", "running", "terminated", "failed")
ME, CS = "ModelExchange", "CoSimulation"
BOTH = (ME, CS)
#: every phase but after a refused initialization
ALIVE = PHASES[:4]
ANY = PHASES
SETTABLE = ("instantiated", "initialization", "running")  # dea_instance.c's settable() says which variables


def _rows(prefix, names, interfaces, phases):
    return {f"{prefix}{n}": (interfaces, phases) for n in names}


_VALUES = ("Real", "Integer", "Boolean", "String")
_TYPES3 = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64",
           "Boolean", "String", "Binary", "Clock")

#: name -> (interfaces, phases)
RULES = {
    # -- FMI 2.0
    "fmi2SetDebugLogging": (BOTH, ALIVE),
    "fmi2SetupExperiment": (BOTH, ("instantiated",)),
    "fmi2EnterInitializationMode": (BOTH, ("instantiated",)),
    "fmi2ExitInitializationMode": (BOTH, ("initialization",)),
    "fmi2Terminate": (BOTH, ("running",)),
    **_rows("fmi2Get", _VALUES, BOTH, ANY),  # in failed: NaN (0, false, "") and Error
    **_rows("fmi2Set", _VALUES, BOTH, SETTABLE),
    "fmi2GetFMUstate": (BOTH, ALIVE), "fmi2SetFMUstate": (BOTH, ALIVE), "fmi2FreeFMUstate": (BOTH, ANY),
    "fmi2SerializedFMUstateSize": (BOTH, ALIVE), "fmi2SerializeFMUstate": (BOTH, ALIVE),
    "fmi2DeSerializeFMUstate": (BOTH, ALIVE),
    "fmi2GetDirectionalDerivative": (BOTH, ("running",)),
    **_rows("fmi2", ("EnterEventMode", "NewDiscreteStates", "EnterContinuousTimeMode", "CompletedIntegratorStep",
                     "SetContinuousStates", "GetDerivatives", "GetEventIndicators", "GetContinuousStates"),
            (ME,), ("running",)),
    "fmi2SetTime": ((ME,), SETTABLE),
    "fmi2GetNominalsOfContinuousStates": ((ME,), ALIVE),
    **_rows("fmi2", ("DoStep", "CancelStep", "SetRealInputDerivatives", "GetRealOutputDerivatives"), (CS,),
            ("running",)),
    **_rows("fmi2Get", ("Status", "RealStatus", "IntegerStatus", "BooleanStatus", "StringStatus"), (CS,),
            ("running", "terminated")),
    # -- FMI 3.0
    "fmi3SetDebugLogging": (BOTH, ALIVE),
    "fmi3EnterInitializationMode": (BOTH, ("instantiated",)),
    "fmi3ExitInitializationMode": (BOTH, ("initialization",)),
    "fmi3Terminate": (BOTH, ("running",)),
    **_rows("fmi3Get", _TYPES3, BOTH, ANY),
    **_rows("fmi3Set", _TYPES3, BOTH, SETTABLE),
    "fmi3GetFMUState": (BOTH, ALIVE), "fmi3SetFMUState": (BOTH, ALIVE), "fmi3FreeFMUState": (BOTH, ANY),
    "fmi3SerializedFMUStateSize": (BOTH, ALIVE), "fmi3SerializeFMUState": (BOTH, ALIVE),
    "fmi3DeserializeFMUState": (BOTH, ALIVE),
    "fmi3GetDirectionalDerivative": (BOTH, ("running",)), "fmi3GetAdjointDerivative": (BOTH, ("running",)),
    "fmi3GetNumberOfVariableDependencies": (BOTH, ALIVE), "fmi3GetVariableDependencies": (BOTH, ALIVE),
    "fmi3GetNumberOfEventIndicators": (BOTH, ALIVE), "fmi3GetNumberOfContinuousStates": (BOTH, ALIVE),
    **_rows("fmi3", ("EnterConfigurationMode", "ExitConfigurationMode", "GetIntervalDecimal",
                     "GetIntervalFraction", "GetShiftDecimal", "GetShiftFraction", "SetIntervalDecimal",
                     "SetIntervalFraction", "SetShiftDecimal", "SetShiftFraction", "ActivateModelPartition"),
            BOTH, ALIVE),
    # the model has no events: event mode is model exchange's only (hasEventMode false in co-simulation)
    **_rows("fmi3", ("EnterEventMode", "EvaluateDiscreteStates", "UpdateDiscreteStates", "EnterContinuousTimeMode",
                     "CompletedIntegratorStep", "SetTime", "SetContinuousStates", "GetContinuousStateDerivatives",
                     "GetEventIndicators", "GetContinuousStates"), (ME,), ("running",)),
    "fmi3GetNominalsOfContinuousStates": ((ME,), ALIVE),
    **_rows("fmi3", ("EnterStepMode", "DoStep", "GetOutputDerivatives"), (CS,), ("running",)),
}


#: The getters of the variables' values: allowed in every phase, but after a refused initialization (the
#: phase :data:`NO_VALUES_PHASE`) they have nothing to answer: Error, and NaN (0, false, "") written.
VALUE_GETTERS = frozenset([f"fmi2Get{t}" for t in _VALUES] + [f"fmi3Get{t}" for t in _TYPES3])
NO_VALUES_PHASE = "failed"

#: The refusals' messages, printf formats (``%s``: the call, then what each names; after a refused
#: initialization, its reason: a host that shows a call's message only, or a step's, sees why); the C's di_call and
#: refused_before print them (dea_calls.h), :func:`refusal` fills them for the Python FMUs.
REFUSED_INTERFACE = "%s: a %s call, and this instance was instantiated for %s: refused, nothing changed"
REFUSED_AFTER_FAILURE = "%s after a refused initialization (%s): only FreeInstance and Reset are allowed"
REFUSED_PHASE = "%s in the %s phase: allowed only in %s; refused, nothing changed"
NO_VALUES = "%s after a refused initialization (%s): no values (NaN)"
#: how the messages name an interface: the call's kind, and the instance's
CALL_KIND = {ME: "model-exchange", CS: "co-simulation"}
INSTANCE_KIND = {ME: "model exchange", CS: "co-simulation"}


def allowed(name: str, interface: str, phase: str) -> bool:
    """Whether the call ``name`` is allowed on an instance of ``interface`` in ``phase``."""
    interfaces, phases = RULES[name]
    return interface in interfaces and phase in phases


def _allowed_sets():
    """(interface, phase) -> the calls that answer there (a getter after a refused initialization does not).
    The interface None: an instance that does not know its interface (the phase alone decides)."""
    sets = {}
    for interface in (ME, CS, None):
        for phase in PHASES:
            sets[interface, phase] = frozenset(
                name for name, (interfaces, phases) in RULES.items()
                if (interface is None or interface in interfaces) and phase in phases
                and not (phase == NO_VALUES_PHASE and name in VALUE_GETTERS))
    return sets


#: (interface, phase) -> frozenset of the call names allowed there (what ``check_call`` looks up)
ALLOWED = _allowed_sets()


def refusal(name: str, interface: str | None, phase: str, why: str = "") -> str | None:
    """The message of the call ``name`` refused on an instance of ``interface`` (None: unknown, not checked) in
    ``phase``, as the native FMUs' di_call (and refused_before, for a getter without values) word it; None
    where it is allowed; ``why``: the initialization's refusal, in the failed phase. Built only for a refusal: the
    OK path is :data:`ALLOWED`'s lookup."""
    interfaces, phases = RULES[name]
    if interface is not None and interface not in interfaces:
        return REFUSED_INTERFACE % (name, CALL_KIND[ME if ME in interfaces else CS], INSTANCE_KIND[interface])
    if phase in phases:
        return NO_VALUES % (name, why) if phase == NO_VALUES_PHASE and name in VALUE_GETTERS else None
    if phase == "failed":
        return REFUSED_AFTER_FAILURE % (name, why)
    return REFUSED_PHASE % (name, phase, ", ".join(p for p in PHASES if p in phases))


def _c_string(text: str) -> str:
    assert all(32 <= ord(ch) < 127 and ch not in '"\\' for ch in text), text
    return f'"{text}"'


def c_header() -> str:
    """dea_calls.h: the table as an X-macro of (call, interface mask, phase mask) for dea_instance.c."""
    lines = ["/* Generated by tubular_dea_build/native.py from tubular_dea_fmu/calls.py: do not edit. */",
             "#ifndef DEA_CALLS_H", "#define DEA_CALLS_H", "",
             "/* interfaces: 1 model exchange, 2 co-simulation; phases: bit k for DiPhase k */",
             "#define DEA_PHASE_NAMES {" + ", ".join(f'"{p}"' for p in PHASES) + "}",
             "/* the refusals' messages (printf formats; tubular_dea_fmu.calls.refusal fills the same for Python) */",
             *(f"#define DEA_{n} {_c_string(globals()[n])}"
               for n in ("REFUSED_INTERFACE", "REFUSED_AFTER_FAILURE", "REFUSED_PHASE", "NO_VALUES")),
             "#define DEA_CALLS(X) \\"]
    for name, (interfaces, phases) in RULES.items():
        imask = (1 if ME in interfaces else 0) | (2 if CS in interfaces else 0)
        pmask = sum(1 << PHASES.index(p) for p in phases)
        lines.append(f"    X({name}, {imask}, {pmask}) \\")
    return "\n".join(lines + ["", "#endif", ""])
