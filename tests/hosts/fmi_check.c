/* The project's portable FMI host for the native FMUs' checks on every platform (issues 36 and 37).
 *
 * Built for each target with the same cross compiler as the FMU (tests/test_platforms.py) and run there
 * (natively, under wine or under qemu-user), or built here with sanitizers against a sanitized FMU. It loads
 * the binary (dlopen / LoadLibrary), drives it through FMI 2.0 or 3.0, and prints one line per result:
 *   "case key value ..."  numbers with %.17g, so that two platforms' outputs compare to the bit;
 *   "log case [status] message"  every message the FMU logged.
 *
 * Usage: fmi_check FMI_VERSION BINARY TOKEN VRFILE COMMAND [ARGS]
 *   VRFILE: "name value-reference" lines (the test writes them from the modelDescription).
 *   cases              the conformance cases: co-simulation steps (surrogate, cylinder, viscoelastic,
 *                      charge), model exchange (derivatives, an explicit Euler loop), refusals, a Discard
 *                      past pull-in, FMU state get/set and serialize/deserialize
 *   state-out FILE     a cylinder's state after 20 steps, serialized into FILE; state-in FILE: read back
 *   fuzz-state N SEED  N corrupted serialized states (flips, truncations, splices, re-sealed contents)
 *   threads N T        N instances stepped on T threads, instances moving between threads (POSIX)
 *   heap N             heap per surrogate instance over N instances (glibc's mallinfo2)
 * Exit: 0 done, 1 a check failed, 2 usage or loading error.
 */
#if !defined(_WIN32)
#define _GNU_SOURCE
#endif
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"

#if defined(_WIN32)
#include <windows.h>
static void *load(const char *path) { return (void *)LoadLibraryA(path); }
static void *sym(void *lib, const char *name) { return (void *)GetProcAddress((HMODULE)lib, name); }
#else
#include <dlfcn.h>
static void *load(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *sym(void *lib, const char *name) { return dlsym(lib, name); }
#endif
#if defined(FMI_CHECK_THREADS)
#include <pthread.h>
#endif
#if defined(FMI_CHECK_HEAP)
#include <malloc.h>
#endif

static int version, failures;
static const char *token, *current = "-";
static void *lib;

/* -- value references by name (VRFILE) -------------------------------------------------------- */
static char names[256][64];
static unsigned vrs[256];
static int n_names;

static unsigned vr(const char *name) {
    for (int i = 0; i < n_names; i++)
        if (strcmp(names[i], name) == 0) return vrs[i];
    fprintf(stderr, "no variable %s\n", name);
    exit(2);
}

static void *fn(const char *name) {
    void *f = sym(lib, name);
    if (!f) { fprintf(stderr, "missing export %s\n", name); exit(2); }
    return f;
}

static void fail(const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    printf("FAIL %s: ", current);
    vprintf(fmt, ap);
    printf("\n");
    va_end(ap);
    failures++;
}

/* -- logging: every message, with the case it came in ----------------------------------------- */
static int quiet;  /* the fuzz and thread runs log thousands of refusals: counted, not printed */
static long n_logged;

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...) {
    (void)env; (void)name; (void)category;
    char buf[4096];
    va_list ap;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message, ap);
    va_end(ap);
    n_logged++;
    if (!quiet) printf("log %s [%d] %s\n", current, (int)status, buf);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env; (void)category;
    n_logged++;
    if (!quiet) printf("log %s [%d] %s\n", current, (int)status, message);
}

/* -- one interface over both standards -------------------------------------------------------- */
typedef struct {
    void *c;
    int me;
} Inst;

static Inst instantiate(int me, const char *name) {
    Inst i = {NULL, me};
    if (version == 2) {
        static fmi2CallbackFunctions cb = {logger2, calloc, free, NULL, NULL};
        i.c = ((fmi2InstantiateTYPE *)fn("fmi2Instantiate"))(name, me ? fmi2ModelExchange : fmi2CoSimulation, token,
                                                              "", &cb, fmi2False, fmi2False);
    } else if (me) {
        i.c = ((fmi3InstantiateModelExchangeTYPE *)fn("fmi3InstantiateModelExchange"))(name, token, "", fmi3False,
                                                                                        fmi3False, NULL, logger3);
    } else {
        i.c = ((fmi3InstantiateCoSimulationTYPE *)fn("fmi3InstantiateCoSimulation"))(
            name, token, "", fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL, logger3, NULL);
    }
    return i;
}

