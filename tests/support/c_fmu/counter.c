/* A tiny FMI 2.0 co-simulation FMU in plain C for the tests (tests/support/cfmu.py compiles it with the
 * system C compiler against fmpy's FMI 2.0 headers, writes its modelDescription.xml and zips both).
 *
 * It counts its steps, with outputs of the three numeric types, and can ask to stop:
 *
 *   Real     x (output, vr 0)        the time at the end of the last completed step (t0 before any)
 *   Real     u (input, vr 1)         any value
 *   Real     y (output, vr 2)        the u it saw at the start of the last completed step
 *   Real     stop_at (parameter, vr 3)  the first doStep with currentCommunicationPoint >= stop_at
 *                                    returns fmi2Discard (leaving the state as it was unless complete)
 *   Integer  counter (output, vr 0)  the number of completed steps
 *   Integer  mode (parameter, vr 1)  what fmi2GetBooleanStatus(fmi2Terminated) answers after that
 *                                    discard: 0 fmi2OK and fmi2True (the FMU asks to end the
 *                                    simulation, like the Reference FMU Stair), 1 fmi2OK and
 *                                    fmi2False, 2 fmi2Discard, 3 fmi2Error (each with a log line)
 *   Integer  complete (parameter, vr 2)  that discarded step: 0 not done, fmi2GetRealStatus(
 *                                    fmi2LastSuccessfulTime) answers its start t; 1 done first (x, y,
 *                                    counter as after any step) and the answer is t + h, as Stair's
 *                                    (it completes the step to 9 s, then asks to stop); 2 done first,
 *                                    but fmi2GetRealStatus fails (fmi2Error, with a log line)
 *   Boolean  odd (output, vr 0)      counter is odd
 *
 * Value references are per type, as FMI 2.0 allows (x, counter and odd all have vr 0).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    fmi2CallbackFunctions cb;
    char name[64];  /* a copy: the host's string lives only during fmi2Instantiate */
    double t, x, u, y, stop_at, last_ok;
    int counter, mode, complete, discarded;
} Counter;

static void say(Counter *c, fmi2Status status, const char *category, const char *message)
{
    if (c->cb.logger)
        c->cb.logger(c->cb.componentEnvironment, c->name, status, category, message);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    Counter *c;
    (void) location; (void) visible; (void) logging;
    if (type != fmi2CoSimulation || strcmp(guid, "{7b2ad1c4-5d0e-4c1b-9f7e-counter00001}") != 0)
        return NULL;
    c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->cb = *cb;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->stop_at = 1e300;
    return c;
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
    Counter *k = c;
    (void) tol_on; (void) tol; (void) stop_on; (void) stop;
    k->t = k->x = k->last_ok = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void) c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void) c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void) c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void) c; return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Counter *k = c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = k->x; break;
        case 1: v[i] = k->u; break;
        case 2: v[i] = k->y; break;
        case 3: v[i] = k->stop_at; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    Counter *k = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 1)
            k->u = v[i];
        else if (vr[i] == 3)
            k->stop_at = v[i];
        else
            return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    Counter *k = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] > 2)
            return fmi2Error;
        v[i] = vr[i] == 0 ? k->counter : vr[i] == 1 ? k->mode : k->complete;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    Counter *k = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 1)
            k->mode = v[i];
        else if (vr[i] == 2)
            k->complete = v[i];
        else
            return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    Counter *k = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0)
            return fmi2Error;
        v[i] = (k->counter % 2) == 1;
    }
    return fmi2OK;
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

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    Counter *k = c;
    int stop = t >= k->stop_at;
    (void) no_prior;
    if (stop && !k->complete) {
        char text[96];
        snprintf(text, sizeof text, "the counter stops at t=%g (stop_at=%g)", t, k->stop_at);
        say(k, fmi2Discard, "logStatusDiscard", text);
        k->discarded = 1;
        return fmi2Discard;
    }
    k->y = k->u;
    k->counter += 1;
    k->t = k->x = k->last_ok = t + h;
    if (stop) {
        char text[96];
        snprintf(text, sizeof text, "the counter did the step at t=%g and stops (stop_at=%g)", t, k->stop_at);
        say(k, fmi2Discard, "logStatusDiscard", text);
        k->discarded = 1;
        return fmi2Discard;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void) c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
{
    (void) c; (void) s; (void) v;
    return fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{
    Counter *k = c;
    if (s != fmi2LastSuccessfulTime)
        return fmi2Error;
    if (k->complete == 2) {
        say(k, fmi2Error, "logStatusError", "fmi2GetRealStatus: not supported");
        return fmi2Error;
    }
    *v = k->last_ok;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{
    (void) c; (void) s; (void) v;
    return fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{
    Counter *k = c;
    if (s != fmi2Terminated || !k->discarded) {
        say(k, fmi2Error, "logStatusError", "fmi2GetBooleanStatus: only fmi2Terminated after a discard");
        return fmi2Error;
    }
    switch (k->mode) {
    case 0: *v = fmi2True; return fmi2OK;
    case 1: *v = fmi2False; return fmi2OK;
    case 2:
        say(k, fmi2Discard, "logStatusDiscard", "fmi2GetBooleanStatus: no status to give");
        return fmi2Discard;
    default:
        say(k, fmi2Error, "logStatusError", "fmi2GetBooleanStatus: not supported");
        return fmi2Error;
    }
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{
    (void) c; (void) s; (void) v;
    return fmi2Error;
}

/* Not supported (canGetAndSetFMUstate etc. are false in the model description). */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void) c; (void) s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void) c; (void) s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void) c; (void) s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{
    (void) c; (void) s; (void) n;
    return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    (void) c; (void) s; (void) b; (void) n;
    return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{
    (void) c; (void) b; (void) n; (void) s;
    return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                        fmi2Real dz[])
{
    (void) c; (void) u; (void) nu; (void) z; (void) nz; (void) du; (void) dz;
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{
    (void) c; (void) vr; (void) n; (void) order; (void) v;
    return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[])
{
    (void) c; (void) vr; (void) n; (void) order; (void) v;
    return fmi2Error;
}
