/* The plant of fmu_src/cylinder.py in C: the same functions, operation for operation (see pymath.h
 * for how Python's exceptions are kept). cylinder.py is the readable truth and documents the
 * equations; tests/test_native_physics.py holds the two equal bit for bit on random inputs. */
#ifndef PC_CYLINDER_H
#define PC_CYLINDER_H

#include <stddef.h>

#include "pymath.h"

#define PC_SWITCH_TOL 1e-9  /* cylinder.SWITCH_TOL */

typedef struct {
    double M0, M1, gain, friction_coulomb, friction_stribeck, stribeck_velocity, disturbance_amplitude;
} pc_cylinder_params;

/* The delivered inputs (t_j, u_j), oldest first, as cylinder.py's deque: a growable ring. */
typedef struct {
    double *t, *u;
    size_t head, count, capacity;
} pc_history;

double pc_mass(double y, const pc_cylinder_params *p, py_error *err);
double pc_friction(double M, double v, const pc_cylinder_params *p, py_error *err);
double pc_disturbance(double t, double y, const pc_cylinder_params *p, py_error *err);
double pc_acceleration(double t, double y, double v, double u, const pc_cylinder_params *p, py_error *err);
/* The same formulas with the friction's sign(v) and |v| given apart (Model Exchange: the direction fixed
 * at the last event, speed = direction*v): pc_friction(M, v) is pc_friction_with(M, |v|, sign v), and
 * pc_acceleration likewise, operation for operation; pc_drive is the force gain*(u + d(t, y)). */
double pc_friction_with(double M, double speed, double direction, const pc_cylinder_params *p, py_error *err);
double pc_drive(double t, double y, double u, const pc_cylinder_params *p, py_error *err);
double pc_acceleration_with(double t, double y, double speed, double direction, double u,
                            const pc_cylinder_params *p, py_error *err);
void pc_rk4_step(double t, double *y, double *v, double u, double dt, const pc_cylinder_params *p, py_error *err);
double pc_substeps(double h, double max_step, py_error *err);
void pc_advance(double t, double *y, double *v, double u, double h, double max_step, const pc_cylinder_params *p,
                py_error *err);

double pc_quantize(double x, double quantum, py_error *err);

int pc_history_append(pc_history *hist, double t, double u);  /* 0, or -1 when out of memory */
void pc_history_clear(pc_history *hist);
void pc_history_free(pc_history *hist);
double pc_history_t(const pc_history *hist, size_t i);
double pc_history_u(const pc_history *hist, size_t i);
double pc_applied_input(const pc_history *hist, double s);
void pc_prune_history(pc_history *hist, double t, double tau);
/* One piece of a step with a delayed input: integrate [start, start + length] with u held (plant: the
 * caller's state and parameters). */
typedef void (*pc_piece)(double start, double length, double u, void *plant, py_error *err);
/* cylinder.held_pieces: the pieces of a step over [t, t + h] with u(s - tau) applied from hist, handed
 * to piece in order; none after an error. Both plants (cylinder.c, rig.c) step through these. */
void pc_held_pieces(double t, const pc_history *hist, double tau, double h, double max_step, pc_piece piece,
                    void *plant, py_error *err);
void pc_advance_delayed(double t, double *y, double *v, const pc_history *hist, double tau, double h,
                        double max_step, const pc_cylinder_params *p, py_error *err);

#endif
