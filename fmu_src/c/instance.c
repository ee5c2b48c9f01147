/* The version-neutral instance core of the native FMUs (model.h): what every front end (fmi2_wrapper.c,
 * fmi3_wrapper.c, for co-simulation and Model Exchange) does with an instance the same way: its making,
 * its start values, each lifecycle call's model part, get/set, its end, and a failed step's report. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_state.h"
#include "model.h"

pc_instance *pc_instance_new(const char *instance_name, const pc_dialect *dialect, void (*sink)(void),
                             void *environment, int logging_on, int model_exchange)
{
    pc_instance *m = calloc(1, sizeof *m);
    if (m && pc_guard_init(&m->guard, instance_name, dialect, sink, environment, logging_on, pc_variables,
                           PC_N_VARIABLES) != 0) {
        free(m);
        return NULL;
    }
    if (m)
        m->guard.model_exchange = model_exchange != 0;
    return m;
}

/* The start values and the model's reset (at instantiation and reset). */
static void start(pc_instance *m)
{
    for (size_t i = 0; i < PC_N_VARIABLES; i++)
        m->value[i] = pc_variables[i].start;
    pc_model_reset(m);
}

pc_instance *pc_instance_finish(pc_instance *m, const char *function, const char *problem)
{
    if (!problem && !(m->model = pc_model_new()))
        problem = "out of memory";
    if (problem) {
        pc_log(&m->guard, PC_STATUS_ERROR, "%s: %s", function, problem);
        pc_guard_release(&m->guard);
        free(m);
        return NULL;
    }
    start(m);
    return m;
}

void pc_instance_free(void *instance)
{
    pc_guard *g = pc_guard_of(instance);
    if (!g)
        return;
    pc_state_free_all(g);
    pc_model_free(((pc_instance *) g)->model);
    pc_guard_release(g);
    free(g);
}

pc_status pc_instance_run(pc_guard *g, pc_call call)
{
    pc_instance *m = (pc_instance *) g;
    pc_status status = PC_STATUS_OK;
    if (call == PC_CALL_SETUP || call == PC_CALL_ENTER_INIT_AT)
        pc_model_setup(m, g->pending_time);
    else if (call == PC_CALL_EXIT_INIT)
        status = pc_model_exit_initialization(m);
    else if (call == PC_CALL_RESET)
        start(m);
    return pc_end(g, call, status);
}

pc_status pc_instance_step(pc_guard *g, double t, double h)
{
    return pc_end(g, PC_CALL_DO_STEP, pc_model_do_step((pc_instance *) g, t, h));
}

/* Element i of an array of the type's C values, as the double it is kept in, and back. */
static double read_value(const pc_guard *g, pc_type type, const void *values, size_t i)
{
    if (type == PC_REAL)
        return ((const double *) values)[i];
    if (type == PC_BOOLEAN && g->dialect->boolean_size == 1)
        return ((const unsigned char *) values)[i];
    return ((const int32_t *) values)[i];  /* Integer and FMI 2.0's int Boolean */
}

static void write_value(const pc_guard *g, pc_type type, void *values, size_t i, double x)
{
    if (type == PC_BOOLEAN && g->dialect->boolean_size == 1)
        ((unsigned char *) values)[i] = x != 0.0;
    else if (type == PC_BOOLEAN)
        ((int32_t *) values)[i] = x != 0.0;
    else
        ((int32_t *) values)[i] = (int32_t) x;
}

/* A continuous state that an FMI 3.0 host set by its value reference (the guard allows it in Event and
 * Continuous-Time Mode): the model's state vector takes the new value. */
static void set_state(pc_instance *m, pc_vr vr)
{
#if PC_MODEL_EXCHANGE && PC_NX > 0
    double x[PC_NX];
    pc_model_get_states(m, x);
    x[pc_variables[vr].state - 1] = m->value[vr];
    pc_model_set_states(m, x);
#endif
    (void) m, (void) vr;
}

pc_status pc_instance_access(pc_guard *g, const char *function, pc_type type, int set, const pc_vr vr[], size_t nvr,
                             void *values)
{
    pc_instance *m = (pc_instance *) g;
    if (!pc_check_access(g, function, type, set, vr, nvr, values))
        return PC_STATUS_ERROR;
    if (type == PC_STRING)  /* no String variables: only nvr = 0 gets here */
        return PC_STATUS_OK;
    for (size_t i = 0; i < nvr; i++) {
        if (set) {
            m->value[vr[i]] = read_value(g, type, values, i);
            if (pc_variables[vr[i]].state && g->model_exchange)
                set_state(m, vr[i]);
        } else if (type != PC_REAL)
            write_value(g, type, values, i, m->value[vr[i]]);
        else if (pc_model_get_real(m, vr[i], &((double *) values)[i]) != PC_STATUS_OK)
            return pc_end(g, PC_CALL_GET, PC_STATUS_ERROR);
    }
    return PC_STATUS_OK;
}

