/* A plain C FMI 3.0 master for TubeKinkNative.fmu (tests/test_fmu_native_fmi3.py,
 * benchmarks/native_step_cost.py): no Python in the process; builds for Linux
 * (dlopen) and for Windows (LoadLibrary; cross-compiled with mingw-w64, run under Wine).
 *
 *   host_fmi3 LIB TOKEN cs PARTITION P R0 L PHI_REG PHI...
 *       co-simulation: parameters set in initialization mode, then per PHI:
 *       fmi3SetFloat64(phi), fmi3DoStep, fmi3GetFloat64(6 outputs),
 *       fmi3GetDirectionalDerivative(6 outputs, seed d phi = 1) and
 *       fmi3GetAdjointDerivative(M, Q, delta; seeds 1, 10, 100 -> d/d phi); one line per PHI:
 *       "cs STATUS PHI M Q delta M_star Q_star dM_dphi dM dQ ddelta dM_star dQ_star ddM_dphi ADJ"
 *       (STATUS: the worst status of the calls; numbers as the 16 hex digits of their bits);
 *   host_fmi3 LIB TOKEN me PARTITION P R0 L PHI_REG PHI...
 *       model exchange: event mode, then continuous-time mode; per PHI (time 1e-3 apart):
 *       fmi3SetTime, fmi3SetFloat64(phi), fmi3GetEventIndicators, fmi3GetFloat64(6 outputs);
 *       where an event indicator changed sign: fmi3EnterEventMode, fmi3UpdateDiscreteStates,
 *       fmi3EnterContinuousTimeMode and the outputs again; one line per PHI:
 *       "me STATUS EVENT PHI M Q delta M_star Q_star dM_dphi z..." (EVENT 1 if handled);
 *   host_fmi3 LIB TOKEN bad
 *       the bad-input and wrong-state cases, each on a fresh instance: "bad NAME STATUS";
 *   host_fmi3 LIB TOKEN bench STEPS ROUNDS NOUT     (co-simulation)
 *   host_fmi3 LIB TOKEN benchme STEPS ROUNDS NOUT   (model exchange, continuous-time mode)
 *       STEPS x (fmi3SetFloat64(phi, p) [+ fmi3DoStep] + fmi3GetFloat64(NOUT outputs)),
 *       phi and p swept as in benchmarks/timing.py, ROUNDS times: "ns_per_step MIN MEDIAN".
 *
 * Value references: phi 0, outputs 1..6, p 7, R0 8, L 9, partition 10, phi_reg 11, V 12, dV_dphi 13
 * (fmu_src/models/TubeKink/variables.py).  Log messages print as "log STATUS CATEGORY MESSAGE".
 * Exit status: 0 done, 1 usage, 2 load or instantiation failed.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#endif

#include "fmi3FunctionTypes.h" /* types only: the functions come from the library */

enum { VR_PHI = 0, VR_P = 7, VR_R0 = 8, VR_L = 9, VR_PARTITION = 10, VR_PHIREG = 11 };
#define NOUT 8 /* M, Q, delta, M_star, Q_star, dM_dphi, V, dV_dphi */
static const fmi3ValueReference OUT_VR[NOUT] = {1, 2, 3, 4, 5, 6, 12, 13};
static const fmi3ValueReference PAR_VR[4] = {VR_P, VR_R0, VR_L, VR_PHIREG};

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env;
    printf("log %d %s %s\n", (int)status, category ? category : "-", message ? message : "");
}

#ifdef _WIN32
static HMODULE lib;
static void *load_symbol(const char *name) { return (void *)(intptr_t)GetProcAddress(lib, name); }
#else
static void *lib;
static void *load_symbol(const char *name) { return dlsym(lib, name); }
#endif

static void *sym(const char *name)
{
    void *f = load_symbol(name);
    if (!f) {
        fprintf(stderr, "host_fmi3: %s not found\n", name);
        exit(2);
    }
    return f;
}

/* the library's functions: fmi3X is called as X */
#define FUNCTIONS(F)                                                                                         \
    F(InstantiateCoSimulation) F(InstantiateModelExchange) F(FreeInstance) F(EnterInitializationMode)         \
    F(ExitInitializationMode) F(Terminate) F(Reset) F(SetFloat64) F(GetFloat64) F(SetInt64) F(GetInt64)       \
    F(DoStep) F(GetDirectionalDerivative) F(GetAdjointDerivative) F(EnterEventMode) F(UpdateDiscreteStates)  \
    F(EnterContinuousTimeMode) F(SetTime) F(GetEventIndicators) F(GetNumberOfEventIndicators) F(EnterStepMode)
