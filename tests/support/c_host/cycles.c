/* A memcheck host (tests/test_valgrind.py): N cycles of instantiate, set up, initialise, a few steps,
 * terminate and free of one FMU binary, FMI 2.0 or 3.0 co-simulation, or FMI 2.0 Model Exchange (me:NX:NZ,
 * the FMU's numbers of states and event indicators: an event iteration, a few continuous-time steps of
 * set time, set states, derivatives, event indicators, completed integrator step, an event), with nothing
 * else in the process.
 *   cycles <binary> <2|3|me:NX:NZ> <instantiation token> <resource URI or path> <cycles>
 * Exit 0 when every call returned OK; 1 and a line on stderr at the first that did not. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...)
{
    (void) env;
    if (status > fmi2Warning)
        fprintf(stderr, "[%s] %s (%d): %s\n", name, category, (int) status, message);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void) env;
    if (status > fmi3Warning)
        fprintf(stderr, "%s (%d): %s\n", category, (int) status, message);
}

#define SYMBOL(type, name) type name = (type) dlsym(lib, #name); if (!name) return fprintf(stderr, "no %s\n", #name), 1
#define CHECK(call) if ((call) != 0) return fprintf(stderr, "cycle %d: %s failed\n", k, #call), 1

static int fmi2(void *lib, const char *token, const char *resources, int n)
{
    fmi2CallbackFunctions callbacks = {logger2, calloc, free, NULL, NULL};
    SYMBOL(fmi2InstantiateTYPE *, fmi2Instantiate);
    SYMBOL(fmi2SetupExperimentTYPE *, fmi2SetupExperiment);
    SYMBOL(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode);
    SYMBOL(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode);
    SYMBOL(fmi2DoStepTYPE *, fmi2DoStep);
    SYMBOL(fmi2TerminateTYPE *, fmi2Terminate);
    SYMBOL(fmi2FreeInstanceTYPE *, fmi2FreeInstance);
    for (int k = 0; k < n; k++) {
        fmi2Component c = fmi2Instantiate("cycle", fmi2CoSimulation, token, resources, &callbacks, fmi2False, fmi2False);
        if (!c)
            return fprintf(stderr, "cycle %d: fmi2Instantiate returned NULL\n", k), 1;
        CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        CHECK(fmi2EnterInitializationMode(c));
        CHECK(fmi2ExitInitializationMode(c));
        for (int i = 0; i < 3; i++)
            CHECK(fmi2DoStep(c, i * 1e-3, 1e-3, fmi2True));
        CHECK(fmi2Terminate(c));
        fmi2FreeInstance(c);
    }
    return 0;
}

static int me2(void *lib, const char *token, const char *resources, int n, size_t nx, size_t nz)
{
    fmi2CallbackFunctions callbacks = {logger2, calloc, free, NULL, NULL};
    fmi2EventInfo info;
    fmi2Boolean enter, stop;
    fmi2Real x[16], dx[16], z[16];
    SYMBOL(fmi2InstantiateTYPE *, fmi2Instantiate);
    SYMBOL(fmi2SetupExperimentTYPE *, fmi2SetupExperiment);
    SYMBOL(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode);
    SYMBOL(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode);
    SYMBOL(fmi2NewDiscreteStatesTYPE *, fmi2NewDiscreteStates);
    SYMBOL(fmi2EnterContinuousTimeModeTYPE *, fmi2EnterContinuousTimeMode);
    SYMBOL(fmi2EnterEventModeTYPE *, fmi2EnterEventMode);
    SYMBOL(fmi2SetTimeTYPE *, fmi2SetTime);
    SYMBOL(fmi2GetContinuousStatesTYPE *, fmi2GetContinuousStates);
    SYMBOL(fmi2SetContinuousStatesTYPE *, fmi2SetContinuousStates);
    SYMBOL(fmi2GetDerivativesTYPE *, fmi2GetDerivatives);
    SYMBOL(fmi2GetEventIndicatorsTYPE *, fmi2GetEventIndicators);
    SYMBOL(fmi2CompletedIntegratorStepTYPE *, fmi2CompletedIntegratorStep);
    SYMBOL(fmi2TerminateTYPE *, fmi2Terminate);
    SYMBOL(fmi2FreeInstanceTYPE *, fmi2FreeInstance);
    if (nx > 16 || nz > 16)
        return fprintf(stderr, "at most 16 states and event indicators\n"), 2;
    for (int k = 0; k < n; k++) {
        fmi2Component c = fmi2Instantiate("cycle", fmi2ModelExchange, token, resources, &callbacks, fmi2False, fmi2False);
        if (!c)
            return fprintf(stderr, "cycle %d: fmi2Instantiate returned NULL\n", k), 1;
        CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        CHECK(fmi2EnterInitializationMode(c));
        CHECK(fmi2ExitInitializationMode(c));
        CHECK(fmi2NewDiscreteStates(c, &info));
        CHECK(fmi2EnterContinuousTimeMode(c));
        for (int i = 1; i <= 3; i++) {
            CHECK(fmi2GetContinuousStates(c, x, nx));
            CHECK(fmi2GetDerivatives(c, dx, nx));
            for (size_t j = 0; j < nx; j++)
                x[j] += 1e-3 * dx[j];
            CHECK(fmi2SetTime(c, i * 1e-3));
            CHECK(fmi2SetContinuousStates(c, x, nx));
            CHECK(fmi2GetEventIndicators(c, z, nz));
            CHECK(fmi2CompletedIntegratorStep(c, fmi2True, &enter, &stop));
        }
        CHECK(fmi2EnterEventMode(c));
        CHECK(fmi2NewDiscreteStates(c, &info));
        CHECK(fmi2Terminate(c));
        fmi2FreeInstance(c);
    }
    return 0;
}

static int fmi3(void *lib, const char *token, const char *resources, int n)
{
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    SYMBOL(fmi3InstantiateCoSimulationTYPE *, fmi3InstantiateCoSimulation);
    SYMBOL(fmi3EnterInitializationModeTYPE *, fmi3EnterInitializationMode);
    SYMBOL(fmi3ExitInitializationModeTYPE *, fmi3ExitInitializationMode);
    SYMBOL(fmi3DoStepTYPE *, fmi3DoStep);
    SYMBOL(fmi3TerminateTYPE *, fmi3Terminate);
    SYMBOL(fmi3FreeInstanceTYPE *, fmi3FreeInstance);
    for (int k = 0; k < n; k++) {
        fmi3Instance c = fmi3InstantiateCoSimulation("cycle", token, resources, fmi3False, fmi3False, fmi3False,
                                                     fmi3False, NULL, 0, NULL, logger3, NULL);
        if (!c)
            return fprintf(stderr, "cycle %d: fmi3InstantiateCoSimulation returned NULL\n", k), 1;
        CHECK(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0));
        CHECK(fmi3ExitInitializationMode(c));
        for (int i = 0; i < 3; i++)
            CHECK(fmi3DoStep(c, i * 1e-3, 1e-3, fmi3True, &event, &terminate, &early, &last));
        CHECK(fmi3Terminate(c));
        fmi3FreeInstance(c);
    }
    return 0;
}

int main(int argc, char **argv)
{
    void *lib;
    int rc;
    if (argc != 6)
        return fprintf(stderr, "usage: cycles <binary> <2|3|me:NX:NZ> <token> <resources> <cycles>\n"), 2;
    if (!(lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL)))
        return fprintf(stderr, "%s\n", dlerror()), 1;
    if (argv[2][0] == 'm') {
        unsigned nx = 0, nz = 0;
        if (sscanf(argv[2], "me:%u:%u", &nx, &nz) != 2)
            return fprintf(stderr, "me:NX:NZ expected, got %s\n", argv[2]), 2;
        rc = me2(lib, argv[3], argv[4], atoi(argv[5]), nx, nz);
    } else {
        rc = argv[2][0] == '3' ? fmi3(lib, argv[3], argv[4], atoi(argv[5])) : fmi2(lib, argv[3], argv[4], atoi(argv[5]));
    }
    dlclose(lib);
    return rc;
}
