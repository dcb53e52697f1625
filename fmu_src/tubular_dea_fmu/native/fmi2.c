/* FMI 2.0 glue of the native FMU (model exchange and co-simulation in one binary): translates the
 * calls and statuses onto dea_instance, which holds the state machine and the values.
 *
 * The variables, their value references and start values come from tubular_dea_fmu.variables.VARIABLES through
 * the generated dea_variables.h; the modelDescription.xml is generated from the same table.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dea_instance.h"
#include "fmi2Functions.h"

typedef struct {
    DeaInstance *di;
    fmi2CallbackFunctions cb;
} Fmi2;  /* the logger needs the host's callbacks; the instance does not know FMI 2 */

static void logger(void *env, const char *name, DiStatus status, const char *category, const char *message) {
    const fmi2CallbackFunctions *cb = env;
    if (cb && cb->logger) cb->logger(cb->componentEnvironment, name, (fmi2Status)status, category, "%s", message);
}

/* Every call: the instance, then the call-sequence rules (dea_calls.h): a call on the wrong interface or
 * in the wrong phase answers Error with a message, changing nothing. */
#define INSTANCE(call)                                   \
    if (!comp) return fmi2Error;                     \
    DeaInstance *c = ((Fmi2 *)comp)->di;               \
    if (di_call(c, DI_CALL_##call) != DI_OK) return fmi2Error

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t n, const fmi2String cats[]) {
    INSTANCE(fmi2SetDebugLogging);
    (void)n; (void)cats;
    c->logging = loggingOn != 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)resources; (void)visible;
    if (!functions) return NULL;  /* no logger to tell */
    if (!instanceName) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, "", fmi2Error, "logStatusError",
                              "fmi2Instantiate: instanceName is NULL: refused");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        char text[160];  /* formatted here: a host's logger takes the text as its format (no % left in it) */
        snprintf(text, sizeof text, "fmi2Instantiate: fmuType %d is neither fmi2ModelExchange (0) nor "
                 "fmi2CoSimulation (1): refused", (int)fmuType);
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError", text);
        return NULL;
    }
    Fmi2 *f = calloc(1, sizeof *f);
    if (!f) return NULL;
    f->cb = *functions;
    f->di = di_new(instanceName, guid, fmuType == fmi2ModelExchange ? DI_ME : DI_CS, loggingOn, 0, logger, &f->cb);
    if (!f->di) { free(f); return NULL; }
    return f;
}