static void free_instance(Inst *i) {
    if (!i->c) return;
    if (version == 2) ((fmi2FreeInstanceTYPE *)fn("fmi2FreeInstance"))(i->c);
    else ((fmi3FreeInstanceTYPE *)fn("fmi3FreeInstance"))(i->c);
    i->c = NULL;
}

static int set_real(Inst *i, const char *name, double v) {
    unsigned r = vr(name);
    if (version == 2) return ((fmi2SetRealTYPE *)fn("fmi2SetReal"))(i->c, &r, 1, &v);
    return ((fmi3SetFloat64TYPE *)fn("fmi3SetFloat64"))(i->c, &r, 1, &v, 1);
}

static double get_real(Inst *i, const char *name, int *status) {
    unsigned r = vr(name);
    double v = -12345.0;
    int s = version == 2 ? ((fmi2GetRealTYPE *)fn("fmi2GetReal"))(i->c, &r, 1, &v)
                         : ((fmi3GetFloat64TYPE *)fn("fmi3GetFloat64"))(i->c, &r, 1, &v, 1);
    if (status) *status = s;
    return v;
}

static int set_string(Inst *i, const char *name, const char *v) {
    unsigned r = vr(name);
    if (version == 2) return ((fmi2SetStringTYPE *)fn("fmi2SetString"))(i->c, &r, 1, &v);
    return ((fmi3SetStringTYPE *)fn("fmi3SetString"))(i->c, &r, 1, &v, 1);
}

