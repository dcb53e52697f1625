/* The tubular DEA's lumped model in C99 (see dea_model.h): springs, eqs 29-31, time stepping. */
#include "dea_model.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "dea_lumped.h"
#include "dea_variables.h"

/* Every formula of the lumped model (the closed-form springs, capacitance, eqs 29-31, the circuits, the branch
 * law, the Jacobian and the outputs' gradients) is a generated kernel of dea_lumped.h (tubular_dea_build/
 * lumped.py, printed by codegen.py into both languages): this file calls them, checks their domains and loops.
 * Every number this file shares with the Python core (the Dormand-Prince tableau, step control, tolerances,
 * finite-difference steps, parameter bounds, enumeration codes, the declared states) is generated into
 * dea_variables.h from it (tubular_dea_build/native.py); a test fails if one is typed here. */
enum { BISECTIONS = 200 };  /* C's own cap on a bisection's halvings (2^-200: far below any tolerance) */
/* The stepper's loops over stages and states have constant trip counts: unrolled, they cost what the
 * hand-unrolled stages did (0.125 against 0.12 us a cylinder step; 0.17 us as loops). */
#if defined(__clang__)
#define UNROLL _Pragma("unroll 8")
#elif defined(__GNUC__) && __GNUC__ >= 8
#define UNROLL _Pragma("GCC unroll 8")
#else
#define UNROLL
#endif

static DeaResult fail(const DeaModel *cm, DeaResult r, const char *fmt, ...) {
    DeaModel *m = (DeaModel *)cm;  /* the message buffer is the only thing a const call writes */
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(m->message, DEA_MESSAGE, fmt, ap);
    va_end(ap);
    return r;
}

void dea_defaults(DeaModel *m) {
    memset(m, 0, sizeof *m);
#define DEA_DEFAULT(name) m->name = DEA_START_##name;
    DEA_REAL_FIELDS(DEA_DEFAULT)
#undef DEA_DEFAULT
    m->shape_model = DEA_START_shape_model;
    m->electrical_model = DEA_START_electrical_model;
    m->init_equilibrium = DEA_START_init_equilibrium;
    m->x[DEA_S_x1] = m->L;
    for (int j = DEA_S_BRANCH0; j < DEA_N_STATES; j++) m->x[j] = 1.0;  /* the branches unstrained (A_n = I) */
}

void dea_free(DeaModel *m) {
    dea_surrogate_free(m->sur);
    m->sur = NULL;
}

double dea_membrane_voltage(const DeaModel *m, double phi, double u) {
    return m->electrical_model == DEA_IDEAL ? u : phi;
}

/* -- springs (springs.py) ------------------------------------------------------------------ */
static DeaResult cylinder_force(const DeaModel *m, double x1, double phi, double *F) {
    if (dea_lean_cylinder_force(x1, phi, m->inv_L, m->k_e, m->fs, F)) return fail(m, DEA_DOMAIN,
        "phi = %.6g V reaches H sqrt(mu/eps) = %.6g V: A = 1 - Phi*^2 <= 0, eq 24 has no positive root",
        phi, m->voltage_scale);
    return DEA_OK;
}

/* The free uniaxial state (s2 = 0) dimensionless: t at lam, e (dea_uniaxial_t). */
static DeaResult uniaxial_t(const DeaModel *m, double lam, double e, double *t) {
    double o[DEA_UNIAXIAL_T_N];
    dea_uniaxial_t(lam, e, o);
    if (!(o[0] > 0.0)) return fail(m, DEA_DOMAIN,
        "x1/L = %.6g at Phi*^2 = %.6g: 1 - Phi*^2 lambda^2 <= 0, no free uniaxial state", lam, e);
    *t = o[1];
    return DEA_OK;
}

static DeaResult uniaxial_force(const DeaModel *m, double x1, double phi, double *F) {
    if (dea_lean_uniaxial_force(x1, phi, m->inv_L, m->k_e, m->fs, F)) return fail(m, DEA_DOMAIN,
        "x1/L = %.6g at Phi*^2 = %.6g: 1 - Phi*^2 lambda^2 <= 0, no free uniaxial state", x1 * m->inv_L,
        m->k_e * phi * phi);
    return DEA_OK;
}

static DeaResult surrogate_force(const DeaModel *m, double x1, double phi, double *F) {
    double e = m->k_e * phi * phi, t;
    if (e >= 1.0) return fail(m, DEA_DOMAIN, "phi = %.6g V: A = 1 - Phi*^2 <= 0, eq 24 has no positive root", phi);
    if (dea_surrogate_t(m->sur, x1 * m->inv_L, e, &t))
        return fail(m, DEA_DOMAIN, "x1/L = %.6g, Phi*^2 = %.6g lies outside the surrogate's table (above its upper "
                    "end, the limit point or stretch 2, or its top voltage): the native FMU has no exact shape "
                    "solver; the Python FMUs continue there", x1 * m->inv_L, e);
    *F = m->fs * t;
    return DEA_OK;
}

DeaResult dea_force(const DeaModel *m, double x1, double phi, double *F) {
    switch (m->shape_model) {
    case DEA_CYLINDER: return cylinder_force(m, x1, phi, F);
    case DEA_UNIAXIAL: return uniaxial_force(m, x1, phi, F);
    default: return surrogate_force(m, x1, phi, F);
    }
}

DeaResult dea_force_gradient(const DeaModel *m, double x1, double phi, double *F, double *dF_dx1,
                             double *dF_dphi) {
    DeaResult r = dea_force(m, x1, phi, F);
    if (r != DEA_OK) return r;
    if (*F == 0.0) { *dF_dx1 = *dF_dphi = 0.0; return DEA_OK; }
    if (m->shape_model != DEA_SURROGATE) {  /* the closed forms' gradients, taken by sympy */
        double o[DEA_LEAN_CYLINDER_FORCE_GRADIENT_N] = {0.0};
        if (m->shape_model == DEA_CYLINDER) dea_lean_cylinder_force_gradient(x1, phi, m->inv_L, m->k_e, m->fs, o);
        else dea_lean_uniaxial_force_gradient(x1, phi, m->inv_L, m->k_e, m->fs, o);
        *dF_dx1 = o[1];
        *dF_dphi = o[2];
        return DEA_OK;
    }
    /* the surrogate: central differences of its table's force (steps FD_STEP, FD_PHI_FLOOR of springs.py) */
    double dx = DEA_FD_STEP * x1, dp = DEA_FD_STEP * fmax(fabs(phi), m->voltage_scale * DEA_FD_PHI_FLOOR), a, b, c, d;
    if ((r = dea_force(m, x1 + dx, phi, &a)) || (r = dea_force(m, x1 - dx, phi, &b)) ||
        (r = dea_force(m, x1, phi + dp, &c)) || (r = dea_force(m, x1, phi - dp, &d)))
        return r;
    *dF_dx1 = (a - b) / (2 * dx);
    *dF_dphi = (c - d) / (2 * dp);
    return DEA_OK;
}

