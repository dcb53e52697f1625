/* The native FMUs' shared glue (see dea_instance.h) over dea_model.
 *
 * Calls in the wrong state, unknown value references and misuse get Error with a message and change
 * nothing, never a crash; a step the physics cannot take gets Discard and keeps the last good state.
 */
#include "dea_instance.h"
#include "dea_lumped.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dea_variables.h"


static const char *category(DiStatus s) {  /* the modelDescription's LogCategories */
    switch (s) {
    case DI_WARNING: return "logStatusWarning";
    case DI_DISCARD: return "logStatusDiscard";
    default: return "logStatusError";
    }
}

static void vlog(DeaInstance *c, DiStatus status, const char *fmt, va_list ap) {
    if (!c->logger || (!c->logging && status < DI_WARNING)) return;
    char buf[2048];
    vsnprintf(buf, sizeof buf, fmt, ap);
    c->logger(c->env, c->name, status, category(status), buf);
}

void di_log(DeaInstance *c, DiStatus status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(c, status, fmt, ap);
    va_end(ap);
}

DiStatus di_error(DeaInstance *c, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(c, DI_ERROR, fmt, ap);
    va_end(ap);
    return DI_ERROR;
}

static DiStatus model_status(DeaInstance *c, DeaResult r, const char *what) {
    switch (r) {
    case DEA_OK: return DI_OK;
    case DEA_INVALID: return di_error(c, "%s: %s", what, c->m.message);
    default:
        di_log(c, DI_DISCARD, "%s rejected, state kept: %s", what, c->m.message);
        return DI_DISCARD;
    }
}

/* -- life cycle ---------------------------------------------------------------------------- */
DeaInstance *di_new(const char *name, const char *token, int interface, int logging, int has_time_variable,
                    DiLogger *logger, void *env) {
    DeaInstance tmp;
    memset(&tmp, 0, sizeof tmp);
    tmp.logger = logger;
    tmp.env = env;
    tmp.logging = logging != 0;
    tmp.has_time_variable = has_time_variable;
    tmp.interface = interface;
    snprintf(tmp.name, sizeof tmp.name, "%s", name ? name : "");
    if (!token || strcmp(token, DEA_GUID) != 0) {
        di_error(&tmp, "wrong GUID / instantiation token %s: this FMU is %s", token ? token : "(null)", DEA_GUID);
        return NULL;
    }
    DeaInstance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    *c = tmp;
    dea_defaults(&c->m);
    c->phase = DI_INSTANTIATED;
    return c;
}

/* -- the call-sequence rules (dea_calls.h, from tubular_dea_fmu/calls.py: the Python FMUs' check_call reads the
 * same table and words its refusals with the same formats, calls.refusal) ------------------------------ */
#define DI_CALL_ROW(name, interfaces, phases) {#name, interfaces, phases},
static const struct { const char *name; unsigned char interfaces, phases; } CALLS[DI_N_CALLS] = {
    DEA_CALLS(DI_CALL_ROW)};
#undef DI_CALL_ROW
static const char *const PHASE_NAMES[] = DEA_PHASE_NAMES;

DiStatus di_call(DeaInstance *c, int call) {
    const char *fn = CALLS[call].name;
    if (!(CALLS[call].interfaces & c->interface))
        return di_error(c, DEA_REFUSED_INTERFACE, fn, CALLS[call].interfaces & DI_ME ? "model-exchange"
                                                                                     : "co-simulation",
                        c->interface == DI_ME ? "model exchange" : "co-simulation");
    if (CALLS[call].phases & (1u << c->phase)) return DI_OK;
    if (c->phase == DI_FAILED) return di_error(c, DEA_REFUSED_AFTER_FAILURE, fn, c->m.message);  /* kept since */
    char allowed[160] = "";
    for (int k = 0; k <= DI_FAILED; k++)
        if (CALLS[call].phases & (1u << k))
            snprintf(allowed + strlen(allowed), sizeof allowed - strlen(allowed), "%s%s", allowed[0] ? ", " : "",
                     PHASE_NAMES[k]);
    return di_error(c, DEA_REFUSED_PHASE, fn, PHASE_NAMES[c->phase], allowed);
}

