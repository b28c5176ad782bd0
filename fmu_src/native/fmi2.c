/* fmi2.c: a generic FMI 2.0 layer (model exchange and co-simulation) over model.h.
 *
 * It knows no model: the variables come from model_variables[] and config.h, the values
 * and their meaning from the model.  It owns
 *
 *  - the state machine of FMI 2.0 (sections 3.2.3 and 4.2.4): every function checks the
 *    interface the instance was made for and the state it is called in, and otherwise
 *    returns fmi2Error with the message "illegal call sequence";
 *  - FMI 2.0's error state: after any fmi2Error the instance is in state Error, where
 *    only the getters (values as they stand), directional derivatives, the model-exchange
 *    getters of states, derivatives, nominals and event indicators, the FMU state
 *    functions (fmi2SetFMUstate restores a saved state), fmi2SetDebugLogging, fmi2Reset
 *    and fmi2FreeInstance are allowed;
 *  - the checks the variable table decides: unknown value reference, wrong type,
 *    setting an output, a fixed parameter after initialization, a non-finite value, a
 *    parameter outside its declared min/max: fmi2Error, the value is not stored;
 *  - statuses: the model's (fmi2Discard for an input outside its domain, fmi2Error for
 *    parameters that do not fit together at fmi2ExitInitializationMode), a step size
 *    <= 0 or not finite (fmi2Error), a co-simulation step over an input outside the
 *    domain (fmi2Discard, then StepFailed as the standard's state machine has it);
 *  - variadic logging: messages with status fmi2Discard, fmi2Error, fmi2Fatal always
 *    reach the logger (a master that does not log still gets them); others only with
 *    loggingOn; fmi2SetDebugLogging with categories lets only those through;
 *  - FMU states: the layer's state (mode, time, last successful time) and the model's
 *    bytes, restored together by fmi2SetFMUstate; fmi2Reset restores the start.
 *
 * Model exchange: the model's N_CONTINUOUS_STATES continuous states and their
 * derivatives, N_EVENT_INDICATORS event indicators, time events from
 * fmi2NewDiscreteStates; in event and continuous-time mode the outputs are evaluated
 * EVALUATE_ACTIVE (the model's discrete state as it stands), elsewhere EVALUATE_FOLLOW;
 * fmi2CompletedIntegratorStep asks for an event when the model says one is due
 * (model_step_completed).  Co-simulation: fmi2DoStep is cosim_step (cosim.h), which
 * integrates the continuous states, if any, with the tolerance of fmi2SetupExperiment.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cosim.h"
#include "fmi2Functions.h"
#include "fmi_common.h"
#include "model.h"

/* ------------------------------------------------------------------ states */

typedef enum {
    S_INSTANTIATED = 1 << 0,
    S_INITIALIZATION = 1 << 1,
    S_EVENT = 1 << 2,          /* ME */
    S_CONTINUOUS = 1 << 3,     /* ME */
    S_STEP_COMPLETE = 1 << 4,  /* CS */
    S_STEP_FAILED = 1 << 5,    /* CS */
    S_TERMINATED = 1 << 6,
    S_ERROR = 1 << 7           /* after fmi2Error (FMI 2.0, sections 3.2.3, 4.2.4) */
} LayerState;

/* Flags of `allowed` beyond the states: a function of one interface only. */
#define ME_ONLY (1 << 16)
#define CS_ONLY (1 << 17)

static const char *state_name(int s)
{
    switch (s) {
    case S_INSTANTIATED: return "Instantiated";
    case S_INITIALIZATION: return "InitializationMode";
    case S_EVENT: return "EventMode";
    case S_CONTINUOUS: return "ContinuousTimeMode";
    case S_STEP_COMPLETE: return "StepComplete";
    case S_STEP_FAILED: return "StepFailed";
    case S_TERMINATED: return "Terminated";
    case S_ERROR: return "Error";
    default: return "?";
    }
}

