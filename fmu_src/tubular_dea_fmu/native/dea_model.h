/* The tubular DEA's lumped model in C99: the native FMUs' physics, FMI-independent.
 *
 * A transcription of the Python core (fmu_src/tubular_dea), which stays the
 * one source of truth and the oracle the tests compare this against:
 * springs.py (the cylinder of eq 34 and the free uniaxial state),
 * dynamics.py (eqs 29-31 made consistent), stepping.py (exact RC circuit and
 * adaptive Dormand-Prince 5(4), the same constants and the same order of
 * operations, so that a co-simulation step gives the same numbers).
 * SI units throughout.
 */
#ifndef DEA_MODEL_H
#define DEA_MODEL_H

#include <stddef.h>

#include "dea_surrogate.h"

enum { DEA_CYLINDER = 1, DEA_UNIAXIAL = 2, DEA_SURROGATE = 3, DEA_EXACT = 4 };  /* shape_model */
enum { DEA_RC = 1, DEA_IDEAL = 2 };                                                /* electrical_model */

/* Results of a model call: what an FMI function reports. */
typedef enum {
    DEA_OK = 0,
    DEA_DOMAIN,      /* outside the physics' domain (A <= 0, no free uniaxial state): Discard */
    DEA_INPUT,       /* a non-finite input or a step not finite and > 0: Discard */
    DEA_CONVERGENCE, /* the integration failed (too many rejections, a non-finite state): Discard */
    DEA_INVALID      /* an invalid parameter: Error at initialization */
} DeaResult;

#define DEA_MESSAGE 512

typedef struct {
    /* parameters (tubular_dea_fmu.variables.VARIABLES) */
    double R, H, L, mu, eps, m, c, tau, g;
    int shape_model, electrical_model, init_equilibrium;
    double x1_0, v_0, phi_0, cs_tolerance, shape_rtol;
    /* inputs */
    double u, F_ext;
    /* states */
    double x1, v, phi;
    /* carried between steps (stepping.PlantState) */
    double substep;
    int has_substep;
    double fsal[5];
    int has_fsal;
    /* derived at initialization */
    double fs, k_e, inv_L, inv_m, inv_tau, voltage_scale;
    DeaSurrogate *sur;  /* the surrogate's patches at this L/R (shape_model surrogate), read-only once made */
    char message[DEA_MESSAGE];
} DeaModel;

void dea_defaults(DeaModel *m);
void dea_free(DeaModel *m);  /* releases the surrogate's patches */
DeaResult dea_initialize(DeaModel *m);
double dea_membrane_voltage(const DeaModel *m, double phi, double u);
DeaResult dea_force(const DeaModel *m, double x1, double phi, double *F);
DeaResult dea_force_gradient(const DeaModel *m, double x1, double phi, double *F, double *dF_dx1, double *dF_dphi);
DeaResult dea_derivatives(DeaModel *m, double der[3]);
DeaResult dea_step(DeaModel *m, double h);
/* "; R = 8.2 m: the FMU takes SI units; 8.2 looks like millimetres (...)" for each such value, or "" */
void dea_unit_hints(const DeaModel *m, char *buf, size_t n);

#endif
