/* fmu_joint.c: the MuJoCo engine plugin "tubefold.fmu_joint": an FMI 2.0 FMU as the
 * law of a hinge (or slide) joint, a passive force evaluated inside MuJoCo's step.
 *
 * One plugin instance per joint (a fold), one FMU instance per plugin instance and
 * mjData.  The FMU maps the angle phi = angle_scale * q (q the joint's qpos) to a
 * moment M; the plugin adds -moment_scale * M to the joint's qfrc_passive.  The FMU
 * (an .fmu, unpacked once per process and shared, or an unpacked directory) is read
 * through its modelDescription.xml: the value references of the input, the output and
 * the parameters come from the names.
 *
 * Model exchange (where offered, without continuous states): at every force evaluation
 * (each stage of MuJoCo's integrator) fmi2SetTime(t), fmi2SetReal(phi), the event
 * indicators, fmi2GetReal(M).  MuJoCo does not locate events.  events="stages" (the
 * default): where an indicator has changed sign since the last evaluation, the plugin
 * enters event mode at that evaluation, lets the FMU update its discrete states (the
 * law's branch) and reads M on the branch entered; so M is the law at phi, and a jump
 * of the law is seen by the integrator within the step it falls in
 * (docs/theory.md §14: first order at each such step).  events="steps": the branch changes only at an
 * evaluation at the time of the last accepted point (the step's start, or mj_forward
 * between steps); an integrator's later stages see the active branch continued, a
 * smooth law: what a master that cuts MuJoCo's step at the law's breakpoints needs.
 * After each step (the plugin's advance) the FMU is read at the accepted point and
 * fmi2CompletedIntegratorStep called; time events are handled there too.
 * Co-simulation: the FMU steps once per MuJoCo step, from t_n to t_n+1 with the angle
 * at t_n+1, and its M is held through the next step (first order).
 *
 * The plugin's state (d->plugin_state, 4 numbers per instance): the pressure [Pa] the
 * master sets (NaN: none; handed to the FMU's pressure input, or scaling M where asked,
 * docs/theory.md §14), the work the law has done on the joint since the reset [J] (by
 * the trapezoidal rule over each step from its first evaluation; CS: the held M), and
 * the angle and moment at the last accepted point (for that work).
 *
 * Failures (a missing or bad FMU, a wrong GUID, a status of fmi2Discard or fmi2Error,
 * a NaN) are MuJoCo errors (mju_error) that name the plugin instance, its joint and the
 * FMU, with the FMU's last logged message; the instance then stays failed until
 * mj_resetData.  Plain C99 + POSIX; built by tubefold.deploy.engines.mujoco.build.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "fmu_library.h"

#define PLUGIN_NAME "tubefold.fmu_joint"
#define MAX_EVENT_ITERATIONS 100

/* plugin_state, per instance */
enum { STATE_PRESSURE, STATE_WORK, STATE_ANGLE, STATE_MOMENT, N_STATE };

static const char *const ATTRIBUTES[] = {
    "fmu", "joint", "interface", "input", "output", "angle_scale", "moment_scale", "p", "R0", "L",
    "partition", "phi_reg", "parameters", "pressure_input", "pressure_scaling", "guid", "limit_tolerance", "events"};
#define N_ATTRIBUTES ((int)(sizeof ATTRIBUTES / sizeof ATTRIBUTES[0]))
/* attributes that are FMU parameters of the same name */
static const char *const NAMED_PARAMETERS[] = {"p", "R0", "L", "partition", "phi_reg"};

typedef struct {
    const FmuVariable *variable;
    double real;
    int integer;
} Parameter;

typedef struct {
    FmuLibrary *lib;
    fmi2Component c;
    fmi2CallbackFunctions callbacks;
    char name[128];          /* the plugin instance's name */
    char label[640];         /* "tubefold.fmu_joint 'fold1' (joint 'f1', FMU ...)" */
    int qadr, dadr;
    double angle_scale, moment_scale;
    double limit_tolerance;  /* angles this far beyond the input's declared min/max are held there */
    const FmuVariable *input, *output, *pressure;  /* pressure: the FMU's pressure input, or NULL */
    int pressure_linear;     /* scale M by p / p_param */
    int events_at_steps;     /* ME: branches switch only at accepted points (events="steps") */
    double p_attribute;      /* the attribute p [Pa]; NaN if not given */
    Parameter *parameters;
    int n_parameters;
    int nz;
    double *z;
    unsigned char *signs;

    int initialized;         /* through initialization at least once: fmi2Reset before the next start */
    int pristine;            /* started, not yet used: the first use elsewhere starts it again there */
    int needs_restart;
    int failed;
    double t_start, phi_start;
    double t_fmu;            /* ME: the time last set; CS: the FMU's current time */
    double t_accepted;       /* the last accepted point (the start, or the end of a step) */
    int has_next_event;
    double next_event_time;
    double p_sent;           /* the pressure input's value in the FMU */
    int cached, cache_switched; /* the cache holds M; on the branch of its phi (indicators checked) */
    double t_cache, phi_cache, p_cache, m_cache;  /* the FMU's M at the last evaluation */
    double m_held;           /* CS: the output held through the step */
    fmi2Status last_status;  /* the last call's (check) */
    char message[512];       /* the FMU's last logged message (warning or worse) */
    char error[2048];
} Fold;

