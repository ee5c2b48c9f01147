/* pneucosim FMU loader for Linux x86-64: binaries/linux64/<modelIdentifier>.so of a pneucosim FMU.
 *
 * pythonfmu's binary (kept unchanged beside this one as <modelIdentifier>.pythonfmu.so) runs the
 * FMU's Python code in an embedded CPython, but it is not linked against any libpython: it needs one
 * whose symbols are already global in the process when it is loaded (it uses the data symbol
 * _Py_NoneStruct, which the dynamic linker resolves at load time, so this cannot be lazy), and
 * CPython's extension modules (math, _ctypes, ...) need those global symbols too. FMI hosts load
 * FMUs with RTLD_LOCAL. This library depends on no libpython. In fmi2Instantiate it
 *
 *   1. finds a CPython, in this order, the first step that gives an answer deciding:
 *      a. a Python already running in this process (a Python host such as fmpy or pneucosim, or an
 *         FMU instantiated earlier): Py_IsInitialized() is reachable through the global symbols and
 *         returns 1. It is used as it is: nothing is loaded and PYTHONHOME is left alone;
 *      b. an explicit choice: the environment variable PNEUCOSIM_PYTHON, else the first line of
 *         <resources>/python.txt that is neither blank nor a comment (#). Either names a python
 *         executable, or a libpython3.X.so file; a bare name (python3.12) is looked for like step d.
 *         A choice that does not work is an error: the loader then does not look further;
 *      c. the interpreter that built the FMU (recorded in <resources>/pneucosim_build_python.txt), if
 *         its libpython and its standard library still exist;
 *      d. python3, then python3.X for X = 40 down to 10, in each folder of PATH and in /usr/local/bin,
 *         /usr/bin, /bin and /opt/(any)/bin: each one is run once (python -I -S -c ...) and asked
 *         for its version, its shared libpython and its prefix; the first usable one wins.
 *      A candidate is usable when it is CPython >= 3.10 (not a free-threaded build: pythonfmu's
 *      binary is built for the default ABI), its shared libpython exists, and its standard library
 *      really holds <stdlib>/encodings/__init__.py (an empty or hidden folder is not enough: CPython
 *      calls abort() when it cannot import encodings).
 *   2. makes that libpython global: dlopen(RTLD_NOW | RTLD_GLOBAL);
 *   3. sets PYTHONHOME to the candidate's prefix for the start of the interpreter, only when the
 *      host has not set it (and removes it again once the interpreter has started). A PYTHONHOME set
 *      by the host is kept, but only if it holds the candidate's standard library; otherwise the
 *      candidate is not usable (CPython would abort the host process);
 *   4. loads pythonfmu's binary (RTLD_NOW | RTLD_LOCAL) and calls its fmi2Instantiate, which starts
 *      the interpreter (Py_Initialize) when none runs yet.
 * When no usable Python is found, fmi2Instantiate returns NULL after one message through the host's
 * logger (status fmi2Error, category logStatusError) that lists what was tried and how to choose an
 * interpreter. On success it logs which interpreter it uses (status fmi2OK, category logAll; only
 * with loggingOn, as FMI 2.0 asks of messages that are not errors). A successful resolution is kept
 * for the process; a failed one is tried again at the next fmi2Instantiate.
 *
 * Before all that, fmuResourceLocation must be a file:// URI of a folder holding slavemodule.txt and
 * the module it names (pythonfmu crashes the host on anything else); pythonfmu is given that folder
 * as a plain file:// URI. Every FMI call goes through the shared guard first (fmi2_guarded.h, which
 * defines the FMI functions): the fmi2Component is the loader's, holding pythonfmu's.
 *
 * Compiled by pneucosim (standalone.py) per model with the system C compiler:
 *   cc -shared -fPIC -O2 -s -fvisibility=hidden -I<FMI 2.0 headers> -I<fmu_src/c> -I<pc_variables.h>
 *      linux64.c fmi2_guard.c -o <id>.so -ldl -lpthread -lm
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <glob.h>
#include <limits.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "fmi2Functions.h"
#include "fmi2_forward.h"

/* Paths are cut at PATH_MAX (and then fail to exist), never overflowed: no warning for that. */
#pragma GCC diagnostic ignored "-Wformat-truncation"

extern char **environ;

#define MIN_MINOR 10          /* CPython 3.10 and newer */
#define MAX_MINOR 40          /* the newest python3.X looked for on PATH */
#define PROBE_TIMEOUT_MS 30000
#define SETTING_FILE "python.txt"
#define BUILD_FILE "pneucosim_build_python.txt"
#define REAL_SUFFIX ".pythonfmu.so"

