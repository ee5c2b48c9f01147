/* The FMI 3.0 entry points of every native pneucosim FMU, once: co-simulation and (for a model with
 * PC_MODEL_EXCHANGE) Model Exchange in the same binary, over the same instance core
 * (instance.c, model.h) and guard (guard.h, in the FMI 3.0 dialect below) as the FMI 2.0 front end,
 * fmi2_wrapper.c: each entry point checks, makes one call of the core and maps the status.
 * Compiled together with one model file and the model's generated pc_variables.h and pc_model_id.h.
 *
 * Lifecycle (FMI 3.0, co-simulation without Event Mode, section 4.2):
 *
 *   fmi3InstantiateCoSimulation (eventModeUsed = false) -> Instantiated
 *   fmi3Set* (parameters, inputs)                                    Instantiated
 *   fmi3EnterInitializationMode(start time) -> InitializationMode
 *   fmi3Set* (parameters, inputs), fmi3Get*                          InitializationMode
 *   fmi3ExitInitializationMode -> StepMode
 *   fmi3DoStep: OK/Warning -> StepMode, Discard -> StepDiscarded, Error -> error, Fatal -> fatal
 *   fmi3Set* (inputs, tunable parameters), fmi3Get*                  StepMode
 *   fmi3Get*                                                        StepDiscarded, Terminated
 *   fmi3Terminate (StepMode, StepDiscarded) -> Terminated
 *   fmi3Reset (any state but fatal) -> Instantiated
 *   fmi3FreeInstance (any state)
 *
 * Model Exchange (FMI 3.0 chapter 3, the states in guard.h): fmi3InstantiateModelExchange ->
 * Instantiated ... fmi3ExitInitializationMode -> EventMode, fmi3UpdateDiscreteStates, fmi3EnterContinuousTimeMode
 * -> ContinuousTimeMode, fmi3SetTime, fmi3SetContinuousStates, fmi3Get{ContinuousStates,
 * ContinuousStateDerivatives, EventIndicators, NominalsOfContinuousStates}, fmi3CompletedIntegratorStep,
 * fmi3EnterEventMode -> EventMode: thin lines over the same core calls as fmi2_wrapper.c's. An ME call on a
 * co-simulation instance is refused by its state (the sizes: as a missing capability).
 *
 * Every variable is a scalar: nValues must equal nValueReferences. The independent variable `time`
 * (value reference PC_VR_TIME, after the model's variables) can be read, never set. What these FMUs do
 * not have (co-simulation's Event Mode, clocks, directional derivatives, scheduled execution; Model Exchange
 * for a model without it) is
 * refused with fmi3Error and one message naming the function.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "model.h"
#include "pc_model_id.h"

#define PC_VR_TIME PC_N_VARIABLES /* the independent variable of the FMI 3.0 model description */

