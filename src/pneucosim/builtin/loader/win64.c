/* pneucosim FMU loader for Windows x86-64: binaries/win64/<modelIdentifier>.dll of a pneucosim FMU. The
 * logic is the portable core's (core.c; the search order in loader.h); this file gives its hooks, which
 * take and give UTF-8 and call Windows' wide-character functions.
 *
 * pythonfmu's win64 binary, kept unchanged beside this one as <modelIdentifier>.pythonfmu.dll, imports
 * python3.dll (CPython's stable-ABI forwarder, which forwards to python3X.dll) and MSVCP140.dll; when
 * Windows cannot find python3.dll the host fails to load the FMU at all. This DLL imports no Python. Here
 *   - a Python is in the process when a python3X.dll is loaded (e.g. fmpy); it runs when its
 *     Py_IsInitialized returns 1;
 *   - a setting names a python.exe (the python3X.dll beside it is used; a venv's python.exe leads to its
 *     base interpreter through pyvenv.cfg) or a python3X.dll (python3.dll: the python3X.dll beside it);
 *   - the platform's own places (step c): the interpreters registered as PEP 514 asks (what the py
 *     launcher lists), HKEY_CURRENT_USER, then HKEY_LOCAL_MACHINE, Software\Python\PythonCore\3.X\
 *     InstallPath, 3.X >= 3.10 newest first (tags such as 3.13t or 3.12-32 are other builds: skipped);
 *     then python.exe in each folder of PATH;
 *   - a candidate needs python3X.dll and python3.dll in its folder and its standard library there
 *     (<folder>\Lib\encodings\__init__.py, or python3X.zip for the embeddable distribution);
 *   - python3X.dll and python3.dll are loaded from that folder, so that pythonfmu's import of python3.dll
 *     resolves to them (a DLL already loaded is found by its name); PYTHONHOME (that folder, when it has
 *     a Lib) is set through ucrtbase's environment too, which python3X.dll reads.
 * pythonfmu gets the resources as file:///C:/... (it drops the first 8 characters).
 *
 * Cross-compiled by pneucosim (standalone.py) per model when Debian's mingw-w64 compiler is installed:
 *   x86_64-w64-mingw32-gcc -shared -O2 -s -static-libgcc -D__USE_MINGW_ANSI_STDIO=1 -I<FMI 2.0 headers>
 *      -I<fmu_src/c> -I<pc_variables.h> win64.c core.c guard.c -o <id>.dll -ladvapi32
 */
#define WIN32_LEAN_AND_MEAN
#define UNICODE
#define _UNICODE
#include <windows.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#include "loader.h"

#define WPATH 1024
#define REAL_SUFFIX ".pythonfmu.dll"

const char PLAT_SEP = '\\';
const char PLAT_LIST_SEP = ';';
const char *const PLAT_NEEDS = "(python3X.dll)";
const char *const PLAT_CHOICES = "a python.exe or a python3X.dll";
const char *const PLAT_COMMAND_PLACES = "PATH";

static SRWLOCK lock = SRWLOCK_INIT;

void plat_lock(void) { AcquireSRWLockExclusive(&lock); }
void plat_unlock(void) { ReleaseSRWLockExclusive(&lock); }

/* ---------------------------------------------------------------- UTF-8 and wide characters */

static const wchar_t *wide(const char *text, wchar_t *out, int size)
{
    if (!MultiByteToWideChar(CP_UTF8, 0, text, -1, out, size))
        out[0] = L'\0';
    out[size - 1] = L'\0';
    return out;
}

static const char *utf8(const wchar_t *text, char *out, int size)
{
    if (!WideCharToMultiByte(CP_UTF8, 0, text, -1, out, size, NULL, NULL))
        out[0] = '\0';
    out[size - 1] = '\0';
    return out;
}

int plat_is_file(const char *path)
{
    wchar_t w[WPATH];
    DWORD a = GetFileAttributesW(wide(path, w, WPATH));
    return a != INVALID_FILE_ATTRIBUTES && !(a & FILE_ATTRIBUTE_DIRECTORY);
}

FILE *plat_fopen(const char *path)
{
    wchar_t w[WPATH];
    return _wfopen(wide(path, w, WPATH), L"r");
}

const char *plat_getenv(const char *name, char *buf, size_t size)
{
    static wchar_t value[32768];
    wchar_t w[64];
    DWORD n = GetEnvironmentVariableW(wide(name, w, 64), value, 32768);
    if (n == 0 || n >= 32768)
        return NULL;
    return utf8(value, buf, (int) size);
}

typedef int(__cdecl *wputenv_s_t)(const wchar_t *, const wchar_t *);

/* CPython reads PYTHONHOME through the C runtime (ucrtbase.dll, shared by the process), whose copy of
 * the environment SetEnvironmentVariable does not update: set both. home NULL removes it. */
