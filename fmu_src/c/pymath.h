/* Python's float arithmetic in C, for the restatements of fmu_src's Python (cylinder.c, smc.c,
 * signal_math.c, rig.c): the same IEEE operations, and the same cases in which Python raises instead of
 * returning inf or nan. Each function records the first error in *err and returns what C gives:
 *
 *   PY_ZERO_DIVISION  x / 0.0 and x / -0.0                    (ZeroDivisionError: float division by zero)
 *   PY_DOMAIN         sin, cos of +-inf; fmod(x, 0), fmod(inf, y); sqrt(x < 0) (ValueError: math domain error)
 *   PY_RANGE          exp, cosh, sinh of a finite x whose result overflows, and a ** x for a finite a > 0
 *                     (OverflowError: math range error; Python words pow's "Numerical result out of range")
 *   PY_INT_INF        ceil, floor, round of +-inf                       (OverflowError: cannot convert float infinity to integer)
 *   PY_INT_NAN        ceil, floor, round of nan                         (ValueError: cannot convert float NaN to integer)
 *
 * As in Python, nan passes through sin, exp, ... without an error. After an error the caller stops
 * where Python's exception would have stopped it; values computed after it mean nothing.
 * Compile with -ffp-contract=off: a fused multiply-add rounds once where Python rounds twice.
 */
#ifndef PC_PYMATH_H
#define PC_PYMATH_H

#include <math.h>

typedef enum { PY_OK = 0, PY_ZERO_DIVISION, PY_DOMAIN, PY_RANGE, PY_INT_INF, PY_INT_NAN } py_error;

/* The exception Python raises, as it prints it ("ZeroDivisionError: float division by zero"). */
const char *py_error_text(py_error err);
/* The exception's class alone: ZeroDivisionError, ValueError or OverflowError. */
const char *py_error_class(py_error err);

/* sign(x) with sign(0) = 0, as cylinder.sign and smc.sign: not Python's own, but the same in both. */
static inline double pc_sign(double x)
{
    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
}

static inline void py_raise(py_error *err, py_error what)
{
    if (*err == PY_OK)
        *err = what;
}

static inline double py_div(double a, double b, py_error *err)
{
    if (b == 0.0) {
        py_raise(err, PY_ZERO_DIVISION);
        return NAN;
    }
    return a / b;
}

static inline double py_sin(double x, py_error *err)
{
    if (isinf(x))
        py_raise(err, PY_DOMAIN);
    return sin(x);
}

static inline double py_cos(double x, py_error *err)
{
    if (isinf(x))
        py_raise(err, PY_DOMAIN);
    return cos(x);
}

static inline double py_overflow(double x, double r, py_error *err)
{
    if (isfinite(x) && isinf(r))
        py_raise(err, PY_RANGE);
    return r;
}

static inline double py_exp(double x, py_error *err) { return py_overflow(x, exp(x), err); }
static inline double py_cosh(double x, py_error *err) { return py_overflow(x, cosh(x), err); }
static inline double py_sinh(double x, py_error *err) { return py_overflow(x, sinh(x), err); }

/* a ** x for a finite a > 0 (Python's float power: nan, +-inf exponents pass as in C's pow). */
static inline double py_pow(double a, double x, py_error *err) { return py_overflow(x, pow(a, x), err); }

static inline double py_sqrt(double x, py_error *err)
{
    if (x < 0.0)
        py_raise(err, PY_DOMAIN);
    return sqrt(x);
}

static inline double py_fmod(double x, double y, py_error *err)
{
    if (y == 0.0 || isinf(x)) {
        if (!isnan(x) && !isnan(y))
            py_raise(err, PY_DOMAIN);
    }
    return fmod(x, y);
}

/* Python's int(x) from ceil(x), floor(x) or round(x) (half to even): the value as a double, exact (-0 becomes +0). */
static inline double py_integral(double x, py_error *err)
{
    if (isnan(x))
        py_raise(err, PY_INT_NAN);
    else if (isinf(x))
        py_raise(err, PY_INT_INF);
    return x == 0.0 ? 0.0 : x;  /* a Python int has no -0: int(-0.0) is 0, and float(0) is +0.0 */
}

static inline double py_ceil(double x, py_error *err) { return py_integral(ceil(x), err); }
static inline double py_round(double x, py_error *err) { return py_integral(nearbyint(x), err); }
static inline double py_floor(double x, py_error *err) { return py_integral(floor(x), err); }

#endif
