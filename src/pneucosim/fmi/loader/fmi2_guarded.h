/* The FMI 2.0 functions of pneucosim's FMU loaders (linux64.c, win64.c), once: each call goes through
 * the guard that the native FMUs use too (fmu_src/c/fmi2_guard.h: the FMI 2.0 state machine and the
 * misuse checks), and only a call the guard accepts reaches pythonfmu's binary, unchanged. pythonfmu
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
 *                          pythonfmu's status (pc_result, pc_after_step)
 *   fmi2Get*Status         answered by the guard (pc_status_query), not forwarded
 *   FMU state, derivatives, fmi2CancelStep   refused (pc_unsupported): not forwarded
 *
 * The including loader defines before including this file: the real_<name> pointers of pythonfmu's
 * functions (PNEUCOSIM_FORWARDED, real_fmi2Instantiate, real_fmi2FreeInstance) and
 *   static fmi2Component pc_start_real(fmi2String name, fmi2String guid, fmi2String resource_location,
 *                                      const fmi2CallbackFunctions *callbacks, fmi2Boolean visible,
 *                                      fmi2Boolean logging_on);
 * The build (standalone.py) generates pc_variables.h (fmi/ctable.py) and pc_model_id.h per model.
 */
#ifndef PNEUCOSIM_FMI2_GUARDED_H
#define PNEUCOSIM_FMI2_GUARDED_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_guard.h"
#include "pc_model_id.h"
#include "pc_variables.h"

typedef struct {
    pc_guard guard;                  /* first: the fmi2Component points here */
    fmi2Component real;              /* pythonfmu's instance */
    fmi2CallbackFunctions callbacks; /* the host's, copied: what pythonfmu's instance logs through */
} pc_loaded;

/* The guard of c, or return fmi2Error from the calling function (a NULL or foreign component). */
#define GUARD(c, g) pc_guard *g = pc_guard_of(c); if (!g) return fmi2Error
/* ... and the call must be allowed in the current state (PC_MASK_<function>, fmi2_guard.h). */
#define ENTER(c, g, function) GUARD(c, g); if (!pc_allowed(g, #function, PC_MASK_##function)) return fmi2Error
/* pythonfmu's function called with arguments (its instance first); the state follows its status. */
#define FORWARD(g, name, arguments) \
    (real_##name ? pc_result(g, real_##name arguments) : pc_missing(g, #name))
#define REAL(g) (((pc_loaded *) (g))->real)
#define REFUSE(g, ...) (pc_refuse(g, __VA_ARGS__), fmi2Error)

static const char UNSUPPORTED_STATE[] = "canGetAndSetFMUstate is false: no FMU state can be stored";

static fmi2Status pc_missing(pc_guard *g, const char *name)
{
    pc_log(g, fmi2Error, "%s: pythonfmu's binary has no such function", name);
    return pc_result(g, fmi2Error);
}

static void pc_silent(fmi2ComponentEnvironment environment, fmi2String instance, fmi2Status status,
                      fmi2String category, fmi2String message, ...)
{
    (void) environment, (void) instance, (void) status, (void) category, (void) message;
}

FMI2_Export const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

FMI2_Export const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                          fmi2Boolean loggingOn)
{
    pc_loaded *m = calloc(1, sizeof *m);
    if (!m || pc_guard_init(&m->guard, instanceName, functions, loggingOn, pc_variables, PC_N_VARIABLES) != 0) {
        free(m);
        return NULL;
    }
    if (functions)
        m->callbacks = *functions;
    if (!m->callbacks.logger)
        m->callbacks.logger = pc_silent;
    if (fmuType != fmi2CoSimulation || !fmuGUID || strcmp(fmuGUID, PC_GUID) != 0)
        pc_log(&m->guard, fmi2Error, fmuType != fmi2CoSimulation
               ? "fmi2Instantiate: " PC_MODEL_IDENTIFIER " is a co-simulation FMU (fmuType must be fmi2CoSimulation)"
               : "fmi2Instantiate: fmuGUID does not match " PC_GUID " of this binary (another build of "
                 PC_MODEL_IDENTIFIER "?)");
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
        pc_log(g, fmi2Warning, "fmi2FreeInstance: pythonfmu's instance is left allocated: after its fmi2Fatal, "
               "freeing it would release its Python objects a second time");
    pc_guard_release(g);
    free(g);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                           const fmi2String categories[])
{
    fmi2String *names = NULL;
    size_t n = 0;
    fmi2Status status;
    ENTER(c, g, fmi2SetDebugLogging);
    if (nCategories > 0 && !categories)
        return REFUSE(g, "fmi2SetDebugLogging: nCategories = %llu but categories is NULL",
                      (unsigned long long) nCategories);  /* %llu: also in mingw's check of the format */
    if (nCategories > 0 && (nCategories > SIZE_MAX / sizeof *names || !(names = malloc(nCategories * sizeof *names))))
        return REFUSE(g, "fmi2SetDebugLogging: out of memory");
    for (size_t i = 0; i < nCategories; i++)
        if (categories[i])  /* pythonfmu would crash on a NULL category */
            names[n++] = categories[i];
    g->logging_on = loggingOn != fmi2False;
    status = FORWARD(g, fmi2SetDebugLogging, (REAL(g), loggingOn, n, names));
    free(names);
    return status;
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    fmi2Status status;
    ENTER(c, g, fmi2SetupExperiment);
    if (!pc_check_start(g, "fmi2SetupExperiment", startTime))
        return fmi2Error;
    status = FORWARD(g, fmi2SetupExperiment, (REAL(g), toleranceDefined, tolerance, startTime, stopTimeDefined,
                                              stopTime));
    if (status <= fmi2Warning)
        g->start_time = g->next_time = startTime;
    return status;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    fmi2Status status;
    ENTER(c, g, fmi2EnterInitializationMode);
    if ((status = FORWARD(g, fmi2EnterInitializationMode, (REAL(g)))) <= fmi2Warning)
        g->state = PC_INITIALIZATION;
    return status;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    fmi2Status status;
    ENTER(c, g, fmi2ExitInitializationMode);
    if ((status = FORWARD(g, fmi2ExitInitializationMode, (REAL(g)))) <= fmi2Warning) {
        g->state = PC_STEP_COMPLETE;
        g->next_time = g->start_time;
    }
    return status;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c)
{
    fmi2Status status;
    ENTER(c, g, fmi2Terminate);
    if ((status = FORWARD(g, fmi2Terminate, (REAL(g)))) <= fmi2Warning)
        g->state = PC_TERMINATED;
    return status;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c)
{
    fmi2Status status;
    ENTER(c, g, fmi2Reset);
    if ((status = FORWARD(g, fmi2Reset, (REAL(g)))) <= fmi2Warning) {  /* as after fmi2Instantiate */
        g->state = PC_INSTANTIATED;
        g->start_time = g->next_time = 0.0;
        g->terminate_requested = 0;
    }
    return status;
}

