/* A plain C master for TubeGas.fmu, FMI 2.0 (tests/test_fmu_gas_hosts.py,
 * benchmarks/gas_fmu_cost.py): no Python in the process.  POSIX (dlopen) and Windows
 * (LoadLibrary; cross-compiled with mingw-w64 and run under Wine); cross-compiled for
 * aarch64 and run under qemu-user.
 *
 *   gas_host LIB GUID cs THERMAL SUPPLY STEPS H
 *       co-simulation of the FMU's defaults with `thermal` and `supply` set (supply 0:
 *       the table (0, 1e-3), (0.01, 3e-3), (0.02, 3e-3), (0.05, 0)); STEPS steps of
 *       h_k = H (1 + 0.5 sin k) into V_k = 0.0039 (1 + 0.02 sin(k/37) + 0.3 min(k, 400)/400);
 *       one line per step: "cs STATUS t p p_abs T m mdot U W regime";
 *   gas_host LIB GUID me THERMAL SUPPLY
 *       model exchange in continuous-time mode over a grid of states and inputs
 *       (absolute pressure r p_ref, V, T, dV/dt, t); one line per point:
 *       "me STATUS t m U W V dV_dt der(m) der(U) der(W) p p_abs T mdot z1 z2";
 *   gas_host LIB GUID cases
 *       the gas's bad inputs, each on a fresh instance: "case NAME STATUS";
 *   gas_host LIB GUID all
 *       cases, then the co-simulation runs (0 1 2000 1e-3), (1 1 2000 1e-3),
 *       (0 0 600 1e-4), (1 0 600 1e-4) and the model-exchange grids of every thermal
 *       model and supply, each after a line "section cs|me THERMAL SUPPLY" (one process:
 *       one start of Wine or qemu);
 *   gas_host LIB GUID bench STEPS ROUNDS [N]    (co-simulation: set V, doStep, get p)
 *   gas_host LIB GUID benchme STEPS ROUNDS [N]  (setTime, set the states, set V and
 *                                                dV_dt, get the derivatives and indicators;
 *                                                N: ignored, as benchmarks/timing.py passes it)
 *       the gas adiabatic, the orifice subsonic (p_s = 100 kPa, from 0.6 p_s; steps of
 *       1e-8 s); prints "ns_per_step MIN MEDIAN" and "regime R" at the end.
 *
 * Numbers print with %.17g.  Log messages print as "log STATUS CATEGORY MESSAGE".
 */
#if defined(_WIN32)
#define __USE_MINGW_ANSI_STDIO 1
#include <windows.h>
#else
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#endif

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h" /* types only: the functions come from the library */

static int quiet;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    va_list ap;
    (void)env, (void)name;
    if (quiet)
        return;
    printf("log %d %s ", (int)status, category ? category : "-");
    va_start(ap, message);
    vprintf(message, ap);
    va_end(ap);
    printf("\n");
}

#if defined(_WIN32)
static HMODULE lib;
static void *sym(const char *name)
{
    void *f = (void *)GetProcAddress(lib, name);
    if (!f) {
        fprintf(stderr, "gas_host: %s not found\n", name);
        exit(2);
    }
    return f;
}
#else
static void *lib;
static void *sym(const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "gas_host: %s not found: %s\n", name, dlerror());
        exit(2);
    }
    return f;
}
#endif

#define FN(name) static fmi2##name##TYPE *name
FN(Instantiate); FN(FreeInstance); FN(SetupExperiment); FN(EnterInitializationMode); FN(ExitInitializationMode);
FN(Terminate); FN(SetReal); FN(GetReal); FN(SetInteger); FN(GetInteger); FN(DoStep); FN(EnterContinuousTimeMode);
FN(NewDiscreteStates); FN(GetEventIndicators); FN(SetTime); FN(SetContinuousStates); FN(GetDerivatives);
#define LOAD(name) *(void **)(&name) = sym("fmi2" #name)

/* value references (fmu_src/models/TubeGas/variables.py) */
enum { V_V = 0, V_DV_DT = 1, V_P = 2, V_REGIME = 9, V_THERMAL = 13, V_SUPPLY = 14, V_R = 15, V_GAMMA = 16,
       V_CD = 24, V_P_S = 22, V_P_START = 19, V_A = 23, V_N_TABLE = 25, V_T_TABLE = 26, V_MDOT_TABLE = 42 };
static const fmi2ValueReference OUTS[7] = {2, 3, 4, 5, 6, 7, 8}; /* p p_abs T m mdot U W */
static fmi2CallbackFunctions cb;
static const char *guid;

