/* The surrogate spring in C99 (see dea_surrogate.h). */
#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 200112L  /* sched_yield under -std=c99 */
#endif
#include "dea_surrogate.h"

#if defined(_WIN32)
#include <windows.h>  /* Sleep: the cache's lock yields */
#if defined(_MSC_VER)
#include <intrin.h>
#endif
#define YIELD() Sleep(0)
#else
#include <sched.h>
#define YIELD() sched_yield()
#endif

#include <math.h>
#include <stdlib.h>

#include "dea_table.h"
#include "dea_variables.h"

#define PI DEA_PI  /* dea_variables.h: math.pi */

typedef struct {  /* a not-a-knot cubic spline: c[4 i + k] multiplies (x - x_i)^(3 - k) */
    int n;
    double *x, *c;
} Cubic;

typedef struct {  /* bicubic pieces: C[((i * ny) + j) * 16 + 4 a + d] multiplies dx^a dy^d */
    int nx, ny;
    double *ux, *uy, *C;
} Bicubic;

typedef struct {
    double e0, inv_de;
    Cubic lo, hi, dt_lo, dc_lo;
    Bicubic t, c;  /* the force t and the capacitance c, both in (eta, sigma) */
} Patch;

struct DeaSurrogate {
    double aspect_ratio;  /* the key of the process's cache (dea_surrogate_new) */
    int refs;             /* the instances that use it; under the cache's lock */
    DeaSurrogate *next;
    double e_star, e_max;
    Patch patch[2];
    Cubic k;  /* the 0-V shape factor in x = sqrt(lam - 1) / DEA_K_U_MAX (surrogate._k_slice) */
    Cubic rho;  /* the viscoelastic branches' energy factor in x (SurrogateSpring.energy_factor) */
    double inv_k_u, k_rest;
};

static void lobatto(int n, double *x) {
    for (int i = 0; i < n; i++) x[i] = 0.5 * (1.0 - cos(PI * i / (n - 1)));
}

/* Barycentric weights of the Lobatto points of [0, 1] at x (surrogate_table.interpolation_matrix). */
static void weights(int n, double x, double *row) {
    double sum = 0.0;
    for (int j = 0; j < n; j++) {
        double node = 0.5 * (1.0 - cos(PI * j / (n - 1)));
        if (x == node) {
            for (int k = 0; k < n; k++) row[k] = k == j;
            return;
        }
        double w = (j % 2 ? -1.0 : 1.0) * ((j == 0 || j == n - 1) ? 0.5 : 1.0);
        row[j] = w / (x - node);
        sum += row[j];
    }
    for (int j = 0; j < n; j++) row[j] /= sum;
}

/* Slopes of the not-a-knot interpolating cubic (scipy's CubicSpline formulation, tridiagonal). */
static int notaknot(int n, const double *x, const double *y, double *out_c) {
    double *dx = malloc(n * sizeof *dx), *m = malloc(n * sizeof *m), *a = malloc(n * sizeof *a),
           *b = malloc(n * sizeof *b), *cc = malloc(n * sizeof *cc), *r = malloc(n * sizeof *r);
    if (!dx || !m || !a || !b || !cc || !r) { free(dx); free(m); free(a); free(b); free(cc); free(r); return 1; }
    for (int i = 0; i < n - 1; i++) { dx[i] = x[i + 1] - x[i]; m[i] = (y[i + 1] - y[i]) / dx[i]; }
    /* rows: a[i] s[i-1] + b[i] s[i] + cc[i] s[i+1] = r[i] */
    b[0] = dx[1]; cc[0] = x[2] - x[0]; a[0] = 0.0;
    r[0] = ((dx[0] + 2.0 * cc[0]) * dx[1] * m[0] + dx[0] * dx[0] * m[1]) / cc[0];
    for (int i = 1; i < n - 1; i++) {
        a[i] = dx[i]; b[i] = 2.0 * (dx[i - 1] + dx[i]); cc[i] = dx[i - 1];
        r[i] = 3.0 * (dx[i] * m[i - 1] + dx[i - 1] * m[i]);
    }
    double d = x[n - 1] - x[n - 3];
    a[n - 1] = d; b[n - 1] = dx[n - 3]; cc[n - 1] = 0.0;
    r[n - 1] = (dx[n - 2] * dx[n - 2] * m[n - 3] + (2.0 * d + dx[n - 2]) * dx[n - 3] * m[n - 2]) / d;
    /* Thomas algorithm */
    for (int i = 1; i < n; i++) {
        double f = a[i] / b[i - 1];
        b[i] -= f * cc[i - 1];
        r[i] -= f * r[i - 1];
    }
    double *s = a;  /* reuse */
    s[n - 1] = r[n - 1] / b[n - 1];
    for (int i = n - 2; i >= 0; i--) s[i] = (r[i] - cc[i] * s[i + 1]) / b[i];
    for (int i = 0; i < n - 1; i++) {
        double h = dx[i], t = (s[i] + s[i + 1] - 2.0 * m[i]) / h;
        out_c[4 * i] = t / h;
        out_c[4 * i + 1] = (m[i] - s[i]) / h - t;
        out_c[4 * i + 2] = s[i];
        out_c[4 * i + 3] = y[i];
    }
    free(dx); free(m); free(b); free(cc); free(r); free(s);
    return 0;
}

