/* A plain C master for TubeKinkNative.fmu (tests/test_fmu_native*.py,
 * benchmarks/native_step_cost.py): no Python in this process.  POSIX (dlopen) and
 * Windows (LoadLibrary; cross-compiled with mingw-w64 and run under Wine).
 *
 *   host LIB GUID sweep PARTITION P R0 L PHI_REG PHI...
 *       co-simulation: instantiate, setupExperiment, initialization (parameters set in
 *       initialization mode), then per PHI: setReal(phi), doStep, getReal(8 outputs),
 *       getDirectionalDerivative(8 outputs, d phi = 1); one line per PHI:
 *       "out STATUS PHI M Q delta M_star Q_star dM_dphi V dV_dphi" and the 8 derivatives;
 *   host LIB GUID me PARTITION PHI...
 *       model exchange: initialization, event iteration, continuous-time mode, then per
 *       PHI: setReal(phi), getReal(8 outputs), getEventIndicators, completedIntegratorStep
 *       (and if it asks: enterEventMode, newDiscreteStates, enterContinuousTimeMode, the
 *       outputs again); "me STATUS PHI EVENT M ... dM_dphi z0 ... z5";
 *   host LIB GUID cases
 *       the bad-input and wrong-state cases, each on a fresh instance: "case NAME STATUS";
 *   host LIB GUID bench STEPS ROUNDS NOUT          (co-simulation)
 *   host LIB GUID benchme STEPS ROUNDS NOUT        (model exchange, continuous-time mode)
 *       STEPS x (setReal(phi, p) [+ doStep] + getReal(the first NOUT outputs)), phi and p
 *       swept as in benchmarks/timing.py, ROUNDS times: "ns_per_step MIN MEDIAN".
 *
 * Numbers print with %.17g (they read back exactly).  Log messages print as
 * "log STATUS CATEGORY MESSAGE".  On Linux it ends with "libpython: absent" or
 * "libpython: present" (from /proc/self/maps) and exits with 3 if libpython was loaded
 * (unless HOST_ALLOW_LIBPYTHON is set).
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

static int quiet; /* no log lines (bench) */

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    va_list ap;
    (void)env;
    (void)name;
    if (quiet)
        return;
    printf("log %d %s ", (int)status, category ? category : "-");
    va_start(ap, message);
    vprintf(message, ap); /* the message is a format (the FMU escapes its '%') */
    va_end(ap);
    printf("\n");
}

#if defined(_WIN32)
static HMODULE lib;
static void *sym(const char *name)
{
    void *f = (void *)GetProcAddress(lib, name);
    if (!f) {
        fprintf(stderr, "host: %s not found\n", name);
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
        fprintf(stderr, "host: %s not found: %s\n", name, dlerror());
        exit(2);
    }
    return f;
}
#endif

/* the library's functions: fmi2X is called as X */
#define FN(name) static fmi2##name##TYPE *name
FN(Instantiate); FN(FreeInstance); FN(SetupExperiment); FN(EnterInitializationMode); FN(ExitInitializationMode);
FN(Terminate); FN(Reset); FN(SetReal); FN(GetReal); FN(SetInteger); FN(GetInteger); FN(DoStep);
FN(GetDirectionalDerivative); FN(EnterEventMode); FN(NewDiscreteStates); FN(EnterContinuousTimeMode);
FN(CompletedIntegratorStep); FN(GetEventIndicators); FN(SetTime); FN(GetRealStatus); FN(GetBooleanStatus);
FN(GetFMUstate); FN(SetFMUstate); FN(FreeFMUstate); FN(DeSerializeFMUstate); FN(SetBoolean);
FN(GetNominalsOfContinuousStates); FN(GetContinuousStates); FN(SetDebugLogging);
#define LOAD(name) *(void **)(&name) = sym("fmi2" #name)

#define NOUT 8 /* M, Q, delta, M_star, Q_star, dM_dphi, V, dV_dphi */
static const fmi2ValueReference OUTS[NOUT] = {1, 2, 3, 4, 5, 6, 12, 13};
static const fmi2ValueReference VR_PHI = 0, VR_P = 7, VR_R0 = 8, VR_L = 9, VR_PARTITION = 10, VR_PHI_REG = 11;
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
    fmi2Component c = Instantiate("host", type, guid, "", &cb, fmi2False, fmi2True);
    if (!c) {
        fprintf(stderr, "host: fmi2Instantiate failed\n");
        exit(2);
    }
    return c;
}