void di_free(DeaInstance *c) {
    if (!c) return;
    dea_free(&c->m);
    free(c);
}

DiStatus di_enter_initialization(DeaInstance *c, double start_time, const char *fn) {
    if (c->phase != DI_INSTANTIATED) return di_error(c, "%s is allowed only once, after instantiation", fn);
    if (!isfinite(start_time)) return di_error(c, "%s: start time %g is not finite", fn, start_time);
    c->time = start_time;
    c->phase = DI_INITIALIZATION;
    return DI_OK;
}

DiStatus di_exit_initialization(DeaInstance *c, const char *fn) {
    if (c->phase != DI_INITIALIZATION) return di_error(c, "%s outside initialization mode", fn);
    if (dea_initialize(&c->m) != DEA_OK) {
        char hints[1024];
        dea_unit_hints(&c->m, hints, sizeof hints);
        c->phase = DI_FAILED;
        return di_error(c, "%s: %s%s", fn, c->m.message, hints);
    }
    c->phase = DI_RUNNING;
    char hints[1024];
    dea_unit_hints(&c->m, hints, sizeof hints);
    if (hints[0])  /* accepted, but a value looks like another unit: said at once */
        di_log(c, DI_WARNING, "%s: parameters accepted, but%s", fn, hints + 1);
    return DI_OK;
}

DiStatus di_terminate(DeaInstance *c, const char *fn) {
    if (c->phase != DI_RUNNING && c->phase != DI_FAILED) return di_error(c, "%s before initialization", fn);
    c->phase = DI_TERMINATED;
    return DI_OK;
}

void di_reset(DeaInstance *c) {
    dea_free(&c->m);
    dea_defaults(&c->m);
    c->phase = DI_INSTANTIATED;
    c->time = 0.0;
    c->warned_rmin = 0;
    c->terminal = c->has_retry = 0;
}

/* -- values ------------------------------------------------------------------------------ */
static double spring_force(DeaInstance *c) {  /* F_el: no force outside the domain (as the Python FMUs) */
    double F;
    if (c->phase != DI_RUNNING) return 0.0;
    return dea_force(&c->m, c->m.x[DEA_S_x1], dea_membrane_voltage(&c->m, c->m.x[DEA_S_phi], c->m.u), &F) == DEA_OK ? F
                                                                                                          : 0.0;
}

static double r_min(DeaInstance *c) {
    DeaModel *m = &c->m;
    if (c->phase != DI_RUNNING || m->shape_model == DEA_CYLINDER) return m->R;
    if (m->shape_model == DEA_UNIAXIAL) {
        double o[DEA_UNIAXIAL_RADIUS_N];  /* the generated kernel: a = 1 - Phi*^2 lambda^2, R l2 */
        dea_uniaxial_radius(m->x[DEA_S_x1], dea_membrane_voltage(m, m->x[DEA_S_phi], m->u), m->inv_L, m->k_e, m->R, o);
        return o[0] > 0.0 ? fmin(m->R, o[1]) : m->R;
    }
    if (!c->warned_rmin) {
        c->warned_rmin = 1;
        di_log(c, DI_WARNING, "%s", "r_min needs the exact shape, which the native FMU does not solve: it reads "
               "as NaN (the Python FMUs compute it)");
    }
    return NAN;
}

/* C_mem, Q_mem, I_amp (instance.py's): the undeformed tube's C (and no current) before initialization; NaN,
 * said, where the shape model has no shape (model exchange may set any state). */
