/* A plain C co-simulation master for TubeKinkNative.fmu (tests/test_fmu_native.py,
 * benchmarks/native_step_cost.py): no Python in this process.
 *
 *   host LIB GUID RESOURCE_URI sweep PARTITION P R0 L PHI_REG PHI...
 *       instantiate, setupExperiment, enter/exit initialization (parameters set in
 *       initialization mode), then per PHI: setReal(phi), doStep, getReal(6 outputs),
 *       getDirectionalDerivative(6 outputs, d phi = 1); prints one line per PHI:
 *       "out PHI M Q delta M_star Q_star dM_dphi dM dQ ddelta dM_star dQ_star ddM_dphi"
 *       then a bad input (phi = NaN: fmi2DoStep must discard, with a logged message) and
 *       the recovery, terminate, freeInstance;
 *   host LIB GUID RESOURCE_URI bench STEPS ROUNDS NOUT
 *       STEPS x (setReal(phi) + doStep + getReal(NOUT outputs)), ROUNDS times; prints
 *       "ns_per_step MIN MEDIAN".
 *
 * Always prints "libpython: absent" or "libpython: present" (from /proc/self/maps, at
 * the end) and exits with 3 if libpython was loaded (unless HOST_ALLOW_LIBPYTHON is set).
 * Log messages print as "log STATUS CATEGORY MESSAGE".
 */
#define _POSIX_C_SOURCE 200809L

#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h" /* types only: the functions come from the library */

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
        fprintf(stderr, "host: %s not found: %s\n", name, dlerror());
        exit(2);
    }
    return f;
}

/* the library's functions: fmi2X is called as X */
#define FN(name) static fmi2##name##TYPE *name
FN(Instantiate); FN(FreeInstance); FN(SetupExperiment); FN(EnterInitializationMode); FN(ExitInitializationMode);
FN(Terminate); FN(SetReal); FN(GetReal); FN(SetInteger); FN(DoStep); FN(GetDirectionalDerivative);
#define LOAD(name) name = (fmi2##name##TYPE *)sym("fmi2" #name)

static int python_loaded(void)
{
    char line[4096];
    int found = 0;
    FILE *f = fopen("/proc/self/maps", "r");
    if (!f)
        return -1;
    while (fgets(line, sizeof line, f))
        if (strstr(line, "libpython"))
            found = 1;
    fclose(f);
    return found;
}

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e9 + ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