/* instantiate and initialize with the parameters; 1 if all returned fmi2OK */
static fmi2Component start(fmi2Type type, int partition, const double par[4], double phi)
{
    fmi2Component c = make(type);
    fmi2ValueReference vr[5] = {VR_P, VR_R0, VR_L, VR_PHI_REG, VR_PHI};
    double v[5];
    fmi2Integer part = partition;
    memcpy(v, par, 4 * sizeof(double));
    v[4] = phi;
    if (SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK || EnterInitializationMode(c) != fmi2OK
        || SetReal(c, vr, 5, v) != fmi2OK || SetInteger(c, &VR_PARTITION, 1, &part) != fmi2OK
        || ExitInitializationMode(c) != fmi2OK) {
        fprintf(stderr, "host: initialization failed\n");
        exit(2);
    }
    return c;
}

static void event_iteration(fmi2Component c)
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

static int sweep(int argc, char **argv)
{
    double par[4], out[NOUT], d[NOUT], one = 1.0;
    int k, partition = atoi(argv[4]);
    fmi2Component c;
    for (k = 0; k < 4; k++)
        par[k] = strtod(argv[5 + k], NULL);
    c = start(fmi2CoSimulation, partition, par, 0.0);
    for (k = 9; k < argc; k++) {
        double phi = strtod(argv[k], NULL);
        int s = (int)SetReal(c, &VR_PHI, 1, &phi);
        if (s == 0)
            s = (int)DoStep(c, 0.001 * k, 0.001, fmi2True);
        if (s != 0) { /* discarded: the state machine needs a reset */
            printf("out %d %.17g\n", s, phi);
            Reset(c);
            Terminate(c);
            FreeInstance(c);
            c = start(fmi2CoSimulation, partition, par, 0.0);
            continue;
        }
        GetReal(c, OUTS, NOUT, out);
        GetDirectionalDerivative(c, OUTS, NOUT, &VR_PHI, 1, &one, d);
        printf("out %d %.17g", s, phi);
        print_values(out, NOUT);
        print_values(d, NOUT);
        printf("\n");
    }
    Terminate(c);
    FreeInstance(c);
    return 0;
}

static int me(int argc, char **argv)
{
    const double par[4] = {6900.0, 0.03, 1.38, 1e-3};
    double out[NOUT], z[6];
    int k, partition = atoi(argv[4]);
    fmi2Component c = start(fmi2ModelExchange, partition, par, strtod(argv[5], NULL));
    event_iteration(c);
    for (k = 5; k < argc; k++) {
        double phi = strtod(argv[k], NULL);
        fmi2Boolean ev = fmi2False, term = fmi2False;
        int s;
        SetTime(c, 0.001 * k);
        SetReal(c, &VR_PHI, 1, &phi);
        s = (int)GetReal(c, OUTS, NOUT, out);
        GetEventIndicators(c, z, 6);
        CompletedIntegratorStep(c, fmi2True, &ev, &term);
        printf("me %d %.17g %d", s, phi, (int)ev);
        print_values(out, NOUT);
        print_values(z, 6);
        printf("\n");
        if (ev) {
            EnterEventMode(c);
            event_iteration(c);
            s = (int)GetReal(c, OUTS, NOUT, out);
            printf("me %d %.17g 2", s, phi);
            print_values(out, NOUT);
            print_values(z, 6);
            printf("\n");
        }
    }
    Terminate(c);
    FreeInstance(c);
    return 0;
}

/* ------------------------------------------------------------------ the cases */

static const double DEF[4] = {6900.0, 0.03, 1.38, 1e-3};

static void report(const char *name, fmi2Status s)
{
    printf("case %s %d\n", name, (int)s);
}

/* instantiated, then in initialization mode (nothing set) */
static fmi2Component init_mode(fmi2Type type)
{
    fmi2Component c = make(type);
    SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    EnterInitializationMode(c);
    return c;
}

static fmi2Status set1(fmi2Component c, fmi2ValueReference vr, double v)
{
    return SetReal(c, &vr, 1, &v);
}

static void done(fmi2Component c)
{
    FreeInstance(c);
}

/* Fresh instances: co-simulation past initialization (phi = 0.3); model exchange past
 * initialization and the event iteration, in continuous-time mode (straight partition). */
static fmi2Component cs(void)
{
    return start(fmi2CoSimulation, 0, DEF, 0.3);
}

