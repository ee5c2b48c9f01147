/* The version-neutral state machine and misuse checks of guard.h. */
#include "guard.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A step may start this far from where the last one ended: the rounding of t0 + k*h against
 * t_(k-1) + h (a few ulps of the times, t0 included, for k*h may exceed t_k when t0 < 0), and 1e-9 of
 * the step. (1e-6 of the step let a huge step start a whole second early: the misuse fuzzer found it.) */
#define PC_TIME_SLACK_STEP 1e-9
#define PC_TIME_SLACK_TIME (16.0 * DBL_EPSILON)

static const char *const CAUSALITY_NAMES[] = {"parameter", "input", "output", "local"};
static const char *const VARIABILITY_NAMES[] = {"fixed", "tunable", "discrete", "continuous"};

#define ME (PC_EVENT_MODE | PC_CONTINUOUS_TIME) /* the Model Exchange modes */
#define ANY_BUT_FATAL (PC_INSTANTIATED | PC_INITIALIZATION | PC_STEP_COMPLETE | PC_STEP_FAILED | PC_TERMINATED | \
                       PC_ERROR | ME)
enum { KEEP_TIMES, START_AT, RESTART, CLEAR, STEP, SET_TIME }; /* what a successful call does to the times */

#define ME3_GETTERS (PC_INITIALIZATION | ME | PC_TERMINATED | PC_ERROR) /* FMI 3.0: an error is Terminated */

/* Every call: the states that allow it (FMI 2.0's; allowed3: FMI 3.0's where they differ, 0: the same),
 * the state after it succeeds (0: it stays) and its effect on the times. */
static const struct {
    int allowed, next, effect, allowed3;
} CALLS[] = {
    [PC_CALL_SET_DEBUG_LOGGING] = {ANY_BUT_FATAL, 0, KEEP_TIMES, 0},
    [PC_CALL_SETUP] = {PC_INSTANTIATED, 0, START_AT, 0},
    [PC_CALL_ENTER_INIT] = {PC_INSTANTIATED, PC_INITIALIZATION, KEEP_TIMES, 0},
    [PC_CALL_ENTER_INIT_AT] = {PC_INSTANTIATED, PC_INITIALIZATION, START_AT, 0},
    [PC_CALL_EXIT_INIT] = {PC_INITIALIZATION, PC_STEP_COMPLETE, RESTART, 0},
    [PC_CALL_DO_STEP] = {PC_STEP_COMPLETE, PC_STEP_COMPLETE, STEP, 0},
    [PC_CALL_TERMINATE] = {PC_STEP_COMPLETE | PC_STEP_FAILED | ME, PC_TERMINATED, KEEP_TIMES, 0},
    [PC_CALL_RESET] = {ANY_BUT_FATAL, PC_INSTANTIATED, CLEAR, 0},  /* as after instantiation */
    [PC_CALL_GET] = {PC_INITIALIZATION | PC_STEP_COMPLETE | PC_STEP_FAILED | PC_TERMINATED | PC_ERROR | ME, 0,
                     KEEP_TIMES, 0},
    [PC_CALL_SET] = {PC_INSTANTIATED | PC_INITIALIZATION | PC_STEP_COMPLETE | ME, 0, KEEP_TIMES, 0},
    [PC_CALL_STATUS] = {PC_STEP_COMPLETE | PC_STEP_FAILED | PC_TERMINATED, 0, KEEP_TIMES, 0},
    /* Model Exchange (from PC_CALL_SET_TIME on): FMI 2.0 section 3.2.3 (the Reference FMUs' masks), and
     * FMI 3.0.2's sections 2.3 and 3.2 ("Allowed Function Calls" of each state) */
    [PC_CALL_SET_TIME] = {ME, 0, SET_TIME, PC_CONTINUOUS_TIME},
    [PC_CALL_SET_STATES] = {PC_CONTINUOUS_TIME, 0, KEEP_TIMES, 0},
    [PC_CALL_GET_STATES] = {PC_INITIALIZATION | ME | PC_TERMINATED, 0, KEEP_TIMES, ME3_GETTERS},
    [PC_CALL_GET_DERIVATIVES] = {ME | PC_TERMINATED, 0, KEEP_TIMES, ME3_GETTERS},
    [PC_CALL_GET_NOMINALS] = {PC_INSTANTIATED | ME | PC_TERMINATED, 0, KEEP_TIMES, ME3_GETTERS},
    [PC_CALL_ENTER_EVENT] = {ME, PC_EVENT_MODE, KEEP_TIMES, PC_CONTINUOUS_TIME},
    [PC_CALL_NEW_DISCRETE] = {PC_EVENT_MODE, 0, KEEP_TIMES, 0},
    [PC_CALL_ENTER_CONTINUOUS] = {PC_EVENT_MODE, PC_CONTINUOUS_TIME, KEEP_TIMES, 0},
    [PC_CALL_COMPLETED_STEP] = {PC_CONTINUOUS_TIME, 0, KEEP_TIMES, 0},
    [PC_CALL_NUMBER_OF] = {ANY_BUT_FATAL, 0, KEEP_TIMES, PC_INSTANTIATED | PC_EVENT_MODE},  /* FMI 3.0 only */
};