static int enter_init(Inst *i) {
    if (version == 2) {
        int s = ((fmi2SetupExperimentTYPE *)fn("fmi2SetupExperiment"))(i->c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        if (s != fmi2OK) return s;
        return ((fmi2EnterInitializationModeTYPE *)fn("fmi2EnterInitializationMode"))(i->c);
    }
    return ((fmi3EnterInitializationModeTYPE *)fn("fmi3EnterInitializationMode"))(i->c, fmi3False, 0.0, 0.0,
                                                                                  fmi3False, 0.0);
}

static int exit_init(Inst *i) {
    int s = version == 2 ? ((fmi2ExitInitializationModeTYPE *)fn("fmi2ExitInitializationMode"))(i->c)
                         : ((fmi3ExitInitializationModeTYPE *)fn("fmi3ExitInitializationMode"))(i->c);
    if (s != 0 || version == 2 || !i->me) {
        if (s == 0 && version == 3 && !i->me) s = ((fmi3EnterStepModeTYPE *)fn("fmi3EnterStepMode"))(i->c);
        return s;
    }
    fmi3Boolean a, b, c, d, e;
    double t;
    s = ((fmi3UpdateDiscreteStatesTYPE *)fn("fmi3UpdateDiscreteStates"))(i->c, &a, &b, &c, &d, &e, &t);
    return s ? s : (int)((fmi3EnterContinuousTimeModeTYPE *)fn("fmi3EnterContinuousTimeMode"))(i->c);
}

static int do_step(Inst *i, double t, double h) {
    if (version == 2) return ((fmi2DoStepTYPE *)fn("fmi2DoStep"))(i->c, t, h, fmi2True);
    fmi3Boolean ev, term, early;
    double last;
    return ((fmi3DoStepTYPE *)fn("fmi3DoStep"))(i->c, t, h, fmi3True, &ev, &term, &early, &last);
}

static int set_time(Inst *i, double t) {
    return version == 2 ? ((fmi2SetTimeTYPE *)fn("fmi2SetTime"))(i->c, t)
                        : ((fmi3SetTimeTYPE *)fn("fmi3SetTime"))(i->c, t);
}

static int n_states(Inst *i) {
    if (version == 2) return 9;  /* FMI 2 has no call for it: the modelDescription's nine */
    size_t n = 0;
    ((fmi3GetNumberOfContinuousStatesTYPE *)fn("fmi3GetNumberOfContinuousStates"))(i->c, &n);
    return (int)n;
}

static int get_states(Inst *i, double *x, size_t n) {
    return version == 2 ? ((fmi2GetContinuousStatesTYPE *)fn("fmi2GetContinuousStates"))(i->c, x, n)
                        : ((fmi3GetContinuousStatesTYPE *)fn("fmi3GetContinuousStates"))(i->c, x, n);
}

static int set_states(Inst *i, const double *x, size_t n) {
    return version == 2 ? ((fmi2SetContinuousStatesTYPE *)fn("fmi2SetContinuousStates"))(i->c, x, n)
                        : ((fmi3SetContinuousStatesTYPE *)fn("fmi3SetContinuousStates"))(i->c, x, n);
}

static int get_derivatives(Inst *i, double *d, size_t n) {
    return version == 2 ? ((fmi2GetDerivativesTYPE *)fn("fmi2GetDerivatives"))(i->c, d, n)
                        : ((fmi3GetContinuousStateDerivativesTYPE *)fn("fmi3GetContinuousStateDerivatives"))(i->c, d,
                                                                                                           n);
}

static int get_state(Inst *i, void **s) {
    return version == 2 ? ((fmi2GetFMUstateTYPE *)fn("fmi2GetFMUstate"))(i->c, s)
                        : ((fmi3GetFMUStateTYPE *)fn("fmi3GetFMUState"))(i->c, s);
}

static int set_state(Inst *i, void *s) {
    return version == 2 ? ((fmi2SetFMUstateTYPE *)fn("fmi2SetFMUstate"))(i->c, s)
                        : ((fmi3SetFMUStateTYPE *)fn("fmi3SetFMUState"))(i->c, s);
}

static void free_state(Inst *i, void **s) {
    if (version == 2) ((fmi2FreeFMUstateTYPE *)fn("fmi2FreeFMUstate"))(i->c, s);
    else ((fmi3FreeFMUStateTYPE *)fn("fmi3FreeFMUState"))(i->c, s);
}

static int serialized_size(Inst *i, void *s, size_t *n) {
    return version == 2 ? ((fmi2SerializedFMUstateSizeTYPE *)fn("fmi2SerializedFMUstateSize"))(i->c, s, n)
                        : ((fmi3SerializedFMUStateSizeTYPE *)fn("fmi3SerializedFMUStateSize"))(i->c, s, n);
}

static int serialize(Inst *i, void *s, unsigned char *bytes, size_t n) {
    return version == 2 ? ((fmi2SerializeFMUstateTYPE *)fn("fmi2SerializeFMUstate"))(i->c, s, (fmi2Byte *)bytes, n)
                        : ((fmi3SerializeFMUStateTYPE *)fn("fmi3SerializeFMUState"))(i->c, s, bytes, n);
}

static int deserialize(Inst *i, const unsigned char *bytes, size_t n, void **s) {
    return version == 2
        ? ((fmi2DeSerializeFMUstateTYPE *)fn("fmi2DeSerializeFMUstate"))(i->c, (const fmi2Byte *)bytes, n, s)
        : ((fmi3DeserializeFMUStateTYPE *)fn("fmi3DeserializeFMUState"))(i->c, bytes, n, s);
}

/* -- the conformance cases ------------------------------------------------------------------ */
static const char *OUTPUTS[] = {"x1", "v", "phi", "F_el", "C_mem", "I_amp"};

static void print_outputs(Inst *i, const char *key) {
    printf("%s %s", current, key);
    for (size_t k = 0; k < sizeof OUTPUTS / sizeof OUTPUTS[0]; k++) printf(" %.17g", get_real(i, OUTPUTS[k], NULL));
    printf("\n");
}

typedef struct { const char *name, *value; } Param;

/* instantiate, set the parameters (Strings for the two structural ones), initialize: the exit status */
static int start(Inst *i, int me, const Param *p, double u) {
    *i = instantiate(me, current);
    if (!i->c) { fail("instantiation refused"); return -1; }
    for (; p && p->name; p++) {
        int s = strcmp(p->name, "shape_model") == 0 || strcmp(p->name, "electrical_model") == 0
            ? set_string(i, p->name, p->value) : set_real(i, p->name, atof(p->value));
        if (s) { printf("%s set %s %d\n", current, p->name, s); return s; }
    }
    set_real(i, "u", u);
    int s = enter_init(i);
    if (s) return s;
    return exit_init(i);
}

/* n co-simulation steps of h at u_step after initialization at u0; the outputs every n/4 steps */
static void cosim(const char *name, const Param *p, double u0, double u_step, int n, double h) {
    current = name;
    Inst i;
    int s = start(&i, 0, p, u0);
    printf("%s init %d\n", name, s);
    if (s == 0) {
        print_outputs(&i, "t0");
        set_real(&i, "u", u_step);
        double t = 0.0;
        for (int k = 1; k <= n; k++, t += h) {
            if ((s = do_step(&i, t, h)) != 0) { printf("%s step %d status %d\n", name, k, s); break; }
            if (k % (n / 4) == 0) { char key[32]; snprintf(key, sizeof key, "step%d", k); print_outputs(&i, key); }
        }
    }
    free_instance(&i);
}

static void model_exchange(void) {
    current = "me_euler";
    Inst i;
    const Param p[] = {{"shape_model", "cylinder"}, {"visco_G1", "20000"}, {"visco_tau1", "0.5"}, {NULL, NULL}};
    int s = start(&i, 1, p, 0.0);
    printf("%s init %d\n", current, s);
    if (s == 0) {
        const int n = n_states(&i);
        double x[16], d[16], t = 0.0, h = 1e-5;
        printf("%s n_states %d\n", current, n);
        set_real(&i, "u", 2000.0);
        for (int k = 0; k < 2000; k++) {  /* explicit Euler, the host's own */
            if ((s = get_states(&i, x, n)) || (s = get_derivatives(&i, d, n))) { fail("ME call %d", s); break; }
            if (k == 0) {
                printf("%s der0", current);
                for (int j = 0; j < n; j++) printf(" %.17g", d[j]);
                printf("\n");
            }
            for (int j = 0; j < n; j++) x[j] += h * d[j];
            t += h;
            if ((s = set_time(&i, t)) || (s = set_states(&i, x, n))) { fail("ME set %d", s); break; }
        }
        printf("%s x", current);
        for (int j = 0; j < n; j++) printf(" %.17g", x[j]);
        printf("\n");
        print_outputs(&i, "end");
    }
    free_instance(&i);
}

static void refusals(void) {
    Inst i;
    current = "refuse_negative_R";
    const Param r[] = {{"R", "-8.2e-3"}, {NULL, NULL}};
    printf("%s init %d\n", current, start(&i, 0, r, 0.0));
    int s;
    double x1 = get_real(&i, "x1", &s);  /* after a refused initialization: Error and NaN */
    printf("%s get %d %s\n", current, s, isnan(x1) ? "nan" : "number");
    free_instance(&i);
    current = "refuse_shape";
    i = instantiate(0, current);
    printf("%s set %d\n", current, set_string(&i, "shape_model", "bogus"));
    free_instance(&i);
}

static void pull_in(void) {
    current = "discard_pull_in";
    Inst i;
    const Param p[] = {{"electrical_model", "ideal"}, {NULL, NULL}};
    int s = start(&i, 0, p, 12000.0);
    printf("%s init %d\n", current, s);
    if (s) { free_instance(&i); return; }
    double before = get_real(&i, "x1", NULL), t = 0.0;
    set_real(&i, "u", 14000.0);
    int k;
    for (k = 1; k <= 5000; k++, t += 1e-3) {
        before = get_real(&i, "x1", NULL);
        if ((s = do_step(&i, t, 1e-3)) != 0) break;
    }
    printf("%s step %d status %d kept %d\n", current, k, s, get_real(&i, "x1", NULL) == before);
    free_instance(&i);
}

static void states(void) {
    current = "fmu_state";
    Inst i;
    const Param p[] = {{"shape_model", "surrogate"}, {"visco_G2", "9000"}, {"visco_tau2", "0.7"}, {NULL, NULL}};
    int s = start(&i, 0, p, 1000.0);
    printf("%s init %d\n", current, s);
    if (s) { free_instance(&i); return; }
    set_real(&i, "u", 3000.0);
    double t = 0.0;
    for (int k = 0; k < 50; k++, t += 1e-3) do_step(&i, t, 1e-3);
    void *st = NULL, *back = NULL;
    if (get_state(&i, &st)) { fail("get state"); free_instance(&i); return; }
    size_t n = 0;
    serialized_size(&i, st, &n);
    unsigned char *bytes = malloc(n);
    if (serialize(&i, st, bytes, n)) fail("serialize");
    const double t_saved = t;
    for (int k = 0; k < 100; k++, t += 1e-3) do_step(&i, t, 1e-3);
    const double x_a = get_real(&i, "x1", NULL);
    printf("%s after %.17g\n", current, x_a);
    if (set_state(&i, st)) fail("set state");
    t = t_saved;
    for (int k = 0; k < 100; k++, t += 1e-3) do_step(&i, t, 1e-3);
    printf("%s set_again %d\n", current, get_real(&i, "x1", NULL) == x_a);
    if (deserialize(&i, bytes, n, &back) || set_state(&i, back)) fail("deserialize and set");
    t = t_saved;
    for (int k = 0; k < 100; k++, t += 1e-3) do_step(&i, t, 1e-3);
    printf("%s deserialized_again %d\n", current, get_real(&i, "x1", NULL) == x_a);
    printf("%s size %zu\n", current, n);
    free_state(&i, &st);
    free_state(&i, &back);
    free(bytes);
    free_instance(&i);
}

static int cases(void) {
    const Param surrogate[] = {{NULL, NULL}};
    const Param cylinder[] = {{"shape_model", "cylinder"}, {NULL, NULL}};
    const Param visco[] = {{"shape_model", "surrogate"}, {"mu", "55000"}, {"visco_G1", "33000"},
                           {"visco_tau1", "0.2"}, {"visco_G2", "21000"}, {"visco_tau2", "3"}, {NULL, NULL}};
    const Param charge[] = {{"shape_model", "surrogate"}, {"electrical_model", "charge"}, {"R_series", "2e8"},
                            {NULL, NULL}};
    cosim("cs_surrogate", surrogate, 0.0, 2000.0, 400, 1e-3);
    cosim("cs_cylinder", cylinder, 0.0, 2000.0, 400, 1e-3);
    cosim("cs_visco", visco, 1000.0, 2500.0, 400, 1e-3);
    cosim("cs_charge", charge, 0.0, 2000.0, 400, 1e-3);
    model_exchange();
    refusals();
    pull_in();
    states();
    return failures ? 1 : 0;
}

/* -- a serialized state written on one platform, read on another --------------------------------- */
static const Param STATE_PARAMS[] = {{"shape_model", "cylinder"}, {NULL, NULL}};

static int state_out(const char *path) {
    current = "state_out";
    Inst i;
    if (start(&i, 0, STATE_PARAMS, 2000.0)) { fail("start"); return 1; }
    for (int k = 0; k < 20; k++) do_step(&i, k * 1e-3, 1e-3);
    void *st = NULL;
    size_t n = 0;
    get_state(&i, &st);
    serialized_size(&i, st, &n);
    unsigned char *bytes = malloc(n);
    serialize(&i, st, bytes, n);
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(bytes, 1, n, f) != n) fail("write %s", path);
    if (f) fclose(f);
    printf("%s x1 %.17g bytes %zu\n", current, get_real(&i, "x1", NULL), n);
    free(bytes);
    free_state(&i, &st);
    free_instance(&i);
    return failures ? 1 : 0;
}