static int same(double a, double b) { return a == b || (isnan(a) && isnan(b)); }

/* The shortest text that reads back as x (Python's repr of a float), for messages: a
 * ring of buffers per thread, so that a message may hold several. */
static const char *repr(double x)
{
    static __thread char ring[8][32];
    static __thread unsigned next;
    char *buf = ring[next++ % 8];
    int digits;
    if (!isfinite(x)) {
        snprintf(buf, 32, "%s", isnan(x) ? "nan" : (x > 0 ? "inf" : "-inf"));
        return buf;
    }
    for (digits = 1; digits < 17; digits++) {
        snprintf(buf, 32, "%.*g", digits, x);
        if (strtod(buf, NULL) == x)
            break;
    }
    if (digits == 17)
        snprintf(buf, 32, "%.17g", x);
    if (!strpbrk(buf, ".eni"))
        strcat(buf, ".0");
    return buf;
}

static const char *status_name(fmi2Status s)
{
    switch (s) {
    case fmi2OK: return "fmi2OK";
    case fmi2Warning: return "fmi2Warning";
    case fmi2Discard: return "fmi2Discard";
    case fmi2Error: return "fmi2Error";
    case fmi2Fatal: return "fmi2Fatal";
    case fmi2Pending: return "fmi2Pending";
    default: return "an unknown status";
    }
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    Fold *f = (Fold *)env;
    va_list ap;
    (void)instance;
    (void)category;
    if (!f || status == fmi2OK || !message)
        return;
    va_start(ap, message);
    vsnprintf(f->message, sizeof f->message, message, ap);
    va_end(ap);
}

/* Record a failure (the instance stays failed until a reset); returns -1. */
static int fail(Fold *f, const char *format, ...)
{
    char what[768];
    va_list ap;
    va_start(ap, format);
    vsnprintf(what, sizeof what, format, ap);
    va_end(ap);
    if (f->message[0])
        snprintf(f->error, sizeof f->error, "%s: %s (the FMU says: %s)", f->label, what, f->message);
    else
        snprintf(f->error, sizeof f->error, "%s: %s", f->label, what);
    f->failed = 1;
    return -1;
}

/* A call's status: 0 for fmi2OK and fmi2Warning, -1 (a failure naming the call) otherwise.
 * A macro, so that the message's arguments are evaluated only on a failure (the status,
 * the call, once: kept in the fold). */
#define check(F, STATUS, ...)                                                                     \
    ((F)->last_status = (STATUS), ok_status((F)->last_status) ? 0 : check_failed((F), (F)->last_status, __VA_ARGS__))

static int ok_status(fmi2Status s) { return s == fmi2OK || s == fmi2Warning; }

static int check_failed(Fold *f, fmi2Status s, const char *format, ...)
{
    char call[256];
    va_list ap;
    va_start(ap, format);
    vsnprintf(call, sizeof call, format, ap);
    va_end(ap);
    return fail(f, "%s returned %s", call, status_name(s));
}

/* ------------------------------------------------------------------ the FMU */

static int set_parameters(Fold *f)
{
    FmuLibrary *L = f->lib;
    int i;
    for (i = 0; i < f->n_parameters; i++) {
        const Parameter *p = &f->parameters[i];
        fmi2ValueReference vr = p->variable->value_reference;
        fmi2Status s;
        if (p->variable->type == FMU_REAL)
            s = L->set_real(f->c, &vr, 1, &p->real);
        else if (p->variable->type == FMU_BOOLEAN) {
            fmi2Boolean b = p->integer ? fmi2True : fmi2False;
            s = L->set_boolean(f->c, &vr, 1, &b);
        } else {
            fmi2Integer k = p->integer;
            s = L->set_integer(f->c, &vr, 1, &k);
        }
        if (p->variable->type == FMU_REAL ? check(f, s, "fmi2SetReal(%s = %s)", p->variable->name, repr(p->real))
                                          : check(f, s, "fmi2Set%s(%s = %d)", fmu_type_name(p->variable->type),
                                                  p->variable->name, p->integer))
            return -1;
    }
    return 0;
}

