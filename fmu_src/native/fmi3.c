/* fmi3.c: the FMI 3.0 layer of the family's native FMUs (Model Exchange and
 * Co-Simulation).
 *
 * A generic layer over model.h: it knows the variables only through model_variables[]
 * and config.h, and nothing of any model.  It owns the FMI 3.0 state machine
 * (FMI 3.0, sections 2.3, 3.2, 4.2), the argument checks, the logging, time and the FMU
 * states; the model computes.  What it adds to the variable table:
 *
 *  - the independent variable `time` (value reference N_VARIABLES) and one local Float64
 *    per event indicator (N_VARIABLES + 1 + i), as fmu_src/model_description_fmi3.py
 *    declares them;
 *  - Enumeration variables (the partition) are the table's Integer ones, through
 *    fmi3Get/SetInt64.
 *
 * The checks the variable table decides, their messages and the log categories are
 * shared with fmi2.c (fmi_common.h).
 *
 * Statuses: a call in a state where FMI 3.0 does not allow it, an unknown value
 * reference, a variable of another type, setting a variable the current state does not
 * let be set, a non-finite value, a parameter outside its declared min/max, parameters
 * that do not fit together (fmi3ExitInitializationMode) and bad arguments give fmi3Error
 * with a message, and the FMU is then Terminated (FMI 3.0, section 2.3.1: only
 * fmi3Reset, the FMU state functions, getters and fmi3FreeInstance remain).  An input
 * outside the model's domain gives fmi3Discard, the FMU unchanged: from fmi3DoStep in
 * co-simulation, from the getters in model exchange.  Messages at fmi3Error and fmi3Fatal
 * always reach the logger (if there is one); the others only while their category is on.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cosim.h"
#include "fmi3Functions.h"
#include "fmi_common.h"
#include "model.h"

/* ------------------------------------------------------------------ states */

enum {
    INSTANTIATED = 1 << 0,
    INITIALIZATION_MODE = 1 << 1,
    EVENT_MODE = 1 << 2,
    CONTINUOUS_TIME_MODE = 1 << 3,
    STEP_MODE = 1 << 4,
    TERMINATED = 1 << 5
};
#define ANY_STATE (INSTANTIATED | INITIALIZATION_MODE | EVENT_MODE | CONTINUOUS_TIME_MODE | STEP_MODE | TERMINATED)
/* the states an instance of each interface can be in */
#define ME_STATES (INSTANTIATED | INITIALIZATION_MODE | EVENT_MODE | CONTINUOUS_TIME_MODE | TERMINATED)
#define CS_STATES (INSTANTIATED | INITIALIZATION_MODE | STEP_MODE | TERMINATED)
#define RUNNING (EVENT_MODE | CONTINUOUS_TIME_MODE | STEP_MODE)
/* where outputs and derivatives can be computed */
#define EVALUATING (INITIALIZATION_MODE | RUNNING | TERMINATED)

static const char *const STATE_NAME[] = {"Instantiated",       "Initialization Mode", "Event Mode",
                                         "Continuous-Time Mode", "Step Mode",           "Terminated"};

typedef enum { MODEL_EXCHANGE, CO_SIMULATION } Interface;

#define VR_TIME N_VARIABLES
#define VR_FIRST_EVENT_INDICATOR (N_VARIABLES + 1)

/* The layer's part of an FMU state; the model's bytes follow it. */
#define STATE_MAGIC 0x544b3346u /* "TK3F" */
typedef struct {
    FmiStateTag tag; /* magic STATE_MAGIC */
    int interface, state;
    double time, start_time, stop_time, tolerance;
    int stop_defined;
    CoSim cs;
} StateHeader;

typedef struct {
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
    Interface interface;
    unsigned categories; /* bit i: fmi_categories[i] is on */
    const char *fn;      /* the FMI function being served (message prefix) */
    int state;
    double time, start_time, stop_time;
    double tolerance; /* fmi3EnterInitializationMode's, or 0: the solver's default */
    int stop_defined;
    CoSim cs;         /* co-simulation: the solver */
    Model *model;
    ModelLog log;
} Instance;

/* ------------------------------------------------------------------ logging */

static void vlog(Instance *c, Status status, const char *category, const char *format, va_list ap)
{
    char msg[1024];
    int cat = fmi_message_category(category, status), n;
    if (!c->logger || (status < STATUS_ERROR && !(c->categories & ((1u << cat) | (1u << CAT_ALL)))))
        return;
    n = snprintf(msg, sizeof msg, "%s: ", c->fn ? c->fn : MODEL_NAME);
    if (n < 0 || (size_t)n >= sizeof msg)
        n = 0;
    vsnprintf(msg + n, sizeof msg - (size_t)n, format, ap);
    c->logger(c->env, (fmi3Status)status, fmi_categories[cat], msg);
}

/* the ModelLogger the model's messages go through */
static void model_logger(void *env, Status status, const char *category, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    vlog((Instance *)env, status, category, format, ap);
    va_end(ap);
}

