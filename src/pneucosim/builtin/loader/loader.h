/* The portable core of pneucosim's FMU loaders (core.c) and the hooks each platform gives it
 * (linux64.c, win64.c), as SQLite's os_unix.c and os_win.c serve one VFS: the core does the logic in
 * UTF-8 (the search order, the setting file, the resources check, the messages, the report of what was
 * tried); a platform loads libraries, reads its environment and converts paths.
 *
 * The search order, written once (core.c's pc_start_real and find_python; docs/loader.md links here):
 *   a. a Python already running in this process (a Python host such as fmpy or pneucosim, or an FMU
 *      instantiated earlier) is used as it is: nothing is loaded, PYTHONHOME is left alone; one found
 *      by an earlier fmi2Instantiate of this process is used again; a libpython loaded in the process
 *      but not started is the one to use;
 *   b. an explicit choice: the environment variable PNEUCOSIM_PYTHON, else the first line of
 *      <resources>/python.txt that is neither blank nor a comment (#), a UTF-8 byte order mark skipped.
 *      Either names a python executable or the library itself (libpython3.X.so, python3X.dll); a bare
 *      name is looked for as a command, a relative path is relative to the resources folder. A choice
 *      that does not work is an error: the loader then does not look further;
 *   c. the platform's own places (plat_search): on Linux the interpreter that built the FMU
 *      (<resources>/pneucosim_build_python.txt), then python3 and python3.X (X from 40 down to 10) in
 *      each folder of PATH, /usr/local/bin, /usr/bin, /bin and /opt/(any)/bin; on Windows the
 *      interpreters registered as PEP 514 asks (HKEY_CURRENT_USER, then HKEY_LOCAL_MACHINE, newest
 *      3.X first), then python.exe in each folder of PATH.
 * A candidate is usable when it is CPython 3.10 or newer (not free-threaded), its shared library and
 * its standard library (<stdlib>/encodings/__init__.py; Windows' embeddable zip too) exist, and a
 * PYTHONHOME set by the host holds that standard library (CPython aborts the host otherwise).
 */
#ifndef PNEUCOSIM_LOADER_H
#define PNEUCOSIM_LOADER_H

#include <stdio.h>

#define MIN_MINOR 10           /* CPython 3.10 and newer */
#define MAX_MINOR 40           /* the newest python3.X looked for */
#define LPATH 4096             /* a path in UTF-8 bytes; longer ones are cut (and then fail to exist) */
#define SETTING_FILE "python.txt"

typedef struct {
    char library[LPATH];       /* libpython3.X.so, python3X.dll; "" for the Python running in the process */
    char home[2 * LPATH + 2];  /* the PYTHONHOME to set when the host sets none ("": none) */
    char prefix[LPATH];        /* the folder the standard library lies in */
    char stdlib[LPATH];        /* the standard library folder */
    char origin[LPATH + 64];   /* how it was chosen, for the messages */
    int minor;
    int free_threaded;
} Python;

typedef struct {               /* what was tried, for the failure message */
    char text[12000];
    size_t len;
} Report;

/* ---- the core's helpers for the platforms */
void note(Report *r, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
void copy(char *dst, size_t size, const char *src);
char *trim(char *s);
int has_stdlib(const char *stdlib);        /* <stdlib>/encodings/__init__.py exists */
int accept_candidate(Python *py, Report *tried); /* usable, then its library loaded (plat_load_python) */
int usable(Python *py, Report *tried);      /* version, build, plat_check, the host's PYTHONHOME */

/* ---- the hooks, per platform */
extern const char PLAT_SEP;                 /* '/' or '\\' */
extern const char PLAT_LIST_SEP;            /* between PYTHONHOME's prefix and exec_prefix: ':' or ';' */
extern const char *const PLAT_NEEDS;        /* what a candidate must have, for the failure message */
extern const char *const PLAT_CHOICES;      /* what PNEUCOSIM_PYTHON may name */
extern const char *const PLAT_COMMAND_PLACES; /* where a bare command name is looked for */
void plat_lock(void);
void plat_unlock(void);
int plat_is_file(const char *path);
FILE *plat_fopen(const char *path);         /* for reading, text */
const char *plat_getenv(const char *name, char *buf, size_t size); /* NULL when unset or empty */
void plat_set_home(const char *home);       /* PYTHONHOME for the interpreter's start; NULL removes it */
/* A file URI's path after "file:", percent escapes decoded, as a native folder path; 0 if not one. */
int plat_uri_path(const char *rest, char *path, size_t size);
void plat_uri_for_pythonfmu(const char *path, char *uri, size_t size);  /* what pythonfmu decodes back */
int plat_is_command(const char *value);     /* a bare name (no folder) */
int plat_is_relative(const char *path);
int plat_find_command(const char *name, char *path, size_t size);
/* A setting's file (a python executable or its library) described into py; 0 after a note. */
int plat_describe(Python *py, const char *path, Report *tried);
int plat_check(Python *py, Report *tried);  /* the library (and what a platform needs beside it) */
int plat_load_python(const Python *py, Report *tried);
int plat_search(Python *py, const char *resources, Report *tried); /* step c */
/* A Python in the process: -1 none, else 1 usable (described into py) or 0 (a note says why). */
int plat_running(Python *py, Report *tried);  /* started */
int plat_loaded(Python *py, Report *tried);   /* loaded, not started */
void *plat_open_real(Report *tried);          /* pythonfmu's binary beside this one */
void (*plat_symbol(void *library, const char *name))(void);
void plat_after_real(void *library);          /* once it is loaded */

#endif