static double now_ns(void)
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

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static fmi2Component make(fmi2Type type)
{
    fmi2Component c = Instantiate("gas", type, guid, "", &cb, fmi2False, fmi2True);
    if (!c) {
        fprintf(stderr, "gas_host: fmi2Instantiate failed\n");
        exit(2);
    }
    return c;
}

static fmi2Status set1(fmi2Component c, fmi2ValueReference vr, double v)
{
    return SetReal(c, &vr, 1, &v);
}

static fmi2Status seti(fmi2Component c, fmi2ValueReference vr, int v)
{
    fmi2Integer x = v;
    return SetInteger(c, &vr, 1, &x);
}

/* In initialization mode: thermal, supply (0: the table of the header). */
static fmi2Component init_mode(fmi2Type type, int thermal, int supply)
{
    static const double t[4] = {0.0, 0.01, 0.02, 0.05}, r[4] = {1e-3, 3e-3, 3e-3, 0.0};
    fmi2Component c = make(type);
    int k;
    SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    EnterInitializationMode(c);
    seti(c, V_THERMAL, thermal);
    seti(c, V_SUPPLY, supply);
    if (supply == 0) {
        seti(c, V_N_TABLE, 4);
        for (k = 0; k < 4; k++) {
            set1(c, V_T_TABLE + k, t[k]);
            set1(c, V_MDOT_TABLE + k, r[k]);
        }
    }
    return c;
}

static fmi2Component start(fmi2Type type, int thermal, int supply)
{
    fmi2Component c = init_mode(type, thermal, supply);
    if (ExitInitializationMode(c) != fmi2OK) {
        fprintf(stderr, "gas_host: initialization failed\n");
        exit(2);
    }
    return c;
}

static void continuous(fmi2Component c)
{
    fmi2EventInfo info;
    do {
        NewDiscreteStates(c, &info);
    } while (info.newDiscreteStatesNeeded);
    EnterContinuousTimeMode(c);
}

static void print_values(const double *v, int n)
{
    int k;
    for (k = 0; k < n; k++)
        printf(" %.17g", v[k]);
}

static int cs(int thermal, int supply, int steps, double h0)
{
    fmi2Component c = start(fmi2CoSimulation, thermal, supply);
    double t = 0.0, out[7];
    int k;
    for (k = 1; k <= steps; k++) {
        double h = h0 * (1.0 + 0.5 * sin((double)k));
        double v = 0.0039 * (1.0 + 0.02 * sin(k / 37.0) + 0.3 * (k < 400 ? k : 400) / 400.0);
        fmi2Integer regime = -1;
        int s = (int)set1(c, V_V, v);
        if (s == 0)
            s = (int)DoStep(c, t, h, fmi2True);
        t += h;
        GetReal(c, OUTS, 7, out);
        GetInteger(c, (const fmi2ValueReference[]){V_REGIME}, 1, &regime);
        printf("cs %d %.17g", s, t);
        print_values(out, 7);
        printf(" %d\n", (int)regime);
        if (s != 0)
            break;
    }
    Terminate(c);
    FreeInstance(c);
    return 0;
}

static int me(int thermal, int supply)
{
    static const double ratios[] = {1e-6, 0.01, 0.3, 0.5282817, 0.5282819, 0.7, 0.99, 1.0 - 1e-10, 1.0, 1.2};
    static const double vols[] = {1e-3, 0.0039, 0.02}, rates[] = {-0.05, 0.0, 0.03};
    static const double temps[] = {150.0, 293.15, 420.0}, times[] = {0.0, 0.0123, 0.04};
    const fmi2ValueReference in[2] = {V_V, V_DV_DT};
    const fmi2ValueReference all[7] = {2, 3, 4, 5, 6, 7, 8};
    fmi2Component c = start(fmi2ModelExchange, thermal, supply);
    double p_ref = supply == 1 ? 6900.0 : 1e5, R = 296.8, cv = R / 0.4;
    size_t a, b, d, e, f;
    continuous(c);
    for (a = 0; a < sizeof ratios / sizeof *ratios; a++)
        for (b = 0; b < 3; b++)
            for (d = 0; d < (thermal ? 3u : 1u); d++)
                for (e = 0; e < 3; e++)
                    for (f = 0; f < 3; f++) {
                        double T = thermal ? temps[d] : 293.15, V = vols[b];
                        double m = ratios[a] * p_ref * V / (R * T);
                        double x[3] = {m, m * cv * T, 1.5 - 40.0 * ratios[a]}, u[2] = {V, rates[e]};
                        double dx[3], out[7], z[2];
                        int s;
                        SetTime(c, times[f]);
                        SetContinuousStates(c, x, 3);
                        SetReal(c, in, 2, u);
                        s = (int)GetDerivatives(c, dx, 3);
                        if (s == 0)
                            s = (int)GetReal(c, all, 7, out);
                        if (s == 0)
                            s = (int)GetEventIndicators(c, z, 2);
                        printf("me %d %.17g", s, times[f]);
                        print_values(x, 3);
                        print_values(u, 2);
                        print_values(dx, 3);
                        print_values(out, 2);
                        print_values(out + 2, 1);
                        print_values(out + 4, 1);
                        print_values(z, 2);
                        printf("\n");
                    }
    Terminate(c);
    FreeInstance(c);
    return 0;
}

