/* model.c: TubeGasTrivial behind model.h: TubeGas's variables, states (m, U, W) and two
 * event indicators, every value linear in the states and inputs, and its own
 * co-simulation step (an Euler step of the same derivatives); no gas.  The reference of
 * the gas FMU's step-cost benchmark (benchmarks/gas_fmu_cost.py). */
#include "model.h"

#include <string.h>

struct Model {
    double real[N_VARIABLES];
    double x[N_CONTINUOUS_STATES];
    int integer[N_VARIABLES];
    int configured;
};

size_t model_size(void)
{
    return sizeof(struct Model);
}

void model_reset(Model *m)
{
    unsigned i;
    memset(m, 0, sizeof *m);
    for (i = 0; i < N_VARIABLES; i++) {
        m->real[i] = model_variables[i].start;
        m->integer[i] = (int)model_variables[i].start;
    }
}

Status model_set_real(Model *m, unsigned vr, double value, const ModelLog *log)
{
    (void)log;
    m->real[vr] = value;
    return STATUS_OK;
}

Status model_set_integer(Model *m, unsigned vr, int value, const ModelLog *log)
{
    (void)log;
    m->integer[vr] = value;
    return STATUS_OK;
}

Status model_configure(Model *m, const ModelLog *log)
{
    (void)log;
    m->x[0] = 1e-6;
    m->x[1] = 1e-3;
    m->x[2] = 0.0;
    m->configured = 1;
    return STATUS_OK;
}

int model_configured(const Model *m)
{
    return m->configured;
}

static void derivatives(const Model *m, double dx[])
{
    dx[0] = 0.25 * m->real[VR_V];
    dx[1] = 0.5 * m->x[0] - m->real[VR_DV_DT];
    dx[2] = 0.125 * m->real[VR_DV_DT];
}

Status model_get_real(Model *m, unsigned vr, Evaluation how, double *value, const ModelLog *log)
{
    double dx[N_CONTINUOUS_STATES];
    (void)how, (void)log;
    derivatives(m, dx);
    switch (vr) {
    case VR_M: *value = m->x[0]; break;
    case VR_U: *value = m->x[1]; break;
    case VR_W: *value = m->x[2]; break;
    case VR_DER_M: *value = dx[0]; break;
    case VR_DER_U: *value = dx[1]; break;
    case VR_DER_W: *value = dx[2]; break;
    default:
        *value = model_variables[vr].causality == CAUSALITY_OUTPUT ? (0.25 + 0.125 * vr) * m->x[vr % 3]
                                                                  : m->real[vr];
    }
    return STATUS_OK;
}

Status model_get_integer(Model *m, unsigned vr, int *value, const ModelLog *log)
{
    (void)log;
    *value = m->integer[vr];
    return STATUS_OK;
}

Status model_check_domain(Model *m, const ModelLog *log)
{
    (void)m, (void)log;
    return STATUS_OK;
}

void model_set_time(Model *m, double time)
{
    (void)m, (void)time;
}

void model_get_states(const Model *m, double x[])
{
    memcpy(x, m->x, sizeof m->x);
}

Status model_set_states(Model *m, const double x[], const ModelLog *log)
{
    (void)log;
    memcpy(m->x, x, sizeof m->x);
    return STATUS_OK;
}

Status model_get_derivatives(Model *m, double dx[], const ModelLog *log)
{
    (void)log;
    derivatives(m, dx);
    return STATUS_OK;
}

void model_get_nominals(const Model *m, double nominal[])
{
    (void)m;
    nominal[0] = nominal[1] = nominal[2] = 1.0;
}

Status model_event_indicators(Model *m, double z[], const ModelLog *log)
{
    (void)log;
    z[0] = 1.0 + m->x[0];
    z[1] = 1.0 + m->x[1];
    return STATUS_OK;
}

Status model_update_discrete_states(Model *m, ModelEvent *ev, const ModelLog *log)
{
    (void)m, (void)ev, (void)log;
    return STATUS_OK;
}

int model_step_completed(Model *m)
{
    (void)m;
    return 0;
}

void model_cosim_start(Model *m)
{
    (void)m;
}

Status model_cosim_step(Model *m, double t0, double h, const ModelLog *log)
{
    double dx[N_CONTINUOUS_STATES];
    int i;
    (void)t0, (void)log;
    derivatives(m, dx);
    for (i = 0; i < N_CONTINUOUS_STATES; i++)
        m->x[i] += h * dx[i];
    return STATUS_OK;
}

Status model_partial_derivative(Model *m, unsigned unknown, unsigned known, Evaluation how, double *value,
                                const ModelLog *log)
{
    (void)m, (void)unknown, (void)known, (void)how, (void)value;
    log->log(log->env, STATUS_ERROR, NULL, "no directional derivatives (providesDirectionalDerivative is false)");
    return STATUS_ERROR;
}

size_t model_state_size(void)
{
    return sizeof(struct Model);
}

void model_state_save(const Model *m, unsigned char *bytes)
{
    memcpy(bytes, m, sizeof *m);
}

Status model_state_restore(Model *m, const unsigned char *bytes, const ModelLog *log)
{
    (void)log;
    memcpy(m, bytes, sizeof *m);
    return STATUS_OK;
}
