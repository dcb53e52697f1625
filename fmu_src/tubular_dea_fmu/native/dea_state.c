/* The native FMUs' FMU states (see dea_instance.h): get, set, free, serialize and deserialize, every state
 * that comes back checked (issue 37, item 1; the format is documented at walk() below). */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "dea_instance.h"
#include "dea_variables.h"


/* -- FMU state ----------------------------------------------------------------------------
 * A state is the model's values, the time and the phase. Nothing in it is trusted when it comes back
 * (issue 37, item 1): its codes and numbers are checked, and the fields derived from the parameters (the
 * scales, the integrated states' indices, the branches that are on) are derived again by dea_derive; a
 * state that fails is refused with Error and the instance is left as it was. */
enum { STATE_MAGIC = 0x53414544u, STATE_FREED = 0x44454144u };  /* "DEAS", "DEAD" */

typedef struct {
    unsigned magic;  /* STATE_MAGIC while the state lives: a pointer to anything else is refused */
    int phase;
    double time;
    DeaModel m;      /* m.sur NULL: the surrogate's patches stay the instance's */
} State;

/* The platform a serialized state was written on: another's is refused (its libm rounds differently, and a
 * layout could differ), as another build's is (the instantiation token hashes the sources and the table). */
#if defined(__aarch64__) || defined(_M_ARM64)
#define DI_ARCH "aarch64"
#elif defined(__x86_64__) || defined(_M_X64)
#define DI_ARCH "x86_64"
#elif defined(__i386__) || defined(_M_IX86)
#define DI_ARCH "x86"
#else
#define DI_ARCH "unknown"
#endif
#if defined(_WIN32)
#define DI_OS "windows"
#elif defined(__APPLE__)
#define DI_OS "darwin"
#elif defined(__linux__)
#define DI_OS "linux"
#else
#define DI_OS "unknown"
#endif
#define DI_PLATFORM DI_ARCH "-" DI_OS

/* Why a state cannot be restored, or NULL: *out is its model with every derived field derived again. */
static const char *state_problem(const State *s, DeaModel *out) {
    static const char *const problems[] = {"its phase is not one of the instance's", "its time is not finite",
        "its shape_model code is not one of the FMU's", "its electrical_model code is not one of the FMU's",
        "a flag is not 0 or 1", "a state is not finite", "x1 is not positive, or beyond the largest x1 the FMU takes",
        "a branch state is not positive, or beyond the largest the FMU takes", "its carried sub-step is not finite and > 0",
        "its carried stage values are not finite"};
    const DeaModel *m = &s->m;
    if (s->phase < DI_INSTANTIATED || s->phase > DI_FAILED) return problems[0];
    if (!isfinite(s->time)) return problems[1];
    if (m->shape_model < 1 || m->shape_model > DEA_SHAPE_MODEL_COUNT) return problems[2];
    if (m->electrical_model < 1 || m->electrical_model > DEA_ELECTRICAL_MODEL_COUNT) return problems[3];
    if ((m->init_equilibrium | m->has_substep | m->has_fsal) & ~1) return problems[4];
    *out = *m;
    out->sur = NULL;
    if (s->phase != DI_RUNNING && s->phase != DI_TERMINATED) {  /* nothing derived is read before, or after a failure */
        out->n_int = out->n_branch = out->br0 = out->charge = 0;
        return NULL;
    }
    if (dea_derive(out) != DEA_OK) return out->message;  /* the parameters' own refusal */
    for (int j = 0; j < DEA_N_STATES; j++)
        if (!isfinite(m->x[j])) return problems[5];
    if (!(m->x[DEA_S_x1] > 0.0 && m->x[DEA_S_x1] <= DEA_X1_MAX_IN_L * out->L)) return problems[6];
    for (int j = DEA_S_BRANCH0; j < DEA_N_STATES; j++)
        if (!(m->x[j] > 0.0 && m->x[j] <= DEA_BRANCH_STATE_MAX)) return problems[7];
    if (m->has_substep && !(isfinite(m->substep) && m->substep > 0.0)) return problems[8];
    if (m->has_fsal) {
        int ok = isfinite(m->fsal_phi) && isfinite(m->fsal_F_ext);
        for (int j = 0; j < out->n_int; j++) ok = ok && isfinite(m->fsal_y[j]) && isfinite(m->fsal_k[j]);
        if (!ok) return problems[9];
    }
    return NULL;
}

static State *state_of(DeaInstance *c, const void *state, const char *fn) {
    State *s = (State *)state;
    if (!s) { di_error(c, "%s: NULL state", fn); return NULL; }
    if (s->magic != STATE_MAGIC) {
        di_error(c, "%s: not a live FMU state of this FMU (freed, or another FMU's)", fn);
        return NULL;
    }
    return s;
}