typedef struct {
    char libpython[PATH_MAX];
    char home[2 * PATH_MAX + 2]; /* PYTHONHOME: prefix, or prefix:exec_prefix */
    char prefix[PATH_MAX];
    char stdlib[PATH_MAX];       /* <stdlib>/encodings/__init__.py must exist */
    char origin[PATH_MAX + 64];  /* how it was chosen, for the log */
    int minor;
    int free_threaded;
} Python;

typedef struct {               /* what was tried, for the failure message */
    char text[12000];
    size_t len;
} Report;

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static char self_path[PATH_MAX];  /* this library, found in the constructor */
static void *real;                /* pythonfmu's binary */
static fmi2InstantiateTYPE *real_fmi2Instantiate;
static fmi2FreeInstanceTYPE *real_fmi2FreeInstance;
PNEUCOSIM_FORWARDED(PNEUCOSIM_POINTER)
static int python_ready;          /* a libpython is global and usable (kept for the process) */
static Python chosen;             /* the interpreter found by the last successful resolution */

/* ---------------------------------------------------------------- small helpers */

static void note(Report *r, const char *format, ...)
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

static int is_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

static int is_executable(const char *path)
{
    return is_file(path) && access(path, X_OK) == 0;
}

static void copy(char *dst, size_t size, const char *src)
{
    snprintf(dst, size, "%s", src ? src : "");
}

static char *trim(char *s)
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

/* The folder of a file:// URI (file:///a%20b, file:/a, file://localhost/a); 0 if it is not one. */
static int uri_to_path(const char *uri, char *out, size_t size)
{
    size_t n = 0;
    if (!uri || strncmp(uri, "file:", 5) != 0)
        return 0;
    uri += 5;
    if (!strncmp(uri, "//localhost/", 12))
        uri += 11;
    else if (!strncmp(uri, "//", 2))
        uri += 2;
    if (*uri != '/')
        return 0;
    for (; *uri && n + 1 < size; uri++) {
        if (uri[0] == '%' && hexdigit(uri[1]) >= 0 && hexdigit(uri[2]) >= 0) {
            out[n++] = (char) (hexdigit(uri[1]) * 16 + hexdigit(uri[2]));
            uri += 2;
        } else {
            out[n++] = *uri;
        }
    }
    out[n] = '\0';
    while (n > 1 && out[n - 1] == '/')
        out[--n] = '\0';
    return 1;
}

/* ---------------------------------------------------------------- checking a candidate */

static int has_stdlib(const char *stdlib)
{
    char landmark[PATH_MAX + 32];
    snprintf(landmark, sizeof landmark, "%s/encodings/__init__.py", stdlib);
    return is_file(landmark);
}

/* The PYTHONHOME the interpreter will see holds py's standard library (the host's, if it set one). */
static int check_home(const Python *py, Report *tried)
{
    const char *host_home = getenv("PYTHONHOME");
    char home[PATH_MAX], stdlib[2 * PATH_MAX];
    size_t n = strlen(py->prefix);
    if (!host_home || !*host_home)
        return 1;
    copy(home, sizeof home, host_home);
    home[strcspn(home, ":")] = '\0';  /* prefix:exec_prefix */
    /* the standard library relative to the prefix (lib/python3.X), under the host's PYTHONHOME */
    if (n && !strncmp(py->stdlib, py->prefix, n) && py->stdlib[n] == '/')
        snprintf(stdlib, sizeof stdlib, "%s%s", home, py->stdlib + n);
    else
        snprintf(stdlib, sizeof stdlib, "%s/lib/python3.%d", home, py->minor);
    if (has_stdlib(stdlib))
        return 1;
    note(tried, "%s: PYTHONHOME=%s (set by the host) holds no standard library for Python 3.%d "
                "(no %s/encodings/__init__.py; CPython would abort)", py->origin, host_home,
         py->minor, stdlib);
    return 0;
}

/* Is py usable: version, shared libpython and standard library present (nothing is loaded). */
static int usable(const Python *py, Report *tried)
{
    if (py->minor < MIN_MINOR) {
        note(tried, "%s: Python 3.%d is too old (3.%d or newer needed)", py->origin, py->minor, MIN_MINOR);
        return 0;
    }
    if (py->free_threaded) {
        note(tried, "%s: a free-threaded build (pythonfmu's binary needs the default build)", py->origin);
        return 0;
    }
    if (!is_file(py->libpython)) {
        note(tried, "%s: no shared libpython (%s)", py->origin,
             py->libpython[0] ? py->libpython : "not built with --enable-shared");
        return 0;
    }
    if (!has_stdlib(py->stdlib)) {
        note(tried, "%s: no standard library (no %s/encodings/__init__.py)", py->origin, py->stdlib);
        return 0;
    }
    return check_home(py, tried);
}

