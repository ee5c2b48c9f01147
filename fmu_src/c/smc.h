/* The controller of fmu_src/smc.py in C: the same functions, operation for operation (pymath.h).
 * smc.py is the readable truth; tests/test_native_physics.py holds the two equal bit for bit. */
#ifndef PC_SMC_H
#define PC_SMC_H

#include <stddef.h>

#include "pymath.h"

#define PC_LAW_SAT 0  /* smc.LAW_SAT: Theorem 3.2, boundary layer */
#define PC_LAW_SIGN 1 /* smc.LAW_SIGN: Theorem 3.1 */
#define PC_LAW_IMPLICIT 2   /* smc.LAW_IMPLICIT */
#define PC_LAW_EQUIVALENT 3 /* smc.LAW_EQUIVALENT */
#define PC_MAX_LOOP_DELAY 1000.0 /* smc.MAX_LOOP_DELAY */
#define PC_DELAY_TOL 1e-9        /* smc.DELAY_TOL */

typedef struct {
    double q1, q2, ff, fp, fs, p, c1, delta, am1, am2, bm;
    int law;
    double M_nominal, gain_nominal, estimator_gain, loop_delay, u_max;
} pc_controller_params;

typedef struct {
    double u, e, S, w;
} pc_sample;

double pc_sat(double x);
double pc_surface(double e, double de, double c1);
double pc_bound(double y, double v, double r, double ym, double vm, double de, const pc_controller_params *c);
double pc_switching(double S, const pc_controller_params *c, py_error *err);
pc_sample pc_control(double y, double v, double r, double ym, double vm, const pc_controller_params *c, py_error *err);
/* The sampling-aware laws (smc.py's module docstring). sent holds n = q + 2 commands, oldest first. */
pc_sample pc_measure(double y, double v, double r, double ym, double vm, const pc_controller_params *c);
void pc_delay_split(double D, double *q, double *f, py_error *err);
double pc_command_bound(double w, const pc_controller_params *c, py_error *err);
double pc_clip(double x, double U);
double pc_pending(const double *sent, size_t n, double f);
double pc_applied(const double *sent, double f);
double pc_estimate(double psi, double S, double S_prev, double applied_prev, double hb, double lam);
double pc_implicit_command(double S, double pend, double hb, double U, py_error *err);
double pc_equivalent_command(double S, double psi, double pend, double D, double hb, double U, py_error *err);
/* smc.model_law: returns u and sets *psi; have_prev = 0 stands for S_prev None. */
double pc_model_law(double S, double w, double h, const pc_controller_params *c, int have_prev, double S_prev,
                    double *psi, const double *sent, size_t n, py_error *err);
/* phi = ((a, b), (c, d)) as phi[0..3] */
void pc_transition_matrix(double am1, double am2, double h, double phi[4], py_error *err);
void pc_reference_step(double *ym, double *vm, double r, const double phi[4], double am1, double bm, py_error *err);

#endif
