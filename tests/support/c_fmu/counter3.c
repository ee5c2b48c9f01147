/* A tiny FMI 3.0 co-simulation FMU in plain C for the tests (tests/support/cfmu.py builds it with
 * build_counter3): the FMI 3.0 twin of counter.c, counting its steps, with outputs of three types:
 *
 *   Float64  time (independent, vr 0)
 *   Float64  x (output, vr 1)        the time at the end of the last completed step (t0 before any)
 *   Int32    counter (output, vr 2)  the number of completed steps
 *   Boolean  odd (output, vr 3)      counter is odd
 *   Boolean  even (output, vr 4)     counter is even (next to odd: fmi3Boolean is one byte, not an int)
 *
 * Only the functions a host calls here are written, against FMI 3.0's calling conventions; every
 * other fmi3 function (which fmpy looks up on loading) is a stub that returns fmi3Error.
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

typedef struct {
    double t;
    int32_t counter;
} Counter;

enum { OK = 0, ERROR = 3 };

const char *fmi3GetVersion(void) { return "3.0"; }

void *fmi3InstantiateCoSimulation(const char *name, const char *token, const char *location, bool visible,
                                  bool logging, bool event_mode, bool early_return, const unsigned *required,
                                  size_t n_required, void *env, void *logger, void *intermediate)
{
    (void) name; (void) token; (void) location; (void) visible; (void) logging; (void) early_return;
    (void) required; (void) n_required; (void) env; (void) logger; (void) intermediate;
    return event_mode ? NULL : calloc(1, sizeof(Counter));
}

void fmi3FreeInstance(void *c) { free(c); }

int fmi3EnterInitializationMode(void *c, bool tolerance_defined, double tolerance, double start, bool stop_defined,
                                double stop)
{
    (void) tolerance_defined; (void) tolerance; (void) stop_defined; (void) stop;
    ((Counter *) c)->t = start;
    return OK;
}

int fmi3ExitInitializationMode(void *c) { (void) c; return OK; }
int fmi3Terminate(void *c) { (void) c; return OK; }
int fmi3SetDebugLogging(void *c, bool on, size_t n, const char *const categories[])
{
    (void) c; (void) on; (void) n; (void) categories;
    return OK;
}

int fmi3DoStep(void *c, double t, double h, bool no_prior, bool *event_needed, bool *terminate, bool *early,
               double *last)
{
    Counter *s = c;
    (void) t; (void) no_prior;
    s->t = t + h;
    s->counter++;
    *event_needed = *terminate = *early = false;
    *last = s->t;
    return OK;
}

int fmi3GetFloat64(void *c, const unsigned vr[], size_t n, double v[], size_t nv)
{
    if (n != nv)
        return ERROR;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] > 1)
            return ERROR;
        v[i] = ((Counter *) c)->t;
    }
    return OK;
}

int fmi3GetInt32(void *c, const unsigned vr[], size_t n, int32_t v[], size_t nv)
{
    if (n != nv)
        return ERROR;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 2)
            return ERROR;
        v[i] = ((Counter *) c)->counter;
    }
    return OK;
}

int fmi3GetBoolean(void *c, const unsigned vr[], size_t n, bool v[], size_t nv)
{
    if (n != nv)
        return ERROR;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 3 && vr[i] != 4)
            return ERROR;
        v[i] = (((Counter *) c)->counter % 2 == 1) == (vr[i] == 3);
    }
    return OK;
}

#define STUB(f) int f(void) { return ERROR; }
STUB(fmi3InstantiateModelExchange) STUB(fmi3InstantiateScheduledExecution) STUB(fmi3EnterEventMode)
STUB(fmi3Reset) STUB(fmi3GetFloat32) STUB(fmi3GetInt8) STUB(fmi3GetUInt8) STUB(fmi3GetInt16) STUB(fmi3GetUInt16)
STUB(fmi3GetUInt32) STUB(fmi3GetInt64) STUB(fmi3GetUInt64) STUB(fmi3GetString) STUB(fmi3GetBinary)
STUB(fmi3GetClock) STUB(fmi3SetFloat32) STUB(fmi3SetFloat64) STUB(fmi3SetInt8) STUB(fmi3SetUInt8)
STUB(fmi3SetInt16) STUB(fmi3SetUInt16) STUB(fmi3SetInt32) STUB(fmi3SetUInt32) STUB(fmi3SetInt64)
STUB(fmi3SetUInt64) STUB(fmi3SetBoolean) STUB(fmi3SetString) STUB(fmi3SetBinary) STUB(fmi3SetClock)
STUB(fmi3GetNumberOfVariableDependencies) STUB(fmi3GetVariableDependencies) STUB(fmi3GetFMUState)
STUB(fmi3SetFMUState) STUB(fmi3FreeFMUState) STUB(fmi3SerializedFMUStateSize) STUB(fmi3SerializeFMUState)
STUB(fmi3DeserializeFMUState) STUB(fmi3GetDirectionalDerivative) STUB(fmi3GetAdjointDerivative)
STUB(fmi3EnterConfigurationMode) STUB(fmi3ExitConfigurationMode) STUB(fmi3GetIntervalDecimal)
STUB(fmi3GetIntervalFraction) STUB(fmi3GetShiftDecimal) STUB(fmi3GetShiftFraction) STUB(fmi3SetIntervalDecimal)
STUB(fmi3SetIntervalFraction) STUB(fmi3SetShiftDecimal) STUB(fmi3SetShiftFraction)
STUB(fmi3EvaluateDiscreteStates) STUB(fmi3UpdateDiscreteStates) STUB(fmi3EnterContinuousTimeMode)
STUB(fmi3CompletedIntegratorStep) STUB(fmi3SetTime) STUB(fmi3SetContinuousStates)
STUB(fmi3GetContinuousStateDerivatives) STUB(fmi3GetEventIndicators) STUB(fmi3GetContinuousStates)
STUB(fmi3GetNominalsOfContinuousStates) STUB(fmi3GetNumberOfEventIndicators)
STUB(fmi3GetNumberOfContinuousStates) STUB(fmi3EnterStepMode) STUB(fmi3GetOutputDerivatives)
STUB(fmi3ActivateModelPartition)
