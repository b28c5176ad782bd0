/* A plain C FMI 2.0 master for any model of the family with continuous states
 * (tests/test_fmu_native_states.py: SpringDamper on x86_64 and, cross-compiled, on
 * aarch64-linux under qemu-user; meant for TubeGas too).  No Python in this process.
 * POSIX (dlopen).
 *
 *   host_states LIB GUID cs NX NZ H N REALS INTS [VR=VALUE ...]
 *       co-simulation: instantiate, setupExperiment (no tolerance, start 0), the
 *       parameters VR=VALUE (fmi2SetReal) in initialization mode, then N steps of H;
 *       one line per step: "cs STATUS T R... I..." with the Real variables REALS and the
 *       Integer variables INTS (value references, comma-separated, "-" for none);
 *   host_states LIB GUID me NX NZ H N REALS INTS [VR=VALUE ...]
 *       model exchange with NX states and NZ event indicators, integrated here by forward Euler with step H (shortened to a time
 *       event), events from the indicators' sign changes, time events and
 *       fmi2CompletedIntegratorStep; one line per step:
 *       "me STATUS T EVENT R... I..." (EVENT: 0 none, 1 state, 2 time, 3 step).
 *
 * Numbers print with %.17g (they read back exactly).  Log messages print as
 * "log STATUS CATEGORY MESSAGE".
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h" /* types only: the functions come from the library */

#define MAXV 64

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    va_list ap;
    (void)env;
    (void)name;
    printf("log %d %s ", (int)status, category ? category : "-");
    va_start(ap, message);
    vprintf(message, ap); /* the message is a format (the FMU escapes its '%') */
    va_end(ap);
    printf("\n");
}

static void *lib;
static void *sym(const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "host_states: %s not found: %s\n", name, dlerror());
        exit(2);
    }
    return f;
}

#define FN(name) static fmi2##name##TYPE *name
FN(Instantiate); FN(FreeInstance); FN(SetupExperiment); FN(EnterInitializationMode); FN(ExitInitializationMode);
FN(Terminate); FN(SetReal); FN(GetReal); FN(GetInteger); FN(DoStep); FN(EnterEventMode); FN(NewDiscreteStates);
FN(EnterContinuousTimeMode); FN(CompletedIntegratorStep); FN(GetEventIndicators); FN(SetTime);
FN(GetContinuousStates); FN(SetContinuousStates); FN(GetDerivatives);
#define LOAD(name) *(void **)(&name) = sym("fmi2" #name)

static size_t parse_vrs(const char *s, fmi2ValueReference *out)
{
    size_t n = 0;
    char *end;
    if (strcmp(s, "-") == 0)
        return 0;
    while (*s && n < MAXV) {
        out[n++] = (fmi2ValueReference)strtoul(s, &end, 10);
        s = (*end == ',') ? end + 1 : end;
    }
    return n;
}

static fmi2ValueReference rv[MAXV], iv[MAXV];
static size_t nr, ni;

static void print_values(fmi2Component c)
{
    fmi2Real r[MAXV];
    fmi2Integer k[MAXV];
    size_t i;
    if (nr && GetReal(c, rv, nr, r) > fmi2Warning) {
        printf(" getReal-failed\n");
        return;
    }
    if (ni && GetInteger(c, iv, ni, k) > fmi2Warning) {
        printf(" getInteger-failed\n");
        return;
    }
    for (i = 0; i < nr; i++)
        printf(" %.17g", r[i]);
    for (i = 0; i < ni; i++)
        printf(" %d", (int)k[i]);
    printf("\n");
}

/* the event iteration; returns the next time event (INFINITY if none) */
static double event_iteration(fmi2Component c)
{
    fmi2EventInfo info;
    info.newDiscreteStatesNeeded = fmi2True;
    info.terminateSimulation = fmi2False;
    while (info.newDiscreteStatesNeeded && !info.terminateSimulation)
        if (NewDiscreteStates(c, &info) > fmi2Warning) {
            printf("newDiscreteStates-failed\n");
            exit(1);
        }
    return info.nextEventTimeDefined ? info.nextEventTime : INFINITY;
}

