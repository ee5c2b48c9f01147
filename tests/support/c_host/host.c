/* A minimal FMI 2.0 co-simulation host in plain C, for testing that pneucosim's FMUs run outside
 * Python (tests/test_standalone.py compiles it with the system C compiler and runs it under env -i;
 * tests/test_native_hosts.py also cross-compiles it with mingw-w64 and runs it under wine, where it
 * loads binaries/win64/<id>.dll with LoadLibrary).
 *
 * An FMU is given as three arguments: <unzipped folder> <modelIdentifier> <guid>; the value
 * references come from the test, which reads them from modelDescription.xml with fmpy.
 *
 *   host coupled STEPS H DELTA  CTRL C_Y C_V C_R C_U C_DELTA  PLANT P_U P_Y P_V
 *       Gauss-Seidel [controller, plant] with zero-order hold, t_k = k*H from the integer k:
 *       per step: controller.{y, v} <- plant.{y, v}, controller.r <- sin(0.5*pi*t_k), doStep
 *       controller, plant.u <- controller.u, doStep plant. Prints "t y u" after initialisation
 *       and after every step (the row at t_(k+1) holds the outputs after the step ending there).
 *   host cycle TIMES STEPS FMU...
 *       Loads each FMU once, then TIMES times: for each FMU instantiate, set up, initialise, take
 *       STEPS steps of 1 ms, terminate, free. Prints "cycled TIMES".
 *
 * stderr gets the FMUs' log messages and, per FMU, before and after its first fmi2Instantiate, where
 * Py_IsInitialized resolves from in the process's global symbols (absent before any FMU has loaded
 * a libpython) and the PYTHONHOME the process sees.
 *
 * Exit status: 0 done; 3 an fmi2Instantiate returned NULL (the FMU's log message says why);
 * 1 anything else (usage, dlopen, a failing status).
 */
#define _GNU_SOURCE
#define _USE_MATH_DEFINES
#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#endif
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

typedef struct {
    const char *dir, *id, *guid;
    void *lib;
    int reported;  /* report_python done (at the first fmi2Instantiate) */
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
} Fmu;

static void die(const char *what, const char *detail)
{
    fprintf(stderr, "host: %s: %s\n", what, detail ? detail : "");
    exit(1);
}

static void check(const Fmu *f, const char *function, fmi2Status status)
{
    if (status > fmi2Warning) {
        fprintf(stderr, "host: %s: %s returned status %d\n", f->id, function, (int) status);
        exit(1);
    }
}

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

#ifdef _WIN32
#define BINARY "%s\\binaries\\win64\\%s.dll"
static void *open_library(const char *path) { return (void *) LoadLibraryA(path); }
static void *find_symbol(void *lib, const char *name) { return (void *) GetProcAddress((HMODULE) lib, name); }
static const char *library_error(void) { return "LoadLibrary/GetProcAddress failed"; }
static void report_python(const Fmu *f, const char *when) { (void) f, (void) when; }
#else
#define BINARY "%s/binaries/linux64/%s.so"
static void *open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); } /* as FMI hosts do */
static void *find_symbol(void *lib, const char *name) { return dlsym(lib, name); }
static const char *library_error(void) { return dlerror(); }

static void report_python(const Fmu *f, const char *when)
{
    Dl_info info;
    void *p = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    const char *home = getenv("PYTHONHOME");
    if (p && dladdr(p, &info))
        fprintf(stderr, "python %s %s: Py_IsInitialized=%p in %s (base %p) initialized=%d\n", f->id, when,
                p, info.dli_fname, info.dli_fbase, ((int (*)(void)) p)());
    else
        fprintf(stderr, "python %s %s: absent\n", f->id, when);
    fprintf(stderr, "pythonhome %s %s: %s\n", f->id, when, home ? home : "(unset)");
}
#endif

static void *symbol(Fmu *f, const char *name)
{
    void *p = find_symbol(f->lib, name);
    if (!p)
        die(name, library_error());
    return p;
}

static void load(Fmu *f, char **spec)
{
    char path[4096];
    memset(f, 0, sizeof *f);
    f->dir = spec[0], f->id = spec[1], f->guid = spec[2];
    snprintf(path, sizeof path, BINARY, f->dir, f->id);
    f->lib = open_library(path);
    if (!f->lib)
        die("loading the FMU binary", library_error());
    f->instantiate = symbol(f, "fmi2Instantiate");
    f->free_instance = symbol(f, "fmi2FreeInstance");
    f->setup_experiment = symbol(f, "fmi2SetupExperiment");
    f->enter_init = symbol(f, "fmi2EnterInitializationMode");
    f->exit_init = symbol(f, "fmi2ExitInitializationMode");
    f->terminate = symbol(f, "fmi2Terminate");
    f->set_real = symbol(f, "fmi2SetReal");
    f->get_real = symbol(f, "fmi2GetReal");
    f->do_step = symbol(f, "fmi2DoStep");
}

