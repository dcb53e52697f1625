/* FMI 2.0 glue of the native FMU (model exchange and co-simulation in one binary) over dea_model.
 *
 * The variables, their value references and start values come from fmu_common.VARIABLES through
 * the generated dea_variables.h; the modelDescription.xml is generated from the same table.
 * Calls in the wrong state, unknown value references and misuse get fmi2Error with a message,
 * never a crash; a step the physics cannot take gets fmi2Discard and keeps the last good state.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dea_model.h"
#include "dea_variables.h"
#include "fmi2Functions.h"

enum Phase { INSTANTIATED, INITIALIZATION, RUNNING, TERMINATED, FAILED };

typedef struct {
    DeaModel m;
    double time;
    enum Phase phase;
    fmi2Type type;
    int logging, warned_rmin;
    char name[128];
    fmi2CallbackFunctions cb;
} Instance;

typedef struct {  /* an FMU state: the model's values (the surrogate's patches are the instance's own) */
    DeaModel m;
    double time;
    enum Phase phase;
} State;

static void logf_(Instance *c, fmi2Status status, const char *category, const char *fmt, ...) {
    if (!c->cb.logger || (!c->logging && status < fmi2Warning)) return;
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    c->cb.logger(c->cb.componentEnvironment, c->name, status, category, "%s", buf);
}

static fmi2Status error(Instance *c, const char *fmt, const char *what) {
    logf_(c, fmi2Error, "logStatusError", fmt, what);
    return fmi2Error;
}

#define INSTANCE(fn)                                                     \
    Instance *c = (Instance *)comp;                                      \
    if (!c) return fmi2Error;                                            \
    (void)fn

static fmi2Status model_status(Instance *c, DeaResult r, const char *what) {
    switch (r) {
    case DEA_OK: return fmi2OK;
    case DEA_INVALID:
        logf_(c, fmi2Error, "logStatusError", "%s: %s", what, c->m.message);
        return fmi2Error;
    default:
        logf_(c, fmi2Discard, "logStatusDiscard", "%s rejected, state kept: %s", what, c->m.message);
        return fmi2Discard;
    }
}

/* -- instance ---------------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t n, const fmi2String cats[]) {
    INSTANCE(cats);
    (void)n;
    c->logging = loggingOn != 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)resources;
    (void)visible;
    if (!functions || !instanceName) return NULL;
    Instance tmp;
    memset(&tmp, 0, sizeof tmp);
    tmp.cb = *functions;
    snprintf(tmp.name, sizeof tmp.name, "%s", instanceName);
    if (!guid || strcmp(guid, DEA_GUID) != 0) {
        tmp.logging = 1;
        logf_(&tmp, fmi2Error, "logStatusError", "wrong GUID %s: this FMU is %s", guid ? guid : "(null)", DEA_GUID);
        return NULL;
    }
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    *c = tmp;
    c->type = fmuType;
    c->logging = loggingOn != 0;
    dea_defaults(&c->m);
    c->phase = INSTANTIATED;
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!c) return;
    dea_free(&c->m);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    INSTANCE(tolDefined);
    (void)tol; (void)stopDefined; (void)stop;
    if (c->phase != INSTANTIATED) return error(c, "%s", "fmi2SetupExperiment is allowed only after fmi2Instantiate");
    c->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    INSTANCE(0);
    if (c->phase != INSTANTIATED) return error(c, "%s", "fmi2EnterInitializationMode is allowed only once, after fmi2Instantiate");
    c->phase = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    INSTANCE(0);
    if (c->phase != INITIALIZATION) return error(c, "%s", "fmi2ExitInitializationMode outside initialization mode");
    DeaResult r = dea_initialize(&c->m);
    if (r != DEA_OK) {
        c->phase = FAILED;
        logf_(c, fmi2Error, "logStatusError", "%s", c->m.message);
        return fmi2Error;
    }
    c->phase = RUNNING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    INSTANCE(0);
    if (c->phase != RUNNING && c->phase != FAILED) return error(c, "%s", "fmi2Terminate before initialization");
    c->phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    INSTANCE(0);
    dea_free(&c->m);
    dea_defaults(&c->m);
    c->phase = INSTANTIATED;
    c->time = 0.0;
    return fmi2OK;
}

/* -- values ------------------------------------------------------------------------------ */
static double spring_force(Instance *c) {  /* F_el: no force outside the domain (as the Python FMUs) */
    double F;
    if (c->phase != RUNNING) return 0.0;
    return dea_force(&c->m, c->m.x1, dea_membrane_voltage(&c->m, c->m.phi, c->m.u), &F) == DEA_OK ? F : 0.0;
}