static double electrics(DeaInstance *c, unsigned vr) {
    DeaModel *m = &c->m;
    const double phi = dea_membrane_voltage(m, m->x[DEA_S_phi], m->u);
    if (c->phase != DI_RUNNING) {
        const double C0 = 2.0 * DEA_PI * m->eps * m->R * m->L / m->H;
        return vr == VR_C_mem ? C0 : vr == VR_Q_mem ? C0 * phi : 0.0;
    }
    double C, Cx, Cp, I;
    DeaResult r = vr == VR_I_amp ? dea_amplifier_current(m, m->x[DEA_S_x1], m->x[DEA_S_v], phi, m->u, &I)
                                 : dea_capacitance(m, m->x[DEA_S_x1], phi, &C, &Cx, &Cp);
    if (r != DEA_OK) {
        di_log(c, DI_WARNING, "%s at x1 = %.9g m, phi = %.9g V: %s; it reads as NaN",
               vr == VR_I_amp ? "I_amp" : vr == VR_C_mem ? "C_mem" : "Q_mem", m->x[DEA_S_x1], phi, m->message);
        return NAN;
    }
    return vr == VR_I_amp ? I : vr == VR_C_mem ? C : C * phi;
}

static int state_index(unsigned vr, const unsigned vrs[DEA_N_STATES]) {
    for (int j = 0; j < DEA_N_STATES; j++)
        if (vr == vrs[j]) return j;
    return -1;
}

/* The model's field of a real parameter or input (generated from the table), or NULL. */
static double *field_ref(DeaInstance *c, unsigned vr) {
#define DEA_REF(name) if (vr == VR_##name) return &c->m.name;
    DEA_REAL_FIELDS(DEA_REF)
#undef DEA_REF
    return NULL;
}

/* A non-finite input has no derivatives: said by name (NaN and Discard), not a silent NaN in der_phi. */
static int bad_input(DeaInstance *c, const char *fn) {
    if (isfinite(c->m.u) && isfinite(c->m.F_ext)) return 0;
    di_log(c, DI_DISCARD, "%s at t = %g s: the input %s = %g is not finite: no derivatives (NaN)", fn, c->time,
           isfinite(c->m.u) ? "F_ext" : "u", isfinite(c->m.u) ? c->m.F_ext : c->m.u);
    return 1;
}

/* After a refused initialization nothing the FMU could answer is a value: NaN (0, false, "") and Error, so
 * that a host that ignores statuses shows NaN, not the start values. */
static DiStatus refused_before(DeaInstance *c, const char *fn) {
    return di_error(c, DEA_NO_VALUES, fn, c->m.message);
}

DiStatus di_get_reals(DeaInstance *c, const unsigned vr[], size_t n, double value[], const char *fn) {
    if (n && (!vr || !value)) return di_error(c, "%s: NULL array", fn);
    if (c->phase == DI_FAILED) {
        for (size_t i = 0; i < n; i++) value[i] = NAN;
        return refused_before(c, fn);
    }
    double der[DEA_N_STATES] = {0.0};
    int have_der = 0, no_der = 0, bad_in = 0;
    for (size_t i = 0; i < n; i++) {
        double *p = field_ref(c, vr[i]);
        int js = state_index(vr[i], DEA_STATE_VRS), jd = state_index(vr[i], DEA_DER_VRS);
        if (vr[i] == VR_phi) value[i] = dea_membrane_voltage(&c->m, c->m.x[DEA_S_phi], c->m.u);
        else if (js >= 0) value[i] = c->m.x[js];
        else if (p) value[i] = *p;
        else if (vr[i] == VR_F_el) value[i] = spring_force(c);
        else if (vr[i] == VR_F_visc) {
            double F = 0.0;
            value[i] = c->phase != DI_RUNNING || dea_branch_force(&c->m, &F) == DEA_OK ? F : NAN;
        }
        else if (vr[i] == VR_stretch) value[i] = c->m.x[DEA_S_x1] / c->m.L;
        else if (vr[i] == VR_r_min) value[i] = r_min(c);
        else if (vr[i] == VR_C_mem || vr[i] == VR_Q_mem || vr[i] == VR_I_amp) value[i] = electrics(c, vr[i]);
        else if (vr[i] == VR_time && c->has_time_variable) value[i] = c->time;
        else if (jd >= 0) {
            if (!have_der) {
                if (c->phase == DI_RUNNING && bad_input(c, fn)) {
                    for (int j = 0; j < DEA_N_STATES; j++) der[j] = NAN;
                    bad_in = 1;
                } else {
                    no_der = c->phase == DI_RUNNING && dea_derivatives(&c->m, der) != DEA_OK;  /* NaN there */
                }
                have_der = 1;
            }
            value[i] = der[jd];
        } else return di_error(c, "%s: %u is not the value reference of a Real / Float64", fn, vr[i]);
    }
    if (bad_in) return DI_DISCARD;  /* said by bad_input */
    if (no_der) {
        di_log(c, DI_DISCARD, "%s at t = %g s: x1 = %.9g m, phi = %.9g V is outside the model's domain (%s): no "
               "derivatives there (NaN)", fn, c->time, c->m.x[DEA_S_x1], c->m.x[DEA_S_phi], c->m.message);
        return DI_DISCARD;
    }
    return DI_OK;
}