static int send_pressure(Fold *f, double p)
{
    fmi2ValueReference vr;
    if (!f->pressure || isnan(p) || same(p, f->p_sent))
        return 0;
    vr = f->pressure->value_reference;
    if (check(f, f->lib->set_real(f->c, &vr, 1, &p), "fmi2SetReal(%s = %s)", f->pressure->name, repr(p)))
        return -1;
    f->p_sent = p;
    return 0;
}

static int read_moment(Fold *f, double *m, double t, double phi)
{
    fmi2ValueReference vr = f->output->value_reference;
    if (check(f, f->lib->get_real(f->c, &vr, 1, m), "fmi2GetReal(%s) at %s = %s, t = %s s", f->output->name,
              f->input->name, repr(phi), repr(t)))
        return -1;
    if (!isfinite(*m))
        return fail(f, "%s = %s at %s = %s, t = %s s (not finite)", f->output->name, repr(*m), f->input->name,
                    repr(phi), repr(t));
    return 0;
}

static int read_signs(Fold *f, unsigned char *signs, double t)
{
    int i;
    if (!f->nz)
        return 0;
    if (check(f, f->lib->get_event_indicators(f->c, f->z, (size_t)f->nz), "fmi2GetEventIndicators at t = %s s",
              repr(t)))
        return -1;
    for (i = 0; i < f->nz; i++) {
        if (isnan(f->z[i]))
            return fail(f, "event indicator %d is NaN at t = %s s", i + 1, repr(t));
        signs[i] = f->z[i] > 0.0;
    }
    return 0;
}

/* Event mode (entered unless already in it) until no new discrete states are needed,
 * then continuous-time mode; the indicators' signs stored. */
static int event_iteration(Fold *f, int enter, double t)
{
    FmuLibrary *L = f->lib;
    fmi2EventInfo info;
    int k;
    if (enter && check(f, L->enter_event_mode(f->c), "fmi2EnterEventMode at t = %s s", repr(t)))
        return -1;
    for (k = 0;; k++) {
        memset(&info, 0, sizeof info);
        if (check(f, L->new_discrete_states(f->c, &info), "fmi2NewDiscreteStates at t = %s s", repr(t)))
            return -1;
        if (info.terminateSimulation)
            return fail(f, "the FMU asked to terminate the simulation at t = %s s", repr(t));
        if (!info.newDiscreteStatesNeeded)
            break;
        if (k == MAX_EVENT_ITERATIONS)
            return fail(f, "no end of the event iteration after %d rounds at t = %s s", MAX_EVENT_ITERATIONS, repr(t));
    }
    f->has_next_event = info.nextEventTimeDefined == fmi2True;
    f->next_event_time = info.nextEventTime;
    if (check(f, L->enter_continuous_time_mode(f->c), "fmi2EnterContinuousTimeMode at t = %s s", repr(t)))
        return -1;
    f->cached = 0;
    return read_signs(f, f->signs, t);
}

/* Initialize the FMU at time t0 with the angle phi (after fmi2Reset if it ran before). */
static int start(Fold *f, double t0, double phi, double p)
{
    FmuLibrary *L = f->lib;
    fmi2ValueReference vr = f->input->value_reference;
    double m;
    f->message[0] = '\0';
    f->cached = 0;
    if (f->initialized && check(f, L->reset(f->c), "fmi2Reset"))
        return -1;
    f->initialized = 1;
    f->p_sent = NAN;
    if (check(f, L->setup_experiment(f->c, fmi2False, 0.0, t0, fmi2False, 0.0), "fmi2SetupExperiment(t0 = %s s)",
              repr(t0))
        || set_parameters(f) || send_pressure(f, p)
        || check(f, L->enter_initialization_mode(f->c), "fmi2EnterInitializationMode")
        || check(f, L->set_real(f->c, &vr, 1, &phi), "fmi2SetReal(%s = %s) at initialization", f->input->name,
                 repr(phi))
        || check(f, L->exit_initialization_mode(f->c), "fmi2ExitInitializationMode"))
        return -1;
    if (L->model_exchange && event_iteration(f, 0, t0))
        return -1;
    if (read_moment(f, &m, t0, phi))
        return -1;
    f->m_held = m;
    f->t_cache = t0;
    f->phi_cache = phi;
    f->p_cache = p;
    f->m_cache = m;
    f->cached = 1;
    f->cache_switched = 1;
    f->t_fmu = t0;
    f->t_accepted = t0;
    f->t_start = t0;
    f->phi_start = phi;
    f->pristine = 1;
    f->needs_restart = 0;
    return 0;
}

/* Model exchange: M at (t, phi); switch: the branch follows phi (an indicator that has
 * changed sign is an event), else the active branch is continued. */