static void instantiate(Fmu *f)
{
    char resources[4200];
    snprintf(resources, sizeof resources, "file://%s/resources", f->dir);
    if (!f->reported)
        report_python(f, "before");
    /* loggingOn: pythonfmu reports a failed instantiation (e.g. an ImportError) only with logging on */
    f->c = f->instantiate(f->id, fmi2CoSimulation, f->guid, resources, &callbacks, fmi2False, fmi2True);
    if (!f->c) {
        fprintf(stderr, "host: %s: fmi2Instantiate returned NULL\n", f->id);
        exit(3);
    }
    if (!f->reported)
        report_python(f, "after");
    f->reported = 1;
}

static void initialize(Fmu *f, double stop)
{
    check(f, "fmi2SetupExperiment", f->setup_experiment(f->c, fmi2False, 0.0, 0.0, fmi2True, stop));
    check(f, "fmi2EnterInitializationMode", f->enter_init(f->c));
    check(f, "fmi2ExitInitializationMode", f->exit_init(f->c));
}

static void finish(Fmu *f)
{
    check(f, "fmi2Terminate", f->terminate(f->c));
    f->free_instance(f->c);
    f->c = NULL;
}

static void set(Fmu *f, fmi2ValueReference vr, double value)
{
    check(f, "fmi2SetReal", f->set_real(f->c, &vr, 1, &value));
}

static double get(Fmu *f, fmi2ValueReference vr)
{
    double value;
    check(f, "fmi2GetReal", f->get_real(f->c, &vr, 1, &value));
    return value;
}

static fmi2ValueReference vr_arg(const char *text)
{
    return (fmi2ValueReference) strtoul(text, NULL, 10);
}

static int coupled(int argc, char **argv)
{
    Fmu ctrl, plant;
    long k, steps;
    double h, y, v, u;
    fmi2ValueReference c_y, c_v, c_r, c_u, c_delta, p_u, p_y, p_v;
    if (argc != 17)
        die("usage", "host coupled STEPS H DELTA CTRL_DIR CTRL_ID CTRL_GUID C_Y C_V C_R C_U C_DELTA "
                     "PLANT_DIR PLANT_ID PLANT_GUID P_U P_Y P_V");
    steps = strtol(argv[0], NULL, 10), h = strtod(argv[1], NULL);
    c_y = vr_arg(argv[6]), c_v = vr_arg(argv[7]), c_r = vr_arg(argv[8]), c_u = vr_arg(argv[9]);
    c_delta = vr_arg(argv[10]);
    p_u = vr_arg(argv[14]), p_y = vr_arg(argv[15]), p_v = vr_arg(argv[16]);
    load(&ctrl, argv + 3);
    instantiate(&ctrl);
    set(&ctrl, c_delta, strtod(argv[2], NULL));
    load(&plant, argv + 11);  /* after the controller has initialised Python */
    instantiate(&plant);
    initialize(&ctrl, steps * h);
    initialize(&plant, steps * h);
    y = get(&plant, p_y), v = get(&plant, p_v), u = get(&ctrl, c_u);
    printf("%.17g %.17g %.17g\n", 0.0, y, u);
    for (k = 0; k < steps; k++) {
        double t = k * h;
        set(&ctrl, c_y, y), set(&ctrl, c_v, v), set(&ctrl, c_r, sin(0.5 * M_PI * t));
        check(&ctrl, "fmi2DoStep", ctrl.do_step(ctrl.c, t, h, fmi2True));
        u = get(&ctrl, c_u);
        set(&plant, p_u, u);
        check(&plant, "fmi2DoStep", plant.do_step(plant.c, t, h, fmi2True));
        y = get(&plant, p_y), v = get(&plant, p_v);
        printf("%.17g %.17g %.17g\n", (k + 1) * h, y, u);
    }
    finish(&ctrl);
    finish(&plant);
    return 0;
}

static int cycle(int argc, char **argv)
{
    Fmu fmus[8];
    long i, k, times, steps;
    int j, n = (argc - 2) / 3;
    if (argc < 5 || (argc - 2) % 3 || n > 8)
        die("usage", "host cycle TIMES STEPS DIR ID GUID [DIR ID GUID]...");
    times = strtol(argv[0], NULL, 10), steps = strtol(argv[1], NULL, 10);
    for (j = 0; j < n; j++)
        load(&fmus[j], argv + 2 + 3 * j);
    for (i = 0; i < times; i++)
        for (j = 0; j < n; j++) {
            instantiate(&fmus[j]);
            initialize(&fmus[j], steps * 1e-3);
            for (k = 0; k < steps; k++)
                check(&fmus[j], "fmi2DoStep", fmus[j].do_step(fmus[j].c, k * 1e-3, 1e-3, fmi2True));
            finish(&fmus[j]);
        }
    printf("cycled %ld\n", times);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc > 1 && !strcmp(argv[1], "coupled"))
        return coupled(argc - 2, argv + 2);
    if (argc > 1 && !strcmp(argv[1], "cycle"))
        return cycle(argc - 2, argv + 2);
    die("usage", "host coupled ... | host cycle ... (see host.c)");
    return 2;
}