#define ANY_STATE (S_INSTANTIATED | S_INITIALIZATION | S_EVENT | S_CONTINUOUS | S_STEP_COMPLETE | S_STEP_FAILED \
                   | S_TERMINATED | S_ERROR)
/* getters and directional derivatives: FMI 2.0 allows them in the error state too */
#define READABLE (S_INITIALIZATION | S_EVENT | S_CONTINUOUS | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)
#define SET_REAL (S_INSTANTIATED | S_INITIALIZATION | S_EVENT | S_CONTINUOUS | S_STEP_COMPLETE)
#define SET_OTHER (S_INSTANTIATED | S_INITIALIZATION | S_EVENT | S_STEP_COMPLETE)
#define BEFORE_INIT_END (S_INSTANTIATED | S_INITIALIZATION)
#define CS_STATUS (S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | CS_ONLY)
/* the model-exchange getters of states, derivatives, nominals, event indicators */
#define ME_READABLE (S_INITIALIZATION | S_EVENT | S_CONTINUOUS | S_TERMINATED | S_ERROR | ME_ONLY)

typedef struct {
    fmi2Type type;
    int state;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on, filter; /* filter: only the categories in `categories` */
    unsigned categories;
    const char *fn;         /* the FMI function being served (message prefix) */
    Model *model;
    ModelLog log;
    double time, start_time, last_successful_time;
    double tolerance;       /* fmi2SetupExperiment's, or 0: the solver's default */
    int step_discarded;     /* CS: fmi2Terminated status */
    CoSim cs;               /* CS: the solver */
} Instance;

#define LAYER_MAGIC 0x544b4632u /* "TKF2" */

typedef struct {
    FmiStateTag tag; /* magic LAYER_MAGIC */
    int32_t type, state, step_discarded, reserved;
    double time, start_time, last_successful_time, tolerance;
    CoSim cs;
} SavedLayer;

/* ------------------------------------------------------------------ logging */

static void vlog(Instance *c, Status status, const char *category, const char *format, va_list ap)
{
    char msg[1024], esc[2100];
    size_t i, n = 0;
    int cat = fmi_message_category(category, status), pre;
    if (!c->logger)
        return;
    if (c->filter ? !(c->categories & ((1u << cat) | (1u << CAT_ALL))) : !(c->logging_on || status >= STATUS_DISCARD))
        return;
    pre = snprintf(msg, sizeof msg, "%s: ", c->fn ? c->fn : MODEL_NAME);
    if (pre < 0 || (size_t)pre >= sizeof msg)
        pre = 0;
    vsnprintf(msg + pre, sizeof msg - (size_t)pre, format, ap);
    for (i = 0; msg[i] && n + 2 < sizeof esc; i++) { /* the logger reads the message as a format */
        if (msg[i] == '%')
            esc[n++] = '%';
        esc[n++] = msg[i];
    }
    esc[n] = '\0';
    c->logger(c->env, c->name, (fmi2Status)status, fmi_categories[cat], esc);
}

static void log_message(Instance *c, Status status, const char *category, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    vlog(c, status, category, format, ap);
    va_end(ap);
}

/* The model's logger (ModelLog): env is the instance. */
static void model_logger(void *env, Status status, const char *category, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    vlog((Instance *)env, status, category, format, ap);
    va_end(ap);
}

/* Enter an FMI function: NULL instance -> 0; a function of the other interface, or a
 * state outside `allowed` -> 0 and the message. */
static int enter(Instance *c, const char *fn, int allowed)
{
    int me = c && c->type == fmi2ModelExchange;
    if (!c)
        return 0;
    c->fn = fn;
    if ((allowed & ME_ONLY && !me) || (allowed & CS_ONLY && me)) {
        log_message(c, STATUS_ERROR, NULL, "illegal call sequence: a %s function, and this instance is for %s",
                    me ? "co-simulation" : "model-exchange", me ? "model exchange" : "co-simulation");
        return 0;
    }
    if (!(c->state & allowed)) {
        log_message(c, STATUS_ERROR, NULL, "illegal call sequence: not allowed in %s", state_name(c->state));
        return 0;
    }
    return 1;
}