static int cubic_new(Cubic *q, int n, const double *x, const double *y) {
    q->n = n;
    q->x = malloc(n * sizeof *q->x);
    q->c = malloc(4 * (n - 1) * sizeof *q->c);
    if (!q->x || !q->c) return 1;
    for (int i = 0; i < n; i++) q->x[i] = x[i];
    return notaknot(n, x, y, q->c);
}

static int interval(const double *x, int n, double v) {  /* bisect_right - 1, clamped to [0, n - 2] */
    int lo = 0, hi = n;
    while (lo < hi) { int mid = (lo + hi) / 2; if (v < x[mid]) hi = mid; else lo = mid + 1; }
    int i = lo - 1;
    return i < 0 ? 0 : (i > n - 2 ? n - 2 : i);
}

static double cubic_eval(const Cubic *q, double v) {
    int i = interval(q->x, q->n, v);
    double d = v - q->x[i];
    const double *c = q->c + 4 * i;
    return ((c[0] * d + c[1]) * d + c[2]) * d + c[3];
}

static double cubic_slope(const Cubic *q, double v, double *slope) {  /* value, and its slope in *slope */
    int i = interval(q->x, q->n, v);
    double d = v - q->x[i];
    const double *c = q->c + 4 * i;
    *slope = (3.0 * c[0] * d + 2.0 * c[1]) * d + c[2];
    return ((c[0] * d + c[1]) * d + c[2]) * d + c[3];
}

/* The tensor-product not-a-knot spline of z (nx x ny on the grid u x u) as bicubic pieces:
 * splines along y for each row, then along x for each of their coefficients. */
static int bicubic_new(Bicubic *b, int n, const double *u, const double *z) {
    int m = n - 1;
    b->nx = b->ny = m;
    b->ux = malloc(n * sizeof *b->ux);
    b->uy = malloc(n * sizeof *b->uy);
    b->C = malloc((size_t)m * m * 16 * sizeof *b->C);
    double *rowc = malloc((size_t)n * m * 4 * sizeof *rowc), *col = malloc(n * sizeof *col),
           *colc = malloc(m * 4 * sizeof *colc);
    int bad = !b->ux || !b->uy || !b->C || !rowc || !col || !colc;
    for (int i = 0; i < n && !bad; i++) { b->ux[i] = b->uy[i] = u[i]; bad = notaknot(n, u, z + i * n, rowc + i * m * 4); }
    for (int j = 0; j < m && !bad; j++)
        for (int k = 0; k < 4 && !bad; k++) {  /* k: the row spline's coefficient of dy^(3 - k) */
            for (int i = 0; i < n; i++) col[i] = rowc[(i * m + j) * 4 + k];
            bad = notaknot(n, u, col, colc);
            for (int i = 0; i < m && !bad; i++)
                for (int a = 0; a < 4; a++)
                    b->C[((size_t)i * m + j) * 16 + 4 * (3 - a) + (3 - k)] = colc[4 * i + a];
        }
    free(rowc); free(col); free(colc);
    return bad;
}

