/* The FMI 2.0 co-simulation state machine and the misuse checks, once, for every pneucosim FMU binary:
 * the native FMUs' wrapper (fmi2_wrapper.c) and the pythonfmu FMUs' loaders (pneucosim/fmi/loader/)
 * both put a pc_guard at the start of their instance and run each call through it first.
 *
 * Lifecycle (FMI 2.0, section 4.2.4, without the asynchronous stepInProgress/stepCanceled states):
 *
 *   fmi2Instantiate -> instantiated
 *   fmi2SetupExperiment, fmi2Set* (parameters, inputs)              instantiated
 *   fmi2EnterInitializationMode -> initializationMode
 *   fmi2Set* (parameters, inputs), fmi2Get*                          initializationMode
 *   fmi2ExitInitializationMode -> stepComplete
 *   fmi2DoStep: OK/Warning -> stepComplete, Discard -> stepFailed, Error -> error, Fatal -> fatal
 *   fmi2Set* (inputs, tunable parameters), fmi2Get*                  stepComplete
 *   fmi2Get*, fmi2Get*Status                                        stepFailed
 *   fmi2Terminate (stepComplete, stepFailed) -> terminated
 *   fmi2Reset (any state but fatal) -> instantiated
 *   fmi2FreeInstance (any state)
 *
 * A call that breaks these rules returns fmi2Error after one message through the host's logger
 * that names the function (status fmi2Error, category logStatusError): a call in a state that does
 * not allow it (the instance then enters the error state, as FMI 2.0 says of fmi2Error), an unknown
 * value reference or one of another type, a variable that may not be set in this state, a NULL
 * array with nvr > 0, a Real value that is not finite, a Boolean other than 0 or 1, and a step that
 * is zero, negative or not finite or that does not start where the last one ended. A NULL or
 * foreign fmi2Component gets fmi2Error without a message: it carries no logger.
 *
 * The FMI 3.0 wrapper (fmi3_wrapper.c) runs its calls through the same guard with fmi_version = 3:
 * the co-simulation states map one to one (stepComplete is FMI 3.0's Step Mode, stepFailed its Step
 * Discarded state after an fmi3DoStep that returned fmi3Discard), the statuses have the same values,
 * and the messages use FMI 3.0's names (fmi3DoStep, Float64, StepMode); the log goes through the
 * wrapper's emit function, since FMI 3.0's logMessage callback has another signature.
 */
#ifndef PC_FMI2_GUARD_H
#define PC_FMI2_GUARD_H

#include <stdarg.h>
#include <stddef.h>

#include "fmi2Functions.h"

#define PC_GUARD_MAGIC 0x706e6575u /* "pneu": the first word of every live instance */

enum pc_state {
    PC_INSTANTIATED = 1 << 0,
    PC_INITIALIZATION = 1 << 1,
    PC_STEP_COMPLETE = 1 << 2,
    PC_STEP_FAILED = 1 << 3,
    PC_TERMINATED = 1 << 4,
    PC_ERROR = 1 << 5,
    PC_FATAL = 1 << 6,
};

/* Which states allow each function (FMI 2.0 co-simulation). */
#define PC_ANY_BUT_FATAL (PC_INSTANTIATED | PC_INITIALIZATION | PC_STEP_COMPLETE | PC_STEP_FAILED | \
                          PC_TERMINATED | PC_ERROR)
#define PC_MASK_fmi2SetDebugLogging PC_ANY_BUT_FATAL
#define PC_MASK_fmi2SetupExperiment PC_INSTANTIATED
#define PC_MASK_fmi2EnterInitializationMode PC_INSTANTIATED
#define PC_MASK_fmi2ExitInitializationMode PC_INITIALIZATION
#define PC_MASK_fmi2Terminate (PC_STEP_COMPLETE | PC_STEP_FAILED)
#define PC_MASK_fmi2Reset PC_ANY_BUT_FATAL
#define PC_MASK_GET (PC_INITIALIZATION | PC_STEP_COMPLETE | PC_STEP_FAILED | PC_TERMINATED | PC_ERROR)
#define PC_MASK_SET (PC_INSTANTIATED | PC_INITIALIZATION | PC_STEP_COMPLETE)
#define PC_MASK_fmi2DoStep PC_STEP_COMPLETE
#define PC_MASK_STATUS (PC_STEP_COMPLETE | PC_STEP_FAILED | PC_TERMINATED)

