/* The co-simulation state machine and the misuse checks, once and version-neutral, for every pneucosim
 * FMU binary: the native FMUs' front ends (fmi2_wrapper.c, fmi3_wrapper.c over instance.c) and the
 * pythonfmu FMUs' loaders (pneucosim/builtin/loader/) put a pc_guard at the start of their instance and run
 * each call through it. As in the Reference FMUs (Reference-FMUs/include/model.h,
 * Reference-FMUs/src/cosimulation.c) the core has its own status, state and interface types; a front
 * end only checks, calls the core and maps the status.
 * Unlike there, the guard owns every state transition: a front end never assigns g->state.
 *
 * Lifecycle (FMI 2.0 section 4.2.4 and FMI 3.0 section 4.2, co-simulation without the asynchronous
 * states and without Event Mode; FMI 3.0's names in brackets):
 *
 *   instantiate -> instantiated [Instantiated]
 *   setup experiment (FMI 2.0), set (parameters, inputs)               instantiated
 *   enter initialisation (FMI 3.0: with the start time) -> initializationMode [InitializationMode]
 *   set (parameters, inputs), get                                      initializationMode
 *   exit initialisation -> stepComplete [StepMode]
 *   do step: OK/Warning -> stepComplete, Discard -> stepFailed [StepDiscarded], Error -> error,
 *            Fatal -> fatal
 *   set (inputs, tunable parameters), get                              stepComplete
 *   get, get status                                                    stepFailed
 *   terminate (stepComplete, stepFailed) -> terminated [Terminated]
 *   reset (any state but fatal) -> instantiated
 *   free (any state)
 *
 * Model Exchange (FMI 2.0 section 3.2.3, FMI 3.0 section 3.2; an instance made for it has
 * g->model_exchange set, and the co-simulation calls are refused in its states as the ME ones are in
 * the co-simulation states):
 *
 *   instantiate -> instantiated; setup experiment, set                  instantiated
 *   enter initialisation -> initializationMode; set, get, get states and event indicators
 *   exit initialisation -> eventMode [EventMode]
 *   set time, set (inputs, tunable parameters), get, get derivatives, states, event indicators,
 *   nominals, new discrete states (update discrete states)                eventMode
 *   enter continuous-time mode -> continuousTimeMode [ContinuousTimeMode]
 *   set time, set continuous states, set (continuous inputs), get, get derivatives, states, event
 *   indicators, nominals, completed integrator step                       continuousTimeMode
 *   enter event mode (eventMode, continuousTimeMode) -> eventMode
 *   terminate (eventMode, continuousTimeMode) -> terminated; reset, free as above
 *
 * FMI 3.0 (3.0.2, sections 2.3 and 3.2) differs, and an FMI 3.0 front end's dialect says so (fmi3_rules):
 * set time and enter event mode only in Continuous-Time Mode; the state, derivative, event indicator and
 * nominal getters also in Initialization Mode and after an error (FMI 3.0's Terminated), the nominals not
 * in Instantiated; get number of states / event indicators in Instantiated and Event Mode; and a
 * continuous state may be set by fmi3SetFloat64 in Event and Continuous-Time Mode.
 *
 * The guard's next_time is an ME instance's current time: the start time after initialisation, then
 * what set time gave.
 *
 * A call goes pc_begin (its state: PC_CALL_<call>'s row of the table in guard.c; pc_begin_at also
 * checks a start time, pc_begin_step a step), then the work (the model's, or pythonfmu's in a loader),
 * then pc_end with the work's status, which makes the transition: the call's next state on OK or
 * Warning (and its effect on the times), stepFailed after a failed step, error on Error, fatal on Fatal.
 *
 * A call that breaks these rules gets PC_STATUS_ERROR after one message through the host's logger that
 * names the function (category logStatusError): a call in a state that does not allow it (the instance
 * then enters the error state, as FMI says of an error status), an unknown value reference or one of
 * another type, a variable that may not be set in this state, a NULL array with nvr > 0, a Real value
 * that is not finite, a Boolean other than 0 or 1, and a step that is zero, negative or not finite or
 * that does not start where the last one ended. A NULL or foreign instance gets an error without a
 * message: it carries no logger.
 *
 * What differs between FMI versions is data, a pc_dialect each front end defines: the names of the
 * states and types in messages, the step function's name, the size of a Boolean, whether value
 * reference n_variables is FMI 3.0's `time`, and how a message reaches the host's callback.
 */
