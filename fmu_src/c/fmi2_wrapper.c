/* The FMI 2.0 co-simulation entry points of every native pneucosim FMU, once: each checks the
 * instance and its state through fmi2_guard.h in one line, then calls the model (model.h).
 * Compiled together with one model file and the model's generated pc_variables.h and pc_model_id.h.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "pc_model_id.h"

/* The guard of c, or return fmi2Error from the calling function (a NULL or foreign component). */
#define GUARD(c, g) pc_guard *g = pc_guard_of(c); if (!g) return fmi2Error
/* ... and the call must be allowed in the current state. */
#define ENTER(c, g, m, function) GUARD(c, g); pc_instance *m = (pc_instance *) g; (void) m; \
    if (!pc_allowed(g, #function, PC_MASK_##function)) return fmi2Error

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    pc_instance *m = pc_instance_new(instanceName, functions, loggingOn);
    (void) fmuResourceLocation, (void) visible;
    if (!m)
        return NULL;
    return pc_instance_finish(m, "fmi2Instantiate", fmuType != fmi2CoSimulation
        ? PC_MODEL_IDENTIFIER " is a co-simulation FMU (fmuType must be fmi2CoSimulation)"
        : !fmuGUID || strcmp(fmuGUID, PC_GUID) != 0
        ? "fmuGUID does not match " PC_GUID " of this binary (another build of " PC_MODEL_IDENTIFIER "?)"
        : NULL);
}

void fmi2FreeInstance(fmi2Component c)
{
    pc_guard *g = pc_guard_of(c);
    if (!g)
        return;
    pc_instance_free(g);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    ENTER(c, g, m, fmi2SetDebugLogging);
    if (nCategories > 0 && !categories)
        return pc_refuse(g, "fmi2SetDebugLogging: nCategories = %lu but categories is NULL",
                         (unsigned long) nCategories), fmi2Error;
    g->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ENTER(c, g, m, fmi2SetupExperiment);
    (void) toleranceDefined, (void) tolerance, (void) stopTimeDefined, (void) stopTime;
    if (!pc_check_start(g, "fmi2SetupExperiment", startTime))
        return fmi2Error;
    g->start_time = g->next_time = startTime;
    pc_model_setup(m, startTime);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ENTER(c, g, m, fmi2EnterInitializationMode);
    g->state = PC_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    fmi2Status status;
    ENTER(c, g, m, fmi2ExitInitializationMode);
    status = pc_model_exit_initialization(m);
    if (status <= fmi2Warning) {
        g->state = PC_STEP_COMPLETE;
        g->next_time = g->start_time;
    }
    return pc_result(g, status);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    ENTER(c, g, m, fmi2Terminate);
    g->state = PC_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    ENTER(c, g, m, fmi2Reset);
    pc_instance_start(m);
    g->state = PC_INSTANTIATED;
    g->terminate_requested = 0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    GUARD(c, g);
    if (!pc_check_access(g, "fmi2GetReal", PC_REAL, 0, vr, nvr, value))
        return fmi2Error;
    for (size_t i = 0; i < nvr; i++)
        if (pc_model_get_real((pc_instance *) g, vr[i], &value[i]) != fmi2OK)
            return pc_result(g, fmi2Error);
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    GUARD(c, g);
    if (!pc_check_access(g, "fmi2GetInteger", PC_INTEGER, 0, vr, nvr, value))
        return fmi2Error;
    for (size_t i = 0; i < nvr; i++)
        value[i] = (fmi2Integer) ((pc_instance *) g)->value[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    GUARD(c, g);
    if (!pc_check_access(g, "fmi2GetBoolean", PC_BOOLEAN, 0, vr, nvr, value))
        return fmi2Error;
    for (size_t i = 0; i < nvr; i++)
        value[i] = ((pc_instance *) g)->value[vr[i]] != 0.0;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    GUARD(c, g);
    return pc_check_access(g, "fmi2GetString", PC_STRING, 0, vr, nvr, value) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    GUARD(c, g);
    if (!pc_check_access(g, "fmi2SetReal", PC_REAL, 1, vr, nvr, value))
        return fmi2Error;
    for (size_t i = 0; i < nvr; i++)
        ((pc_instance *) g)->value[vr[i]] = value[i];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    GUARD(c, g);
    if (!pc_check_access(g, "fmi2SetInteger", PC_INTEGER, 1, vr, nvr, value))
        return fmi2Error;
    for (size_t i = 0; i < nvr; i++)
        ((pc_instance *) g)->value[vr[i]] = value[i];
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    GUARD(c, g);
    if (!pc_check_access(g, "fmi2SetBoolean", PC_BOOLEAN, 1, vr, nvr, value))
        return fmi2Error;
    for (size_t i = 0; i < nvr; i++)
        ((pc_instance *) g)->value[vr[i]] = value[i];
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    GUARD(c, g);
    return pc_check_access(g, "fmi2SetString", PC_STRING, 1, vr, nvr, value) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    fmi2Status status;
    GUARD(c, g);
    (void) noSetFMUStatePriorToCurrentPoint;
    if (!pc_check_step(g, currentCommunicationPoint, communicationStepSize))
        return fmi2Error;
    status = pc_model_do_step((pc_instance *) g, currentCommunicationPoint, communicationStepSize);
    pc_after_step(g, currentCommunicationPoint, communicationStepSize, status);
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return pc_unsupported(c, "fmi2CancelStep", "fmi2DoStep never returns fmi2Pending: there is no step to cancel");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    GUARD(c, g);
    return pc_status_query(g, "fmi2GetStatus", s, (pc_type) -1, value);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    GUARD(c, g);
    return pc_status_query(g, "fmi2GetRealStatus", s, PC_REAL, value);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    GUARD(c, g);
    return pc_status_query(g, "fmi2GetIntegerStatus", s, PC_INTEGER, value);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    GUARD(c, g);
    return pc_status_query(g, "fmi2GetBooleanStatus", s, PC_BOOLEAN, value);
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    GUARD(c, g);
    return pc_status_query(g, "fmi2GetStringStatus", s, PC_STRING, value);
}

/* FMU states (fmu_state.h): canGetAndSetFMUstate and canSerializeFMUstate are true. */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    GUARD(c, g);
    return pc_state_get(g, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    GUARD(c, g);
    return pc_state_set(g, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    GUARD(c, g);
    return pc_state_free(g, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    GUARD(c, g);
    return pc_state_size(g, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    GUARD(c, g);
    return pc_state_serialize(g, "fmi2SerializeFMUstate", FMUstate, (unsigned char *) serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    GUARD(c, g);
    return pc_state_deserialize(g, "fmi2DeSerializeFMUstate", (const unsigned char *) serializedState, size,
                                FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void) vUnknown_ref, (void) nUnknown, (void) vKnown_ref, (void) nKnown, (void) dvKnown, (void) dvUnknown;
    return pc_unsupported(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void) vr, (void) nvr, (void) order, (void) value;
    return pc_unsupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false: inputs are held");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void) vr, (void) nvr, (void) order, (void) value;
    return pc_unsupported(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}
