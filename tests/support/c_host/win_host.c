/* A minimal Windows FMI 2.0 host, for testing pneucosim's win64 loader under wine (tests/test_portable.py
 * cross-compiles it with mingw-w64; no Windows CPython is needed).
 *
 *   win_host DLL GUID RESOURCE_URI NAME...
 *       Loads DLL (LoadLibrary, as Windows FMI hosts do), checks that it exports every NAME, prints
 *       "exports N" and what fmi2GetVersion and fmi2GetTypesPlatform answer, then calls fmi2Instantiate
 *       (co-simulation, loggingOn) and prints the FMU's log messages on stderr.
 *
 * Exit status: 0 instantiated (then freed); 3 fmi2Instantiate returned NULL; 1 anything else.
 */
#include <windows.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2FunctionTypes.h"

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list args;
    (void) env;
    fprintf(stderr, "[%s] %s (%d): ", instance ? instance : "?", category ? category : "", (int) status);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

int main(int argc, char **argv)
{
    HMODULE lib;
    int i;
    fmi2Component c;
    if (argc < 4) {
        fprintf(stderr, "usage: win_host DLL GUID RESOURCE_URI NAME...\n");
        return 1;
    }
    if (!(lib = LoadLibraryA(argv[1]))) {
        fprintf(stderr, "host: LoadLibrary %s failed: error %lu\n", argv[1], (unsigned long) GetLastError());
        return 1;
    }
    for (i = 4; i < argc; i++)
        if (!GetProcAddress(lib, argv[i])) {
            fprintf(stderr, "host: %s is not exported\n", argv[i]);
            return 1;
        }
    printf("exports %d\n", argc - 4);
    printf("version %s\n", ((fmi2GetVersionTYPE *) (void (*)(void)) GetProcAddress(lib, "fmi2GetVersion"))());
    printf("platform %s\n",
           ((fmi2GetTypesPlatformTYPE *) (void (*)(void)) GetProcAddress(lib, "fmi2GetTypesPlatform"))());
    fflush(stdout);
    c = ((fmi2InstantiateTYPE *) (void (*)(void)) GetProcAddress(lib, "fmi2Instantiate"))(
        "instance", fmi2CoSimulation, argv[2], argv[3], &callbacks, fmi2False, fmi2True);
    if (!c) {
        fprintf(stderr, "host: fmi2Instantiate returned NULL\n");
        return 3;
    }
    ((fmi2FreeInstanceTYPE *) (void (*)(void)) GetProcAddress(lib, "fmi2FreeInstance"))(c);
    printf("instantiated\n");
    return 0;
}