#define DECLARE(name) static fmi3##name##TYPE *name;
FUNCTIONS(DECLARE)
#define LOAD(name) name = (fmi3##name##TYPE *)(intptr_t)sym("fmi3" #name);

static const char *token;

/* "%016llx" without relying on the C library's long long support (msvcrt) */
static void print_bits(double v)
{
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    printf(" %08lx%08lx", (unsigned long)(u >> 32), (unsigned long)(u & 0xffffffffu));
}

static int worst(int a, int b) { return a > b ? a : b; }

static double now_ns(void)
{
#ifdef _WIN32
    LARGE_INTEGER f, c;
    QueryPerformanceFrequency(&f);
    QueryPerformanceCounter(&c);
    return (double)c.QuadPart * 1e9 / (double)f.QuadPart;
#else
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
#endif
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static fmi3Instance cosimulation(void)
{
    fmi3Instance c = InstantiateCoSimulation("host", token, NULL, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0,
                                             NULL, logger, NULL);
    if (!c) {
        fprintf(stderr, "host_fmi3: fmi3InstantiateCoSimulation failed\n");
        exit(2);
    }
    return c;
}

static fmi3Instance model_exchange(void)
{
    fmi3Instance c = InstantiateModelExchange("host", token, NULL, fmi3False, fmi3True, NULL, logger);
    if (!c) {
        fprintf(stderr, "host_fmi3: fmi3InstantiateModelExchange failed\n");
        exit(2);
    }
    return c;
}

/* Enter initialization mode and set the parameters from argv (PARTITION P R0 L PHI_REG). */
static int initialize(fmi3Instance c, char **argv)
{
    fmi3Int64 partition = atol(argv[0]);
    fmi3Float64 par[4];
    fmi3ValueReference part_vr = VR_PARTITION;
    int k, st;
    for (k = 0; k < 4; k++)
        par[k] = strtod(argv[1 + k], NULL);
    st = EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
    st = worst(st, SetInt64(c, &part_vr, 1, &partition, 1));
    st = worst(st, SetFloat64(c, PAR_VR, 4, par, 4));
    return worst(st, ExitInitializationMode(c));
}

static void run_cs(int argc, char **argv)
{
    fmi3Instance c = cosimulation();
    fmi3ValueReference phi_vr = VR_PHI, adj_vr[3] = {1, 2, 3};
    fmi3Float64 one = 1.0, adj_seed[3] = {1.0, 10.0, 100.0}, t = 0.0;
    int k, i, st = initialize(c, argv);
    printf("init %d\n", st);
    for (k = 5; k < argc; k++, t += 1e-3) {
        fmi3Float64 phi = strtod(argv[k], NULL), out[NOUT], dout[NOUT], adj = 0.0, last = 0.0;
        fmi3Boolean event = fmi3False, stop = fmi3False, early = fmi3False;
        memset(out, 0, sizeof out);
        memset(dout, 0, sizeof dout);
        st = SetFloat64(c, &phi_vr, 1, &phi, 1);
        st = worst(st, DoStep(c, t, 1e-3, fmi3True, &event, &stop, &early, &last));
        if (st == fmi3OK) {
            st = worst(st, GetFloat64(c, OUT_VR, NOUT, out, NOUT));
            st = worst(st, GetDirectionalDerivative(c, OUT_VR, NOUT, &phi_vr, 1, &one, 1, dout, NOUT));
            st = worst(st, GetAdjointDerivative(c, adj_vr, 3, &phi_vr, 1, adj_seed, 3, &adj, 1));
        }
        printf("cs %d", st);
        print_bits(phi);
        for (i = 0; i < NOUT; i++)
            print_bits(out[i]);
        for (i = 0; i < NOUT; i++)
            print_bits(dout[i]);
        print_bits(adj);
        printf("\n");
    }
    printf("terminate %d\n", (int)Terminate(c));
    FreeInstance(c);
}

static void run_me(int argc, char **argv)
{
    fmi3Instance c = model_exchange();
    fmi3ValueReference phi_vr = VR_PHI;
    fmi3Boolean need = fmi3False, stop = fmi3False, nominals = fmi3False, values = fmi3False, defined = fmi3False;
    fmi3Float64 next = 0.0, t = 0.0, z[16], z_prev[16];
    size_t nz = 0, j;
    int k, i, st = initialize(c, argv);
    st = worst(st, GetNumberOfEventIndicators(c, &nz));
    if (nz > 16)
        nz = 16;
    st = worst(st, UpdateDiscreteStates(c, &need, &stop, &nominals, &values, &defined, &next));
    st = worst(st, GetEventIndicators(c, z_prev, nz));
    st = worst(st, EnterContinuousTimeMode(c));
    printf("init %d nz %u\n", st, (unsigned)nz);
    for (k = 5; k < argc; k++, t += 1e-3) {
        fmi3Float64 phi = strtod(argv[k], NULL), out[NOUT];
        int event = 0;
        memset(out, 0, sizeof out);
        memset(z, 0, sizeof z);
        st = SetTime(c, t);
        st = worst(st, SetFloat64(c, &phi_vr, 1, &phi, 1));
        st = worst(st, GetEventIndicators(c, z, nz));
        for (j = 0; j < nz; j++)
            if ((z[j] > 0.0) != (z_prev[j] > 0.0))
                event = 1;
        if (st <= fmi3Warning && event) {
            st = worst(st, EnterEventMode(c));
            st = worst(st, UpdateDiscreteStates(c, &need, &stop, &nominals, &values, &defined, &next));
            st = worst(st, EnterContinuousTimeMode(c));
            st = worst(st, GetEventIndicators(c, z, nz));
        }
        if (st <= fmi3Warning) {
            st = worst(st, GetFloat64(c, OUT_VR, NOUT, out, NOUT));
            memcpy(z_prev, z, sizeof z);
        }
        printf("me %d %d", st, event);
        print_bits(phi);
        for (i = 0; i < NOUT; i++)
            print_bits(out[i]);
        for (j = 0; j < nz; j++)
            print_bits(z[j]);
        printf("\n");
    }
    printf("terminate %d\n", (int)Terminate(c));
    FreeInstance(c);
}

/* ------------------------------------------------------------------ the bad-input table */

static fmi3Instance stepping(void)
{
    fmi3Instance c = cosimulation();
    EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
    ExitInitializationMode(c);
    return c;
}

static int step(fmi3Instance c, double t, double h)
{
    fmi3Boolean event, stop, early;
    fmi3Float64 last;
    return DoStep(c, t, h, fmi3True, &event, &stop, &early, &last);
}

static int set1(fmi3Instance c, fmi3ValueReference vr, double v) { return SetFloat64(c, &vr, 1, &v, 1); }

static void report(const char *name, int status, fmi3Instance c)
{
    printf("bad %s %d\n", name, status);
    FreeInstance(c);
}

static int init_with(fmi3Instance c, fmi3ValueReference vr, double v)
{
    EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
    set1(c, vr, v);
    return ExitInitializationMode(c);
}

static void run_bad(void)
{
    fmi3ValueReference part_vr = VR_PARTITION, out_vr = 1, unknown_vr = 999;
    fmi3Int64 seven = 7;
    fmi3Float64 x = 0.0, next = 0.0;
    fmi3Boolean need, stop, nominals, values, defined;
    fmi3Instance c;
    double nan = strtod("nan", NULL), inf = strtod("inf", NULL);

    c = stepping();
    report("set_phi_nan", set1(c, VR_PHI, nan), c);
    c = stepping();
    report("set_phi_inf", set1(c, VR_PHI, -inf), c);
    c = cosimulation();
    report("set_p_inf", set1(c, VR_P, inf), c);
    c = cosimulation();
    report("set_R0_negative", set1(c, VR_R0, -1.0), c);
    c = cosimulation();
    report("set_partition_7", SetInt64(c, &part_vr, 1, &seven, 1), c);
    c = cosimulation();
    report("exit_L_short", init_with(c, VR_L, 0.1), c);
    c = stepping();
    report("set_fixed_in_step", set1(c, VR_R0, 0.04), c);
    c = stepping();
    report("set_output", set1(c, out_vr, 1.0), c);
    c = stepping();
    report("get_unknown_vr", GetFloat64(c, &unknown_vr, 1, &x, 1), c);
    c = stepping();
    report("step_negative", step(c, 0.0, -1e-3), c);
    c = stepping();
    report("step_nan", step(c, 0.0, nan), c);
    c = stepping();
    report("step_inf", step(c, 0.0, inf), c);
    c = stepping();
    Terminate(c);
    report("step_after_terminate", step(c, 0.0, 1e-3), c);
    c = stepping();
    report("enter_init_twice", EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0), c);
    c = cosimulation();
    report("exit_without_enter", ExitInitializationMode(c), c);
    {
        fmi3ValueReference vr = VR_PARTITION;
        fmi3Int64 straight = 1;
        double phi = 1.55;
        c = cosimulation();
        EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
        SetInt64(c, &vr, 1, &straight, 1);
        ExitInitializationMode(c);
        set1(c, VR_PHI, phi);
        report("step_phi_outside_domain", step(c, 0.0, 1e-3), c);
        c = stepping();
        set1(c, VR_P, 2e12);
        report("step_p_above_max", step(c, 0.0, 1e-3), c);
        c = model_exchange();
        EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
        SetInt64(c, &vr, 1, &straight, 1);
        ExitInitializationMode(c);
        UpdateDiscreteStates(c, &need, &stop, &nominals, &values, &defined, &next);
        EnterContinuousTimeMode(c);
        set1(c, VR_PHI, phi);
        report("me_get_phi_outside_domain", GetFloat64(c, OUT_VR, 1, &x, 1), c);
    }
}

