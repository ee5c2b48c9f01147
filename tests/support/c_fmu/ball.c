/* A small FMI 2.0 Model Exchange FMU in plain C for the tests (tests/support/cfmu.py compiles it against
 * fmpy's FMI 2.0 headers and writes its modelDescription.xml): a bouncing ball beside a first-order lag,
 * whose trajectories are known by hand (tests/test_exchange_master.py).
 *
 *   states  h, v      the ball: h' = v, v' = -g; at h = 0 with v < 0 (a state event, indicator z0 = h)
 *                     v becomes -e*v, and when that is below v_min the ball rests (h = 0, v = 0, z0 = 1)
 *           x         the lag: x' = -x + u; at t = t_kick (a time event) x jumps by kick
 *   Real    h, v, x   outputs, vr 0, 1, 4;  der(h), der(v), der(x) vr 2, 3, 5
 *           u         input, vr 6
 *           g, e, v_min, kick, t_kick, h0   parameters, vr 7 .. 12 (h0: the start height)
 *   Integer bounces   output, vr 0: the bounces so far
 *           stop_after  parameter, vr 1: ask to terminate at that bounce (0: never)
 *           fail_after  parameter, vr 2: fmi2GetDerivatives fails (fmi2Error, a log line) after that
 *                       many bounces (0: never)
 *
 * It checks no call order: the master's tests check what it calls, not what the FMU refuses.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { H, V, DH, DV, X, DX, U, G, E, VMIN, KICK, TKICK, H0, NREAL };

typedef struct {
    fmi2CallbackFunctions cb;
    char name[64];
    double time, r[NREAL];
    int bounces, stop_after, fail_after, resting, kicked;
} Ball;

static void say(Ball *b, fmi2Status status, const char *message)
{
    if (b->cb.logger)
        b->cb.logger(b->cb.componentEnvironment, b->name, status, "logStatusError", message);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    static const double starts[NREAL] = {1, 0, 0, 0, 0, 0, 0, 9.81, 0.7, 0.1, 1, 1e300, 1};
    Ball *b;
    (void) location; (void) visible; (void) logging;
    if (type != fmi2ModelExchange || strcmp(guid, "{ball-0001}") != 0)
        return NULL;
    b = calloc(1, sizeof *b);
    if (!b)
        return NULL;
    b->cb = *cb;
    snprintf(b->name, sizeof b->name, "%s", name ? name : "");
    memcpy(b->r, starts, sizeof starts);
    return b;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[])
{
    (void) c; (void) on; (void) n; (void) cats;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_on, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_on, fmi2Real stop)
{
    (void) tol_on; (void) tol; (void) stop_on; (void) stop;
    ((Ball *) c)->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void) c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Ball *b = c;
    b->r[H] = b->r[H0], b->r[V] = 0.0;
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void) c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void) c; return fmi2Error; }

static void derivatives(Ball *b)
{
    b->r[DH] = b->resting ? 0.0 : b->r[V];
    b->r[DV] = b->resting ? 0.0 : -b->r[G];
    b->r[DX] = -b->r[X] + b->r[U];
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Ball *b = c;
    derivatives(b);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NREAL)
            return fmi2Error;
        v[i] = b->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    Ball *b = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < U || vr[i] >= NREAL)
            return fmi2Error;
        b->r[vr[i]] = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    Ball *b = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] > 2)
            return fmi2Error;
        v[i] = vr[i] == 0 ? b->bounces : vr[i] == 1 ? b->stop_after : b->fail_after;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    Ball *b = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 1)
            b->stop_after = v[i];
        else if (vr[i] == 2)
            b->fail_after = v[i];
        else
            return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    (void) c; (void) vr; (void) v;
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{
    (void) c; (void) vr; (void) v;
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    (void) c; (void) vr; (void) v;
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{
    (void) c; (void) vr; (void) v;
    return n ? fmi2Error : fmi2OK;
}

/* ---- Model Exchange */
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t)
{
    ((Ball *) c)->time = t;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    Ball *b = c;
    if (nx != 3)
        return fmi2Error;
    b->r[H] = x[0], b->r[V] = x[1], b->r[X] = x[2];
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    Ball *b = c;
    if (nx != 3)
        return fmi2Error;
    x[0] = b->r[H], x[1] = b->r[V], x[2] = b->r[X];
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    (void) c;
    for (size_t i = 0; i < nx; i++)
        x[i] = 1.0;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx)
{
    Ball *b = c;
    if (nx != 3)
        return fmi2Error;
    if (b->fail_after > 0 && b->bounces >= b->fail_after) {
        say(b, fmi2Error, "the ball broke");
        return fmi2Error;
    }
    derivatives(b);
    dx[0] = b->r[DH], dx[1] = b->r[DV], dx[2] = b->r[DX];
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz)
{
    Ball *b = c;
    if (nz != 1)
        return fmi2Error;
    z[0] = b->resting ? 1.0 : b->r[H];
    return fmi2OK;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) { (void) c; return fmi2OK; }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void) c; return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    Ball *b = c;
    memset(info, 0, sizeof *info);
    if (!b->resting && b->r[H] <= 0.0 && b->r[V] < 0.0) {
        b->bounces += 1;
        b->r[H] = 0.0;
        b->r[V] = -b->r[E] * b->r[V];
        if (b->r[V] < b->r[VMIN])
            b->resting = 1, b->r[V] = 0.0;
        info->valuesOfContinuousStatesChanged = fmi2True;
    }
    if (!b->kicked && b->time >= b->r[TKICK] * (1.0 - 1e-12)) {
        b->kicked = 1;
        b->r[X] += b->r[KICK];
        info->valuesOfContinuousStatesChanged = fmi2True;
    }
    info->nextEventTimeDefined = !b->kicked && b->r[TKICK] < 1e300;
    info->nextEventTime = b->r[TKICK];
    info->terminateSimulation = b->stop_after > 0 && b->bounces >= b->stop_after;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_prior, fmi2Boolean *event,
                                       fmi2Boolean *terminate)
{
    (void) c; (void) no_prior;
    *event = fmi2False, *terminate = fmi2False;
    return fmi2OK;
}