static fmi2Component me_continuous(void)
{
    fmi2Component c = start(fmi2ModelExchange, 1, DEF, 0.3);
    event_iteration(c);
    return c;
}

/* Report the status of one call on a fresh instance, then free it. */
#define ALONE(name, make_instance, call)                                                                      \
    do {                                                                                                      \
        c = make_instance;                                                                                    \
        report(name, call);                                                                                   \
        done(c);                                                                                              \
    } while (0)

static int cases(void)
{
    fmi2Component c;
    fmi2Status s;
    double v, out[NOUT], z[6], x[1];
    fmi2Integer iv;
    fmi2Boolean b, ev, term;
    fmi2FMUstate st = NULL;
    fmi2EventInfo info;
    static const struct { const char *name; fmi2ValueReference vr; double v; } bad_real[] = {
        {"L_0.1_at_exit", 9, 0.1}, {"p_negative", 7, -1.0}, {"p_zero", 7, 0.0}, {"p_nan", 7, NAN},
        {"R0_inf", 8, INFINITY}, {"R0_zero", 8, 0.0}, {"L_zero", 9, 0.0}, {"phi_reg_zero", 11, 0.0},
        {"phi_reg_half_pi", 11, 1.5707963267948966}, {"phi_reg_below_pi_2", 11, 1.5707963267948963},
        {"p_at_min", 7, 1e-6}, {"p_at_max", 7, 1e12}, {"p_above_max", 7, 1.0000000000000002e12},
        {"phi_nan", 0, NAN}, {"phi_inf", 0, -INFINITY}};
    size_t k;

    for (k = 0; k < sizeof bad_real / sizeof bad_real[0]; k++) {
        c = init_mode(fmi2CoSimulation);
        s = set1(c, bad_real[k].vr, bad_real[k].v);
        if (s == fmi2OK)
            s = ExitInitializationMode(c); /* what the setter accepts must fit together */
        report(bad_real[k].name, s);
        done(c);
    }
    /* partition */
    c = init_mode(fmi2CoSimulation);
    iv = 7;
    report("partition_7", SetInteger(c, &VR_PARTITION, 1, &iv));
    done(c);
    c = init_mode(fmi2CoSimulation);
    iv = -1;
    report("partition_-1", SetInteger(c, &VR_PARTITION, 1, &iv));
    done(c);
    c = init_mode(fmi2CoSimulation);
    iv = 1;
    report("partition_1", SetInteger(c, &VR_PARTITION, 1, &iv));
    set1(c, VR_L, 0.1); /* straight: L/R0 = 3.3, the domain ends at 0.83 > phi_reg: fits */
    report("straight_short_tube_exit", ExitInitializationMode(c));
    done(c);
    c = init_mode(fmi2CoSimulation);
    iv = 1;
    SetInteger(c, &VR_PARTITION, 1, &iv);
    set1(c, VR_PHI_REG, 1.55); /* beyond the straight domain's end for L/R0 = 46, 1.524 */
    report("straight_phi_reg_beyond_domain_at_exit", ExitInitializationMode(c));
    report("error_state_refuses_a_setter", set1(c, VR_PHI_REG, 1.5)); /* FMI 2.0's error state */
    report("error_state_reset", Reset(c));
    report("straight_phi_reg_fixed_then_exit", EnterInitializationMode(c) == fmi2OK
                                                   && SetInteger(c, &VR_PARTITION, 1, &iv) == fmi2OK
                                                   && set1(c, VR_PHI_REG, 1.5) == fmi2OK
                                                   ? ExitInitializationMode(c) : fmi2Error);
    done(c);
    /* wrong state, wrong variable, wrong interface: each on a fresh instance */
    ALONE("exit_without_enter", make(fmi2CoSimulation), ExitInitializationMode(c));
    ALONE("dostep_before_init", make(fmi2CoSimulation), DoStep(c, 0.0, 0.001, fmi2True));
    ALONE("get_outputs_instantiated", make(fmi2CoSimulation), GetReal(c, OUTS, NOUT, out));
    ALONE("status_in_instantiated", make(fmi2CoSimulation), GetRealStatus(c, fmi2LastSuccessfulTime, &v));
    ALONE("enter_init_twice", cs(), EnterInitializationMode(c));
    ALONE("setup_after_init", cs(), SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    ALONE("set_fixed_R0_after_init", cs(), set1(c, VR_R0, 0.04));
    ALONE("set_input_p_after_init", cs(), set1(c, VR_P, 7000.0));
    ALONE("dostep_p_negative", cs(), set1(c, VR_P, -500.0) == fmi2OK ? DoStep(c, 0.0, 0.001, fmi2True) : fmi2Error);
    ALONE("dostep_p_above_max", cs(), set1(c, VR_P, 2e12) == fmi2OK ? DoStep(c, 0.0, 0.001, fmi2True) : fmi2Error);
    iv = 1;
    ALONE("set_fixed_partition_after_init", cs(), SetInteger(c, &VR_PARTITION, 1, &iv));
    ALONE("set_output_M", cs(), set1(c, 1, 1.0));
    ALONE("set_unknown_vr_99", cs(), set1(c, 99, 1.0));
    ALONE("set_real_on_integer_vr", cs(), set1(c, VR_PARTITION, 1.0));
    ALONE("get_integer_on_real_vr", cs(), GetInteger(c, &VR_PHI, 1, &iv));
    ALONE("get_unknown_vr_99", cs(), GetReal(c, (const fmi2ValueReference[]){99}, 1, out));
    b = fmi2True;
    ALONE("set_boolean", cs(), SetBoolean(c, &VR_PHI, 1, &b));
    ALONE("dostep_zero", cs(), DoStep(c, 0.0, 0.0, fmi2True));
    ALONE("dostep_negative", cs(), DoStep(c, 0.0, -0.001, fmi2True));
    ALONE("dostep_nan", cs(), DoStep(c, 0.0, NAN, fmi2True));
    ALONE("dostep_inf", cs(), DoStep(c, 0.0, INFINITY, fmi2True));
    ALONE("me_function_in_cs", cs(), EnterEventMode(c));
    ALONE("cs_get_event_indicators", cs(), GetEventIndicators(c, z, 6));
    ALONE("cs_get_nominals", cs(), GetNominalsOfContinuousStates(c, x, 0));
    ALONE("cs_get_continuous_states", cs(), GetContinuousStates(c, x, 0));
    ALONE("cs_new_discrete_states", cs(), NewDiscreteStates(c, &info));
    ALONE("set_fmu_state_garbage", cs(), DeSerializeFMUstate(c, (const fmi2Byte *)"garbage", 7, &st));
    /* FMI 2.0's error state: after fmi2Error only getters, the FMU state functions,
     * fmi2SetDebugLogging, fmi2Reset and fmi2FreeInstance */
    c = cs();
    GetFMUstate(c, &st); /* at the start: last successful time 0 */
    report("dostep_ok", DoStep(c, 0.0, 0.001, fmi2True));
    report("error_then", set1(c, VR_R0, 0.04));
    report("error_state_dostep", DoStep(c, 0.001, 0.001, fmi2True));
    report("error_state_set_phi", set1(c, VR_PHI, 0.4));
    report("error_state_terminate", Terminate(c));
    report("error_state_status", GetRealStatus(c, fmi2LastSuccessfulTime, &v));
    report("error_state_get_outputs", GetReal(c, OUTS, NOUT, out));
    v = 1.0;
    report("error_state_derivative", GetDirectionalDerivative(c, OUTS, 1, &VR_PHI, 1, &v, out));
    report("error_state_logging", SetDebugLogging(c, fmi2True, 0, NULL));
    report("error_state_set_fmu_state", SetFMUstate(c, st));
    report("dostep_after_set_fmu_state", DoStep(c, 0.0, 0.001, fmi2True));
    /* a step outside the domain: StepFailed */
    report("set_phi_beyond_pi_2_ok", set1(c, VR_PHI, 1.6));
    report("dostep_phi_outside_domain", DoStep(c, 0.001, 0.001, fmi2True));
    GetRealStatus(c, fmi2LastSuccessfulTime, &v);
    printf("value last_successful_time_after_discard %.17g\n", v);
    GetBooleanStatus(c, fmi2Terminated, &b);
    printf("value terminated_after_discard %d\n", (int)b);
    report("get_outputs_step_failed", GetReal(c, OUTS, NOUT, out));
    report("set_fmu_state", SetFMUstate(c, st));
    GetRealStatus(c, fmi2LastSuccessfulTime, &v);
    printf("value last_successful_time_after_set_fmu_state %.17g\n", v);
    report("dostep_in_step_failed", set1(c, VR_PHI, 1.6) == fmi2OK && DoStep(c, 0.0, 0.001, fmi2True) == fmi2Discard
                                        ? DoStep(c, 0.001, 0.001, fmi2True) : fmi2OK);
    FreeFMUstate(c, &st);
    done(c);
    ALONE("set_phi_in_step_failed", cs(), set1(c, VR_PHI, 1.6) == fmi2OK && DoStep(c, 0.0, 0.001, fmi2True)
                                              == fmi2Discard ? set1(c, VR_PHI, 0.3) : fmi2OK);
    c = cs();
    report("terminate", Terminate(c));
    report("get_outputs_terminated", GetReal(c, OUTS, NOUT, out));
    report("terminate_twice", Terminate(c));
    report("dostep_after_terminate", DoStep(c, 0.002, 0.001, fmi2True));
    report("reset", Reset(c));
    report("set_p_after_reset", set1(c, VR_P, 7000.0));
    report("enter_init_after_reset", EnterInitializationMode(c));
    report("exit_init_after_reset", ExitInitializationMode(c));
    GetRealStatus(c, fmi2LastSuccessfulTime, &v);
    printf("value last_successful_time_after_reset %.17g\n", v);
    done(c);
    /* model exchange */
    ALONE("me_set_fixed_R0_in_event_mode", start(fmi2ModelExchange, 1, DEF, 0.3), set1(c, VR_R0, 0.04));
    ALONE("me_set_p_in_continuous", me_continuous(), set1(c, VR_P, 7000.0));
    ALONE("me_get_real_status", start(fmi2ModelExchange, 1, DEF, 0.3),
          GetRealStatus(c, fmi2LastSuccessfulTime, &v));
    ALONE("me_dostep", start(fmi2ModelExchange, 1, DEF, 0.3), DoStep(c, 0.0, 0.001, fmi2True));
    ALONE("me_completed_step_in_event_mode", start(fmi2ModelExchange, 1, DEF, 0.3),
          CompletedIntegratorStep(c, fmi2True, &ev, &term));
    c = start(fmi2ModelExchange, 1, DEF, 0.3);
    report("me_continuous_before_new_discrete_states", EnterContinuousTimeMode(c) == fmi2OK
                                                           ? EnterEventMode(c) : fmi2Error);
    report("me_new_discrete_states", NewDiscreteStates(c, &info));
    report("me_enter_continuous", EnterContinuousTimeMode(c));
    done(c);
    ALONE("me_new_discrete_states_in_continuous", me_continuous(), NewDiscreteStates(c, &info));
    iv = 2;
    ALONE("me_set_integer_in_continuous", me_continuous(), SetInteger(c, &VR_PARTITION, 1, &iv));
    ALONE("me_event_indicators_wrong_count", me_continuous(), GetEventIndicators(c, z, 5));
    ALONE("me_continuous_states_wrong_count", me_continuous(), GetContinuousStates(c, x, 1));
    c = me_continuous();
    report("me_set_phi_in_continuous", set1(c, VR_PHI, 0.9));
    report("me_event_indicators", GetEventIndicators(c, z, 6));
    report("me_nominals", GetNominalsOfContinuousStates(c, x, 0));
    report("me_phi_outside_straight_domain_ok", set1(c, VR_PHI, 1.56));
    report("me_get_outputs_outside_domain", GetReal(c, OUTS, NOUT, out));
    v = 1.0;
    report("me_derivative_outside_domain", GetDirectionalDerivative(c, OUTS, 1, &VR_PHI, 1, &v, out));
    set1(c, VR_PHI, 0.3);
    report("me_get_outputs_back_in_domain", GetReal(c, OUTS, NOUT, out));
    report("me_terminate", Terminate(c));
    report("me_reset", Reset(c));
    done(c);
    report("instantiate_wrong_guid", Instantiate("x", fmi2CoSimulation, "{not-this-one}", "", &cb, fmi2False,
                                                 fmi2True) ? fmi2OK : fmi2Error);
    report("instantiate_bad_type", Instantiate("x", (fmi2Type)7, guid, "", &cb, fmi2False, fmi2True)
                                        ? fmi2OK : fmi2Error);
    return 0;
}

/* ------------------------------------------------------------------ benchmarks */

static int bench(int argc, char **argv, int model_exchange)
{
    long steps = atol(argv[4]), k;
    int rounds = atoi(argv[5]), nout = argc > 6 ? atoi(argv[6]) : 1, r;
    fmi2ValueReference in_vr[2];
    double *ns = (double *)malloc(sizeof(double) * (size_t)rounds), out[NOUT], sink = 0.0, *in;
    fmi2Component c;
    if (!ns || steps < 1 || rounds < 1 || nout < 1 || nout > NOUT)
        return 2;
    in = (double *)malloc(sizeof(double) * 2 * (size_t)steps);
    if (!in)
        return 2;
    for (k = 0; k < steps; k++) { /* as benchmarks/timing.py: no two consecutive calls alike */
        in[2 * k] = 1.5 * (0.5 + 0.5 * sin(0.37 * (double)k)) + 1e-6 * (double)(k % 7);
        in[2 * k + 1] = 6900.0 * (1.0 + 0.5 * sin(0.23 * (double)k));
    }
    in_vr[0] = VR_PHI;
    in_vr[1] = VR_P;
    quiet = 1;
    c = start(model_exchange ? fmi2ModelExchange : fmi2CoSimulation, 0, DEF, 0.0);
    if (model_exchange)
        event_iteration(c);
    for (r = 0; r < rounds; r++) {
        double t0 = now_ns();
        for (k = 0; k < steps; k++) {
            SetReal(c, in_vr, 2, in + 2 * k);
            if (!model_exchange)
                DoStep(c, 1e-3 * (double)k, 1e-3, fmi2True);
            GetReal(c, OUTS, (size_t)nout, out);
            sink += out[0];
        }
        ns[r] = (now_ns() - t0) / (double)steps;
    }
    qsort(ns, (size_t)rounds, sizeof *ns, cmp);
    printf("ns_per_step %.3f %.3f\n", ns[0], ns[rounds / 2]);
    if (sink != sink)
        printf("sink nan\n");
    Terminate(c);
    FreeInstance(c);
    free(in);
    free(ns);
    return 0;
}

static int libpython_loaded(void)
{
#if defined(_WIN32)
    return 0;
#else
    char line[4096];
    int found = 0;
    FILE *maps = fopen("/proc/self/maps", "r");
    if (!maps)
        return 0;
    while (fgets(line, sizeof line, maps))
        if (strstr(line, "/libpython"))
            found = 1;
    fclose(maps);
    printf("libpython: %s\n", found ? "present" : "absent");
    return found;
#endif
}

int main(int argc, char **argv)
{
    int rc = 2;
    if (argc < 4) {
        fprintf(stderr, "usage: host LIB GUID sweep|me|cases|bench|benchme ...\n");
        return 2;
    }
#if defined(_WIN32)
    lib = LoadLibraryA(argv[1]);
#else
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
#endif
    if (!lib) {
        fprintf(stderr, "host: cannot load %s\n", argv[1]);
        return 2;
    }
    guid = argv[2];
    LOAD(Instantiate); LOAD(FreeInstance); LOAD(SetupExperiment); LOAD(EnterInitializationMode);
    LOAD(ExitInitializationMode); LOAD(Terminate); LOAD(Reset); LOAD(SetReal); LOAD(GetReal); LOAD(SetInteger);
    LOAD(GetInteger); LOAD(DoStep); LOAD(GetDirectionalDerivative); LOAD(EnterEventMode); LOAD(NewDiscreteStates);
    LOAD(EnterContinuousTimeMode); LOAD(CompletedIntegratorStep); LOAD(GetEventIndicators); LOAD(SetTime);
    LOAD(GetRealStatus); LOAD(GetBooleanStatus); LOAD(GetFMUstate); LOAD(SetFMUstate); LOAD(FreeFMUstate);
    LOAD(DeSerializeFMUstate); LOAD(SetBoolean); LOAD(GetNominalsOfContinuousStates); LOAD(GetContinuousStates);
    LOAD(SetDebugLogging);
    cb.logger = logger;
    if (strcmp(argv[3], "sweep") == 0 && argc >= 9)
        rc = sweep(argc, argv);
    else if (strcmp(argv[3], "me") == 0 && argc >= 6)
        rc = me(argc, argv);
    else if (strcmp(argv[3], "cases") == 0)
        rc = cases();
    else if (strcmp(argv[3], "bench") == 0 && argc >= 7)
        rc = bench(argc, argv, 0);
    else if (strcmp(argv[3], "benchme") == 0 && argc >= 6)
        rc = bench(argc, argv, 1);
    else
        fprintf(stderr, "host: bad arguments\n");
    fflush(stdout);
    if (libpython_loaded() && !getenv("HOST_ALLOW_LIBPYTHON"))
        return 3;
    return rc;
}