/* fmi2Error: the instance enters FMI 2.0's error state, where only getters, the FMU
 * state functions, fmi2SetDebugLogging, fmi2Reset and fmi2FreeInstance remain. */
static fmi2Status failed(Instance *c)
{
    if (c)
        c->state = S_ERROR;
    return fmi2Error;
}

/* The status of a model call: fmi2Error (or fmi2Fatal) enters the error state. */
static fmi2Status settled(Instance *c, Status s)
{
    return s >= STATUS_ERROR ? (failed(c), (fmi2Status)s) : (fmi2Status)s;
}

static int null_argument(Instance *c, const char *what, const void *p, size_t n)
{
    if (n > 0 && !p) {
        log_message(c, STATUS_ERROR, NULL, "argument %s is NULL", what);
        return 1;
    }
    return 0;
}

static Evaluation evaluation(const Instance *c)
{
    /* model exchange: the model's discrete state, in event mode too (after
     * fmi2NewDiscreteStates the outputs are the new state's) */
    return c->state & (S_EVENT | S_CONTINUOUS) ? EVALUATE_ACTIVE : EVALUATE_FOLLOW;
}

/* ------------------------------------------------------------------ life cycle */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Instance *c;
    const char *name = instanceName ? instanceName : "";
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions ? functions->componentEnvironment : NULL;
    (void)fmuResourceLocation; /* everything is compiled in */
    (void)visible;
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        if (logger)
            logger(env, name, fmi2Error, "logStatusError", "fmi2Instantiate: fmuType %d is neither "
                   "fmi2ModelExchange nor fmi2CoSimulation", (int)fmuType);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, model_instantiation_token) != 0) {
        if (logger)
            logger(env, name, fmi2Error, "logStatusError", "fmi2Instantiate: the GUID does not match this "
                   MODEL_NAME " binary's");
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->name = (char *)malloc(strlen(name) + 1);
    c->model = fmi_model_new();
    if (!c->name || !c->model) {
        free(c->name);
        free(c->model);
        free(c);
        return NULL;
    }
    strcpy(c->name, name);
    c->type = fmuType;
    c->state = S_INSTANTIATED;
    c->logger = logger;
    c->env = env;
    c->logging_on = loggingOn == fmi2True;
    c->log.log = model_logger;
    c->log.env = c;
    cosim_init(&c->cs, 0.0);
    return c;
}