static const char *state_name(const pc_guard *g, int state)
{
    for (int i = 0; i < PC_N_STATES; i++)
        if (state == 1 << i)
            return g->dialect->state_names[i];
    return "unknown";
}

static void states_text(const pc_guard *g, int mask, char *buf, size_t size)
{
    buf[0] = '\0';
    for (int i = 0; i < PC_N_STATES; i++) {
        if (mask & (1 << i)) {
            size_t used = strlen(buf);
            snprintf(buf + used, size - used, "%s%s", used ? ", " : "", g->dialect->state_names[i]);
        }
    }
}

int pc_guard_init(pc_guard *g, const char *instance_name, const pc_dialect *dialect, void (*sink)(void),
                  void *environment, int logging_on, const pc_variable *variables, size_t n_variables)
{
    const char *name = instance_name ? instance_name : "";
    memset(g, 0, sizeof *g);
    g->name = malloc(strlen(name) + 1);
    if (!g->name)
        return -1;
    strcpy(g->name, name);
    g->magic = PC_GUARD_MAGIC;
    g->state = PC_INSTANTIATED;
    g->dialect = dialect;
    g->sink = sink;
    g->environment = environment;
    g->logging_on = logging_on != 0;
    g->variables = variables;
    g->n_variables = n_variables;
    return 0;
}

void pc_guard_release(pc_guard *g)
{
    g->magic = 0;
    free(g->name);
    g->name = NULL;
}

pc_guard *pc_guard_of(void *instance)
{
    pc_guard *g = (pc_guard *) instance;
    return g && g->magic == PC_GUARD_MAGIC ? g : NULL;
}

void pc_log(const pc_guard *g, pc_status status, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    pc_vlog(g, status, format, args);
    va_end(args);
}

void pc_vlog(const pc_guard *g, pc_status status, const char *format, va_list args)
{
    char message[1024];
    const char *category = status == PC_STATUS_OK ? "logAll" : status == PC_STATUS_WARNING ? "logStatusWarning"
        : status == PC_STATUS_DISCARD ? "logStatusDiscard" : status == PC_STATUS_ERROR ? "logStatusError"
        : "logStatusFatal";
    if (!g || !g->sink || (status < PC_STATUS_DISCARD && !g->logging_on))
        return;
    vsnprintf(message, sizeof message, format, args);
    g->dialect->emit(g, status, category, message);
}

const char *pc_repr(double x, char *buf, size_t size)
{
    if (isnan(x))
        return snprintf(buf, size, "nan"), buf;
    if (isinf(x))
        return snprintf(buf, size, x > 0 ? "inf" : "-inf"), buf;
    for (int digits = 1; digits <= 17; digits++) {
        snprintf(buf, size, "%.*g", digits, x);
        if (strtod(buf, NULL) == x)
            break;
    }
    if (!strpbrk(buf, ".en"))  /* 100 -> 100.0, as Python writes a float */
        strncat(buf, ".0", size - strlen(buf) - 1);
    return buf;
}

int pc_allowed(pc_guard *g, const char *function, int mask)
{
    char allowed[160];
    if (g->state & mask)
        return 1;
    states_text(g, mask, allowed, sizeof allowed);
    pc_log(g, PC_STATUS_ERROR, "%s: not allowed in state %s (only in %s)", function, state_name(g, g->state), allowed);
    if (g->state != PC_FATAL)
        g->state = PC_ERROR;
    return 0;
}