pc_status pc_fail_step(pc_instance *m, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    pc_vlog(&m->guard, PC_STATUS_ERROR, format, args);
    va_end(args);
    return PC_STATUS_DISCARD;
}

/* ---- Model Exchange */

static const struct {
    pc_call call;
    size_t length; /* what n must be */
} VECTORS[] = {
    [PC_X_SET_STATES] = {PC_CALL_SET_STATES, PC_NX}, [PC_X_STATES] = {PC_CALL_GET_STATES, PC_NX},
    [PC_X_DERIVATIVES] = {PC_CALL_GET_DERIVATIVES, PC_NX}, [PC_X_EVENT_INDICATORS] = {PC_CALL_GET_STATES, PC_NZ},
    [PC_X_NOMINALS] = {PC_CALL_GET_NOMINALS, PC_NX},
};

/* The model's part of a vector call whose arguments were checked. */
static pc_status vector(pc_instance *m, pc_vector which, double x[])
{
#if PC_MODEL_EXCHANGE && PC_NX > 0
    if (which == PC_X_SET_STATES)
        return pc_model_set_states(m, x), PC_STATUS_OK;
    if (which == PC_X_STATES)
        return pc_model_get_states(m, x), PC_STATUS_OK;
    if (which == PC_X_DERIVATIVES)
        return pc_model_derivatives(m, x);
    if (which == PC_X_NOMINALS) {
        for (size_t i = 0; i < PC_NX; i++)
            x[i] = 1.0;  /* no nominal attribute: 1 */
        return PC_STATUS_OK;
    }
#endif
#if PC_MODEL_EXCHANGE && PC_NZ > 0
    if (which == PC_X_EVENT_INDICATORS)
        return pc_model_event_indicators(m, x);
#endif
    (void) m, (void) which, (void) x;
    return PC_STATUS_OK;  /* an empty vector */
}

pc_status pc_instance_vector(pc_guard *g, const char *function, pc_vector which, double x[], size_t n)
{
    char text[40];
    size_t length = VECTORS[which].length;
    if (!pc_begin(g, function, VECTORS[which].call))
        return PC_STATUS_ERROR;
    if (n != length)
        return pc_refuse(g, "%s: n = %llu, but this FMU has %llu", function, (unsigned long long) n,
                         (unsigned long long) length), PC_STATUS_ERROR;
    if (n > 0 && !x)
        return pc_refuse(g, "%s: n = %llu but the array is NULL", function, (unsigned long long) n), PC_STATUS_ERROR;
    for (size_t i = 0; which == PC_X_SET_STATES && i < n; i++)
        if (!isfinite(x[i]))
            return pc_refuse(g, "%s: x[%llu] = %s: only finite values are allowed", function, (unsigned long long) i,
                             pc_repr(x[i], text, sizeof text)), PC_STATUS_ERROR;
    return pc_end(g, VECTORS[which].call, vector((pc_instance *) g, which, x));
}

pc_status pc_instance_set_time(pc_guard *g, double t)
{
#if PC_MODEL_EXCHANGE
    pc_model_set_time((pc_instance *) g, t);
#endif
    (void) t;
    return pc_end(g, PC_CALL_SET_TIME, PC_STATUS_OK);
}

pc_status pc_instance_event_update(pc_guard *g, const char *function, pc_event_info *info)
{
    pc_status status = PC_STATUS_OK;
    if (!pc_begin(g, function, PC_CALL_NEW_DISCRETE))
        return PC_STATUS_ERROR;
    if (!info)
        return pc_refuse(g, "%s: the event info pointer is NULL", function), PC_STATUS_ERROR;
    memset(info, 0, sizeof *info);
#if PC_MODEL_EXCHANGE
    status = pc_model_event_update((pc_instance *) g, info);
#endif
    g->terminate_requested = g->terminate_requested || info->terminate;
    return pc_end(g, PC_CALL_NEW_DISCRETE, status);
}

pc_status pc_instance_completed_step(pc_guard *g, const char *function, int *enter_event_mode, int *terminate)
{
    if (!pc_begin(g, function, PC_CALL_COMPLETED_STEP))
        return PC_STATUS_ERROR;
    if (!enter_event_mode || !terminate)
        return pc_refuse(g, "%s: the %s pointer is NULL", function, enter_event_mode ? "terminateSimulation"
                         : "enterEventMode"), PC_STATUS_ERROR;
    *enter_event_mode = 0;  /* no step events: the states alone decide nothing between events */
    *terminate = 0;
    return pc_end(g, PC_CALL_COMPLETED_STEP, PC_STATUS_OK);
}
