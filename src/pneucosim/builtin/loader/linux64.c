/* pneucosim FMU loader for Linux x86-64: binaries/linux64/<modelIdentifier>.so of a pneucosim FMU. The
 * logic is the portable core's (core.c; the search order in loader.h); this file gives its hooks.
 *
 * pythonfmu's binary (kept unchanged beside this one as <modelIdentifier>.pythonfmu.so) is not linked
 * against any libpython: it needs one whose symbols are already global in the process when it is loaded
 * (it uses the data symbol _Py_NoneStruct, which the dynamic linker resolves at load time, so this
 * cannot be lazy), and CPython's extension modules (math, _ctypes, ...) need those global symbols too.
 * FMI hosts load FMUs with RTLD_LOCAL. This library depends on no libpython. Here
 *   - a Python runs in the process when Py_IsInitialized is reachable through the global symbols and
 *     returns 1; a libpython whose Py_IsInitialized returns 0 is loaded but not started;
 *   - a candidate's library is made global: dlopen(RTLD_NOW | RTLD_GLOBAL); its home is its prefix
 *     (prefix:exec_prefix when they differ), set as PYTHONHOME through setenv;
 *   - the platform's own places (step c): the interpreter that built the FMU (recorded in
 *     <resources>/pneucosim_build_python.txt) if its libpython and standard library still exist, then
 *     python3, then python3.X for X = 40 down to 10, in each folder of PATH and in /usr/local/bin,
 *     /usr/bin, /bin and /opt/(any)/bin: each one is run once (python -I -S -c ...) and asked for its
 *     version, its shared libpython and its prefix; the first usable one wins;
 *   - pythonfmu's binary is loaded RTLD_NOW | RTLD_LOCAL.
 *
 * Compiled by pneucosim (standalone.py) per model with the system C compiler:
 *   cc -shared -fPIC -O2 -s -fvisibility=hidden -I<FMI 2.0 headers> -I<fmu_src/c> -I<pc_variables.h>
 *      linux64.c core.c guard.c -o <id>.so -ldl -lpthread -lm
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
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "loader.h"

/* Paths are cut at LPATH (and then fail to exist), never overflowed: no warning for that. */
#pragma GCC diagnostic ignored "-Wformat-truncation"

extern char **environ;

#define PROBE_TIMEOUT_MS 30000
#define BUILD_FILE "pneucosim_build_python.txt"
#define REAL_SUFFIX ".pythonfmu.so"

const char PLAT_SEP = '/';
const char PLAT_LIST_SEP = ':';
const char *const PLAT_NEEDS = "with a shared libpython";
const char *const PLAT_CHOICES = "a python executable or a libpython3.X.so file";
const char *const PLAT_COMMAND_PLACES = "PATH, /usr/local/bin, /usr/bin, /bin";

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static char self_path[PATH_MAX];  /* this library, found in the constructor */

void plat_lock(void) { pthread_mutex_lock(&lock); }
void plat_unlock(void) { pthread_mutex_unlock(&lock); }

int plat_is_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

static int is_executable(const char *path)
{
    return plat_is_file(path) && access(path, X_OK) == 0;
}

FILE *plat_fopen(const char *path) { return fopen(path, "r"); }

const char *plat_getenv(const char *name, char *buf, size_t size)
{
    const char *value = getenv(name);
    if (!value || !*value)
        return NULL;
    copy(buf, size, value);
    return buf;
}

void plat_set_home(const char *home)
{
    if (home)
        setenv("PYTHONHOME", home, 1);
    else
        unsetenv("PYTHONHOME");
}

/* file:///a, file:/a, file://localhost/a; trailing slashes dropped. */
int plat_uri_path(const char *rest, char *path, size_t size)
{
    size_t n;
    if (!strncmp(rest, "//localhost/", 12))
        rest += 11;
    else if (!strncmp(rest, "//", 2))
        rest += 2;
    if (*rest != '/')
        return 0;
    copy(path, size, rest);
    n = strlen(path);
    while (n > 1 && path[n - 1] == '/')
        path[--n] = '\0';
    return 1;
}

void plat_uri_for_pythonfmu(const char *path, char *uri, size_t size) { snprintf(uri, size, "file://%s", path); }

int plat_is_command(const char *value) { return !strchr(value, '/'); }
int plat_is_relative(const char *path) { return path[0] != '/'; }