void fmi2FreeInstance(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!c)
        return;
    free(c->model);
    free(c->name);
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *c = (Instance *)comp;
    size_t i;
    if (!enter(c, "fmi2SetDebugLogging", ANY_STATE) || null_argument(c, "categories", categories, nCategories))
        return failed(c);
    for (i = 0; i < nCategories; i++)
        if (fmi_category_index(categories[i]) < 0) {
            log_message(c, STATUS_ERROR, NULL, "unknown log category \"%s\"", categories[i] ? categories[i] : "NULL");
            return failed(c);
        }
    c->logging_on = loggingOn == fmi2True;
    c->filter = nCategories > 0;
    c->categories = 0;
    for (i = 0; i < nCategories; i++)
        c->categories |= 1u << fmi_category_index(categories[i]);
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *c = (Instance *)comp;
    char a[32];
    (void)stopTimeDefined;
    (void)stopTime;
    if (!enter(c, "fmi2SetupExperiment", S_INSTANTIATED))
        return failed(c);
    if (!isfinite(startTime)) {
        log_message(c, STATUS_ERROR, NULL, "startTime = %s s is not finite", model_repr(startTime, a));
        return failed(c);
    }
    if (toleranceDefined && !(isfinite(tolerance) && tolerance > 0.0)) {
        log_message(c, STATUS_ERROR, NULL, "tolerance = %s is not a finite number > 0", model_repr(tolerance, a));
        return failed(c);
    }
    c->tolerance = toleranceDefined ? tolerance : 0.0;
    c->time = c->start_time = c->last_successful_time = startTime;
    model_set_time(c->model, startTime);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!enter(c, "fmi2EnterInitializationMode", S_INSTANTIATED))
        return failed(c);
    c->state = S_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!enter(c, "fmi2ExitInitializationMode", S_INITIALIZATION))
        return failed(c);
    if (model_configure(c->model, &c->log) != STATUS_OK)
        return failed(c); /* stays in initialization mode: the parameters can be corrected */
    if (c->type == fmi2CoSimulation) {
        cosim_init(&c->cs, c->tolerance);
        if (cosim_start(&c->cs, c->model, c->time, &c->log) != STATUS_OK)
            return failed(c);
    }
    c->state = c->type == fmi2ModelExchange ? S_EVENT : S_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!enter(c, "fmi2Terminate", S_EVENT | S_CONTINUOUS | S_STEP_COMPLETE | S_STEP_FAILED))
        return failed(c);
    c->state = S_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!enter(c, "fmi2Reset", ANY_STATE))
        return failed(c);
    model_reset(c->model);
    c->state = S_INSTANTIATED;
    c->time = c->start_time = c->last_successful_time = c->tolerance = 0.0;
    c->step_discarded = 0;
    cosim_init(&c->cs, 0.0);
    return fmi2OK;
}

/* ------------------------------------------------------------------ get and set */