/* ------------------------------------------------------------------ the cases */

static void report(const char *name, fmi2Status s)
{
    printf("case %s %d\n", name, (int)s);
}

static void cases(void)
{
    fmi2Component c;
    double x[3], dx[3], p;
    fmi2Status s;

    c = init_mode(fmi2CoSimulation, 0, 1);
    set1(c, V_GAMMA, 1.0);
    report("gamma_1_at_exit", ExitInitializationMode(c));
    FreeInstance(c);

    c = init_mode(fmi2CoSimulation, 0, 1);
    set1(c, V_P_START, 0.0);
    report("no_residual_gas_at_exit", ExitInitializationMode(c));
    FreeInstance(c);

    c = init_mode(fmi2CoSimulation, 0, 0);
    set1(c, V_T_TABLE + 2, 0.005);
    report("table_not_increasing_at_exit", ExitInitializationMode(c));
    FreeInstance(c);

    c = init_mode(fmi2CoSimulation, 0, 1);
    set1(c, V_V, 0.0);
    report("start_volume_zero_at_exit", ExitInitializationMode(c));
    FreeInstance(c);

    c = init_mode(fmi2CoSimulation, 0, 1);
    report("V_nan", set1(c, V_V, NAN));
    FreeInstance(c);

    c = init_mode(fmi2CoSimulation, 0, 1);
    report("Cd_above_1", set1(c, V_CD, 1.5));
    FreeInstance(c);

    c = init_mode(fmi2CoSimulation, 0, 1);
    report("n_table_17", seti(c, V_N_TABLE, 17));
    FreeInstance(c);

    c = start(fmi2CoSimulation, 0, 1);
    report("cs_step", DoStep(c, 0.0, 1e-3, fmi2True));
    set1(c, V_V, -1e-3);
    report("cs_step_V_negative", DoStep(c, 1e-3, 1e-3, fmi2True));
    FreeInstance(c);

    c = start(fmi2CoSimulation, 1, 1);
    set1(c, V_V, 400.0 * 0.0039);
    report("cs_expansion_beyond_U", DoStep(c, 0.0, 1e-3, fmi2True));
    FreeInstance(c);

    c = start(fmi2ModelExchange, 1, 1);
    continuous(c);
    set1(c, V_V, -1.0);
    report("me_V_negative", GetReal(c, (const fmi2ValueReference[]){V_P}, 1, &p));
    set1(c, V_V, 0.0039);
    report("me_V_back", GetReal(c, (const fmi2ValueReference[]){V_P}, 1, &p));
    x[0] = -1e-9, x[1] = 1.0, x[2] = 0.0;
    report("me_m_negative", SetContinuousStates(c, x, 3));
    report("me_derivatives_m_negative", GetDerivatives(c, dx, 3));
    x[0] = 1e-6, x[1] = 0.0;
    report("me_U_zero", SetContinuousStates(c, x, 3));
    x[1] = 0.2;
    s = SetContinuousStates(c, x, 3);
    report("me_states_back", s == fmi2OK ? GetDerivatives(c, dx, 3) : s);
    FreeInstance(c);
}

/* ------------------------------------------------------------------ benchmarks */

static fmi2Component bench_gas(fmi2Type type)
{
    fmi2Component c = init_mode(type, 1, 1);
    set1(c, V_P_S, 1e5);
    set1(c, V_P_START, 6e4);
    set1(c, V_A, 1e-6);
    if (ExitInitializationMode(c) != fmi2OK) {
        fprintf(stderr, "gas_host: initialization failed\n");
        exit(2);
    }
    return c;
}

