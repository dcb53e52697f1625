/* The tubular DEA's lumped model in C99 (see dea_model.h): springs, eqs 29-31, time stepping. */
#include "dea_model.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "dea_table.h"
#include "dea_variables.h"

#define PI 3.14159265358979323846

/* Dormand-Prince 5(4), as tubular_dea/stepping.py. */
static const double C2 = 1.0 / 5, C3 = 3.0 / 10, C4 = 4.0 / 5, C5 = 8.0 / 9;
static const double A21 = 1.0 / 5;
static const double A31 = 3.0 / 40, A32 = 9.0 / 40;
static const double A41 = 44.0 / 45, A42 = -56.0 / 15, A43 = 32.0 / 9;
static const double A51 = 19372.0 / 6561, A52 = -25360.0 / 2187, A53 = 64448.0 / 6561, A54 = -212.0 / 729;
static const double A61 = 9017.0 / 3168, A62 = -355.0 / 33, A63 = 46732.0 / 5247, A64 = 49.0 / 176,
                    A65 = -5103.0 / 18656;
static const double B1 = 35.0 / 384, B3 = 500.0 / 1113, B4 = 125.0 / 192, B5 = -2187.0 / 6784, B6 = 11.0 / 84;
static const double E1 = 71.0 / 57600, E3 = -71.0 / 16695, E4 = 71.0 / 1920, E5 = -17253.0 / 339200,
                    E6 = 22.0 / 525, E7 = -1.0 / 40;
/* Step-size control, as stepping.py. */
static const double SAFETY = 0.9, ACCEPT_EXPONENT = -0.2, REJECT_EXPONENT = -0.25, MAX_GROWTH = 5.0,
                    MAX_SHRINK = 0.2, REJECT_SHRINK = 0.1, ERROR_FLOOR = 1e-10, FIRST_SUBSTEP = 1e-3,
                    MIN_SUBSTEP = 1e-14, VELOCITY_SCALE = 100.0, EDGE_SUBSTEP = 1e-9;
static const int MAX_REJECTIONS = 200;
static const long MAX_SUBSTEPS = 200000;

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
    m->R = DEA_START_R; m->H = DEA_START_H; m->L = DEA_START_L; m->mu = DEA_START_mu; m->eps = DEA_START_eps;
    m->m = DEA_START_m; m->c = DEA_START_c; m->tau = DEA_START_tau; m->g = DEA_START_g;
    m->shape_model = DEA_START_shape_model;
    m->electrical_model = DEA_START_electrical_model;
    m->init_equilibrium = DEA_START_init_equilibrium;
    m->x1_0 = DEA_START_x1_0; m->v_0 = DEA_START_v_0; m->phi_0 = DEA_START_phi_0;
    m->cs_tolerance = DEA_START_cs_tolerance; m->shape_rtol = DEA_START_shape_rtol;
    m->u = DEA_START_u; m->F_ext = DEA_START_F_ext;
    m->x1 = m->L;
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
    double e = m->k_e * phi * phi;
    if (e >= 1.0) return fail(m, DEA_DOMAIN,
        "phi = %.6g V reaches H sqrt(mu/eps) = %.6g V: A = 1 - Phi*^2 <= 0, eq 24 has no positive root",
        phi, m->voltage_scale);
    double lam = x1 * m->inv_L;
    double f = m->fs * ((1.0 - e) * lam - 1.0 / (lam * lam * lam));
    *F = f > 0.0 ? f : 0.0;
    return DEA_OK;
}

/* Free uniaxial state (s2 = 0): t = lam - 1/(lam^3 rho2) - e lam rho2, rho2 = 1/sqrt(lam^2 (1 - e lam^2)). */
static DeaResult uniaxial_t(const DeaModel *m, double lam, double e, double *t) {
    double a = 1.0 - e * lam * lam;
    if (a <= 0.0) return fail(m, DEA_DOMAIN,
        "x1/L = %.6g at Phi*^2 = %.6g: 1 - Phi*^2 lambda^2 <= 0, no free uniaxial state", lam, e);
    double rho2 = 1.0 / sqrt(lam * lam * a);
    *t = lam - 1.0 / (pow(lam, 3.0) * rho2) - e * lam * rho2;
    return DEA_OK;
}

