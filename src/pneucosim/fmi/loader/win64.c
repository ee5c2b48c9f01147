/* pneucosim FMU loader for Windows x86-64: binaries/win64/<modelIdentifier>.dll of a pneucosim FMU.
 *
 * The Windows counterpart of linux64.c (read that first). pythonfmu's win64 binary, kept unchanged
 * beside this one as <modelIdentifier>.pythonfmu.dll, imports python3.dll (CPython's stable-ABI
 * forwarder, which forwards to python3X.dll) and MSVCP140.dll; when Windows cannot find python3.dll
 * the host fails to load the FMU at all. This DLL imports no Python. In fmi2Instantiate it
 *
 *   1. finds a CPython, in this order, the first step that gives an answer deciding:
 *      a. a Python already in this process (python3X.dll loaded, e.g. fmpy): used as it is;
 *      b. an explicit choice: the environment variable PNEUCOSIM_PYTHON, else the first line of
 *         <resources>\python.txt that is neither blank nor a comment (#): a python.exe (the
 *         python3X.dll beside it is used; a venv's python.exe leads to its base interpreter
 *         through pyvenv.cfg) or a python3X.dll. A bare name is looked for on PATH. A choice that
 *         does not work is an error: the loader then does not look further;
 *      c. (the build interpreter, step c on Linux, is a Linux path: not used here;)
 *      d. the interpreters registered as PEP 514 asks (what the py launcher lists):
 *         HKEY_CURRENT_USER, then HKEY_LOCAL_MACHINE, Software\Python\PythonCore\3.X\InstallPath,
 *         3.X >= 3.10 newest first (tags such as 3.13t or 3.12-32 are other builds: skipped); then
 *         python.exe in each folder of PATH.
 *      A candidate is usable when it is 3.10 or newer, python3X.dll and python3.dll are in its folder,
 *      and its standard library is there (<folder>\Lib\encodings\__init__.py, or python3X.zip for
 *      the embeddable distribution).
 *   2. loads python3X.dll and python3.dll from that folder, so pythonfmu's import of python3.dll
 *      resolves to them (a DLL already loaded is found by its name);
 *   3. sets PYTHONHOME to that folder for the interpreter's start when the host has not set it and
 *      the folder has a Lib (through ucrtbase's environment, which python3X.dll reads), and removes
 *      it afterwards; a PYTHONHOME set by the host is kept if it holds Lib\encodings\__init__.py,
 *      else the candidate is not usable (CPython would abort the host);
 *   4. loads pythonfmu's binary and calls its fmi2Instantiate.
 * Failing and logging as on Linux: one message (fmi2Error, logStatusError), NULL returned; on success
 * one line (fmi2OK, logAll, with loggingOn).
 *
 * The resources are checked first as on Linux (slavemodule.txt and its module), and pythonfmu gets them
 * as file:///C:/... (it drops the first 8 characters); every FMI call goes through the shared guard
 * (fmi2_guarded.h).
 *
 * Cross-compiled by pneucosim (standalone.py) per model when Debian's mingw-w64 compiler is installed:
 *   x86_64-w64-mingw32-gcc -shared -O2 -s -static-libgcc -I<FMI 2.0 headers> -I<fmu_src/c>
 *      -I<pc_variables.h> win64.c fmi2_guard.o -o <id>.dll -ladvapi32
 * (fmi2_guard.o compiled with -D__USE_MINGW_ANSI_STDIO=1: its messages use %zu, unknown to msvcrt.dll).
 */
#define WIN32_LEAN_AND_MEAN
#define UNICODE
#define _UNICODE
#include <windows.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#include "fmi2Functions.h"
#include "fmi2_forward.h"

#define MIN_MINOR 10
#define MAX_MINOR 40
#define WPATH 1024
#define SETTING_FILE L"python.txt"
#define REAL_SUFFIX L".pythonfmu.dll"

