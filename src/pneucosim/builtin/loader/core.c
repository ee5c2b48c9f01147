/* The portable core of pneucosim's FMU loaders (loader.h): the search for a Python, the setting file,
 * the resources check, the messages and the report of what was tried, once for Linux and Windows; then
 * the guarded FMI 2.0 functions (fmi2_guarded.h), whose fmi2Instantiate calls pc_start_real here.
 *
 * pythonfmu's binary (kept unchanged beside the loader as <modelIdentifier>.pythonfmu.so / .dll) runs
 * the FMU's Python code in an embedded CPython but brings none: it needs one whose symbols are already
 * there when it is loaded (linux64.c and win64.c say how each platform provides them). In
 * fmi2Instantiate the loader
 *   1. checks that fmuResourceLocation is a file:// URI of a folder holding slavemodule.txt and the module
 *      it names (pythonfmu crashes the host on anything else);
 *   2. finds a CPython in the search order of loader.h;
 *   3. loads its library (plat_load_python), sets PYTHONHOME to its home for the interpreter's start when
 *      the host has not set one (and removes it again afterwards);
 *   4. loads pythonfmu's binary and calls its fmi2Instantiate, which starts the interpreter.
 * When no usable Python is found, fmi2Instantiate returns NULL after one message through the host's
 * logger (status fmi2Error, category logStatusError) that lists what was tried and how to choose an
 * interpreter. On success it logs which interpreter it uses (status fmi2OK, category logAll; only with
 * loggingOn). A successful resolution is kept for the process; a failed one is tried again next time.
 */
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_forward.h"
#include "loader.h"

/* Paths are cut at LPATH (and then fail to exist), never overflowed: no warning for that. */
#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wformat-truncation"
#endif

static void *real;                /* pythonfmu's binary */
static fmi2InstantiateTYPE *real_fmi2Instantiate;
static fmi2FreeInstanceTYPE *real_fmi2FreeInstance;
PNEUCOSIM_FORWARDED(PNEUCOSIM_POINTER)
static int python_ready;          /* a library is loaded and usable (kept for the process) */
static Python chosen;             /* the interpreter found by the last successful resolution */

enum { FOUND, NOT_FOUND, EXPLICIT_FAILED, NOT_USABLE };

/* ---------------------------------------------------------------- small helpers */

void note(Report *r, const char *format, ...)
{
    va_list args;
    int n;
    if (r->len + 8 >= sizeof r->text)
        return;
    if (r->len)
        r->len += (size_t) snprintf(r->text + r->len, sizeof r->text - r->len, "; ");
    va_start(args, format);
    n = vsnprintf(r->text + r->len, sizeof r->text - r->len, format, args);
    va_end(args);
    if (n > 0)
        r->len += (size_t) n;
    if (r->len >= sizeof r->text - 1) {
        r->len = sizeof r->text - 5;
        strcpy(r->text + r->len, " ...");
        r->len += 4;
    }
}

void copy(char *dst, size_t size, const char *src)
{
    snprintf(dst, size, "%s", src ? src : "");
}

char *trim(char *s)
{
    char *end;
    while (*s == ' ' || *s == '\t')
        s++;
    end = s + strlen(s);
    while (end > s && (end[-1] == '\n' || end[-1] == '\r' || end[-1] == ' ' || end[-1] == '\t'))
        *--end = '\0';
    return s;
}

