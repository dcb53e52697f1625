/* FMI 3.0 glue of the native FMU (model exchange and co-simulation in one binary): translates the
 * calls and statuses onto dea_instance, which holds the state machine and the values.
 *
 * Types: the Reals are Float64, n_shape_solves is Int32, shape_model and electrical_model are Strings
 * (item names, as in the Python FMUs), init_equilibrium is Boolean; time is value reference 0. Every other
 * type, clocks and scheduled execution answer fmi3Error with a message.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dea_instance.h"
#include "fmi3Functions.h"

typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Host;

typedef struct {
    DeaInstance *di;
    Host host;
} Fmi3;

static void logger(void *env, const char *name, DiStatus status, const char *category, const char *message) {
    const Host *h = env;
    (void)name;
    if (h && h->log) h->log(h->env, (fmi3Status)status, category, message);
}

/* Every call: the instance, then the call-sequence rules (dea_calls.h): a call on the wrong interface or
 * in the wrong phase answers Error with a message, changing nothing. */
#define INSTANCE(call)                                   \
    if (!instance) return fmi3Error;                     \
    DeaInstance *c = ((Fmi3 *)instance)->di;               \
    if (di_call(c, DI_CALL_##call) != DI_OK) return fmi3Error

static fmi3Instance instantiate(fmi3String name, fmi3String token, int interface, fmi3Boolean loggingOn,
                                fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    if (!name) return NULL;
    Fmi3 *f = calloc(1, sizeof *f);
    if (!f) return NULL;
    f->host.env = env;
    f->host.log = log;
    f->di = di_new(name, token, interface, loggingOn, 1, logger, &f->host);
    if (!f->di) { free(f); return NULL; }
    return f;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t n, const fmi3String cats[]) {
    INSTANCE(fmi3SetDebugLogging);
    (void)n; (void)cats;
    c->logging = loggingOn != 0;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)resourcePath; (void)visible;
    return instantiate(instanceName, instantiationToken, DI_ME, loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (eventModeUsed) {  /* hasEventMode is false: the model has no events */
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                                   "fmi3InstantiateCoSimulation: eventModeUsed, but the FMU has no event mode");
        return NULL;
    }
    return instantiate(instanceName, instantiationToken, DI_CS, loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                               "scheduled execution is not provided: use model exchange or co-simulation");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    if (!instance) return;
    di_free(((Fmi3 *)instance)->di);
    free(instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    INSTANCE(fmi3EnterInitializationMode);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    return (fmi3Status)di_enter_initialization(c, startTime, "fmi3EnterInitializationMode");
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    INSTANCE(fmi3ExitInitializationMode);
    return (fmi3Status)di_exit_initialization(c, "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { INSTANCE(fmi3EnterEventMode); return (fmi3Status)di_running(c, "fmi3EnterEventMode"); }
fmi3Status fmi3Terminate(fmi3Instance instance) { INSTANCE(fmi3Terminate); return (fmi3Status)di_terminate(c, "fmi3Terminate"); }
fmi3Status fmi3Reset(fmi3Instance instance) {  /* allowed in every phase: no rule to check */
    if (!instance) return fmi3Error;
    di_reset(((Fmi3 *)instance)->di);
    return fmi3OK;
}

/* -- values ------------------------------------------------------------------------------ */
static fmi3Status counts(DeaInstance *c, size_t nvr, size_t nValues, const char *fn) {
    return nvr == nValues ? fmi3OK : (fmi3Status)di_error(c, "%s: %zu values for %zu scalar variables", fn, nValues,
                                                          nvr);
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nValues) {
    INSTANCE(fmi3GetFloat64);
    if (counts(c, nvr, nValues, "fmi3GetFloat64") != fmi3OK) return fmi3Error;
    return (fmi3Status)di_get_reals(c, vr, nvr, values, "fmi3GetFloat64");
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    INSTANCE(fmi3SetFloat64);
    if (counts(c, nvr, nValues, "fmi3SetFloat64") != fmi3OK) return fmi3Error;
    return (fmi3Status)di_set_reals(c, vr, nvr, values, "fmi3SetFloat64");
}

#define GET_INTEGER(Name, Type, kinds)                                                                          \
    fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, Type values[],     \
                             size_t nValues) {                                                                  \
        INSTANCE(fmi3Get##Name);                                                                                                 \
        if (counts(c, nvr, nValues, "fmi3Get" #Name) != fmi3OK) return fmi3Error;                               \
        if (nvr && (!vr || !values)) return (fmi3Status)di_error(c, "%s", "fmi3Get" #Name ": NULL array");      \
        for (size_t i = 0; i < nvr; i++) {                                                                      \
            long long v = 0; /* written with an Error too: 0 after a refused initialization */                 \
            DiStatus s = di_get_integer(c, vr[i], kinds, &v, "fmi3Get" #Name);                                  \
            values[i] = (Type)v;                                                                                \
            if (s != DI_OK) return fmi3Error;                                                                   \
        }                                                                                                       \
        return fmi3OK;                                                                                          \
    }                                                                                                           \
    fmi3Status fmi3Set##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,                  \
                             const Type values[], size_t nValues) {                                             \
        INSTANCE(fmi3Set##Name);                                                                                                 \
        if (counts(c, nvr, nValues, "fmi3Set" #Name) != fmi3OK) return fmi3Error;                               \
        if (nvr && (!vr || !values)) return (fmi3Status)di_error(c, "%s", "fmi3Set" #Name ": NULL array");      \
        for (size_t i = 0; i < nvr; i++)                                                                        \
            if (di_set_integer(c, vr[i], kinds, (long long)values[i], "fmi3Set" #Name) != DI_OK)                \
                return fmi3Error;                                                                               \
        return fmi3OK;                                                                                          \
    }

GET_INTEGER(Int32, fmi3Int32, DI_INT32)

/* The types the model has no variable of: every call with variables is an Error. */
#define NO_VARIABLES(Name, Type)                                                                                \
    fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, Type values[],     \
                             size_t nValues) {                                                                  \
        INSTANCE(fmi3Get##Name);                                                                                                 \
        (void)vr; (void)values; (void)nValues;                                                                  \
        return nvr ? (fmi3Status)di_error(c, "%s", "fmi3Get" #Name ": the FMU has no variable of this type")    \
                   : fmi3OK;                                                                                    \
    }                                                                                                           \
    fmi3Status fmi3Set##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,                  \
                             const Type values[], size_t nValues) {                                             \
        INSTANCE(fmi3Set##Name);                                                                                                 \
        (void)vr; (void)values; (void)nValues;                                                                  \
        return nvr ? (fmi3Status)di_error(c, "%s", "fmi3Set" #Name ": the FMU has no variable of this type")    \
                   : fmi3OK;                                                                                    \
    }

NO_VARIABLES(Float32, fmi3Float32)
NO_VARIABLES(Int8, fmi3Int8)
NO_VARIABLES(UInt8, fmi3UInt8)
NO_VARIABLES(Int16, fmi3Int16)
NO_VARIABLES(UInt16, fmi3UInt16)
NO_VARIABLES(UInt32, fmi3UInt32)
NO_VARIABLES(Int64, fmi3Int64)
NO_VARIABLES(UInt64, fmi3UInt64)

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3String values[],
                         size_t nValues) {
    INSTANCE(fmi3GetString);
    if (counts(c, nvr, nValues, "fmi3GetString") != fmi3OK) return fmi3Error;
    if (nvr && (!vr || !values)) return (fmi3Status)di_error(c, "%s", "fmi3GetString: NULL array");
    for (size_t i = 0; i < nvr; i++)
        if (di_get_string(c, vr[i], &values[i], "fmi3GetString") != DI_OK) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3String values[],
                         size_t nValues) {
    INSTANCE(fmi3SetString);
    if (counts(c, nvr, nValues, "fmi3SetString") != fmi3OK) return fmi3Error;
    if (nvr && (!vr || !values)) return (fmi3Status)di_error(c, "%s", "fmi3SetString: NULL array");
    for (size_t i = 0; i < nvr; i++)
        if (di_set_string(c, vr[i], values[i], "fmi3SetString") != DI_OK) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean values[],
                          size_t nValues) {
    INSTANCE(fmi3GetBoolean);
    if (counts(c, nvr, nValues, "fmi3GetBoolean") != fmi3OK) return fmi3Error;
    if (nvr && (!vr || !values)) return (fmi3Status)di_error(c, "%s", "fmi3GetBoolean: NULL array");
    for (size_t i = 0; i < nvr; i++) {
        int v = 0;  /* written with an Error too: false after a refused initialization */
        DiStatus s = di_get_boolean(c, vr[i], &v, "fmi3GetBoolean");
        values[i] = v != 0;
        if (s != DI_OK) return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues) {
    INSTANCE(fmi3SetBoolean);
    if (counts(c, nvr, nValues, "fmi3SetBoolean") != fmi3OK) return fmi3Error;
    if (nvr && (!vr || !values)) return (fmi3Status)di_error(c, "%s", "fmi3SetBoolean: NULL array");
    for (size_t i = 0; i < nvr; i++)
        if (di_set_boolean(c, vr[i], values[i], "fmi3SetBoolean") != DI_OK) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    INSTANCE(fmi3GetBinary);
    (void)vr; (void)valueSizes; (void)values; (void)nValues;
    return nvr ? (fmi3Status)di_error(c, "%s", "fmi3GetBinary: the FMU has no Binary variables") : fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    INSTANCE(fmi3SetBinary);
    (void)vr; (void)valueSizes; (void)values; (void)nValues;
    return nvr ? (fmi3Status)di_error(c, "%s", "fmi3SetBinary: the FMU has no Binary variables") : fmi3OK;
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    INSTANCE(fmi3GetClock);
    (void)vr; (void)values;
    return nvr ? (fmi3Status)di_error(c, "%s", "fmi3GetClock: the FMU has no clocks") : fmi3OK;
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    INSTANCE(fmi3SetClock);
    (void)vr; (void)values;
    return nvr ? (fmi3Status)di_error(c, "%s", "fmi3SetClock: the FMU has no clocks") : fmi3OK;
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr, size_t *n) {
    INSTANCE(fmi3GetNumberOfVariableDependencies);
    (void)vr; (void)n;
    return (fmi3Status)di_error(c, "%s", "fmi3GetNumberOfVariableDependencies: not provided "
                                "(providesPerElementDependencies false; see ModelStructure)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    INSTANCE(fmi3GetVariableDependencies);
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return (fmi3Status)di_error(c, "%s", "fmi3GetVariableDependencies: not provided "
                                "(providesPerElementDependencies false; see ModelStructure)");
}

/* -- FMU state ---------------------------------------------------------------------------- */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state) {
    INSTANCE(fmi3GetFMUState);
    return (fmi3Status)di_get_state(c, state, "fmi3GetFMUState");
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) {
    INSTANCE(fmi3SetFMUState);
    return (fmi3Status)di_set_state(c, state, "fmi3SetFMUState");
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state) {
    INSTANCE(fmi3FreeFMUState);
    (void)c;
    di_free_state(state);
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size) {
    INSTANCE(fmi3SerializedFMUStateSize);
    if (!state || !size) return (fmi3Status)di_error(c, "%s", "fmi3SerializedFMUStateSize: NULL");
    *size = di_serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte bytes[], size_t size) {
    INSTANCE(fmi3SerializeFMUState);
    return (fmi3Status)di_serialize(c, state, bytes, size, "fmi3SerializeFMUState");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte bytes[], size_t size, fmi3FMUState *state) {
    INSTANCE(fmi3DeserializeFMUState);
    return (fmi3Status)di_deserialize(c, bytes, size, state, "fmi3DeserializeFMUState");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    INSTANCE(fmi3GetDirectionalDerivative);
    if (nSeed != nKnowns || nSensitivity != nUnknowns)
        return (fmi3Status)di_error(c, "%s", "fmi3GetDirectionalDerivative: one seed per known and one sensitivity "
                                    "per unknown (all variables are scalars)");
    return (fmi3Status)di_directional_derivative(c, unknowns, nUnknowns, knowns, nKnowns, seed, sensitivity,
                                                 "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    INSTANCE(fmi3GetAdjointDerivative);
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return (fmi3Status)di_error(c, "%s", "fmi3GetAdjointDerivative: not provided (providesAdjointDerivatives "
                                "false; the directional derivatives are)");
}

/* -- clocks, configuration: none -------------------------------------------------------------- */
#define NO_CLOCKS(call)                                                                            \
    INSTANCE(call);                                                                                \
    return (fmi3Status)di_error(c, "%s", #call ": the FMU has no clocks and no structural parameters")

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { NO_CLOCKS(fmi3EnterConfigurationMode); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { NO_CLOCKS(fmi3ExitConfigurationMode); }

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)n; (void)intervals; (void)qualifiers;
    NO_CLOCKS(fmi3GetIntervalDecimal);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions; (void)qualifiers;
    NO_CLOCKS(fmi3GetIntervalFraction);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 shifts[]) {
    (void)vr; (void)n; (void)shifts;
    NO_CLOCKS(fmi3GetShiftDecimal);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    NO_CLOCKS(fmi3GetShiftFraction);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 intervals[]) {
    (void)vr; (void)n; (void)intervals;
    NO_CLOCKS(fmi3SetIntervalDecimal);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    NO_CLOCKS(fmi3SetIntervalFraction);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                               const fmi3Float64 shifts[]) {
    (void)vr; (void)n; (void)shifts;
    NO_CLOCKS(fmi3SetShiftDecimal);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    NO_CLOCKS(fmi3SetShiftFraction);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    NO_CLOCKS(fmi3ActivateModelPartition);
}

/* -- events: the model has none ---------------------------------------------------------------- */
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    INSTANCE(fmi3EvaluateDiscreteStates);
    return (fmi3Status)di_running(c, "fmi3EvaluateDiscreteStates");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    INSTANCE(fmi3UpdateDiscreteStates);
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = fmi3False;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = fmi3False;
    if (nextEventTimeDefined) *nextEventTimeDefined = fmi3False;
    if (nextEventTime) *nextEventTime = 0.0;
    return (fmi3Status)di_running(c, "fmi3UpdateDiscreteStates");
}

/* -- model exchange ------------------------------------------------------------------------ */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    INSTANCE(fmi3EnterContinuousTimeMode);
    return (fmi3Status)di_running(c, "fmi3EnterContinuousTimeMode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    INSTANCE(fmi3CompletedIntegratorStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (enterEventMode) *enterEventMode = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    return (fmi3Status)di_running(c, "fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    INSTANCE(fmi3SetTime);
    if (!isfinite(time)) return (fmi3Status)di_error(c, "fmi3SetTime: time %g is not finite: refused", time);
    c->time = time;
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t nx) {
    INSTANCE(fmi3SetContinuousStates);
    return (fmi3Status)di_set_states(c, x, nx, "fmi3SetContinuousStates");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 der[], size_t nx) {
    INSTANCE(fmi3GetContinuousStateDerivatives);
    return (fmi3Status)di_get_derivatives(c, der, nx, "fmi3GetContinuousStateDerivatives");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 z[], size_t nz) {
    INSTANCE(fmi3GetEventIndicators);
    (void)z;
    return nz == 0 ? fmi3OK : (fmi3Status)di_error(c, "%s", "fmi3GetEventIndicators: the model has no event "
                                                   "indicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t nx) {
    INSTANCE(fmi3GetContinuousStates);
    return (fmi3Status)di_get_states(c, x, nx, "fmi3GetContinuousStates");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nx) {
    INSTANCE(fmi3GetNominalsOfContinuousStates);
    return (fmi3Status)di_get_nominals(c, nominals, nx, "fmi3GetNominalsOfContinuousStates");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) {
    INSTANCE(fmi3GetNumberOfEventIndicators);
    if (!n) return (fmi3Status)di_error(c, "%s", "fmi3GetNumberOfEventIndicators: NULL");
    *n = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) {
    INSTANCE(fmi3GetNumberOfContinuousStates);
    if (!n) return (fmi3Status)di_error(c, "%s", "fmi3GetNumberOfContinuousStates: NULL");
    *n = DEA_N_STATES;  /* the declared states (dea_variables.h) */
    return fmi3OK;
}

/* -- co-simulation -------------------------------------------------------------------------- */
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { INSTANCE(fmi3EnterStepMode); return (fmi3Status)di_running(c, "fmi3EnterStepMode"); }

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    INSTANCE(fmi3GetOutputDerivatives);
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
    return (fmi3Status)di_error(c, "%s", "fmi3GetOutputDerivatives: not provided (maxOutputDerivativeOrder 0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    INSTANCE(fmi3DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    fmi3Status s = (fmi3Status)di_do_step(c, currentCommunicationPoint, communicationStepSize, "fmi3DoStep");
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = s == fmi3Discard && c->terminal ? fmi3True : fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = c->time;
    return s;
}