int pc_begin(pc_guard *g, const char *function, pc_call call)
{
    if (call >= PC_CALL_SET_TIME && !g->model_exchange)
        return pc_refuse(g, "%s: a Model Exchange function, and this is a co-simulation instance", function);
    return pc_allowed(g, function, g->dialect->fmi3_rules && CALLS[call].allowed3 ? CALLS[call].allowed3
                      : CALLS[call].allowed);
}

const char *pc_type_name(const pc_guard *g, pc_type type) { return g->dialect->type_names[type]; }

int pc_refuse(pc_guard *g, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    pc_vlog(g, PC_STATUS_ERROR, format, args);
    va_end(args);
    if (g->state != PC_FATAL)
        g->state = PC_ERROR;
    return 0;
}

int pc_set_debug_logging(pc_guard *g, const char *function, int on, size_t n_categories, const void *categories)
{
    if (!pc_begin(g, function, PC_CALL_SET_DEBUG_LOGGING))
        return 0;
    if (n_categories > 0 && !categories)  /* %llu: also in mingw's check of the format */
        return pc_refuse(g, "%s: nCategories = %llu but categories is NULL", function,
                         (unsigned long long) n_categories);
    g->logging_on = on != 0;
    return 1;
}

/* May variable v be set in the guard's state (FMI 2.0, sections 4.2.4 and 3.2.3)? In continuousTimeMode
 * only continuous inputs; in stepComplete and eventMode inputs and tunable parameters. FMI 3.0.2 adds the
 * continuous states in Event and Continuous-Time Mode (none of these FMUs' states has reinit). */
static int settable(const pc_guard *g, const pc_variable *v)
{
    if (v->state && g->dialect->fmi3_rules && (g->state & ME))
        return 1;
    if (g->state == PC_CONTINUOUS_TIME)
        return v->causality == PC_INPUT && v->variability == PC_CONTINUOUS;
    if (v->causality == PC_INPUT)
        return 1;
    if (v->causality != PC_PARAMETER)
        return 0;
    return (g->state != PC_STEP_COMPLETE && g->state != PC_EVENT_MODE) || v->variability == PC_TUNABLE;
}

/* Why value i of a set is not acceptable (one message), or 1. */
static int check_value(pc_guard *g, const char *function, const pc_variable *v, pc_type type, const void *values,
                       size_t i)
{
    char text[40];
    if (type == PC_REAL && !isfinite(((const double *) values)[i]))
        return pc_refuse(g, "%s: '%s' = %s: only finite values are allowed", function, v->name,
                         pc_repr(((const double *) values)[i], text, sizeof text));
    if (type == PC_BOOLEAN) {
        int b = g->dialect->boolean_size == 1 ? ((const unsigned char *) values)[i] : ((const int *) values)[i];
        if (b != 0 && b != 1)
            return pc_refuse(g, "%s: '%s' = %d: a Boolean is 0 or 1", function, v->name, b);
    }
    if (type == PC_STRING && !((const char *const *) values)[i])
        return pc_refuse(g, "%s: '%s' = NULL: a String is not NULL", function, v->name);
    return 1;
}

int pc_check_access(pc_guard *g, const char *function, pc_type type, int set, const pc_vr vr[], size_t nvr,
                    const void *values)
{
    const int time_vr = g->dialect->time_vr;
    if (!pc_begin(g, function, set ? PC_CALL_SET : PC_CALL_GET))
        return 0;
    if (nvr > 0 && (!vr || !values))
        return pc_refuse(g, "%s: nvr = %lu but the %s array is NULL", function, (unsigned long) nvr, vr ? "value" : "vr");
    for (size_t i = 0; i < nvr; i++) {
        const pc_variable *v = vr[i] < g->n_variables ? &g->variables[vr[i]] : NULL;
        if (!v && time_vr && vr[i] == g->n_variables)
            return pc_refuse(g, "%s: value reference %u is Float64 'time', not %s", function, vr[i],
                             pc_type_name(g, type));
        if (!v)  /* FMI 3.0: 0..n_variables - 1, and time */
            return pc_refuse(g, "%s: unknown value reference %u (this FMU has 0..%lu)", function, vr[i],
                             (unsigned long) g->n_variables - (time_vr ? 0 : 1));
        if (v->type != type)
            return pc_refuse(g, "%s: value reference %u is %s '%s', not %s", function, vr[i],
                             pc_type_name(g, v->type), v->name, pc_type_name(g, type));
        if (set && !settable(g, v))
            return pc_refuse(g, "%s: '%s' is a %s %s and cannot be set in state %s", function, v->name,
                             VARIABILITY_NAMES[v->variability], CAUSALITY_NAMES[v->causality], state_name(g, g->state));
        if (set && !check_value(g, function, v, type, values, i))
            return 0;
    }
    return 1;
}