int main(int argc, char **argv)
{
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    double h;
    long n, k;
    int me, a;
    size_t nx, nz;
    if (argc < 10) {
        fprintf(stderr, "usage: host_states LIB GUID cs|me NX NZ H N REALS INTS [VR=VALUE ...]\n");
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "host_states: %s\n", dlerror());
        return 2;
    }
    LOAD(Instantiate); LOAD(FreeInstance); LOAD(SetupExperiment); LOAD(EnterInitializationMode);
    LOAD(ExitInitializationMode); LOAD(Terminate); LOAD(SetReal); LOAD(GetReal); LOAD(GetInteger); LOAD(DoStep);
    LOAD(EnterEventMode); LOAD(NewDiscreteStates); LOAD(EnterContinuousTimeMode); LOAD(CompletedIntegratorStep);
    LOAD(GetEventIndicators); LOAD(SetTime); LOAD(GetContinuousStates); LOAD(SetContinuousStates);
    LOAD(GetDerivatives);
    me = strcmp(argv[3], "me") == 0;
    nx = (size_t)strtoul(argv[4], NULL, 10);
    nz = (size_t)strtoul(argv[5], NULL, 10);
    h = strtod(argv[6], NULL);
    n = strtol(argv[7], NULL, 10);
    nr = parse_vrs(argv[8], rv);
    ni = parse_vrs(argv[9], iv);
    if (nx > MAXV || nz > MAXV) {
        fprintf(stderr, "host_states: at most %d states and indicators\n", MAXV);
        return 2;
    }
    c = Instantiate("host_states", me ? fmi2ModelExchange : fmi2CoSimulation, argv[2], "", &cb, fmi2False,
                    fmi2False);
    if (!c) {
        printf("instantiate-failed\n");
        return 1;
    }
    if (SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning ||
        EnterInitializationMode(c) > fmi2Warning) {
        printf("init-failed\n");
        return 1;
    }
    for (a = 10; a < argc; a++) {
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[a], NULL, 10);
        const char *eq = strchr(argv[a], '=');
        fmi2Real v = eq ? strtod(eq + 1, NULL) : 0.0;
        if (SetReal(c, &vr, 1, &v) > fmi2Warning) {
            printf("set-failed %s\n", argv[a]);
            return 1;
        }
    }
    if (ExitInitializationMode(c) > fmi2Warning) {
        printf("init-failed\n");
        return 1;
    }
    if (!me) {
        double t = 0.0;
        for (k = 0; k < n; k++) {
            fmi2Status s = DoStep(c, t, h, fmi2True);
            t = (double)(k + 1) * h;
            printf("cs %d %.17g", (int)s, t);
            print_values(c);
        }
    } else {
        size_t i;
        double x[MAXV], dx[MAXV], z[MAXV], z0[MAXV], t = 0.0, next;
        next = event_iteration(c);
        EnterContinuousTimeMode(c);
        if (nz)
            GetEventIndicators(c, z0, nz);
        for (k = 0; k < n; k++) {
            int event = 0;
            fmi2Boolean enter = fmi2False, term = fmi2False;
            double step = h;
            fmi2Status s;
            if (t + step >= next) {
                step = next - t;
                event = 2;
            }
            GetContinuousStates(c, x, nx);
            GetDerivatives(c, dx, nx);
            for (i = 0; i < nx; i++)
                x[i] += step * dx[i];
            t = event == 2 ? next : t + step;
            SetTime(c, t);
            SetContinuousStates(c, x, nx);
            s = CompletedIntegratorStep(c, fmi2True, &enter, &term);
            if (nz) {
                GetEventIndicators(c, z, nz);
                for (i = 0; i < nz; i++)
                    if ((z[i] > 0.0) != (z0[i] > 0.0))
                        event = event ? event : 1;
            }
            if (enter && !event)
                event = 3;
            if (event) {
                EnterEventMode(c);
                next = event_iteration(c);
                EnterContinuousTimeMode(c);
                if (nz)
                    GetEventIndicators(c, z, nz);
            }
            for (i = 0; i < nz; i++)
                z0[i] = z[i];
            printf("me %d %.17g %d", (int)s, t, event);
            print_values(c);
        }
    }
    Terminate(c);
    FreeInstance(c);
    dlclose(lib);
    return 0;
}