static DeaResult uniaxial_force(const DeaModel *m, double x1, double phi, double *F) {
    double t;
    DeaResult r = uniaxial_t(m, x1 * m->inv_L, m->k_e * phi * phi, &t);
    if (r != DEA_OK) return r;
    *F = t > 0.0 ? m->fs * t : 0.0;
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
    if (m->shape_model == DEA_CYLINDER) {  /* eq 34 differentiated */
        double e = m->k_e * phi * phi, lam = x1 * m->inv_L;
        *dF_dx1 = m->fs * m->inv_L * ((1.0 - e) + 3.0 / pow(lam, 4.0));
        *dF_dphi = -m->fs * lam * 2.0 * m->k_e * phi;
        return DEA_OK;
    }
    /* uniaxial: central differences, as springs.central_gradient */
    double dx = 1e-7 * x1, dp = 1e-7 * fmax(fabs(phi), m->voltage_scale * 1e-3), a, b, c, d;
    if ((r = dea_force(m, x1 + dx, phi, &a)) || (r = dea_force(m, x1 - dx, phi, &b)) ||
        (r = dea_force(m, x1, phi + dp, &c)) || (r = dea_force(m, x1, phi - dp, &d)))
        return r;
    *dF_dx1 = (a - b) / (2 * dx);
    *dF_dphi = (c - d) / (2 * dp);
    return DEA_OK;
}

/* -- static equilibrium (the force-controlled problem) -------------------------------------- */
static double quartic_root(double A, double B, double C) {  /* material.positive_quartic_root */
    double lam = B / A + pow(C / A, 0.25);
    for (int i = 0; i < 60; i++) {
        double f = ((A * lam - B) * lam) * lam * lam - C;
        double df = (4.0 * A * lam - 3.0 * B) * lam * lam;
        double step = f / df;
        lam = lam - step;
        if (fabs(step) <= 1e-15 * lam) break;
    }
    return lam;
}

