/* The tubular DEA's lumped model in C99: the native FMUs' physics, FMI-independent.
 *
 * Its formulas are the generated kernels of dea_lumped.h (tubular_dea_build/
 * lumped.py, printed by codegen.py into the Python core's generated/lumped.py
 * too, the same operations); this file's C calls them, checks their domains and
 * holds the loops: the stepper (stepping.py's exact RC circuit and adaptive
 * Dormand-Prince 5(4), the same constants and order, so that a co-simulation
 * step gives the Python core's numbers), the static equilibrium, the Jacobian's
 * assembly. The Python core stays the oracle the tests compare this against.
 * SI units throughout.
 */
#ifndef DEA_MODEL_H
#define DEA_MODEL_H

#include <stddef.h>

#include "dea_surrogate.h"
#include "dea_variables.h"

/* shape_model and electrical_model codes: generated from tubular_dea's lists (dea_variables.h) */
enum { DEA_CYLINDER = DEA_SHAPE_MODEL_CYLINDER, DEA_UNIAXIAL = DEA_SHAPE_MODEL_UNIAXIAL,
       DEA_SURROGATE = DEA_SHAPE_MODEL_SURROGATE, DEA_EXACT = DEA_SHAPE_MODEL_EXACT };
enum { DEA_RC = DEA_ELECTRICAL_MODEL_RC, DEA_IDEAL = DEA_ELECTRICAL_MODEL_IDEAL,
       DEA_CHARGE = DEA_ELECTRICAL_MODEL_CHARGE };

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
    /* the real parameters and inputs of the variable table, by name (generated: DEA_REAL_FIELDS) */
#define DEA_FIELD(name) double name;
    DEA_REAL_FIELDS(DEA_FIELD)
#undef DEA_FIELD
    int shape_model, electrical_model, init_equilibrium;
    /* the states in their declared order (tubular_dea.dynamics.STATES; DEA_S_x1, ...) */
    double x[DEA_N_STATES];
    /* carried between steps (stepping.PlantState) */
    double substep;
    int has_substep;
    double fsal_y[DEA_N_INTEGRATED], fsal_k[DEA_N_INTEGRATED], fsal_phi, fsal_F_ext;  /* FSAL */
    int has_fsal;
    /* derived at initialization */
    double fs, k_e, inv_L, inv_m, inv_tau, voltage_scale;
    /* the charge circuit: phi integrated (charge), 1/R_series, 1/R_leak (0: none), the undeformed C */
    int charge;
    double inv_rs, inv_leak, k_c;
    /* the integrated states (x1, v, phi with the charge circuit, then the branches that are on): their indices
     * in x; br0: the first branch state's place among them */
    int n_int, br0, int_index[DEA_N_INTEGRATED];
    /* the viscoelastic branches that are on: 2 pi R H G_n, 1/tau_n, and n - 1 (DynamicModel.branches) */
    int n_branch, br_slot[DEA_N_BRANCHES];
    double br_coef[DEA_N_BRANCHES], br_inv_tau[DEA_N_BRANCHES];
    DeaSurrogate *sur;  /* the surrogate's patches at this L/R (shape_model surrogate), read-only once made */
    char message[DEA_MESSAGE];
} DeaModel;

void dea_defaults(DeaModel *m);
void dea_free(DeaModel *m);  /* releases the surrogate's patches */
DeaResult dea_initialize(DeaModel *m);
/* The parameters' checks and the fields derived from them (scales, the integrated states' indices, the
 * branches that are on), without the inputs, the surrogate or the initial state: a restored FMU state's
 * model is derived again by it, never taken on trust. DEA_INVALID with the message if a check fails. */
DeaResult dea_derive(DeaModel *m);
double dea_membrane_voltage(const DeaModel *m, double phi, double u);
DeaResult dea_force(const DeaModel *m, double x1, double phi, double *F);
DeaResult dea_force_gradient(const DeaModel *m, double x1, double phi, double *F, double *dF_dx1, double *dF_dphi);
/* The membrane's capacitance (tubular_dea/capacitance.py, the springs' capacitance): C, dC/dx1, dC/dphi. */
DeaResult dea_capacitance(const DeaModel *m, double x1, double phi, double *C, double *dC_dx1, double *dC_dphi);
/* The current drawn from the amplifier (DynamicModel.amplifier_current), A. */
DeaResult dea_amplifier_current(const DeaModel *m, double x1, double v, double phi, double u, double *I);
/* The states' derivatives in their declared order (eqs 29-31). */
DeaResult dea_derivatives(DeaModel *m, double der[DEA_N_STATES]);
/* d(der)/d(states, u, F_ext) at the current state: the rows of eq 32's Jacobian, any number of states. */
DeaResult dea_jacobian(DeaModel *m, double J[DEA_N_STATES][DEA_N_STATES + 2]);
/* d(output)/d(states, u, F_ext) of an output that depends on them (x1, v, phi, F_el, F_visc, stretch, C_mem,
 * Q_mem, I_amp); 0 when vr is not such an output. *r: DEA_OK, or why there is no gradient (outside the
 * model's domain: the row is then not the output's gradient). */
int dea_output_gradient(DeaModel *m, unsigned vr, double row[DEA_N_STATES + 2], DeaResult *r);
DeaResult dea_step(DeaModel *m, double h);
/* F_visc: the branches' axial force at the current state (tubular_dea.viscoelastic), N; 0 with none on. */
DeaResult dea_branch_force(const DeaModel *m, double *F);
/* "; visco_tau1 = 1e-09 s is far below this step: ..." when a branch relaxes much faster than h, else "". */
void dea_stiffness_hint(const DeaModel *m, double h, char *buf, size_t n);
/* "; R = 8.2 m: the FMU takes SI units; 8.2 looks like millimetres (...)" for each such value, or "" */
void dea_unit_hints(const DeaModel *m, char *buf, size_t n);

#endif