static int is_parameter(unsigned vr) {  /* the table's parameters (generated) */
#define DEA_IS(name) if (vr == VR_##name) return 1;
    DEA_PARAMETERS(DEA_IS)
#undef DEA_IS
    return 0;
}

static DiStatus settable(DeaInstance *c, unsigned vr, const char *fn) {
    if (c->phase == DI_TERMINATED || c->phase == DI_FAILED)
        return di_error(c, "%s after terminate or a failed initialization: nothing changed", fn);
    if (is_parameter(vr) && c->phase == DI_RUNNING)
        return di_error(c, "%s: value reference %u is a fixed parameter: set it before the end of initialization",
                        fn, vr);
    return DI_OK;
}

DiStatus di_set_reals(DeaInstance *c, const unsigned vr[], size_t n, const double value[], const char *fn) {
    if (n && (!vr || !value)) return di_error(c, "%s: NULL array", fn);
    for (size_t i = 0; i < n; i++) {  /* check all first: a refused call changes nothing */
        if (!field_ref(c, vr[i]))
            return di_error(c, "%s: %u is not an input or parameter Real (outputs and the independent variable "
                            "cannot be set; states are set with SetContinuousStates)", fn, vr[i]);
        if (settable(c, vr[i], fn) != DI_OK) return DI_ERROR;
    }
    for (size_t i = 0; i < n; i++) *field_ref(c, vr[i]) = value[i];
    return DI_OK;
}

static int integer_kind(unsigned vr) {
    return vr == VR_n_shape_solves ? DI_INT32 : 0;
}

/* -- the structural parameters: Strings by item name, as in the Python FMUs -------------------- */
static const char *const SHAPE_NAMES[] = DEA_SHAPE_MODEL_NAMES, *const ELECTRICAL_NAMES[] = DEA_ELECTRICAL_MODEL_NAMES;
#define N_SHAPES DEA_SHAPE_MODEL_COUNT
#define N_ELECTRICAL DEA_ELECTRICAL_MODEL_COUNT

DiStatus di_get_string(DeaInstance *c, unsigned vr, const char **value, const char *fn) {
    int code = vr == VR_shape_model ? c->m.shape_model : vr == VR_electrical_model ? c->m.electrical_model : 0;
    size_t n = vr == VR_shape_model ? N_SHAPES : N_ELECTRICAL;
    if (!code) return di_error(c, "%s: %u is not the value reference of a String", fn, vr);
    if (c->phase == DI_FAILED) { *value = ""; return refused_before(c, fn); }
    /* each array indexed on its own (GCC 12's UBSan misreads (cond ? A : B)[i] with arrays of two lengths) */
    if (code < 1 || (size_t)code > n) *value = "";
    else *value = vr == VR_shape_model ? SHAPE_NAMES[code - 1] : ELECTRICAL_NAMES[code - 1];
    return DI_OK;
}