/* The table's checks of one value reference for a setter of `type`; 1 if it may be set. */
static int settable(Instance *c, fmi2ValueReference vr, VariableType type, const char *type_name)
{
    return fmi_settable(vr, type, type_name, !(c->state & BEFORE_INIT_END), c->state == S_CONTINUOUS,
                        state_name(c->state), &c->log);
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Instance *c = (Instance *)comp;
    size_t i;
    if (!enter(c, "fmi2SetReal", SET_REAL) || null_argument(c, "vr", vr, nvr) || null_argument(c, "value", value, nvr))
        return failed(c);
    for (i = 0; i < nvr; i++) {
        if (!settable(c, vr[i], TYPE_REAL, " Real") || !fmi_real_value(vr[i], value[i], &c->log))
            return failed(c);
        if (model_set_real(c->model, vr[i], value[i], &c->log) != STATUS_OK)
            return failed(c);
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    Instance *c = (Instance *)comp;
    size_t i;
    if (!enter(c, "fmi2SetInteger", SET_OTHER) || null_argument(c, "vr", vr, nvr)
        || null_argument(c, "value", value, nvr))
        return failed(c);
    for (i = 0; i < nvr; i++) {
        if (!settable(c, vr[i], TYPE_INTEGER, "n Integer") || !fmi_integer_value(vr[i], value[i], &c->log))
            return failed(c);
        if (model_set_integer(c->model, vr[i], value[i], &c->log) != STATUS_OK)
            return failed(c);
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Instance *c = (Instance *)comp;
    size_t i;
    Status worst = STATUS_OK;
    Evaluation how;
    if (!enter(c, "fmi2GetReal", READABLE) || null_argument(c, "vr", vr, nvr) || null_argument(c, "value", value, nvr))
        return failed(c);
    how = evaluation(c);
    for (i = 0; i < nvr; i++) {
        Status s;
        if (!fmi_readable(vr[i], TYPE_REAL, " Real", &c->log))
            return failed(c);
        s = model_get_real(c->model, vr[i], how, &value[i], &c->log);
        if (s >= STATUS_ERROR)
            return settled(c, s);
        if (s > worst)
            worst = s;
    }
    return settled(c, worst);
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    Instance *c = (Instance *)comp;
    size_t i;
    if (!enter(c, "fmi2GetInteger", READABLE) || null_argument(c, "vr", vr, nvr)
        || null_argument(c, "value", value, nvr))
        return failed(c);
    for (i = 0; i < nvr; i++) {
        int v;
        if (!fmi_readable(vr[i], TYPE_INTEGER, "n Integer", &c->log) || model_get_integer(c->model, vr[i], &v, &c->log) != STATUS_OK)
            return failed(c);
        value[i] = v;
    }
    return fmi2OK;
}

/* Boolean and String: this layer's models have none; any value reference is unknown. */
static fmi2Status no_variables(Instance *c, const char *fn, int allowed, const fmi2ValueReference vr[], size_t nvr,
                               const char *type_name)
{
    if (!enter(c, fn, allowed) || null_argument(c, "vr", vr, nvr))
        return failed(c);
    return fmi_no_variables(type_name, nvr, nvr ? vr[0] : 0, &c->log) ? fmi2OK : failed(c);
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    (void)value;
    return no_variables((Instance *)comp, "fmi2SetBoolean", SET_OTHER, vr, nvr, "Boolean");
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    (void)value;
    return no_variables((Instance *)comp, "fmi2GetBoolean", READABLE, vr, nvr, "Boolean");
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    (void)value;
    return no_variables((Instance *)comp, "fmi2SetString", SET_OTHER, vr, nvr, "String");
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    (void)value;
    return no_variables((Instance *)comp, "fmi2GetString", READABLE, vr, nvr, "String");
}

/* ------------------------------------------------------------------ directional derivatives */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    Instance *c = (Instance *)comp;
    size_t i, j;
    Status worst = STATUS_OK;
    Evaluation how;
    if (!enter(c, "fmi2GetDirectionalDerivative", READABLE) || null_argument(c, "vUnknown_ref", vUnknown_ref, nUnknown)
        || null_argument(c, "dvUnknown", dvUnknown, nUnknown) || null_argument(c, "vKnown_ref", vKnown_ref, nKnown)
        || null_argument(c, "dvKnown", dvKnown, nKnown))
        return failed(c);
    how = evaluation(c);
    for (i = 0; i < nUnknown; i++) {
        double sum = 0.0;
        for (j = 0; j < nKnown; j++) {
            double d;
            Status s = model_partial_derivative(c->model, vUnknown_ref[i], vKnown_ref[j], how, &d, &c->log);
            if (s >= STATUS_ERROR)
                return settled(c, s);
            if (s > worst)
                worst = s;
            if (dvKnown[j] != 0.0)
                sum += d * dvKnown[j];
        }
        dvUnknown[i] = sum;
    }
    return settled(c, worst);
}

/* ------------------------------------------------------------------ model exchange */

fmi2Status fmi2EnterEventMode(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!enter(c, "fmi2EnterEventMode", S_EVENT | S_CONTINUOUS | ME_ONLY))
        return failed(c);
    c->state = S_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info)
{
    Instance *c = (Instance *)comp;
    ModelEvent ev;
    Status st;
    if (!enter(c, "fmi2NewDiscreteStates", S_EVENT | ME_ONLY) || null_argument(c, "fmi2EventInfo", info, 1))
        return failed(c);
    memset(&ev, 0, sizeof ev);
    st = model_update_discrete_states(c->model, &ev, &c->log);
    if (st >= STATUS_ERROR)
        return settled(c, st);
    info->newDiscreteStatesNeeded = ev.again ? fmi2True : fmi2False;
    info->terminateSimulation = ev.terminate ? fmi2True : fmi2False;
    info->nominalsOfContinuousStatesChanged = ev.nominals_changed ? fmi2True : fmi2False;
    info->valuesOfContinuousStatesChanged = ev.states_changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = ev.next_time_defined ? fmi2True : fmi2False;
    info->nextEventTime = ev.next_time_defined ? ev.next_time : 0.0;
    return settled(c, st);
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!enter(c, "fmi2EnterContinuousTimeMode", S_EVENT | ME_ONLY))
        return failed(c);
    model_step_completed(c->model); /* the first accepted point */
    c->state = S_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    Instance *c = (Instance *)comp;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!enter(c, "fmi2CompletedIntegratorStep", S_CONTINUOUS | ME_ONLY) || null_argument(c, "enterEventMode", enterEventMode, 1)
        || null_argument(c, "terminateSimulation", terminateSimulation, 1))
        return failed(c);
    *enterEventMode = model_step_completed(c->model) ? fmi2True : fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time)
{
    Instance *c = (Instance *)comp;
    char a[32];
    if (!enter(c, "fmi2SetTime", S_EVENT | S_CONTINUOUS | ME_ONLY))
        return failed(c);
    if (!isfinite(time)) {
        log_message(c, STATUS_ERROR, NULL, "time = %s s is not finite", model_repr(time, a));
        return failed(c);
    }
    c->time = time;
    model_set_time(c->model, time);
    return fmi2OK;
}