/* Log an error and enter Terminated (FMI 3.0, section 2.3.1). */
static fmi3Status fail(Instance *c, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    vlog(c, STATUS_ERROR, NULL, format, ap);
    va_end(ap);
    c->state = TERMINATED;
    return fmi3Error;
}

/* The status of a model call: an error terminates. */
static fmi3Status settle(Instance *c, Status status)
{
    if (status >= STATUS_ERROR)
        c->state = TERMINATED;
    return (fmi3Status)status;
}

static const char *state_name(int state)
{
    int i;
    for (i = 0; i < 6; i++)
        if (state == 1 << i)
            return STATE_NAME[i];
    return "?";
}

/* 1 if the call may be made now; otherwise logs "illegal call sequence" and terminates. */
static int allowed(Instance *c, int states)
{
    if (c->state & states)
        return 1;
    fail(c, "illegal call sequence: not allowed in %s (%s)", state_name(c->state),
         c->interface == MODEL_EXCHANGE ? "model exchange" : "co-simulation");
    return 0;
}

#define BEGIN(function, states)                                                                             \
    Instance *c = (Instance *)instance;                                                                     \
    if (!c)                                                                                                 \
        return fmi3Error;                                                                                   \
    c->fn = function;                                                                                       \
    if (!allowed(c, states))                                                                                \
    return fmi3Error

static int null_argument(Instance *c, const char *argument, const void *p)
{
    if (p)
        return 0;
    fail(c, "argument %s is NULL", argument);
    return 1;
}

/* ------------------------------------------------------------------ variables */

static const char *variable_name(fmi3ValueReference vr)
{
    return vr < N_VARIABLES ? model_variables[vr].name : vr == VR_TIME ? "time" : "an event indicator";
}

static int is_event_indicator(fmi3ValueReference vr)
{
    return vr >= VR_FIRST_EVENT_INDICATOR && vr < VR_FIRST_EVENT_INDICATOR + N_EVENT_INDICATORS;
}

/* The table's checks (fmi_common.h) fail: terminate. */
static int checked(Instance *c, int ok)
{
    if (!ok)
        c->state = TERMINATED;
    return ok;
}

/* vr names a Float64 (real) or an Int64/Enumeration variable, time or an event indicator included. */
static int check_readable(Instance *c, fmi3ValueReference vr, int real)
{
    if (real && (vr == VR_TIME || is_event_indicator(vr)))
        return 1;
    return checked(c, fmi_readable(vr, real ? TYPE_REAL : TYPE_INTEGER, real ? " Float64" : "n Int64", &c->log));
}

/* May variable vr be set in the current state?  (FMI 3.0, sections 2.3.2-2.3.4, 3.2, 4.2.1) */
static int check_settable(Instance *c, fmi3ValueReference vr, int real)
{
    if (real && (vr == VR_TIME || is_event_indicator(vr)))
        return !fail(c, "%s cannot be set (%s)", variable_name(vr),
                     vr == VR_TIME ? "the independent variable; time is set by fmi3SetTime or fmi3DoStep"
                                   : "a calculated local variable");
    return checked(c, fmi_settable(vr, real ? TYPE_REAL : TYPE_INTEGER, real ? " Float64" : "n Int64",
                                   !(c->state & (INSTANTIATED | INITIALIZATION_MODE)),
                                   c->state == CONTINUOUS_TIME_MODE, state_name(c->state), &c->log));
}

/* Outputs need a configured model: configure on the first read (initialization mode). */
static int configured(Instance *c)
{
    if (model_configured(c->model))
        return 1;
    if (c->state == INSTANTIATED) {
        fail(c, "the outputs are not computed before fmi3EnterInitializationMode");
        return 0;
    }
    return settle(c, model_configure(c->model, &c->log)) <= fmi3Warning;
}

static Evaluation evaluation(const Instance *c)
{
    /* model exchange: the model's discrete state, in Event Mode too (after
     * fmi3UpdateDiscreteStates the outputs are the new state's) */
    return c->state & (EVENT_MODE | CONTINUOUS_TIME_MODE) ? EVALUATE_ACTIVE : EVALUATE_FOLLOW;
}

static Status get_real(Instance *c, fmi3ValueReference vr, double *value)
{
    if (vr == VR_TIME) {
        *value = c->time;
        return STATUS_OK;
    }
#if N_EVENT_INDICATORS > 0
    if (vr >= N_VARIABLES) {
        double z[N_EVENT_INDICATORS];
        Status st;
        if (!configured(c))
            return STATUS_ERROR;
        st = model_event_indicators(c->model, z, &c->log);
        *value = z[vr - VR_FIRST_EVENT_INDICATOR];
        return st;
    }
#endif
    if (model_variables[vr].causality == CAUSALITY_OUTPUT && !configured(c))
        return STATUS_ERROR;
    return model_get_real(c->model, vr, evaluation(c), value, &c->log);
}