void plat_set_home(const char *home)
{
    wchar_t w[WPATH];
    HMODULE ucrt = GetModuleHandleW(L"ucrtbase.dll");
    wputenv_s_t wputenv_s;
    if (!ucrt)
        ucrt = LoadLibraryW(L"ucrtbase.dll");
    wputenv_s = ucrt ? (wputenv_s_t) (void (*)(void)) GetProcAddress(ucrt, "_wputenv_s") : NULL;
    if (home)
        wide(home, w, WPATH);
    if (wputenv_s)
        wputenv_s(L"PYTHONHOME", home ? w : L"");
    SetEnvironmentVariableW(L"PYTHONHOME", home ? w : NULL);
}

/* file:///C:/a/resources -> C:\a\resources; file://server/share -> \\server\share. */
int plat_uri_path(const char *rest, char *path, size_t size)
{
    size_t n;
    if (!strncmp(rest, "///", 3))
        rest += 3;                      /* file:///C:/... */
    else if (!_strnicmp(rest, "//localhost/", 12))
        rest += 12;
    else if (!strncmp(rest, "//", 2))
        ;                               /* file://server/share: keep \\server\share */
    else if (rest[0] == '/')
        rest += 1;                      /* file:/C:/... */
    copy(path, size, rest);
    for (char *p = path; *p; p++)
        if (*p == '/')
            *p = '\\';
    n = strlen(path);
    while (n > 3 && path[n - 1] == '\\')
        path[--n] = '\0';
    return 1;
}

void plat_uri_for_pythonfmu(const char *path, char *uri, size_t size)
{
    snprintf(uri, size, "file:///%s", path);
    for (char *p = uri + 8; *p; p++)
        if (*p == '\\')
            *p = '/';
}

int plat_is_command(const char *value) { return !strchr(value, '\\') && !strchr(value, '/') && !strchr(value, ':'); }

int plat_is_relative(const char *path)
{
    return !(path[0] == '\\' || path[0] == '/' || (path[0] && path[1] == ':'));
}

int plat_find_command(const char *name, char *path, size_t size)
{
    wchar_t w[WPATH], found[WPATH], *unused;
    if (!SearchPathW(NULL, wide(name, w, WPATH), L".exe", WPATH, found, &unused))
        return 0;
    utf8(found, path, (int) size);
    return 1;
}

/* ---------------------------------------------------------------- describing a candidate */

static void dirname_of(char *path)
{
    char *slash = strrchr(path, '\\'), *other = strrchr(path, '/');
    if (other > slash)
        slash = other;
    if (slash)
        *slash = '\0';
}

static const char *basename_of(const char *path)
{
    const char *slash = strrchr(path, '\\'), *other = strrchr(path, '/');
    if (other > slash)
        slash = other;
    return slash ? slash + 1 : path;
}

/* The candidate whose python3X.dll is dll, in folder dir. */
static void describe(Python *py, const char *dir, int minor)
{
    py->minor = minor;
    snprintf(py->library, sizeof py->library, "%s\\python3%d.dll", dir, minor);
    copy(py->prefix, sizeof py->prefix, dir);
    snprintf(py->stdlib, sizeof py->stdlib, "%s\\Lib", dir);
}

static int describe_dll(Python *py, const char *path, Report *tried)
{
    int minor = -1;
    char tail[16] = "", dir[LPATH];
    if (sscanf(basename_of(path), "python3%d%15s", &minor, tail) < 2 || _stricmp(tail, ".dll") != 0) {
        note(tried, "%s: not a python3X.dll", py->origin);
        return 0;
    }
    copy(dir, sizeof dir, path);
    dirname_of(dir);
    describe(py, dir, minor);
    copy(py->library, sizeof py->library, path);
    return 1;
}

/* The newest python3X.dll in dir (X >= 10). */
static int dll_in(Python *py, const char *dir)
{
    char path[LPATH + 32];
    for (int minor = MAX_MINOR; minor >= MIN_MINOR; minor--) {
        snprintf(path, sizeof path, "%s\\python3%d.dll", dir, minor);
        if (plat_is_file(path)) {
            describe(py, dir, minor);
            return 1;
        }
    }
    return 0;
}

