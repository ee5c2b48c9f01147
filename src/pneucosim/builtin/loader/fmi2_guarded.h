/* The FMI 2.0 functions of pneucosim's FMU loaders (linux64.c, win64.c), once: each call goes through
 * the guard that the native FMUs use too (fmu_src/c/guard.h: the state machine and the misuse checks,
 * in the FMI 2.0 dialect of fmu_src/c/fmi2_front.h, which also holds the entry points shared with the
 * native FMUs' FMI 2.0 front end), and only a call the guard accepts reaches pythonfmu's binary, unchanged. pythonfmu
 * 0.7.0 crashes the host on many calls that FMI 2.0 forbids (a NULL fmi2Component, fmi2DoStep with
 * h = inf or h < 0, calls out of order, NULL arrays, a wrong resource location, anything after an
 * fmi2Fatal); through the loader they return fmi2Error with one message naming the function, as the
 * native FMUs do.
 *
 * An instance (the fmi2Component the host gets) is a pc_loaded: the guard first, then pythonfmu's own
 * instance and a copy of the host's callbacks that pythonfmu is given (so its logger stays valid
 * whatever the host does with its struct; a host without a logger gets a silent one: pythonfmu calls
 * it unconditionally). pythonfmu's log messages reach the host's logger untouched.
 *
 *   fmi2Instantiate        fmuType must be fmi2CoSimulation and fmuGUID this build's (pc_model_id.h),
 *                          then the loader's pc_start_real (finds a Python, checks the resources,
 *                          calls pythonfmu's fmi2Instantiate); NULL after a message when any fails
 *   fmi2FreeInstance       frees pythonfmu's instance, except after its fmi2Fatal (pythonfmu has then
 *                          released its Python objects already: freeing it would release them again)
 *   lifecycle, get/set     the guard's state and access checks, then forwarded; the state follows
 *                          pythonfmu's status (pc_begin* before, pc_end after)
 *   fmi2Get*Status         answered by the guard (fmi2_front.h), not forwarded
 *   FMU state, derivatives, fmi2CancelStep   refused (pc_unsupported): not forwarded
 *
 * The including loader defines before including this file: the real_<name> pointers of pythonfmu's
 * functions (PNEUCOSIM_FORWARDED, real_fmi2Instantiate, real_fmi2FreeInstance) and
 *   static fmi2Component pc_start_real(fmi2String name, fmi2String guid, fmi2String resource_location,
 *                                      const fmi2CallbackFunctions *callbacks, fmi2Boolean visible,
 *                                      fmi2Boolean logging_on);
 * The build (standalone.py) generates pc_variables.h (builtin/ctable.py) and pc_model_id.h per model.
 */
#ifndef PNEUCOSIM_FMI2_GUARDED_H
#define PNEUCOSIM_FMI2_GUARDED_H

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_front.h"
#include "pc_variables.h"

typedef struct {
    pc_guard guard;                  /* first: the fmi2Component points here */
    fmi2Component real;              /* pythonfmu's instance */
    fmi2CallbackFunctions callbacks; /* the host's, copied: what pythonfmu's instance logs through */
} pc_loaded;