DiStatus di_get_state(DeaInstance *c, void **state, const char *fn) {
    if (!state) return di_error(c, "%s: NULL", fn);
    State *s = *state ? state_of(c, *state, fn) : calloc(1, sizeof *s);
    if (!s) return di_error(c, "%s: %s", fn, *state ? "refused" : "out of memory");
    s->magic = STATE_MAGIC;
    s->m = c->m;
    s->m.sur = NULL;
    s->time = c->time;
    s->phase = (int)c->phase;
    *state = s;
    return DI_OK;
}

DiStatus di_set_state(DeaInstance *c, const void *state, const char *fn) {
    const State *s = state_of(c, state, fn);
    if (!s) return DI_ERROR;
    if (s->phase != (int)c->phase)  /* a state of another phase (before initialization, after terminate) */
        return di_error(c, "%s: the state was taken in another phase of the instance (before initialization, "
                        "or the instance has been terminated since); the instance is left as it was", fn);
    DeaModel m;
    const char *why = state_problem(s, &m);
    if (why) return di_error(c, "%s: the state is refused, the instance is left as it was: %s", fn, why);
    if ((s->phase == DI_RUNNING || s->phase == DI_TERMINATED) &&
        (m.shape_model != c->m.shape_model || m.L != c->m.L || m.R != c->m.R))
        return di_error(c, "%s: the state belongs to another tube (shape_model code %d, L = %.9g m, R = %.9g m; this "
                        "instance: %d, %.9g m, %.9g m); the instance is left as it was", fn, m.shape_model, m.L, m.R,
                        c->m.shape_model, c->m.L, c->m.R);
    m.sur = c->m.sur;
    c->m = m;
    c->time = s->time;
    c->has_retry = 0;  /* a restored state's carried sub-step may differ: a retry is a new call */
    return DI_OK;
}

void di_free_state(void **state) {
    if (!state || !*state) return;
    ((State *)*state)->magic = STATE_FREED;  /* a host that sets it again after freeing is told */
    free(*state);
    *state = NULL;
}

/* The serialized layout: a header that identifies the format, the build and the platform; the state's
 * values in 8-byte slots (doubles, integers as int64), in the order of walk(); an FNV-1a checksum of all
 * that precedes it. Written field by field, not as a memory image: no padding, no pointer. */
enum { SER_VERSION = 1, SER_TOKEN = 48, SER_PLATFORM = 32, SER_HEADER = 16 + SER_TOKEN + SER_PLATFORM };

typedef struct { unsigned char *p; size_t at; int mode; } Cursor;  /* mode 0 counts, 1 writes, 2 reads */

static void slot_d(Cursor *k, double *v) {
    if (k->mode == 1) memcpy(k->p + k->at, v, 8);
    else if (k->mode == 2) memcpy(v, k->p + k->at, 8);
    k->at += 8;
}

static void slot_i(Cursor *k, int *v) {
    int64_t q = *v;
    if (k->mode == 1) memcpy(k->p + k->at, &q, 8);
    else if (k->mode == 2) { memcpy(&q, k->p + k->at, 8); *v = q >= -1000000 && q <= 1000000 ? (int)q : -1; }
    k->at += 8;
}

static size_t walk(State *s, unsigned char *p, int mode) {
    Cursor k = {p, 0, mode};
    DeaModel *m = &s->m;
    slot_i(&k, &s->phase);
    slot_d(&k, &s->time);
#define DI_SLOT(name) slot_d(&k, &m->name);
    DEA_REAL_FIELDS(DI_SLOT)
#undef DI_SLOT
    slot_i(&k, &m->shape_model); slot_i(&k, &m->electrical_model); slot_i(&k, &m->init_equilibrium);
    for (int j = 0; j < DEA_N_STATES; j++) slot_d(&k, &m->x[j]);
    slot_d(&k, &m->substep); slot_i(&k, &m->has_substep);
    for (int j = 0; j < DEA_N_INTEGRATED; j++) { slot_d(&k, &m->fsal_y[j]); slot_d(&k, &m->fsal_k[j]); }
    slot_d(&k, &m->fsal_phi); slot_d(&k, &m->fsal_F_ext); slot_i(&k, &m->has_fsal);
    return k.at;
}

static uint32_t fnv1a(const unsigned char *b, size_t n) {
    uint32_t h = 2166136261u;
    for (size_t k = 0; k < n; k++) { h ^= b[k]; h *= 16777619u; }
    return h;
}

