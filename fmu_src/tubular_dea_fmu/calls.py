"""Which FMI call is allowed on which interface and in which phase of an instance (issue 37, item 2).

One table, as Reference-FMUs keep it (a mask per function and one check): the native FMUs' C is generated
from it (``dea_calls.h``, by tubular_dea_build/native.py), and a call outside its row answers Error with a
message naming the call, the interface or the phase, and what is allowed, changing nothing.

The phases are the instance's (dea_instance.h's ``DiPhase``): ``running`` is everything between the end
of initialization and terminate (FMI's step mode, event mode and continuous-time mode: the model has no
events, so they are not told apart). ``failed`` is the phase after a refused initialization: there only
freeInstance and reset (and freeing FMU states) are allowed; the getters answer Error and write NaN, so
that a host that ignores statuses shows NaN, not a plausible value.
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


def allowed(name: str, interface: str, phase: str) -> bool:
    """Whether the call ``name`` is allowed on an instance of ``interface`` in ``phase``."""
    interfaces, phases = RULES[name]
    return interface in interfaces and phase in phases


def c_header() -> str:
    """dea_calls.h: the table as an X-macro of (call, interface mask, phase mask) for dea_instance.c."""
    lines = ["/* Generated by tubular_dea_build/native.py from tubular_dea_fmu/calls.py: do not edit. */",
             "#ifndef DEA_CALLS_H", "#define DEA_CALLS_H", "",
             "/* interfaces: 1 model exchange, 2 co-simulation; phases: bit k for DiPhase k */",
             "#define DEA_PHASE_NAMES {" + ", ".join(f'"{p}"' for p in PHASES) + "}",
             "#define DEA_CALLS(X) \\"]
    for name, (interfaces, phases) in RULES.items():
        imask = (1 if ME in interfaces else 0) | (2 if CS in interfaces else 0)
        pmask = sum(1 << PHASES.index(p) for p in phases)
        lines.append(f"    X({name}, {imask}, {pmask}) \\")
    return "\n".join(lines + ["", "#endif", ""])