#define REAL(g) (((pc_loaded *) (g))->real)
/* pythonfmu's function called with arguments (its instance first): its status, as the guard's. */
#define FORWARD(g, name, arguments) (real_##name ? (pc_status) real_##name arguments : pc_missing(g, #name))
/* The guard, the state (pc_begin), the forwarded call, the transition by its status (pc_end). */
#define CALL(c, function, call, arguments) \
    PC_FMI2_GUARD(c, g); \
    return pc_begin(g, #function, call) ? PC_FMI2(pc_end(g, call, FORWARD(g, function, arguments))) : fmi2Error

static const char UNSUPPORTED_STATE[] = "canGetAndSetFMUstate is false: no FMU state can be stored";

static pc_status pc_missing(pc_guard *g, const char *name)
{
    pc_log(g, PC_STATUS_ERROR, "%s: pythonfmu's binary has no such function", name);
    return PC_STATUS_ERROR;
}

static void pc_silent(fmi2ComponentEnvironment environment, fmi2String instance, fmi2Status status,
                      fmi2String category, fmi2String message, ...)
{
    (void) environment, (void) instance, (void) status, (void) category, (void) message;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                          fmi2Boolean loggingOn)
{
    pc_loaded *m = calloc(1, sizeof *m);
    const char *problem = pc_fmi2_instantiate_problem(fmuType, fmuGUID, 0);
    if (!m || pc_guard_init(&m->guard, instanceName, &PC_FMI2_DIALECT, PC_FMI2_SINK(functions),
                            PC_FMI2_ENVIRONMENT(functions), loggingOn, pc_variables, PC_N_VARIABLES) != 0) {
        free(m);
        return NULL;
    }
    if (functions)
        m->callbacks = *functions;
    if (!m->callbacks.logger)
        m->callbacks.logger = pc_silent;
    if (problem)
        pc_log(&m->guard, PC_STATUS_ERROR, "fmi2Instantiate: %s", problem);
    else if ((m->real = pc_start_real(m->guard.name, fmuGUID, fmuResourceLocation, &m->callbacks, visible,
                                      loggingOn)))
        return m;
    pc_guard_release(&m->guard);
    free(m);
    return NULL;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    pc_guard *g = pc_guard_of(c);
    if (!g)
        return;
    if (g->state != PC_FATAL && real_fmi2FreeInstance)
        real_fmi2FreeInstance(REAL(g));
    else
        pc_log(g, PC_STATUS_WARNING, "fmi2FreeInstance: pythonfmu's instance is left allocated: after its fmi2Fatal, "
               "freeing it would release its Python objects a second time");
    pc_guard_release(g);
    free(g);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                           const fmi2String categories[])
{
    fmi2String *names = NULL;
    size_t n = 0;
    pc_status status;
    PC_FMI2_GUARD(c, g);
    if (!pc_set_debug_logging(g, "fmi2SetDebugLogging", loggingOn, nCategories, categories))
        return fmi2Error;
    if (nCategories > 0 && (nCategories > SIZE_MAX / sizeof *names || !(names = malloc(nCategories * sizeof *names))))
        return pc_refuse(g, "fmi2SetDebugLogging: out of memory"), fmi2Error;
    for (size_t i = 0; i < nCategories; i++)
        if (categories[i])  /* pythonfmu would crash on a NULL category */
            names[n++] = categories[i];
    status = pc_end(g, PC_CALL_SET_DEBUG_LOGGING, FORWARD(g, fmi2SetDebugLogging, (REAL(g), loggingOn, n, names)));
    free(names);
    return PC_FMI2(status);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    PC_FMI2_GUARD(c, g);
    return pc_begin_at(g, "fmi2SetupExperiment", PC_CALL_SETUP, startTime)
        ? PC_FMI2(pc_end(g, PC_CALL_SETUP, FORWARD(g, fmi2SetupExperiment, (REAL(g), toleranceDefined, tolerance,
                                                                         startTime, stopTimeDefined, stopTime))))
        : fmi2Error;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    CALL(c, fmi2EnterInitializationMode, PC_CALL_ENTER_INIT, (REAL(g)));
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    CALL(c, fmi2ExitInitializationMode, PC_CALL_EXIT_INIT, (REAL(g)));
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) { CALL(c, fmi2Terminate, PC_CALL_TERMINATE, (REAL(g))); }
FMI2_Export fmi2Status fmi2Reset(fmi2Component c) { CALL(c, fmi2Reset, PC_CALL_RESET, (REAL(g))); }

/* fmi2Get<Type> and fmi2Set<Type> (fmi2_front.h's entry points): the guard's checks, then pythonfmu's. */
static pc_status pc_fmi2_access(pc_guard *g, const char *function, pc_type type, int set, const pc_vr vr[],
                                size_t nvr, void *v)
{
    pc_call call = set ? PC_CALL_SET : PC_CALL_GET;
    if (!pc_check_access(g, function, type, set, vr, nvr, v))
        return PC_STATUS_ERROR;
    if (nvr == 0)
        return PC_STATUS_OK;
    switch (type) {
    case PC_REAL:
        return pc_end(g, call, set ? FORWARD(g, fmi2SetReal, (REAL(g), vr, nvr, v)) : FORWARD(g, fmi2GetReal, (REAL(g), vr, nvr, v)));
    case PC_INTEGER:
        return pc_end(g, call, set ? FORWARD(g, fmi2SetInteger, (REAL(g), vr, nvr, v)) : FORWARD(g, fmi2GetInteger, (REAL(g), vr, nvr, v)));
    case PC_BOOLEAN:
        return pc_end(g, call, set ? FORWARD(g, fmi2SetBoolean, (REAL(g), vr, nvr, v)) : FORWARD(g, fmi2GetBoolean, (REAL(g), vr, nvr, v)));
    default:
        return pc_end(g, call, set ? FORWARD(g, fmi2SetString, (REAL(g), vr, nvr, v)) : FORWARD(g, fmi2GetString, (REAL(g), vr, nvr, v)));
    }
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    PC_FMI2_GUARD(c, g);
    return pc_begin_step(g, currentCommunicationPoint, communicationStepSize)
        ? PC_FMI2(pc_end(g, PC_CALL_DO_STEP, FORWARD(g, fmi2DoStep, (REAL(g), currentCommunicationPoint,
                                                     communicationStepSize, noSetFMUStatePriorToCurrentPoint))))
        : fmi2Error;
}

/* No FMU state in the pythonfmu FMUs: refused with one message, never forwarded. */
PC_FMI2_UNSUPPORTED(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *state), UNSUPPORTED_STATE)
PC_FMI2_UNSUPPORTED(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate state), UNSUPPORTED_STATE)
PC_FMI2_UNSUPPORTED(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *state), UNSUPPORTED_STATE)
PC_FMI2_UNSUPPORTED(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t *size), UNSUPPORTED_STATE)
PC_FMI2_UNSUPPORTED(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size),
                    UNSUPPORTED_STATE)
PC_FMI2_UNSUPPORTED(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state),
                    UNSUPPORTED_STATE)

#endif