static double r_min(Instance *c) {
    DeaModel *m = &c->m;
    if (c->phase != RUNNING || m->shape_model == DEA_CYLINDER) return m->R;
    if (m->shape_model == DEA_UNIAXIAL) {
        double lam = m->x1 * m->inv_L, phi = dea_membrane_voltage(m, m->phi, m->u), e = m->k_e * phi * phi;
        double a = 1.0 - e * lam * lam;
        return a > 0.0 ? m->R * fmin(1.0, sqrt(1.0 / sqrt(lam * lam * a))) : m->R;
    }
    if (!c->warned_rmin) {
        c->warned_rmin = 1;
        logf_(c, fmi2Warning, "logStatusWarning", "%s", "r_min needs the exact shape, which the native FMU does not "
              "solve: it reads as NaN (the Python FMUs compute it)");
    }
    return NAN;
}

static double *real_ref(Instance *c, fmi2ValueReference vr) {
    DeaModel *m = &c->m;
    switch (vr) {
    case VR_u: return &m->u; case VR_F_ext: return &m->F_ext;
    case VR_x1: return &m->x1; case VR_v: return &m->v; case VR_phi: return &m->phi;
    case VR_R: return &m->R; case VR_H: return &m->H; case VR_L: return &m->L; case VR_mu: return &m->mu;
    case VR_eps: return &m->eps; case VR_m: return &m->m; case VR_c: return &m->c; case VR_tau: return &m->tau;
    case VR_g: return &m->g; case VR_x1_0: return &m->x1_0; case VR_v_0: return &m->v_0;
    case VR_phi_0: return &m->phi_0; case VR_cs_tolerance: return &m->cs_tolerance;
    case VR_shape_rtol: return &m->shape_rtol;
    default: return NULL;
    }
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    INSTANCE(0);
    if (n && (!vr || !value)) return error(c, "%s", "fmi2GetReal: NULL array");
    double der[3] = {0.0, 0.0, 0.0};
    int have_der = 0;
    for (size_t i = 0; i < n; i++) {
        double *p = real_ref(c, vr[i]);
        if (vr[i] == VR_phi) value[i] = dea_membrane_voltage(&c->m, c->m.phi, c->m.u);
        else if (p) value[i] = *p;
        else if (vr[i] == VR_F_el) value[i] = spring_force(c);
        else if (vr[i] == VR_stretch) value[i] = c->m.x1 / c->m.L;
        else if (vr[i] == VR_r_min) value[i] = r_min(c);
        else if (vr[i] == VR_der_x1 || vr[i] == VR_der_v || vr[i] == VR_der_phi) {
            if (!have_der) { if (c->phase == RUNNING) dea_derivatives(&c->m, der); have_der = 1; }
            value[i] = der[vr[i] - VR_der_x1];
        } else {
            logf_(c, fmi2Error, "logStatusError", "fmi2GetReal: %u is not the value reference of a Real", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

static int is_parameter(fmi2ValueReference vr) {
    return (vr >= VR_R && vr <= VR_g) || (vr >= VR_x1_0 && vr <= VR_shape_rtol) || vr == VR_shape_model ||
           vr == VR_electrical_model || vr == VR_init_equilibrium;
}

static fmi2Status settable(Instance *c, fmi2ValueReference vr, const char *fn) {
    if (c->phase == TERMINATED || c->phase == FAILED) {
        logf_(c, fmi2Error, "logStatusError", "%s after fmi2Terminate or a failed initialization", fn);
        return fmi2Error;
    }
    if (is_parameter(vr) && c->phase == RUNNING) {
        logf_(c, fmi2Error, "logStatusError", "%s: value reference %u is a fixed parameter: set it before "
              "fmi2ExitInitializationMode", fn, vr);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    INSTANCE(0);
    if (n && (!vr || !value)) return error(c, "%s", "fmi2SetReal: NULL array");
    for (size_t i = 0; i < n; i++) {
        double *p = real_ref(c, vr[i]);
        if (!p || vr[i] == VR_x1 || vr[i] == VR_v || vr[i] == VR_phi) {
            logf_(c, fmi2Error, "logStatusError", "fmi2SetReal: %u is not an input or parameter Real (states are "
                  "set with fmi2SetContinuousStates)", vr[i]);
            return fmi2Error;
        }
        if (settable(c, vr[i], "fmi2SetReal") != fmi2OK) return fmi2Error;
        *p = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    INSTANCE(0);
    if (n && (!vr || !value)) return error(c, "%s", "fmi2GetInteger: NULL array");
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_shape_model) value[i] = c->m.shape_model;
        else if (vr[i] == VR_electrical_model) value[i] = c->m.electrical_model;
        else if (vr[i] == VR_n_shape_solves) value[i] = 0;  /* the native FMU never solves the shape */
        else {
            logf_(c, fmi2Error, "logStatusError", "fmi2GetInteger: %u is not the value reference of an Integer or "
                  "Enumeration", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    INSTANCE(0);
    if (n && (!vr || !value)) return error(c, "%s", "fmi2SetInteger: NULL array");
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_shape_model && vr[i] != VR_electrical_model) {
            logf_(c, fmi2Error, "logStatusError", "fmi2SetInteger: %u is not a settable Integer or Enumeration", vr[i]);
            return fmi2Error;
        }
        if (settable(c, vr[i], "fmi2SetInteger") != fmi2OK) return fmi2Error;
        *(vr[i] == VR_shape_model ? &c->m.shape_model : &c->m.electrical_model) = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    INSTANCE(0);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_init_equilibrium) return error(c, "%s", "fmi2GetBoolean: not the value reference of a Boolean");
        value[i] = c->m.init_equilibrium;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    INSTANCE(0);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_init_equilibrium) return error(c, "%s", "fmi2SetBoolean: not the value reference of a Boolean");
        if (settable(c, vr[i], "fmi2SetBoolean") != fmi2OK) return fmi2Error;
        c->m.init_equilibrium = value[i] != 0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    INSTANCE(vr); (void)value;
    return n ? error(c, "%s", "fmi2GetString: the native FMU has no String variables") : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    INSTANCE(vr); (void)value;
    return n ? error(c, "%s", "fmi2SetString: the native FMU has no String variables (shape_model and "
                     "electrical_model are Enumerations)") : fmi2OK;
}

/* -- FMU state ---------------------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    INSTANCE(0);
    if (!state) return error(c, "%s", "fmi2GetFMUstate: NULL");
    State *s = *state ? (State *)*state : calloc(1, sizeof *s);
    if (!s) return error(c, "%s", "fmi2GetFMUstate: out of memory");
    s->m = c->m;
    s->m.sur = NULL;
    s->time = c->time;
    s->phase = c->phase;
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    INSTANCE(0);
    if (!state) return error(c, "%s", "fmi2SetFMUstate: NULL state");
    const State *s = (const State *)state;
    DeaSurrogate *own = c->m.sur;
    if (s->m.shape_model != c->m.shape_model || s->m.L != c->m.L || s->m.R != c->m.R)
        return error(c, "%s", "fmi2SetFMUstate: the state belongs to another geometry or shape model");
    c->m = s->m;
    c->m.sur = own;
    c->time = s->time;
    c->phase = s->phase;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    INSTANCE(0);
    if (state) { free(*state); *state = NULL; }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    INSTANCE(state);
    *size = sizeof(State) + sizeof(unsigned);
    return fmi2OK;
}

static const unsigned MAGIC = 0x44454132u;  /* "DEA2" */

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    INSTANCE(0);
    if (!state || size < sizeof(State) + sizeof MAGIC) return error(c, "%s", "fmi2SerializeFMUstate: bad state or size");
    memcpy(bytes, &MAGIC, sizeof MAGIC);
    memcpy(bytes + sizeof MAGIC, state, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    INSTANCE(0);
    unsigned magic;
    if (!bytes || size != sizeof(State) + sizeof magic) return error(c, "%s", "fmi2DeSerializeFMUstate: wrong size");
    memcpy(&magic, bytes, sizeof magic);
    if (magic != MAGIC) return error(c, "%s", "fmi2DeSerializeFMUstate: not a state of this FMU");
    State *s = calloc(1, sizeof *s);
    if (!s) return error(c, "%s", "fmi2DeSerializeFMUstate: out of memory");
    memcpy(s, bytes + sizeof magic, sizeof *s);
    s->m.sur = NULL;
    *state = s;
    return fmi2OK;
}

/* -- directional derivatives (eqs 29-31 differentiated; the spring's gradient) ---------------- */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference unknown[], size_t nu,
                                        const fmi2ValueReference known[], size_t nk, const fmi2Real dknown[],
                                        fmi2Real dunknown[]) {
    INSTANCE(0);
    if (c->phase != RUNNING) return error(c, "%s", "fmi2GetDirectionalDerivative before initialization");
    DeaModel *m = &c->m;
    int ideal = m->electrical_model == DEA_IDEAL;
    double F, Fx, Fp;
    if (dea_force_gradient(m, m->x1, dea_membrane_voltage(m, m->phi, m->u), &F, &Fx, &Fp) != DEA_OK) Fx = Fp = 0.0;
    /* seeds of the knowns: states x1, v, phi and inputs u, F_ext */
    double dx = 0, dv = 0, dphi = 0, du = 0, dF = 0;
    for (size_t j = 0; j < nk; j++) {
        switch (known[j]) {
        case VR_x1: dx = dknown[j]; break;
        case VR_v: dv = dknown[j]; break;
        case VR_phi: dphi = dknown[j]; break;
        case VR_u: du = dknown[j]; break;
        case VR_F_ext: dF = dknown[j]; break;
        default: return error(c, "%s", "fmi2GetDirectionalDerivative: a known is not a state or an input");
        }
    }
    double dphi_m = ideal ? du : dphi, dFel = Fx * dx + Fp * dphi_m;
    for (size_t i = 0; i < nu; i++) {
        switch (unknown[i]) {
        case VR_der_x1: dunknown[i] = dv; break;
        case VR_der_v: dunknown[i] = (dF - dFel - m->c * dv) * m->inv_m; break;
        case VR_der_phi: dunknown[i] = ideal ? 0.0 : (du - dphi) * m->inv_tau; break;
        case VR_x1: dunknown[i] = dx; break;
        case VR_v: dunknown[i] = dv; break;
        case VR_phi: dunknown[i] = dphi_m; break;
        case VR_F_el: dunknown[i] = F > 0.0 ? dFel : 0.0; break;
        case VR_stretch: dunknown[i] = dx / m->L; break;
        default: return error(c, "%s", "fmi2GetDirectionalDerivative: an unknown is not a derivative or output");
        }
    }
    return fmi2OK;
}

/* -- model exchange ------------------------------------------------------------------------ */
fmi2Status fmi2EnterEventMode(fmi2Component comp) { INSTANCE(0); return c->phase == RUNNING ? fmi2OK : error(c, "%s", "fmi2EnterEventMode before initialization"); }

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info) {
    INSTANCE(0);
    if (!info) return error(c, "%s", "fmi2NewDiscreteStates: NULL");
    memset(info, 0, sizeof *info);  /* no events: nothing discrete changes */
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp) { INSTANCE(0); return c->phase == RUNNING ? fmi2OK : error(c, "%s", "fmi2EnterContinuousTimeMode before initialization"); }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    INSTANCE(noSetFMUStatePriorToCurrentPoint);
    if (enterEventMode) *enterEventMode = fmi2False;
    if (terminateSimulation) *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time) { INSTANCE(0); c->time = time; return fmi2OK; }

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx) {
    INSTANCE(0);
    if (nx != 3 || !x) return error(c, "%s", "fmi2SetContinuousStates: the model has 3 states (x1, v, phi)");
    if (!isfinite(x[0]) || !isfinite(x[1]) || !isfinite(x[2])) {
        logf_(c, fmi2Discard, "logStatusDiscard", "fmi2SetContinuousStates: non-finite state (%g, %g, %g) refused",
              x[0], x[1], x[2]);
        return fmi2Discard;
    }
    c->m.x1 = x[0]; c->m.v = x[1]; c->m.phi = x[2];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real der[], size_t nx) {
    INSTANCE(0);
    if (nx != 3 || !der) return error(c, "%s", "fmi2GetDerivatives: the model has 3 states");
    if (c->phase != RUNNING) return error(c, "%s", "fmi2GetDerivatives before initialization");
    if (dea_derivatives(&c->m, der) != DEA_OK)
        logf_(c, fmi2Warning, "logStatusWarning", "t = %g s: outside the model's domain (%s); F_el = 0 used",
              c->time, c->m.message);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real z[], size_t nz) {
    INSTANCE(z);
    return nz == 0 ? fmi2OK : error(c, "%s", "fmi2GetEventIndicators: the model has no event indicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx) {
    INSTANCE(0);
    if (nx != 3 || !x) return error(c, "%s", "fmi2GetContinuousStates: the model has 3 states");
    x[0] = c->m.x1; x[1] = c->m.v; x[2] = c->m.phi;
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x_nominal[], size_t nx) {
    INSTANCE(0);
    if (nx != 3 || !x_nominal) return error(c, "%s", "fmi2GetNominalsOfContinuousStates: the model has 3 states");
    x_nominal[0] = c->m.L;          /* m */
    x_nominal[1] = 10.0 * c->m.L;   /* m/s: L per 0.1 s */
    x_nominal[2] = 1000.0;          /* V */
    return fmi2OK;
}

/* -- co-simulation -------------------------------------------------------------------------- */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    INSTANCE(noSetFMUStatePriorToCurrentPoint);
    if (c->phase == FAILED) return model_status(c, DEA_INVALID, "fmi2DoStep after a failed initialization");
    if (c->phase != RUNNING) return error(c, "%s", "fmi2DoStep outside step mode (before initialization or after terminate)");
    fmi2Status s = model_status(c, dea_step(&c->m, h), "fmi2DoStep");
    if (s == fmi2OK) c->time = t + h;
    return s;
}

fmi2Status fmi2CancelStep(fmi2Component comp) { INSTANCE(0); return error(c, "%s", "fmi2CancelStep: steps are synchronous"); }

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    INSTANCE(vr); (void)n; (void)order; (void)value;
    return error(c, "%s", "fmi2SetRealInputDerivatives: inputs are held constant over a step (canInterpolateInputs false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    INSTANCE(vr); (void)n; (void)order; (void)value;
    return error(c, "%s", "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder 0)");
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    INSTANCE(s); (void)value;
    return error(c, "%s", "fmi2GetStatus: steps are synchronous, there is no pending status");
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    INSTANCE(0);
    if (s != fmi2LastSuccessfulTime || !value) return error(c, "%s", "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
    *value = c->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value) {
    INSTANCE(s); (void)value;
    return error(c, "%s", "fmi2GetIntegerStatus: no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    INSTANCE(0);
    if (s != fmi2Terminated || !value) return error(c, "%s", "fmi2GetBooleanStatus: only fmi2Terminated");
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value) {
    INSTANCE(s); (void)value;
    return error(c, "%s", "fmi2GetStringStatus: no string status");
}