typedef struct {
    wchar_t dll[WPATH];     /* ...\python3X.dll */
    wchar_t dir[WPATH];     /* its folder: the Python home */
    wchar_t origin[WPATH + 64];
    int minor;
    int has_lib;            /* dir\Lib\encodings\__init__.py exists (else python3X.zip) */
} Python;

typedef struct {
    wchar_t text[12000];
    size_t len;
} Report;

static SRWLOCK lock = SRWLOCK_INIT;
static HMODULE real;
static fmi2InstantiateTYPE *real_fmi2Instantiate;
static fmi2FreeInstanceTYPE *real_fmi2FreeInstance;
PNEUCOSIM_FORWARDED(PNEUCOSIM_POINTER)
static int python_ready;
static Python chosen;

/* ---------------------------------------------------------------- small helpers */

static void note(Report *r, const wchar_t *format, ...)
{
    va_list args;
    int n;
    size_t room = sizeof r->text / sizeof *r->text;
    if (r->len + 8 >= room)
        return;
    if (r->len) {
        wcscpy(r->text + r->len, L"; ");
        r->len += 2;
    }
    va_start(args, format);
    n = _vsnwprintf(r->text + r->len, room - r->len - 1, format, args);
    va_end(args);
    if (n < 0) {  /* cut */
        r->len = room - 5;
        wcscpy(r->text + r->len, L" ...");
        r->len += 4;
    } else {
        r->len += (size_t) n;
    }
    r->text[r->len] = L'\0';
}

static void wcopy(wchar_t *dst, size_t size, const wchar_t *src)
{
    _snwprintf(dst, size, L"%ls", src ? src : L"");
    dst[size - 1] = L'\0';
}

static int is_file(const wchar_t *path)
{
    DWORD a = GetFileAttributesW(path);
    return a != INVALID_FILE_ATTRIBUTES && !(a & FILE_ATTRIBUTE_DIRECTORY);
}

static void dirname_of(wchar_t *path)
{
    wchar_t *slash = wcsrchr(path, L'\\'), *other = wcsrchr(path, L'/');
    if (other > slash)
        slash = other;
    if (slash)
        *slash = L'\0';
}

static const wchar_t *basename_of(const wchar_t *path)
{
    const wchar_t *slash = wcsrchr(path, L'\\'), *other = wcsrchr(path, L'/');
    if (other > slash)
        slash = other;
    return slash ? slash + 1 : path;
}

static int env(const wchar_t *name, wchar_t *out, DWORD size)
{
    DWORD n = GetEnvironmentVariableW(name, out, size);
    return n > 0 && n < size;
}

static void to_utf8(const wchar_t *text, char *out, int size)
{
    if (!WideCharToMultiByte(CP_UTF8, 0, text, -1, out, size, NULL, NULL))
        out[0] = '\0';
    out[size - 1] = '\0';
}

