/* model.c: SpringDamper behind model.h (fmu_src/native/model.h).
 *
 *     m x'' + c x' + k x = F + F_step [t >= t_step]
 *
 * Continuous states x, v; der(x) = v, der(v) = (F + F_step s - k x - c v) / m with s the
 * discrete state "stepped" (0 before the time event at t_step, 1 from it on).  Event
 * indicator z = x; the discrete state "side" (x > 0) and the count of its changes,
 * crossings, are updated in model_update_discrete_states.  Directional derivatives:
 * of der(x), der(v), x and v with respect to x, v, F, m, k, c.
 */
#include "model.h"

#include <math.h>
#include <stdint.h>

struct Model {
    double F, m, k, c, x0, v0, F_step, t_step; /* input and parameters, as set */
    double x, v, time;                          /* states and time */
    int32_t stepped, side, crossings, configured;
};

size_t model_size(void)
{
    return sizeof(struct Model);
}

Status model_set_real(Model *m, unsigned vr, double value, const ModelLog *log)
{
    double *p;
    switch (vr) {
    case VR_F: m->F = value; return STATUS_OK;
    case VR_M: p = &m->m; break;
    case VR_K: p = &m->k; break;
    case VR_C: p = &m->c; break;
    case VR_X0: p = &m->x0; break;
    case VR_V0: p = &m->v0; break;
    case VR_F_STEP: p = &m->F_step; break;
    case VR_T_STEP: p = &m->t_step; break;
    default:
        return model_no_variable(log, "settable Real", vr);
    }
    *p = value;
    m->configured = 0;
    return STATUS_OK;
}

Status model_set_integer(Model *m, unsigned vr, int value, const ModelLog *log)
{
    (void)m, (void)value;
    return model_no_variable(log, "settable Integer", vr);
}

Status model_configure(Model *m, const ModelLog *log)
{
    (void)log; /* every parameter alone is checked by its bounds, and they need nothing together */
    m->x = m->x0;
    m->v = m->v0;
    m->stepped = m->time >= m->t_step;
    m->side = m->x > 0.0;
    m->crossings = 0;
    m->configured = 1;
    return STATUS_OK;
}

int model_configured(const Model *m)
{
    return m->configured;
}

void model_set_time(Model *m, double time)
{
    m->time = time;
}

static double force(const Model *m)
{
    return m->stepped ? m->F + m->F_step : m->F;
}

Status model_get_real(Model *m, unsigned vr, Evaluation how, double *value, const ModelLog *log)
{
    (void)how; /* the discrete states change only in model_update_discrete_states */
    switch (vr) {
    case VR_F: *value = m->F; return STATUS_OK;
    case VR_M: *value = m->m; return STATUS_OK;
    case VR_K: *value = m->k; return STATUS_OK;
    case VR_C: *value = m->c; return STATUS_OK;
    case VR_X0: *value = m->x0; return STATUS_OK;
    case VR_V0: *value = m->v0; return STATUS_OK;
    case VR_F_STEP: *value = m->F_step; return STATUS_OK;
    case VR_T_STEP: *value = m->t_step; return STATUS_OK;
    default: break;
    }
    if (model_ensure_configured(m, log) != STATUS_OK)
        return STATUS_ERROR;
    switch (vr) {
    case VR_X: *value = m->x; return STATUS_OK;
    case VR_V: case VR_DER_X: *value = m->v; return STATUS_OK;
    case VR_DER_V: *value = (force(m) - m->k * m->x - m->c * m->v) / m->m; return STATUS_OK;
    default:
        return model_no_variable(log, "Real", vr);
    }
}

Status model_get_integer(Model *m, unsigned vr, int *value, const ModelLog *log)
{
    if (vr != VR_CROSSINGS)
        return model_no_variable(log, "Integer", vr);
    if (model_ensure_configured(m, log) != STATUS_OK)
        return STATUS_ERROR;
    *value = m->crossings;
    return STATUS_OK;
}

