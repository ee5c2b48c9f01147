/* The FMI 2.0 state machine and misuse checks of fmi2_guard.h. */
#include "fmi2_guard.h"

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

static const char *const STATE_NAMES[] = {"instantiated", "initializationMode", "stepComplete", "stepFailed",
                                          "terminated", "error", "fatal"};
static const char *const STATE_NAMES_3[] = {"Instantiated", "InitializationMode", "StepMode", "StepDiscarded",
                                            "Terminated", "error", "fatal"};
static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean", "String"};
static const char *const TYPE_NAMES_3[] = {"Float64", "Int32", "Boolean", "String"};
static const char *const CAUSALITY_NAMES[] = {"parameter", "input", "output", "local"};
static const char *const VARIABILITY_NAMES[] = {"fixed", "tunable", "discrete", "continuous"};

#define STATE_NAME(g, i) ((g)->fmi_version == 3 ? STATE_NAMES_3 : STATE_NAMES)[i]
#define TYPE_NAME(g, t) ((g)->fmi_version == 3 ? TYPE_NAMES_3 : TYPE_NAMES)[t]

static const char *state_name(const pc_guard *g, int state)
{
    for (int i = 0; i < 7; i++)
        if (state == 1 << i)
            return STATE_NAME(g, i);
    return "unknown";
}

static void states_text(const pc_guard *g, int mask, char *buf, size_t size)
{
    buf[0] = '\0';
    for (int i = 0; i < 7; i++) {
        if (mask & (1 << i)) {
            size_t used = strlen(buf);
            snprintf(buf + used, size - used, "%s%s", used ? ", " : "", STATE_NAME(g, i));
        }
    }
}