static int evaluate(Fold *f, double t, double phi, double p, int switch_branch, double *m)
{
    FmuLibrary *L = f->lib;
    fmi2ValueReference vr = f->input->value_reference;
    int i;
    switch_branch = switch_branch && f->nz;
    if (f->cached && t == f->t_cache && phi == f->phi_cache && same(p, f->p_cache)
        && (f->cache_switched || !switch_branch)) {
        *m = f->m_cache;
        return 0;
    }
    f->message[0] = '\0';
    if (t != f->t_fmu) {
        if (check(f, L->set_time(f->c, t), "fmi2SetTime(%s s)", repr(t)))
            return -1;
        f->t_fmu = t;
    }
    if (send_pressure(f, p)
        || check(f, L->set_real(f->c, &vr, 1, &phi), "fmi2SetReal(%s = %s) at t = %s s", f->input->name, repr(phi),
                 repr(t)))
        return -1;
    if (switch_branch) {
        unsigned char *now = f->signs + f->nz;
        if (read_signs(f, now, t))
            return -1;
        for (i = 0; i < f->nz; i++)
            if (now[i] != f->signs[i])
                break;
        if (i < f->nz && event_iteration(f, 1, t)) /* an indicator changed sign: the branch beyond it */
            return -1;
    }
    if (read_moment(f, m, t, phi))
        return -1;
    f->t_cache = t;
    f->phi_cache = phi;
    f->p_cache = p;
    f->m_cache = *m;
    f->cached = 1;
    f->cache_switched = switch_branch;
    return 0;
}

/* Start over where the data asks for it: after a reset, before the start, or when the
 * first evaluation is not at the start point. */
static int prepare(Fold *f, double t, double phi, double p)
{
    if (f->needs_restart || t < f->t_fmu || (f->pristine && (t != f->t_start || phi != f->phi_start))) {
        if (start(f, t, phi, p))
            return -1;
    }
    f->pristine = 0;
    return 0;
}

/* The factor the pressure state puts on M (1 where the FMU takes it as an input). */
static int pressure_factor(Fold *f, double p, double *factor)
{
    *factor = 1.0;
    if (f->pressure || isnan(p) || same(p, f->p_attribute))
        return 0;
    if (f->pressure_linear) {
        *factor = p > 0.0 ? p / f->p_attribute : 0.0;
        return 0;
    }
    return fail(f, "the pressure state is %s Pa, but the FMU has no input '%s' and its parameter p is %s Pa: "
                "rebuild the FMU with a pressure input, or set pressure_scaling=\"linear\" for a law linear in p",
                repr(p), "p", repr(f->p_attribute));
}

/* The FMU's input for the joint angle q at time t: angle_scale * q, held at the input's
 * declared min or max if it is beyond by at most limit_tolerance (the joint pressed onto
 * its stop: the stop's compliance carries the rest). */
static int law_input(Fold *f, double q, double t, double *phi)
{
    const FmuVariable *v = f->input;
    double x = f->angle_scale * q;
    if (!isfinite(x))
        return fail(f, "the joint angle is %s at t = %s s (not finite)", repr(q), repr(t));
    if (f->limit_tolerance > 0.0) {
        if (v->has_max && x > v->max) {
            if (x - v->max > f->limit_tolerance)
                return fail(f, "%s = %s at t = %s s is beyond the input's max %s by more than "
                            "limit_tolerance = %s", v->name, repr(x), repr(t), repr(v->max), repr(f->limit_tolerance));
            x = v->max;
        } else if (v->has_min && x < v->min) {
            if (v->min - x > f->limit_tolerance)
                return fail(f, "%s = %s at t = %s s is beyond the input's min %s by more than "
                            "limit_tolerance = %s", v->name, repr(x), repr(t), repr(v->min), repr(f->limit_tolerance));
            x = v->min;
        }
    }
    *phi = x;
    return 0;
}

/* M (times the pressure factor) at the data's time and angle. */
static int moment(Fold *f, const mjData *d, double p, double *m)
{
    double phi, factor;
    if (f->failed)
        return -1;
    if (law_input(f, d->qpos[f->qadr], d->time, &phi) || pressure_factor(f, p, &factor)
        || prepare(f, d->time, phi, p))
        return -1;
    if (f->lib->model_exchange) {
        if (evaluate(f, d->time, phi, p, !f->events_at_steps || d->time == f->t_accepted, m))
            return -1;
    } else {
        *m = f->m_held;
    }
    *m *= factor;
    return 0;
}

/* ------------------------------------------------------------------ the plugin's callbacks */

static Fold *fold_of(const mjData *d, int instance) { return (Fold *)d->plugin_data[instance]; }

