/* What both FMI 2.0 binaries (the native FMUs' fmi2_wrapper.c and the pythonfmu FMUs' loaders,
 * pneucosim/builtin/loader/fmi2_guarded.h) say the same way, once: the FMI 2.0 dialect of the guard
 * (guard.h: its names, its Boolean, its logger), the status mapping, the instantiation checks, and the
 * entry points that only check and call one function: get/set (one macro for all eight), the status
 * queries, and the refused derivatives and cancel.
 *
 * The includer defines, after including this file, the one function the get/set entry points call:
 *   static pc_status pc_fmi2_access(pc_guard *g, const char *function, pc_type type, int set,
 *                                   const pc_vr vr[], size_t nvr, void *values);
 * (the native FMUs: the instance core's pc_instance_access; a loader: the guard's checks, then
 * pythonfmu's function).
 */
#ifndef PC_FMI2_FRONT_H
#define PC_FMI2_FRONT_H

#include <string.h>

#include "fmi2Functions.h"
#include "guard.h"
#include "pc_model_id.h"

#define PC_FMI2_EXPORT FMI2_Export

/* The guard's statuses are FMI 2.0's (guard.h): the mapping is a cast, checked here once. */
typedef char pc_fmi2_same_status[(int) fmi2OK == PC_STATUS_OK && (int) fmi2Fatal == PC_STATUS_FATAL ? 1 : -1];
#define PC_FMI2(status) ((fmi2Status) (status))

/* The guard of c, or return fmi2Error from the calling function (a NULL or foreign component). */
#define PC_FMI2_GUARD(c, g) pc_guard *g = pc_guard_of(c); if (!g) return fmi2Error

/* The text as the host's logger's format, without directives: a host that reads only the format
 * (fmpy, pneucosim) sees the text. */
static void pc_fmi2_emit(const pc_guard *g, pc_status status, const char *category, const char *message)
{
    char text[1024];
    size_t i;
    for (i = 0; message[i] && i + 1 < sizeof text; i++)
        text[i] = message[i] == '%' ? '_' : message[i];
    text[i] = '\0';
    ((fmi2CallbackLogger) g->sink)(g->environment, g->name, PC_FMI2(status), category, text);
}

static const pc_dialect PC_FMI2_DIALECT = {
    {"instantiated", "initializationMode", "stepComplete", "stepFailed", "terminated", "error", "fatal", "eventMode",
     "continuousTimeMode"},
    {"Real", "Integer", "Boolean", "String"}, "fmi2DoStep", sizeof(fmi2Boolean), 0, 0, pc_fmi2_emit};

/* The host's logger as the guard's sink (NULL: nothing is logged). */
#define PC_FMI2_SINK(functions) ((functions) ? (void (*)(void)) (functions)->logger : NULL)
#define PC_FMI2_ENVIRONMENT(functions) ((functions) ? (functions)->componentEnvironment : NULL)

/* Why fmi2Instantiate with this type and GUID makes no instance of this binary (model_exchange: whether
 * it has the Model Exchange interface too), or NULL. */
static const char *pc_fmi2_instantiate_problem(fmi2Type type, fmi2String guid, int model_exchange)
{
    if (model_exchange && type != fmi2CoSimulation && type != fmi2ModelExchange)
        return "fmuType must be fmi2ModelExchange or fmi2CoSimulation";
    if (!model_exchange && type != fmi2CoSimulation)
        return PC_MODEL_IDENTIFIER " is a co-simulation FMU (fmuType must be fmi2CoSimulation)";
    if (!guid || strcmp(guid, PC_GUID) != 0)
        return "fmuGUID does not match " PC_GUID " of this binary (another build of " PC_MODEL_IDENTIFIER "?)";
    return NULL;
}

PC_FMI2_EXPORT const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
PC_FMI2_EXPORT const char *fmi2GetVersion(void) { return fmi2Version; }

static pc_status pc_fmi2_access(pc_guard *g, const char *function, pc_type type, int set, const pc_vr vr[],
                                size_t nvr, void *values);