DiStatus di_set_string(DeaInstance *c, unsigned vr, const char *value, const char *fn) {
    if (vr != VR_shape_model && vr != VR_electrical_model)
        return di_error(c, "%s: %u is not the value reference of a String parameter", fn, vr);
    if (settable(c, vr, fn) != DI_OK) return DI_ERROR;
    const char *const *names = vr == VR_shape_model ? SHAPE_NAMES : ELECTRICAL_NAMES;
    size_t n = vr == VR_shape_model ? N_SHAPES : N_ELECTRICAL;
    for (size_t k = 0; value && k < n; k++)
        if (strcmp(value, names[k]) == 0) {
            *(vr == VR_shape_model ? &c->m.shape_model : &c->m.electrical_model) = (int)k + 1;
            return DI_OK;
        }
    char items[256] = "";
    for (size_t k = 0; k < n; k++)
        snprintf(items + strlen(items), sizeof items - strlen(items), "%s%s", k ? ", " : "", names[k]);
    return di_error(c, "%s: %s = '%s' is not one of %s; nothing changed", fn,
                    vr == VR_shape_model ? "shape_model" : "electrical_model", value ? value : "(null)", items);
}

DiStatus di_get_integer(DeaInstance *c, unsigned vr, int kinds, long long *value, const char *fn) {
    if (!(integer_kind(vr) & kinds)) return di_error(c, "%s: %u is not the value reference of a variable of this "
                                                     "type", fn, vr);
    *value = 0;  /* n_shape_solves: the native FMU never solves the shape */
    return c->phase == DI_FAILED ? refused_before(c, fn) : DI_OK;
}

DiStatus di_set_integer(DeaInstance *c, unsigned vr, int kinds, long long value, const char *fn) {
    if (!(integer_kind(vr) & kinds) || vr == VR_n_shape_solves)
        return di_error(c, "%s: %u is not a settable variable of this type", fn, vr);
    if (settable(c, vr, fn) != DI_OK) return DI_ERROR;
    *(vr == VR_shape_model ? &c->m.shape_model : &c->m.electrical_model) = (int)value;
    return DI_OK;
}

DiStatus di_get_boolean(DeaInstance *c, unsigned vr, int *value, const char *fn) {
    if (vr != VR_init_equilibrium) return di_error(c, "%s: %u is not the value reference of a Boolean", fn, vr);
    if (c->phase == DI_FAILED) { *value = 0; return refused_before(c, fn); }
    *value = c->m.init_equilibrium;
    return DI_OK;
}

DiStatus di_set_boolean(DeaInstance *c, unsigned vr, int value, const char *fn) {
    if (vr != VR_init_equilibrium) return di_error(c, "%s: %u is not the value reference of a Boolean", fn, vr);
    if (settable(c, vr, fn) != DI_OK) return DI_ERROR;
    c->m.init_equilibrium = value != 0;
    return DI_OK;
}

/* -- directional derivatives (eqs 29-31 differentiated; the spring's gradient) ----------------
 * Outside the model's domain there are no derivatives: NaN and Discard, as GetDerivatives answers there
 * (never OK with a zero gradient, which an optimizer or a linearizer would take). */
DiStatus di_directional_derivative(DeaInstance *c, const unsigned unknown[], size_t nu, const unsigned known[],
                                   size_t nk, const double seed[], double sensitivity[], const char *fn) {
    if (c->phase != DI_RUNNING) return di_error(c, "%s before initialization", fn);
    if ((nu && (!unknown || !sensitivity)) || (nk && (!known || !seed))) return di_error(c, "%s: NULL array", fn);
    /* the seed over the states (declared order) and the inputs u, F_ext; rows of the model's Jacobian */
    enum { NS = DEA_N_STATES, NK = DEA_N_STATES + 2 };
    double dz[NK] = {0.0}, J[NS][NK], row[NK];
    for (size_t j = 0; j < nk; j++) {
        int js = state_index(known[j], DEA_STATE_VRS);
        if (js >= 0) dz[js] = seed[j];
        else if (known[j] == VR_u) dz[NS] = seed[j];
        else if (known[j] == VR_F_ext) dz[NS + 1] = seed[j];
        else return di_error(c, "%s: known %u is not a state or an input", fn, known[j]);
    }
    int have_j = 0;
    DeaResult rj = DEA_OK, bad = DEA_OK;
    for (size_t i = 0; i < nu; i++) {
        int jd = state_index(unknown[i], DEA_DER_VRS);
        const double *w = row;
        if (jd >= 0) {
            if (!have_j) { rj = dea_jacobian(&c->m, J); have_j = 1; }
            if (rj != DEA_OK) bad = rj;
            w = J[jd];
        } else {
            DeaResult rg;
            if (!dea_output_gradient(&c->m, unknown[i], row, &rg))
                return di_error(c, "%s: unknown %u is not a derivative or an output", fn, unknown[i]);
            if (rg != DEA_OK) bad = rg;
        }
        double sum = 0.0;
        for (int k = 0; k < NK; k++) sum += w[k] * dz[k];
        sensitivity[i] = sum;
    }
    if (bad == DEA_OK && bad_input(c, fn)) {
        for (size_t i = 0; i < nu; i++) sensitivity[i] = NAN;
        return DI_DISCARD;
    }
    if (bad != DEA_OK) {
        for (size_t i = 0; i < nu; i++) sensitivity[i] = NAN;
        di_log(c, DI_DISCARD, "%s at t = %g s: x1 = %.9g m, phi = %.9g V is outside the model's domain (%s): no "
               "derivatives there (NaN)", fn, c->time, c->m.x[DEA_S_x1], c->m.x[DEA_S_phi], c->m.message);
        return DI_DISCARD;
    }
    return DI_OK;
}

