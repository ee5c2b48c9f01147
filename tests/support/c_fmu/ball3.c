/* The FMI 3.0 Model Exchange twin of ball.c for the tests (tests/support/cfmu.py builds it with build_ball3):
 * the same bouncing ball beside the same lag, the model itself taken unchanged from ball.c (included below),
 * under FMI 3.0's ME calling conventions, so that the master's FMI 3.0 ME path (fmi/exchange.py,
 * FMI3Exchange) is checked against the same hand solutions as its FMI 2.0 one.
 *
 *   Float64 h, v, der(h), der(v), x, der(x), u, g, e, v_min, kick, t_kick, h0   vr 0 .. 12, as ball.c's Reals
 *           time   the independent variable, vr 13
 *   Int32   bounces, stop_after, fail_after   vr 20, 21, 22 (ball.c's Integers 0, 1, 2)
 *
 * fmi3UpdateDiscreteStates is ball.c's fmi2NewDiscreteStates, its flags passed on; the FMU's log messages
 * (ball.c's fmi2 logger) go to the fmi3 logMessage callback. Functions a host does not call here return
 * fmi3Error.
 */
#include <stdbool.h>
#include <stdint.h>

#include "ball.c"

enum { OK = 0, ERROR = 3, TIME_VR = 13, INT_VR = 20 };

typedef void (*LogMessage)(void *env, int status, const char *category, const char *message);
typedef struct {
    void *env;
    LogMessage log;
} Host;

static void forward(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...)
{
    Host *host = env;
    (void) name;
    if (host->log)
        host->log(host->env, (int) status, category, message);
}

const char *fmi3GetVersion(void) { return "3.0"; }

void *fmi3InstantiateModelExchange(const char *name, const char *token, const char *location, bool visible,
                                   bool logging, void *env, LogMessage log)
{
    Host *host = calloc(1, sizeof *host);
    fmi2CallbackFunctions cb = {forward, calloc, free, NULL, host};
    void *c;
    if (!host)
        return NULL;
    host->env = env, host->log = log;
    c = fmi2Instantiate(name, fmi2ModelExchange, token, location, &cb, visible, logging);
    if (!c)
        free(host);
    return c;
}

void fmi3FreeInstance(void *c)
{
    if (c)
        free(((Ball *) c)->cb.componentEnvironment);
    fmi2FreeInstance(c);
}

int fmi3SetDebugLogging(void *c, bool on, size_t n, const char *const categories[])
{
    return fmi2SetDebugLogging(c, on, n, categories);
}

int fmi3EnterInitializationMode(void *c, bool tolerance_defined, double tolerance, double start, bool stop_defined,
                                double stop)
{
    fmi2SetupExperiment(c, tolerance_defined, tolerance, start, stop_defined, stop);
    return fmi2EnterInitializationMode(c);
}

int fmi3ExitInitializationMode(void *c) { return fmi2ExitInitializationMode(c); }
int fmi3Terminate(void *c) { return fmi2Terminate(c); }

int fmi3GetFloat64(void *c, const unsigned vr[], size_t n, double v[], size_t nv)
{
    if (n != nv)
        return ERROR;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == TIME_VR)
            v[i] = ((Ball *) c)->time;
        else if (fmi2GetReal(c, &vr[i], 1, &v[i]) != fmi2OK)
            return ERROR;
    }
    return OK;
}

int fmi3SetFloat64(void *c, const unsigned vr[], size_t n, const double v[], size_t nv)
{
    return n != nv ? ERROR : fmi2SetReal(c, vr, n, v);
}

int fmi3GetInt32(void *c, const unsigned vr[], size_t n, int32_t v[], size_t nv)
{
    if (n != nv)
        return ERROR;
    for (size_t i = 0; i < n; i++) {
        fmi2ValueReference r = vr[i] - INT_VR;
        fmi2Integer value;
        if (vr[i] < INT_VR || fmi2GetInteger(c, &r, 1, &value) != fmi2OK)
            return ERROR;
        v[i] = value;
    }
    return OK;
}

int fmi3SetInt32(void *c, const unsigned vr[], size_t n, const int32_t v[], size_t nv)
{
    if (n != nv)
        return ERROR;
    for (size_t i = 0; i < n; i++) {
        fmi2ValueReference r = vr[i] - INT_VR;
        fmi2Integer value = v[i];
        if (vr[i] < INT_VR || fmi2SetInteger(c, &r, 1, &value) != fmi2OK)
            return ERROR;
    }
    return OK;
}

