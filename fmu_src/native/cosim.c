/* cosim.c: the co-simulation step shared by the FMI layers (see cosim.h). */
#include "cosim.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void cosim_init(CoSim *s, double rtol)
{
    memset(s, 0, sizeof *s);
    s->rtol = isfinite(rtol) && rtol > 0.0 ? rtol : COSIM_DEFAULT_RTOL;
    s->h = 0.0;
    s->next_event = INFINITY;
}

int cosim_valid(const CoSim *s)
{
    return isfinite(s->rtol) && s->rtol > 0.0 && isfinite(s->h) && s->h >= 0.0 && !isnan(s->next_event)
        && (s->terminate == 0 || s->terminate == 1) && (s->started == 0 || s->started == 1);
}

/* Update the discrete states at time t until they settle; the time event they set. */
static Status event_iteration(CoSim *s, Model *m, double t, int *states_changed, const ModelLog *log)
{
    int k;
    char a[32], b[32];
    *states_changed = 0;
    for (k = 0; k < COSIM_MAX_ITERATIONS; k++) {
        ModelEvent ev;
        Status st;
        memset(&ev, 0, sizeof ev);
        st = model_update_discrete_states(m, &ev, log);
        if (st >= STATUS_DISCARD)
            return st;
        *states_changed |= ev.states_changed;
        s->next_event = ev.next_time_defined ? ev.next_time : INFINITY;
        if (ev.next_time_defined && !(ev.next_time > t)) {
            log->log(log->env, STATUS_ERROR, NULL, "the model's next time event, t = %s s, is not after the "
                     "current time %s s", model_repr(ev.next_time, a), model_repr(t, b));
            return STATUS_ERROR;
        }
        if (ev.terminate) {
            s->terminate = 1;
            return STATUS_OK;
        }
        if (!ev.again)
            return STATUS_OK;
    }
    log->log(log->env, STATUS_ERROR, NULL, "the discrete states did not settle after %d updates at t = %s s",
             COSIM_MAX_ITERATIONS, model_repr(t, a));
    return STATUS_ERROR;
}

Status cosim_start(CoSim *s, Model *m, double t, const ModelLog *log)
{
    int changed;
    Status st;
    model_set_time(m, t);
#ifdef MODEL_COSIM_STEP
    model_cosim_start(m);
#endif
    st = event_iteration(s, m, t, &changed, log);
    if (st < STATUS_DISCARD)
        s->started = 1;
    return st;
}

#if defined(MODEL_COSIM_STEP)

Status cosim_step(CoSim *s, Model *m, double t0, double h, double *reached, const ModelLog *log)
{
    double t1 = t0 + h;
    Status st = model_check_domain(m, log);
    *reached = t0;
    if (st != STATUS_OK)
        return st;
    if (!s->started && (st = cosim_start(s, m, t0, log)) >= STATUS_DISCARD)
        return st;
    if (s->terminate)
        return STATUS_OK;
    if ((st = model_cosim_step(m, t0, h, log)) != STATUS_OK)
        return st; /* STATUS_DISCARD: the model is where it was at t0 */
    model_set_time(m, t1);
    *reached = t1;
    return STATUS_OK;
}

#elif N_CONTINUOUS_STATES == 0

Status cosim_step(CoSim *s, Model *m, double t0, double h, double *reached, const ModelLog *log)
{
    double t1 = t0 + h;
    Status st = model_check_domain(m, log);
    int changed;
    *reached = t0;
    if (st != STATUS_OK)
        return st;
    if (!s->started && (st = cosim_start(s, m, t0, log)) >= STATUS_DISCARD)
        return st;
    while (s->next_event <= t1 && !s->terminate) { /* time events inside the step */
        double te = s->next_event;
        model_set_time(m, te);
        if ((st = event_iteration(s, m, te, &changed, log)) >= STATUS_DISCARD)
            return st;
        *reached = te;
    }
    if (s->terminate)
        return STATUS_OK;
    model_set_time(m, t1);
    *reached = t1;
    return STATUS_OK;
}

#else

#define NX N_CONTINUOUS_STATES

/* Dormand-Prince 5(4): nodes, stages, the fifth-order weights (= row 7) and the
 * differences of the fifth- and fourth-order weights. */