/* Is py's library there with its standard library (nothing is loaded)? */
int plat_check(Python *py, Report *tried)
{
    if (!plat_is_file(py->library)) {
        note(tried, "%s: no shared libpython (%s)", py->origin,
             py->library[0] ? py->library : "not built with --enable-shared");
        return 0;
    }
    if (!has_stdlib(py->stdlib)) {
        note(tried, "%s: no standard library (no %s/encodings/__init__.py)", py->origin, py->stdlib);
        return 0;
    }
    return 1;
}

/* Make py's libpython global. */
int plat_load_python(const Python *py, Report *tried)
{
    void *lib = dlopen(py->library, RTLD_NOW | RTLD_GLOBAL);
    if (!lib) {
        const char *error = dlerror();
        note(tried, "%s: cannot load %s: %s", py->origin, py->library, error ? error : "?");
        return 0;
    }
    if (!dlsym(lib, "Py_IsInitialized")) {
        note(tried, "%s: %s is not a libpython", py->origin, py->library);
        dlclose(lib);
        return 0;
    }
    return 1;
}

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
    copy(py->library, sizeof py->library, path);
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
    py->library[0] = '\0';
    if (strstr(line[2], ".so")) {  /* INSTSONAME, e.g. libpython3.11.so.1.0, in LIBDIR */
        snprintf(soname_path, sizeof soname_path, "%s/%s", line[1], line[2]);
        if (plat_is_file(soname_path))
            copy(py->library, sizeof py->library, soname_path);
    }
    if (!py->library[0] && strstr(line[3], ".so")) {  /* LDLIBRARY, e.g. libpython3.11.so */
        snprintf(soname_path, sizeof soname_path, "%s/%s", line[1], line[3]);
        if (plat_is_file(soname_path))
            copy(py->library, sizeof py->library, soname_path);
    }
    copy(py->prefix, sizeof py->prefix, line[4]);
    if (strcmp(line[4], line[5]) != 0)
        snprintf(py->home, sizeof py->home, "%s:%s", line[4], line[5]);
    else
        copy(py->home, sizeof py->home, line[4]);
    copy(py->stdlib, sizeof py->stdlib, line[6]);
    return 1;
}


/* A setting's file: a libpython3.X.so, or a python executable to ask. */
int plat_describe(Python *py, const char *path, Report *tried)
{
    const char *base = strrchr(path, '/') ? strrchr(path, '/') + 1 : path;
    if (!strncmp(base, "libpython", 9))
        return describe_libpython(py, path, -1, tried);
    if (!is_executable(path)) {
        note(tried, "%s: neither a libpython3.X.so nor an executable", py->origin);
        return 0;
    }
    return describe_executable(py, path, tried);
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
            copy(py->library, sizeof py->library, eq + 1);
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

int plat_find_command(const char *name, char *found, size_t size)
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


int plat_search(Python *py, const char *resources, Report *tried)
{
    return from_build_record(py, resources, tried) || from_search(py, tried);
}

int plat_running(Python *py, Report *tried)
{
    Dl_info info;
    int (*initialized)(void) = (int (*)(void)) dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    (void) tried;
    if (!initialized || !initialized())
        return -1;
    snprintf(py->origin, sizeof py->origin, "the Python already running in this process (%s)",
             dladdr((void *) initialized, &info) && info.dli_fname ? info.dli_fname : "?");
    return 1;
}

int plat_loaded(Python *py, Report *tried)
{
    void *initialized = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    return initialized ? from_loaded(py, initialized, tried) : -1;
}

__attribute__((constructor)) static void find_self(void)
{
    Dl_info info;
    if (dladdr((void *) find_self, &info) && info.dli_fname && !realpath(info.dli_fname, self_path))
        copy(self_path, sizeof self_path, info.dli_fname);
}

void *plat_open_real(Report *tried)
{
    char path[PATH_MAX + 32];
    size_t n = strlen(self_path);
    void *lib;
    copy(path, sizeof path, self_path);
    if (n > 3 && !strcmp(path + n - 3, ".so"))
        path[n - 3] = '\0';
    strncat(path, REAL_SUFFIX, sizeof path - strlen(path) - 1);
    if (!(lib = dlopen(path, RTLD_NOW | RTLD_LOCAL))) {
        const char *error = dlerror();
        note(tried, "cannot load pythonfmu's binary %s: %s", path, error ? error : "?");
    }
    return lib;
}

void (*plat_symbol(void *library, const char *name))(void) { return (void (*)(void)) dlsym(library, name); }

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

void plat_after_real(void *library)
{
    real_finalizePythonInterpreter = (void (*)(void)) dlsym(library, "finalizePythonInterpreter");
    if (real_finalizePythonInterpreter)
        atexit(release_python_state);
}