/* ------------------------------------------------------------------ life cycle */

static fmi3Instance instantiate(fmi3String instanceName, fmi3String instantiationToken, fmi3Boolean loggingOn,
                                fmi3InstanceEnvironment env, fmi3LogMessageCallback logger, Interface interface)
{
    Instance *c;
    const char *why = NULL;
    if (!instanceName || !*instanceName)
        why = "instanceName is NULL or empty";
    else if (!instantiationToken || strcmp(instantiationToken, model_instantiation_token) != 0)
        why = "instantiationToken does not match this binary (modelDescription.xml from another build?)";
    if (why) {
        char msg[200];
        snprintf(msg, sizeof msg, "%s: %s", interface == MODEL_EXCHANGE ? "fmi3InstantiateModelExchange"
                 : "fmi3InstantiateCoSimulation", why);
        if (logger)
            logger(env, fmi3Error, fmi_categories[CAT_ERROR], msg);
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof *c);
    if (c)
        c->model = fmi_model_new();
    if (!c || !c->model) {
        free(c);
        if (logger)
            logger(env, fmi3Fatal, fmi_categories[CAT_FATAL], "out of memory");
        return NULL;
    }
    c->logger = logger;
    c->env = env;
    c->interface = interface;
    c->categories = loggingOn ? ~0u : 0u;
    c->state = INSTANTIATED;
    c->log.log = model_logger;
    c->log.env = c;
    c->stop_time = INFINITY;
    cosim_init(&c->cs, 0.0);
    return c;
}

FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                                           const fmi3String categories[])
{
    unsigned bits = 0;
    size_t i;
    BEGIN("fmi3SetDebugLogging", ANY_STATE);
    if (nCategories == 0) {
        c->categories = loggingOn ? ~0u : 0u;
        return fmi3OK;
    }
    if (null_argument(c, "categories", categories))
        return fmi3Error;
    for (i = 0; i < nCategories; i++) {
        int k = fmi_category_index(categories[i]);
        if (k < 0)
            return fail(c, "unknown log category \"%s\"", categories[i] ? categories[i] : "");
        bits |= 1u << k;
    }
    c->categories = loggingOn ? c->categories | bits : c->categories & ~bits;
    return fmi3OK;
}

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                      fmi3String resourcePath, fmi3Boolean visible,
                                                      fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                                      fmi3LogMessageCallback logMessage)
{
    (void)resourcePath;
    (void)visible;
    return instantiate(instanceName, instantiationToken, loggingOn, instanceEnvironment, logMessage, MODEL_EXCHANGE);
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[], size_t nRequiredIntermediateVariables,
    fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed; /* it never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    if (eventModeUsed || nRequiredIntermediateVariables > 0) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, fmi_categories[CAT_ERROR],
                       eventModeUsed ? "fmi3InstantiateCoSimulation: eventModeUsed, but hasEventMode is false"
                                     : "fmi3InstantiateCoSimulation: intermediate variables requested, but "
                                       "providesIntermediateUpdate is false");
        return NULL;
    }
    return instantiate(instanceName, instantiationToken, loggingOn, instanceEnvironment, logMessage, CO_SIMULATION);
}

FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
    fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, fmi_categories[CAT_ERROR],
                   "fmi3InstantiateScheduledExecution: this FMU has no <ScheduledExecution> interface");
    return NULL;
}

FMI3_Export void fmi3FreeInstance(fmi3Instance instance)
{
    Instance *c = (Instance *)instance;
    if (!c)
        return;
    free(c->model);
    free(c);
}

FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    char a[32], b[32];
    BEGIN("fmi3EnterInitializationMode", INSTANTIATED);
    if (!isfinite(startTime))
        return fail(c, "startTime = %s is not finite", model_repr(startTime, a));
    if (toleranceDefined && !(isfinite(tolerance) && tolerance > 0.0))
        return fail(c, "tolerance = %s is not a finite number > 0", model_repr(tolerance, a));
    c->tolerance = toleranceDefined ? tolerance : 0.0;
    model_set_time(c->model, startTime);
    if (stopTimeDefined && !(stopTime >= startTime))
        return fail(c, "stopTime = %s is before startTime = %s",
                    model_repr(stopTime, a), model_repr(startTime, b));
    c->start_time = c->time = startTime;
    c->stop_defined = stopTimeDefined != 0;
    c->stop_time = stopTimeDefined ? stopTime : INFINITY;
    c->state = INITIALIZATION_MODE;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    fmi3Status st;
    BEGIN("fmi3ExitInitializationMode", INITIALIZATION_MODE);
    st = settle(c, model_configure(c->model, &c->log));
    if (st <= fmi3Warning && c->interface == CO_SIMULATION) {
        cosim_init(&c->cs, c->tolerance);
        st = settle(c, cosim_start(&c->cs, c->model, c->time, &c->log));
    }
    if (st <= fmi3Warning)
        c->state = c->interface == MODEL_EXCHANGE ? EVENT_MODE : STEP_MODE;
    return st;
}

FMI3_Export fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    BEGIN("fmi3EnterEventMode", c->interface == MODEL_EXCHANGE ? CONTINUOUS_TIME_MODE : 0);
    c->state = EVENT_MODE;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3Terminate(fmi3Instance instance)
{
    BEGIN("fmi3Terminate", RUNNING);
    c->state = TERMINATED;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3Reset(fmi3Instance instance)
{
    BEGIN("fmi3Reset", ANY_STATE);
    model_reset(c->model);
    c->state = INSTANTIATED;
    c->time = c->start_time = c->tolerance = 0.0;
    c->stop_time = INFINITY;
    c->stop_defined = 0;
    cosim_init(&c->cs, 0.0);
    return fmi3OK;
}

/* ------------------------------------------------------------------ getting and setting values */

static int check_counts(Instance *c, const void *vrs, size_t nvr, const void *values,
                        size_t nValues)
{
    if (nvr && (null_argument(c, "valueReferences", vrs) || null_argument(c, "values", values)))
        return 0;
    if (nValues != nvr)
        return !fail(c, "nValues = %u, expected %u (all variables are scalars)", (unsigned)nValues,
                     (unsigned)nvr);
    return 1;
}

FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    Status worst = STATUS_OK;
    size_t i;
    BEGIN("fmi3GetFloat64", ANY_STATE);
    if (!check_counts(c, valueReferences, nValueReferences, values, nValues))
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++) {
        Status st;
        if (!check_readable(c, valueReferences[i], 1))
            return fmi3Error;
        st = get_real(c, valueReferences[i], &values[i]);
        if (st >= STATUS_ERROR)
            return settle(c, st);
        if (st > worst)
            worst = st;
    }
    return (fmi3Status)worst;
}

