/* A stand-in for pythonfmu's win64 binary (<id>.pythonfmu.dll), for the misuse fuzzer under wine: no
 * Windows CPython can run here, so the win64 loader's guard is tested in front of this instead. It
 * behaves like a model that keeps the values it is given (starting from the model's start values,
 * pc_variables.h) and whose steps always succeed, and it aborts the process on every call that
 * pythonfmu would crash on or that the guard must never let through (a foreign or NULL component,
 * NULL arrays, unknown or mistyped value references, non-finite values and steps, the functions the
 * guard answers itself): a call the guard misses shows as a crash.
 * tests/test_misuse.py cross-compiles it per model with mingw-w64.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "pc_variables.h"

#define MAGIC 0x66616b65u

typedef struct {
    unsigned magic;
    double value[PC_N_VARIABLES];
} Fake;

static Fake *fake(fmi2Component c)
{
    Fake *f = c;
    if (!f || f->magic != MAGIC)
        abort();
    return f;
}

static Fake *starts(Fake *f)
{
    for (size_t i = 0; i < PC_N_VARIABLES; i++)
        f->value[i] = pc_variables[i].start;
    return f;
}

static Fake *access(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const void *value, pc_type type)
{
    Fake *f = fake(c);
    if (nvr && (!vr || !value))
        abort();
    for (size_t i = 0; i < nvr; i++)
        if (vr[i] >= PC_N_VARIABLES || pc_variables[vr[i]].type != type)
            abort();
    return f;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String uri,
                                          const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                          fmi2Boolean logging)
{
    Fake *f;
    (void) visible, (void) logging;
    if (!name || type != fmi2CoSimulation || !guid || !uri || strncmp(uri, "file:///", 8) || !functions
        || !functions->logger)
        abort();
    if (!(f = calloc(1, sizeof *f)))
        return NULL;
    f->magic = MAGIC;
    return starts(f);
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    fake(c)->magic = 0;
    free(c);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[])
{
    (void) on;
    fake(c);
    if (n && !categories)
        abort();
    for (size_t i = 0; i < n; i++)
        if (!categories[i])
            abort();
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                                           fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop)
{
    (void) tolerance_defined, (void) tolerance, (void) stop_defined, (void) stop;
    fake(c);
    return isfinite(start) ? fmi2OK : (abort(), fmi2Fatal);
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) { fake(c); return fmi2OK; }
FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) { fake(c); return fmi2OK; }
FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) { fake(c); return fmi2OK; }
FMI2_Export fmi2Status fmi2Reset(fmi2Component c) { starts(fake(c)); return fmi2OK; }

#define GET(name, type, value_type, convert) \
    FMI2_Export fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, value_type value[]) \
    { \
        Fake *f = access(c, vr, nvr, value, type); \
        for (size_t i = 0; i < nvr; i++) \
            value[i] = convert(f->value[vr[i]]); \
        return fmi2OK; \
    }
#define SET(name, type, value_type, check) \
    FMI2_Export fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const value_type value[]) \
    { \
        Fake *f = access(c, vr, nvr, value, type); \
        for (size_t i = 0; i < nvr; i++) \
            f->value[vr[i]] = check(value[i]) ? value[i] : (abort(), 0); \
        return fmi2OK; \
    }
#define AS_REAL(x) (x)
#define AS_INTEGER(x) ((fmi2Integer) (x))
#define AS_BOOLEAN(x) ((fmi2Boolean) ((x) != 0.0))
#define ANY(x) 1
#define BOOLEAN(x) ((x) == fmi2True || (x) == fmi2False)
GET(fmi2GetReal, PC_REAL, fmi2Real, AS_REAL)
GET(fmi2GetInteger, PC_INTEGER, fmi2Integer, AS_INTEGER)
GET(fmi2GetBoolean, PC_BOOLEAN, fmi2Boolean, AS_BOOLEAN)
SET(fmi2SetReal, PC_REAL, fmi2Real, isfinite)
SET(fmi2SetInteger, PC_INTEGER, fmi2Integer, ANY)
SET(fmi2SetBoolean, PC_BOOLEAN, fmi2Boolean, BOOLEAN)

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    access(c, vr, nvr, value, PC_STRING);
    for (size_t i = 0; i < nvr; i++)
        value[i] = "";
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    access(c, vr, nvr, value, PC_STRING);
    for (size_t i = 0; i < nvr; i++)
        if (!value[i])
            abort();
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    (void) no_set_prior;
    fake(c);
    if (!(h > 0.0) || !isfinite(h) || !isfinite(t) || !isfinite(t + h))
        abort();
    return fmi2OK;
}

/* Never forwarded by the guard (exported under their fmi2 names; the prototypes do not matter). */
#define NEVER(name) \
    FMI2_Export void never_##name(void) __asm__(#name); \
    void never_##name(void) { abort(); }
NEVER(fmi2GetFMUstate) NEVER(fmi2SetFMUstate) NEVER(fmi2FreeFMUstate) NEVER(fmi2SerializedFMUstateSize)
NEVER(fmi2SerializeFMUstate) NEVER(fmi2DeSerializeFMUstate) NEVER(fmi2GetDirectionalDerivative)
NEVER(fmi2SetRealInputDerivatives) NEVER(fmi2GetRealOutputDerivatives) NEVER(fmi2CancelStep)
NEVER(fmi2GetStatus) NEVER(fmi2GetRealStatus) NEVER(fmi2GetIntegerStatus) NEVER(fmi2GetBooleanStatus)
NEVER(fmi2GetStringStatus)