static int hexdigit(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* file:///C:/a%20b/resources -> C:\a b\resources (UTF-8 decoded); 0 if it is not a file URI. */
static int uri_to_path(const char *uri, wchar_t *out, int size)
{
    char bytes[4 * WPATH];
    size_t n = 0;
    wchar_t *p;
    if (!uri || _strnicmp(uri, "file:", 5) != 0)
        return 0;
    uri += 5;
    if (!strncmp(uri, "///", 3))
        uri += 3;                      /* file:///C:/... */
    else if (!_strnicmp(uri, "//localhost/", 12))
        uri += 12;
    else if (!strncmp(uri, "//", 2))
        ;                              /* file://server/share: keep \\server\share */
    else if (uri[0] == '/')
        uri += 1;                      /* file:/C:/... */
    for (; *uri && n + 1 < sizeof bytes; uri++) {
        if (uri[0] == '%' && hexdigit(uri[1]) >= 0 && hexdigit(uri[2]) >= 0) {
            bytes[n++] = (char) (hexdigit(uri[1]) * 16 + hexdigit(uri[2]));
            uri += 2;
        } else {
            bytes[n++] = *uri;
        }
    }
    bytes[n] = '\0';
    if (!MultiByteToWideChar(CP_UTF8, 0, bytes, -1, out, size))
        return 0;
    for (p = out; *p; p++)
        if (*p == L'/')
            *p = L'\\';
    n = wcslen(out);
    while (n > 3 && out[n - 1] == L'\\')
        out[--n] = L'\0';
    return 1;
}

/* ---------------------------------------------------------------- checking a candidate */

static int check_home(const Python *py, Report *tried)
{
    wchar_t home[WPATH], landmark[WPATH + 64];
    if (!env(L"PYTHONHOME", home, WPATH) || !home[0])
        return 1;
    _snwprintf(landmark, WPATH + 64, L"%ls\\Lib\\encodings\\__init__.py", home);
    landmark[WPATH + 63] = L'\0';
    if (is_file(landmark))
        return 1;
    note(tried, L"%ls: PYTHONHOME=%ls (set by the host) holds no standard library (no %ls; CPython would "
                L"abort)", py->origin, home, landmark);
    return 0;
}

static int usable(Python *py, Report *tried)
{
    wchar_t path[WPATH + 64];
    if (py->minor < MIN_MINOR) {
        note(tried, L"%ls: Python 3.%d is too old (3.%d or newer needed)", py->origin, py->minor, MIN_MINOR);
        return 0;
    }
    if (!is_file(py->dll)) {
        note(tried, L"%ls: no %ls", py->origin, py->dll);
        return 0;
    }
    _snwprintf(path, WPATH + 64, L"%ls\\python3.dll", py->dir);
    if (!is_file(path)) {
        note(tried, L"%ls: no python3.dll beside %ls (pythonfmu's binary needs it)", py->origin, py->dll);
        return 0;
    }
    _snwprintf(path, WPATH + 64, L"%ls\\Lib\\encodings\\__init__.py", py->dir);
    py->has_lib = is_file(path);
    if (!py->has_lib) {
        _snwprintf(path, WPATH + 64, L"%ls\\python3%d.zip", py->dir, py->minor);
        if (!is_file(path)) {
            note(tried, L"%ls: no standard library (no %ls\\Lib\\encodings\\__init__.py, no python3%d.zip)",
                 py->origin, py->dir, py->minor);
            return 0;
        }
    }
    return check_home(py, tried);
}

static void describe_error(wchar_t *out, size_t size, DWORD code)
{
    if (!FormatMessageW(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, NULL, code, 0, out,
                        (DWORD) size, NULL))
        _snwprintf(out, size, L"error %lu", (unsigned long) code);
    out[size - 1] = L'\0';
    for (size_t n = wcslen(out); n && wcschr(L"\r\n .", out[n - 1]); n--)
        out[n - 1] = L'\0';
}

static int load_python(const Python *py, Report *tried)
{
    wchar_t forwarder[WPATH + 64], error[512];
    _snwprintf(forwarder, WPATH + 64, L"%ls\\python3.dll", py->dir);
    if (!LoadLibraryExW(py->dll, NULL, LOAD_WITH_ALTERED_SEARCH_PATH)
        || !LoadLibraryExW(forwarder, NULL, LOAD_WITH_ALTERED_SEARCH_PATH)) {
        describe_error(error, 512, GetLastError());
        note(tried, L"%ls: cannot load %ls: %ls", py->origin, py->dll, error);
        return 0;
    }
    return 1;
}

static int accept_candidate(Python *py, Report *tried)
{
    return usable(py, tried) && load_python(py, tried);
}

/* ---------------------------------------------------------------- describing a candidate */

static int describe_dll(Python *py, const wchar_t *path, Report *tried)
{
    int minor = -1;
    wchar_t tail[16] = L"";
    if (swscanf(basename_of(path), L"python3%d%15ls", &minor, tail) < 2 || _wcsicmp(tail, L".dll") != 0) {
        note(tried, L"%ls: not a python3X.dll", py->origin);
        return 0;
    }
    py->minor = minor;
    wcopy(py->dll, WPATH, path);
    wcopy(py->dir, WPATH, path);
    dirname_of(py->dir);
    return 1;
}

/* The newest python3X.dll in dir (X >= 10). */
static int dll_in(Python *py, const wchar_t *dir)
{
    wchar_t path[WPATH + 32];
    int minor;
    for (minor = MAX_MINOR; minor >= MIN_MINOR; minor--) {
        _snwprintf(path, WPATH + 32, L"%ls\\python3%d.dll", dir, minor);
        path[WPATH + 31] = L'\0';
        if (is_file(path)) {
            py->minor = minor;
            wcopy(py->dll, WPATH, path);
            wcopy(py->dir, WPATH, dir);
            return 1;
        }
    }
    return 0;
}

/* python.exe: the python3X.dll beside it, or (a venv) beside the interpreter pyvenv.cfg names. */
static int describe_exe(Python *py, const wchar_t *path, Report *tried)
{
    wchar_t dir[WPATH], cfg[WPATH + 32];
    int level;
    wcopy(dir, WPATH, path);
    dirname_of(dir);
    if (dll_in(py, dir))
        return 1;
    for (level = 0; level < 2; level++) {  /* venv\Scripts\python.exe -> venv\pyvenv.cfg */
        FILE *f;
        char line[4 * WPATH];
        _snwprintf(cfg, WPATH + 32, L"%ls\\pyvenv.cfg", dir);
        if ((f = _wfopen(cfg, L"r"))) {
            while (fgets(line, sizeof line, f)) {
                char *eq = strchr(line, '='), *value, *end;
                wchar_t home[WPATH];
                if (!eq || strncmp(line, "home", 4) != 0)
                    continue;
                for (value = eq + 1; *value == ' '; value++)
                    ;
                for (end = value + strlen(value); end > value && (end[-1] == '\n' || end[-1] == '\r' || end[-1] == ' ');)
                    *--end = '\0';
                if (MultiByteToWideChar(CP_UTF8, 0, value, -1, home, WPATH) && dll_in(py, home)) {
                    fclose(f);
                    return 1;
                }
            }
            fclose(f);
        }
        dirname_of(dir);
    }
    note(tried, L"%ls: no python3X.dll (X >= %d) beside it", py->origin, MIN_MINOR);
    return 0;
}

static int from_setting(Python *py, const wchar_t *value, const wchar_t *what, const wchar_t *resources,
                        Report *tried)
{
    wchar_t path[WPATH], *unused;
    size_t n;
    _snwprintf(py->origin, WPATH + 64, L"%ls=%ls", what, value);
    py->origin[WPATH + 63] = L'\0';
    if (!wcschr(value, L'\\') && !wcschr(value, L'/') && !wcschr(value, L':')) {
        if (!SearchPathW(NULL, value, L".exe", WPATH, path, &unused)) {
            note(tried, L"%ls: not found on PATH", py->origin);
            return 0;
        }
    } else if (resources && !(value[0] == L'\\' || value[0] == L'/' || (value[0] && value[1] == L':'))) {
        _snwprintf(path, WPATH, L"%ls\\%ls", resources, value);  /* relative: to the resources folder */
    } else {
        wcopy(path, WPATH, value);
    }
    path[WPATH - 1] = L'\0';
    if (!is_file(path)) {
        note(tried, L"%ls: no such file (%ls)", py->origin, path);
        return 0;
    }
    n = wcslen(path);
    if (n > 4 && !_wcsicmp(path + n - 4, L".dll")) {
        if (!_wcsicmp(basename_of(path), L"python3.dll")) {  /* the forwarder: its folder decides */
            wchar_t dir[WPATH];
            wcopy(dir, WPATH, path);
            dirname_of(dir);
            if (!dll_in(py, dir)) {
                note(tried, L"%ls: no python3X.dll beside it", py->origin);
                return 0;
            }
            return accept_candidate(py, tried);
        }
        return describe_dll(py, path, tried) && accept_candidate(py, tried);
    }
    return describe_exe(py, path, tried) && accept_candidate(py, tried);
}

static int read_setting(const wchar_t *resources, wchar_t *value, int size, Report *tried)
{
    wchar_t path[WPATH + 32];
    char line[4 * WPATH];
    FILE *f;
    _snwprintf(path, WPATH + 32, L"%ls\\" SETTING_FILE, resources);
    if (!(f = _wfopen(path, L"r"))) {
        note(tried, L"resources\\" SETTING_FILE L": absent");
        return 0;
    }
    while (fgets(line, sizeof line, f)) {
        char *text = line, *end;
        if (!strncmp(text, "\xEF\xBB\xBF", 3))
            text += 3;  /* a BOM, as Notepad may write */
        while (*text == ' ' || *text == '\t')
            text++;
        for (end = text + strlen(text); end > text && (end[-1] == '\n' || end[-1] == '\r' || end[-1] == ' '
                                                      || end[-1] == '\t');)
            *--end = '\0';
        if (*text && *text != '#') {
            fclose(f);
            return MultiByteToWideChar(CP_UTF8, 0, text, -1, value, size) > 0;
        }
    }
    fclose(f);
    note(tried, L"resources\\" SETTING_FILE L": no setting");
    return 0;
}

/* PEP 514: HKCU then HKLM, Software\Python\PythonCore\3.X\InstallPath, newest X first. */
static int from_registry(Python *py, Report *tried)
{
    static const HKEY roots[] = {HKEY_CURRENT_USER, HKEY_LOCAL_MACHINE};
    static const wchar_t *const root_names[] = {L"HKEY_CURRENT_USER", L"HKEY_LOCAL_MACHINE"};
    int minor, r, registered = 0;
    for (minor = MAX_MINOR; minor >= MIN_MINOR; minor--)
        for (r = 0; r < 2; r++) {
            wchar_t key[128], dir[WPATH];
            DWORD size = sizeof dir;
            _snwprintf(key, 128, L"Software\\Python\\PythonCore\\3.%d\\InstallPath", minor);
            if (RegGetValueW(roots[r], key, NULL, RRF_RT_REG_SZ | RRF_SUBKEY_WOW6464KEY, NULL, dir, &size)
                != ERROR_SUCCESS)
                continue;
            registered++;
            memset(py, 0, sizeof *py);
            _snwprintf(py->origin, WPATH + 64, L"%ls\\%ls", root_names[r], key);
            for (size_t n = wcslen(dir); n > 3 && (dir[n - 1] == L'\\' || dir[n - 1] == L'/'); n--)
                dir[n - 1] = L'\0';  /* InstallPath usually ends with a backslash */
            _snwprintf(py->dll, WPATH, L"%ls\\python3%d.dll", dir, minor);
            wcopy(py->dir, WPATH, dir);
            py->minor = minor;
            if (accept_candidate(py, tried))
                return 1;
        }
    if (!registered)
        note(tried, L"no CPython 3.%d or newer registered (HKEY_CURRENT_USER or HKEY_LOCAL_MACHINE "
                    L"\\Software\\Python\\PythonCore\\3.X\\InstallPath)", MIN_MINOR);
    return 0;
}

/* python.exe in the folders of PATH. */
static int from_path(Python *py, Report *tried)
{
    static wchar_t path[32768];
    wchar_t *dir, *next, exe[WPATH + 32];
    int looked = 0;
    if (!env(L"PATH", path, 32768))
        path[0] = L'\0';
    for (dir = path; dir; dir = next) {
        if ((next = wcschr(dir, L';')))
            *next++ = L'\0';
        if (!dir[0])
            continue;
        _snwprintf(exe, WPATH + 32, L"%ls\\python.exe", dir);
        exe[WPATH + 31] = L'\0';
        if (!is_file(exe))
            continue;
        looked++;
        memset(py, 0, sizeof *py);
        wcopy(py->origin, WPATH + 64, exe);
        if (describe_exe(py, exe, tried) && accept_candidate(py, tried))
            return 1;
    }
    if (!looked)
        note(tried, L"no python.exe on PATH");
    return 0;
}

/* A python3X.dll already in the process (X from newest to 3.6: any Python host). */
static HMODULE loaded_python(void)
{
    wchar_t name[32];
    int minor;
    for (minor = MAX_MINOR; minor >= 6; minor--) {
        HMODULE h;
        _snwprintf(name, 32, L"python3%d.dll", minor);
        if ((h = GetModuleHandleW(name)) && GetProcAddress(h, "Py_IsInitialized"))
            return h;
    }
    return NULL;
}

enum { FOUND, NOT_FOUND, EXPLICIT_FAILED, NOT_USABLE };

static int find_python(Python *py, const wchar_t *resources, Report *tried)
{
    wchar_t value[WPATH];
    memset(py, 0, sizeof *py);
    if (env(L"PNEUCOSIM_PYTHON", value, WPATH) && value[0])
        return from_setting(py, value, L"PNEUCOSIM_PYTHON", resources, tried) ? FOUND : EXPLICIT_FAILED;
    note(tried, L"PNEUCOSIM_PYTHON: not set");
    if (read_setting(resources, value, WPATH, tried))
        return from_setting(py, value, L"resources\\" SETTING_FILE, resources, tried) ? FOUND : EXPLICIT_FAILED;
    if (from_registry(py, tried) || from_path(py, tried))
        return FOUND;
    return NOT_FOUND;
}

/* ---------------------------------------------------------------- the environment python3X.dll reads */

typedef int(__cdecl *wputenv_s_t)(const wchar_t *, const wchar_t *);

/* CPython reads PYTHONHOME through the C runtime (ucrtbase.dll, shared by the process), whose copy of
 * the environment SetEnvironmentVariable does not update: set both. value NULL removes it. */
static void set_pythonhome(const wchar_t *value)
{
    HMODULE ucrt = GetModuleHandleW(L"ucrtbase.dll");
    wputenv_s_t wputenv_s;
    if (!ucrt)
        ucrt = LoadLibraryW(L"ucrtbase.dll");
    wputenv_s = ucrt ? (wputenv_s_t) (void (*)(void)) GetProcAddress(ucrt, "_wputenv_s") : NULL;
    if (wputenv_s)
        wputenv_s(L"PYTHONHOME", value ? value : L"");
    SetEnvironmentVariableW(L"PYTHONHOME", value);
}

/* ---------------------------------------------------------------- loading pythonfmu's binary */

static int load_real(Report *tried)
{
    wchar_t path[WPATH + 32], error[512];
    HMODULE self = NULL;
    size_t n;
    if (real)
        return 1;
    if (!GetModuleHandleExW(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCWSTR) (void *) &fmi2Instantiate, &self)
        || !GetModuleFileNameW(self, path, WPATH)) {
        note(tried, L"cannot find this DLL's own path");
        return 0;
    }
    n = wcslen(path);
    if (n > 4 && !_wcsicmp(path + n - 4, L".dll"))
        path[n - 4] = L'\0';
    wcscat(path, REAL_SUFFIX);
    if (!(real = LoadLibraryExW(path, NULL, LOAD_WITH_ALTERED_SEARCH_PATH))) {
        DWORD code = GetLastError();
        describe_error(error, 512, code);
        note(tried, L"cannot load pythonfmu's binary %ls: %ls%ls", path, error,
             code == ERROR_MOD_NOT_FOUND ? L" (it needs MSVCP140.dll: the Microsoft Visual C++ Redistributable)"
                                         : L"");
        return 0;
    }
    real_fmi2Instantiate = (fmi2InstantiateTYPE *) (void (*)(void)) GetProcAddress(real, "fmi2Instantiate");
    real_fmi2FreeInstance = (fmi2FreeInstanceTYPE *) (void (*)(void)) GetProcAddress(real, "fmi2FreeInstance");
#define PNEUCOSIM_RESOLVE(name, parameters, arguments) \
    real_##name = (name##TYPE *) (void (*)(void)) GetProcAddress(real, #name);
    PNEUCOSIM_FORWARDED(PNEUCOSIM_RESOLVE)
    if (!real_fmi2Instantiate) {
        note(tried, L"%ls has no fmi2Instantiate", path);
        return 0;
    }
    return 1;
}