static const double C2 = 1.0 / 5.0, C3 = 3.0 / 10.0, C4 = 4.0 / 5.0, C5 = 8.0 / 9.0;
static const double A21 = 1.0 / 5.0;
static const double A31 = 3.0 / 40.0, A32 = 9.0 / 40.0;
static const double A41 = 44.0 / 45.0, A42 = -56.0 / 15.0, A43 = 32.0 / 9.0;
static const double A51 = 19372.0 / 6561.0, A52 = -25360.0 / 2187.0, A53 = 64448.0 / 6561.0, A54 = -212.0 / 729.0;
static const double A61 = 9017.0 / 3168.0, A62 = -355.0 / 33.0, A63 = 46732.0 / 5247.0, A64 = 49.0 / 176.0,
                    A65 = -5103.0 / 18656.0;
static const double B1 = 35.0 / 384.0, B3 = 500.0 / 1113.0, B4 = 125.0 / 192.0, B5 = -2187.0 / 6784.0,
                    B6 = 11.0 / 84.0;
static const double E1 = 71.0 / 57600.0, E3 = -71.0 / 16695.0, E4 = 71.0 / 1920.0, E5 = -17253.0 / 339200.0,
                    E6 = 22.0 / 525.0, E7 = -1.0 / 40.0;

/* The derivatives at (t, x); the model is left there. */
static Status rhs(Model *m, double t, const double x[], double dx[], const ModelLog *log)
{
    Status st;
    model_set_time(m, t);
    st = model_set_states(m, x, log);
    if (st >= STATUS_DISCARD)
        return st;
    return model_get_derivatives(m, dx, log);
}

/* One step of size h from (t, x), k1 = f(t, x): x5, the error estimate err and
 * k7 = f(t + h, x5); the model is left at (t + h, x5). */