/* fmi2Get<Type> and fmi2Set<Type>: the guard's checks of every value reference and value first. */
#define PC_ACCESS(name, type, set, value_type) \
    FMI2_Export fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, value_type value[]) \
    { \
        GUARD(c, g); \
        if (!pc_check_access(g, #name, type, set, vr, nvr, value)) \
            return fmi2Error; \
        return nvr ? FORWARD(g, name, (REAL(g), vr, nvr, value)) : fmi2OK; \
    }
PC_ACCESS(fmi2GetReal, PC_REAL, 0, fmi2Real)
PC_ACCESS(fmi2GetInteger, PC_INTEGER, 0, fmi2Integer)
PC_ACCESS(fmi2GetBoolean, PC_BOOLEAN, 0, fmi2Boolean)
PC_ACCESS(fmi2GetString, PC_STRING, 0, fmi2String)
PC_ACCESS(fmi2SetReal, PC_REAL, 1, const fmi2Real)
PC_ACCESS(fmi2SetInteger, PC_INTEGER, 1, const fmi2Integer)
PC_ACCESS(fmi2SetBoolean, PC_BOOLEAN, 1, const fmi2Boolean)
PC_ACCESS(fmi2SetString, PC_STRING, 1, const fmi2String)

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    fmi2Status status;
    GUARD(c, g);
    if (!pc_check_step(g, currentCommunicationPoint, communicationStepSize))
        return fmi2Error;
    if (!real_fmi2DoStep)
        return pc_missing(g, "fmi2DoStep");
    status = real_fmi2DoStep(REAL(g), currentCommunicationPoint, communicationStepSize,
                             noSetFMUStatePriorToCurrentPoint);
    pc_after_step(g, currentCommunicationPoint, communicationStepSize, status);
    return status;
}

/* fmi2Get<Type>Status: the guard knows fmi2Terminated and fmi2LastSuccessfulTime. */
#define PC_STATUS(name, type, value_type) \
    FMI2_Export fmi2Status name(fmi2Component c, const fmi2StatusKind s, value_type *value) \
    { \
        GUARD(c, g); \
        return pc_status_query(g, #name, s, type, value); \
    }
PC_STATUS(fmi2GetStatus, (pc_type) -1, fmi2Status)
PC_STATUS(fmi2GetRealStatus, PC_REAL, fmi2Real)
PC_STATUS(fmi2GetIntegerStatus, PC_INTEGER, fmi2Integer)
PC_STATUS(fmi2GetBooleanStatus, PC_BOOLEAN, fmi2Boolean)
PC_STATUS(fmi2GetStringStatus, PC_STRING, fmi2String)

/* What these FMUs cannot do: refused with one message, never forwarded. */
#define PC_UNSUPPORTED(name, parameters, why) \
    FMI2_Export fmi2Status name parameters \
    { \
        return pc_unsupported(c, #name, why); \
    }
PC_UNSUPPORTED(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *state), UNSUPPORTED_STATE)
PC_UNSUPPORTED(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate state), UNSUPPORTED_STATE)
PC_UNSUPPORTED(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *state), UNSUPPORTED_STATE)
PC_UNSUPPORTED(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t *size), UNSUPPORTED_STATE)
PC_UNSUPPORTED(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size),
               UNSUPPORTED_STATE)
PC_UNSUPPORTED(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state),
               UNSUPPORTED_STATE)
PC_UNSUPPORTED(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference vUnknown_ref[],
               size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
               fmi2Real dvUnknown[]), "providesDirectionalDerivative is false")
PC_UNSUPPORTED(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
               const fmi2Integer order[], const fmi2Real value[]), "canInterpolateInputs is false: inputs are held")
PC_UNSUPPORTED(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
               const fmi2Integer order[], fmi2Real value[]), "maxOutputDerivativeOrder is 0")
PC_UNSUPPORTED(fmi2CancelStep, (fmi2Component c), "fmi2DoStep never returns fmi2Pending: there is no step to cancel")

#endif