static void compute(const mjModel *m, mjData *d, int instance, int capability_bit)
{
    Fold *f = fold_of(d, instance);
    mjtNum *s = d->plugin_state + m->plugin_stateadr[instance];
    double M;
    (void)capability_bit;
    if (moment(f, d, s[STATE_PRESSURE], &M))
        mju_error("%s", f->error);
    if (isnan(s[STATE_ANGLE]) || d->time == f->t_accepted) {
        /* at the accepted point (the step's first evaluation, or mj_forward between
         * steps): the law's work over the step starts here, from wherever the joint
         * was put between the steps */
        s[STATE_ANGLE] = d->qpos[f->qadr];
        s[STATE_MOMENT] = M;
    }
    d->qfrc_passive[f->dadr] -= f->moment_scale * M;
}

/* After a step: the FMU at the accepted point (ME: fmi2CompletedIntegratorStep, time
 * events; CS: fmi2DoStep), and the law's work over the step. */
static int accept(Fold *f, mjData *d, mjtNum *s)
{
    FmuLibrary *L = f->lib;
    double t = d->time, q = d->qpos[f->qadr], p = s[STATE_PRESSURE], phi, M, factor;
    if (f->failed)
        return -1;
    if (law_input(f, q, t, &phi) || pressure_factor(f, p, &factor) || prepare(f, t, phi, p))
        return -1;
    f->t_accepted = t;
    if (L->model_exchange) {
        fmi2Boolean enter = fmi2False, terminate = fmi2False;
        /* events="steps": M on the branch of the step just taken (the law's work over
         * it); a state event waits for the next step's first evaluation, at this time */
        int follow = !f->events_at_steps;
        if (evaluate(f, t, phi, p, follow, &M)
            || check(f, L->completed_integrator_step(f->c, fmi2True, &enter, &terminate),
                     "fmi2CompletedIntegratorStep at t = %s s", repr(t)))
            return -1;
        if (terminate)
            return fail(f, "the FMU asked to terminate the simulation at t = %s s", repr(t));
        if ((enter && follow) || (f->has_next_event && t >= f->next_event_time)) {
            if (event_iteration(f, 1, t) || evaluate(f, t, phi, p, follow, &M))
                return -1;
        }
    } else if (t > f->t_fmu) {
        fmi2ValueReference vr = f->input->value_reference;
        f->message[0] = '\0';
        if (send_pressure(f, p)
            || check(f, L->set_real(f->c, &vr, 1, &phi), "fmi2SetReal(%s = %s) at t = %s s", f->input->name,
                     repr(phi), repr(t))
            || check(f, L->do_step(f->c, f->t_fmu, t - f->t_fmu, fmi2True), "fmi2DoStep(%s s, %s s)",
                     repr(f->t_fmu), repr(t - f->t_fmu))
            || read_moment(f, &f->m_held, t, phi))
            return -1;
        f->t_fmu = t;
        M = f->m_held;
    } else {
        M = f->m_held;
    }
    M *= factor;
    if (!isnan(s[STATE_ANGLE])) {
        /* ME: the trapezoidal rule; CS: M was held (s[STATE_MOMENT]) over the whole step */
        double over_step = L->model_exchange ? 0.5 * (s[STATE_MOMENT] + M) : s[STATE_MOMENT];
        s[STATE_WORK] -= f->moment_scale * over_step * (q - s[STATE_ANGLE]);
    }
    s[STATE_ANGLE] = q;
    s[STATE_MOMENT] = M;
    return 0;
}

static void advance(const mjModel *m, mjData *d, int instance)
{
    Fold *f = fold_of(d, instance);
    if (accept(f, d, d->plugin_state + m->plugin_stateadr[instance]))
        mju_error("%s", f->error);
}

static int nstate(const mjModel *m, int instance)
{
    (void)m;
    (void)instance;
    return N_STATE;
}

/* ------------------------------------------------------------------ configuration */

static const char *config(const mjModel *m, int instance, const char *name)
{
    const char *v = mj_getPluginConfig(m, instance, name);
    return v && *v ? v : NULL;
}

static int parse_real(const char *text, double *x)
{
    char *end;
    if (!text)
        return -1;
    *x = strtod(text, &end);
    while (*end == ' ')
        end++;
    return end != text && *end == '\0' && isfinite(*x) ? 0 : -1;
}