static double bicubic_eval(const Bicubic *b, double x, double y) {
    int i = interval(b->ux, b->nx + 1, x), j = interval(b->uy, b->ny + 1, y);
    double dx = x - b->ux[i], dy = y - b->uy[j];
    const double *c = b->C + ((size_t)i * b->ny + j) * 16;
    double p0 = ((c[3] * dy + c[2]) * dy + c[1]) * dy + c[0];
    double p1 = ((c[7] * dy + c[6]) * dy + c[5]) * dy + c[4];
    double p2 = ((c[11] * dy + c[10]) * dy + c[9]) * dy + c[8];
    double p3 = ((c[15] * dy + c[14]) * dy + c[13]) * dy + c[12];
    return ((p3 * dx + p2) * dx + p1) * dx + p0;
}

/* f, df/dx, df/dy, d2f/dy2 of the bicubic pieces (surrogate._PlainBicubic.derivatives, the same operations). */
static void bicubic_derivatives(const Bicubic *b, double x, double y, double f[4]) {
    int i = interval(b->ux, b->nx + 1, x), j = interval(b->uy, b->ny + 1, y);
    double dx = x - b->ux[i], dy = y - b->uy[j], p[4], q[4], r[4];
    const double *c = b->C + ((size_t)i * b->ny + j) * 16;
    for (int a = 0; a < 4; a++, c += 4) {
        p[a] = ((c[3] * dy + c[2]) * dy + c[1]) * dy + c[0];
        q[a] = (3.0 * c[3] * dy + 2.0 * c[2]) * dy + c[1];
        r[a] = 3.0 * 2.0 * c[3] * dy + 2.0 * c[2];
    }
    f[0] = ((p[3] * dx + p[2]) * dx + p[1]) * dx + p[0];
    f[1] = (3.0 * p[3] * dx + 2.0 * p[2]) * dx + p[1];
    f[2] = ((q[3] * dx + q[2]) * dx + q[1]) * dx + q[0];
    f[3] = ((r[3] * dx + r[2]) * dx + r[1]) * dx + r[0];
}

static void patch_free(Patch *p) {
    free(p->lo.x); free(p->lo.c); free(p->hi.x); free(p->hi.c); free(p->dt_lo.x); free(p->dt_lo.c);
    free(p->dc_lo.x); free(p->dc_lo.c);
    free(p->t.ux); free(p->t.uy); free(p->t.C); free(p->c.ux); free(p->c.uy); free(p->c.C);
}

static void release(DeaSurrogate *s) {
    if (!s) return;
    patch_free(&s->patch[0]);
    patch_free(&s->patch[1]);
    free(s->k.x); free(s->k.c);
    free(s->rho.x); free(s->rho.c);
    free(s);
}

/* A patch's surface t (J x I nodes) resampled on the NF x NF Lobatto grid uf: along sigma, then along eta. */
static void resample(const double *t, const double *uf, double *tmp, double *fine) {
    enum { J = DEA_TABLE_NE, I = DEA_TABLE_NS, NF = DEA_RESAMPLE_FORCE };
    double w[J > I ? J : I];
    for (int q = 0; q < NF; q++) {  /* along sigma */
        weights(I, uf[q], w);
        for (int j = 0; j < J; j++) {
            double sum = 0.0;
            for (int i = 0; i < I; i++) sum += t[j * I + i] * w[i];
            tmp[j * NF + q] = sum;
        }
    }
    for (int pidx = 0; pidx < NF; pidx++) {  /* along eta */
        weights(J, uf[pidx], w);
        for (int q = 0; q < NF; q++) {
            double sum = 0.0;
            for (int j = 0; j < J; j++) sum += w[j] * tmp[j * NF + q];
            fine[pidx * NF + q] = sum;
        }
    }
}

