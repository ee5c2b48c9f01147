/* SignalSource, the native model: fmu_src/signal_source.py's class in C, with the formulas of
 * signal_math.c. The same timing contract (its docstring): y after fmi2DoStep(t, h) is f(t + h),
 * t + h snapped to the grid start + k*h; after initialisation f(start time).
 *
 * Model Exchange (no continuous states, no event indicators): y = f(t) at the time the host set, and
 * every instant where f jumps or has a kink is a time event the host steps onto (nextEventTime): the
 * step time, the pulse's edges start + k*period and start + k*period + width, each table time (hold and
 * linear). Between events, at the next event's time itself, y is f's left limit: y changes at the
 * event, as Modelica's semantics has it. Parameters that fail the checks refuse initialisation. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "signal_math.h"

/* The table's times and values are read as arrays from t1 and y1 on. */
typedef char pc_table_vrs_contiguous[(PC_VR_t16 == PC_VR_t1 + 15 && PC_VR_y16 == PC_VR_y1 + 15) ? 1 : -1];

typedef struct {
    double start; /* fmi2SetupExperiment's start time */
    double now;   /* Model Exchange: the current time */
    double next;  /* Model Exchange: the next time event (the next discontinuity or kink), when next_defined */
    int next_defined;
} source;

/* signal_source.check: why the parameters are unusable (the Python message), or NULL. */
static const char *check(const double *x, char *buf, size_t size)
{
    char a[40], b[40];
    int kind = (int) x[PC_VR_kind], points = (int) x[PC_VR_points];
    if (kind < PC_KIND_CONSTANT || kind > PC_KIND_TABLE)
        return snprintf(buf, size, "ValueError: kind must be one of [0, 1, 2, 3, 4] (constant, sine, step, pulse, "
                        "table), got %d", kind), buf;
    if (kind == PC_KIND_PULSE && !(x[PC_VR_period] > 0.0))
        return snprintf(buf, size, "ValueError: period must be > 0, got %s", pc_repr(x[PC_VR_period], a, sizeof a)), buf;
    if (kind == PC_KIND_PULSE && !(0.0 < x[PC_VR_width] && x[PC_VR_width] <= x[PC_VR_period]))
        return snprintf(buf, size, "ValueError: width must be in (0, period = %s], got %s",
                        pc_repr(x[PC_VR_period], a, sizeof a), pc_repr(x[PC_VR_width], b, sizeof b)), buf;
    if (kind != PC_KIND_TABLE)
        return NULL;
    if (!(1 <= points && points <= PC_TABLE_POINTS))
        return snprintf(buf, size, "ValueError: points must be 1..%d, got %d", PC_TABLE_POINTS, points), buf;
    if (x[PC_VR_interpolation] != PC_HOLD && x[PC_VR_interpolation] != PC_LINEAR)
        return snprintf(buf, size, "ValueError: interpolation must be 0 (hold) or 1 (linear), got %d",
                        (int) x[PC_VR_interpolation]), buf;
    for (int i = 1; i < points; i++) {
        if (!(x[PC_VR_t1 + i] > x[PC_VR_t1 + i - 1])) {
            size_t used = (size_t) snprintf(buf, size, "ValueError: table times t1..t%d must increase strictly, got [", points);
            for (int j = 0; j < points && used < size; j++)
                used += (size_t) snprintf(buf + used, size - used, "%s%s", j ? ", " : "", pc_repr(x[PC_VR_t1 + j], a, sizeof a));
            if (used < size)
                snprintf(buf + used, size - used, "]");
            return buf;
        }
    }
    return NULL;
}

/* signal_source.SignalSource.evaluate: the signal at t (checked first), or NULL with *why set. */
static int evaluate(const pc_instance *m, double t, double *y, char *why, size_t size)
{
    const double *x = m->value;
    double times[PC_TABLE_POINTS], values[PC_TABLE_POINTS];
    py_error err = PY_OK;
    if (check(x, why, size))
        return 0;
    switch ((int) x[PC_VR_kind]) {
    case PC_KIND_CONSTANT: *y = x[PC_VR_value]; break;
    case PC_KIND_SINE: *y = pc_sine(t, x[PC_VR_amplitude], x[PC_VR_omega], x[PC_VR_phase], x[PC_VR_offset], &err); break;
    case PC_KIND_STEP: *y = pc_step(t, x[PC_VR_step_time], x[PC_VR_before], x[PC_VR_after]); break;
    case PC_KIND_PULSE:
        *y = pc_pulse(t, x[PC_VR_low], x[PC_VR_high], x[PC_VR_period], x[PC_VR_width], x[PC_VR_start], &err);
        break;
    default:
        for (int i = 0; i < (int) x[PC_VR_points]; i++)
            times[i] = x[PC_VR_t1 + i], values[i] = x[PC_VR_y1 + i];
        *y = pc_table(t, times, values, (size_t) x[PC_VR_points], (int) x[PC_VR_interpolation], &err);
    }
    if (err != PY_OK)
        snprintf(why, size, "%s", py_error_text(err));
    return err == PY_OK;
}