FMI3_Export fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    size_t i;
    BEGIN("fmi3SetFloat64", ANY_STATE & ~TERMINATED);
    if (!check_counts(c, valueReferences, nValueReferences, values, nValues))
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++) {
        fmi3ValueReference vr = valueReferences[i];
        Status st;
        if (!check_settable(c, vr, 1) || !checked(c, fmi_real_value(vr, values[i], &c->log)))
            return fmi3Error;
        st = model_set_real(c->model, vr, values[i], &c->log);
        if (st >= STATUS_ERROR)
            return settle(c, st);
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, fmi3Int64 values[], size_t nValues)
{
    size_t i;
    BEGIN("fmi3GetInt64", ANY_STATE);
    if (!check_counts(c, valueReferences, nValueReferences, values, nValues))
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++) {
        int v = 0;
        Status st;
        if (!check_readable(c, valueReferences[i], 0))
            return fmi3Error;
        st = model_get_integer(c->model, valueReferences[i], &v, &c->log);
        if (st >= STATUS_ERROR)
            return settle(c, st);
        values[i] = v;
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int64 values[], size_t nValues)
{
    size_t i;
    BEGIN("fmi3SetInt64", ANY_STATE & ~TERMINATED);
    if (!check_counts(c, valueReferences, nValueReferences, values, nValues))
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++) {
        fmi3ValueReference vr = valueReferences[i];
        Status st;
        if (!check_settable(c, vr, 0) || !checked(c, fmi_integer_value(vr, values[i], &c->log)))
            return fmi3Error;
        st = model_set_integer(c->model, vr, (int)values[i], &c->log);
        if (st >= STATUS_ERROR)
            return settle(c, st);
    }
    return fmi3OK;
}

/* The types this FMU has no variables of: any value reference is refused. */
static fmi3Status no_variables(fmi3Instance instance, const char *function, const char *type,
                               const fmi3ValueReference vrs[], size_t nvr)
{
    BEGIN(function, ANY_STATE);
    if (nvr && null_argument(c, "valueReferences", vrs))
        return fmi3Error;
    return checked(c, fmi_no_variables(type, nvr, nvr ? vrs[0] : 0, &c->log)) ? fmi3OK : fmi3Error;
}

#define NO_VARIABLES(T, C)                                                                                  \
    FMI3_Export fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],    \
                                      size_t nValueReferences, C values[], size_t nValues)                   \
    {                                                                                                       \
        (void)values, (void)nValues;                                                                        \
        return no_variables(instance, "fmi3Get" #T, #T, valueReferences, nValueReferences);                \
    }                                                                                                       \
    FMI3_Export fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],    \
                                      size_t nValueReferences, const C values[], size_t nValues)             \
    {                                                                                                       \
        (void)values, (void)nValues;                                                                        \
        return no_variables(instance, "fmi3Set" #T, #T, valueReferences, nValueReferences);                \
    }
NO_VARIABLES(Float32, fmi3Float32)
NO_VARIABLES(Int8, fmi3Int8)
NO_VARIABLES(UInt8, fmi3UInt8)
NO_VARIABLES(Int16, fmi3Int16)
NO_VARIABLES(UInt16, fmi3UInt16)
NO_VARIABLES(Int32, fmi3Int32)
NO_VARIABLES(UInt32, fmi3UInt32)
NO_VARIABLES(UInt64, fmi3UInt64)
NO_VARIABLES(Boolean, fmi3Boolean)
NO_VARIABLES(String, fmi3String)

FMI3_Export fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                     size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)valueSizes, (void)values, (void)nValues;
    return no_variables(instance, "fmi3GetBinary", "Binary", valueReferences, nValueReferences);
}