static void run_bench(char **argv, int me)
{
    long steps = atol(argv[0]), s;
    int rounds = atoi(argv[1]), nout = atoi(argv[2]), r;
    static const fmi3ValueReference in_vr[2] = {VR_PHI, VR_P};
    double *ns, sink = 0.0, *in;
    fmi3Float64 out[NOUT];
    fmi3Instance c;
    if (steps < 1 || rounds < 1 || nout < 1 || nout > NOUT)
        exit(1);
    ns = (double *)calloc((size_t)rounds, sizeof(double));
    in = (double *)malloc(2 * (size_t)steps * sizeof(double));
    if (!ns || !in)
        exit(1);
    for (s = 0; s < steps; s++) { /* as benchmarks/timing.py: no two consecutive steps alike */
        in[2 * s] = 1.5 * (0.5 + 0.5 * sin(0.37 * (double)s)) + 1e-6 * (double)(s % 7);
        in[2 * s + 1] = 6900.0 * (1.0 + 0.5 * sin(0.23 * (double)s));
    }
    if (me) {
        fmi3Boolean need, stop, nominals, values, defined;
        fmi3Float64 next;
        c = model_exchange();
        EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
        ExitInitializationMode(c);
        UpdateDiscreteStates(c, &need, &stop, &nominals, &values, &defined, &next);
        EnterContinuousTimeMode(c);
    } else {
        c = stepping();
    }
    for (r = 0; r < rounds; r++) {
        double t0 = now_ns(), t = 0.0;
        for (s = 0; s < steps; s++, t += 1e-3) {
            SetFloat64(c, in_vr, 2, in + 2 * s, 2);
            if (!me)
                step(c, t, 1e-3);
            GetFloat64(c, OUT_VR, (size_t)nout, out, (size_t)nout);
            sink += out[0];
        }
        ns[r] = (now_ns() - t0) / (double)steps;
    }
    qsort(ns, (size_t)rounds, sizeof(double), cmp_double);
    printf("ns_per_step %.2f %.2f\n", ns[0], ns[rounds / 2]);
    if (sink != sink)
        printf("sink nan\n");
    FreeInstance(c);
    free(in);
    free(ns);
}

int main(int argc, char **argv)
{
    if (argc < 4) {
        fprintf(stderr, "usage: host_fmi3 LIB TOKEN cs|me|bad|bench|benchme ...\n");
        return 1;
    }
#ifdef _WIN32
    lib = LoadLibraryA(argv[1]);
#else
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
#endif
    if (!lib) {
        fprintf(stderr, "host_fmi3: cannot load %s\n", argv[1]);
        return 2;
    }
    FUNCTIONS(LOAD)
    token = argv[2];
    if ((strcmp(argv[3], "cs") == 0 || strcmp(argv[3], "me") == 0) && argc >= 9) {
        if (argv[3][0] == 'c')
            run_cs(argc - 4, argv + 4);
        else
            run_me(argc - 4, argv + 4);
    } else if (strcmp(argv[3], "bad") == 0) {
        run_bad();
    } else if ((strcmp(argv[3], "bench") == 0 || strcmp(argv[3], "benchme") == 0) && argc >= 7) {
        run_bench(argv + 4, argv[3][5] == 'm');
    } else {
        fprintf(stderr, "host_fmi3: bad arguments\n");
        return 1;
    }
    fflush(stdout);
    return 0;
}