static int state_in(const char *path) {
    current = "state_in";
    Inst i;
    if (start(&i, 0, STATE_PARAMS, 2000.0)) { fail("start"); return 1; }
    unsigned char bytes[65536];
    FILE *f = fopen(path, "rb");
    size_t n = f ? fread(bytes, 1, sizeof bytes, f) : 0;
    if (f) fclose(f);
    void *st = NULL;
    int s = deserialize(&i, bytes, n, &st);
    if (s == 0) s = set_state(&i, st);
    printf("%s status %d x1 %.17g\n", current, s, get_real(&i, "x1", NULL));
    if (st) free_state(&i, &st);
    free_instance(&i);
    return 0;
}

/* -- the serialized-state fuzz (issue 37, item 1) -------------------------------------------- */
static uint64_t rng;
static uint64_t next(void) {  /* xorshift64*: the same sequence on every platform */
    rng ^= rng >> 12; rng ^= rng << 25; rng ^= rng >> 27;
    return rng * 2685821657736338717ull;
}

static uint32_t fnv1a(const unsigned char *b, size_t n) {  /* the FMU's checksum (dea_instance.c) */
    uint32_t h = 2166136261u;
    for (size_t k = 0; k < n; k++) { h ^= b[k]; h *= 16777619u; }
    return h;
}