FMI3_Export fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                     size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[],
                                     size_t nValues)
{
    (void)valueSizes, (void)values, (void)nValues;
    return no_variables(instance, "fmi3SetBinary", "Binary", valueReferences, nValueReferences);
}

FMI3_Export fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, fmi3Clock values[])
{
    (void)values;
    return no_variables(instance, "fmi3GetClock", "Clock", valueReferences, nValueReferences);
}

FMI3_Export fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Clock values[])
{
    (void)values;
    return no_variables(instance, "fmi3SetClock", "Clock", valueReferences, nValueReferences);
}

/* ------------------------------------------------------------------ what this FMU does not provide */

/* A function whose capability flag is false (or whose interface this FMU lacks). */
static fmi3Status not_provided(fmi3Instance instance, const char *function, const char *why)
{
    BEGIN(function, ANY_STATE);
    return fail(c, "%s", why);
}

FMI3_Export fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                                           size_t *nDependencies)
{
    (void)valueReference, (void)nDependencies;
    return not_provided(instance, "fmi3GetNumberOfVariableDependencies",
                        "providesPerElementDependencies is false (all variables are scalars: see ModelStructure)");
}

FMI3_Export fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                                   size_t elementIndicesOfDependent[],
                                                   fmi3ValueReference independents[],
                                                   size_t elementIndicesOfIndependents[],
                                                   fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    return not_provided(instance, "fmi3GetVariableDependencies",
                        "providesPerElementDependencies is false (all variables are scalars: see ModelStructure)");
}

FMI3_Export fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return not_provided(instance, "fmi3EnterConfigurationMode", "this FMU has no structural parameters");
}

FMI3_Export fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return not_provided(instance, "fmi3ExitConfigurationMode", "illegal call sequence: never in Configuration Mode");
}

#define NO_CLOCKS "this FMU has no clocks"