/* One patch at the weights wa over the table's aspect ratios (surrogate._Patch). */
static int patch_new(Patch *p, int k, const double *wa, double e0, double e1) {
    enum { J = DEA_TABLE_NE, I = DEA_TABLE_NS, K = DEA_TABLE_NA, NE = DEA_RESAMPLE_ENDS, NF = DEA_RESAMPLE_FORCE };
    double ue[NE], uf[NF];
    double lo[J] = {0}, hi[J] = {0}, dt[J] = {0}, dc[J] = {0}, t[J * I] = {0}, c[J * I] = {0}, w[J];
    double *fine_lo = malloc(NE * sizeof(double)), *fine_hi = malloc(NE * sizeof(double)),
           *fine_dt = malloc(NE * sizeof(double)), *fine_dc = malloc(NE * sizeof(double)),
           *tmp = malloc(J * NF * sizeof(double)), *fine_t = malloc(NF * NF * sizeof(double)),
           *fine_c = malloc(NF * NF * sizeof(double));
    int bad = !fine_lo || !fine_hi || !fine_dt || !fine_dc || !tmp || !fine_t || !fine_c;
    p->e0 = e0;
    p->inv_de = 1.0 / (e1 - e0);
    lobatto(NE, ue);
    lobatto(NF, uf);
    for (int a = 0; a < K; a++)
        for (int j = 0; j < J; j++) {
            size_t o = ((size_t)k * K + a) * J + j;
            lo[j] += wa[a] * DEA_TABLE_LAM_LO[o];
            hi[j] += wa[a] * DEA_TABLE_LAM_HI[o];
            dt[j] += wa[a] * DEA_TABLE_DT_LO[o];
            dc[j] += wa[a] * DEA_TABLE_DC_LO[o];
            for (int i = 0; i < I; i++) {
                t[j * I + i] += wa[a] * DEA_TABLE_T[o * I + i];
                c[j * I + i] += wa[a] * DEA_TABLE_C[o * I + i];
            }
        }
    for (int q = 0; q < NE && !bad; q++) {
        weights(J, ue[q], w);
        double sl = 0.0, sh = 0.0, sd = 0.0, sc = 0.0;
        for (int j = 0; j < J; j++) { sl += w[j] * lo[j]; sh += w[j] * hi[j]; sd += w[j] * dt[j]; sc += w[j] * dc[j]; }
        fine_lo[q] = sl; fine_hi[q] = sh; fine_dt[q] = sd; fine_dc[q] = sc;
    }
    if (!bad) {
        resample(t, uf, tmp, fine_t);
        resample(c, uf, tmp, fine_c);
    }
    bad = bad || cubic_new(&p->lo, NE, ue, fine_lo) || cubic_new(&p->hi, NE, ue, fine_hi) ||
          cubic_new(&p->dt_lo, NE, ue, fine_dt) || cubic_new(&p->dc_lo, NE, ue, fine_dc) ||
          bicubic_new(&p->t, NF, uf, fine_t) || bicubic_new(&p->c, NF, uf, fine_c);
    free(fine_lo); free(fine_hi); free(fine_dt); free(fine_dc); free(tmp); free(fine_t); free(fine_c);
    return bad;
}

/* The shape factor's cubic at the weights wa (surrogate._k_slice: the nodes interpolated in the aspect ratio,
 * their Chebyshev interpolant resampled on DEA_RESAMPLE_K Lobatto points, a not-a-knot spline through them). */
static int k_new(Cubic *q, Cubic *rho, const double *wa) {
    enum { K = DEA_TABLE_NA, N = DEA_TABLE_NK, M = DEA_RESAMPLE_K, NQ = DEA_RHO_QUAD };
    double nodes[N] = {0}, w[N], u[M], fine[M];
    for (int a = 0; a < K; a++)
        for (int j = 0; j < N; j++) nodes[j] += wa[a] * DEA_TABLE_K[a * N + j];
    lobatto(M, u);
    for (int q2 = 0; q2 < M; q2++) {
        weights(N, u[q2], w);
        double sum = 0.0;
        for (int j = 0; j < N; j++) sum += w[j] * nodes[j];
        fine[q2] = sum;
    }
    if (cubic_new(q, M, u, fine)) return 1;
    /* viscoelastic.rho_from_k: g = k (lam + 1)(lam^2 + 1)/lam^3 at s w, Q = sum g w^3 c, rho = 4 Q q^2/(q + 1)^2,
     * on a uniform grid of x (numpy's linspace: i * step, the last point 1 itself) */
    const double step = 1.0 / (M - 1);
    for (int i = 0; i < M; i++) u[i] = i == M - 1 ? 1.0 : i * step;
    for (int i = 0; i < M; i++) {
        double Q = 0.0;
        for (int g = 0; g < NQ; g++) {
            double xs = u[i] * DEA_RHO_W[g], sum = 0.0, s2 = DEA_K_U_MAX * xs;
            weights(N, xs, w);
            for (int j = 0; j < N; j++) sum += w[j] * nodes[j];
            double lam = 1.0 + s2 * s2;
            Q += sum * (lam + 1.0) * (lam * lam + 1.0) / (lam * lam * lam) * (DEA_RHO_W[g] * DEA_RHO_W[g] * DEA_RHO_W[g] * DEA_RHO_C[g]);
        }
        double sq = DEA_K_U_MAX * u[i], qq = 1.0 + sq * sq;
        fine[i] = 4.0 * Q * qq * qq / ((qq + 1.0) * (qq + 1.0));
    }
    return cubic_new(rho, M, u, fine);
}