/* After a corrupted state is offered (and refused or taken), the instance must still answer: a step and
 * the outputs, no crash; a sanitizer reports what a read or write past an end would be. */
static int fuzz_state(long n, uint64_t seed) {
    current = "fuzz_state";
    quiet = 1;
    rng = seed ? seed : 88172645463325252ull;
    const char *shapes[] = {"surrogate", "cylinder", "uniaxial"};
    const char *circuits[] = {"rc", "ideal", "charge"};
    long refused = 0, taken = 0;
    for (int variant = 0; variant < 9; variant++) {
        Inst i;
        const Param p[] = {{"shape_model", shapes[variant % 3]}, {"electrical_model", circuits[variant / 3]},
                           {"visco_G1", variant % 2 ? "20000" : "0"}, {"visco_tau1", "0.3"}, {NULL, NULL}};
        if (start(&i, variant % 2, p, 1500.0)) { fail("start variant %d", variant); free_instance(&i); continue; }
        set_real(&i, "u", 2500.0);
        if (!i.me) for (int k = 0; k < 20; k++) do_step(&i, k * 1e-3, 1e-3);
        void *st = NULL;
        size_t size = 0;
        get_state(&i, &st);
        serialized_size(&i, st, &size);
        unsigned char *good = malloc(size), *bad = malloc(2 * size + 64);
        serialize(&i, st, good, size);
        const double t_now = i.me ? 0.0 : 20e-3;
        for (long k = 0; k < n / 9; k++) {
            size_t m = size;
            memcpy(bad, good, size);
            const int kind = (int)(next() % 6);
            if (kind == 0) {  /* flip bits */
                for (int f = 1 + (int)(next() % 4); f > 0; f--) bad[next() % size] ^= (unsigned char)(1u << (next() % 8));
            } else if (kind == 1) {  /* truncate or extend */
                m = (size_t)(next() % (2 * size + 64));
                for (size_t b = size; b < m; b++) bad[b] = (unsigned char)next();
            } else if (kind == 2) {  /* splice a run of random bytes */
                size_t at = next() % size, len = 1 + next() % 64;
                for (size_t b = at; b < at + len && b < size; b++) bad[b] = (unsigned char)next();
            } else {  /* contents changed, the checksum made right again: the fields' own checks must hold.
                       * The payload's 8-byte slots after a 96-byte header (dea_instance.c); any slot, any value */
                const size_t header = 96, slots = (size - header - 4) / 8;
                for (int f = 1 + (int)(next() % 3); f > 0; f--) {
                    size_t at = header + 8 * (next() % slots);
                    uint64_t v = next();
                    const int how = (int)(next() % 5);
                    if (how == 0) { double d = (double)(int64_t)(next() % 41) - 20.0; memcpy(&v, &d, 8); }
                    else if (how == 1) { double d = NAN; memcpy(&v, &d, 8); }
                    else if (how == 2) { int64_t q = (int64_t)(next() % 2000) - 1000; memcpy(&v, &q, 8); }
                    else if (how == 3) { double d; memcpy(&d, bad + at, 8); d = -d * (double)(next() % 7); memcpy(&v, &d, 8); }
                    memcpy(bad + at, &v, 8);
                }
                uint32_t h = fnv1a(bad, size - 4);
                memcpy(bad + size - 4, &h, 4);
            }
            void *st2 = NULL;
            int s = deserialize(&i, bad, m, &st2);
            if (s == 0) s = set_state(&i, st2);
            if (s == 0) taken++; else refused++;
            if (st2) free_state(&i, &st2);
            /* the instance answers whatever was taken, then goes back to the good state */
            double x[16], d[16];
            if (i.me) { get_states(&i, x, 9); get_derivatives(&i, d, 9); }
            else do_step(&i, t_now, 1e-3);
            for (size_t q = 0; q < sizeof OUTPUTS / sizeof OUTPUTS[0]; q++) get_real(&i, OUTPUTS[q], NULL);
            if (set_state(&i, st)) { fail("the good state refused after case %ld", k); break; }
        }
        free_state(&i, &st);
        free(good);
        free(bad);
        free_instance(&i);
    }
    printf("fuzz_state cases %ld refused %ld taken %ld logged %ld\n", refused + taken, refused, taken, n_logged);
    return failures ? 1 : 0;
}