static int bench(int me_mode, int steps, int rounds)
{
    fmi2Component c = bench_gas(me_mode ? fmi2ModelExchange : fmi2CoSimulation);
    double *ns = (double *)malloc(sizeof(double) * (size_t)rounds), t = 0.0;
    const fmi2ValueReference in[2] = {V_V, V_DV_DT};
    int r, k;
    quiet = 1;
    if (me_mode)
        continuous(c);
    for (r = 0; r < rounds; r++) {
        double t0 = now_ns();
        for (k = 0; k < steps; k++) {
            double v = 0.0039 * (1.0 + 1e-3 * sin(0.37 * k)), p;
            if (me_mode) {
                double s = 0.5 + 0.5 * sin(0.37 * k), T = 250.0 + 100.0 * (0.5 + 0.5 * cos(0.23 * k));
                double m = 1e5 * (0.6 + 0.35 * s) * v / (296.8 * T);
                double x[3] = {m, m * 296.8 / 0.4 * T, 1.0 + s}, u[2] = {v, 0.01 * sin(0.11 * k)}, dx[3], z[2];
                SetTime(c, t);
                SetContinuousStates(c, x, 3);
                SetReal(c, in, 2, u);
                GetDerivatives(c, dx, 3);
                GetEventIndicators(c, z, 2);
                t += 1e-6;
            } else {
                set1(c, V_V, v);
                DoStep(c, t, 1e-8, fmi2True); /* short steps: subsonic over any number of them */
                GetReal(c, (const fmi2ValueReference[]){V_P}, 1, &p);
                t += 1e-8;
            }
        }
        ns[r] = (now_ns() - t0) / steps;
    }
    qsort(ns, (size_t)rounds, sizeof *ns, cmp);
    printf("ns_per_step %.3f %.3f\n", ns[0], ns[rounds / 2]);
    {
        fmi2Integer regime = -1;
        GetInteger(c, (const fmi2ValueReference[]){V_REGIME}, 1, &regime);
        printf("regime %d\n", (int)regime);
    }
    free(ns);
    FreeInstance(c);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 4) {
        fprintf(stderr, "usage: gas_host LIB GUID cs|me|cases|bench|benchme ...\n");
        return 2;
    }
#if defined(_WIN32)
    lib = LoadLibraryA(argv[1]);
#else
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
#endif
    if (!lib) {
        fprintf(stderr, "gas_host: cannot load %s\n", argv[1]);
        return 2;
    }
    guid = argv[2];
    cb.logger = logger;
    cb.allocateMemory = calloc;
    cb.freeMemory = free;
    LOAD(Instantiate); LOAD(FreeInstance); LOAD(SetupExperiment); LOAD(EnterInitializationMode);
    LOAD(ExitInitializationMode); LOAD(Terminate); LOAD(SetReal); LOAD(GetReal); LOAD(SetInteger); LOAD(GetInteger);
    LOAD(DoStep); LOAD(EnterContinuousTimeMode); LOAD(NewDiscreteStates); LOAD(GetEventIndicators); LOAD(SetTime);
    LOAD(SetContinuousStates); LOAD(GetDerivatives);
    if (!strcmp(argv[3], "cs") && argc == 8)
        return cs(atoi(argv[4]), atoi(argv[5]), atoi(argv[6]), strtod(argv[7], NULL));
    if (!strcmp(argv[3], "me") && argc == 6)
        return me(atoi(argv[4]), atoi(argv[5]));
    if (!strcmp(argv[3], "cases")) {
        cases();
        return 0;
    }
    if (!strcmp(argv[3], "all")) {
        static const int runs[4][3] = {{0, 1, 2000}, {1, 1, 2000}, {0, 0, 600}, {1, 0, 600}};
        static const double hs[4] = {1e-3, 1e-3, 1e-4, 1e-4};
        int k, thermal, supply;
        cases();
        for (k = 0; k < 4; k++) {
            printf("section cs %d %d\n", runs[k][0], runs[k][1]);
            cs(runs[k][0], runs[k][1], runs[k][2], hs[k]);
        }
        for (thermal = 0; thermal < 2; thermal++)
            for (supply = 0; supply < 2; supply++) {
                printf("section me %d %d\n", thermal, supply);
                me(thermal, supply);
            }
        return 0;
    }
    if ((!strcmp(argv[3], "bench") || !strcmp(argv[3], "benchme")) && (argc == 6 || argc == 7))
        return bench(argv[3][5] == 'm', atoi(argv[4]), atoi(argv[5]));
    fprintf(stderr, "gas_host: bad arguments\n");
    return 2;
}
