/* The controller of fmu_src/smc.py in C: the same functions, operation for operation (pymath.h).
 * smc.py is the readable truth; tests/test_native_physics.py holds the two equal bit for bit. */
#ifndef PC_SMC_H
#define PC_SMC_H

#include "pymath.h"

#define PC_LAW_SAT 0  /* smc.LAW_SAT: Theorem 3.2, boundary layer */
#define PC_LAW_SIGN 1 /* smc.LAW_SIGN: Theorem 3.1 */

typedef struct {
    double q1, q2, ff, fp, fs, p, c1, delta, am1, am2, bm;
    int law;
} pc_controller_params;

typedef struct {
    double u, e, S, w;
} pc_sample;

double pc_sat(double x);
double pc_surface(double e, double de, double c1);
double pc_bound(double y, double v, double r, double ym, double vm, double de, const pc_controller_params *c);
double pc_switching(double S, const pc_controller_params *c, py_error *err);
pc_sample pc_control(double y, double v, double r, double ym, double vm, const pc_controller_params *c, py_error *err);
/* phi = ((a, b), (c, d)) as phi[0..3] */
void pc_transition_matrix(double am1, double am2, double h, double phi[4], py_error *err);
void pc_reference_step(double *ym, double *vm, double r, const double phi[4], double am1, double bm, py_error *err);

#endif