/* Enter a function on an array of the model's continuous states (what = "continuous
 * states", count = "nx") or event indicators: the count checked, the array not NULL and,
 * if `configure`, the model configured. */
static int array_call(Instance *c, const char *fn, int allowed, const void *p, size_t n, size_t expected,
                      const char *what, const char *count, int configure)
{
    if (!enter(c, fn, allowed) || null_argument(c, what, p, n))
        return 0;
    if (n != expected) {
        log_message(c, STATUS_ERROR, NULL, "%s = %u, but " MODEL_NAME " has %u %s", count, (unsigned)n,
                    (unsigned)expected, what);
        return 0;
    }
    if (configure && n > 0 && !model_configured(c->model) && model_configure(c->model, &c->log) != STATUS_OK)
        return 0;
    return 1;
}

#define STATES_CALL(fn, allowed, p, n, configure) \
    array_call(c, fn, allowed, p, n, N_CONTINUOUS_STATES, "continuous states", "nx", configure)

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx)
{
    Instance *c = (Instance *)comp;
    if (!STATES_CALL("fmi2SetContinuousStates", S_CONTINUOUS | ME_ONLY, x, nx, 1))
        return failed(c);
#if N_CONTINUOUS_STATES > 0
    if (!fmi_finite_states(x, nx, &c->log))
        return failed(c);
    return settled(c, model_set_states(c->model, x, &c->log));
#else
    return fmi2OK;
#endif
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx)
{
    Instance *c = (Instance *)comp;
    if (!STATES_CALL("fmi2GetContinuousStates", ME_READABLE, x, nx, 1))
        return failed(c);
#if N_CONTINUOUS_STATES > 0
    model_get_states(c->model, x);
#endif
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real derivatives[], size_t nx)
{
    Instance *c = (Instance *)comp;
    if (!STATES_CALL("fmi2GetDerivatives", (ME_READABLE & ~S_INITIALIZATION), derivatives, nx, 1))
        return failed(c);
#if N_CONTINUOUS_STATES > 0
    return settled(c, model_get_derivatives(c->model, derivatives, &c->log));
#else
    return fmi2OK;
#endif
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x_nominal[], size_t nx)
{
    Instance *c = (Instance *)comp;
    if (!STATES_CALL("fmi2GetNominalsOfContinuousStates",
                     ((ME_READABLE & ~S_INITIALIZATION) | S_INSTANTIATED), x_nominal, nx, 0))
        return failed(c);
#if N_CONTINUOUS_STATES > 0
    model_get_nominals(c->model, x_nominal);
#endif
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real eventIndicators[], size_t ni)
{
    Instance *c = (Instance *)comp;
    if (!array_call(c, "fmi2GetEventIndicators", ME_READABLE, eventIndicators, ni, N_EVENT_INDICATORS,
                    "event indicators", "ni", 1))
        return failed(c);
#if N_EVENT_INDICATORS > 0
    return settled(c, model_event_indicators(c->model, eventIndicators, &c->log));
#else
    return fmi2OK;
#endif
}