#ifndef PC_GUARD_H
#define PC_GUARD_H

#include <stdarg.h>
#include <stddef.h>

#define PC_GUARD_MAGIC 0x706e6575u /* "pneu": the first word of every live instance */

/* The status of a call; the values are FMI 2.0's and FMI 3.0's (OK 0 ... Fatal 4). */
typedef enum { PC_STATUS_OK, PC_STATUS_WARNING, PC_STATUS_DISCARD, PC_STATUS_ERROR, PC_STATUS_FATAL } pc_status;

typedef unsigned int pc_vr; /* a value reference (fmi2ValueReference, fmi3ValueReference) */

enum pc_state {
    PC_INSTANTIATED = 1 << 0,
    PC_INITIALIZATION = 1 << 1,
    PC_STEP_COMPLETE = 1 << 2,
    PC_STEP_FAILED = 1 << 3,
    PC_TERMINATED = 1 << 4,
    PC_ERROR = 1 << 5,
    PC_FATAL = 1 << 6,
    PC_EVENT_MODE = 1 << 7,      /* Model Exchange only */
    PC_CONTINUOUS_TIME = 1 << 8, /* Model Exchange only */
};
#define PC_N_STATES 9

/* The calls the guard knows (their states and transitions: the table in guard.c). */
typedef enum {
    PC_CALL_SET_DEBUG_LOGGING,
    PC_CALL_SETUP,              /* FMI 2.0 fmi2SetupExperiment: the start time */
    PC_CALL_ENTER_INIT,         /* FMI 2.0 fmi2EnterInitializationMode */
    PC_CALL_ENTER_INIT_AT,      /* FMI 3.0 fmi3EnterInitializationMode: the start time too */
    PC_CALL_EXIT_INIT,
    PC_CALL_DO_STEP,
    PC_CALL_TERMINATE,
    PC_CALL_RESET,
    PC_CALL_GET,
    PC_CALL_SET,
    PC_CALL_STATUS,             /* FMI 2.0 fmi2Get*Status */
    /* Model Exchange */
    PC_CALL_SET_TIME,
    PC_CALL_SET_STATES,         /* set the continuous states */
    PC_CALL_GET_STATES,         /* get the continuous states or the event indicators */
    PC_CALL_GET_DERIVATIVES,
    PC_CALL_GET_NOMINALS,
    PC_CALL_ENTER_EVENT,
    PC_CALL_NEW_DISCRETE,       /* FMI 2.0 fmi2NewDiscreteStates, FMI 3.0 fmi3UpdateDiscreteStates */
    PC_CALL_ENTER_CONTINUOUS,
    PC_CALL_COMPLETED_STEP,     /* completed integrator step */
    PC_CALL_NUMBER_OF           /* FMI 3.0 fmi3GetNumberOfContinuousStates, fmi3GetNumberOfEventIndicators */
} pc_call;

typedef enum { PC_REAL, PC_INTEGER, PC_BOOLEAN, PC_STRING } pc_type;
typedef enum { PC_PARAMETER, PC_INPUT, PC_OUTPUT, PC_LOCAL } pc_causality;
typedef enum { PC_FIXED, PC_TUNABLE, PC_DISCRETE, PC_CONTINUOUS } pc_variability;

/* One row of a model's variable table (generated from the Python table by pneucosim's build). */
typedef struct {
    const char *name;
    pc_type type;
    pc_causality causality;
    pc_variability variability;
    double start; /* the value after instantiation (Integer and Boolean ones too) */
    int state;    /* 1 + its index among the continuous states (Model Exchange), 0: not a state */
} pc_variable;

struct pc_guard;