/* fmi2Get<Type> and fmi2Set<Type>. */
#define PC_FMI2_ACCESS(name, type, set, value_type) \
    PC_FMI2_EXPORT fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, value_type value[]) \
    { \
        PC_FMI2_GUARD(c, g); \
        return PC_FMI2(pc_fmi2_access(g, #name, type, set, vr, nvr, (void *) value)); \
    }
PC_FMI2_ACCESS(fmi2GetReal, PC_REAL, 0, fmi2Real)
PC_FMI2_ACCESS(fmi2GetInteger, PC_INTEGER, 0, fmi2Integer)
PC_FMI2_ACCESS(fmi2GetBoolean, PC_BOOLEAN, 0, fmi2Boolean)
PC_FMI2_ACCESS(fmi2GetString, PC_STRING, 0, fmi2String)
PC_FMI2_ACCESS(fmi2SetReal, PC_REAL, 1, const fmi2Real)
PC_FMI2_ACCESS(fmi2SetInteger, PC_INTEGER, 1, const fmi2Integer)
PC_FMI2_ACCESS(fmi2SetBoolean, PC_BOOLEAN, 1, const fmi2Boolean)
PC_FMI2_ACCESS(fmi2SetString, PC_STRING, 1, const fmi2String)

/* fmi2Get<Type>Status: the guard knows fmi2Terminated and fmi2LastSuccessfulTime (stepFailed after a
 * Discard: where the failed step started). */
static fmi2Status pc_fmi2_status(fmi2Component c, const char *function, fmi2StatusKind kind, int type, void *value)
{
    PC_FMI2_GUARD(c, g);
    if (!pc_begin(g, function, PC_CALL_STATUS))
        return fmi2Error;
    if (!value)
        return pc_refuse(g, "%s: the value pointer is NULL", function), fmi2Error;
    if (kind == fmi2Terminated && type == PC_BOOLEAN) {
        *(fmi2Boolean *) value = g->terminate_requested ? fmi2True : fmi2False;
        return fmi2OK;
    }
    if (kind == fmi2LastSuccessfulTime && type == PC_REAL) {
        *(fmi2Real *) value = g->next_time;
        return fmi2OK;
    }
    pc_log(g, PC_STATUS_DISCARD, "%s: status kind %d is not available (fmi2DoStep never returns fmi2Pending; "
           "fmi2GetBooleanStatus answers fmi2Terminated, fmi2GetRealStatus fmi2LastSuccessfulTime)", function, (int) kind);
    return fmi2Discard;
}

#define PC_FMI2_STATUS(name, type, value_type) \
    PC_FMI2_EXPORT fmi2Status name(fmi2Component c, const fmi2StatusKind s, value_type *value) \
    { \
        return pc_fmi2_status(c, #name, s, type, value); \
    }
PC_FMI2_STATUS(fmi2GetStatus, -1, fmi2Status)
PC_FMI2_STATUS(fmi2GetRealStatus, PC_REAL, fmi2Real)
PC_FMI2_STATUS(fmi2GetIntegerStatus, PC_INTEGER, fmi2Integer)
PC_FMI2_STATUS(fmi2GetBooleanStatus, PC_BOOLEAN, fmi2Boolean)
PC_FMI2_STATUS(fmi2GetStringStatus, PC_STRING, fmi2String)

/* What these FMUs cannot do: refused with one message (pc_unsupported). */
#define PC_FMI2_UNSUPPORTED(name, parameters, why) \
    PC_FMI2_EXPORT fmi2Status name parameters \
    { \
        return PC_FMI2(pc_unsupported(c, #name, why)); \
    }
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter" /* the arguments of a function that only refuses */
#endif
PC_FMI2_UNSUPPORTED(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                    size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                    fmi2Real dvUnknown[]), "providesDirectionalDerivative is false")
PC_FMI2_UNSUPPORTED(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                    const fmi2Integer order[], const fmi2Real value[]), "canInterpolateInputs is false: inputs are held")
PC_FMI2_UNSUPPORTED(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                    const fmi2Integer order[], fmi2Real value[]), "maxOutputDerivativeOrder is 0")
PC_FMI2_UNSUPPORTED(fmi2CancelStep, (fmi2Component c),
                    "fmi2DoStep never returns fmi2Pending: there is no step to cancel")
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#endif