Status model_check_domain(Model *m, const ModelLog *log)
{
    return model_ensure_configured(m, log); /* any finite force and state will do */
}

void model_get_states(const Model *m, double x[])
{
    x[0] = m->x;
    x[1] = m->v;
}

Status model_set_states(Model *m, const double x[], const ModelLog *log)
{
    (void)log;
    m->x = x[0];
    m->v = x[1];
    return STATUS_OK;
}

Status model_get_derivatives(Model *m, double dx[], const ModelLog *log)
{
    (void)log;
    dx[0] = m->v;
    dx[1] = (force(m) - m->k * m->x - m->c * m->v) / m->m;
    return STATUS_OK;
}

void model_get_nominals(const Model *m, double nominal[])
{
    (void)m;
    nominal[0] = nominal[1] = 1.0;
}

Status model_event_indicators(Model *m, double z[], const ModelLog *log)
{
    if (model_ensure_configured(m, log) != STATUS_OK)
        return STATUS_ERROR;
    z[0] = m->x;
    return STATUS_OK;
}

Status model_update_discrete_states(Model *m, ModelEvent *ev, const ModelLog *log)
{
    char a[32], b[32];
    int side = m->x > 0.0;
    if (model_ensure_configured(m, log) != STATUS_OK)
        return STATUS_ERROR;
    if (!m->stepped && m->time >= m->t_step) {
        m->stepped = 1;
        log->log(log->env, STATUS_OK, "logEvents", "force step F_step = %s N at t = %s s", model_repr(m->F_step, a),
                 model_repr(m->time, b));
    }
    if (side != m->side) {
        m->side = side;
        m->crossings++;
        log->log(log->env, STATUS_OK, "logEvents", "crossing %d of x = 0 at t = %s s", (int)m->crossings,
                 model_repr(m->time, a));
    }
    ev->next_time_defined = !m->stepped;
    ev->next_time = m->stepped ? 0.0 : m->t_step;
    return STATUS_OK;
}

int model_step_completed(Model *m)
{
    (void)m; /* events come from the indicator and the time event only */
    return 0;
}

Status model_partial_derivative(Model *m, unsigned unknown, unsigned known, Evaluation how, double *value,
                                const ModelLog *log)
{
    double a = m->k / m->m, b = m->c / m->m, acc = (force(m) - m->k * m->x - m->c * m->v) / m->m;
    (void)how;
    if (model_ensure_configured(m, log) != STATUS_OK)
        return STATUS_ERROR;
    *value = 0.0;
    switch (unknown) {
    case VR_X: *value = known == VR_X; return STATUS_OK;
    case VR_V: case VR_DER_X: *value = known == VR_V; return STATUS_OK;
    case VR_DER_V:
        switch (known) {
        case VR_X: *value = -a; return STATUS_OK;
        case VR_V: *value = -b; return STATUS_OK;
        case VR_F: *value = 1.0 / m->m; return STATUS_OK;
        case VR_M: *value = -acc / m->m; return STATUS_OK;
        case VR_K: *value = -m->x / m->m; return STATUS_OK;
        case VR_C: *value = -m->v / m->m; return STATUS_OK;
        default: break;
        }
        break;
    default:
        break;
    }
    log->log(log->env, STATUS_ERROR, NULL, "no partial derivative of valueReference %u with respect to %u (the "
             "unknowns are x, v, der(x), der(v), the knowns x, v, F, m, k, c)", unknown, known);
    return STATUS_ERROR;
}

size_t model_state_size(void)
{
    return sizeof(struct Model);
}

const char *model_state_restored(Model *m, const ModelLog *log)
{
    (void)log;
    return isfinite(m->x) && isfinite(m->v) && isfinite(m->time) && !(m->stepped & ~1) && !(m->side & ~1)
        && m->crossings >= 0 && !(m->configured & ~1) ? NULL : "bad header or values";
}
