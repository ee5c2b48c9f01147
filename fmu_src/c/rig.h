/* The rig of fmu_src/rig.py in C: the same functions, operation for operation (see pymath.h for how
 * Python's exceptions are kept), over cylinder.c's substeps, rounding and delayed-input pieces. rig.py
 * is the readable truth and documents the equations; tests/test_native_physics.py holds the two equal
 * bit for bit on random inputs. The state is an array of PC_RIG_N doubles in rig.py's order
 * (x, v, p1, p2, z, sigma1, dsigma1, sigma2, dsigma2). */
#ifndef PC_RIG_H
#define PC_RIG_H

#include "cylinder.h"

#define PC_RIG_N 9
#define PC_PI 3.141592653589793 /* math.pi */

typedef struct { /* rig.RigParams, in its order */
    double bore, rod_diameter, stroke, x0, V01, V02, p_supply, p_atm, p2_rest, p_command_min, p_command_max;
    double n_poly, R_gas, T_gas, C_valve, b_valve, rho0, f_v, zeta_v, dp_band, kappa, F_s, F_c, v_s;
    double sigma0, sigma1, sigma2, M0, dac_bits;
} pc_rig_params;

typedef struct { /* rig.Derived */
    double A1, A2, p1_rest, omega;
} pc_rig_derived;

pc_rig_derived pc_rig_derive(const pc_rig_params *p, py_error *err);
double pc_rig_clip(double x, double lo, double hi);
double pc_rig_dac(double pc, const pc_rig_params *p, py_error *err);
void pc_rig_commands(double u, const pc_rig_params *p, const pc_rig_derived *d, double *pc1, double *pc2,
                     py_error *err);
double pc_rig_pneumatic_force(double p1, double p2, const pc_rig_params *p, const pc_rig_derived *d);
double pc_rig_flow_function(double r, double b, py_error *err);
double pc_rig_mass_flow(double sigma, double pi_, const pc_rig_params *p, py_error *err);
double pc_rig_stribeck(double v, const pc_rig_params *p, py_error *err);
/* rig.lugre: F_f returned, the bristle rate in *dz. */
double pc_rig_lugre(double v, double z, const pc_rig_params *p, double *dz, py_error *err);
void pc_rig_derivatives(const double *state, double pc1, double pc2, const pc_rig_params *p, const pc_rig_derived *d,
                        double *rate, py_error *err);
void pc_rig_end_stop(double *state, const pc_rig_params *p);
void pc_rig_rk4_step(double *state, double pc1, double pc2, double dt, const pc_rig_params *p,
                     const pc_rig_derived *d, py_error *err);
void pc_rig_rest_state(const pc_rig_params *p, const pc_rig_derived *d, double *state);
void pc_rig_advance(double *state, double u, double h, double max_step, const pc_rig_params *p, py_error *err);
void pc_rig_advance_delayed(double t, double *state, const pc_history *hist, double tau, double h, double max_step,
                            const pc_rig_params *p, py_error *err);
double pc_rig_position_mm(double x, double y_offset, const pc_rig_params *p);

#endif