int pc_guard_init(pc_guard *g, fmi2String instance_name, const fmi2CallbackFunctions *functions,
                  fmi2Boolean logging_on, const pc_variable *variables, size_t n_variables)
{
    const char *name = instance_name ? instance_name : "";
    memset(g, 0, sizeof *g);
    g->name = malloc(strlen(name) + 1);
    if (!g->name)
        return -1;
    strcpy(g->name, name);
    g->magic = PC_GUARD_MAGIC;
    g->state = PC_INSTANTIATED;
    g->logger = functions ? functions->logger : NULL;
    g->environment = functions ? functions->componentEnvironment : NULL;
    g->logging_on = logging_on != fmi2False;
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

pc_guard *pc_guard_of(fmi2Component c)
{
    pc_guard *g = (pc_guard *) c;
    return g && g->magic == PC_GUARD_MAGIC ? g : NULL;
}

void pc_log(const pc_guard *g, fmi2Status status, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    pc_vlog(g, status, format, args);
    va_end(args);
}

void pc_vlog(const pc_guard *g, fmi2Status status, const char *format, va_list args)
{
    char message[1024];
    const char *category = status == fmi2OK ? "logAll" : status == fmi2Warning ? "logStatusWarning"
        : status == fmi2Discard ? "logStatusDiscard" : status == fmi2Error ? "logStatusError" : "logStatusFatal";
    if (!g || !(g->logger || g->emit) || (status < fmi2Discard && !g->logging_on))
        return;
    vsnprintf(message, sizeof message, format, args);
    if (g->emit) {  /* FMI 3.0: the message is plain text */
        g->emit(g, status, category, message);
        return;
    }
    for (char *p = message; *p; p++)
        if (*p == '%')  /* the host's logger takes a format: the text carries no directives */
            *p = '_';
    g->logger(g->environment, g->name, status, category, message);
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
    pc_log(g, fmi2Error, "%s: not allowed in state %s (only in %s)", function, state_name(g, g->state), allowed);
    if (g->state != PC_FATAL)
        g->state = PC_ERROR;
    return 0;
}

const char *pc_type_name(const pc_guard *g, pc_type type) { return TYPE_NAME(g, type); }

int pc_refuse(pc_guard *g, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    pc_vlog(g, fmi2Error, format, args);
    va_end(args);
    if (g->state != PC_FATAL)
        g->state = PC_ERROR;
    return 0;
}

/* May variable v be set in the guard's state (FMI 2.0, section 4.2.4)? */
static int settable(const pc_guard *g, const pc_variable *v)
{
    if (v->causality == PC_INPUT)
        return 1;
    if (v->causality != PC_PARAMETER)
        return 0;
    return g->state != PC_STEP_COMPLETE || v->variability == PC_TUNABLE;
}

int pc_check_access(pc_guard *g, const char *function, pc_type type, int set, const fmi2ValueReference vr[],
                    size_t nvr, const void *values)
{
    char text[40];
    if (!pc_allowed(g, function, set ? PC_MASK_SET : PC_MASK_GET))
        return 0;
    if (nvr > 0 && (!vr || !values))
        return pc_refuse(g, "%s: nvr = %lu but the %s array is NULL", function, (unsigned long) nvr, vr ? "value" : "vr");
    for (size_t i = 0; i < nvr; i++) {
        const pc_variable *v = vr[i] < g->n_variables ? &g->variables[vr[i]] : NULL;
        if (!v && g->fmi_version == 3 && vr[i] == g->n_variables)
            return pc_refuse(g, "%s: value reference %u is Float64 'time', not %s", function, vr[i], TYPE_NAME(g, type));
        if (!v)
            return pc_refuse(g, "%s: unknown value reference %u (this FMU has 0..%lu)", function, vr[i],
                          (unsigned long) g->n_variables - (g->fmi_version == 3 ? 0 : 1));  /* 3.0: + time */
        if (v->type != type)
            return pc_refuse(g, "%s: value reference %u is %s '%s', not %s", function, vr[i], TYPE_NAME(g, v->type),
                          v->name, TYPE_NAME(g, type));
        if (set && !settable(g, v))
            return pc_refuse(g, "%s: '%s' is a %s %s and cannot be set in state %s", function, v->name,
                          VARIABILITY_NAMES[v->variability], CAUSALITY_NAMES[v->causality], state_name(g, g->state));
        if (set && type == PC_REAL && !isfinite(((const fmi2Real *) values)[i]))
            return pc_refuse(g, "%s: '%s' = %s: only finite values are allowed", function, v->name,
                          pc_repr(((const fmi2Real *) values)[i], text, sizeof text));
        if (set && type == PC_BOOLEAN && g->fmi_version == 3 && ((const unsigned char *) values)[i] > 1)
            return pc_refuse(g, "%s: '%s' = %d: a Boolean is 0 or 1", function, v->name, ((const unsigned char *) values)[i]);
        if (set && type == PC_BOOLEAN && g->fmi_version != 3 && ((const fmi2Boolean *) values)[i] != fmi2True
            && ((const fmi2Boolean *) values)[i] != fmi2False)
            return pc_refuse(g, "%s: '%s' = %d: a Boolean is 0 or 1", function, v->name, ((const fmi2Boolean *) values)[i]);
        if (set && type == PC_STRING && !((const fmi2String *) values)[i])
            return pc_refuse(g, "%s: '%s' = NULL: a String is not NULL", function, v->name);
    }
    return 1;
}

int pc_check_start(pc_guard *g, const char *function, double start_time)
{
    char text[40];
    if (isfinite(start_time))
        return 1;
    return pc_refuse(g, "%s: startTime = %s: it must be finite", function, pc_repr(start_time, text, sizeof text));
}

int pc_check_step(pc_guard *g, fmi2Real t, fmi2Real h)
{
    char a[40], b[40];
    double slack;
    const char *function = PC_FN(g, "fmi2DoStep", "fmi3DoStep");
    if (!pc_allowed(g, function, PC_MASK_fmi2DoStep))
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
    return 1;
}

fmi2Status pc_result(pc_guard *g, fmi2Status status)
{
    if (status == fmi2Error && g->state != PC_FATAL)
        g->state = PC_ERROR;
    else if (status == fmi2Fatal)
        g->state = PC_FATAL;
    return status;
}

void pc_after_step(pc_guard *g, fmi2Real t, fmi2Real h, fmi2Status status)
{
    if (status <= fmi2Warning) {
        g->state = PC_STEP_COMPLETE;
        g->next_time = t + h;
    } else if (status == fmi2Discard) {
        g->state = PC_STEP_FAILED;
    } else {
        pc_result(g, status);
    }
}

fmi2Status pc_status_query(pc_guard *g, const char *function, fmi2StatusKind kind, pc_type type, void *value)
{
    if (!pc_allowed(g, function, PC_MASK_STATUS))
        return fmi2Error;
    if (!value)
        return pc_refuse(g, "%s: the value pointer is NULL", function), fmi2Error;
    if (kind == fmi2Terminated && type == PC_BOOLEAN) {
        *(fmi2Boolean *) value = g->terminate_requested ? fmi2True : fmi2False;
        return fmi2OK;
    }
    if (kind == fmi2LastSuccessfulTime && type == PC_REAL) {
        *(fmi2Real *) value = g->next_time;
        return fmi2OK;
    }
    pc_log(g, fmi2Discard, "%s: status kind %d is not available (fmi2DoStep never returns fmi2Pending; "
           "fmi2GetBooleanStatus answers fmi2Terminated, fmi2GetRealStatus fmi2LastSuccessfulTime)", function, (int) kind);
    return fmi2Discard;
}

fmi2Status pc_unsupported(fmi2Component c, const char *function, const char *why)
{
    pc_guard *g = pc_guard_of(c);
    if (g)
        pc_log(g, fmi2Error, "%s: %s", function, why);
    return fmi2Error;
}
