/* The signal formulas of fmu_src/signal_math.py in C, operation for operation (pymath.h).
 * signal_math.py is the readable truth; tests/test_native_physics.py holds the two equal bit for bit. */
#ifndef PC_SIGNAL_MATH_H
#define PC_SIGNAL_MATH_H

#include <stddef.h>

#include "pymath.h"

enum { PC_KIND_CONSTANT, PC_KIND_SINE, PC_KIND_STEP, PC_KIND_PULSE, PC_KIND_TABLE };
enum { PC_HOLD, PC_LINEAR };
#define PC_TABLE_POINTS 16 /* signal_math.TABLE_POINTS */
#define PC_GRID_EPS 1e-6   /* signal_math.GRID_EPS */

double pc_sine(double t, double amplitude, double omega, double phase, double offset, py_error *err);
double pc_step(double t, double time, double before, double after);
double pc_pulse(double t, double low, double high, double period, double width, double start, py_error *err);
double pc_table(double t, const double *times, const double *values, size_t n, int interpolation, py_error *err);
double pc_grid_time(double start, double t, double h, py_error *err);

#endif