/* ------------------------------------------------------------------ co-simulation */

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint)
{
    Instance *c = (Instance *)comp;
    char a[32], b[32];
    double next, reached;
    Status s;
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    if (!enter(c, "fmi2DoStep", S_STEP_COMPLETE | CS_ONLY))
        return failed(c);
    next = currentCommunicationPoint + communicationStepSize;
    if (!(isfinite(communicationStepSize) && communicationStepSize > 0.0) || !isfinite(currentCommunicationPoint)
        || !(next > currentCommunicationPoint)) {
        log_message(c, STATUS_ERROR, NULL, "communicationStepSize = %s s at currentCommunicationPoint = %s s: the step "
                    "must be finite and > 0 and the point finite", model_repr(communicationStepSize, a),
                    model_repr(currentCommunicationPoint, b));
        return failed(c);
    }
    s = cosim_step(&c->cs, c->model, currentCommunicationPoint, communicationStepSize, &reached, &c->log);
    if (s >= STATUS_ERROR)
        return settled(c, s);
    if (s == STATUS_DISCARD || c->cs.terminate) { /* the slave stops at fmi2LastSuccessfulTime */
        c->time = c->last_successful_time = reached;
        c->step_discarded = 1;
        c->state = S_STEP_FAILED;
        return fmi2Discard;
    }
    c->time = c->last_successful_time = next;
    c->step_discarded = 0;
    return settled(c, s);
}

static fmi2Status unsupported(Instance *c, const char *fn, int allowed, const char *why)
{
    if (enter(c, fn, allowed))
        log_message(c, STATUS_ERROR, NULL, "not supported (%s)", why);
    return failed(c);
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported((Instance *)comp, "fmi2SetRealInputDerivatives", S_INSTANTIATED | S_INITIALIZATION
                       | S_STEP_COMPLETE | CS_ONLY, "canInterpolateInputs=\"false\"");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported((Instance *)comp, "fmi2GetRealOutputDerivatives", CS_STATUS | S_ERROR,
                       "maxOutputDerivativeOrder=\"0\"");
}

fmi2Status fmi2CancelStep(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    enter(c, "fmi2CancelStep", CS_ONLY); /* fmi2DoStep never returns fmi2Pending: never a step in progress */
    return failed(c);
}