static void log_to_host(const fmi2CallbackFunctions *callbacks, fmi2String instance, fmi2Status status,
                        fmi2String category, const wchar_t *message)
{
    static char utf8[4 * sizeof(Report)];
    to_utf8(message, utf8, (int) sizeof utf8);
    for (char *p = utf8; *p; p++)  /* the message as the logger's format, without directives (linux64.c) */
        if (*p == '%')
            *p = '_';
    callbacks->logger(callbacks->componentEnvironment, instance, status, category, utf8);
}

/* ---------------------------------------------------------------- the resources pythonfmu reads */

/* As on Linux (linux64.c): slavemodule.txt and the module it names; uri: file:///C:/... for pythonfmu. */
static int resources_usable(const char *location, wchar_t *path, char *uri, int uri_size, wchar_t *why, int why_size)
{
    wchar_t file[WPATH + 300], module[256];
    char line[256] = "";
    FILE *f;
    if (!uri_to_path(location, path, WPATH)) {
        _snwprintf(why, why_size, L"it is not a file:// URI");
        return 0;
    }
    if (wcsstr(path, L"%20")) {
        _snwprintf(why, why_size, L"pythonfmu would turn the percent-20 escape in the folder name %ls into a space", path);
        return 0;
    }
    _snwprintf(file, WPATH + 300, L"%ls\\slavemodule.txt", path);
    file[WPATH + 299] = L'\0';
    if (!(f = _wfopen(file, L"r"))) {
        _snwprintf(why, why_size, L"no %ls", file);
        return 0;
    }
    if (!fgets(line, sizeof line, f))
        line[0] = '\0';
    fclose(f);
    line[strcspn(line, "\n")] = '\0';  /* pythonfmu reads the first line as it is (std::getline) */
    if (!MultiByteToWideChar(CP_UTF8, 0, line, -1, module, 256))
        module[0] = L'\0';
    _snwprintf(file, WPATH + 300, L"%ls\\%ls.py", path, module);
    file[WPATH + 299] = L'\0';
    if (!module[0] || !is_file(file)) {
        _snwprintf(why, why_size, L"no %ls (named by slavemodule.txt)", file);
        return 0;
    }
    strcpy(uri, "file:///");
    to_utf8(path, uri + 8, uri_size - 8);
    for (char *p = uri + 8; *p; p++)
        if (*p == '\\')
            *p = '/';
    return 1;
}

