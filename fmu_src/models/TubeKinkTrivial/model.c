/* model.c: TubeKinkTrivial behind model.h: TubeKink's variables, every real output a
 * constant times phi, the indicators constant; no law, no tables (the reference of the
 * native step-cost benchmarks). */
#include "model.h"

struct Model {
    double real[N_VARIABLES];
    int partition, configured;
};

size_t model_size(void)
{
    return sizeof(struct Model);
}

Status model_set_real(Model *m, unsigned vr, double value, const ModelLog *log)
{
    (void)log;
    m->real[vr] = value;
    return STATUS_OK;
}

Status model_set_integer(Model *m, unsigned vr, int value, const ModelLog *log)
{
    (void)vr, (void)log;
    m->partition = value;
    return STATUS_OK;
}

Status model_configure(Model *m, const ModelLog *log)
{
    (void)log;
    m->configured = 1;
    return STATUS_OK;
}

int model_configured(const Model *m)
{
    return m->configured;
}

Status model_get_real(Model *m, unsigned vr, Evaluation how, double *value, const ModelLog *log)
{
    (void)how, (void)log;
    *value = model_variables[vr].causality == CAUSALITY_OUTPUT ? (0.25 + 0.125 * vr) * m->real[VR_PHI]
                                                              : m->real[vr];
    return STATUS_OK;
}

Status model_get_integer(Model *m, unsigned vr, int *value, const ModelLog *log)
{
    (void)vr, (void)log;
    *value = m->partition;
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

Status model_event_indicators(Model *m, double z[], const ModelLog *log)
{
    unsigned i;
    (void)m, (void)log;
    for (i = 0; i < N_EVENT_INDICATORS; i++)
        z[i] = 1.0;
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

const char *model_state_restored(Model *m, const ModelLog *log)
{
    (void)m, (void)log;
    return NULL;
}