static int hexdigit(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* The folder of a file:// URI (percent escapes decoded, UTF-8), as the platform writes it; 0 if not one. */
static int uri_to_path(const char *uri, char *path, size_t size)
{
    char rest[LPATH];
    size_t n = 0;
    if (!uri || strlen(uri) < 5 || (strncmp(uri, "file:", 5) != 0 && strncmp(uri, "FILE:", 5) != 0))
        return 0;
    for (uri += 5; *uri && n + 1 < sizeof rest; uri++) {
        if (uri[0] == '%' && hexdigit(uri[1]) >= 0 && hexdigit(uri[2]) >= 0) {
            rest[n++] = (char) (hexdigit(uri[1]) * 16 + hexdigit(uri[2]));
            uri += 2;
        } else {
            rest[n++] = *uri;
        }
    }
    rest[n] = '\0';
    return plat_uri_path(rest, path, size);
}

/* ---------------------------------------------------------------- checking a candidate */

int has_stdlib(const char *stdlib)
{
    char landmark[LPATH + 32];
    snprintf(landmark, sizeof landmark, "%s%cencodings%c__init__.py", stdlib, PLAT_SEP, PLAT_SEP);
    return plat_is_file(landmark);
}

/* The PYTHONHOME the interpreter will see holds py's standard library (the host's, if it set one). */
static int check_home(const Python *py, Report *tried)
{
    char buf[2 * LPATH], home[LPATH], stdlib[2 * LPATH];
    const char *host_home = plat_getenv("PYTHONHOME", buf, sizeof buf);
    size_t n = strlen(py->prefix);
    if (!host_home)
        return 1;
    copy(home, sizeof home, host_home);
    home[strcspn(home, (const char[]) {PLAT_LIST_SEP, 0})] = '\0';  /* prefix:exec_prefix */
    /* the standard library relative to the prefix (lib/python3.X, Lib), under the host's PYTHONHOME */
    if (n && !strncmp(py->stdlib, py->prefix, n) && py->stdlib[n] == PLAT_SEP)
        snprintf(stdlib, sizeof stdlib, "%s%s", home, py->stdlib + n);
    else
        snprintf(stdlib, sizeof stdlib, "%s/lib/python3.%d", home, py->minor);
    if (has_stdlib(stdlib))
        return 1;
    note(tried, "%s: PYTHONHOME=%s (set by the host) holds no standard library for Python 3.%d "
                "(no %s%cencodings%c__init__.py; CPython would abort)", py->origin, host_home, py->minor, stdlib,
         PLAT_SEP, PLAT_SEP);
    return 0;
}

int usable(Python *py, Report *tried)
{
    if (py->minor < MIN_MINOR) {
        note(tried, "%s: Python 3.%d is too old (3.%d or newer needed)", py->origin, py->minor, MIN_MINOR);
        return 0;
    }
    if (py->free_threaded) {
        note(tried, "%s: a free-threaded build (pythonfmu's binary needs the default build)", py->origin);
        return 0;
    }
    return plat_check(py, tried) && check_home(py, tried);
}

int accept_candidate(Python *py, Report *tried)
{
    return usable(py, tried) && plat_load_python(py, tried);
}

/* ---------------------------------------------------------------- the explicit choice */

/* A setting (PNEUCOSIM_PYTHON or python.txt): a library file, a python executable, or a bare command. */
static int from_setting(Python *py, const char *value, const char *what, const char *resources, Report *tried)
{
    char path[LPATH];
    snprintf(py->origin, sizeof py->origin, "%s=%s", what, value);
    if (plat_is_command(value)) {
        if (!plat_find_command(value, path, sizeof path)) {
            note(tried, "%s: no such command in %s", py->origin, PLAT_COMMAND_PLACES);
            return 0;
        }
    } else if (plat_is_relative(value)) {  /* relative: to the resources folder */
        snprintf(path, sizeof path, "%s%c%s", resources, PLAT_SEP, value);
    } else {
        copy(path, sizeof path, value);
    }
    if (!plat_is_file(path)) {
        note(tried, "%s: no such file (%s)", py->origin, path);
        return 0;
    }
    return plat_describe(py, path, tried) && accept_candidate(py, tried);
}

/* The first line of resources/python.txt that is not blank or a comment (a UTF-8 BOM skipped); 0 if none. */
static int read_setting(const char *resources, char *value, size_t size, Report *tried)
{
    char path[LPATH + 32], line[LPATH + 2];
    FILE *f;
    int first = 1;
    snprintf(path, sizeof path, "%s%c" SETTING_FILE, resources, PLAT_SEP);
    if (!(f = plat_fopen(path))) {
        note(tried, "resources%c" SETTING_FILE ": %s", PLAT_SEP, errno == ENOENT ? "absent" : strerror(errno));
        return 0;
    }
    while (fgets(line, sizeof line, f)) {
        char *text = line;
        if (first && !strncmp(text, "\xEF\xBB\xBF", 3))
            text += 3;  /* a BOM, as Notepad may write */
        first = 0;
        text = trim(text);
        if (*text && *text != '#') {
            copy(value, size, text);
            fclose(f);
            return 1;
        }
    }
    fclose(f);
    note(tried, "resources%c" SETTING_FILE ": no setting", PLAT_SEP);
    return 0;
}

/* Steps b and c of the search order (loader.h); resources: the FMU's resources folder (checked already). */
static int find_python(Python *py, const char *resources, Report *tried)
{
    char env[LPATH], setting[LPATH], what[32];
    memset(py, 0, sizeof *py);
    if (plat_getenv("PNEUCOSIM_PYTHON", env, sizeof env))
        return from_setting(py, env, "PNEUCOSIM_PYTHON", resources, tried) ? FOUND : EXPLICIT_FAILED;
    note(tried, "PNEUCOSIM_PYTHON: not set");
    if (read_setting(resources, setting, sizeof setting, tried)) {
        snprintf(what, sizeof what, "resources%c" SETTING_FILE, PLAT_SEP);
        return from_setting(py, setting, what, resources, tried) ? FOUND : EXPLICIT_FAILED;
    }
    return plat_search(py, resources, tried) ? FOUND : NOT_FOUND;
}

/* ---------------------------------------------------------------- loading pythonfmu's binary */

static int load_real(Report *tried)
{
    if (real)
        return 1;
    if (!(real = plat_open_real(tried)))
        return 0;
    real_fmi2Instantiate = (fmi2InstantiateTYPE *) plat_symbol(real, "fmi2Instantiate");
    real_fmi2FreeInstance = (fmi2FreeInstanceTYPE *) plat_symbol(real, "fmi2FreeInstance");
#define PNEUCOSIM_RESOLVE(name, parameters, arguments) real_##name = (name##TYPE *) plat_symbol(real, #name);
    PNEUCOSIM_FORWARDED(PNEUCOSIM_RESOLVE)
    if (!real_fmi2Instantiate) {
        note(tried, "pythonfmu's binary has no fmi2Instantiate");
        return 0;
    }
    plat_after_real(real);
    return 1;
}

/* ---------------------------------------------------------------- the resources pythonfmu reads */

/* Is fmuResourceLocation a folder pythonfmu can start from: slavemodule.txt, and the module it names on
 * its first line (<module>.py)? pythonfmu calls a NULL class and crashes the host otherwise. Writes the
 * folder into path and the URI given to pythonfmu (which only decodes %20) into uri. */
static int resources_usable(const char *location, char *path, size_t size, char *uri, size_t uri_size,
                            char *why, size_t why_size)
{
    char file[LPATH + 300], module[256] = "";
    FILE *f;
    if (!uri_to_path(location, path, size)) {
        snprintf(why, why_size, "it is not a file:// URI");
        return 0;
    }
    if (strstr(path, "%20")) {
        snprintf(why, why_size, "pythonfmu would turn the percent-20 escape in the folder name %s into a space", path);
        return 0;
    }
    snprintf(file, sizeof file, "%s%cslavemodule.txt", path, PLAT_SEP);
    if (!(f = plat_fopen(file))) {
        snprintf(why, why_size, "no %s (%s)", file, strerror(errno));
        return 0;
    }
    if (!fgets(module, sizeof module, f))
        module[0] = '\0';
    fclose(f);
    module[strcspn(module, "\n")] = '\0';  /* pythonfmu reads the first line as it is (std::getline) */
    snprintf(file, sizeof file, "%s%c%s.py", path, PLAT_SEP, module);
    if (!module[0] || !plat_is_file(file)) {
        snprintf(why, why_size, "no %s (named by slavemodule.txt)", file);
        return 0;
    }
    plat_uri_for_pythonfmu(path, uri, uri_size);
    return 1;
}

/* ---------------------------------------------------------------- starting pythonfmu's instance */

/* The message as the logger's format, without directives (as the guard's messages): a host that reads
 * only the format (fmpy, pneucosim) sees the text. */
static void log_to_host(const fmi2CallbackFunctions *callbacks, fmi2String instance, fmi2Status status,
                        fmi2String category, char *message)
{
    for (char *p = message; *p; p++)
        if (*p == '%')
            *p = '_';
    callbacks->logger(callbacks->componentEnvironment, instance, status, category, message);
}

/* Step a of the search order, then b and c: FOUND with py, or why not (tried says what was tried). */
static int resolve(Python *py, const char *resources, int *running, Report *tried)
{
    int answer;
    memset(py, 0, sizeof *py);
    *running = 0;
    if ((answer = plat_running(py, tried)) >= 0) {  /* a Python runs in this process: use it as it is */
        *running = 1;
        return answer ? FOUND : NOT_USABLE;
    }
    if (python_ready) {                             /* found earlier in this process, not running now */
        *py = chosen;
        return usable(py, tried) ? FOUND : NOT_USABLE;
    }
    if ((answer = plat_loaded(py, tried)) >= 0)     /* a library is loaded already but not started */
        return answer ? FOUND : NOT_USABLE;
    return find_python(py, resources, tried);
}

static void failure_message(char *message, size_t size, int result, const Report *tried, const char *resources)
{
    static const char *const reasons[] = {
        [NOT_FOUND] = "no usable Python found",
        [EXPLICIT_FAILED] = "the chosen interpreter is not usable (an explicit choice is not replaced by another "
                            "interpreter)",
        [NOT_USABLE] = "the Python in this process is not usable"};
    snprintf(message, size,
             "pneucosim: cannot start Python for this FMU: %s; it needs CPython 3.%d or newer %s. Tried: %s. To "
             "choose an interpreter, set the environment variable PNEUCOSIM_PYTHON to %s, or write that path "
             "into %s%c" SETTING_FILE ".", reasons[result], MIN_MINOR, PLAT_NEEDS, tried->text, PLAT_CHOICES,
             resources, PLAT_SEP);
}

static void success_message(char *message, size_t size, const Python *py, int set_home)
{
    char buf[2 * LPATH];
    const char *host_home = plat_getenv("PYTHONHOME", buf, sizeof buf);
    if (!py->library[0])
        snprintf(message, size, "pneucosim: Python: %s", py->origin);
    else
        snprintf(message, size, "pneucosim: Python 3.%d from %s: %s, PYTHONHOME=%s%s", py->minor, py->origin,
                 py->library, set_home ? py->home : host_home ? host_home : "(unset)",
                 !set_home && host_home ? " (set by the host)" : "");
}

/* For fmi2Instantiate (fmi2_guarded.h): the resources checked, a Python found, pythonfmu's binary
 * loaded and its fmi2Instantiate called; NULL after one message when any of it fails. */
static fmi2Component pc_start_real(fmi2String instanceName, fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                   const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                   fmi2Boolean loggingOn)
{
    static Report tried;  /* large: not on the host thread's stack */
    static char message[sizeof tried.text + 4 * LPATH + 512];
    static Python py;
    char resources[LPATH], uri[LPATH + 16], why[2 * LPATH + 64], buf[8];
    int set_home = 0, running = 0, result;
    fmi2Component c = NULL;

    plat_lock();
    tried.len = 0;
    tried.text[0] = '\0';
    if (!resources_usable(fmuResourceLocation, resources, sizeof resources, uri, sizeof uri, why, sizeof why)) {
        snprintf(message, sizeof message, "fmi2Instantiate: fmuResourceLocation = %s is not this FMU's resources "
                 "folder: %s", fmuResourceLocation ? fmuResourceLocation : "NULL", why);
        log_to_host(functions, instanceName, fmi2Error, "logStatusError", message);
        plat_unlock();
        return NULL;
    }
    result = resolve(&py, resources, &running, &tried);
    if (result == FOUND && !running) {
        python_ready = 1;
        chosen = py;
        if (py.home[0] && !plat_getenv("PYTHONHOME", buf, sizeof buf)) {
            plat_set_home(py.home);
            set_home = 1;
        }
    }
    if (result == FOUND && !load_real(&tried))
        result = NOT_USABLE;
    if (result != FOUND) {
        if (set_home)
            plat_set_home(NULL);
        failure_message(message, sizeof message, result, &tried, resources);
        log_to_host(functions, instanceName, fmi2Error, "logStatusError", message);
        plat_unlock();
        return NULL;
    }
    c = real_fmi2Instantiate(instanceName, fmi2CoSimulation, fmuGUID, uri, functions, visible, loggingOn);
    if (set_home)
        plat_set_home(NULL);  /* read by the interpreter's start only: leave the host's environment as it was */
    success_message(message, sizeof message, &py, set_home);
    if (!c)
        log_to_host(functions, instanceName, fmi2Error, "logStatusError",
                    strcat(message, "; pythonfmu's fmi2Instantiate failed (with loggingOn its own "
                                    "messages say why)"));
    else if (loggingOn)
        log_to_host(functions, instanceName, fmi2OK, "logAll", message);
    plat_unlock();
    return c;
}

#include "fmi2_guarded.h"