/* Make py's libpython global. */
static int load_libpython(const Python *py, Report *tried)
{
    void *lib = dlopen(py->libpython, RTLD_NOW | RTLD_GLOBAL);
    if (!lib) {
        const char *error = dlerror();
        note(tried, "%s: cannot load %s: %s", py->origin, py->libpython, error ? error : "?");
        return 0;
    }
    if (!dlsym(lib, "Py_IsInitialized")) {
        note(tried, "%s: %s is not a libpython", py->origin, py->libpython);
        dlclose(lib);
        return 0;
    }
    return 1;
}

static int accept_candidate(Python *py, Report *tried)
{
    return usable(py, tried) && load_libpython(py, tried);
}

/* ---------------------------------------------------------------- describing a candidate */

/* From a libpython3.X.so file: the version from its name, the prefix from the folders above it
 * (the first one holding lib/python3.X/encodings/__init__.py: /usr for Debian's
 * /usr/lib/x86_64-linux-gnu/libpython3.11.so.1.0). minor < 0: read the version from the name. */
static int describe_libpython(Python *py, const char *path, int minor, Report *tried)
{
    char dir[PATH_MAX], stdlib[PATH_MAX + 32], free_threaded = 0;
    const char *name = strrchr(path, '/');
    int level;
    name = name ? name + 1 : path;
    if (minor < 0 && sscanf(name, "libpython3.%d%c", &minor, &free_threaded) < 1) {
        note(tried, "%s: not a libpython3.X file name", py->origin);
        return 0;
    }
    py->minor = minor;
    py->free_threaded = free_threaded == 't';
    copy(py->libpython, sizeof py->libpython, path);
    if (!realpath(path, dir)) {
        note(tried, "%s: %s", py->origin, strerror(errno));
        return 0;
    }
    for (level = 0; level < 4; level++) {
        char *slash = strrchr(dir, '/');
        if (!slash)
            break;
        *slash = '\0';
        snprintf(stdlib, sizeof stdlib, "%s/lib/python3.%d", dir[0] ? dir : "", minor);
        if (has_stdlib(stdlib)) {
            copy(py->prefix, sizeof py->prefix, dir[0] ? dir : "/");
            copy(py->home, sizeof py->home, py->prefix);
            copy(py->stdlib, sizeof py->stdlib, stdlib);
            return 1;
        }
    }
    if (getenv("PYTHONHOME") && *getenv("PYTHONHOME")) {  /* the host says where the library is */
        copy(py->prefix, sizeof py->prefix, getenv("PYTHONHOME"));
        py->prefix[strcspn(py->prefix, ":")] = '\0';
        snprintf(py->stdlib, sizeof py->stdlib, "%s/lib/python3.%d", py->prefix, minor);
        copy(py->home, sizeof py->home, getenv("PYTHONHOME"));
        return 1;
    }
    note(tried, "%s: no standard library (lib/python3.%d/encodings/__init__.py) in the folders above %s",
         py->origin, minor, path);
    return 0;
}

static const char probe_code[] =
    "import sys, sysconfig\n"
    "g = sysconfig.get_config_var\n"
    "print(sys.implementation.name, sys.version_info[0], sys.version_info[1], 1 if g('Py_GIL_DISABLED') else 0)\n"
    "print(g('LIBDIR') or '')\n"
    "print(g('INSTSONAME') or '')\n"
    "print(g('LDLIBRARY') or '')\n"
    "print(sys.base_prefix)\n"
    "print(sys.base_exec_prefix)\n"
    "print(sysconfig.get_path('stdlib'))\n"
    "print('pneucosim-probe-end')\n";

