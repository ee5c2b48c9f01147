/* A Windows FMI 2.0 host that makes the calls it reads from stdin, for the misuse fuzzer under wine
 * (tests/support/misuse/wine.py drives it; tests/test_misuse.py cross-compiles it with mingw-w64).
 *
 *   win_misuse_host DLL [PRELOAD...]
 *       Loads each PRELOAD DLL, then DLL (LoadLibrary, as Windows FMI hosts do). Then, per stdin line
 *       "<fmi2 function> <argument>...", calls the function and answers with one "M <status> <hex>"
 *       line per log message, one "O <argument index> <value>,..." line per array or pointer argument
 *       (its values after the call) and a last "R <result>" line (a status, a component in hex, a hex
 *       string, or "-").
 *
 * Arguments: N NULL; i<integer>; d<double> (nan, inf, -inf or decimal); s<hex bytes> a string;
 * c<hex> a component; K0/K1 callbacks without/with a logger; A<t><n>:<v>,... an input array and
 * B<t><n> an output array of n elements; &<t> a pointer to one output element; P<n> a pointer to a
 * scratch buffer. Types t: u fmi2ValueReference, i int, d double, s string, c bytes, p pointer,
 * z size_t. Exit status: 0 at the end of stdin, 1 on a malformed line.
 */
#include <windows.h>
#include <fcntl.h>
#include <io.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define MAX_ARGS 8
typedef struct {
    char kind, type;        /* token letter, element type */
    size_t n;               /* elements (arrays) */
    void *p;                /* pointer argument */
    long long i;
    double d;
} Arg;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void) env, (void) instance, (void) category;
    printf("M %d ", (int) status);
    for (const unsigned char *m = (const unsigned char *) (message ? message : ""); *m; m++)
        printf("%02x", *m);
    printf("\n");
}

static int nibble(char c)
{
    return c >= 'a' ? c - 'a' + 10 : c - '0';
}

static char *unhex(const char *text)
{
    size_t n = strlen(text) / 2;
    char *out = calloc(n + 1, 1);
    for (size_t k = 0; k < n; k++)
        out[k] = (char) (nibble(text[2 * k]) * 16 + nibble(text[2 * k + 1]));
    return out;
}

static double number(const char *t)
{
    if (!strcmp(t, "nan"))
        return NAN;
    if (!strcmp(t, "inf") || !strcmp(t, "-inf"))
        return t[0] == '-' ? -INFINITY : INFINITY;
    return strtod(t, NULL);
}

static size_t size_of(char type)
{
    return type == 'd' ? sizeof(double) : type == 'u' ? sizeof(fmi2ValueReference) : type == 'i' ? sizeof(int)
           : type == 'c' ? 1 : type == 'z' ? sizeof(size_t) : sizeof(void *);
}

static void element(Arg *a, size_t k, const char *v)
{
    char *p = (char *) a->p + k * size_of(a->type);
    if (a->type == 'd')
        *(double *) p = number(v);
    else if (a->type == 'u')
        *(fmi2ValueReference *) p = (fmi2ValueReference) strtoull(v, NULL, 10);
    else if (a->type == 'i')
        *(int *) p = (int) strtoll(v, NULL, 10);
    else if (a->type == 's')
        *(char **) p = strcmp(v, "N") ? unhex(v) : NULL;
}

static int parse(char *token, Arg *a)
{
    static fmi2CallbackFunctions with = {logger, calloc, free, NULL, NULL}, without = {NULL, calloc, free, NULL, NULL};
    static char scratch[256];
    memset(a, 0, sizeof *a);
    a->kind = token[0];
    switch (token[0]) {
    case 'N': return 1;
    case 'i': a->i = strtoll(token + 1, NULL, 10); return 1;
    case 'd': a->d = number(token + 1); return 1;
    case 's': a->p = unhex(token + 1); return 1;
    case 'c': a->p = (void *) (uintptr_t) strtoull(token + 1, NULL, 16); return 1;
    case 'K': a->p = token[1] == '1' ? &with : &without; return 1;
    case 'P': a->p = scratch; return 1;
    case '&': a->type = token[1], a->n = 1, a->p = calloc(1, 16); return 1;
    case 'A': case 'B': {
        char *items = strchr(token, ':'), *save = NULL;
        a->type = token[1];
        a->n = strtoull(token + 2, NULL, 10);
        a->p = calloc(a->n ? a->n : 1, size_of(a->type) > 8 ? size_of(a->type) : 8);
        if (token[0] == 'A' && items) {
            size_t k = 0;
            for (char *v = strtok_r(items + 1, ",", &save); v && k < a->n; v = strtok_r(NULL, ",", &save))
                element(a, k++, v);
        }
        return 1;
    }
    default: return 0;
    }
}

