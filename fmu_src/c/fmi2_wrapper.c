/* The FMI 2.0 front end of every native pneucosim FMU, once, co-simulation and (for a model with
 * PC_MODEL_EXCHANGE) Model Exchange in the same binary: each entry point checks the
 * instance and its state through the guard (guard.h), makes one call of the instance core (instance.c,
 * model.h) and maps the status. What it shares with the loaders is in fmi2_front.h.
 * Compiled together with one model file and the model's generated pc_variables.h and pc_model_id.h.
 */
#include <string.h>

#include "fmi2_front.h"
#include "model.h"

#define FMI2(status) PC_FMI2(status)
/* The guard, the state (pc_begin), the core's part of the call (pc_instance_run), its status mapped. */
#define CALL(c, function, call) \
    PC_FMI2_GUARD(c, g); \
    return pc_begin(g, #function, call) ? FMI2(pc_instance_run(g, call)) : fmi2Error

static pc_status pc_fmi2_access(pc_guard *g, const char *function, pc_type type, int set, const pc_vr vr[],
                                size_t nvr, void *values)
{
    return pc_instance_access(g, function, type, set, vr, nvr, values);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    pc_instance *m = pc_instance_new(instanceName, &PC_FMI2_DIALECT, PC_FMI2_SINK(functions),
                                     PC_FMI2_ENVIRONMENT(functions), loggingOn, fmuType == fmi2ModelExchange);
    (void) fmuResourceLocation, (void) visible;
    return m ? pc_instance_finish(m, "fmi2Instantiate", pc_fmi2_instantiate_problem(fmuType, fmuGUID,
                                                                                   PC_MODEL_EXCHANGE)) : NULL;
}

void fmi2FreeInstance(fmi2Component c) { pc_instance_free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    PC_FMI2_GUARD(c, g);
    return pc_set_debug_logging(g, "fmi2SetDebugLogging", loggingOn, nCategories, categories) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    PC_FMI2_GUARD(c, g);
    (void) toleranceDefined, (void) tolerance, (void) stopTimeDefined, (void) stopTime;
    return pc_begin_at(g, "fmi2SetupExperiment", PC_CALL_SETUP, startTime) ? FMI2(pc_instance_run(g, PC_CALL_SETUP))
                                                                             : fmi2Error;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { CALL(c, fmi2EnterInitializationMode, PC_CALL_ENTER_INIT); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { CALL(c, fmi2ExitInitializationMode, PC_CALL_EXIT_INIT); }
fmi2Status fmi2Terminate(fmi2Component c) { CALL(c, fmi2Terminate, PC_CALL_TERMINATE); }
fmi2Status fmi2Reset(fmi2Component c) { CALL(c, fmi2Reset, PC_CALL_RESET); }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    PC_FMI2_GUARD(c, g);
    (void) noSetFMUStatePriorToCurrentPoint;
    return pc_begin_step(g, currentCommunicationPoint, communicationStepSize)
        ? FMI2(pc_instance_step(g, currentCommunicationPoint, communicationStepSize)) : fmi2Error;
}

/* FMU states (fmu_state.h): canGetAndSetFMUstate and canSerializeFMUstate are true. */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    PC_FMI2_GUARD(c, g);
    return FMI2(pc_state_get(g, "fmi2GetFMUstate", FMUstate));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    PC_FMI2_GUARD(c, g);
    return FMI2(pc_state_set(g, "fmi2SetFMUstate", FMUstate));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    PC_FMI2_GUARD(c, g);
    return FMI2(pc_state_free(g, "fmi2FreeFMUstate", FMUstate));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    PC_FMI2_GUARD(c, g);
    return FMI2(pc_state_size(g, "fmi2SerializedFMUstateSize", FMUstate, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    PC_FMI2_GUARD(c, g);
    return FMI2(pc_state_serialize(g, "fmi2SerializeFMUstate", FMUstate, (unsigned char *) serializedState, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    PC_FMI2_GUARD(c, g);
    return FMI2(pc_state_deserialize(g, "fmi2DeSerializeFMUstate", (const unsigned char *) serializedState, size,
                                     FMUstate));
}

#if PC_MODEL_EXCHANGE
/* ---- Model Exchange (FMI 2.0 chapter 3): the same checks through the guard, one call of the core. */
fmi2Status fmi2EnterEventMode(fmi2Component c) { CALL(c, fmi2EnterEventMode, PC_CALL_ENTER_EVENT); }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    CALL(c, fmi2EnterContinuousTimeMode, PC_CALL_ENTER_CONTINUOUS);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    PC_FMI2_GUARD(c, g);
    return pc_begin_time(g, "fmi2SetTime", time) ? FMI2(pc_instance_set_time(g, time)) : fmi2Error;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    pc_event_info info;
    pc_status status;
    PC_FMI2_GUARD(c, g);
    status = pc_instance_event_update(g, "fmi2NewDiscreteStates", eventInfo ? &info : NULL);
    if (status <= PC_STATUS_WARNING) {
        eventInfo->newDiscreteStatesNeeded = info.discrete_states_needed ? fmi2True : fmi2False;
        eventInfo->terminateSimulation = info.terminate ? fmi2True : fmi2False;
        eventInfo->nominalsOfContinuousStatesChanged = info.nominals_changed ? fmi2True : fmi2False;
        eventInfo->valuesOfContinuousStatesChanged = info.values_changed ? fmi2True : fmi2False;
        eventInfo->nextEventTimeDefined = info.next_time_defined ? fmi2True : fmi2False;
        eventInfo->nextEventTime = info.next_time;
    }
    return FMI2(status);
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    PC_FMI2_GUARD(c, g);
    (void) noSetFMUStatePriorToCurrentPoint;
    return FMI2(pc_instance_completed_step(g, "fmi2CompletedIntegratorStep", enterEventMode, terminateSimulation));
}

#define VECTOR(name, which, array_type) \
    fmi2Status name(fmi2Component c, array_type x[], size_t n) \
    { \
        PC_FMI2_GUARD(c, g); \
        return FMI2(pc_instance_vector(g, #name, which, (double *) x, n)); \
    }
VECTOR(fmi2SetContinuousStates, PC_X_SET_STATES, const fmi2Real)
VECTOR(fmi2GetContinuousStates, PC_X_STATES, fmi2Real)
VECTOR(fmi2GetDerivatives, PC_X_DERIVATIVES, fmi2Real)
VECTOR(fmi2GetEventIndicators, PC_X_EVENT_INDICATORS, fmi2Real)
VECTOR(fmi2GetNominalsOfContinuousStates, PC_X_NOMINALS, fmi2Real)
#endif