static int add_parameter(Fold *f, const char *name, const char *value)
{
    const FmuVariable *v = fmu_description_find(&f->lib->description, name);
    Parameter *grown, *p;
    int i;
    if (!v)
        return fail(f, "the FMU has no variable '%s' (given the value '%s')", name, value);
    if (strcmp(v->causality, "parameter") != 0 && strcmp(v->causality, "input") != 0)
        return fail(f, "the FMU's variable '%s' is a%s %s, not a parameter or an input", name,
                    strchr("aeiou", v->causality[0]) ? "n" : "", v->causality);
    for (i = 0; i < f->n_parameters; i++)
        if (f->parameters[i].variable == v)
            return fail(f, "the FMU's parameter '%s' is given twice", name);
    grown = realloc(f->parameters, (size_t)(f->n_parameters + 1) * sizeof *grown);
    if (!grown)
        return fail(f, "out of memory");
    f->parameters = grown;
    p = &f->parameters[f->n_parameters];
    p->variable = v;
    p->real = 0.0;
    p->integer = 0;
    if (v->type == FMU_REAL) {
        if (parse_real(value, &p->real))
            return fail(f, "the FMU's parameter '%s' is Real: '%s' is not a finite number", name, value);
    } else if (v->type == FMU_INTEGER || v->type == FMU_ENUMERATION) {
        char *end;
        long k = strtol(value, &end, 10);
        if (end == value || *end || k < INT32_MIN || k > INT32_MAX)
            return fail(f, "the FMU's parameter '%s' is %s: '%s' is not an integer", name, fmu_type_name(v->type),
                        value);
        p->integer = (int)k;
    } else if (v->type == FMU_BOOLEAN) {
        if (strcmp(value, "true") == 0 || strcmp(value, "1") == 0)
            p->integer = 1;
        else if (strcmp(value, "false") != 0 && strcmp(value, "0") != 0)
            return fail(f, "the FMU's parameter '%s' is Boolean: '%s' is not true or false", name, value);
    } else {
        return fail(f, "the FMU's parameter '%s' is of type %s, which this plugin cannot set", name,
                    fmu_type_name(v->type));
    }
    f->n_parameters++;
    return 0;
}

/* "name=value name=value ..." (separated by blanks, commas or semicolons). */
static int add_parameter_list(Fold *f, const char *list)
{
    char *copy = strdup(list), *token, *rest = NULL;
    int rc = 0;
    if (!copy)
        return fail(f, "out of memory");
    for (token = strtok_r(copy, " \t\n,;", &rest); token && rc == 0; token = strtok_r(NULL, " \t\n,;", &rest)) {
        char *eq = strchr(token, '=');
        if (!eq || eq == token || !eq[1]) {
            rc = fail(f, "parameters: '%s' is not name=value", token);
            break;
        }
        *eq = '\0';
        rc = add_parameter(f, token, eq + 1);
    }
    free(copy);
    return rc;
}

static const FmuVariable *real_variable(Fold *f, const char *name, const char *causality, const char *attribute)
{
    const FmuVariable *v = fmu_description_find(&f->lib->description, name);
    if (!v) {
        fail(f, "the FMU has no variable '%s' (attribute %s)", name, attribute);
        return NULL;
    }
    if (strcmp(v->causality, causality) != 0 || v->type != FMU_REAL) {
        fail(f, "the FMU's variable '%s' (attribute %s) is a %s %s, not a Real %s", name, attribute,
             fmu_type_name(v->type), v->causality, causality);
        return NULL;
    }
    return v;
}

/* The joint: the attribute joint, or the one joint of the body the instance is attached to. */
static int find_joint(Fold *f, const mjModel *m, int instance)
{
    const char *name = config(m, instance, "joint");
    int j = -1, b;
    if (name) {
        j = mj_name2id(m, mjOBJ_JOINT, name);
        if (j < 0)
            return fail(f, "no joint named '%s' in the model", name);
    } else {
        for (b = 0; b < m->nbody; b++) {
            if (m->body_plugin[b] == instance) {
                if (m->body_jntnum[b] != 1)
                    return fail(f, "the body it is attached to has %d joints: give the attribute joint",
                                m->body_jntnum[b]);
                j = m->body_jntadr[b];
            }
        }
        if (j < 0)
            return fail(f, "no joint: give the attribute joint, or attach the instance to a body with one joint");
    }
    if (m->jnt_type[j] != mjJNT_HINGE && m->jnt_type[j] != mjJNT_SLIDE)
        return fail(f, "joint %d is not a hinge or a slide joint", j);
    f->qadr = m->jnt_qposadr[j];
    f->dadr = m->jnt_dofadr[j];
    return j;
}

static void destroy_fold(Fold *f)
{
    if (!f)
        return;
    if (f->c)
        f->lib->free_instance(f->c);
    fmu_library_release(f->lib);
    free(f->parameters);
    free(f->z);
    free(f->signs);
    free(f);
}

static int instantiate(Fold *f)
{
    FmuLibrary *L = f->lib;
    f->message[0] = '\0';
    f->c = L->instantiate(f->name, L->model_exchange ? fmi2ModelExchange : fmi2CoSimulation, L->description.guid,
                          L->resource_uri, &f->callbacks, fmi2False, fmi2False);
    f->initialized = 0;
    if (!f->c)
        return fail(f, "fmi2Instantiate failed (GUID %s of the modelDescription)", L->description.guid);
    return 0;
}