FMI3_Export fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                              size_t nValueReferences, fmi3Float64 intervals[],
                                              fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences, (void)nValueReferences, (void)intervals, (void)qualifiers;
    return not_provided(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                               size_t nValueReferences, fmi3UInt64 counters[],
                                               fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions, (void)qualifiers;
    return not_provided(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                           size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    return not_provided(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                            size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                              size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences, (void)nValueReferences, (void)intervals;
    return not_provided(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                               size_t nValueReferences, const fmi3UInt64 counters[],
                                               const fmi3UInt64 resolutions[])
{
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                           size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    return not_provided(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                            size_t nValueReferences, const fmi3UInt64 counters[],
                                            const fmi3UInt64 resolutions[])
{
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    return not_provided(instance, "fmi3EvaluateDiscreteStates", "providesEvaluateDiscreteStates is false");
}

FMI3_Export fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                                size_t nValueReferences, const fmi3Int32 orders[],
                                                fmi3Float64 values[], size_t nValues)
{
    (void)valueReferences, (void)nValueReferences, (void)orders, (void)values, (void)nValues;
    return not_provided(instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

FMI3_Export fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    return not_provided(instance, "fmi3EnterStepMode",
                        "illegal call sequence: co-simulation without event mode (hasEventMode is false)");
}

FMI3_Export fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                                  fmi3Float64 activationTime)
{
    (void)clockReference, (void)activationTime;
    return not_provided(instance, "fmi3ActivateModelPartition", "this FMU has no <ScheduledExecution> interface");
}

/* ------------------------------------------------------------------ FMU states */

static size_t state_size(void) { return fmi_state_size(sizeof(StateHeader)); }

FMI3_Export fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    StateHeader h;
    BEGIN("fmi3GetFMUState", ANY_STATE);
    if (null_argument(c, "FMUState", FMUState))
        return fmi3Error;
    memset(&h, 0, sizeof h);
    h.interface = (int)c->interface;
    h.state = c->state;
    h.time = c->time;
    h.start_time = c->start_time;
    h.stop_time = c->stop_time;
    h.stop_defined = c->stop_defined;
    h.tolerance = c->tolerance;
    h.cs = c->cs;
    return fmi_state_save(FMUState, STATE_MAGIC, &h, sizeof h, c->model, &c->log) ? fmi3OK : settle(c, STATUS_ERROR);
}

/* Is `bytes` (size bytes) a state of this FMU's interface?  Its header in *h if so. */
static int read_header(Instance *c, const void *bytes, size_t size, StateHeader *h)
{
    if (!fmi_state_tagged(bytes, size, STATE_MAGIC, sizeof *h, &c->log))
        return !settle(c, STATUS_ERROR);
    memcpy(h, bytes, sizeof *h);
    if (h->interface != (int)c->interface)
        return !fail(c, "an FMU state of the %s interface cannot be set in a %s instance",
                     h->interface == MODEL_EXCHANGE ? "model-exchange" : "co-simulation",
                     c->interface == MODEL_EXCHANGE ? "model-exchange" : "co-simulation");
    /* one state of this interface, finite times in order, flags 0 or 1, a solver's values */
    if ((h->state & (c->interface == MODEL_EXCHANGE ? ME_STATES : CS_STATES)) == 0 || (h->state & (h->state - 1)) != 0
        || !isfinite(h->time) || !isfinite(h->start_time) || (h->stop_defined != 0 && h->stop_defined != 1)
        || (h->stop_defined ? !(isfinite(h->stop_time) && h->stop_time >= h->start_time) : h->stop_time != INFINITY)
        || !(isfinite(h->tolerance) && h->tolerance >= 0.0) || !cosim_valid(&h->cs))
        return !fail(c, "not an FMU state of this FMU's %s interface (its mode, times or flags are not this "
                     "FMU's); state unchanged", c->interface == MODEL_EXCHANGE ? "model-exchange" : "co-simulation");
    return 1;
}

FMI3_Export fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    StateHeader h;
    const unsigned char *bytes = (const unsigned char *)FMUState;
    BEGIN("fmi3SetFMUState", ANY_STATE);
    if (null_argument(c, "FMUState", FMUState)
        || !read_header(c, FMUState, state_size(), &h))
        return fmi3Error;
    if (settle(c, model_state_restore(c->model, bytes + sizeof h, &c->log)) >= fmi3Error)
        return fmi3Error;
    c->state = h.state;
    c->time = h.time;
    c->start_time = h.start_time;
    c->stop_time = h.stop_time;
    c->stop_defined = h.stop_defined;
    c->tolerance = h.tolerance;
    c->cs = h.cs;
    model_set_time(c->model, c->time);
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    BEGIN("fmi3FreeFMUState", ANY_STATE);
    if (FMUState) {
        free(*FMUState);
        *FMUState = NULL;
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    BEGIN("fmi3SerializedFMUStateSize", ANY_STATE);
    if (null_argument(c, "FMUState", FMUState)
        || null_argument(c, "size", size))
        return fmi3Error;
    *size = state_size();
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                             size_t size)
{
    StateHeader h;
    BEGIN("fmi3SerializeFMUState", ANY_STATE);
    if (null_argument(c, "FMUState", FMUState)
        || null_argument(c, "serializedState", serializedState)
        || !read_header(c, FMUState, size, &h))
        return fmi3Error;
    memcpy(serializedState, FMUState, size);
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                               fmi3FMUState *FMUState)
{
    StateHeader h;
    BEGIN("fmi3DeserializeFMUState", ANY_STATE);
    if (null_argument(c, "serializedState", serializedState)
        || null_argument(c, "FMUState", FMUState)
        || !read_header(c, serializedState, size, &h))
        return fmi3Error;
    return fmi_state_copy(FMUState, serializedState, size, &c->log) ? fmi3OK : settle(c, STATUS_ERROR);
}

/* ------------------------------------------------------------------ partial derivatives */

/* sensitivity = J seed (adjoint = 0) or seed^T J (adjoint = 1), J = d unknowns / d knowns. */
static fmi3Status derivatives(fmi3Instance instance, const char *function, int adjoint,
                              const fmi3ValueReference unknowns[], size_t nUnknowns,
                              const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                              size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    size_t i, j, n_out = adjoint ? nKnowns : nUnknowns, n_in = adjoint ? nUnknowns : nKnowns;
    Status worst = STATUS_OK;
    BEGIN(function, EVALUATING);
    if ((nUnknowns && null_argument(c, "unknowns", unknowns))
        || (nKnowns && null_argument(c, "knowns", knowns))
        || (nSeed && null_argument(c, "seed", seed))
        || (nSensitivity && null_argument(c, "sensitivity", sensitivity)))
        return fmi3Error;
    if (nSeed != n_in || nSensitivity != n_out)
        return fail(c, "nSeed = %u and nSensitivity = %u, expected %u and %u (all variables are scalars)",
                    (unsigned)nSeed, (unsigned)nSensitivity, (unsigned)n_in, (unsigned)n_out);
    for (j = 0; j < n_in; j++)
        if (!isfinite(seed[j])) {
            char a[32];
            return fail(c, "seed[%u] = %s is not finite", (unsigned)j, model_repr(seed[j], a));
        }
    for (i = 0; i < nUnknowns; i++)
        if (unknowns[i] >= N_VARIABLES)
            return fail(c, "%s (valueReference %u) is not an unknown of the partial derivatives",
                        variable_name(unknowns[i]), (unsigned)unknowns[i]);
    for (j = 0; j < nKnowns; j++)
        if (knowns[j] >= N_VARIABLES)
            return fail(c, "%s (valueReference %u) is not a known of the partial derivatives",
                        variable_name(knowns[j]), (unsigned)knowns[j]);
    if (!configured(c))
        return fmi3Error;
    for (i = 0; i < n_out; i++)
        sensitivity[i] = 0.0;
    for (i = 0; i < nUnknowns; i++)
        for (j = 0; j < nKnowns; j++) {
            double d = 0.0;
            Status st = model_partial_derivative(c->model, unknowns[i], knowns[j], evaluation(c), &d, &c->log);
            if (st >= STATUS_ERROR)
                return settle(c, st);
            if (st > worst)
                worst = st;
            if (adjoint)
                sensitivity[j] += seed[i] * d;
            else
                sensitivity[i] += d * seed[j];
        }
    return (fmi3Status)worst;
}

FMI3_Export fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    return derivatives(instance, "fmi3GetDirectionalDerivative", 0, unknowns, nUnknowns, knowns, nKnowns, seed,
                       nSeed, sensitivity, nSensitivity);
}

FMI3_Export fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                                size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                                const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                                size_t nSensitivity)
{
    return derivatives(instance, "fmi3GetAdjointDerivative", 1, unknowns, nUnknowns, knowns, nKnowns, seed, nSeed,
                       sensitivity, nSensitivity);
}