/* python.exe: the python3X.dll beside it, or (a venv) beside the interpreter pyvenv.cfg names. */
static int describe_exe(Python *py, const char *path, Report *tried)
{
    char dir[LPATH], cfg[LPATH + 32], line[LPATH];
    copy(dir, sizeof dir, path);
    dirname_of(dir);
    if (dll_in(py, dir))
        return 1;
    for (int level = 0; level < 2; level++) {  /* venv\Scripts\python.exe -> venv\pyvenv.cfg */
        FILE *f;
        snprintf(cfg, sizeof cfg, "%s\\pyvenv.cfg", dir);
        if ((f = plat_fopen(cfg))) {
            while (fgets(line, sizeof line, f)) {
                char *eq = strchr(line, '=');
                if (eq && !strncmp(line, "home", 4) && dll_in(py, trim(eq + 1))) {
                    fclose(f);
                    return 1;
                }
            }
            fclose(f);
        }
        dirname_of(dir);
    }
    note(tried, "%s: no python3X.dll (X >= %d) beside it", py->origin, MIN_MINOR);
    return 0;
}

int plat_describe(Python *py, const char *path, Report *tried)
{
    size_t n = strlen(path);
    if (n > 4 && !_stricmp(path + n - 4, ".dll")) {
        if (!_stricmp(basename_of(path), "python3.dll")) {  /* the forwarder: its folder decides */
            char dir[LPATH];
            copy(dir, sizeof dir, path);
            dirname_of(dir);
            if (!dll_in(py, dir)) {
                note(tried, "%s: no python3X.dll beside it", py->origin);
                return 0;
            }
            return 1;
        }
        return describe_dll(py, path, tried);
    }
    return describe_exe(py, path, tried);
}

/* ---------------------------------------------------------------- checking and loading a candidate */

int plat_check(Python *py, Report *tried)
{
    char path[LPATH + 64];
    if (!plat_is_file(py->library)) {
        note(tried, "%s: no %s", py->origin, py->library);
        return 0;
    }
    snprintf(path, sizeof path, "%s\\python3.dll", py->prefix);
    if (!plat_is_file(path)) {
        note(tried, "%s: no python3.dll beside %s (pythonfmu's binary needs it)", py->origin, py->library);
        return 0;
    }
    if (has_stdlib(py->stdlib)) {
        copy(py->home, sizeof py->home, py->prefix);  /* PYTHONHOME only with a Lib folder */
        return 1;
    }
    py->home[0] = '\0';
    snprintf(path, sizeof path, "%s\\python3%d.zip", py->prefix, py->minor);
    if (!plat_is_file(path)) {
        note(tried, "%s: no standard library (no %s\\Lib\\encodings\\__init__.py, no python3%d.zip)", py->origin,
             py->prefix, py->minor);
        return 0;
    }
    return 1;
}

static void describe_error(char *out, size_t size, DWORD code)
{
    wchar_t text[512];
    size_t n;
    if (!FormatMessageW(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, NULL, code, 0, text, 512, NULL))
        _snwprintf(text, 512, L"error %lu", (unsigned long) code);
    text[511] = L'\0';
    utf8(text, out, (int) size);
    for (n = strlen(out); n && strchr("\r\n .", out[n - 1]); n--)
        out[n - 1] = '\0';
}