/* -- the membrane's capacitance (capacitance.py; C = K c, K = 2 pi eps R L/H) -------------------- */
DeaResult dea_capacitance(const DeaModel *m, double x1, double phi, double *C, double *Cx, double *Cp) {
    const double K = m->k_c;
    if (m->shape_model == DEA_CYLINDER) {  /* K lambda^2, whatever phi */
        double o[DEA_CYLINDER_CAPACITANCE_N];
        dea_cylinder_capacitance(x1, phi, m->inv_L, K, o);
        *C = o[0]; *Cx = o[1]; *Cp = o[2];
        return DEA_OK;
    }
    const double e = m->k_e * phi * phi;
    if (m->shape_model == DEA_UNIAXIAL) {  /* capacitance.uniaxial_and_gradient: K lambda/sqrt(1 - e lambda^2) */
        double o[DEA_UNIAXIAL_CAPACITANCE_N];
        dea_uniaxial_capacitance(x1, phi, m->inv_L, m->k_e, K, o);
        if (!(o[0] > 0.0)) return fail(m, DEA_DOMAIN,
            "x1/L = %.6g at Phi*^2 = %.6g: 1 - Phi*^2 lambda^2 <= 0, no free uniaxial state", x1 * m->inv_L, e);
        *C = o[1]; *Cx = o[2]; *Cp = o[3];
        return DEA_OK;
    }
    double c[3];
    if (e >= 1.0) return fail(m, DEA_DOMAIN, "phi = %.6g V: A = 1 - Phi*^2 <= 0, eq 24 has no positive root", phi);
    if (dea_surrogate_c(m->sur, x1 * m->inv_L, e, c))
        return fail(m, DEA_DOMAIN, "x1/L = %.6g, Phi*^2 = %.6g lies outside the surrogate's table: no capacitance "
                    "there (the native FMU has no exact shape solver; the Python FMUs continue there)",
                    x1 * m->inv_L, e);
    *C = K * c[0]; *Cx = K * c[1] * m->inv_L; *Cp = K * c[2] * 2.0 * m->k_e * phi;
    return DEA_OK;
}

/* dphi/dt of the charge circuit (dynamics.py): [(u - phi)/R_s - phi/R_leak - phi (dC/dx1) v]/(C + phi dC/dphi). */
static DeaResult charge_rate(const DeaModel *m, double x1, double v, double phi, double u, double *dphi) {
    double C, Cx, Cp;
    DeaResult r = dea_capacitance(m, x1, phi, &C, &Cx, &Cp);
    if (r != DEA_OK) return r;
    double o[DEA_CHARGE_RATE_N];
    dea_charge_rate(phi, v, u, C, Cx, Cp, m->inv_rs, m->inv_leak, o);
    if (!(o[0] > 0.0)) return fail(m, DEA_DOMAIN, "x1 = %.17g m, phi = %.17g V: the membrane's differential "
                                   "capacitance C + phi dC/dphi = %.17g F is not positive", x1, phi, o[0]);
    *dphi = o[1];
    return DEA_OK;
}

DeaResult dea_amplifier_current(const DeaModel *m, double x1, double v, double phi, double u, double *I) {
    double o[DEA_MEMBRANE_CURRENT_N];
    if (m->charge) { dea_series_current(phi, u, m->inv_rs, o); *I = o[0]; return DEA_OK; }
    double C, Cx, Cp;
    DeaResult r = dea_capacitance(m, x1, phi, &C, &Cx, &Cp);
    if (r != DEA_OK) return r;
    double rate = 0.0;  /* the ideal source's u is held over a step */
    if (m->electrical_model != DEA_IDEAL) { dea_rc_rate(phi, u, m->inv_tau, o); rate = o[0]; }
    dea_membrane_current(phi, v, rate, C, Cx, Cp, o);
    *I = o[0];
    return DEA_OK;
}

/* -- static equilibrium (the force-controlled problem) -------------------------------------- */
static double quartic_root(double A, double B, double C) {  /* material.positive_quartic_root */
    double lam, o[DEA_QUARTIC_N];
    dea_quartic_start(A, B, C, &lam);
    for (int i = 0; i < DEA_QUARTIC_ITERATIONS; i++) {
        dea_quartic(A, B, C, lam, o);
        double step = o[0] / o[1];
        lam = lam - step;
        if (fabs(step) <= DEA_QUARTIC_RTOL * lam) break;
    }
    return lam;
}

static DeaResult uniaxial_stretch(DeaModel *m, double t_target, double e, double *lam) {
    /* the rising branch: the largest force by golden section, then bisection below it */
    double lo = 1.0, hi = DEA_UNIAXIAL_LAM_FREE, t1, t2;
    if (e > DEA_UNIAXIAL_E_FREE) { dea_uniaxial_edge(e, &hi); hi *= DEA_UNIAXIAL_LAM_HI; }
    const double gr = DEA_GOLDEN_SECTION;
    while (hi - lo > DEA_LIMIT_SEARCH_RTOL * hi) {
        double p1 = hi - gr * (hi - lo), p2 = lo + gr * (hi - lo);
        uniaxial_t(m, p1, e, &t1);
        uniaxial_t(m, p2, e, &t2);
        if (t1 < t2) lo = p1; else hi = p2;
    }
    double lam_max = 0.5 * (lo + hi), t_max;
    uniaxial_t(m, lam_max, e, &t_max);
    if (t_target > t_max) return fail(m, DEA_DOMAIN,
        "load %.6g N exceeds the free uniaxial state's largest force %.6g N (pull-in)",
        t_target * m->fs, t_max * m->fs);
    double a = DEA_UNIAXIAL_SLACK_START, t;
    for (uniaxial_t(m, a, e, &t); t >= t_target && a < lam_max; uniaxial_t(m, a, e, &t)) a *= 2.0;
    double b = lam_max;
    for (int i = 0; i < BISECTIONS && b - a > DEA_EQUILIBRIUM_RTOL * b; i++) {
        double mid = 0.5 * (a + b);
        uniaxial_t(m, mid, e, &t);
        if (t < t_target) a = mid; else b = mid;
    }
    *lam = 0.5 * (a + b);
    return DEA_OK;
}