/* -- many instances on threads (ThreadSanitizer's run) ---------------------------------------- */
#if defined(FMI_CHECK_THREADS)
enum { MAX_INST = 256 };
static Inst pool[MAX_INST];
static double pool_t[MAX_INST];
static int n_pool, rounds = 200;
static pthread_mutex_t claim = PTHREAD_MUTEX_INITIALIZER;
static int claimed[MAX_INST];

static void *worker(void *arg) {
    (void)arg;
    for (int r = 0; r < rounds; r++)
        for (int k = 0; k < n_pool; k++) {  /* any free instance: an instance moves between threads */
            pthread_mutex_lock(&claim);
            int mine = !claimed[k] && (claimed[k] = 1);
            pthread_mutex_unlock(&claim);
            if (!mine) continue;
            do_step(&pool[k], pool_t[k], 1e-3);
            pool_t[k] += 1e-3;
            get_real(&pool[k], "x1", NULL);
            pthread_mutex_lock(&claim);
            claimed[k] = 0;
            pthread_mutex_unlock(&claim);
        }
    return NULL;
}

static int threads(int n, int t) {
    current = "threads";
    quiet = 1;
    n_pool = n > MAX_INST ? MAX_INST : n;
    pthread_t th[64];
    for (int k = 0; k < n_pool; k++) {
        const Param p[] = {{"shape_model", k % 3 == 0 ? "cylinder" : "surrogate"}, {NULL, NULL}};
        if (start(&pool[k], 0, p, 500.0 * (k % 5))) fail("start %d", k);
        set_real(&pool[k], "u", 2000.0);
    }
    for (int k = 0; k < t && k < 64; k++) pthread_create(&th[k], NULL, worker, NULL);
    for (int k = 0; k < t && k < 64; k++) pthread_join(th[k], NULL);
    for (int k = 0; k < n_pool; k++) free_instance(&pool[k]);
    printf("threads instances %d threads %d\n", n_pool, t);
    return failures ? 1 : 0;
}
#endif