/* -- model exchange ------------------------------------------------------------------------ */
DiStatus di_running(DeaInstance *c, const char *fn) {
    return c->phase == DI_RUNNING ? DI_OK : di_error(c, "%s outside the running phase (before initialization, "
                                                     "after terminate or a failed initialization)", fn);
}

static DiStatus n_states(DeaInstance *c, const double x[], size_t nx, const char *fn) {
    if (di_running(c, fn) != DI_OK) return DI_ERROR;
    return nx == DEA_N_STATES && x ? DI_OK : di_error(c, "%s: the model has %d continuous states, not %zu", fn,
                                                      DEA_N_STATES, nx);
}

DiStatus di_set_states(DeaInstance *c, const double x[], size_t nx, const char *fn) {
    if (n_states(c, x, nx, fn) != DI_OK) return DI_ERROR;
    for (int j = 0; j < DEA_N_STATES; j++)
        if (!isfinite(x[j]))
            return di_error(c, "%s: non-finite state %s = %g refused, state kept", fn, DEA_STATE_NAMES[j], x[j]);
    if (!(x[DEA_S_x1] > 0.0 && x[DEA_S_x1] <= DEA_X1_MAX_IN_L * c->m.L))
        return di_error(c, "%s: x1 = %g m is outside (0, %g L]: the disk would be at or above the top disk, or "
                        "the tube no tube; refused, state kept", fn, x[DEA_S_x1], DEA_X1_MAX_IN_L);
    for (int j = DEA_S_BRANCH0; j < DEA_N_STATES; j++)
        if (!(x[j] > 0.0 && x[j] <= DEA_BRANCH_STATE_MAX))
            return di_error(c, "%s: %s = %g: a branch's internal variables must be in (0, %g] (A_n positive "
                            "definite, of a tube's deformation); refused, state kept", fn, DEA_STATE_NAMES[j], x[j],
                            DEA_BRANCH_STATE_MAX);
    memcpy(c->m.x, x, sizeof c->m.x);
    return DI_OK;
}

DiStatus di_get_states(DeaInstance *c, double x[], size_t nx, const char *fn) {
    if (n_states(c, x, nx, fn) != DI_OK) return DI_ERROR;
    memcpy(x, c->m.x, sizeof c->m.x);
    return DI_OK;
}

DiStatus di_get_derivatives(DeaInstance *c, double der[], size_t nx, const char *fn) {
    if (n_states(c, der, nx, fn) != DI_OK) return DI_ERROR;
    if (bad_input(c, fn)) {
        for (int j = 0; j < DEA_N_STATES; j++) der[j] = NAN;
        return DI_DISCARD;
    }
    if (dea_derivatives(&c->m, der) != DEA_OK) {  /* no force there: never integrate a made-up one */
        for (int j = 0; j < DEA_N_STATES; j++) der[j] = NAN;
        di_log(c, DI_DISCARD, "%s at t = %g s: x1 = %.9g m, phi = %.9g V is outside the model's domain (%s): no "
               "derivatives there", fn, c->time, c->m.x[DEA_S_x1], c->m.x[DEA_S_phi], c->m.message);
        return DI_DISCARD;
    }
    return DI_OK;
}