/* One set of patches per aspect ratio in the process, shared by every instance of that geometry (issue 37,
 * item 5: 2.2 MB each, read-only once made): a list under a lock, each entry counted. The lock is a spin lock
 * on the compiler's atomics (no pthread: the binary links only libc and libm), held for a lookup, and for a
 * build the first time a geometry is seen (milliseconds, at instantiation only). */
static DeaSurrogate *cache;
#if defined(_MSC_VER)
static volatile long cache_lock;
static void lock(void) { while (_InterlockedExchange(&cache_lock, 1)) Sleep(0); }
static void unlock(void) { _InterlockedExchange(&cache_lock, 0); }
#else
static volatile char cache_lock;
static void lock(void) { while (__atomic_test_and_set(&cache_lock, __ATOMIC_ACQUIRE)) YIELD(); }
static void unlock(void) { __atomic_clear(&cache_lock, __ATOMIC_RELEASE); }
#endif

static DeaSurrogate *build(double aspect_ratio) {
    double wa[DEA_TABLE_NA];
    double ac = (log(aspect_ratio) - log(DEA_TABLE_A_MIN)) / (log(DEA_TABLE_A_MAX) - log(DEA_TABLE_A_MIN));
    weights(DEA_TABLE_NA, ac, wa);
    DeaSurrogate *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    for (int a = 0; a < DEA_TABLE_NA; a++) s->e_star += wa[a] * DEA_TABLE_E_STAR[a];
    s->e_max = DEA_TABLE_E_MAX;
    if (patch_new(&s->patch[0], 0, wa, 0.0, s->e_star) || patch_new(&s->patch[1], 1, wa, s->e_star, s->e_max) ||
        k_new(&s->k, &s->rho, wa)) {
        release(s);
        return NULL;
    }
    s->inv_k_u = 1.0 / DEA_K_U_MAX;
    s->k_rest = cubic_eval(&s->k, 0.0);
    s->aspect_ratio = aspect_ratio;
    return s;
}

DeaSurrogate *dea_surrogate_new(double aspect_ratio) {
    if (!(aspect_ratio >= DEA_TABLE_A_MIN && aspect_ratio <= DEA_TABLE_A_MAX)) return NULL;
    lock();
    DeaSurrogate *s = cache;
    while (s && s->aspect_ratio != aspect_ratio) s = s->next;  /* the same bits: the same patches */
    if (!s && (s = build(aspect_ratio))) {
        s->next = cache;
        cache = s;
    }
    if (s) s->refs++;
    unlock();
    return s;
}

void dea_surrogate_free(DeaSurrogate *s) {
    if (!s) return;
    lock();
    if (--s->refs == 0) {  /* the last instance of this geometry: out of the cache, its memory back */
        DeaSurrogate **p = &cache;
        while (*p && *p != s) p = &(*p)->next;
        if (*p) *p = s->next;
    } else {
        s = NULL;
    }
    unlock();
    release(s);
}

double dea_surrogate_e_max(const DeaSurrogate *s) { return s->e_max; }
double dea_surrogate_a_min(void) { return DEA_TABLE_A_MIN; }
double dea_surrogate_a_max(void) { return DEA_TABLE_A_MAX; }

int dea_surrogate_bounds(const DeaSurrogate *s, double e, double *lo, double *hi) {
    if (e > s->e_max) return 1;
    const Patch *P = &s->patch[e <= s->e_star ? 0 : 1];
    double eta = (e - P->e0) * P->inv_de;
    *lo = cubic_eval(&P->lo, eta);
    *hi = cubic_eval(&P->hi, eta);
    return 0;
}