void fmi2FreeInstance(fmi2Component comp) {
    if (!comp) return;
    di_free(((Fmi2 *)comp)->di);
    free(comp);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    INSTANCE(fmi2SetupExperiment);
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    if (c->phase != DI_INSTANTIATED) return (fmi2Status)di_error(c, "%s", "fmi2SetupExperiment is allowed only "
                                                                 "after fmi2Instantiate");
    c->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    INSTANCE(fmi2EnterInitializationMode);
    return (fmi2Status)di_enter_initialization(c, c->time, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    INSTANCE(fmi2ExitInitializationMode);
    return (fmi2Status)di_exit_initialization(c, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component comp) { INSTANCE(fmi2Terminate); return (fmi2Status)di_terminate(c, "fmi2Terminate"); }

fmi2Status fmi2Reset(fmi2Component comp) {  /* allowed in every phase: no rule to check */
    if (!comp) return fmi2Error;
    di_reset(((Fmi2 *)comp)->di);
    return fmi2OK;
}

/* -- values ------------------------------------------------------------------------------ */
fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    INSTANCE(fmi2GetReal);
    return (fmi2Status)di_get_reals(c, vr, n, value, "fmi2GetReal");
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    INSTANCE(fmi2SetReal);
    return (fmi2Status)di_set_reals(c, vr, n, value, "fmi2SetReal");
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    INSTANCE(fmi2GetInteger);
    if (n && (!vr || !value)) return (fmi2Status)di_error(c, "%s", "fmi2GetInteger: NULL array");
    for (size_t i = 0; i < n; i++) {
        long long v = 0;  /* written with an Error too: 0 after a refused initialization */
        DiStatus s = di_get_integer(c, vr[i], DI_INT32, &v, "fmi2GetInteger");
        value[i] = (fmi2Integer)v;
        if (s != DI_OK) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    INSTANCE(fmi2SetInteger);
    if (n && (!vr || !value)) return (fmi2Status)di_error(c, "%s", "fmi2SetInteger: NULL array");
    for (size_t i = 0; i < n; i++)
        if (di_set_integer(c, vr[i], DI_INT32, value[i], "fmi2SetInteger") != DI_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    INSTANCE(fmi2GetBoolean);
    if (n && (!vr || !value)) return (fmi2Status)di_error(c, "%s", "fmi2GetBoolean: NULL array");
    for (size_t i = 0; i < n; i++)
        if (di_get_boolean(c, vr[i], &value[i], "fmi2GetBoolean") != DI_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    INSTANCE(fmi2SetBoolean);
    if (n && (!vr || !value)) return (fmi2Status)di_error(c, "%s", "fmi2SetBoolean: NULL array");
    for (size_t i = 0; i < n; i++)
        if (di_set_boolean(c, vr[i], value[i], "fmi2SetBoolean") != DI_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    INSTANCE(fmi2GetString);
    if (n && (!vr || !value)) return (fmi2Status)di_error(c, "%s", "fmi2GetString: NULL array");
    for (size_t i = 0; i < n; i++)
        if (di_get_string(c, vr[i], &value[i], "fmi2GetString") != DI_OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    INSTANCE(fmi2SetString);
    if (n && (!vr || !value)) return (fmi2Status)di_error(c, "%s", "fmi2SetString: NULL array");
    for (size_t i = 0; i < n; i++)
        if (di_set_string(c, vr[i], value[i], "fmi2SetString") != DI_OK) return fmi2Error;
    return fmi2OK;
}

/* -- FMU state ---------------------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    INSTANCE(fmi2GetFMUstate);
    return (fmi2Status)di_get_state(c, state, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    INSTANCE(fmi2SetFMUstate);
    return (fmi2Status)di_set_state(c, state, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    INSTANCE(fmi2FreeFMUstate);
    (void)c;
    di_free_state(state);
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    INSTANCE(fmi2SerializedFMUstateSize);
    if (!state || !size) return (fmi2Status)di_error(c, "%s", "fmi2SerializedFMUstateSize: NULL");
    *size = di_serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    INSTANCE(fmi2SerializeFMUstate);
    return (fmi2Status)di_serialize(c, state, (unsigned char *)bytes, size, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    INSTANCE(fmi2DeSerializeFMUstate);
    return (fmi2Status)di_deserialize(c, (const unsigned char *)bytes, size, state, "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference unknown[], size_t nu,
                                        const fmi2ValueReference known[], size_t nk, const fmi2Real dknown[],
                                        fmi2Real dunknown[]) {
    INSTANCE(fmi2GetDirectionalDerivative);
    return (fmi2Status)di_directional_derivative(c, unknown, nu, known, nk, dknown, dunknown,
                                                 "fmi2GetDirectionalDerivative");
}

/* -- model exchange ------------------------------------------------------------------------ */
fmi2Status fmi2EnterEventMode(fmi2Component comp) { INSTANCE(fmi2EnterEventMode); return (fmi2Status)di_running(c, "fmi2EnterEventMode"); }

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info) {
    INSTANCE(fmi2NewDiscreteStates);
    if (!info) return (fmi2Status)di_error(c, "%s", "fmi2NewDiscreteStates: NULL");
    memset(info, 0, sizeof *info);  /* no events: nothing discrete changes */
    return (fmi2Status)di_running(c, "fmi2NewDiscreteStates");
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp) {
    INSTANCE(fmi2EnterContinuousTimeMode);
    return (fmi2Status)di_running(c, "fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    INSTANCE(fmi2CompletedIntegratorStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (enterEventMode) *enterEventMode = fmi2False;
    if (terminateSimulation) *terminateSimulation = fmi2False;
    return (fmi2Status)di_running(c, "fmi2CompletedIntegratorStep");
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time) {
    INSTANCE(fmi2SetTime);
    if (!isfinite(time)) return (fmi2Status)di_error(c, "fmi2SetTime: time %g is not finite: refused", time);
    c->time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx) {
    INSTANCE(fmi2SetContinuousStates);
    return (fmi2Status)di_set_states(c, x, nx, "fmi2SetContinuousStates");
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real der[], size_t nx) {
    INSTANCE(fmi2GetDerivatives);
    return (fmi2Status)di_get_derivatives(c, der, nx, "fmi2GetDerivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real z[], size_t nz) {
    INSTANCE(fmi2GetEventIndicators);
    (void)z;
    return nz == 0 ? fmi2OK : (fmi2Status)di_error(c, "%s", "fmi2GetEventIndicators: the model has no event "
                                                   "indicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx) {
    INSTANCE(fmi2GetContinuousStates);
    return (fmi2Status)di_get_states(c, x, nx, "fmi2GetContinuousStates");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x_nominal[], size_t nx) {
    INSTANCE(fmi2GetNominalsOfContinuousStates);
    return (fmi2Status)di_get_nominals(c, x_nominal, nx, "fmi2GetNominalsOfContinuousStates");
}

/* -- co-simulation -------------------------------------------------------------------------- */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    INSTANCE(fmi2DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)di_do_step(c, t, h, "fmi2DoStep");
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    INSTANCE(fmi2CancelStep);
    return (fmi2Status)di_error(c, "%s", "fmi2CancelStep: steps are synchronous");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    INSTANCE(fmi2SetRealInputDerivatives);
    (void)vr; (void)n; (void)order; (void)value;
    return (fmi2Status)di_error(c, "%s", "fmi2SetRealInputDerivatives: inputs are held constant over a step "
                                "(canInterpolateInputs false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    INSTANCE(fmi2GetRealOutputDerivatives);
    (void)vr; (void)n; (void)order; (void)value;
    return (fmi2Status)di_error(c, "%s", "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder 0)");
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    INSTANCE(fmi2GetStatus);
    (void)s; (void)value;
    return (fmi2Status)di_error(c, "%s", "fmi2GetStatus: steps are synchronous, there is no pending status");
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    INSTANCE(fmi2GetRealStatus);
    if (s != fmi2LastSuccessfulTime || !value)
        return (fmi2Status)di_error(c, "%s", "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
    *value = c->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value) {
    INSTANCE(fmi2GetIntegerStatus);
    (void)s; (void)value;
    return (fmi2Status)di_error(c, "%s", "fmi2GetIntegerStatus: no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    INSTANCE(fmi2GetBooleanStatus);
    if (s != fmi2Terminated || !value) return (fmi2Status)di_error(c, "%s", "fmi2GetBooleanStatus: only "
                                                                   "fmi2Terminated");
    *value = c->terminal ? fmi2True : fmi2False;  /* after a Discard no smaller step avoids */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value) {
    INSTANCE(fmi2GetStringStatus);
    (void)s; (void)value;
    return (fmi2Status)di_error(c, "%s", "fmi2GetStringStatus: no string status");
}