/* -- heap per instance -------------------------------------------------------------------- */
#if defined(FMI_CHECK_HEAP)
static int heap(int n) {
    current = "heap";
    Inst *inst = calloc((size_t)n, sizeof *inst);
    const Param p[] = {{"shape_model", "surrogate"}, {NULL, NULL}};
    struct mallinfo2 a = mallinfo2();
    for (int k = 0; k < n; k++)
        if (start(&inst[k], 0, p, 0.0)) fail("start %d", k);
    struct mallinfo2 b = mallinfo2();
    /* in use: the small blocks and the mmap'ed large ones (glibc serves blocks above 128 KiB by mmap) */
    const size_t used = (b.uordblks + b.hblkhd) - (a.uordblks + a.hblkhd);
    printf("heap instances %d bytes %zu per_instance %zu\n", n, used, used / (size_t)n);
    for (int k = 0; k < n; k++) free_instance(&inst[k]);
    free(inst);
    return failures ? 1 : 0;
}
#endif

int main(int argc, char **argv) {
    if (argc < 6) { fprintf(stderr, "usage: fmi_check FMI_VERSION BINARY TOKEN VRFILE COMMAND [ARGS]\n"); return 2; }
    setvbuf(stdout, NULL, _IOLBF, 0);
    version = atoi(argv[1]);
    token = argv[3];
    if (!(lib = load(argv[2]))) {
#if defined(_WIN32)
        fprintf(stderr, "cannot load %s (error %lu)\n", argv[2], (unsigned long)GetLastError());
#else
        fprintf(stderr, "cannot load %s: %s\n", argv[2], dlerror());
#endif
        return 2;
    }
    FILE *f = fopen(argv[4], "r");
    if (!f) { fprintf(stderr, "cannot read %s\n", argv[4]); return 2; }
    while (n_names < 256 && fscanf(f, "%63s %u", names[n_names], &vrs[n_names]) == 2) n_names++;
    fclose(f);
    const char *cmd = argv[5];
    if (strcmp(cmd, "cases") == 0) return cases();
    if (strcmp(cmd, "state-out") == 0 && argc >= 7) return state_out(argv[6]);
    if (strcmp(cmd, "state-in") == 0 && argc >= 7) return state_in(argv[6]);
    if (strcmp(cmd, "fuzz-state") == 0 && argc >= 7)
        return fuzz_state(atol(argv[6]), argc >= 8 ? strtoull(argv[7], NULL, 10) : 0);
#if defined(FMI_CHECK_THREADS)
    if (strcmp(cmd, "threads") == 0 && argc >= 8) return threads(atoi(argv[6]), atoi(argv[7]));
#endif
#if defined(FMI_CHECK_HEAP)
    if (strcmp(cmd, "heap") == 0 && argc >= 7) return heap(atoi(argv[6]));
#endif
    fprintf(stderr, "unknown command %s\n", cmd);
    return 2;
}