/* Run `exe -I -S -c probe_code` (no PYTHON* variable applies, no site); its output into out. */
static int run_probe(const Python *py, const char *exe, char *out, size_t size, Report *tried)
{
    int fds[2], status = 0, rc, timed_out = 0;
    size_t n = 0;
    pid_t pid;
    posix_spawn_file_actions_t actions;
    char *argv[] = {(char *) exe, "-I", "-S", "-c", (char *) probe_code, NULL};
    struct timespec start, now;

    if (pipe2(fds, O_CLOEXEC) != 0) {
        note(tried, "%s: pipe: %s", py->origin, strerror(errno));
        return 0;
    }
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    rc = posix_spawn(&pid, exe, &actions, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    if (rc != 0) {
        close(fds[0]);
        note(tried, "%s: cannot run it: %s", py->origin, strerror(rc));
        return 0;
    }
    clock_gettime(CLOCK_MONOTONIC, &start);
    for (;;) {
        struct pollfd p = {fds[0], POLLIN, 0};
        long elapsed;
        ssize_t got;
        clock_gettime(CLOCK_MONOTONIC, &now);
        elapsed = (now.tv_sec - start.tv_sec) * 1000 + (now.tv_nsec - start.tv_nsec) / 1000000;
        if (elapsed >= PROBE_TIMEOUT_MS) {
            timed_out = 1;
            break;
        }
        rc = poll(&p, 1, (int) (PROBE_TIMEOUT_MS - elapsed));
        if (rc < 0 && errno == EINTR)
            continue;
        if (rc <= 0) {
            timed_out = rc == 0;
            break;
        }
        got = read(fds[0], out + n, size - 1 - n);
        if (got < 0 && errno == EINTR)
            continue;
        if (got <= 0)
            break;
        n += (size_t) got;
        if (n + 1 >= size)
            break;
    }
    out[n] = '\0';
    close(fds[0]);
    if (timed_out)
        kill(pid, SIGKILL);
    while ((rc = waitpid(pid, &status, 0)) < 0 && errno == EINTR)
        ;
    if (timed_out) {
        note(tried, "%s: did not answer within %d s", py->origin, PROBE_TIMEOUT_MS / 1000);
        return 0;
    }
    if (!strstr(out, "pneucosim-probe-end\n")) {
        /* rc < 0 (ECHILD): the host reaps its children itself; the missing end line says enough */
        if (rc == pid && WIFSIGNALED(status))
            note(tried, "%s: did not run (killed by signal %d)", py->origin, WTERMSIG(status));
        else if (rc == pid && WIFEXITED(status))
            note(tried, "%s: did not run (exit status %d)", py->origin, WEXITSTATUS(status));
        else
            note(tried, "%s: did not run", py->origin);
        return 0;
    }
    return 1;
}

static char *next_line(char **cursor)
{
    char *line = *cursor, *end = strchr(line, '\n');
    if (!end)
        return NULL;
    *end = '\0';
    *cursor = end + 1;
    return line;
}

/* Ask a python executable for its version, libpython and prefix. */
static int describe_executable(Python *py, const char *exe, Report *tried)
{
    char out[4 * PATH_MAX + 256], *cursor = out, *line[8], name[32] = "";
    char soname_path[2 * PATH_MAX + 2];
    int major = 0, i;
    if (!run_probe(py, exe, out, sizeof out, tried))
        return 0;
    for (i = 0; i < 8; i++)
        if (!(line[i] = next_line(&cursor))) {
            note(tried, "%s: unexpected answer", py->origin);
            return 0;
        }
    if (sscanf(line[0], "%31s %d %d %d", name, &major, &py->minor, &py->free_threaded) != 4
        || strcmp(name, "cpython") != 0 || major != 3) {
        note(tried, "%s: not CPython 3 (%s)", py->origin, line[0]);
        return 0;
    }
    py->libpython[0] = '\0';
    if (strstr(line[2], ".so")) {  /* INSTSONAME, e.g. libpython3.11.so.1.0, in LIBDIR */
        snprintf(soname_path, sizeof soname_path, "%s/%s", line[1], line[2]);
        if (is_file(soname_path))
            copy(py->libpython, sizeof py->libpython, soname_path);
    }
    if (!py->libpython[0] && strstr(line[3], ".so")) {  /* LDLIBRARY, e.g. libpython3.11.so */
        snprintf(soname_path, sizeof soname_path, "%s/%s", line[1], line[3]);
        if (is_file(soname_path))
            copy(py->libpython, sizeof py->libpython, soname_path);
    }
    copy(py->prefix, sizeof py->prefix, line[4]);
    if (strcmp(line[4], line[5]) != 0)
        snprintf(py->home, sizeof py->home, "%s:%s", line[4], line[5]);
    else
        copy(py->home, sizeof py->home, line[4]);
    copy(py->stdlib, sizeof py->stdlib, line[6]);
    return 1;
}

/* A setting (PNEUCOSIM_PYTHON or python.txt): a libpython file, a python executable, or a bare
 * command name looked up in PATH and the standard folders. */
static int search_name(const char *name, char *found, size_t size);

static int from_setting(Python *py, const char *value, const char *what, const char *resources,
                        Report *tried)
{
    char path[PATH_MAX];
    const char *base;
    snprintf(py->origin, sizeof py->origin, "%s=%s", what, value);
    if (!strchr(value, '/')) {
        if (!search_name(value, path, sizeof path)) {
            note(tried, "%s: no such command in PATH, /usr/local/bin, /usr/bin, /bin", py->origin);
            return 0;
        }
    } else if (value[0] != '/' && resources) {  /* relative: to the resources folder */
        snprintf(path, sizeof path, "%s/%s", resources, value);
    } else {
        copy(path, sizeof path, value);
    }
    base = strrchr(path, '/') ? strrchr(path, '/') + 1 : path;
    if (!is_file(path)) {
        note(tried, "%s: no such file (%s)", py->origin, path);
        return 0;
    }
    if (!strncmp(base, "libpython", 9))
        return describe_libpython(py, path, -1, tried) && accept_candidate(py, tried);
    if (!is_executable(path)) {
        note(tried, "%s: neither a libpython3.X.so nor an executable", py->origin);
        return 0;
    }
    return describe_executable(py, path, tried) && accept_candidate(py, tried);
}

/* The first line of resources/python.txt that is not blank or a comment; 0 if none. */
static int read_setting(const char *resources, char *value, size_t size, Report *tried)
{
    char path[PATH_MAX + 32], line[PATH_MAX + 2];
    FILE *f;
    snprintf(path, sizeof path, "%s/" SETTING_FILE, resources);
    if (!(f = fopen(path, "r"))) {
        note(tried, "resources/" SETTING_FILE ": %s", errno == ENOENT ? "absent" : strerror(errno));
        return 0;
    }
    while (fgets(line, sizeof line, f)) {
        char *text = trim(line);
        if (*text && *text != '#') {
            copy(value, size, text);
            fclose(f);
            return 1;
        }
    }
    fclose(f);
    note(tried, "resources/" SETTING_FILE ": no setting");
    return 0;
}

/* The interpreter that built the FMU, from resources/pneucosim_build_python.txt (key=value lines). */
static int from_build_record(Python *py, const char *resources, Report *tried)
{
    char path[PATH_MAX + 32], line[2 * PATH_MAX + 32], executable[PATH_MAX] = "";
    FILE *f;
    snprintf(path, sizeof path, "%s/" BUILD_FILE, resources);
    if (!(f = fopen(path, "r"))) {
        note(tried, "the build interpreter: not recorded (no resources/" BUILD_FILE ")");
        return 0;
    }
    memset(py, 0, sizeof *py);
    while (fgets(line, sizeof line, f)) {
        char *text = trim(line), *eq = strchr(text, '=');
        if (*text == '#' || !eq)
            continue;
        *eq = '\0';
        if (!strcmp(text, "version"))
            sscanf(eq + 1, "3.%d", &py->minor);
        else if (!strcmp(text, "libpython"))
            copy(py->libpython, sizeof py->libpython, eq + 1);
        else if (!strcmp(text, "home"))
            copy(py->home, sizeof py->home, eq + 1);
        else if (!strcmp(text, "prefix"))
            copy(py->prefix, sizeof py->prefix, eq + 1);
        else if (!strcmp(text, "stdlib"))
            copy(py->stdlib, sizeof py->stdlib, eq + 1);
        else if (!strcmp(text, "executable"))
            copy(executable, sizeof executable, eq + 1);
    }
    fclose(f);
    snprintf(py->origin, sizeof py->origin, "the build interpreter %s", executable);
    return accept_candidate(py, tried);
}

static const char *const standard_dirs[] = {"/usr/local/bin", "/usr/bin", "/bin"};

/* The folders searched for python3 / python3.X: PATH, the standard ones, then /opt/(any)/bin. */
typedef struct {
    char *dirs[256];
    int n;
    char *path_copy;
    glob_t opt;
} Folders;

static void folders_open(Folders *f)
{
    const char *path = getenv("PATH");
    char *save = NULL, *dir;
    size_t i;
    memset(f, 0, sizeof *f);
    if (path && (f->path_copy = strdup(path)))
        for (dir = strtok_r(f->path_copy, ":", &save); dir && f->n < 200; dir = strtok_r(NULL, ":", &save))
            if (dir[0] == '/')
                f->dirs[f->n++] = dir;
    for (i = 0; i < sizeof standard_dirs / sizeof *standard_dirs; i++)
        f->dirs[f->n++] = (char *) standard_dirs[i];
    if (glob("/opt/*/bin", GLOB_ONLYDIR | GLOB_NOSORT, NULL, &f->opt) == 0)
        for (i = 0; i < f->opt.gl_pathc && f->n < 256; i++)
            f->dirs[f->n++] = f->opt.gl_pathv[i];
}

static void folders_close(Folders *f)
{
    free(f->path_copy);
    globfree(&f->opt);
}

static int search_name(const char *name, char *found, size_t size)
{
    Folders f;
    int i, ok = 0;
    folders_open(&f);
    for (i = 0; i < f.n && !ok; i++) {
        snprintf(found, size, "%s/%s", f.dirs[i], name);
        ok = is_executable(found);
    }
    folders_close(&f);
    return ok;
}

/* Step d: python3, then python3.X (newest first), in every folder; each executable asked once. */
static int from_search(Python *py, Report *tried)
{
    static char seen[64][PATH_MAX];
    Folders f;
    int n_seen = 0, minor, i, j, found = 0, looked = 0;
    char name[32], exe[PATH_MAX + 32], real_exe[PATH_MAX];
    folders_open(&f);
    for (minor = -1; minor <= MAX_MINOR - MIN_MINOR && !found; minor++) {
        if (minor < 0)
            snprintf(name, sizeof name, "python3");
        else
            snprintf(name, sizeof name, "python3.%d", MAX_MINOR - minor);
        for (i = 0; i < f.n && !found; i++) {
            snprintf(exe, sizeof exe, "%s/%s", f.dirs[i], name);
            if (!is_executable(exe) || !realpath(exe, real_exe))
                continue;
            for (j = 0; j < n_seen && strcmp(seen[j], real_exe); j++)
                ;
            if (j < n_seen)
                continue;  /* the same interpreter under another name (python3 -> python3.11) */
            if (n_seen < 64)
                copy(seen[n_seen++], PATH_MAX, real_exe);
            looked++;
            memset(py, 0, sizeof *py);
            snprintf(py->origin, sizeof py->origin, "%s", exe);
            found = describe_executable(py, exe, tried) && accept_candidate(py, tried);
        }
    }
    folders_close(&f);
    if (!looked)
        note(tried, "no python3 or python3.X (X >= %d) in PATH (%s) or /usr/local/bin, /usr/bin, /bin, "
                    "/opt/*/bin", MIN_MINOR, getenv("PATH") ? getenv("PATH") : "unset");
    return found;
}

/* A libpython already global in the process but not initialised (e.g. a host linked against it). */
static int from_loaded(Python *py, void *initialized, Report *tried)
{
    Dl_info info;
    const char *(*version)(void) = (const char *(*)(void)) dlsym(RTLD_DEFAULT, "Py_GetVersion");
    int minor = -1;
    memset(py, 0, sizeof *py);
    if (!dladdr(initialized, &info) || !info.dli_fname) {
        note(tried, "a libpython is loaded in the process, but where from is unknown");
        return 0;
    }
    snprintf(py->origin, sizeof py->origin, "the libpython already loaded in this process (%s)", info.dli_fname);
    if (version)
        sscanf(version(), "3.%d", &minor);
    if (!describe_libpython(py, info.dli_fname, minor, tried))
        return 0;
    return usable(py, tried);  /* already global: nothing to load */
}

enum { FOUND, NOT_FOUND, EXPLICIT_FAILED, NOT_USABLE };

/* Steps b-d; step a (and a loaded, uninitialised libpython) is handled by the caller; resources: the
 * FMU's resources folder (checked already). */
static int find_python(Python *py, const char *resources, Report *tried)
{
    const char *env = getenv("PNEUCOSIM_PYTHON");
    char setting[PATH_MAX];
    memset(py, 0, sizeof *py);
    if (env && *env)
        return from_setting(py, env, "PNEUCOSIM_PYTHON", resources, tried) ? FOUND : EXPLICIT_FAILED;
    note(tried, "PNEUCOSIM_PYTHON: not set");
    if (read_setting(resources, setting, sizeof setting, tried))
        return from_setting(py, setting, "resources/" SETTING_FILE, resources, tried) ? FOUND : EXPLICIT_FAILED;
    if (from_build_record(py, resources, tried))
        return FOUND;
    return from_search(py, tried) ? FOUND : NOT_FOUND;
}

/* ---------------------------------------------------------------- loading pythonfmu's binary */

__attribute__((constructor)) static void find_self(void)
{
    Dl_info info;
    if (dladdr((void *) find_self, &info) && info.dli_fname && !realpath(info.dli_fname, self_path))
        copy(self_path, sizeof self_path, info.dli_fname);
}

/* pythonfmu 0.7.0 releases its interpreter state twice when the process exits: the C++ destructor of
 * its global std::shared_ptr<PyState> runs first (an exit handler registered when its binary was
 * loaded), then its ELF destructor (onLibraryUnload) assigns nullptr to that destroyed shared_ptr and
 * releases the freed control block again: a write into freed memory, which glibc reported later as
 * "corrupted double-linked list" (abort) in a Python host that had run the FMU; in a host whose freed
 * memory still reads as a live count it is a second destructor call through a stale vtable (SIGSEGV).
 * The cure is its own finalizePythonInterpreter (pyState = nullptr) before either: called from an
 * exit handler registered after pythonfmu's binary was loaded, so that it runs before pythonfmu's
 * (exit handlers run in reverse order; registered from this library, it runs at its dlclose when the
 * host unloads the FMU first). Instances still alive keep their own references: only the global one
 * goes. (Windows needs nothing: there DllMain's detach runs before the DLL's C++ destructors.) */
static void (*real_finalizePythonInterpreter)(void);

static void release_python_state(void)
{
    if (real_finalizePythonInterpreter)
        real_finalizePythonInterpreter();
}

static int load_real(Report *tried)
{
    char path[PATH_MAX + 32];
    size_t n = strlen(self_path);
    if (real)
        return 1;
    copy(path, sizeof path, self_path);
    if (n > 3 && !strcmp(path + n - 3, ".so"))
        path[n - 3] = '\0';
    strncat(path, REAL_SUFFIX, sizeof path - strlen(path) - 1);
    if (!(real = dlopen(path, RTLD_NOW | RTLD_LOCAL))) {
        const char *error = dlerror();
        note(tried, "cannot load pythonfmu's binary %s: %s", path, error ? error : "?");
        return 0;
    }
    real_fmi2Instantiate = (fmi2InstantiateTYPE *) dlsym(real, "fmi2Instantiate");
    real_fmi2FreeInstance = (fmi2FreeInstanceTYPE *) dlsym(real, "fmi2FreeInstance");
#define PNEUCOSIM_RESOLVE(name, parameters, arguments) real_##name = (name##TYPE *) dlsym(real, #name);
    PNEUCOSIM_FORWARDED(PNEUCOSIM_RESOLVE)
    if (!real_fmi2Instantiate) {
        note(tried, "%s has no fmi2Instantiate", path);
        return 0;
    }
    real_finalizePythonInterpreter = (void (*)(void)) dlsym(real, "finalizePythonInterpreter");
    if (real_finalizePythonInterpreter)
        atexit(release_python_state);
    return 1;
}

/* ---------------------------------------------------------------- the resources pythonfmu reads */

/* Is fmuResourceLocation a folder pythonfmu can start from: slavemodule.txt, and the module it names on
 * its first line (<module>.py)? pythonfmu calls a NULL class and crashes the host otherwise. Writes the
 * folder into path and the plain file:// URI given to pythonfmu (which only decodes %20) into uri. */
static int resources_usable(const char *location, char *path, size_t size, char *uri, size_t uri_size,
                            char *why, size_t why_size)
{
    char file[PATH_MAX + 64], module[256] = "";
    FILE *f;
    if (!uri_to_path(location, path, size)) {
        snprintf(why, why_size, "it is not a file:// URI");
        return 0;
    }
    if (strstr(path, "%20")) {
        snprintf(why, why_size, "pythonfmu would turn the percent-20 escape in the folder name %s into a space", path);
        return 0;
    }
    snprintf(file, sizeof file, "%s/slavemodule.txt", path);
    if (!(f = fopen(file, "r"))) {
        snprintf(why, why_size, "%s: %s", file, strerror(errno));
        return 0;
    }
    if (!fgets(module, sizeof module, f))
        module[0] = '\0';
    fclose(f);
    module[strcspn(module, "\n")] = '\0';  /* pythonfmu reads the first line as it is (std::getline) */
    snprintf(file, sizeof file, "%s/%s.py", path, module);
    if (!module[0] || !is_file(file)) {
        snprintf(why, why_size, "no %s (named by slavemodule.txt)", file);
        return 0;
    }
    snprintf(uri, uri_size, "file://%s", path);
    return 1;
}

/* ---------------------------------------------------------------- starting pythonfmu's instance */

/* The message as the logger's format, without directives (as pc_log does): a host that reads only the
 * format (fmpy, pneucosim) sees the text. */
static void log_to_host(const fmi2CallbackFunctions *callbacks, fmi2String instance, fmi2Status status,
                        fmi2String category, char *message)
{
    for (char *p = message; *p; p++)
        if (*p == '%')
            *p = '_';
    callbacks->logger(callbacks->componentEnvironment, instance, status, category, message);
}

/* For fmi2Instantiate (fmi2_guarded.h): the resources checked, a Python found, pythonfmu's binary
 * loaded and its fmi2Instantiate called; NULL after one message when any of it fails. */
static fmi2Component pc_start_real(fmi2String instanceName, fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                   const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                   fmi2Boolean loggingOn)
{
    static Report tried;  /* large: not on the host thread's stack */
    static char message[sizeof tried.text + 2 * PATH_MAX + 512];
    char resources[PATH_MAX], uri[PATH_MAX + 8], why[2 * PATH_MAX + 64];
    int (*initialized)(void), set_home = 0, result = NOT_FOUND;
    fmi2Component c = NULL;
    Python py;

    pthread_mutex_lock(&lock);
    if (!resources_usable(fmuResourceLocation, resources, sizeof resources, uri, sizeof uri, why, sizeof why)) {
        snprintf(message, sizeof message, "fmi2Instantiate: fmuResourceLocation = %s is not this FMU's resources "
                 "folder: %s", fmuResourceLocation ? fmuResourceLocation : "NULL", why);
        log_to_host(functions, instanceName, fmi2Error, "logStatusError", message);
        pthread_mutex_unlock(&lock);
        return NULL;
    }
    tried.len = 0;
    tried.text[0] = '\0';
    initialized = (int (*)(void)) dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (initialized && initialized()) {  /* a. a Python runs in this process: use it as it is */
        Dl_info info;
        memset(&py, 0, sizeof py);
        snprintf(py.origin, sizeof py.origin, "the Python already running in this process (%s)",
                 dladdr((void *) initialized, &info) && info.dli_fname ? info.dli_fname : "?");
        result = FOUND;
    } else if (python_ready) {           /* found earlier in this process, not running now */
        py = chosen;
        result = usable(&py, &tried) ? FOUND : NOT_USABLE;
    } else if (initialized) {            /* a libpython is global already but not started */
        result = from_loaded(&py, (void *) initialized, &tried) ? FOUND : NOT_USABLE;
    } else {
        result = find_python(&py, resources, &tried);
    }
    if (result == FOUND && !(initialized && initialized())) {
        python_ready = 1;
        chosen = py;
        if (!getenv("PYTHONHOME") || !*getenv("PYTHONHOME"))
            set_home = setenv("PYTHONHOME", py.home, 1) == 0;
    }
    if (result == FOUND && !load_real(&tried))
        result = NOT_USABLE;
    if (result != FOUND) {
        static const char *const reasons[] = {
            [NOT_FOUND] = "no usable Python found",
            [EXPLICIT_FAILED] = "the chosen interpreter is not usable (an explicit choice is not "
                                "replaced by another interpreter)",
            [NOT_USABLE] = "the Python in this process is not usable"};
        if (set_home)
            unsetenv("PYTHONHOME");
        snprintf(message, sizeof message,
                 "pneucosim: cannot start Python for this FMU: %s; it needs CPython 3.%d or newer with a "
                 "shared libpython. Tried: %s. To choose an interpreter, set the environment variable "
                 "PNEUCOSIM_PYTHON to a python executable or a libpython3.X.so file, or write that path "
                 "into %s/" SETTING_FILE ".",
                 reasons[result], MIN_MINOR, tried.text, resources);
        log_to_host(functions, instanceName, fmi2Error, "logStatusError", message);
        pthread_mutex_unlock(&lock);
        return NULL;
    }
    c = real_fmi2Instantiate(instanceName, fmi2CoSimulation, fmuGUID, uri, functions, visible, loggingOn);
    if (set_home)
        unsetenv("PYTHONHOME");  /* read by Py_Initialize only: leave the host's environment as it was */
    if (py.libpython[0])
        snprintf(message, sizeof message, "pneucosim: Python 3.%d from %s: %s, PYTHONHOME=%s%s", py.minor,
                 py.origin, py.libpython, getenv("PYTHONHOME") ? getenv("PYTHONHOME") : py.home,
                 getenv("PYTHONHOME") ? " (set by the host)" : "");
    else
        snprintf(message, sizeof message, "pneucosim: Python: %s", py.origin);
    if (!c)
        log_to_host(functions, instanceName, fmi2Error, "logStatusError",
                    strcat(message, "; pythonfmu's fmi2Instantiate failed (with loggingOn its own "
                                    "messages say why)"));
    else if (loggingOn)
        log_to_host(functions, instanceName, fmi2OK, "logAll", message);
    pthread_mutex_unlock(&lock);
    return c;
}

#include "fmi2_guarded.h"