int dea_surrogate_t(const DeaSurrogate *s, double lam, double e, double *t) {
    if (e > s->e_max) return 1;
    const Patch *P = &s->patch[e <= s->e_star ? 0 : 1];
    double eta = (e - P->e0) * P->inv_de;
    double lo = cubic_eval(&P->lo, eta);
    if (lam < lo) {  /* near-slack band: continued linearly from the lower end to zero */
        double v = DEA_T_FLOOR + cubic_eval(&P->dt_lo, eta) * (lam - lo);
        *t = v > 0.0 ? v : 0.0;
        return 0;
    }
    double hi = cubic_eval(&P->hi, eta);
    if (lam > hi * DEA_UPPER_SLACK) return 1;
    double sv = (lam - lo) / (hi - lo);
    *t = bicubic_eval(&P->t, eta, sv < 1.0 ? acos(1.0 - 2.0 * sv) / PI : 1.0);
    return 0;
}

int dea_surrogate_c(const DeaSurrogate *s, double lam, double e, double c[3]) {
    if (e > s->e_max) return 1;
    const Patch *P = &s->patch[e <= s->e_star ? 0 : 1];
    const double inv_pi = 1.0 / PI;  /* as surrogate.INV_PI: the same roundings as the Python surrogate's */
    double eta = (e - P->e0) * P->inv_de, lo_eta, lo = cubic_slope(&P->lo, eta, &lo_eta), f[4];
    if (lam < lo) {  /* below the lower end: linear in lam from its value and exact slope there */
        double g_eta, g = cubic_slope(&P->dc_lo, eta, &g_eta);
        bicubic_derivatives(&P->c, eta, 0.0, f);
        c[0] = f[0] + g * (lam - lo);
        c[1] = g;
        c[2] = (f[1] + g_eta * (lam - lo) - g * lo_eta) * P->inv_de;
        return 0;
    }
    double hi_eta, hi = cubic_slope(&P->hi, eta, &hi_eta);
    if (lam > hi * DEA_UPPER_SLACK) return 1;
    double w = hi - lo, sv = (lam - lo) / w;
    if (sv >= 1.0) sv = 1.0;
    bicubic_derivatives(&P->c, eta, acos(1.0 - 2.0 * sv) * inv_pi, f);
    /* dc/ds = c_sigma dsigma/ds; near the ends (where that ratio is 0/0) the limit +-2 c_sigma_sigma / pi^2 */
    double q = sv * (1.0 - sv);
    double c_s = q > DEA_C_END_Q ? f[2] * inv_pi / sqrt(q) : 2.0 * inv_pi * inv_pi * (sv < 0.5 ? f[3] : -f[3]);
    c[0] = f[0];
    c[1] = c_s / w;
    c[2] = (f[1] - c_s * (lo_eta * (1.0 - sv) + hi_eta * sv) / w) * P->inv_de;
    return 0;
}

int dea_surrogate_k(const DeaSurrogate *s, double lam, double *k) {
    if (lam <= 1.0) {  /* slack below 1: k(1), the constant continuation */
        *k = s->k_rest;
        return 0;
    }
    if (!(lam <= DEA_K_LAM_MAX * DEA_UPPER_SLACK)) return 1;  /* above the table, or NaN */
    double x = sqrt(lam - 1.0) * s->inv_k_u;
    *k = cubic_eval(&s->k, x < 1.0 ? x : 1.0);
    return 0;
}

int dea_surrogate_rho(const DeaSurrogate *s, double lam, double f[3]) {
    if (lam <= 1.0) {  /* slack below 1: rho(1), no slope (viscoelastic.CubicRho) */
        f[0] = cubic_eval(&s->rho, 0.0);
        f[1] = f[2] = 0.0;
        return 0;
    }
    const double u = DEA_K_U_MAX;
    if (!(lam <= 1.0 + u * u)) return 1;
    double x = sqrt(lam - 1.0) * s->inv_k_u, scale = 1.0 / (2.0 * u * u);
    int i = interval(s->rho.x, s->rho.n, x);
    double d = x - s->rho.x[i];
    const double *c = s->rho.c + 4 * i;
    double rx = (3.0 * c[0] * d + 2.0 * c[1]) * d + c[2], rxx = 3.0 * 2.0 * c[0] * d + 2.0 * c[1];
    f[0] = ((c[0] * d + c[1]) * d + c[2]) * d + c[3];
    f[1] = rx * scale / x;  /* d(rho)/d(lam) = rho_x / (2 u^2 x) */
    f[2] = (rxx * x - rx) * scale * scale / (x * x * x);  /* (rho_xx x - rho_x) / (4 u^4 x^3) */
    return 0;
}