/* Everything but the start; -1 with f->error set. */
static int configure(Fold *f, const mjModel *m, int instance)
{
    const char *path = config(m, instance, "fmu"), *v, *want;
    char err[1024];
    int j, k;
    FmuInterfaceKind kind = FMU_AUTO;
    path = path ? path : "TubeKinkNative.fmu";
    snprintf(f->name, sizeof f->name, "%s", m->names + m->name_pluginadr[instance]);
    snprintf(f->label, sizeof f->label, PLUGIN_NAME " '%s' (FMU %s)", f->name, path);
    f->callbacks.logger = logger;
    f->callbacks.allocateMemory = calloc;
    f->callbacks.freeMemory = free;
    f->callbacks.stepFinished = NULL;
    f->callbacks.componentEnvironment = f;
    f->p_attribute = NAN;
    if ((j = find_joint(f, m, instance)) < 0)
        return -1;
    snprintf(f->label, sizeof f->label, PLUGIN_NAME " '%s' (joint '%s', FMU %s)", f->name,
             m->names + m->name_jntadr[j], path);
    if ((v = config(m, instance, "interface"))) {
        if (strcmp(v, "model-exchange") == 0)
            kind = FMU_MODEL_EXCHANGE;
        else if (strcmp(v, "co-simulation") == 0)
            kind = FMU_CO_SIMULATION;
        else if (strcmp(v, "auto") != 0)
            return fail(f, "interface must be auto, model-exchange or co-simulation, not '%s'", v);
    }
    f->angle_scale = 0.5;
    f->moment_scale = 1.0;
    if ((v = config(m, instance, "angle_scale")) && parse_real(v, &f->angle_scale))
        return fail(f, "angle_scale must be a finite number, not '%s'", v);
    if ((v = config(m, instance, "moment_scale")) && parse_real(v, &f->moment_scale))
        return fail(f, "moment_scale must be a finite number, not '%s'", v);
    if ((v = config(m, instance, "limit_tolerance"))
        && (parse_real(v, &f->limit_tolerance) || f->limit_tolerance < 0.0))
        return fail(f, "limit_tolerance must be a finite number >= 0, not '%s'", v);
    if ((v = config(m, instance, "events"))) {
        if (strcmp(v, "steps") == 0)
            f->events_at_steps = 1;
        else if (strcmp(v, "stages") != 0)
            return fail(f, "events must be stages or steps, not '%s'", v);
    }
    if ((v = config(m, instance, "pressure_scaling"))) {
        if (strcmp(v, "linear") == 0)
            f->pressure_linear = 1;
        else if (strcmp(v, "none") != 0)
            return fail(f, "pressure_scaling must be none or linear, not '%s'", v);
    }
    if ((v = config(m, instance, "p")) && parse_real(v, &f->p_attribute))
        return fail(f, "p must be a finite number [Pa], not '%s'", v);
    if (f->pressure_linear && !(f->p_attribute > 0.0))
        return fail(f, "pressure_scaling=\"linear\" needs the attribute p > 0 (the pressure the FMU's M is for)");

    f->lib = fmu_library_open(path, kind, err, sizeof err);
    if (!f->lib)
        return fail(f, "%s", err);
    if ((want = config(m, instance, "guid")) && strcmp(want, f->lib->description.guid) != 0)
        return fail(f, "the FMU's GUID is %s, not the %s asked for (attribute guid)", f->lib->description.guid, want);
    if (f->lib->interface->once_per_process && f->lib->refs > 1)
        return fail(f, "the FMU can be instantiated only once per process, and another fold holds it");
    if (!(f->input = real_variable(f, (v = config(m, instance, "input")) ? v : "phi", "input", "input"))
        || !(f->output = real_variable(f, (v = config(m, instance, "output")) ? v : "M", "output", "output")))
        return -1;
    {
        const FmuVariable *pv = fmu_description_find(&f->lib->description,
                                                     (v = config(m, instance, "pressure_input")) ? v : "p");
        if (pv && strcmp(pv->causality, "input") == 0 && pv->type == FMU_REAL)
            f->pressure = pv;
        else if (v)
            return fail(f, "the FMU has no Real input '%s' (attribute pressure_input)", v);
    }
    if (f->pressure && f->pressure_linear)
        return fail(f, "pressure_scaling=\"linear\" is for FMUs without a pressure input; this one has '%s'",
                    f->pressure->name);
    for (k = 0; k < (int)(sizeof NAMED_PARAMETERS / sizeof NAMED_PARAMETERS[0]); k++)
        if ((v = config(m, instance, NAMED_PARAMETERS[k])) && add_parameter(f, NAMED_PARAMETERS[k], v))
            return -1;
    if ((v = config(m, instance, "parameters")) && add_parameter_list(f, v))
        return -1;
    if (f->lib->model_exchange && (f->nz = f->lib->description.event_indicators) > 0) {
        f->z = calloc((size_t)f->nz, sizeof *f->z);
        f->signs = calloc(2 * (size_t)f->nz, 1);
        if (!f->z || !f->signs)
            return fail(f, "out of memory");
    }
    return instantiate(f);
}