#define CHECK(call)                                                                     \
    do {                                                                                \
        fmi2Status st_ = (call);                                                        \
        if (st_ != fmi2OK) {                                                            \
            fprintf(stderr, "host: %s returned %d (line %d)\n", #call, (int)st_, __LINE__); \
            exit(4);                                                                    \
        }                                                                               \
    } while (0)

int main(int argc, char **argv)
{
    static const fmi2ValueReference out_vr[6] = {1, 2, 3, 4, 5, 6}, phi_vr = 0, part_vr = 10;
    static const fmi2ValueReference par_vr[4] = {7, 8, 9, 11};
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    int py;

    if (argc < 5) {
        fprintf(stderr, "usage: host LIB GUID RESOURCE_URI sweep|bench ...\n");
        return 1;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "host: cannot load %s: %s\n", argv[1], dlerror());
        return 2;
    }
    LOAD(Instantiate); LOAD(FreeInstance); LOAD(SetupExperiment); LOAD(EnterInitializationMode);
    LOAD(ExitInitializationMode); LOAD(Terminate); LOAD(SetReal); LOAD(GetReal); LOAD(SetInteger); LOAD(DoStep);

    c = Instantiate("host", fmi2CoSimulation, argv[2], argv[3], &cb, fmi2False, fmi2True);
    if (!c) {
        fprintf(stderr, "host: fmi2Instantiate failed\n");
        return 2;
    }
    CHECK(SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(EnterInitializationMode(c));

    if (strcmp(argv[4], "sweep") == 0 && argc >= 10) {
        fmi2Integer partition = atoi(argv[5]);
        fmi2Real par[4], out[6], dout[6], one = 1.0, t = 0.0, nan = strtod("nan", NULL);
        int k, i;
        LOAD(GetDirectionalDerivative);
        for (k = 0; k < 4; k++)
            par[k] = strtod(argv[6 + k], NULL);
        CHECK(SetInteger(c, &part_vr, 1, &partition));
        CHECK(SetReal(c, par_vr, 4, par));
        CHECK(ExitInitializationMode(c));
        for (k = 10; k < argc; k++, t += 1e-3) {
            fmi2Real phi = strtod(argv[k], NULL);
            CHECK(SetReal(c, &phi_vr, 1, &phi));
            CHECK(DoStep(c, t, 1e-3, fmi2True));
            CHECK(GetReal(c, out_vr, 6, out));
            CHECK(GetDirectionalDerivative(c, out_vr, 6, &phi_vr, 1, &one, dout));
            printf("out %.17g", phi);
            for (i = 0; i < 6; i++)
                printf(" %.17g", out[i]);
            for (i = 0; i < 6; i++)
                printf(" %.17g", dout[i]);
            printf("\n");
        }
        /* a bad input: rejected (logged), the step discarded, the outputs unchanged */
        CHECK(SetReal(c, &phi_vr, 1, &nan));
        printf("bad doStep %d\n", (int)DoStep(c, t, 1e-3, fmi2True));
        CHECK(GetReal(c, out_vr, 6, out));
        printf("bad finite %d\n", isfinite(out[0]) && isfinite(out[1]) && isfinite(out[2]));
        {
            fmi2Real good = 0.25;
            CHECK(SetReal(c, &phi_vr, 1, &good));
            printf("recovered doStep %d\n", (int)DoStep(c, t, 1e-3, fmi2True));
        }
    } else if (strcmp(argv[4], "bench") == 0 && argc >= 8) {
        long steps = atol(argv[5]), s;
        int rounds = atoi(argv[6]), nout = atoi(argv[7]), r;
        double *ns = (double *)calloc((size_t)rounds, sizeof(double)), sink = 0.0, *phis;
        fmi2Real out[6];
        if (!ns || steps < 1 || rounds < 1 || nout < 1 || nout > 6)
            return 1;
        phis = (double *)malloc((size_t)steps * sizeof(double));
        if (!phis)
            return 1;
        for (s = 0; s < steps; s++) /* in (0, 1.5]: no two consecutive steps see the same angle */
            phis[s] = 1.5 * (0.5 + 0.5 * sin(0.37 * (double)s)) + 1e-6 * (double)(s % 7);
        CHECK(ExitInitializationMode(c));
        for (r = 0; r < rounds; r++) {
            double t0 = now_ns(), t = 0.0;
            for (s = 0; s < steps; s++, t += 1e-3) {
                SetReal(c, &phi_vr, 1, &phis[s]);
                DoStep(c, t, 1e-3, fmi2True);
                GetReal(c, out_vr, (size_t)nout, out);
                sink += out[0];
            }
            ns[r] = (now_ns() - t0) / (double)steps;
        }
        qsort(ns, (size_t)rounds, sizeof(double), cmp_double);
        printf("ns_per_step %.2f %.2f\n", ns[0], ns[rounds / 2]);
        if (sink != sink)
            printf("sink nan\n");
        free(phis);
        free(ns);
    } else {
        fprintf(stderr, "host: bad arguments\n");
        return 1;
    }
    CHECK(Terminate(c));
    FreeInstance(c);
    py = python_loaded();
    printf("libpython: %s\n", py ? "present" : "absent");
    fflush(stdout);
    if (py && !getenv("HOST_ALLOW_LIBPYTHON"))
        return 3;
    /* dlclose is left out on purpose: a Python FMU cannot always be unloaded cleanly */
    return 0;
}