typedef enum { PC_REAL, PC_INTEGER, PC_BOOLEAN, PC_STRING } pc_type;
typedef enum { PC_PARAMETER, PC_INPUT, PC_OUTPUT, PC_LOCAL } pc_causality;
typedef enum { PC_FIXED, PC_TUNABLE, PC_DISCRETE, PC_CONTINUOUS } pc_variability;

/* One row of a model's variable table (generated from the Python table by pneucosim's build). */
typedef struct {
    const char *name;
    pc_type type;
    pc_causality causality;
    pc_variability variability;
    double start; /* the value after fmi2Instantiate (Integer and Boolean ones too) */
} pc_variable;

typedef struct pc_guard {
    unsigned magic;            /* PC_GUARD_MAGIC while the instance lives */
    int state;                 /* one pc_state */
    char *name;                /* the instance name (owned) */
    fmi2CallbackLogger logger; /* may be NULL: then nothing is logged */
    fmi2ComponentEnvironment environment;
    int logging_on;
    double start_time;         /* fmi2SetupExperiment's, 0 until then */
    double next_time;          /* where the next fmi2DoStep must start */
    int terminate_requested;   /* the model asked to end the simulation (fmi2GetBooleanStatus) */
    const pc_variable *variables;
    size_t n_variables;
    int fmi_version;           /* 3 for the FMI 3.0 wrapper; 0 (memset by pc_guard_init) means FMI 2.0 */
    /* FMI 3.0: delivers a message instead of logger (NULL: the FMI 2.0 logger above is used) */
    void (*emit)(const struct pc_guard *g, fmi2Status status, const char *category, const char *message);
    void (*emit_target)(void); /* the FMI 3.0 wrapper's logMessage callback */
} pc_guard;

/* The name of a function in the guard's FMI version, e.g. PC_FN(g, "fmi2GetReal", "fmi3GetFloat64"). */
#define PC_FN(g, fmi2_name, fmi3_name) ((g)->fmi_version == 3 ? (fmi3_name) : (fmi2_name))

/* Fill g for a new instance (state instantiated). Returns 0, or -1 when out of memory. */
int pc_guard_init(pc_guard *g, fmi2String instance_name, const fmi2CallbackFunctions *functions,
                  fmi2Boolean logging_on, const pc_variable *variables, size_t n_variables);
void pc_guard_release(pc_guard *g);

/* The guard of a component, or NULL when c is NULL or not a live instance of ours. */
pc_guard *pc_guard_of(fmi2Component c);

/* Log through the host's logger. Errors are always logged, other statuses only with logging on. */
void pc_log(const pc_guard *g, fmi2Status status, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
void pc_vlog(const pc_guard *g, fmi2Status status, const char *format, va_list args);

/* Shortest text that reads back as x (like Python's repr of a float), into buf. */
const char *pc_repr(double x, char *buf, size_t size);

/* The name of a type in the guard's FMI version (Real or Float64, ...). */
const char *pc_type_name(const pc_guard *g, pc_type type);

/* Refuse a call: one message (status error), the error state; returns 0. */
int pc_refuse(pc_guard *g, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* 1 when the call may go on; else logs, enters the error state and returns 0. */
int pc_allowed(pc_guard *g, const char *function, int mask);

/* Checks of a get (set = 0) or set (set = 1) of nvr variables of one type; values may be NULL for
 * a get. 1 when every value reference, state and value is acceptable, else 0 after one message. */
int pc_check_access(pc_guard *g, const char *function, pc_type type, int set, const fmi2ValueReference vr[],
                    size_t nvr, const void *values);

/* 1 when a start time (fmi2SetupExperiment, fmi3EnterInitializationMode) is finite, else 0 after one message. */
int pc_check_start(pc_guard *g, const char *function, double start_time);

/* 1 when fmi2DoStep(t, h) is acceptable, else 0 after one message (state becomes error). */
int pc_check_step(pc_guard *g, fmi2Real t, fmi2Real h);

/* The state after a call that returned status (fmi2DoStep: also where the next step starts). */
void pc_after_step(pc_guard *g, fmi2Real t, fmi2Real h, fmi2Status status);
fmi2Status pc_result(pc_guard *g, fmi2Status status);

/* fmi2Get*Status of the guard (stepFailed after a Discard: fmi2Terminated, fmi2LastSuccessfulTime). */
fmi2Status pc_status_query(pc_guard *g, const char *function, fmi2StatusKind kind, pc_type type, void *value);

/* A capability these FMUs do not have (derivatives, cancel; FMU state in the pythonfmu FMUs' loaders): one message, fmi2Error. The
 * state stays as it was: a host may probe for an optional function and go on. */
fmi2Status pc_unsupported(fmi2Component c, const char *function, const char *why);

#endif