/* ---------------------------------------------------------------- starting pythonfmu's instance */

/* For fmi2Instantiate (fmi2_guarded.h), as on Linux. */
static fmi2Component pc_start_real(fmi2String instanceName, fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                   const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                   fmi2Boolean loggingOn)
{
    static Report tried;
    static wchar_t message[sizeof tried.text / sizeof(wchar_t) + 2 * WPATH + 512];
    static const wchar_t *const reasons[] = {
        [NOT_FOUND] = L"no usable Python found",
        [EXPLICIT_FAILED] = L"the chosen interpreter is not usable (an explicit choice is not replaced by "
                            L"another interpreter)",
        [NOT_USABLE] = L"the Python in this process is not usable"};
    wchar_t resources_buffer[WPATH], *resources = resources_buffer, home[WPATH], why[2 * WPATH];
    char uri[4 * WPATH + 16];
    const size_t room = sizeof message / sizeof *message;
    int result, set_home = 0;
    HMODULE in_process;
    int (*initialized)(void) = NULL;
    fmi2Component c = NULL;
    Python py;

    AcquireSRWLockExclusive(&lock);
    tried.len = 0;
    tried.text[0] = L'\0';
    if (!resources_usable(fmuResourceLocation, resources_buffer, uri, (int) sizeof uri, why, 2 * WPATH)) {
        _snwprintf(message, room, L"fmi2Instantiate: fmuResourceLocation = %hs is not this FMU's resources folder: %ls",
                   fmuResourceLocation ? fmuResourceLocation : "NULL", why);
        message[room - 1] = L'\0';
        log_to_host(functions, instanceName, fmi2Error, "logStatusError", message);
        ReleaseSRWLockExclusive(&lock);
        return NULL;
    }
    memset(&py, 0, sizeof py);
    if ((in_process = loaded_python()))
        initialized = (int (*)(void)) (void (*)(void)) GetProcAddress(in_process, "Py_IsInitialized");
    if (initialized && initialized()) {  /* a. a Python runs in this process: use it as it is */
        wchar_t path[WPATH];
        if (!GetModuleFileNameW(in_process, path, WPATH))
            wcopy(path, WPATH, L"?");
        _snwprintf(py.origin, WPATH + 64, L"the Python already running in this process (%ls)", path);
        result = describe_dll(&py, path, &tried) && load_python(&py, &tried) ? FOUND : NOT_USABLE;
        py.dll[0] = L'\0';  /* nothing chosen: log it as the process's own */
    } else if (python_ready) {
        py = chosen;
        result = usable(&py, &tried) ? FOUND : NOT_USABLE;
    } else if (in_process) {             /* loaded but not started: it is the one to use */
        wchar_t path[WPATH];
        GetModuleFileNameW(in_process, path, WPATH);
        _snwprintf(py.origin, WPATH + 64, L"the python DLL already loaded in this process (%ls)", path);
        result = describe_dll(&py, path, &tried) && accept_candidate(&py, &tried) ? FOUND : NOT_USABLE;
    } else {
        result = find_python(&py, resources, &tried);
    }
    if (result == FOUND && !(initialized && initialized())) {
        python_ready = 1;
        chosen = py;
        if (py.has_lib && !(env(L"PYTHONHOME", home, WPATH) && home[0])) {
            set_pythonhome(py.dir);
            set_home = 1;
        }
    }
    if (result == FOUND && !load_real(&tried))
        result = NOT_USABLE;
    if (result != FOUND) {
        if (set_home)
            set_pythonhome(NULL);
        _snwprintf(message, room,
                   L"pneucosim: cannot start Python for this FMU: %ls; it needs CPython 3.%d or newer "
                   L"(python3X.dll). Tried: %ls. To choose an interpreter, set the environment variable "
                   L"PNEUCOSIM_PYTHON to a python.exe or a python3X.dll, or write that path into %ls\\"
                   SETTING_FILE L".",
                   reasons[result], MIN_MINOR, tried.text, resources);
        message[room - 1] = L'\0';
        log_to_host(functions, instanceName, fmi2Error, "logStatusError", message);
        ReleaseSRWLockExclusive(&lock);
        return NULL;
    }
    c = real_fmi2Instantiate(instanceName, fmi2CoSimulation, fmuGUID, uri, functions, visible, loggingOn);
    if (set_home)
        set_pythonhome(NULL);
    if (py.dll[0])
        _snwprintf(message, room, L"pneucosim: Python 3.%d from %ls: %ls, PYTHONHOME=%ls", py.minor, py.origin,
                   py.dll, set_home ? py.dir : (env(L"PYTHONHOME", home, WPATH) ? home : L"(unset)"));
    else
        _snwprintf(message, room, L"pneucosim: Python: %ls", py.origin);
    message[room - 1] = L'\0';
    if (!c) {
        wcsncat(message, L"; pythonfmu's fmi2Instantiate failed (with loggingOn its own messages say why)",
                room - wcslen(message) - 1);
        log_to_host(functions, instanceName, fmi2Error, "logStatusError", message);
    } else if (loggingOn) {
        log_to_host(functions, instanceName, fmi2OK, "logAll", message);
    }
    ReleaseSRWLockExclusive(&lock);
    return c;
}

#include "fmi2_guarded.h"
