/* host_fmu.h: what the plain C hosts of this folder share: loading an FMU's binary
 * (dlopen; LoadLibrary on Windows, cross-compiled with mingw-w64 and run under Wine),
 * resolving its functions, the logger ("log STATUS CATEGORY MESSAGE"), numbers as
 * "%.17g" and, for the benchmark modes, a clock and an order for qsort.
 *
 * A host defines HOST_NAME (its name in messages) and HOST_FMI (2 or 3) and includes this
 * first: it sets the feature macros before any system header and includes the FMI
 * version's function types (fmpy's FMI headers: types only, the functions come from the
 * library).  It lists the FMU functions it calls as FUNCTIONS(F), F(X) for each fmiVX,
 * then declares them with FUNCTIONS(HOST_DECLARE) and, after host_load, resolves them
 * with FUNCTIONS(HOST_RESOLVE): fmiVX is called as X.  Plain C99.
 */
#ifndef HOST_FMU_H
#define HOST_FMU_H

#if defined(_WIN32)
#define __USE_MINGW_ANSI_STDIO 1
#include <windows.h>
#else
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include <dlfcn.h>
#endif

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#if HOST_FMI == 2
#include "fmi2FunctionTypes.h"
#define HOST_DECLARE(name) static fmi2##name##TYPE *name;
#define HOST_RESOLVE(name) name = (fmi2##name##TYPE *)(intptr_t)host_symbol("fmi2" #name);
#elif HOST_FMI == 3
#include "fmi3FunctionTypes.h"
#define HOST_DECLARE(name) static fmi3##name##TYPE *name;
#define HOST_RESOLVE(name) name = (fmi3##name##TYPE *)(intptr_t)host_symbol("fmi3" #name);
#else
#error "HOST_FMI: 2 or 3"
#endif

#if defined(_WIN32)
static HMODULE host_library;
#else
static void *host_library;
#endif

/* Load the FMU's binary at `path`; exit status 2 with a message if it cannot be loaded. */
static void host_load(const char *path)
{
#if defined(_WIN32)
    host_library = LoadLibraryA(path);
    if (!host_library) {
        fprintf(stderr, "%s: cannot load %s\n", HOST_NAME, path);
        exit(2);
    }
#else
    host_library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!host_library) {
        fprintf(stderr, "%s: cannot load %s: %s\n", HOST_NAME, path, dlerror());
        exit(2);
    }
#endif
}

/* The address of the loaded binary's function `name`; exit status 2 if it has none. */
static void *host_symbol(const char *name)
{
#if defined(_WIN32)
    void *f = (void *)(intptr_t)GetProcAddress(host_library, name);
#else
    void *f = dlsym(host_library, name);
#endif
    if (!f) {
        fprintf(stderr, "%s: %s not found\n", HOST_NAME, name);
        exit(2);
    }
    return f;
}

/* Unload the binary (its instances freed). */
static inline void host_unload(void)
{
#if defined(_WIN32)
    FreeLibrary(host_library);
#else
    dlclose(host_library);
#endif
}

static int host_quiet; /* no log lines (the benchmark modes) */

#if HOST_FMI == 2
static void host_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                        fmi2String message, ...)
{
    va_list ap;
    (void)env, (void)name;
    if (host_quiet)
        return;
    printf("log %d %s ", (int)status, category ? category : "-");
    va_start(ap, message);
    vprintf(message, ap); /* the message is a format (the FMU escapes its '%') */
    va_end(ap);
    printf("\n");
}
#else
static void host_logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env;
    if (host_quiet)
        return;
    printf("log %d %s %s\n", (int)status, category ? category : "-", message ? message : "");
}
#endif

/* The n numbers v, each as " %.17g" (they read back exactly). */
static inline void host_print_doubles(const double *v, int n)
{
    int k;
    for (k = 0; k < n; k++)
        printf(" %.17g", v[k]);
}

/* Nanoseconds of a monotonic clock. */
static inline double host_now_ns(void)
{
#if defined(_WIN32)
    LARGE_INTEGER f, c;
    QueryPerformanceFrequency(&f);
    QueryPerformanceCounter(&c);
    return 1e9 * (double)c.QuadPart / (double)f.QuadPart;
#else
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return 1e9 * (double)ts.tv_sec + (double)ts.tv_nsec;
#endif
}

/* qsort's order of doubles, ascending. */
static inline int host_compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

#endif