static HMODULE load(const char *path)
{
    wchar_t w[WPATH];
    return LoadLibraryExW(wide(path, w, WPATH), NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
}

int plat_load_python(const Python *py, Report *tried)
{
    char forwarder[LPATH + 64], error[512];
    snprintf(forwarder, sizeof forwarder, "%s\\python3.dll", py->prefix);
    if (!load(py->library) || !load(forwarder)) {
        describe_error(error, sizeof error, GetLastError());
        note(tried, "%s: cannot load %s: %s", py->origin, py->library, error);
        return 0;
    }
    return 1;
}

/* ---------------------------------------------------------------- the platform's own places */

/* PEP 514: HKCU then HKLM, Software\Python\PythonCore\3.X\InstallPath, newest X first. */
static int from_registry(Python *py, Report *tried)
{
    static const HKEY roots[] = {HKEY_CURRENT_USER, HKEY_LOCAL_MACHINE};
    static const char *const root_names[] = {"HKEY_CURRENT_USER", "HKEY_LOCAL_MACHINE"};
    int registered = 0;
    for (int minor = MAX_MINOR; minor >= MIN_MINOR; minor--)
        for (int r = 0; r < 2; r++) {
            wchar_t key[128], dir[WPATH];
            char folder[LPATH], key_text[128];
            DWORD size = sizeof dir;
            _snwprintf(key, 128, L"Software\\Python\\PythonCore\\3.%d\\InstallPath", minor);
            if (RegGetValueW(roots[r], key, NULL, RRF_RT_REG_SZ | RRF_SUBKEY_WOW6464KEY, NULL, dir, &size)
                != ERROR_SUCCESS)
                continue;
            registered++;
            memset(py, 0, sizeof *py);
            snprintf(py->origin, sizeof py->origin, "%s\\%s", root_names[r], utf8(key, key_text, 128));
            utf8(dir, folder, LPATH);
            for (size_t n = strlen(folder); n > 3 && (folder[n - 1] == '\\' || folder[n - 1] == '/'); n--)
                folder[n - 1] = '\0';  /* InstallPath usually ends with a backslash */
            describe(py, folder, minor);
            if (accept_candidate(py, tried))
                return 1;
        }
    if (!registered)
        note(tried, "no CPython 3.%d or newer registered (HKEY_CURRENT_USER or HKEY_LOCAL_MACHINE "
                    "\\Software\\Python\\PythonCore\\3.X\\InstallPath)", MIN_MINOR);
    return 0;
}

/* python.exe in the folders of PATH. */
static int from_path(Python *py, Report *tried)
{
    static char path[3 * 32768];
    char *dir, *next, exe[LPATH + 32];
    int looked = 0;
    if (!plat_getenv("PATH", path, sizeof path))
        path[0] = '\0';
    for (dir = path; dir; dir = next) {
        if ((next = strchr(dir, ';')))
            *next++ = '\0';
        if (!dir[0])
            continue;
        snprintf(exe, sizeof exe, "%s\\python.exe", dir);
        if (!plat_is_file(exe))
            continue;
        looked++;
        memset(py, 0, sizeof *py);
        copy(py->origin, sizeof py->origin, exe);
        if (describe_exe(py, exe, tried) && accept_candidate(py, tried))
            return 1;
    }
    if (!looked)
        note(tried, "no python.exe on PATH");
    return 0;
}

int plat_search(Python *py, const char *resources, Report *tried)
{
    (void) resources;  /* the build interpreter (Linux's first place) is a Linux path: not used here */
    return from_registry(py, tried) || from_path(py, tried);
}

/* ---------------------------------------------------------------- a Python in the process */

/* A python3X.dll already in the process (X from newest to 3.6: any Python host), and its file. */
static HMODULE loaded_python(char *file, size_t size)
{
    wchar_t name[32], path[WPATH];
    for (int minor = MAX_MINOR; minor >= 6; minor--) {
        HMODULE h;
        _snwprintf(name, 32, L"python3%d.dll", minor);
        if ((h = GetModuleHandleW(name)) && GetProcAddress(h, "Py_IsInitialized")) {
            if (!GetModuleFileNameW(h, path, WPATH))
                wcscpy(path, L"?");
            utf8(path, file, (int) size);
            return h;
        }
    }
    return NULL;
}

int plat_running(Python *py, Report *tried)
{
    char file[LPATH];
    HMODULE h = loaded_python(file, sizeof file);
    int (*initialized)(void) = h ? (int (*)(void)) (void (*)(void)) GetProcAddress(h, "Py_IsInitialized") : NULL;
    int answer;
    if (!initialized || !initialized())
        return -1;
    snprintf(py->origin, sizeof py->origin, "the Python already running in this process (%s)", file);
    answer = describe_dll(py, file, tried) && plat_load_python(py, tried);  /* python3.dll for pythonfmu */
    py->library[0] = '\0';  /* nothing chosen: logged as the process's own */
    return answer;
}

int plat_loaded(Python *py, Report *tried)
{
    char file[LPATH];
    if (!loaded_python(file, sizeof file))
        return -1;
    snprintf(py->origin, sizeof py->origin, "the python DLL already loaded in this process (%s)", file);
    return describe_dll(py, file, tried) && accept_candidate(py, tried);
}

/* ---------------------------------------------------------------- pythonfmu's binary */

void *plat_open_real(Report *tried)
{
    wchar_t self_path[WPATH];
    char path[LPATH + 32], error[512];
    HMODULE self = NULL, lib;
    size_t n;
    if (!GetModuleHandleExW(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCWSTR) (void *) &plat_open_real, &self)
        || !GetModuleFileNameW(self, self_path, WPATH)) {
        note(tried, "cannot find this DLL's own path");
        return NULL;
    }
    utf8(self_path, path, LPATH);
    n = strlen(path);
    if (n > 4 && !_stricmp(path + n - 4, ".dll"))
        path[n - 4] = '\0';
    strncat(path, REAL_SUFFIX, sizeof path - strlen(path) - 1);
    if (!(lib = load(path))) {
        DWORD code = GetLastError();
        describe_error(error, sizeof error, code);
        note(tried, "cannot load pythonfmu's binary %s: %s%s", path, error,
             code == ERROR_MOD_NOT_FOUND ? " (it needs MSVCP140.dll: the Microsoft Visual C++ Redistributable)" : "");
    }
    return lib;
}

void (*plat_symbol(void *library, const char *name))(void)
{
    return (void (*)(void)) GetProcAddress((HMODULE) library, name);
}

void plat_after_real(void *library)
{
    (void) library;  /* Windows needs nothing: DllMain's detach runs before the DLL's C++ destructors */
}