/* The surrogate's rising branch at t_target: bisection inside the table (surrogate.equilibrium). */
static DeaResult surrogate_stretch(DeaModel *m, double t_target, double e, double *x1) {
    double lo, hi, t;
    if (dea_surrogate_bounds(m->sur, e, &lo, &hi) || dea_surrogate_t(m->sur, hi, e, &t) || t < t_target)
        return fail(m, DEA_DOMAIN, "the load (t = %.6g of 2 pi R H mu) at Phi*^2 = %.6g has no equilibrium "
                    "inside the surrogate's table (pull-in, or stretch above 2)", t_target, e);
    double a = fmax(DEA_EQUILIBRIUM_LAM_LOW, lo - 1.0), b = hi;
    for (int i = 0; i < BISECTIONS && b - a > DEA_EQUILIBRIUM_RTOL * b; i++) {
        double mid = 0.5 * (a + b);
        dea_surrogate_t(m->sur, mid, e, &t);
        if (t < t_target) a = mid; else b = mid;
    }
    *x1 = m->L * 0.5 * (a + b);
    return DEA_OK;
}

static DeaResult equilibrium(DeaModel *m, double phi, double *x1) {
    double F = m->m * m->g + m->F_ext, e = m->k_e * phi * phi;
    if (e >= 1.0) return fail(m, DEA_DOMAIN, "phi = %.6g V: A = 1 - Phi*^2 <= 0, eq 24 has no positive root", phi);
    if (F <= 0.0) return fail(m, DEA_DOMAIN, "load %.6g N is not positive: the membrane would be slack", F);
    if (m->shape_model == DEA_CYLINDER) {
        *x1 = m->L * quartic_root(1.0 - e, F / m->fs, 1.0);
        return DEA_OK;
    }
    if (m->shape_model == DEA_SURROGATE) return surrogate_stretch(m, F / m->fs, e, x1);
    double lam = 0.0;
    DeaResult r = uniaxial_stretch(m, F / m->fs, e, &lam);
    *x1 = lam * m->L;
    return r;
}

/* -- initialization ------------------------------------------------------------------------- */
static void hint(char *buf, size_t n, const char *name, double v, const char *unit, double bound, int above,
                 const char *what, double factor) {
    size_t used = strlen(buf);
    if (!(bound > 0.0) || !(v > 0.0) || (above ? !(v > bound) : !(v < bound)) || used + 1 >= n) return;
    snprintf(buf + used, n - used, "; %s = %g %s: the FMU takes SI units; %g looks like %s (%s = %.6g %s)", name, v,
             unit, v, what, name, v * factor, unit);
}