/* The guard's statuses are FMI 3.0's (guard.h): the mapping is a cast, checked here once. */
typedef char same_status[(int) fmi3OK == PC_STATUS_OK && (int) fmi3Fatal == PC_STATUS_FATAL ? 1 : -1];
#define FMI3(status) ((fmi3Status) (status))
/* The guard of an instance, or return fmi3Error from the calling function (a NULL or foreign instance). */
#define GUARD(instance, g) pc_guard *g = pc_guard_of(instance); if (!g) return fmi3Error
/* The guard, the state (pc_begin), the core's part of the call (pc_instance_run), its status mapped. */
#define CALL(instance, function, call) \
    GUARD(instance, g); \
    return pc_begin(g, #function, call) ? FMI3(pc_instance_run(g, call)) : fmi3Error

static const char *const NO_CLOCKS = "this FMU has no clocks";
#if PC_MODEL_EXCHANGE
static const char *const NO_ME = "this is a co-simulation instance (use fmi3InstantiateModelExchange)";
#else
static const char *const NO_ME = "this is a co-simulation FMU: Model Exchange functions are not provided";
#endif

/* FMI 3.0's logMessage takes the text itself (no format). */
static void emit(const pc_guard *g, pc_status status, const char *category, const char *message)
{
    ((fmi3LogMessageCallback) g->sink)(g->environment, FMI3(status), category, message);
}

static const pc_dialect FMI3_DIALECT = {
    {"Instantiated", "InitializationMode", "StepMode", "StepDiscarded", "Terminated", "error", "fatal", "EventMode",
     "ContinuousTimeMode"},
    {"Float64", "Int32", "Boolean", "String"}, "fmi3DoStep", sizeof(fmi3Boolean), 1, 1, emit};

const char *fmi3GetVersion(void) { return fmi3Version; }

/* Why a co-simulation instance with these arguments cannot be made, or NULL. */
static const char *instantiate_problem(fmi3String name, fmi3String token, fmi3Boolean eventModeUsed,
                                       size_t nRequiredIntermediateVariables)
{
    if (!name || !name[0])
        return "instanceName must be a non-empty string";
    if (!token || strcmp(token, PC_GUID) != 0)
        return "instantiationToken does not match " PC_GUID " of this binary (another build of "
               PC_MODEL_IDENTIFIER "?)";
    if (eventModeUsed)
        return "hasEventMode is false: instantiate with eventModeUsed = false";
    if (nRequiredIntermediateVariables > 0)
        return "providesIntermediateUpdate is false: no intermediate variables";
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    pc_instance *m = pc_instance_new(instanceName, &FMI3_DIALECT, (void (*)(void)) logMessage, instanceEnvironment,
                                     loggingOn, 0);
    (void) resourcePath, (void) visible, (void) earlyReturnAllowed, (void) requiredIntermediateVariables;
    (void) intermediateUpdate;
    return m ? pc_instance_finish(m, "fmi3InstantiateCoSimulation", instantiate_problem(instanceName,
                                  instantiationToken, eventModeUsed, nRequiredIntermediateVariables)) : NULL;
}

static void refuse_instance(fmi3InstanceEnvironment environment, fmi3LogMessageCallback logMessage,
                            const char *message)
{
    if (logMessage)
        logMessage(environment, fmi3Error, "logStatusError", message);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
#if PC_MODEL_EXCHANGE
    pc_instance *m = pc_instance_new(instanceName, &FMI3_DIALECT, (void (*)(void)) logMessage, instanceEnvironment,
                                     loggingOn, 1);
    (void) resourcePath, (void) visible;
    return m ? pc_instance_finish(m, "fmi3InstantiateModelExchange", instantiate_problem(instanceName,
                                  instantiationToken, fmi3False, 0)) : NULL;
#else
    (void) instanceName, (void) instantiationToken, (void) resourcePath, (void) visible, (void) loggingOn;
    refuse_instance(instanceEnvironment, logMessage, "fmi3InstantiateModelExchange: " PC_MODEL_IDENTIFIER
                    " is a co-simulation FMU (use fmi3InstantiateCoSimulation)");
    return NULL;
#endif
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void) instanceName, (void) instantiationToken, (void) resourcePath, (void) visible, (void) loggingOn;
    (void) clockUpdate, (void) lockPreemption, (void) unlockPreemption;
    refuse_instance(instanceEnvironment, logMessage, "fmi3InstantiateScheduledExecution: " PC_MODEL_IDENTIFIER
                    " is a co-simulation FMU (use fmi3InstantiateCoSimulation)");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { pc_instance_free(instance); }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    GUARD(instance, g);
    return pc_set_debug_logging(g, "fmi3SetDebugLogging", loggingOn, nCategories, categories) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    GUARD(instance, g);
    (void) toleranceDefined, (void) tolerance, (void) stopTimeDefined, (void) stopTime;
    return pc_begin_at(g, "fmi3EnterInitializationMode", PC_CALL_ENTER_INIT_AT, startTime)
        ? FMI3(pc_instance_run(g, PC_CALL_ENTER_INIT_AT)) : fmi3Error;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { CALL(instance, fmi3ExitInitializationMode, PC_CALL_EXIT_INIT); }
fmi3Status fmi3Terminate(fmi3Instance instance) { CALL(instance, fmi3Terminate, PC_CALL_TERMINATE); }
fmi3Status fmi3Reset(fmi3Instance instance) { CALL(instance, fmi3Reset, PC_CALL_RESET); }

/* Event Mode does not exist here (hasEventMode = false): entering it breaks the state machine. */
static fmi3Status no_event_mode(fmi3Instance instance, const char *function)
{
    GUARD(instance, g);
    return pc_refuse(g, "%s: hasEventMode is false: this FMU has no Event Mode", function), fmi3Error;
}

#if PC_MODEL_EXCHANGE  /* Model Exchange's Event Mode; a co-simulation instance is refused by its state */
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { CALL(instance, fmi3EnterEventMode, PC_CALL_ENTER_EVENT); }
#else
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { return no_event_mode(instance, "fmi3EnterEventMode"); }
#endif
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { return no_event_mode(instance, "fmi3EnterStepMode"); }

/* 1 when nValues fits nValueReferences (every variable is a scalar), else 0 after one message. */
static int scalars(pc_guard *g, const char *function, size_t nvr, size_t nValues)
{
    if (nValues == nvr)
        return 1;
    return pc_refuse(g, "%s: nValues = %lu but nValueReferences = %lu (every variable of this FMU is a scalar)",
                     function, (unsigned long) nValues, (unsigned long) nvr);
}

static int names_time(const fmi3ValueReference vr[], size_t nvr)
{
    for (size_t i = 0; vr && i < nvr; i++)
        if (vr[i] == PC_VR_TIME)
            return 1;
    return 0;
}

/* fmi3GetFloat64 of a list that holds `time`: element by element. */
static fmi3Status get_with_time(pc_guard *g, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 value[])
{
    if (!pc_check_access(g, "fmi3GetFloat64", PC_REAL, 0, NULL, 0, NULL))  /* the state */
        return fmi3Error;
    if (!value)
        return FMI3(pc_instance_access(g, "fmi3GetFloat64", PC_REAL, 0, vr, nvr, value));
    for (size_t i = 0; i < nvr; i++) {
        pc_status status = PC_STATUS_OK;
        if (vr[i] == PC_VR_TIME)
            value[i] = g->next_time;
        else if ((status = pc_instance_access(g, "fmi3GetFloat64", PC_REAL, 0, &vr[i], 1, &value[i])) != PC_STATUS_OK)
            return FMI3(status);
    }
    return fmi3OK;
}

/* fmi3Get<Type> and fmi3Set<Type> of the types this FMU has: scalars, `time` (read only), then the core. */
#define ACCESS(Type, ctype, type)                                                                                \
    fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, ctype value[],      \
                             size_t nValues)                                                                     \
    {                                                                                                            \
        GUARD(instance, g);                                                                                      \
        if (!scalars(g, "fmi3Get" #Type, nvr, nValues))                                                          \
            return fmi3Error;                                                                                    \
        if (type == PC_REAL && names_time(vr, nvr))                                                              \
            return get_with_time(g, vr, nvr, (fmi3Float64 *) value);                                             \
        return FMI3(pc_instance_access(g, "fmi3Get" #Type, type, 0, vr, nvr, value));                            \
    }                                                                                                            \
    fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const ctype value[],\
                             size_t nValues)                                                                     \
    {                                                                                                            \
        GUARD(instance, g);                                                                                      \
        if (!scalars(g, "fmi3Set" #Type, nvr, nValues))                                                          \
            return fmi3Error;                                                                                    \
        if (type == PC_REAL && names_time(vr, nvr))                                                              \
            return pc_refuse(g, "fmi3SetFloat64: 'time' is the independent variable: it cannot be set"), fmi3Error;\
        return FMI3(pc_instance_access(g, "fmi3Set" #Type, type, 1, vr, nvr, (void *) value));                   \
    }

ACCESS(Float64, fmi3Float64, PC_REAL)
ACCESS(Int32, fmi3Int32, PC_INTEGER)
ACCESS(Boolean, fmi3Boolean, PC_BOOLEAN)
ACCESS(String, fmi3String, PC_STRING)

/* A type this FMU has no variable of: every value reference is refused, naming its variable's type. */
static fmi3Status no_such_type(fmi3Instance instance, const char *function, const char *type, int set,
                               const fmi3ValueReference vr[], size_t nvr, const void *values)
{
    GUARD(instance, g);
    if (!pc_check_access(g, function, PC_REAL, set, NULL, 0, NULL))  /* the state */
        return fmi3Error;
    if (nvr == 0)
        return fmi3OK;
    if (!vr || !values)
        return pc_refuse(g, "%s: nValueReferences = %lu but the %s array is NULL", function, (unsigned long) nvr,
                         vr ? "value" : "valueReferences"), fmi3Error;
    if (vr[0] == PC_VR_TIME)
        return pc_refuse(g, "%s: value reference %u is Float64 'time', not %s", function, vr[0], type), fmi3Error;
    if (vr[0] >= PC_N_VARIABLES)
        return pc_refuse(g, "%s: unknown value reference %u (this FMU has 0..%d)", function, vr[0], PC_VR_TIME),
               fmi3Error;
    return pc_refuse(g, "%s: value reference %u is %s '%s', not %s", function, vr[0],
                     pc_type_name(g, pc_variables[vr[0]].type), pc_variables[vr[0]].name, type), fmi3Error;
}

#define NO_SUCH_TYPE(Type, ctype)                                                                                \
    fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, ctype values[],    \
                             size_t nValues)                                                                     \
    {                                                                                                            \
        GUARD(instance, g);                                                                                      \
        return scalars(g, "fmi3Get" #Type, nvr, nValues)                                                         \
            ? no_such_type(instance, "fmi3Get" #Type, #Type, 0, vr, nvr, values) : fmi3Error;                    \
    }                                                                                                            \
    fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,                   \
                             const ctype values[], size_t nValues)                                               \
    {                                                                                                            \
        GUARD(instance, g);                                                                                      \
        return scalars(g, "fmi3Set" #Type, nvr, nValues)                                                         \
            ? no_such_type(instance, "fmi3Set" #Type, #Type, 1, vr, nvr, values) : fmi3Error;                    \
    }

NO_SUCH_TYPE(Float32, fmi3Float32)
NO_SUCH_TYPE(Int8, fmi3Int8)
NO_SUCH_TYPE(UInt8, fmi3UInt8)
NO_SUCH_TYPE(Int16, fmi3Int16)
NO_SUCH_TYPE(UInt16, fmi3UInt16)
NO_SUCH_TYPE(UInt32, fmi3UInt32)
NO_SUCH_TYPE(Int64, fmi3Int64)
NO_SUCH_TYPE(UInt64, fmi3UInt64)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues)
{
    GUARD(instance, g);
    if (!scalars(g, "fmi3GetBinary", nvr, nValues))
        return fmi3Error;
    return no_such_type(instance, "fmi3GetBinary", "Binary", 0, vr, nvr, valueSizes && values ? values : NULL);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    GUARD(instance, g);
    if (!scalars(g, "fmi3SetBinary", nvr, nValues))
        return fmi3Error;
    return no_such_type(instance, "fmi3SetBinary", "Binary", 1, vr, nvr, valueSizes && values ? values : NULL);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[])
{
    return no_such_type(instance, "fmi3GetClock", "Clock", 0, vr, nvr, values);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[])
{
    return no_such_type(instance, "fmi3SetClock", "Clock", 1, vr, nvr, values);
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    pc_status status;
    double t = currentCommunicationPoint, h = communicationStepSize;
    GUARD(instance, g);
    (void) noSetFMUStatePriorToCurrentPoint;
    if (!pc_begin_step(g, t, h))
        return fmi3Error;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return pc_refuse(g, "fmi3DoStep: eventHandlingNeeded, terminateSimulation, earlyReturn and "
                         "lastSuccessfulTime must not be NULL"), fmi3Error;
    status = pc_instance_step(g, t, h);
    *eventHandlingNeeded = fmi3False;
    *earlyReturn = fmi3False;
    *terminateSimulation = g->terminate_requested ? fmi3True : fmi3False;
    *lastSuccessfulTime = status <= PC_STATUS_WARNING ? t + h : t;
    return FMI3(status);
}

/* FMU states (fmu_state.h): canGetAndSetFMUState and canSerializeFMUState are true. */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    GUARD(instance, g);
    return FMI3(pc_state_get(g, "fmi3GetFMUState", FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    GUARD(instance, g);
    return FMI3(pc_state_set(g, "fmi3SetFMUState", FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    GUARD(instance, g);
    return FMI3(pc_state_free(g, "fmi3FreeFMUState", FMUState));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    GUARD(instance, g);
    return FMI3(pc_state_size(g, "fmi3SerializedFMUStateSize", FMUState, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size)
{
    GUARD(instance, g);
    return FMI3(pc_state_serialize(g, "fmi3SerializeFMUState", FMUState, serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    GUARD(instance, g);
    return FMI3(pc_state_deserialize(g, "fmi3DeserializeFMUState", serializedState, size, FMUState));
}

/* A capability these FMUs do not have: one message, fmi3Error, the state stays (a host may probe). */
#define UNSUPPORTED(function, why, params)                                                                       \
    fmi3Status function params { return FMI3(pc_unsupported(instance, #function, why)); }

#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wunused-parameter" /* the arguments of a function that only refuses */
#endif

UNSUPPORTED(fmi3GetNumberOfVariableDependencies, "providesPerElementDependencies is false: read the ModelStructure",
            (fmi3Instance instance, fmi3ValueReference valueReference, size_t *nDependencies))
UNSUPPORTED(fmi3GetVariableDependencies, "providesPerElementDependencies is false: read the ModelStructure",
            (fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
             fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
             fmi3DependencyKind dependencyKinds[], size_t nDependencies))
UNSUPPORTED(fmi3GetDirectionalDerivative, "providesDirectionalDerivatives is false",
            (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
             const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
             fmi3Float64 sensitivity[], size_t nSensitivity))
UNSUPPORTED(fmi3GetAdjointDerivative, "providesAdjointDerivatives is false",
            (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
             const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
             fmi3Float64 sensitivity[], size_t nSensitivity))
UNSUPPORTED(fmi3EnterConfigurationMode, "this FMU has no structural parameters", (fmi3Instance instance))
UNSUPPORTED(fmi3ExitConfigurationMode, "this FMU has no structural parameters", (fmi3Instance instance))
UNSUPPORTED(fmi3GetIntervalDecimal, NO_CLOCKS,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
             fmi3IntervalQualifier qualifiers[]))
UNSUPPORTED(fmi3GetIntervalFraction, NO_CLOCKS,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
             fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]))
UNSUPPORTED(fmi3GetShiftDecimal, NO_CLOCKS,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[]))
UNSUPPORTED(fmi3GetShiftFraction, NO_CLOCKS,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
             fmi3UInt64 resolutions[]))
UNSUPPORTED(fmi3SetIntervalDecimal, NO_CLOCKS,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 intervals[]))
UNSUPPORTED(fmi3SetIntervalFraction, NO_CLOCKS,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
             const fmi3UInt64 resolutions[]))
UNSUPPORTED(fmi3SetShiftDecimal, NO_CLOCKS,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[]))
UNSUPPORTED(fmi3SetShiftFraction, NO_CLOCKS,
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
             const fmi3UInt64 resolutions[]))
UNSUPPORTED(fmi3EvaluateDiscreteStates, "hasEventMode is false: there are no discrete states to evaluate",
            (fmi3Instance instance))
#if !PC_MODEL_EXCHANGE
UNSUPPORTED(fmi3UpdateDiscreteStates, "hasEventMode is false: there is no event iteration",
            (fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate, fmi3Boolean *terminateSimulation,
             fmi3Boolean *nominalsOfContinuousStatesChanged, fmi3Boolean *valuesOfContinuousStatesChanged,
             fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime))
UNSUPPORTED(fmi3EnterContinuousTimeMode, NO_ME, (fmi3Instance instance))
UNSUPPORTED(fmi3CompletedIntegratorStep, NO_ME,
            (fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *enterEventMode,
             fmi3Boolean *terminateSimulation))
UNSUPPORTED(fmi3SetTime, NO_ME, (fmi3Instance instance, fmi3Float64 time))
UNSUPPORTED(fmi3SetContinuousStates, NO_ME, (fmi3Instance instance, const fmi3Float64 x[], size_t nx))
UNSUPPORTED(fmi3GetContinuousStateDerivatives, NO_ME, (fmi3Instance instance, fmi3Float64 dx[], size_t nx))
UNSUPPORTED(fmi3GetEventIndicators, NO_ME, (fmi3Instance instance, fmi3Float64 z[], size_t nz))
UNSUPPORTED(fmi3GetContinuousStates, NO_ME, (fmi3Instance instance, fmi3Float64 x[], size_t nx))
UNSUPPORTED(fmi3GetNominalsOfContinuousStates, NO_ME, (fmi3Instance instance, fmi3Float64 x[], size_t nx))
UNSUPPORTED(fmi3GetNumberOfEventIndicators, NO_ME, (fmi3Instance instance, size_t *nz))
UNSUPPORTED(fmi3GetNumberOfContinuousStates, NO_ME, (fmi3Instance instance, size_t *nx))
#endif
UNSUPPORTED(fmi3GetOutputDerivatives, "maxOutputDerivativeOrder is 0",
            (fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 orders[],
             fmi3Float64 values[], size_t nValues))
UNSUPPORTED(fmi3ActivateModelPartition, "this is a co-simulation FMU: no scheduled execution",
            (fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime))

#if PC_MODEL_EXCHANGE
/* ---- Model Exchange (FMI 3.0 chapter 3): the FMI 2.0 front end's calls of the same core (fmi2_wrapper.c). */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    CALL(instance, fmi3EnterContinuousTimeMode, PC_CALL_ENTER_CONTINUOUS);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    GUARD(instance, g);
    return pc_begin_time(g, "fmi3SetTime", time) ? FMI3(pc_instance_set_time(g, time)) : fmi3Error;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    pc_event_info info;
    pc_status status;
    int all = discreteStatesNeedUpdate && terminateSimulation && nominalsOfContinuousStatesChanged
        && valuesOfContinuousStatesChanged && nextEventTimeDefined && nextEventTime;
    GUARD(instance, g);
    status = pc_instance_event_update(g, "fmi3UpdateDiscreteStates", all ? &info : NULL);
    if (status <= PC_STATUS_WARNING) {
        *discreteStatesNeedUpdate = info.discrete_states_needed != 0;
        *terminateSimulation = info.terminate != 0;
        *nominalsOfContinuousStatesChanged = info.nominals_changed != 0;
        *valuesOfContinuousStatesChanged = info.values_changed != 0;
        *nextEventTimeDefined = info.next_time_defined != 0;
        *nextEventTime = info.next_time;
    }
    return FMI3(status);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    int enter = 0, terminate = 0;
    pc_status status;
    GUARD(instance, g);
    (void) noSetFMUStatePriorToCurrentPoint;
    status = pc_instance_completed_step(g, "fmi3CompletedIntegratorStep", enterEventMode ? &enter : NULL,
                                        terminateSimulation ? &terminate : NULL);
    if (status <= PC_STATUS_WARNING)
        *enterEventMode = enter != 0, *terminateSimulation = terminate != 0;
    return FMI3(status);
}

#define VECTOR(name, which, array_type) \
    fmi3Status name(fmi3Instance instance, array_type x[], size_t n) \
    { \
        GUARD(instance, g); \
        return FMI3(pc_instance_vector(g, #name, which, (double *) x, n)); \
    }
VECTOR(fmi3SetContinuousStates, PC_X_SET_STATES, const fmi3Float64)
VECTOR(fmi3GetContinuousStates, PC_X_STATES, fmi3Float64)
VECTOR(fmi3GetContinuousStateDerivatives, PC_X_DERIVATIVES, fmi3Float64)
VECTOR(fmi3GetEventIndicators, PC_X_EVENT_INDICATORS, fmi3Float64)
VECTOR(fmi3GetNominalsOfContinuousStates, PC_X_NOMINALS, fmi3Float64)

/* The sizes of the vectors (Instantiated and Event Mode of a Model Exchange instance; a co-simulation
 * one has none). */
static fmi3Status number_of(fmi3Instance instance, const char *function, size_t *n, size_t value)
{
    GUARD(instance, g);
    if (!g->model_exchange)
        return FMI3(pc_unsupported(instance, function, NO_ME));
    if (!pc_begin(g, function, PC_CALL_NUMBER_OF))
        return fmi3Error;
    if (!n)
        return pc_refuse(g, "%s: the result pointer is NULL", function), fmi3Error;
    *n = value;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    return number_of(instance, "fmi3GetNumberOfEventIndicators", nEventIndicators, PC_NZ);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    return number_of(instance, "fmi3GetNumberOfContinuousStates", nContinuousStates, PC_NX);
}
#endif