static Status dp_step(Model *m, double t, double h, const double x[], const double k1[], double x5[], double err[],
                      double k7[], const ModelLog *log)
{
    double k2[NX], k3[NX], k4[NX], k5[NX], k6[NX], y[NX];
    Status st;
    int i;
    for (i = 0; i < NX; i++)
        y[i] = x[i] + h * (A21 * k1[i]);
    if ((st = rhs(m, t + C2 * h, y, k2, log)) >= STATUS_DISCARD)
        return st;
    for (i = 0; i < NX; i++)
        y[i] = x[i] + h * (A31 * k1[i] + A32 * k2[i]);
    if ((st = rhs(m, t + C3 * h, y, k3, log)) >= STATUS_DISCARD)
        return st;
    for (i = 0; i < NX; i++)
        y[i] = x[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
    if ((st = rhs(m, t + C4 * h, y, k4, log)) >= STATUS_DISCARD)
        return st;
    for (i = 0; i < NX; i++)
        y[i] = x[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
    if ((st = rhs(m, t + C5 * h, y, k5, log)) >= STATUS_DISCARD)
        return st;
    for (i = 0; i < NX; i++)
        y[i] = x[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
    if ((st = rhs(m, t + h, y, k6, log)) >= STATUS_DISCARD)
        return st;
    for (i = 0; i < NX; i++)
        x5[i] = x[i] + h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i]);
    if ((st = rhs(m, t + h, x5, k7, log)) >= STATUS_DISCARD)
        return st;
    for (i = 0; i < NX; i++)
        err[i] = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
    return STATUS_OK;
}

/* RMS of the error relative to rtol (|x| + nominal); <= 1: the step is accepted. */
static double error_norm(double rtol, const double x[], const double x5[], const double err[],
                         const double nominal[])
{
    double sum = 0.0;
    int i;
    for (i = 0; i < NX; i++) {
        double scale = rtol * (fmax(fabs(x[i]), fabs(x5[i])) + nominal[i]);
        double r = err[i] / scale;
        sum += r * r;
    }
    return sqrt(sum / NX);
}

/* The cube root of e > 0 (finite) from +, *, / and the exact frexp, ldexp alone: the
 * same bits on every IEEE 754 platform (the C libraries' cbrt are not correctly rounded
 * and differ: glibc's on x86_64 and aarch64 in the last bit, which would change the
 * step sizes from one platform to the other).  e = m 2^(3q) with m in [0.5, 4);
 * Newton's iteration from 1 has converged to an ulp or two after 7 steps. */
static double cube_root(double e)
{
    int k, q, i;
    double m = frexp(e, &k), y = 1.0;
    q = (k >= 0 ? k : k - 2) / 3; /* floor(k / 3) */
    m = ldexp(m, k - 3 * q);      /* k - 3q in {0, 1, 2} */
    for (i = 0; i < 8; i++)
        y = (2.0 * y + m / (y * y)) / 3.0;
    return ldexp(y, q);
}

/* The step's factor for an error norm e: 0.9 e^(-1/6), within [0.2, 5] (the sixth root,
 * a little more cautious than the fifth the error's order suggests, from sqrt, correctly
 * rounded by IEEE 754, and cube_root: no exp, log or pow, whose glibc 2.29 symbol
 * versions would raise the glibc the binary needs). */
static double factor(double e)
{
    if (!(e > 0.0))
        return 5.0;
    if (!(e < 1e4)) /* 0.9 e^(-1/6) < 0.2 (and inf, NaN) */
        return 0.2;
    return fmin(5.0, fmax(0.2, 0.9 / sqrt(cube_root(e))));
}

#if N_EVENT_INDICATORS > 0
#define NZ N_EVENT_INDICATORS
/* Sides (z > 0) of the indicators at (t, x); the model is left there. */
static Status sides_at(Model *m, double t, const double x[], int side[], const ModelLog *log)
{
    double z[NZ];
    Status st;
    int i;
    model_set_time(m, t);
    if ((st = model_set_states(m, x, log)) >= STATUS_DISCARD || (st = model_event_indicators(m, z, log)) >= STATUS_DISCARD)
        return st;
    for (i = 0; i < NZ; i++)
        side[i] = z[i] > 0.0;
    return STATUS_OK;
}

static int same_sides(const int a[], const int b[])
{
    int i;
    for (i = 0; i < NZ; i++)
        if (a[i] != b[i])
            return 0;
    return 1;
}
#endif

/* The communication step fails: the model back at its start, the message. */
static Status give_up(Model *m, const unsigned char *saved, double t0, double t, const char *why,
                      const ModelLog *log)
{
    char a[32], b[32];
    log->log(log->env, STATUS_DISCARD, NULL, "the step from t = %s s cannot be taken: %s at t = %s s; the FMU "
             "stays at t = %s s", model_repr(t0, a), why, model_repr(t, b), model_repr(t0, a));
    model_state_restore(m, saved, log);
    model_set_time(m, t0);
    return STATUS_DISCARD;
}

Status cosim_step(CoSim *s, Model *m, double t0, double h, double *reached, const ModelLog *log)
{
    double t1 = t0 + h;
    double x[NX], k1[NX], x5[NX], err[NX], k7[NX], nominal[NX];
    double t = t0, h_prop, tol_t;
    long steps = 0;
    int changed;
    CoSim start = *s;
    unsigned char *saved;
    Status st = model_check_domain(m, log);
#if N_EVENT_INDICATORS > 0
    int side0[NZ], side1[NZ];
#endif
    *reached = t0;
    if (st != STATUS_OK)
        return st;
    saved = (unsigned char *)malloc(model_state_size());
    if (!saved) {
        log->log(log->env, STATUS_ERROR, NULL, "out of memory");
        return STATUS_ERROR;
    }
    model_state_save(m, saved);
#define FAIL(status)                                                                                         \
    do {                                                                                                      \
        Status f_ = (status);                                                                                 \
        if (f_ == STATUS_DISCARD) {                                                                           \
            *s = start;                                                                                       \
            model_state_restore(m, saved, log);                                                               \
            model_set_time(m, t0);                                                                            \
        }                                                                                                     \
        free(saved);                                                                                          \
        return f_;                                                                                            \
    } while (0)
    if (!s->started && (st = cosim_start(s, m, t0, log)) >= STATUS_DISCARD)
        FAIL(st);
    if (s->terminate)
        FAIL(STATUS_OK);
    /* time resolution: a few ulps of t, and far below the step */
    tol_t = fmax(8.0 * DBL_EPSILON * fmax(fabs(t0), fabs(t1)), 1e-12 * (t1 - t0));
    model_get_nominals(m, nominal);
    model_get_states(m, x);
    if ((st = rhs(m, t, x, k1, log)) >= STATUS_DISCARD) {
        if (st == STATUS_DISCARD) {
            st = give_up(m, saved, t0, t, "the model refuses the states", log);
            *s = start;
        }
        free(saved);
        return st;
    }
#if N_EVENT_INDICATORS > 0
    if ((st = sides_at(m, t, x, side0, log)) >= STATUS_DISCARD)
        FAIL(st);
#endif
    h_prop = s->h > 0.0 ? s->h : t1 - t0;
    while (t < t1) {
        double t_end = s->next_event < t1 ? s->next_event : t1, h, e, t_new;
        int last, event = 0, i;
        if (++steps > COSIM_MAX_STEPS) {
            st = give_up(m, saved, t0, t, "too many internal steps", log);
            *s = start;
            free(saved);
            return st;
        }
        last = !(h_prop < t_end - t);
        h = last ? t_end - t : h_prop;
        st = dp_step(m, t, h, x, k1, x5, err, k7, log);
        if (st >= STATUS_ERROR)
            FAIL(st);
        e = st == STATUS_DISCARD ? INFINITY : error_norm(s->rtol, x, x5, err, nominal);
        if (!(e <= 1.0)) { /* rejected: a smaller step */
            h_prop = st == STATUS_DISCARD || isnan(e) ? 0.25 * h : h * factor(e);
            if (h_prop < tol_t) {
                st = give_up(m, saved, t0, t, st == STATUS_DISCARD ? "the model refuses the states of every "
                             "step, however small" : "the step size underflows", log);
                *s = start;
                free(saved);
                return st;
            }
            continue;
        }
        t_new = last ? t_end : t + h;
#if N_EVENT_INDICATORS > 0
        if ((st = sides_at(m, t_new, x5, side1, log)) >= STATUS_DISCARD)
            FAIL(st == STATUS_DISCARD ? STATUS_ERROR : st);
        if (!same_sides(side0, side1)) { /* locate the first change of side in (t, t_new] */
            double lo = 0.0, hi = t_new - t, xe[NX], ee[NX], ke[NX];
            int k;
            for (k = 0; k < 200 && hi - lo > tol_t; k++) {
                double mid = 0.5 * (lo + hi);
                if ((st = dp_step(m, t, mid, x, k1, xe, ee, ke, log)) >= STATUS_DISCARD
                    || (st = sides_at(m, t + mid, xe, side1, log)) >= STATUS_DISCARD)
                    FAIL(st == STATUS_DISCARD ? STATUS_ERROR : st);
                if (same_sides(side0, side1))
                    lo = mid;
                else
                    hi = mid;
            }
            if (hi < t_new - t) {
                if ((st = dp_step(m, t, hi, x, k1, x5, err, k7, log)) >= STATUS_DISCARD)
                    FAIL(st == STATUS_DISCARD ? STATUS_ERROR : st);
                t_new = t + hi;
            }
            event = 1;
        }
#endif
        if (h < h_prop)
            h_prop = fmax(h_prop, h * factor(e));
        else
            h_prop = h * factor(e);
        t = t_new;
        for (i = 0; i < NX; i++) {
            x[i] = x5[i];
            k1[i] = k7[i];
        }
        if (event || t == s->next_event) {
            model_set_time(m, t);
            if ((st = model_set_states(m, x, log)) >= STATUS_DISCARD
                || (st = event_iteration(s, m, t, &changed, log)) >= STATUS_DISCARD)
                FAIL(st == STATUS_DISCARD ? STATUS_ERROR : st);
            if (s->terminate) {
                *reached = t;
                break;
            }
            if (changed)
                model_get_states(m, x);
            if ((st = rhs(m, t, x, k1, log)) >= STATUS_DISCARD)
                FAIL(st == STATUS_DISCARD ? STATUS_ERROR : st);
#if N_EVENT_INDICATORS > 0
            if ((st = sides_at(m, t, x, side0, log)) >= STATUS_DISCARD)
                FAIL(st == STATUS_DISCARD ? STATUS_ERROR : st);
#endif
        }
#if N_EVENT_INDICATORS > 0
        else {
            for (i = 0; i < NZ; i++)
                side0[i] = side1[i];
        }
#endif
    }
#undef FAIL
    s->h = h_prop;
    if (!s->terminate) {
        *reached = t1;
        model_set_time(m, t1);
        st = model_set_states(m, x, log);
    } else {
        st = STATUS_OK;
    }
    free(saved);
    return st >= STATUS_DISCARD ? STATUS_ERROR : STATUS_OK;
}

#endif