static void output(int index, const Arg *a)
{
    printf("O %d ", index);
    for (size_t k = 0; k < a->n; k++) {
        const char *p = (const char *) a->p + k * size_of(a->type);
        if (k)
            printf(",");
        if (a->type == 'd')
            printf("%.17g", *(const double *) p);
        else if (a->type == 'i')
            printf("%d", *(const int *) p);
        else if (a->type == 'u')
            printf("%u", *(const unsigned *) p);
        else if (a->type == 'z')
            printf("%llu", (unsigned long long) *(const size_t *) p);
        else if (a->type == 's' && *(char *const *) p)
            for (const unsigned char *s = *(const unsigned char *const *) p; *s; s++)
                printf("%02x", *s);
        else
            printf("%llx", (unsigned long long) (uintptr_t) *(void *const *) p);
    }
    printf("\n");
}

/* Pointer-sized arguments in order (integers and pointers), for the calls without doubles. */
#define W(k) ((k) < n ? (a[k].kind == 'i' ? (intptr_t) a[k].i : (intptr_t) a[k].p) : 0)
typedef intptr_t (*Call7)(intptr_t, intptr_t, intptr_t, intptr_t, intptr_t, intptr_t, intptr_t);

static void call(FARPROC f, const char *name, Arg *a, int n)
{
    intptr_t r;
    if (!strcmp(name, "fmi2GetTypesPlatform") || !strcmp(name, "fmi2GetVersion")) {
        const char *s = ((const char *(*)(void)) (void (*)(void)) f)();
        printf("R s");
        for (; s && *s; s++)
            printf("%02x", (unsigned char) *s);
        printf("\n");
        return;
    }
    if (!strcmp(name, "fmi2SetupExperiment"))
        r = ((fmi2SetupExperimentTYPE *) (void (*)(void)) f)(a[0].p, (int) a[1].i, a[2].d, a[3].d, (int) a[4].i, a[5].d);
    else if (!strcmp(name, "fmi2DoStep"))
        r = ((fmi2DoStepTYPE *) (void (*)(void)) f)(a[0].p, a[1].d, a[2].d, (int) a[3].i);
    else
        r = ((Call7) (void (*)(void)) f)(W(0), W(1), W(2), W(3), W(4), W(5), W(6));
    for (int k = 0; k < n; k++)
        if (a[k].kind == 'A' || a[k].kind == 'B' || a[k].kind == '&')
            output(k, &a[k]);
    if (!strcmp(name, "fmi2Instantiate"))
        printf("R %llx\n", (unsigned long long) (uintptr_t) r);
    else if (!strcmp(name, "fmi2FreeInstance"))
        printf("R -\n");
    else
        printf("R %d\n", (int) r);
}

/* One line of stdin into line (without its end), read with ReadFile in blocks (msvcrt's fgets on a pipe
 * is slow under wine); 0 at the end. */
static int read_line(char *line, size_t size)
{
    static char buffer[1 << 16];
    static DWORD have, at;
    size_t n = 0;
    for (;;) {
        if (at == have) {
            at = 0;
            if (!ReadFile(GetStdHandle(STD_INPUT_HANDLE), buffer, sizeof buffer, &have, NULL) || !have)
                return 0;
        }
        char c = buffer[at++];
        if (c == '\n')
            break;
        if (n + 1 < size)
            line[n++] = c;
    }
    line[n] = '\0';
    return 1;
}

int main(int argc, char **argv)
{
    static char line[1 << 16];
    HMODULE lib = NULL;
    if (argc < 2) {
        fprintf(stderr, "usage: win_misuse_host DLL [PRELOAD...]\n");
        return 1;
    }
    _setmode(_fileno(stdout), _O_BINARY);
    for (int i = 2; i < argc; i++)
        if (!LoadLibraryA(argv[i]))
            fprintf(stderr, "host: LoadLibrary %s failed: error %lu\n", argv[i], (unsigned long) GetLastError());
    if (!(lib = LoadLibraryA(argv[1]))) {
        fprintf(stderr, "host: LoadLibrary %s failed: error %lu\n", argv[1], (unsigned long) GetLastError());
        return 1;
    }
    printf("ready\n");
    fflush(stdout);
    while (read_line(line, sizeof line)) {
        Arg a[MAX_ARGS];
        char *save = NULL, *name = strtok_r(line, " \r\n", &save);
        int n = 0;
        FARPROC f = name ? GetProcAddress(lib, name) : NULL;
        if (!f) {
            fprintf(stderr, "host: no function %s\n", name ? name : "");
            return 1;
        }
        for (char *t = strtok_r(NULL, " \r\n", &save); t && n < MAX_ARGS; t = strtok_r(NULL, " \r\n", &save))
            if (!parse(t, &a[n++])) {
                fprintf(stderr, "host: bad argument %s\n", t);
                return 1;
            }
        call(f, name, a, n);
        fflush(stdout);
    }
    return 0;
}