/* ------------------------------------------------------------------ model exchange */

#define ME(states) (c->interface == MODEL_EXCHANGE ? (states) : 0)

FMI3_Export fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                                fmi3Boolean *terminateSimulation,
                                                fmi3Boolean *nominalsOfContinuousStatesChanged,
                                                fmi3Boolean *valuesOfContinuousStatesChanged,
                                                fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    ModelEvent ev;
    Status st;
    BEGIN("fmi3UpdateDiscreteStates", ME(EVENT_MODE));
    memset(&ev, 0, sizeof ev);
    st = model_update_discrete_states(c->model, &ev, &c->log); /* the model logs its changes (logEvents) */
    if (st >= STATUS_ERROR)
        return settle(c, st);
    if (discreteStatesNeedUpdate)
        *discreteStatesNeedUpdate = ev.again ? fmi3True : fmi3False;
    if (terminateSimulation)
        *terminateSimulation = ev.terminate ? fmi3True : fmi3False;
    if (nominalsOfContinuousStatesChanged)
        *nominalsOfContinuousStatesChanged = ev.nominals_changed ? fmi3True : fmi3False;
    if (valuesOfContinuousStatesChanged)
        *valuesOfContinuousStatesChanged = ev.states_changed ? fmi3True : fmi3False;
    if (nextEventTimeDefined)
        *nextEventTimeDefined = ev.next_time_defined ? fmi3True : fmi3False;
    if (nextEventTime)
        *nextEventTime = ev.next_time_defined ? ev.next_time : 0.0;
    return (fmi3Status)st;
}

FMI3_Export fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    BEGIN("fmi3EnterContinuousTimeMode", ME(EVENT_MODE));
    model_step_completed(c->model); /* the first accepted point */
    c->state = CONTINUOUS_TIME_MODE;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN("fmi3CompletedIntegratorStep", ME(CONTINUOUS_TIME_MODE));
    if (null_argument(c, "enterEventMode", enterEventMode)
        || null_argument(c, "terminateSimulation", terminateSimulation))
        return fmi3Error;
    *enterEventMode = model_step_completed(c->model) ? fmi3True : fmi3False; /* the input left the branch */
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    char a[32];
    BEGIN("fmi3SetTime", ME(EVENT_MODE | CONTINUOUS_TIME_MODE));
    if (!isfinite(time))
        return fail(c, "time = %s is not finite", model_repr(time, a));
    c->time = time;
    model_set_time(c->model, time);
    return fmi3OK;
}

/* Enter a function on the continuous states: the count checked, the array not NULL,
 * the model configured. */
static int states_call(Instance *c, const void *x, size_t n)
{
    if (n != N_CONTINUOUS_STATES)
        return !fail(c, "nContinuousStates = %u, but this FMU has %u", (unsigned)n, (unsigned)N_CONTINUOUS_STATES);
    if (n > 0 && (null_argument(c, "continuousStates", x) || !configured(c)))
        return 0;
    return 1;
}

FMI3_Export fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                               size_t nContinuousStates)
{
    BEGIN("fmi3SetContinuousStates", ME(CONTINUOUS_TIME_MODE));
    if (!states_call(c, continuousStates, nContinuousStates))
        return fmi3Error;
#if N_CONTINUOUS_STATES > 0
    if (!checked(c, fmi_finite_states(continuousStates, nContinuousStates, &c->log)))
        return fmi3Error;
    return settle(c, model_set_states(c->model, continuousStates, &c->log));
#else
    return fmi3OK;
#endif
}