/* What one FMI version's front end tells the guard (one static table per front end). */
typedef struct {
    const char *state_names[PC_N_STATES]; /* by bit of enum pc_state (the Model Exchange ones last) */
    const char *type_names[4];            /* by pc_type */
    const char *do_step;                  /* the step function's name, for its messages */
    size_t boolean_size;                  /* sizeof the version's Boolean (int in FMI 2.0, bool in 3.0) */
    int time_vr;                          /* 1: value reference n_variables is Float64 `time` (FMI 3.0) */
    int fmi3_rules;                       /* 1: FMI 3.0.2's Model Exchange rules where they differ from FMI
                                           * 2.0's (guard.c: the table's allowed3 column and settable) */
    /* deliver a finished message to the host's callback g->sink (never NULL when called) */
    void (*emit)(const struct pc_guard *g, pc_status status, const char *category, const char *message);
} pc_dialect;

typedef struct pc_guard {
    unsigned magic;             /* PC_GUARD_MAGIC while the instance lives */
    int state;                  /* one pc_state */
    int model_exchange;         /* 1: a Model Exchange instance (its states, calls and sets are ME's) */
    char *name;                 /* the instance name (owned) */
    const pc_dialect *dialect;
    void (*sink)(void);         /* the host's logger callback, cast by dialect->emit; NULL: nothing logged */
    void *environment;          /* the host's environment pointer for sink */
    int logging_on;
    double start_time;          /* the experiment's start, 0 until set */
    double next_time;           /* where the next step must start; Model Exchange: the current time */
    double pending_time;        /* pc_begin_at's start time or pc_begin_step's end, for pc_end */
    int terminate_requested;    /* the model asked to end the simulation */
    const pc_variable *variables;
    size_t n_variables;
} pc_guard;

/* Fill g for a new instance (state instantiated). Returns 0, or -1 when out of memory. */
int pc_guard_init(pc_guard *g, const char *instance_name, const pc_dialect *dialect, void (*sink)(void),
                  void *environment, int logging_on, const pc_variable *variables, size_t n_variables);
void pc_guard_release(pc_guard *g);

/* The guard of an instance pointer, or NULL when it is NULL or not a live instance of ours. */
pc_guard *pc_guard_of(void *instance);

/* Log through the host's logger. Errors are always logged, other statuses only with logging on. */
void pc_log(const pc_guard *g, pc_status status, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
void pc_vlog(const pc_guard *g, pc_status status, const char *format, va_list args);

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

/* 1 when the call may go on in the current state; else logs, enters the error state and returns 0.
 * pc_allowed takes a mask of states (the FMU-state functions, fmu_state.h). */
int pc_begin(pc_guard *g, const char *function, pc_call call);
int pc_allowed(pc_guard *g, const char *function, int mask);
/* ... and a finite start time (PC_CALL_SETUP, PC_CALL_ENTER_INIT_AT), kept for pc_end. */
int pc_begin_at(pc_guard *g, const char *function, pc_call call, double start_time);
/* ... Model Exchange's set time: a finite time, kept for pc_end (which makes it the current time). */
int pc_begin_time(pc_guard *g, const char *function, double t);
/* ... and do step(t, h) is acceptable (state, finite h > 0, t where the last step ended); t + h kept. */
int pc_begin_step(pc_guard *g, double t, double h);
/* The end of a call that pc_begin* let through, whose work returned status: the transition. Returns status. */
pc_status pc_end(pc_guard *g, pc_call call, pc_status status);
/* The state, times and termination request of an FMU state being set (fmu_state.c). */
void pc_restore(pc_guard *g, const pc_guard *saved);

/* Debug logging (the state, categories not NULL when n > 0, then the switch). 1, or 0 after one message. */
int pc_set_debug_logging(pc_guard *g, const char *function, int on, size_t n_categories, const void *categories);

/* Checks of a get (set = 0) or set (set = 1) of nvr variables of one type; values may be NULL for
 * a get. 1 when every value reference, state and value is acceptable, else 0 after one message. */
int pc_check_access(pc_guard *g, const char *function, pc_type type, int set, const pc_vr vr[], size_t nvr,
                    const void *values);

/* A capability these FMUs do not have (derivatives, cancel; FMU state in the pythonfmu FMUs' loaders):
 * one message, PC_STATUS_ERROR. The state stays as it was: a host may probe for an optional function. */
pc_status pc_unsupported(void *instance, const char *function, const char *why);

#endif