void *pc_model_new(void) { return calloc(1, sizeof(source)); }
void pc_model_free(void *model) { free(model); }
void pc_model_reset(pc_instance *m)
{
    source *s = m->model;
    s->start = s->now = s->next = 0.0;
    s->next_defined = 0;
}
void pc_model_setup(pc_instance *m, double start_time) { ((source *) m->model)->start = start_time; }

static void next_event(pc_instance *m);

pc_status pc_model_exit_initialization(pc_instance *m)
{
    char why[512];
    double y;
    source *s = m->model;
    if (m->guard.model_exchange) {
        s->now = s->start;
        if (!evaluate(m, s->now, &y, why, sizeof why)) {
            pc_log(&m->guard, PC_STATUS_ERROR, "fmi2ExitInitializationMode: %s", why);
            return PC_STATUS_ERROR;
        }
        m->value[PC_VR_y] = y;
        next_event(m);
        return PC_STATUS_OK;
    }
    if (evaluate(m, ((source *) m->model)->start, &y, why, sizeof why))
        m->value[PC_VR_y] = y;
    else
        pc_log(&m->guard, PC_STATUS_WARNING, "%s (the first do_step fails)", why);
    return PC_STATUS_OK;
}

pc_status pc_model_do_step(pc_instance *m, double t, double h)
{
    char why[512];
    double y;
    py_error err = PY_OK;
    double at = pc_grid_time(((source *) m->model)->start, t, h, &err);
    if (err != PY_OK)
        return pc_fail_step(m, "%s", py_error_text(err));
    if (!evaluate(m, at, &y, why, sizeof why))
        return pc_fail_step(m, "%s", why);
    m->value[PC_VR_y] = y;
    return PC_STATUS_OK;
}

pc_status pc_model_get_real(pc_instance *m, pc_vr vr, double *value)
{
    char why[512];
    const source *s = m->model;
    double t = s->now;
    if (!m->guard.model_exchange || vr != PC_VR_y || m->guard.state == PC_INITIALIZATION) {
        *value = m->value[vr];
        return PC_STATUS_OK;
    }
    if (m->guard.state == PC_CONTINUOUS_TIME && s->next_defined && t >= s->next)
        t = nextafter(s->next, -INFINITY);  /* the left limit: y changes at the event */
    if (evaluate(m, t, value, why, sizeof why))
        return PC_STATUS_OK;
    pc_log(&m->guard, PC_STATUS_ERROR, "y at t = %g: %s", t, why);
    return PC_STATUS_ERROR;
}

/* ---- Model Exchange */

/* The first of start + k*period and start + k*period + width (k = 0, 1, ...) after t. */
static double next_edge(double t, double period, double width, double start)
{
    double k;
    if (t < start)
        return start;
    k = floor((t - start) / period);
    for (int i = 0; i < 4; i++, k += 1.0) {  /* a rounded k may be one low or high */
        double rise = start + k * period, fall = rise + width;
        if (rise > t)
            return rise;
        if (fall > t)
            return fall;
    }
    return start + (k + 1.0) * period;
}

/* The next time event after the current time, if any (s->next, s->next_defined). */
static void next_event(pc_instance *m)
{
    source *s = m->model;
    const double *x = m->value;
    double t = s->now, next = INFINITY;
    switch ((int) x[PC_VR_kind]) {
    case PC_KIND_STEP:
        next = x[PC_VR_step_time] > t ? x[PC_VR_step_time] : INFINITY;
        break;
    case PC_KIND_PULSE:
        next = next_edge(t, x[PC_VR_period], x[PC_VR_width], x[PC_VR_start]);
        break;
    case PC_KIND_TABLE:
        for (int i = 0; i < (int) x[PC_VR_points] && next == INFINITY; i++)
            if (x[PC_VR_t1 + i] > t)
                next = x[PC_VR_t1 + i];
        break;
    }
    s->next_defined = isfinite(next) && next > t;
    s->next = s->next_defined ? next : 0.0;
}

#if PC_MODEL_EXCHANGE
void pc_model_set_time(pc_instance *m, double t) { ((source *) m->model)->now = t; }

pc_status pc_model_event_update(pc_instance *m, pc_event_info *info)
{
    const source *s = m->model;
    next_event(m);
    info->next_time_defined = s->next_defined;
    info->next_time = s->next;
    return PC_STATUS_OK;
}

#endif

/* The FMU state: the start time of the grid (the signal is a function of time and the parameters). */
void pc_model_save(const void *model, pc_writer *w) { pc_put_double(w, ((const source *) model)->start); }

int pc_model_restore(void *model, pc_reader *r)
{
    ((source *) model)->start = pc_get_double(r);
    return r->bad ? -1 : 0;
}