FMI3_Export fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives_[],
                                                         size_t nContinuousStates)
{
    BEGIN("fmi3GetContinuousStateDerivatives", ME(EVALUATING & ~STEP_MODE));
    if (!states_call(c, derivatives_, nContinuousStates))
        return fmi3Error;
#if N_CONTINUOUS_STATES > 0
    return settle(c, model_get_derivatives(c->model, derivatives_, &c->log));
#else
    return fmi3OK;
#endif
}

FMI3_Export fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                               size_t nContinuousStates)
{
    BEGIN("fmi3GetContinuousStates", ME(EVALUATING & ~STEP_MODE));
    if (!states_call(c, continuousStates, nContinuousStates))
        return fmi3Error;
#if N_CONTINUOUS_STATES > 0
    model_get_states(c->model, continuousStates);
#endif
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                                         size_t nContinuousStates)
{
    BEGIN("fmi3GetNominalsOfContinuousStates", ME(EVALUATING & ~STEP_MODE));
    if (nContinuousStates != N_CONTINUOUS_STATES)
        return fail(c, "nContinuousStates = %u, but this FMU has %u", (unsigned)nContinuousStates,
                    (unsigned)N_CONTINUOUS_STATES);
    if (nContinuousStates > 0 && null_argument(c, "nominals", nominals))
        return fmi3Error;
#if N_CONTINUOUS_STATES > 0
    model_get_nominals(c->model, nominals);
#endif
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                              size_t nEventIndicators)
{
    BEGIN("fmi3GetEventIndicators", ME(EVALUATING & ~STEP_MODE));
    if (nEventIndicators != N_EVENT_INDICATORS)
        return fail(c, "nEventIndicators = %u, but this FMU has %u",
                    (unsigned)nEventIndicators, (unsigned)N_EVENT_INDICATORS);
#if N_EVENT_INDICATORS > 0
    if (null_argument(c, "eventIndicators", eventIndicators) || !configured(c))
        return fmi3Error;
    return settle(c, model_event_indicators(c->model, eventIndicators, &c->log));
#else
    (void)eventIndicators;
    return fmi3OK;
#endif
}

FMI3_Export fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    BEGIN("fmi3GetNumberOfEventIndicators", ME(ANY_STATE));
    if (null_argument(c, "nEventIndicators", nEventIndicators))
        return fmi3Error;
    *nEventIndicators = N_EVENT_INDICATORS;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    BEGIN("fmi3GetNumberOfContinuousStates", ME(ANY_STATE));
    if (null_argument(c, "nContinuousStates", nContinuousStates))
        return fmi3Error;
    *nContinuousStates = N_CONTINUOUS_STATES;
    return fmi3OK;
}

/* ------------------------------------------------------------------ co-simulation */

FMI3_Export fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                                  fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                  fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                                  fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    char a[32], b[32], s[32];
    double next, reached;
    fmi3Status st;
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN("fmi3DoStep", c->interface == CO_SIMULATION ? STEP_MODE : 0);
    if (null_argument(c, "eventHandlingNeeded", eventHandlingNeeded)
        || null_argument(c, "terminateSimulation", terminateSimulation)
        || null_argument(c, "earlyReturn", earlyReturn)
        || null_argument(c, "lastSuccessfulTime", lastSuccessfulTime))
        return fmi3Error;
    if (!isfinite(currentCommunicationPoint))
        return fail(c, "currentCommunicationPoint = %s is not finite",
                    model_repr(currentCommunicationPoint, a));
    if (!(communicationStepSize > 0.0) || !isfinite(communicationStepSize))
        return fail(c, "communicationStepSize = %s must be finite and > 0",
                    model_repr(communicationStepSize, a));
    next = currentCommunicationPoint + communicationStepSize;
    /* past stopTime beyond rounding (a master may sum its steps) */
    if (c->stop_defined && next - c->stop_time > 1e-12 * fmax(fabs(c->stop_time), communicationStepSize))
        return fail(c, "the step from %s by %s passes stopTime = %s", model_repr(currentCommunicationPoint, a),
                    model_repr(communicationStepSize, s), model_repr(c->stop_time, b));
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    st = settle(c, cosim_step(&c->cs, c->model, currentCommunicationPoint, communicationStepSize, &reached, &c->log));
    if (st == fmi3Discard) { /* the FMU stays where it was (FMI 3.0, section 2.2.3) */
        *lastSuccessfulTime = currentCommunicationPoint;
        return fmi3Discard;
    }
    if (st >= fmi3Error)
        return st;
    c->time = reached;
    *lastSuccessfulTime = reached;
    *terminateSimulation = c->cs.terminate ? fmi3True : fmi3False;
    return st;
}