static fmi2Status status_not_available(Instance *c, const char *fn, fmi2StatusKind s, const void *value)
{
    if (!enter(c, fn, CS_STATUS) || null_argument(c, "value", value, 1))
        return failed(c);
    log_message(c, STATUS_DISCARD, NULL, "status kind %d is not available", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value)
{
    return status_not_available((Instance *)comp, "fmi2GetStatus", s, value);
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *c = (Instance *)comp;
    if (s != fmi2LastSuccessfulTime)
        return status_not_available(c, "fmi2GetRealStatus", s, value);
    if (!enter(c, "fmi2GetRealStatus", CS_STATUS) || null_argument(c, "value", value, 1))
        return failed(c);
    *value = c->last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value)
{
    return status_not_available((Instance *)comp, "fmi2GetIntegerStatus", s, value);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *c = (Instance *)comp;
    if (s != fmi2Terminated)
        return status_not_available(c, "fmi2GetBooleanStatus", s, value);
    if (!enter(c, "fmi2GetBooleanStatus", CS_STATUS) || null_argument(c, "value", value, 1))
        return failed(c);
    *value = c->step_discarded ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value)
{
    return status_not_available((Instance *)comp, "fmi2GetStringStatus", s, value);
}

/* ------------------------------------------------------------------ FMU states */

static size_t blob_size(void)
{
    return fmi_state_size(sizeof(SavedLayer));
}

/* Restore a blob (checked); STATUS_ERROR and nothing changed if it is not one of ours. */
static Status restore(Instance *c, const unsigned char *blob)
{
    SavedLayer h;
    int me = c->type == fmi2ModelExchange;
    int states = S_INSTANTIATED | S_INITIALIZATION | S_TERMINATED | S_ERROR
               | (me ? S_EVENT | S_CONTINUOUS : S_STEP_COMPLETE | S_STEP_FAILED);
    memcpy(&h, blob, sizeof h);
    if (h.tag.magic != LAYER_MAGIC || h.tag.size != blob_size() || h.type != (int32_t)c->type || !(h.state & states)
        || (h.state & (h.state - 1)) != 0 || !isfinite(h.time) || !isfinite(h.start_time)
        || !isfinite(h.last_successful_time) || (h.step_discarded != 0 && h.step_discarded != 1)
        || !(isfinite(h.tolerance) && h.tolerance >= 0.0) || !cosim_valid(&h.cs)) {
        log_message(c, STATUS_ERROR, NULL, "not an FMU state of this " MODEL_NAME " %s instance; state unchanged",
                    me ? "model-exchange" : "co-simulation");
        return STATUS_ERROR;
    }
    if (model_state_restore(c->model, blob + sizeof h, &c->log) != STATUS_OK)
        return STATUS_ERROR;
    c->state = h.state;
    c->step_discarded = h.step_discarded;
    c->time = h.time;
    c->start_time = h.start_time;
    c->last_successful_time = h.last_successful_time;
    c->tolerance = h.tolerance;
    c->cs = h.cs;
    model_set_time(c->model, c->time);
    return STATUS_OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    Instance *c = (Instance *)comp;
    SavedLayer h;
    if (!enter(c, "fmi2GetFMUstate", ANY_STATE) || null_argument(c, "FMUstate", FMUstate, 1))
        return failed(c);
    memset(&h, 0, sizeof h);
    h.type = (int32_t)c->type;
    h.state = c->state;
    h.step_discarded = c->step_discarded;
    h.time = c->time;
    h.start_time = c->start_time;
    h.last_successful_time = c->last_successful_time;
    h.tolerance = c->tolerance;
    h.cs = c->cs;
    return fmi_state_save(FMUstate, LAYER_MAGIC, &h, sizeof h, c->model, &c->log) ? fmi2OK : failed(c);
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate)
{
    Instance *c = (Instance *)comp;
    if (!enter(c, "fmi2SetFMUstate", ANY_STATE) || null_argument(c, "FMUstate", FMUstate, 1))
        return failed(c);
    return restore(c, (const unsigned char *)FMUstate) == STATUS_OK ? fmi2OK : failed(c);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    Instance *c = (Instance *)comp;
    if (!enter(c, "fmi2FreeFMUstate", ANY_STATE) || null_argument(c, "FMUstate", FMUstate, 1))
        return failed(c);
    free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size)
{
    Instance *c = (Instance *)comp;
    if (!enter(c, "fmi2SerializedFMUstateSize", ANY_STATE) || null_argument(c, "FMUstate", FMUstate, 1)
        || null_argument(c, "size", size, 1))
        return failed(c);
    *size = blob_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    Instance *c = (Instance *)comp;
    if (!enter(c, "fmi2SerializeFMUstate", ANY_STATE) || null_argument(c, "FMUstate", FMUstate, 1)
        || null_argument(c, "serializedState", serializedState, 1))
        return failed(c);
    if (size < blob_size()) {
        log_message(c, STATUS_ERROR, NULL, "size = %u is below fmi2SerializedFMUstateSize's %u", (unsigned)size,
                    (unsigned)blob_size());
        return failed(c);
    }
    memcpy(serializedState, FMUstate, blob_size());
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    Instance *c = (Instance *)comp;
    if (!enter(c, "fmi2DeSerializeFMUstate", ANY_STATE) || null_argument(c, "serializedState", serializedState, 1)
        || null_argument(c, "FMUstate", FMUstate, 1))
        return failed(c);
    return fmi_state_tagged(serializedState, size, LAYER_MAGIC, sizeof(SavedLayer), &c->log)
        && fmi_state_copy(FMUstate, serializedState, size, &c->log) ? fmi2OK : failed(c);
}