DiStatus di_get_nominals(DeaInstance *c, double nominal[], size_t nx, const char *fn) {
    if (!nominal || nx != DEA_N_STATES)
        return di_error(c, "%s: the model has %d continuous states, not %zu", fn, DEA_N_STATES, nx);
    for (int j = 0; j < DEA_N_STATES; j++)  /* tubular_dea.dynamics.STATES */
        nominal[j] = DEA_STATE_NOMINAL_IN_L[j] * c->m.L + DEA_STATE_NOMINAL_ABS[j];
    return DI_OK;
}

/* -- co-simulation -------------------------------------------------------------------------- */
DiStatus di_do_step(DeaInstance *c, double t, double h, const char *fn) {
    if (c->phase == DI_FAILED) return di_error(c, "%s after a failed initialization", fn);
    if (c->phase != DI_RUNNING) return di_error(c, "%s outside step mode (before initialization or after "
                                                "terminate)", fn);
    /* the host's communication point is the FMU's time (the end of its last step, or the restored state's),
     * to rounding (tubular_dea_fmu.variables.COMMUNICATION_POINT_TOL) */
    if (!isfinite(t) || fabs(t - c->time) > DEA_COMMUNICATION_POINT_TOL * fmax(1.0, fabs(c->time)))
        return di_error(c, "%s: currentCommunicationPoint = %.17g s, but the FMU is at t = %.17g s (the end of its "
                        "last step, or of the state set): refused, state kept", fn, t, c->time);
#ifdef DEA_FLOOR
    c->time = t + h;  /* the benchmark's empty FMU: the same glue and calls, no physics */
    return DI_OK;
#endif
    double call[4 + DEA_N_STATES] = {t, h, c->m.u, c->m.F_ext};
    memcpy(call + 4, c->m.x, sizeof c->m.x);
    if (c->has_retry && memcmp(call, c->retry, sizeof call) == 0) {
        /* a host that retries the very step it was told to shorten (fmpy does, for ever) gets the same
         * answer at once, and is asked to stop */
        c->terminal = 1;
        di_log(c, DI_DISCARD, "%s from t = %.9g s by %.3g s: the same step, from the same state with the same "
               "inputs, was discarded before and would be again (take a shorter step): asking the host to stop",
               fn, t, h);
        return DI_DISCARD;
    }
    DeaResult r = dea_step(&c->m, h);
    /* dea_step: DEA_DOMAIN only where the trajectory or the inputs leave the domain (stages outside it
     * shrink the sub-step), and a non-finite input: no smaller step avoids them. Too many sub-steps or a
     * bad step size: a host may retry with a shorter step. */
    c->terminal = r == DEA_DOMAIN || (r == DEA_INPUT && !(isfinite(c->m.u) && isfinite(c->m.F_ext)));
    c->has_retry = r != DEA_OK && !c->terminal;
    if (c->has_retry) memcpy(c->retry, call, sizeof call);
    if (c->terminal) {
        char hints[1024];
        dea_unit_hints(&c->m, hints, sizeof hints);
        di_log(c, DI_DISCARD, "%s from t = %.9g s by %.3g s rejected, state kept: %s; no smaller step avoids it: "
               "the simulation cannot go on%s", fn, t, h, c->m.message, hints);
        return DI_DISCARD;
    }
    if (r == DEA_CONVERGENCE) {  /* a branch or the charge circuit far faster than the step: which, what to do */
        char hint[DEA_MESSAGE];
        dea_stiffness_hint(&c->m, h, hint, sizeof hint);
        size_t used = strlen(c->m.message);
        snprintf(c->m.message + used, DEA_MESSAGE - used, "%s", hint);
    }
    DiStatus s = model_status(c, r, fn);
    if (s == DI_OK) c->time = t + h;
    return s;
}