size_t di_serialized_size(void) {
    State s;
    memset(&s, 0, sizeof s);
    return SER_HEADER + walk(&s, NULL, 0) + 4;
}

static void put_u32(unsigned char *b, uint32_t v) { memcpy(b, &v, 4); }
static uint32_t get_u32(const unsigned char *b) { uint32_t v; memcpy(&v, b, 4); return v; }

DiStatus di_serialize(DeaInstance *c, const void *state, unsigned char bytes[], size_t size, const char *fn) {
    const size_t n = di_serialized_size();
    State *s = state_of(c, state, fn);
    if (!s) return DI_ERROR;
    if (!bytes || size < n)
        return di_error(c, "%s: %zu bytes given, the state needs %zu (SerializedFMUStateSize)", fn, size, n);
    memset(bytes, 0, SER_HEADER);
    memcpy(bytes, "DEAS", 4);
    put_u32(bytes + 4, SER_VERSION);
    put_u32(bytes + 8, (uint32_t)n);
    put_u32(bytes + 12, (uint32_t)((n - SER_HEADER - 4) / 8));
    memcpy(bytes + 16, DEA_GUID, strlen(DEA_GUID) < SER_TOKEN ? strlen(DEA_GUID) : SER_TOKEN - 1);
    memcpy(bytes + 16 + SER_TOKEN, DI_PLATFORM, strlen(DI_PLATFORM));
    walk(s, bytes + SER_HEADER, 1);
    put_u32(bytes + n - 4, fnv1a(bytes, n - 4));
    return DI_OK;
}

/* A header's text field for a message: printable ASCII only (a corrupted byte must not reach the host's
 * logger as a control character or invalid UTF-8). */
static void printable(char *out, const unsigned char *in, size_t n) {
    size_t k = 0;
    for (; k + 1 < n && in[k]; k++) out[k] = in[k] >= 0x20 && in[k] < 0x7f ? (char)in[k] : '?';
    out[k] = '\0';
}

DiStatus di_deserialize(DeaInstance *c, const unsigned char bytes[], size_t size, void **state, const char *fn) {
    const size_t n = di_serialized_size();
    char token[SER_TOKEN], platform[SER_PLATFORM];
    if (!bytes || !state) return di_error(c, "%s: NULL", fn);
    if (size < SER_HEADER + 4 || memcmp(bytes, "DEAS", 4) != 0)
        return di_error(c, "%s: %zu bytes that are not a serialized state of this FMU", fn, size);
    /* the checksum first: a corrupted or truncated state is said to be so, not taken for another build's;
     * a whole state of another build or platform has its own, and is named below */
    if (get_u32(bytes + size - 4) != fnv1a(bytes, size - 4) || get_u32(bytes + 8) != size)
        return di_error(c, "%s: %zu bytes whose checksum does not match: a corrupted or truncated state, refused",
                        fn, size);
    printable(token, bytes + 16, SER_TOKEN);
    printable(platform, bytes + 16 + SER_TOKEN, SER_PLATFORM);
    if (get_u32(bytes + 4) != SER_VERSION)
        return di_error(c, "%s: a state of serialization format %u; this FMU reads format %d", fn,
                        (unsigned)get_u32(bytes + 4), SER_VERSION);
    if (strcmp(token, DEA_GUID) != 0)
        return di_error(c, "%s: a state of another build of the FMU (token %s; this is %s): refused", fn, token,
                        DEA_GUID);
    if (strcmp(platform, DI_PLATFORM) != 0)
        return di_error(c, "%s: a state serialized on %s; this binary is %s: refused (a state is restored on "
                        "the platform that wrote it)", fn, platform, DI_PLATFORM);
    if (size != n || get_u32(bytes + 12) != (uint32_t)((n - SER_HEADER - 4) / 8))
        return di_error(c, "%s: a state of %zu bytes (%u values); this build's states are %zu bytes (%u values): "
                        "refused", fn, size, (unsigned)get_u32(bytes + 12), n, (unsigned)((n - SER_HEADER - 4) / 8));
    State tmp;
    DeaModel derived;
    memset(&tmp, 0, sizeof tmp);
    walk(&tmp, (unsigned char *)bytes + SER_HEADER, 2);
    const char *why = state_problem(&tmp, &derived);
    if (why) return di_error(c, "%s: the state's contents are refused: %s", fn, why);
    State *s = calloc(1, sizeof *s);
    if (!s) return di_error(c, "%s: out of memory", fn);
    *s = tmp;
    s->m = derived;
    s->magic = STATE_MAGIC;
    *state = s;
    return DI_OK;
}