/* ---- not supported (canGetAndSetFMUstate etc. are false in the model description) */
#define REFUSED(decl) decl { return fmi2Error; }
#define UNUSED __attribute__((unused))
REFUSED(fmi2Status fmi2GetFMUstate(fmi2Component c UNUSED, fmi2FMUstate *s UNUSED))
REFUSED(fmi2Status fmi2SetFMUstate(fmi2Component c UNUSED, fmi2FMUstate s UNUSED))
REFUSED(fmi2Status fmi2FreeFMUstate(fmi2Component c UNUSED, fmi2FMUstate *s UNUSED))
REFUSED(fmi2Status fmi2SerializedFMUstateSize(fmi2Component c UNUSED, fmi2FMUstate s UNUSED, size_t *n UNUSED))
REFUSED(fmi2Status fmi2SerializeFMUstate(fmi2Component c UNUSED, fmi2FMUstate s UNUSED, fmi2Byte b[] UNUSED,
                                         size_t n UNUSED))
REFUSED(fmi2Status fmi2DeSerializeFMUstate(fmi2Component c UNUSED, const fmi2Byte b[] UNUSED, size_t n UNUSED,
                                           fmi2FMUstate *s UNUSED))
REFUSED(fmi2Status fmi2GetDirectionalDerivative(fmi2Component c UNUSED, const fmi2ValueReference u[] UNUSED,
                                                size_t nu UNUSED, const fmi2ValueReference z[] UNUSED,
                                                size_t nz UNUSED, const fmi2Real du[] UNUSED, fmi2Real dz[] UNUSED))