static int init(const mjModel *m, mjData *d, int instance)
{
    Fold *f = calloc(1, sizeof *f);
    char error[sizeof f->error];
    if (!f) {
        mju_error(PLUGIN_NAME ": out of memory");
        return -1;
    }
    double phi;
    if (configure(f, m, instance) == 0 && law_input(f, m->qpos0[f->qadr], 0.0, &phi) == 0
        && start(f, 0.0, phi, f->p_attribute) == 0) {
        d->plugin_data[instance] = (uintptr_t)f;
        return 0;
    }
    memcpy(error, f->error, sizeof error);
    destroy_fold(f);
    mju_error("%s", error);
    return -1;
}

static void destroy(mjData *d, int instance)
{
    destroy_fold(fold_of(d, instance));
    d->plugin_data[instance] = 0;
}

static void reset(const mjModel *m, mjtNum *state, void *data, int instance)
{
    Fold *f = (Fold *)data;
    double phi;
    (void)instance;
    state[STATE_PRESSURE] = f ? f->p_attribute : NAN;
    state[STATE_WORK] = 0.0;
    state[STATE_ANGLE] = NAN;
    state[STATE_MOMENT] = NAN;
    if (!f)
        return;
    if (f->failed) { /* after fmi2Error a new instance: the failure's message is kept until then */
        if (f->c)
            f->lib->free_instance(f->c);
        f->c = NULL;
        f->failed = 0;
        if (instantiate(f))
            return;
    }
    if (law_input(f, m->qpos0[f->qadr], 0.0, &phi) == 0)
        start(f, 0.0, phi, f->p_attribute);
}

/* The FMU's state moves with the data where the FMU can serialize it; otherwise the
 * copy starts the FMU over at its first evaluation (exact for laws without memory). */
static void copy(mjData *dest, const mjModel *m, const mjData *src, int instance)
{
    Fold *s = fold_of(src, instance), *t = fold_of(dest, instance);
    FmuLibrary *L;
    fmi2FMUstate from = NULL, to = NULL;
    fmi2Byte *bytes = NULL;
    size_t size = 0;
    int moved = 0;
    (void)m;
    if (!s || !t || s == t)
        return;
    L = t->lib;
    t->failed = s->failed;
    memcpy(t->error, s->error, sizeof t->error);
    t->pristine = s->pristine;
    t->t_start = s->t_start;
    t->phi_start = s->phi_start;
    t->t_fmu = s->t_fmu;
    t->t_accepted = s->t_accepted;
    t->has_next_event = s->has_next_event;
    t->next_event_time = s->next_event_time;
    t->cached = 0;
    t->m_held = s->m_held;
    if (t->nz)
        memcpy(t->signs, s->signs, (size_t)t->nz);
    if (s->failed || s->lib != L)
        return;
    if (L->serialize_state && s->initialized && !s->needs_restart) {
        moved = L->get_state(s->c, &from) <= fmi2Warning
             && L->serialized_state_size(s->c, from, &size) <= fmi2Warning && (bytes = malloc(size ? size : 1))
             && L->serialize_state(s->c, from, bytes, size) <= fmi2Warning
             && L->deserialize_state(t->c, bytes, size, &to) <= fmi2Warning && L->set_state(t->c, to) <= fmi2Warning;
        if (from)
            L->free_state(s->c, &from);
        if (to)
            L->free_state(t->c, &to);
        free(bytes);
    }
    if (moved) {
        t->initialized = 1;
        t->needs_restart = 0;
        t->p_sent = s->p_sent;
    } else {
        t->needs_restart = 1;
    }
}

mjPLUGIN_LIB_INIT(tubefold_fmu_joint)
{
    mjpPlugin plugin;
    mjp_defaultPlugin(&plugin);
    plugin.name = PLUGIN_NAME;
    plugin.capabilityflags = mjPLUGIN_PASSIVE;
    plugin.nattribute = N_ATTRIBUTES;
    plugin.attributes = ATTRIBUTES;
    plugin.nstate = nstate;
    plugin.init = init;
    plugin.destroy = destroy;
    plugin.copy = copy;
    plugin.reset = reset;
    plugin.compute = compute;
    plugin.advance = advance;
    mjp_registerPlugin(&plugin);
}