void dea_unit_hints(const DeaModel *m, char *buf, size_t n) {  /* tubular_dea.params.unit_hints */
    buf[0] = '\0';
#define DEA_HINT(name, unit, below, what_below, f_below, above, what_above, f_above) \
    hint(buf, n, #name, m->name, unit, below, 0, what_below, f_below); \
    hint(buf, n, #name, m->name, unit, above, 1, what_above, f_above);
    DEA_UNIT_HINTS(DEA_HINT)
#undef DEA_HINT
}

static DeaResult check_parameters(DeaModel *m, int inputs) {
    /* the variable table's min (strict: the bound itself refused) and max, generated */
#define DEA_CHECK_LOW(name, unit, low, strict, inf_ok) \
    if (!(isfinite(m->name) || ((inf_ok) && m->name == INFINITY)) || m->name < (low) || \
        ((strict) && m->name == (low))) \
        return fail(m, DEA_INVALID, "initialization failed: parameter %s must be finite and %s %g%s, got %.17g %s", \
                    #name, (strict) ? ">" : ">=", (double)(low), (inf_ok) ? " (or INF: none)" : "", m->name, unit);
    DEA_PHYSICAL_CHECKS(DEA_CHECK_LOW)
#undef DEA_CHECK_LOW
#define DEA_CHECK_HIGH(name, unit, high) \
    if (m->name > (high)) \
        return fail(m, DEA_INVALID, "initialization failed: parameter %s = %g %s is above %g %s, far above any " \
                    "elastomer (VHB 4910: about 50 kPa): the FMU takes SI units, Pa", #name, m->name, unit, \
                    (double)(high), unit);
    DEA_UPPER_CHECKS(DEA_CHECK_HIGH)
#undef DEA_CHECK_HIGH
    const double aspect = m->L / m->R;  /* tubular_dea.params: ASPECT_RATIO_RANGE, H_OVER_R_MAX */
    if (!(aspect >= DEA_ASPECT_MIN && aspect <= DEA_ASPECT_MAX))
        return fail(m, DEA_INVALID, "initialization failed: aspect ratio L/R = %.4g (L = %g m, R = %g m) is "
                    "outside the model's range [%g, %g]", aspect, m->L, m->R, DEA_ASPECT_MIN, DEA_ASPECT_MAX);
    if (m->H > DEA_H_OVER_R_MAX * m->R)
        return fail(m, DEA_INVALID, "initialization failed: H/R = %.4g (H = %g m, R = %g m) is above %g: the "
                    "membrane model needs a wall thin against its radius (the field Phi/H of eq 16 is then 10 %% "
                    "off)", m->H / m->R, m->H, m->R, DEA_H_OVER_R_MAX);
#define DEA_CHECK_RANGE(name, low, high) \
    if (!(m->name >= (low) && m->name <= (high))) \
        return fail(m, DEA_INVALID, "initialization failed: parameter %s must be in [%g, %g], got %.17g", #name, \
                    (double)(low), (double)(high), m->name);
    DEA_NUMERICS_CHECKS(DEA_CHECK_RANGE)
#undef DEA_CHECK_RANGE
    if (inputs && (!isfinite(m->u) || !isfinite(m->F_ext)))
        return fail(m, DEA_INVALID, "initialization failed: inputs must be finite, got u = %.17g, F_ext = %.17g",
                    m->u, m->F_ext);
    if (m->shape_model == DEA_EXACT) {
        snprintf(m->message, DEA_MESSAGE, "initialization failed: shape_model exact is not in the native FMU "
                 "(it solves the shape's boundary value problem at every call); use the Python FMUs "
                 "(TubularDEA.fmu, TubularDEA_fmi3.fmu, built beside this one) for it");
        return DEA_INVALID;
    }
    if (m->shape_model < DEA_CYLINDER || m->shape_model > DEA_SURROGATE)
        return fail(m, DEA_INVALID, "initialization failed: unknown shape_model %d", m->shape_model);
    if (m->electrical_model != DEA_RC && m->electrical_model != DEA_IDEAL && m->electrical_model != DEA_CHARGE)
        return fail(m, DEA_INVALID, "initialization failed: unknown electrical_model %d",
                    m->electrical_model);
    return DEA_OK;
}

static DeaResult derive(DeaModel *m, int inputs) {
    DeaResult r = check_parameters(m, inputs);
    if (r != DEA_OK) return r;
    double sc[DEA_SCALES_N];
    dea_scales(m->R, m->H, m->L, m->mu, m->eps, sc);
    m->fs = sc[0];
    m->k_e = sc[1];
    m->inv_L = 1.0 / m->L;
    m->inv_m = 1.0 / m->m;
    m->inv_tau = 1.0 / m->tau;
    m->voltage_scale = sc[2];
    m->charge = m->electrical_model == DEA_CHARGE;
    m->inv_rs = 1.0 / m->R_series;
    m->inv_leak = 1.0 / m->R_leak;  /* 0 for INF: no leakage */
    if (m->charge && !(isfinite(m->inv_rs) && isfinite(m->inv_leak)))  /* 5e-324 Ohm */
        return fail(m, DEA_INVALID, "initialization failed: R_series = %.17g Ohm, R_leak = %.17g Ohm: a conductance "
                    "1/R is not finite (a denormal resistance)", m->R_series, m->R_leak);
    m->k_c = sc[3];
    /* the branches that are on (DynamicModel.branches) and the states the stepper integrates */
    const double G[DEA_N_BRANCHES] = {
#define DEA_BRANCH_G(G, tau) m->G,
        DEA_BRANCH_PARAMS(DEA_BRANCH_G)
#undef DEA_BRANCH_G
    }, tau[DEA_N_BRANCHES] = {
#define DEA_BRANCH_TAU(G, tau) m->tau,
        DEA_BRANCH_PARAMS(DEA_BRANCH_TAU)
#undef DEA_BRANCH_TAU
    };
    m->n_branch = 0;
    m->n_int = 2;
    m->int_index[0] = DEA_S_x1;
    m->int_index[1] = DEA_S_v;
    if (m->charge) m->int_index[m->n_int++] = DEA_S_phi;  /* integrated with the mechanics */
    m->br0 = m->n_int;
    for (int b = 0; b < DEA_N_BRANCHES; b++) {
        if (!(G[b] > 0.0)) continue;
        double coef;
        dea_branch_scale(m->R, m->H, G[b], &coef);
        if (!isfinite(1.0 / tau[b]) || !isfinite(coef))  /* 5e-324 s, 1e308 Pa */
            return fail(m, DEA_INVALID, "initialization failed: visco_tau%d = %.17g s, visco_G%d = %.17g Pa: the "
                        "branch's rate 1/tau or its force scale 2 pi R H G is not finite", b + 1, tau[b], b + 1, G[b]);
        m->br_slot[m->n_branch] = b;
        m->br_coef[m->n_branch] = coef;
        m->br_inv_tau[m->n_branch] = 1.0 / tau[b];
        m->n_branch++;
        m->int_index[m->n_int++] = DEA_S_BRANCH0 + 2 * b;
        m->int_index[m->n_int++] = DEA_S_BRANCH0 + 2 * b + 1;
    }
    return DEA_OK;
}

DeaResult dea_derive(DeaModel *m) {
    m->n_int = m->n_branch = m->br0 = m->charge = 0;  /* never the caller's: all from the parameters */
    return derive(m, 0);
}

DeaResult dea_initialize(DeaModel *m) {
    DeaResult r = derive(m, 1);
    if (r != DEA_OK) return r;
    m->has_substep = m->has_fsal = 0;
    dea_free(m);
    if (m->shape_model == DEA_SURROGATE && !(m->sur = dea_surrogate_new(m->L / m->R)))
        return fail(m, DEA_INVALID, "initialization failed: L/R = %.6g lies outside the surrogate's table "
                    "[%g, %g]; the native FMU has no exact shape solver (the Python FMUs use it there)",
                    m->L / m->R, dea_surrogate_a_min(), dea_surrogate_a_max());
    if (m->init_equilibrium) {
        double x1 = 0.0;  /* the membrane voltage at rest: u, or the leakage's divider (DynamicModel.steady_voltage) */
        const double phi = !m->charge || m->inv_leak == 0.0 ? m->u : m->u * m->inv_rs / (m->inv_rs + m->inv_leak);
        if ((r = equilibrium(m, phi, &x1)) != DEA_OK) {
            char why[DEA_MESSAGE];
            memcpy(why, m->message, DEA_MESSAGE);
            snprintf(m->message, DEA_MESSAGE, "initialization failed: no static equilibrium for the initial "
                     "inputs u = %.9g V, F_ext = %.9g N: %.300s", m->u, m->F_ext, why);
            return DEA_INVALID;
        }
        m->x[DEA_S_x1] = x1; m->x[DEA_S_v] = 0.0; m->x[DEA_S_phi] = phi;
    } else {
        if (!isfinite(m->x1_0) || !isfinite(m->v_0) || !isfinite(m->phi_0) || m->x1_0 <= 0.0)
            return fail(m, DEA_INVALID, "initialization failed: x1_0 must be finite and > 0 and v_0, phi_0 "
                        "finite, got x1_0 = %.17g, v_0 = %.17g", m->x1_0, m->v_0);
        m->x[DEA_S_x1] = m->x1_0; m->x[DEA_S_v] = m->v_0; m->x[DEA_S_phi] = dea_membrane_voltage(m, m->phi_0, m->u);
    }
    {  /* every branch relaxed at the initial state (the tube has hung there for ever): C^-1's entries */
        double rel[DEA_BRANCH_RELAXED_N];
        dea_branch_relaxed(m->x[DEA_S_x1], m->inv_L, rel);
        for (int b = 0; b < DEA_N_BRANCHES; b++) {
            m->x[DEA_S_BRANCH0 + 2 * b] = rel[0];
            m->x[DEA_S_BRANCH0 + 2 * b + 1] = rel[1];
        }
    }
    if (!(m->x[DEA_S_x1] <= DEA_STRETCH_MAX * m->L))  /* tubular_dea.params.STRETCH_MAX */
        return fail(m, DEA_INVALID, "initialization failed: the initial state's stretch x1/L = %.4g (x1 = %.6g m) is "
                    "beyond %g, where the elastomer's chains lock and the neo-Hookean model says nothing",
                    m->x[DEA_S_x1] / m->L, m->x[DEA_S_x1], DEA_STRETCH_MAX);
    double F;
    if (dea_force(m, m->x[DEA_S_x1], dea_membrane_voltage(m, m->x[DEA_S_phi], m->u), &F) != DEA_OK) {
        char why[DEA_MESSAGE];
        memcpy(why, m->message, DEA_MESSAGE);
        snprintf(m->message, DEA_MESSAGE, "initialization failed: %.480s", why);  /* NOLINT */
        return DEA_INVALID;
    }
    return DEA_OK;
}

/* -- eqs 29-31 (dynamics.py): the right-hand side -------------------------------------------- */
static double acceleration(const DeaModel *m, double F_el, double v, double F_ext) {
    double dv;
    dea_lean_acceleration(F_el, v, F_ext, m->g, m->c, m->inv_m, &dv);
    return dv;
}

/* The branches' energy factor rho(lambda) = W_s/w_c and its first two derivatives (viscoelastic.py: 1 for the
 * cylinder, the free uniaxial state's closed form; the surrogate's from its table's 0-V shape factor). */
static DeaResult branch_factor(const DeaModel *m, double lam, double f[3]) {
    if (m->shape_model == DEA_CYLINDER) { f[0] = 1.0; f[1] = f[2] = 0.0; return DEA_OK; }
    if (m->shape_model == DEA_UNIAXIAL) {  /* viscoelastic.uniaxial_rho: W_u/w_c; slack, its value at 1 */
        if (lam < 1.0) { dea_uniaxial_rho(1.0, f); f[1] = f[2] = 0.0; }
        else dea_uniaxial_rho(lam, f);
        return DEA_OK;
    }
    if (dea_surrogate_rho(m->sur, lam, f))
        return fail(m, DEA_DOMAIN, "x1/L = %.6g is above stretch 2, where the surrogate's table ends (its energy "
                    "factor for the viscoelastic branches too): the native FMU has no exact shape solver", lam);
    return DEA_OK;
}

/* The branches' force at x1 and a (a1, a3 of each branch that is on), and the total the disk sees; a branch
 * state that is not positive is outside the domain (viscoelastic.rates_function). */
static DeaResult branches(const DeaModel *m, double x1, const double *a, double F_el, double *F_visc,
                          double *F_total) {
    double f[DEA_UNIAXIAL_RHO_N], o[DEA_BRANCH_N > DEA_BRANCH_CYLINDER_N ? DEA_BRANCH_N : DEA_BRANCH_CYLINDER_N], F = F_el, Fv = 0.0;
    DeaResult r = branch_factor(m, x1 * m->inv_L, f);
    if (r != DEA_OK) return r;
    for (int b = 0; b < m->n_branch; b++) {
        const double a1 = a[2 * b], a3 = a[2 * b + 1];
        if (!(a1 > 0.0 && a3 > 0.0))
            return fail(m, DEA_DOMAIN, "branch %d: a1 = %.17g, a3 = %.17g: A_n must stay positive definite",
                        m->br_slot[b] + 1, a1, a3);
        if (m->shape_model == DEA_CYLINDER) dea_branch_cylinder(x1, a1, a3, m->inv_L, m->br_coef[b], 0.0, o);
        else dea_branch(x1, a1, a3, m->inv_L, m->br_coef[b], 0.0, f[0], f[1], o);
        F += o[0];
        Fv += o[0];
    }
    *F_visc = Fv;
    *F_total = F > 0.0 ? F : 0.0;  /* a membrane carries no compression */
    return DEA_OK;
}

/* The integrated states' derivatives (x1, v, then the branches that are on) at a stage with membrane voltage
 * ph: dx1/dt = v (eq 29), dv/dt of eq 30, each branch's relaxation (DynamicModel.rates). A force outside the
 * domain: its result. */
static DeaResult rates(const DeaModel *m, const double *y, double ph, double F_ext, double *k) {
    double F;
    const int b0 = m->br0;
    if (m->charge) ph = y[2];  /* the charge circuit's phi is integrated: its own stage value */
    DeaResult r = dea_force(m, y[0], ph, &F);
    if (r != DEA_OK) return r;
    k[0] = y[1];
    if (m->charge && (r = charge_rate(m, y[0], y[1], y[2], m->u, &k[2])) != DEA_OK) return r;
    if (m->n_branch) {
        double Fv;
        if ((r = branches(m, y[0], y + b0, F, &Fv, &F)) != DEA_OK) return r;
        for (int b = 0; b < m->n_branch; b++) {  /* the rates: the cylinder's kinematics on every shape model */
            double o[DEA_BRANCH_CYLINDER_N];
            dea_branch_cylinder(y[0], y[b0 + 2 * b], y[b0 + 1 + 2 * b], m->inv_L, 0.0, m->br_inv_tau[b], o);
            k[b0 + 2 * b] = o[1];
            k[b0 + 1 + 2 * b] = o[2];
        }
    }
    k[1] = acceleration(m, F, y[1], F_ext);
    return DEA_OK;
}

DeaResult dea_branch_force(const DeaModel *m, double *F) {
    double a[2 * DEA_N_BRANCHES], total;
    *F = 0.0;
    if (!m->n_branch) return DEA_OK;
    for (int j = 0; j < 2 * m->n_branch; j++) a[j] = m->x[m->int_index[m->br0 + j]];
    return branches(m, m->x[DEA_S_x1], a, 0.0, F, &total);
}

DeaResult dea_derivatives(DeaModel *m, double der[DEA_N_STATES]) {
    const int N = m->n_int;
    double y[DEA_N_INTEGRATED] = {0.0}, k[DEA_N_INTEGRATED] = {0.0};
    for (int j = 0; j < DEA_N_STATES; j++) der[j] = 0.0;  /* a branch that is off keeps its states */
    for (int j = 0; j < N; j++) y[j] = m->x[m->int_index[j]];
    DeaResult r = rates(m, y, dea_membrane_voltage(m, m->x[DEA_S_phi], m->u), m->F_ext, k);
    if (r != DEA_OK)  /* outside the domain there is no force: the caller answers Discard */
        for (int j = 0; j < N; j++) k[j] = j == 0 ? y[1] : NAN;
    for (int j = 0; j < N; j++) der[m->int_index[j]] = k[j];
    if (!m->charge) {
        der[DEA_S_phi] = 0.0;  /* the ideal source: phi is u */
        if (m->electrical_model != DEA_IDEAL) dea_rc_rate(m->x[DEA_S_phi], m->u, m->inv_tau, &der[DEA_S_phi]);
    }
    return r;
}

/* The generated Jacobian and gradient kernels' arguments (DeaKernelArgs, by name): the spring's gradient at
 * the membrane voltage, the branches' energy factor, each branch slot's states, coef and 1/tau (0 when off:
 * no force, no rate), the capacitance where the shape has it; *F_el: the spring's force, *total: the force
 * the disk sees before the clip. The result: why the spring or the branches have no gradient here (then 0). */
static DeaResult kernel_args(DeaModel *m, DeaKernelArgs *k, double *F_el, double *total) {
    const double x1 = m->x[DEA_S_x1], phi = dea_membrane_voltage(m, m->x[DEA_S_phi], m->u);
    double F;
    memset(k, 0, sizeof *k);
    k->x1 = x1; k->phi = m->x[DEA_S_phi]; k->u = m->u; k->c = m->c; k->inv_m = m->inv_m; k->inv_L = m->inv_L;
    k->inv_tau = m->inv_tau; k->rho = 1.0;
    for (int j = 0; j < 2 * DEA_N_BRANCHES; j++) k->a[j] = m->x[DEA_S_BRANCH0 + j];
    DeaResult r = dea_force_gradient(m, x1, phi, &F, &k->F_x1, &k->F_phi);
    if (r != DEA_OK) F = k->F_x1 = k->F_phi = 0.0;  /* outside the domain: no force, no gradient */
    if (dea_capacitance(m, x1, phi, &k->C, &k->C_x1, &k->C_phi) != DEA_OK) k->C = k->C_x1 = k->C_phi = 0.0;
    *F_el = *total = F;
    if (!m->n_branch) return r;
    double f[3], a[2 * DEA_N_BRANCHES], Fv = 0.0, Ft = 0.0;
    DeaResult rb = branch_factor(m, x1 * m->inv_L, f);
    for (int j = 0; j < 2 * m->n_branch; j++) a[j] = m->x[m->int_index[m->br0 + j]];
    if (rb == DEA_OK) rb = branches(m, x1, a, F, &Fv, &Ft);
    if (rb != DEA_OK) { k->rho = 0.0; return rb; }  /* no branch gradient */
    k->rho = f[0]; k->drho = f[1]; k->d2rho = f[2];
    for (int b = 0; b < m->n_branch; b++) {
        k->coef[m->br_slot[b]] = m->br_coef[b];
        k->inv_tau_n[m->br_slot[b]] = m->br_inv_tau[b];
    }
    *total = F + Fv;
    return r;
}

/* Columns: the states in their declared order, then u and F_ext: the generated kernel's entries (eqs 29-31
 * differentiated by sympy); the charge circuit's phi row by central differences of its rate. */
DeaResult dea_jacobian(DeaModel *m, double J[DEA_N_STATES][DEA_N_STATES + 2]) {
    const int U = DEA_N_STATES;
    DeaKernelArgs k;
    double F, total, e[DEA_JACOBIAN_RC_COUNT > DEA_JACOBIAN_IDEAL_COUNT ? DEA_JACOBIAN_RC_COUNT : DEA_JACOBIAN_IDEAL_COUNT];
    memset(J, 0, sizeof(double) * DEA_N_STATES * (DEA_N_STATES + 2));
    DeaResult r = kernel_args(m, &k, &F, &total);
    k.on = total > 0.0 ? 1.0 : 0.0;  /* clipped: the disk sees no force, and no gradient */
    const int ideal = m->electrical_model == DEA_IDEAL;
    if (ideal) dea_jacobian_ideal_at(&k, e);
    else if (m->charge) dea_jacobian_charge_at(&k, e);
    else dea_jacobian_rc_at(&k, e);
    const int *row = ideal ? DEA_JACOBIAN_IDEAL_ROW : m->charge ? DEA_JACOBIAN_CHARGE_ROW : DEA_JACOBIAN_RC_ROW;
    const int *col = ideal ? DEA_JACOBIAN_IDEAL_COL : m->charge ? DEA_JACOBIAN_CHARGE_COL : DEA_JACOBIAN_RC_COL;
    const int n = ideal ? DEA_JACOBIAN_IDEAL_COUNT : m->charge ? DEA_JACOBIAN_CHARGE_COUNT : DEA_JACOBIAN_RC_COUNT;
    for (int i = 0; i < n; i++) J[row[i]][col[i]] = e[i];
    if (m->charge) {  /* central differences of the charge rate, as DynamicModel._charge_row */
        const double z0[4] = {m->x[DEA_S_x1], m->x[DEA_S_v], m->x[DEA_S_phi], m->u};
        const int cols[4] = {DEA_S_x1, DEA_S_v, DEA_S_phi, U};
        for (int q = 0; q < 4; q++) {
            const int i = q < 3 ? cols[q] : DEA_S_phi;  /* u's step: phi's nominal */
            const double dz = DEA_FD_STEP * (DEA_STATE_NOMINAL_IN_L[i] * m->L + DEA_STATE_NOMINAL_ABS[i]);
            double zp[4], zm[4], fp, fm;
            for (int j = 0; j < 4; j++) zp[j] = zm[j] = z0[j];
            zp[q] += dz;
            zm[q] -= dz;
            DeaResult rc = charge_rate(m, zp[0], zp[1], zp[2], zp[3], &fp);
            if (rc == DEA_OK) rc = charge_rate(m, zm[0], zm[1], zm[2], zm[3], &fm);
            if (rc != DEA_OK) { r = rc; continue; }
            J[DEA_S_phi][cols[q]] = (fp - fm) / (2.0 * dz);
        }
    }
    return r;
}

int dea_output_gradient(DeaModel *m, unsigned vr, double row[DEA_N_STATES + 2], DeaResult *r) {
    const int U = DEA_N_STATES, ideal = m->electrical_model == DEA_IDEAL;
    memset(row, 0, sizeof(double) * (DEA_N_STATES + 2));
    *r = DEA_OK;
    for (int j = 0; j < DEA_N_STATES; j++)
        if (vr == DEA_STATE_VRS[j]) {  /* a state reads as itself; phi as u with the ideal source */
            row[j == DEA_S_phi && ideal ? U : j] = 1.0;
            return 1;
        }
    const double x1 = m->x[DEA_S_x1], phi = dea_membrane_voltage(m, m->x[DEA_S_phi], m->u);
    static const unsigned OUTPUTS[] = DEA_GRADIENT_OUTPUTS;
    int which = -1;
    for (int i = 0; i < (int)(sizeof OUTPUTS / sizeof OUTPUTS[0]); i++) if (vr == OUTPUTS[i]) which = i;
    if (which >= 0) {  /* the generated kernel's gradients (the outputs' by sympy) */
        DeaKernelArgs k;
        double F, total, f[3], C, Cx, Cp, e[DEA_OUTPUT_GRADIENT_RC_COUNT];
        const DeaResult rf = kernel_args(m, &k, &F, &total);
        if (vr == VR_F_el && (*r = rf, rf != DEA_OK || !(F > 0.0)))
            return 1;  /* outside the domain (*r says) or slack: no force, no gradient */
        if (vr == VR_F_visc && (!m->n_branch || (*r = branch_factor(m, x1 * m->inv_L, f)) != DEA_OK))
            return 1;  /* the branches' own force: its gradient whatever the total (a huge F_el: no clip) */
        if ((vr == VR_C_mem || vr == VR_Q_mem) && (*r = dea_capacitance(m, x1, phi, &C, &Cx, &Cp)) != DEA_OK)
            return 1;
        if (ideal) dea_output_gradient_ideal_at(&k, e);  /* the membrane voltage's column: u's with ideal */
        else dea_output_gradient_rc_at(&k, e);
        const int *rows = ideal ? DEA_OUTPUT_GRADIENT_IDEAL_ROW : DEA_OUTPUT_GRADIENT_RC_ROW;
        const int *cols = ideal ? DEA_OUTPUT_GRADIENT_IDEAL_COL : DEA_OUTPUT_GRADIENT_RC_COL;
        const int n = ideal ? DEA_OUTPUT_GRADIENT_IDEAL_COUNT : DEA_OUTPUT_GRADIENT_RC_COUNT;
        for (int i = 0; i < n; i++)
            if (rows[i] == which) row[cols[i]] = e[i];
        return 1;
    }
    if (vr == VR_I_amp) {  /* central differences in x1, v, the membrane voltage and u (u twice with ideal) */
        const double z0[4] = {x1, m->x[DEA_S_v], phi, m->u};
        const int col[4] = {DEA_S_x1, DEA_S_v, ideal ? U : DEA_S_phi, U};  /* the membrane voltage: u with ideal */
        for (int k = 0; k < 4; k++) {
            const int i = k < 3 ? (k == 2 ? DEA_S_phi : col[k]) : DEA_S_phi;
            const double dz = DEA_FD_STEP * (DEA_STATE_NOMINAL_IN_L[i] * m->L + DEA_STATE_NOMINAL_ABS[i]);
            double zp[4], zm[4], fp, fm;
            for (int j = 0; j < 4; j++) zp[j] = zm[j] = z0[j];
            zp[k] += dz;
            zm[k] -= dz;
            DeaResult rk = dea_amplifier_current(m, zp[0], zp[1], zp[2], zp[3], &fp);
            if (rk == DEA_OK) rk = dea_amplifier_current(m, zm[0], zm[1], zm[2], zm[3], &fm);
            if (rk != DEA_OK) { *r = rk; continue; }  /* a difference across the domain's edge: none */
            row[col[k]] += (fp - fm) / (2.0 * dz);
        }
        return 1;
    }
    return 0;
}

/* -- time stepping (stepping.py: Plant.step and integrate), for any number of integrated states ------ */
DeaResult dea_step(DeaModel *m, double h) {
    enum { STAGES = 7 };
    const int N = m->n_int;  /* x1, v and the branches that are on: with none, the elastic model's two */
    const double u = m->u, F_ext = m->F_ext;
    DeaResult r;
    if (!isfinite(u) || !isfinite(F_ext))
        return fail(m, DEA_INPUT, "non-finite input: u = %.17g, F_ext = %.17g", u, F_ext);
    if (!(isfinite(h) && h > 0.0))
        return fail(m, DEA_INPUT, "communication step must be finite and > 0, got %.17g", h);
    const double rtol = m->cs_tolerance, inv_tau = 1.0 / m->tau;
    const double phi_start = dea_membrane_voltage(m, m->x[DEA_S_phi], u), d0 = phi_start - u;
    double y[N], yn[N], k[STAGES][N], atol[N];
    for (int j = 0; j < N; j++) {
        const int i = m->int_index[j];
        y[j] = m->x[i];
        atol[j] = rtol * m->L * DEA_ATOL_IN_L[i];  /* the Python stepper's operations exactly */
        if (DEA_ATOL_ABS[i] != 0.0) atol[j] += rtol * DEA_ATOL_ABS[i];
    }
    double s = 0.0, hs = m->has_substep ? m->substep : fmin(h, DEA_FIRST_SUBSTEP), substep = m->substep;
    int has_substep = m->has_substep;  /* hs is cut to h by the loop */
    const double fsal_key = m->charge ? u : phi_start;  /* the charge circuit's rates depend on u itself */
    int fsal = m->has_fsal && m->fsal_phi == fsal_key && m->fsal_F_ext == F_ext;
    for (int j = 0; fsal && j < N; j++) fsal = m->fsal_y[j] == y[j];
    if (fsal) {
        k[0][0] = y[1];
        for (int j = 1; j < N; j++) k[0][j] = m->fsal_k[j];
    } else if ((r = rates(m, y, u + d0, F_ext, k[0])) != DEA_OK) {
        return r;  /* the state itself: no sub-step avoids it */
    }
    int n_reject = 0;
    long n_sub = 0;
    while (s < h) {
        int last = s + hs >= h * (1.0 - DEA_LAST_SLACK);
        double proposed = hs;
        if (last) hs = h - s;
        double ph_end;
        dea_rc_exact(u, d0, s + hs, inv_tau, &ph_end);
        UNROLL
        for (int i = 1; i < STAGES; i++) {  /* stages 2..7 (7: the solution, FSAL), as stepping.py orders them */
            const double *a = DEA_DP_A[i - 1];
            UNROLL
            for (int j = 0; j < N; j++) {
                if (i == 1) { yn[j] = y[j] + hs * a[0] * k[0][j]; continue; }
                double acc = a[0] * k[0][j];
                UNROLL
                for (int l = 1; l < i; l++)
                    if (a[l] != 0.0) acc += a[l] * k[l][j];
                yn[j] = y[j] + hs * acc;
            }
            const double c = DEA_DP_C[i - 1];
            double ph = ph_end;
            if (c != 1.0) dea_rc_exact(u, d0, s + c * hs, inv_tau, &ph);
            if ((r = rates(m, yn, ph, F_ext, k[i])) != DEA_OK) goto stage_failed;
        }
        double sum = 0.0;
        UNROLL
        for (int j = 0; j < N; j++) {
            double e = DEA_DP_E[0] * k[0][j];
            UNROLL
            for (int l = 1; l < STAGES; l++)
                if (DEA_DP_E[l] != 0.0) e += DEA_DP_E[l] * k[l][j];
            e *= hs;
            const double sc = atol[j] + rtol * fmax(fabs(y[j]), fabs(yn[j]));
            sum += pow(e / sc, 2.0);
        }
        double err = sqrt(sum * (1.0 / N));  /* stepping.integrator_source: sqrt(1/n * sum) */
        if (err <= 1.0 || hs <= DEA_MIN_SUBSTEP * fmax(1.0, h)) {
            s = last ? h : s + hs;
            for (int j = 0; j < N; j++) { y[j] = yn[j]; k[0][j] = k[STAGES - 1][j]; }
            double fac = err > DEA_ERROR_FLOOR ? DEA_SAFETY * pow(err, DEA_ACCEPT_EXPONENT) : DEA_MAX_GROWTH;
            hs = hs * fmin(DEA_MAX_GROWTH, fmax(DEA_MAX_SHRINK, fac));
            substep = (hs >= proposed || !last) ? hs : proposed;  /* never carry a cut-short sub-step */
            has_substep = 1;
            if (++n_sub >= DEA_MAX_SUBSTEPS && s < h)
                return fail(m, DEA_CONVERGENCE, "a communication step of %.6g s needs more than %ld internal "
                            "sub-steps: take shorter steps", h, DEA_MAX_SUBSTEPS);
        } else {
            if (++n_reject > DEA_MAX_REJECTIONS)
                return fail(m, DEA_CONVERGENCE, "internal integration: too many rejected sub-steps");
            hs *= fmax(DEA_REJECT_SHRINK, DEA_SAFETY * pow(err, DEA_REJECT_EXPONENT));
        }
        continue;
    stage_failed:  /* a stage outside the domain: the trajectory's own edge, or a sub-step to shrink */
        if (r != DEA_DOMAIN || hs <= DEA_EDGE_SUBSTEP) return r;
        if (++n_reject > DEA_MAX_REJECTIONS)
            return fail(m, DEA_CONVERGENCE, "internal integration: too many rejected sub-steps");
        hs *= DEA_REJECT_SHRINK;
    }
    double phi;  /* the charge circuit's phi is integrated (y[2]); the RC circuit's exact */
    if (m->charge) phi = y[2];
    else dea_rc_exact(u, d0, h, inv_tau, &phi);
    for (int j = 0; j < N; j++)
        if (!isfinite(y[j])) return fail(m, DEA_CONVERGENCE, "the step by %.3g s gave a non-finite state", h);
    if (y[0] <= 0.0)
        return fail(m, DEA_DOMAIN, "the step by %.3g s would take the bottom disk to x1 = %.6g m, through the "
                    "top disk (x1 <= 0): the model has no contact", h, y[0]);
    for (int j = 0; j < N; j++) {
        m->x[m->int_index[j]] = y[j];
        m->fsal_y[j] = y[j];
        m->fsal_k[j] = k[0][j];
    }
    m->x[DEA_S_phi] = phi;
    m->substep = substep; m->has_substep = has_substep;
    m->fsal_phi = m->charge ? u : dea_membrane_voltage(m, phi, u); m->fsal_F_ext = F_ext; m->has_fsal = 1;
    return DEA_OK;
}

void dea_stiffness_hint(const DeaModel *m, double h, char *buf, size_t n) {  /* DynamicModel.stiffness_hint */
    buf[0] = '\0';
    if (m->charge) {  /* the circuit's time constant, C of the undeformed tube (the order of magnitude) */
        const double tau_c = m->k_c / (m->inv_rs + m->inv_leak);
        if (tau_c < DEA_STIFF_TAU_FRACTION * h) {
            const int leak = m->inv_leak != 0.0;
            snprintf(buf, n, "; the charge circuit's time constant %s = %.3g s (C: the undeformed tube's) is far below "
                     "this step: the explicit integration follows it with sub-steps of about 3 times that, so take "
                     "shorter steps, or model exchange%s", leak ? "C R_series R_leak/(R_series + R_leak)" : "C R_series",
                     tau_c, leak ? "" : ", or electrical_model = rc with tau = C R_series (eq 31, integrated exactly)");
            return;
        }
    }
    int fast = -1;
    for (int b = 0; b < m->n_branch; b++)
        if (fast < 0 || m->br_inv_tau[b] > m->br_inv_tau[fast]) fast = b;
    if (fast < 0 || !(1.0 / m->br_inv_tau[fast] < DEA_STIFF_TAU_FRACTION * h)) return;
    snprintf(buf, n, "; visco_tau%d = %.3g s is far below this step: the explicit integration follows the branch "
             "with sub-steps of about 3 tau, so take shorter steps, or model exchange", m->br_slot[fast] + 1,
             1.0 / m->br_inv_tau[fast]);
}
