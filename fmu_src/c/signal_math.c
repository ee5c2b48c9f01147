/* fmu_src/signal_math.py in C, function by function (see signal_math.h). */
#include "signal_math.h"

double pc_sine(double t, double amplitude, double omega, double phase, double offset, py_error *err)
{
    return offset + amplitude * py_sin(omega * t + phase, err);
}

double pc_step(double t, double time, double before, double after)
{
    return t >= time ? after : before;
}

double pc_pulse(double t, double low, double high, double period, double width, double start, py_error *err)
{
    double phase;
    if (t < start)
        return low;
    phase = py_fmod(t - start, period, err);
    return phase < width ? high : low;
}

double pc_table(double t, const double *times, const double *values, size_t n, int interpolation, py_error *err)
{
    size_t right = 0; /* bisect.bisect_right(times, t): how many times are <= t */
    size_t lo = 0, hi = n;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (t < times[mid])
            hi = mid;
        else
            lo = mid + 1;
    }
    right = lo;
    if (right == 0)
        return values[0];
    {
        size_t i = right - 1;
        if (interpolation == PC_HOLD || i == n - 1)
            return values[i];
        return values[i] + py_div((values[i + 1] - values[i]) * (t - times[i]), times[i + 1] - times[i], err);
    }
}

double pc_grid_time(double start, double t, double h, py_error *err)
{
    double end = t + h, k, snapped;
    if (!(h > 0.0))
        return end;
    k = py_round(py_div(end - start, h, err), err);
    snapped = start + k * h;
    return fabs(snapped - end) <= PC_GRID_EPS * h ? snapped : end;
}