/* pc_begin, then the time argument (named `argument` in the message) must be finite; it becomes pending. */
static int begin_with_time(pc_guard *g, const char *function, pc_call call, const char *argument, double t)
{
    char text[40];
    if (!pc_begin(g, function, call))
        return 0;
    if (!isfinite(t))
        return pc_refuse(g, "%s: %s = %s: it must be finite", function, argument, pc_repr(t, text, sizeof text));
    g->pending_time = t;
    return 1;
}

int pc_begin_at(pc_guard *g, const char *function, pc_call call, double start_time)
{
    return begin_with_time(g, function, call, "startTime", start_time);
}

int pc_begin_time(pc_guard *g, const char *function, double t)
{
    return begin_with_time(g, function, PC_CALL_SET_TIME, "time", t);
}

int pc_begin_step(pc_guard *g, double t, double h)
{
    char a[40], b[40];
    double slack;
    const char *function = g->dialect->do_step;
    if (!pc_begin(g, function, PC_CALL_DO_STEP))
        return 0;
    if (!(h > 0.0) || !isfinite(h))
        return pc_refuse(g, "%s: communicationStepSize = %s: it must be finite and > 0", function, pc_repr(h, a, sizeof a));
    if (!isfinite(t) || !isfinite(t + h))
        return pc_refuse(g, "%s: currentCommunicationPoint = %s: it must be finite", function, pc_repr(t, a, sizeof a));
    slack = PC_TIME_SLACK_STEP * h + PC_TIME_SLACK_TIME * (fabs(g->next_time) + fabs(g->start_time));
    if (!(fabs(t - g->next_time) <= slack))  /* also refuses when next_time is not finite */
        return pc_refuse(g, "%s: currentCommunicationPoint = %s, but the last step ended at %s "
                         "(a step starts where the last one ended)", function, pc_repr(t, a, sizeof a),
                         pc_repr(g->next_time, b, sizeof b));
    g->pending_time = t + h;
    return 1;
}

pc_status pc_end(pc_guard *g, pc_call call, pc_status status)
{
    if (status <= PC_STATUS_WARNING) {
        if (CALLS[call].next)
            g->state = call == PC_CALL_EXIT_INIT && g->model_exchange ? PC_EVENT_MODE : CALLS[call].next;
        switch (CALLS[call].effect) {
        case START_AT:
            g->start_time = g->next_time = g->pending_time;
            break;
        case RESTART:
            g->next_time = g->start_time;
            break;
        case CLEAR:
            g->start_time = g->next_time = 0.0;
            g->terminate_requested = 0;
            break;
        case STEP:
        case SET_TIME:
            g->next_time = g->pending_time;
            break;
        }
    } else if (status == PC_STATUS_DISCARD && call == PC_CALL_DO_STEP) {
        g->state = PC_STEP_FAILED;
    } else if (status == PC_STATUS_ERROR && g->state != PC_FATAL) {
        g->state = PC_ERROR;
    } else if (status == PC_STATUS_FATAL) {
        g->state = PC_FATAL;
    }
    return status;
}

void pc_restore(pc_guard *g, const pc_guard *saved)
{
    g->state = saved->state;
    g->start_time = saved->start_time, g->next_time = saved->next_time;
    g->terminate_requested = saved->terminate_requested;
}

pc_status pc_unsupported(void *instance, const char *function, const char *why)
{
    pc_guard *g = pc_guard_of(instance);
    if (g)
        pc_log(g, PC_STATUS_ERROR, "%s: %s", function, why);
    return PC_STATUS_ERROR;
}