static DeaResult uniaxial_stretch(DeaModel *m, double t_target, double e, double *lam) {
    /* the rising branch: the largest force by golden section, then bisection below it */
    double lo = 1.0, hi = e > 1e-12 ? 0.999999 / sqrt(e) : 50.0, t1, t2;
    const double gr = 0.5 * (sqrt(5.0) - 1.0);
    while (hi - lo > 1e-12 * hi) {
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
    double a = 1e-3, t;
    for (uniaxial_t(m, a, e, &t); t >= t_target && a < lam_max; uniaxial_t(m, a, e, &t)) a *= 2.0;
    double b = lam_max;
    for (int i = 0; i < 200 && b - a > 1e-15 * b; i++) {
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
    double a = fmax(1e-3, lo - 1.0), b = hi;
    for (int i = 0; i < 200 && b - a > 1e-15 * b; i++) {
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

static DeaResult check_parameters(DeaModel *m) {
    const char *names[] = {"R", "H", "L", "mu", "eps", "m", "c", "tau", "g"};
    double values[] = {m->R, m->H, m->L, m->mu, m->eps, m->m, m->c, m->tau, m->g};
    const char *units[] = DEA_PARAMETER_UNITS;
    for (int i = 0; i < 9; i++) {
        int nonneg = i >= 6 && i != 7;  /* c and g may be 0 */
        if (!isfinite(values[i]) || (nonneg ? values[i] < 0.0 : values[i] <= 0.0)) {
            snprintf(m->message, DEA_MESSAGE, "initialization failed: parameter %s must be finite and %s, got %.17g "
                     "%s", names[i], nonneg ? ">= 0" : "> 0", values[i], units[i]);
            return DEA_INVALID;
        }
    }
    const double aspect = m->L / m->R;  /* tubular_dea.params: ASPECT_RATIO_RANGE, H_OVER_R_MAX */
    if (!(aspect >= DEA_ASPECT_MIN && aspect <= DEA_ASPECT_MAX))
        return fail(m, DEA_INVALID, "initialization failed: aspect ratio L/R = %.4g (L = %g m, R = %g m) is "
                    "outside the model's range [%g, %g]", aspect, m->L, m->R, DEA_ASPECT_MIN, DEA_ASPECT_MAX);
    if (m->H > DEA_H_OVER_R_MAX * m->R)
        return fail(m, DEA_INVALID, "initialization failed: H/R = %.4g (H = %g m, R = %g m) is above %g: the "
                    "membrane model needs a wall thin against its radius (the field Phi/H of eq 16 is then 10 %% "
                    "off)", m->H / m->R, m->H, m->R, DEA_H_OVER_R_MAX);
    if (!(m->cs_tolerance >= 1e-14 && m->cs_tolerance <= 1e-2))
        return fail(m, DEA_INVALID, "initialization failed: parameter cs_tolerance must be in [1e-14, 1e-2], "
                    "got %.17g", m->cs_tolerance);
    if (!(m->shape_rtol >= 1e-14 && m->shape_rtol <= 1e-4))
        return fail(m, DEA_INVALID, "initialization failed: parameter shape_rtol must be in [1e-14, 1e-4], "
                    "got %.17g", m->shape_rtol);
    if (!isfinite(m->u) || !isfinite(m->F_ext))
        return fail(m, DEA_INVALID, "initialization failed: inputs must be finite, got u = %.17g, F_ext = %.17g",
                    m->u, m->F_ext);
    if (m->shape_model == DEA_EXACT) {
        snprintf(m->message, DEA_MESSAGE, "initialization failed: shape_model exact is not in the native FMU "
                 "(it solves the shape's boundary value problem at every call); use the Python FMUs "
                 "(dist/TubularDEA.fmu, dist/TubularDEA_fmi3.fmu) for it");
        return DEA_INVALID;
    }
    if (m->shape_model < DEA_CYLINDER || m->shape_model > DEA_SURROGATE)
        return fail(m, DEA_INVALID, "initialization failed: unknown shape_model %d", m->shape_model);
    if (m->electrical_model != DEA_RC && m->electrical_model != DEA_IDEAL)
        return fail(m, DEA_INVALID, "initialization failed: unknown electrical_model %d",
                    m->electrical_model);
    return DEA_OK;
}

DeaResult dea_initialize(DeaModel *m) {
    DeaResult r = check_parameters(m);
    if (r != DEA_OK) return r;
    m->fs = 2.0 * PI * m->R * m->H * m->mu;
    m->k_e = m->eps / (m->mu * m->H * m->H);
    m->inv_L = 1.0 / m->L;
    m->inv_m = 1.0 / m->m;
    m->inv_tau = 1.0 / m->tau;
    m->voltage_scale = m->H * sqrt(m->mu / m->eps);
    m->has_substep = m->has_fsal = 0;
    dea_free(m);
    if (m->shape_model == DEA_SURROGATE && !(m->sur = dea_surrogate_new(m->L / m->R)))
        return fail(m, DEA_INVALID, "initialization failed: L/R = %.6g lies outside the surrogate's table "
                    "[%g, %g]; the native FMU has no exact shape solver (the Python FMUs use it there)",
                    m->L / m->R, DEA_TABLE_A_MIN, DEA_TABLE_A_MAX);
    if (m->init_equilibrium) {
        double x1 = 0.0;
        if ((r = equilibrium(m, m->u, &x1)) != DEA_OK) {
            char why[DEA_MESSAGE];
            memcpy(why, m->message, DEA_MESSAGE);
            snprintf(m->message, DEA_MESSAGE, "initialization failed: no static equilibrium for the initial "
                     "inputs u = %.9g V, F_ext = %.9g N: %.300s", m->u, m->F_ext, why);
            return DEA_INVALID;
        }
        m->x1 = x1; m->v = 0.0; m->phi = m->u;
    } else {
        if (!isfinite(m->x1_0) || !isfinite(m->v_0) || !isfinite(m->phi_0) || m->x1_0 <= 0.0)
            return fail(m, DEA_INVALID, "initialization failed: x1_0 must be finite and > 0 and v_0, phi_0 "
                        "finite, got x1_0 = %.17g, v_0 = %.17g", m->x1_0, m->v_0);
        m->x1 = m->x1_0; m->v = m->v_0; m->phi = dea_membrane_voltage(m, m->phi_0, m->u);
    }
    if (!(m->x1 <= DEA_STRETCH_MAX * m->L))  /* tubular_dea.params.STRETCH_MAX */
        return fail(m, DEA_INVALID, "initialization failed: the initial state's stretch x1/L = %.4g (x1 = %.6g m) is "
                    "beyond %g, where the elastomer's chains lock and the neo-Hookean model says nothing",
                    m->x1 / m->L, m->x1, DEA_STRETCH_MAX);
    double F;
    if (dea_force(m, m->x1, dea_membrane_voltage(m, m->phi, m->u), &F) != DEA_OK) {
        char why[DEA_MESSAGE];
        memcpy(why, m->message, DEA_MESSAGE);
        snprintf(m->message, DEA_MESSAGE, "initialization failed: %.480s", why);  /* NOLINT */
        return DEA_INVALID;
    }
    return DEA_OK;
}

/* -- eqs 29-31 (dynamics.py) ---------------------------------------------------------------- */
static double acceleration(const DeaModel *m, double F_el, double v, double F_ext) {
    return m->g + (F_ext - F_el - m->c * v) * m->inv_m;
}

DeaResult dea_derivatives(DeaModel *m, double der[3]) {
    double F;
    DeaResult r = dea_force(m, m->x1, dea_membrane_voltage(m, m->phi, m->u), &F);
    if (r != DEA_OK) F = NAN;  /* outside the domain there is no force: the caller answers Discard */
    der[0] = m->v;
    der[1] = acceleration(m, F, m->v, m->F_ext);
    der[2] = m->electrical_model == DEA_IDEAL ? 0.0 : (m->u - m->phi) * m->inv_tau;
    return r;
}

/* -- time stepping (stepping.py: Plant.step and integrate) ---------------------------------- */
/* A stage's force: outside the domain the sub-step is rejected (stage_failed), as in stepping.py. */
#define FORCE(x, ph, out) do { if ((r = dea_force(m, (x), (ph), &(out))) != DEA_OK) goto stage_failed; } while (0)

DeaResult dea_step(DeaModel *m, double h) {
    const double u = m->u, F_ext = m->F_ext;
    DeaResult r;
    if (!isfinite(u) || !isfinite(F_ext))
        return fail(m, DEA_INPUT, "non-finite input: u = %.17g, F_ext = %.17g", u, F_ext);
    if (!(isfinite(h) && h > 0.0))
        return fail(m, DEA_INPUT, "communication step must be finite and > 0, got %.17g", h);
    const double rtol = m->cs_tolerance, inv_tau = 1.0 / m->tau;
    const double phi_start = dea_membrane_voltage(m, m->phi, u), d0 = phi_start - u;
    const double atol_x = rtol * m->L, atol_v = rtol * m->L * VELOCITY_SCALE;
    double x = m->x1, v = m->v, s = 0.0, F;
    double hs = m->has_substep ? m->substep : fmin(h, FIRST_SUBSTEP), substep = m->substep;
    int has_substep = m->has_substep;  /* hs is cut to h by the loop */
    double k1x, k1v;
    if (m->has_fsal && m->fsal[0] == x && m->fsal[1] == v && m->fsal[2] == phi_start && m->fsal[3] == F_ext) {
        k1v = m->fsal[4];
    } else {
        if ((r = dea_force(m, x, u + d0, &F)) != DEA_OK) return r;  /* the state itself: no sub-step avoids it */
        k1v = acceleration(m, F, v, F_ext);
    }
    k1x = v;
    int n_reject = 0;
    long n_sub = 0;
    while (s < h) {
        int last = s + hs >= h * (1.0 - 1e-12);
        double proposed = hs;
        if (last) hs = h - s;
        double x2 = x + hs * A21 * k1x, v2 = v + hs * A21 * k1v, k2x = v2, k2v;
        FORCE(x2, u + d0 * exp(-(s + C2 * hs) * inv_tau), F);
        k2v = acceleration(m, F, v2, F_ext);
        double x3 = x + hs * (A31 * k1x + A32 * k2x), v3 = v + hs * (A31 * k1v + A32 * k2v), k3x = v3, k3v;
        FORCE(x3, u + d0 * exp(-(s + C3 * hs) * inv_tau), F);
        k3v = acceleration(m, F, v3, F_ext);
        double x4 = x + hs * (A41 * k1x + A42 * k2x + A43 * k3x), v4 = v + hs * (A41 * k1v + A42 * k2v + A43 * k3v);
        double k4x = v4, k4v;
        FORCE(x4, u + d0 * exp(-(s + C4 * hs) * inv_tau), F);
        k4v = acceleration(m, F, v4, F_ext);
        double x5 = x + hs * (A51 * k1x + A52 * k2x + A53 * k3x + A54 * k4x);
        double v5 = v + hs * (A51 * k1v + A52 * k2v + A53 * k3v + A54 * k4v), k5x = v5, k5v;
        FORCE(x5, u + d0 * exp(-(s + C5 * hs) * inv_tau), F);
        k5v = acceleration(m, F, v5, F_ext);
        double ph_end = u + d0 * exp(-(s + hs) * inv_tau);
        double x6 = x + hs * (A61 * k1x + A62 * k2x + A63 * k3x + A64 * k4x + A65 * k5x);
        double v6 = v + hs * (A61 * k1v + A62 * k2v + A63 * k3v + A64 * k4v + A65 * k5v), k6x = v6, k6v;
        FORCE(x6, ph_end, F);
        k6v = acceleration(m, F, v6, F_ext);
        double xn = x + hs * (B1 * k1x + B3 * k3x + B4 * k4x + B5 * k5x + B6 * k6x);
        double vn = v + hs * (B1 * k1v + B3 * k3v + B4 * k4v + B5 * k5v + B6 * k6v), k7x = vn, k7v;
        FORCE(xn, ph_end, F);
        k7v = acceleration(m, F, vn, F_ext);
        double ex = hs * (E1 * k1x + E3 * k3x + E4 * k4x + E5 * k5x + E6 * k6x + E7 * k7x);
        double ev = hs * (E1 * k1v + E3 * k3v + E4 * k4v + E5 * k5v + E6 * k6v + E7 * k7v);
        double sx = atol_x + rtol * fmax(fabs(x), fabs(xn)), sv = atol_v + rtol * fmax(fabs(v), fabs(vn));
        double err = sqrt(0.5 * (pow(ex / sx, 2.0) + pow(ev / sv, 2.0)));
        if (err <= 1.0 || hs <= MIN_SUBSTEP * fmax(1.0, h)) {
            s = last ? h : s + hs;
            x = xn; v = vn;
            k1x = k7x; k1v = k7v;
            double fac = err > ERROR_FLOOR ? SAFETY * pow(err, ACCEPT_EXPONENT) : MAX_GROWTH;
            hs = hs * fmin(MAX_GROWTH, fmax(MAX_SHRINK, fac));
            substep = (hs >= proposed || !last) ? hs : proposed;  /* never carry a cut-short sub-step */
            has_substep = 1;
            if (++n_sub >= MAX_SUBSTEPS && s < h)
                return fail(m, DEA_CONVERGENCE, "a communication step of %.6g s needs more than %ld internal "
                            "sub-steps: take shorter steps", h, MAX_SUBSTEPS);
        } else {
            if (++n_reject > MAX_REJECTIONS)
                return fail(m, DEA_CONVERGENCE, "internal integration: too many rejected sub-steps");
            hs *= fmax(REJECT_SHRINK, SAFETY * pow(err, REJECT_EXPONENT));
        }
        continue;
    stage_failed:  /* a stage outside the domain: the trajectory's own edge, or a sub-step to shrink */
        if (r != DEA_DOMAIN || hs <= EDGE_SUBSTEP) return r;
        if (++n_reject > MAX_REJECTIONS)
            return fail(m, DEA_CONVERGENCE, "internal integration: too many rejected sub-steps");
        hs *= REJECT_SHRINK;
    }
    double phi = u + d0 * exp(-h * inv_tau);
    if (!isfinite(x) || !isfinite(v))
        return fail(m, DEA_CONVERGENCE, "the step by %.3g s gave a non-finite state", h);
    if (x <= 0.0)
        return fail(m, DEA_DOMAIN, "the step by %.3g s would take the bottom disk to x1 = %.6g m, through the "
                    "top disk (x1 <= 0): the model has no contact", h, x);
    m->x1 = x; m->v = v; m->phi = phi;
    m->substep = substep; m->has_substep = has_substep;
    m->fsal[0] = x; m->fsal[1] = v; m->fsal[2] = dea_membrane_voltage(m, phi, u); m->fsal[3] = F_ext;
    m->fsal[4] = k1v; m->has_fsal = 1;
    return DEA_OK;
}
