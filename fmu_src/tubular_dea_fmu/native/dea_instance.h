/* The FMI-independent half of the native FMUs' glue: one instance, its state machine, values by
 * value reference, FMU states and directional derivatives, shared by fmi2.c and fmi3.c (the
 * Reference-FMUs' split). fmi2.c and fmi3.c only translate calls and status codes.
 */
#ifndef DEA_INSTANCE_H
#define DEA_INSTANCE_H

#include <stddef.h>

#include "dea_calls.h"
#include "dea_model.h"

/* fmi2Status and fmi3Status share these values. */
typedef enum { DI_OK = 0, DI_WARNING = 1, DI_DISCARD = 2, DI_ERROR = 3 } DiStatus;

typedef enum { DI_INSTANTIATED, DI_INITIALIZATION, DI_RUNNING, DI_TERMINATED, DI_FAILED } DiPhase;

/* The kinds of non-Real variables: what each typed getter accepts. */
enum { DI_INT32 = 1 };

/* The interface an instance was made for (a mask, as dea_calls.h's rows). */
enum { DI_ME = 1, DI_CS = 2 };

/* Every FMI function, by name (dea_calls.h, generated from tubular_dea_fmu/calls.py): DI_CALL_fmi2DoStep... */
#define DI_CALL_ENUM(name, interfaces, phases) DI_CALL_##name,
enum { DEA_CALLS(DI_CALL_ENUM) DI_N_CALLS };
#undef DI_CALL_ENUM

typedef void DiLogger(void *env, const char *instance_name, DiStatus status, const char *category,
                      const char *message);

typedef struct {
    DeaModel m;
    double time;
    DiPhase phase;
    int logging, warned_rmin, has_time_variable;
    int interface;  /* DI_ME or DI_CS: the calls of the other are refused */
    int terminal;  /* the last doStep's Discard cannot be avoided by a smaller step: the host should stop */
    double retry[4 + DEA_N_STATES];  /* a retryable Discard's t, h, u, F_ext and states: the same call again cannot succeed */
    int has_retry;
    char name[128];
    DiLogger *logger;
    void *env;
} DeaInstance;

void di_log(DeaInstance *c, DiStatus status, const char *fmt, ...);
DiStatus di_error(DeaInstance *c, const char *fmt, ...);

/* NULL (with a logged message) when the token is not this FMU's. */
DeaInstance *di_new(const char *name, const char *token, int interface, int logging, int has_time_variable,
                    DiLogger *logger, void *env);
/* DI_OK when the call (DI_CALL_...) is allowed on this instance's interface in its phase, else Error with a
 * message naming the call, the interface or the phase and what is allowed (tubular_dea_fmu/calls.py). */
DiStatus di_call(DeaInstance *c, int call);
void di_free(DeaInstance *c);
DiStatus di_enter_initialization(DeaInstance *c, double start_time, const char *fn);
DiStatus di_exit_initialization(DeaInstance *c, const char *fn);
DiStatus di_terminate(DeaInstance *c, const char *fn);
void di_reset(DeaInstance *c);

DiStatus di_get_reals(DeaInstance *c, const unsigned vr[], size_t n, double value[], const char *fn);
DiStatus di_set_reals(DeaInstance *c, const unsigned vr[], size_t n, const double value[], const char *fn);
DiStatus di_get_integer(DeaInstance *c, unsigned vr, int kinds, long long *value, const char *fn);
DiStatus di_set_integer(DeaInstance *c, unsigned vr, int kinds, long long value, const char *fn);
DiStatus di_get_boolean(DeaInstance *c, unsigned vr, int *value, const char *fn);
/* shape_model and electrical_model, by item name */
DiStatus di_get_string(DeaInstance *c, unsigned vr, const char **value, const char *fn);
DiStatus di_set_string(DeaInstance *c, unsigned vr, const char *value, const char *fn);
DiStatus di_set_boolean(DeaInstance *c, unsigned vr, int value, const char *fn);

DiStatus di_get_state(DeaInstance *c, void **state, const char *fn);
DiStatus di_set_state(DeaInstance *c, const void *state, const char *fn);
void di_free_state(void **state);
size_t di_serialized_size(void);
DiStatus di_serialize(DeaInstance *c, const void *state, unsigned char bytes[], size_t size, const char *fn);
DiStatus di_deserialize(DeaInstance *c, const unsigned char bytes[], size_t size, void **state, const char *fn);

DiStatus di_directional_derivative(DeaInstance *c, const unsigned unknown[], size_t nu, const unsigned known[],
                                   size_t nk, const double seed[], double sensitivity[], const char *fn);

/* model exchange */
DiStatus di_running(DeaInstance *c, const char *fn);
DiStatus di_set_states(DeaInstance *c, const double x[], size_t nx, const char *fn);
DiStatus di_get_states(DeaInstance *c, double x[], size_t nx, const char *fn);
DiStatus di_get_derivatives(DeaInstance *c, double der[], size_t nx, const char *fn);
DiStatus di_get_nominals(DeaInstance *c, double nominal[], size_t nx, const char *fn);

/* co-simulation: a communication step from t of length h */
DiStatus di_do_step(DeaInstance *c, double t, double h, const char *fn);

#endif