/* ---- Model Exchange */
int fmi3EnterEventMode(void *c) { return fmi2EnterEventMode(c); }
int fmi3EnterContinuousTimeMode(void *c) { return fmi2EnterContinuousTimeMode(c); }
int fmi3SetTime(void *c, double t) { return fmi2SetTime(c, t); }
int fmi3SetContinuousStates(void *c, const double x[], size_t nx) { return fmi2SetContinuousStates(c, x, nx); }
int fmi3GetContinuousStates(void *c, double x[], size_t nx) { return fmi2GetContinuousStates(c, x, nx); }
int fmi3GetContinuousStateDerivatives(void *c, double dx[], size_t nx) { return fmi2GetDerivatives(c, dx, nx); }
int fmi3GetEventIndicators(void *c, double z[], size_t nz) { return fmi2GetEventIndicators(c, z, nz); }
int fmi3GetNominalsOfContinuousStates(void *c, double x[], size_t nx)
{
    return fmi2GetNominalsOfContinuousStates(c, x, nx);
}

int fmi3GetNumberOfContinuousStates(void *c, size_t *n) { (void) c; *n = 3; return OK; }
int fmi3GetNumberOfEventIndicators(void *c, size_t *n) { (void) c; *n = 1; return OK; }

int fmi3UpdateDiscreteStates(void *c, bool *needed, bool *terminate, bool *nominals_changed, bool *values_changed,
                             bool *next_defined, double *next_time)
{
    fmi2EventInfo info;
    int status = fmi2NewDiscreteStates(c, &info);
    *needed = info.newDiscreteStatesNeeded, *terminate = info.terminateSimulation;
    *nominals_changed = info.nominalsOfContinuousStatesChanged;
    *values_changed = info.valuesOfContinuousStatesChanged;
    *next_defined = info.nextEventTimeDefined, *next_time = info.nextEventTime;
    return status;
}

int fmi3CompletedIntegratorStep(void *c, bool no_prior, bool *event, bool *terminate)
{
    fmi2Boolean e, t;
    int status = fmi2CompletedIntegratorStep(c, no_prior, &e, &t);
    *event = e, *terminate = t;
    return status;
}

#define STUB(f) int f(void) { return ERROR; }
STUB(fmi3InstantiateCoSimulation) STUB(fmi3InstantiateScheduledExecution) STUB(fmi3Reset) STUB(fmi3GetFloat32)
STUB(fmi3GetInt8) STUB(fmi3GetUInt8) STUB(fmi3GetInt16) STUB(fmi3GetUInt16) STUB(fmi3GetUInt32) STUB(fmi3GetInt64)
STUB(fmi3GetUInt64) STUB(fmi3GetBoolean) STUB(fmi3GetString) STUB(fmi3GetBinary) STUB(fmi3GetClock)
STUB(fmi3SetFloat32) STUB(fmi3SetInt8) STUB(fmi3SetUInt8) STUB(fmi3SetInt16) STUB(fmi3SetUInt16)
STUB(fmi3SetUInt32) STUB(fmi3SetInt64) STUB(fmi3SetUInt64) STUB(fmi3SetBoolean) STUB(fmi3SetString)
STUB(fmi3SetBinary) STUB(fmi3SetClock) STUB(fmi3GetNumberOfVariableDependencies) STUB(fmi3GetVariableDependencies)
STUB(fmi3GetFMUState) STUB(fmi3SetFMUState) STUB(fmi3FreeFMUState) STUB(fmi3SerializedFMUStateSize)
STUB(fmi3SerializeFMUState) STUB(fmi3DeserializeFMUState) STUB(fmi3GetDirectionalDerivative)
STUB(fmi3GetAdjointDerivative) STUB(fmi3EnterConfigurationMode) STUB(fmi3ExitConfigurationMode)
STUB(fmi3GetIntervalDecimal) STUB(fmi3GetIntervalFraction) STUB(fmi3GetShiftDecimal) STUB(fmi3GetShiftFraction)
STUB(fmi3SetIntervalDecimal) STUB(fmi3SetIntervalFraction) STUB(fmi3SetShiftDecimal) STUB(fmi3SetShiftFraction)
STUB(fmi3EvaluateDiscreteStates) STUB(fmi3EnterStepMode) STUB(fmi3GetOutputDerivatives) STUB(fmi3DoStep)
STUB(fmi3ActivateModelPartition)
