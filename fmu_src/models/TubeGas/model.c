/* model.c: the gas control volume of TubeGas.fmu behind model.h (fmu_src/native/model.h);
 * the equations are gas.c's (tubefold.gas in C).
 *
 * Variables (config.h): the inputs V and dV_dt, the outputs p, p_abs, T, m, mdot, U, W
 * and regime, the derivatives der(m), der(U), der(W), the fixed parameters (variables.py
 * of this folder).  The layer checks each parameter alone (its bounds); model_configure
 * checks them together (gamma > 1, a start pressure or a start mass, the table's times
 * increasing, the start volume V > 0) and sets the start state (ControlVolume.start).
 * Until the run starts (the first event update, fmi2SetContinuousStates or the
 * co-simulation's start) the start state follows the input V.
 *
 * Model exchange: continuous states x = (m, U, W), der(m) = mdot, der(U) = mdot c_p T_s
 * - p_abs dV_dt (adiabatic) or mdot c_v T0 (isothermal), der(W) = p_abs dV_dt
 * (ControlVolume.energy_rates).  Every value follows the states and inputs (the flow is
 * continuous, C^1 at choking): the discrete state `regime` (the supply's branch) is the
 * output regime only, set at events.  Event indicators z0 = p_abs - p_c (choking),
 * z1 = p_s - p_abs (the check valve), 1 and 1 for the mass-flow supply; time events at
 * the table's times (its slope jumps there).
 *
 * Co-simulation (MODEL_COSIM_STEP): one step of ControlVolume.advance per
 * communication step, the volume linear in time from the one of the last communication
 * point to the input V (the value at the step's end); the outputs are the gas at the
 * last communication point, as the library's GasState.
 *
 * Domain: V > 0, m > 0 and (adiabatic) U > 0.  Outside it the getters return
 * STATUS_DISCARD and NaN (no value stands for a gas that is not there); a co-simulation
 * step to such a V, or one that would leave no internal energy, is discarded.
 */
#include "model.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "gas.h"

/* the table's value references: GAS_TABLE_MAX times, then as many mass flows */
typedef char table_references_check[VR_MDOT_TABLE_1 - VR_T_TABLE_1 == GAS_TABLE_MAX
                                    && VR_MDOT_TABLE_16 - VR_MDOT_TABLE_1 == GAS_TABLE_MAX - 1 ? 1 : -1];

enum { X_M, X_U, X_W };

/* The values at the current states and inputs (evaluate). */
typedef struct {
    double m, U, W, V, p_abs, T, mdot, dm, dU, dW;
} Values;

struct Model {
    /* inputs and parameters, as set (each inside its bounds) */
    double V, dV_dt;
    int32_t thermal, supply, n_table, reserved;
    double R, gamma, T0, p_ambient, p_start, m_start, T_s, p_s, A, Cd;
    double t_table[GAS_TABLE_MAX], mdot_table[GAS_TABLE_MAX];
    /* the run */
    double time;
    double x[N_CONTINUOUS_STATES]; /* model exchange: m, U, W */
    GasState cs;                   /* co-simulation: the gas at the last communication point */
    int32_t configured, started, cosim, regime;
    int32_t domain_logged;         /* the out-of-domain message for these values was logged */
    int32_t fresh;                 /* `values` and `status` are those of the current values */
    int32_t status, reserved2;
    Values values;
    /* derived from the parameters (model_configure, model_state_restore) */
    GasVolume gas;
};

#define STATE_MAGIC 0x54474d31u /* "TGM1" */

/* What model_state_save writes: the model but for what is derived again on restore. */
typedef struct {
    uint32_t magic, size;
    struct Model m;
} SavedState;

/* ------------------------------------------------------------------ life cycle */

size_t model_size(void)
{
    return sizeof(struct Model);
}

void model_reset(Model *m)
{
    int i;
    memset(m, 0, sizeof *m);
    m->V = model_variables[VR_V].start;
    m->dV_dt = model_variables[VR_DV_DT].start;
    m->thermal = (int32_t)model_variables[VR_THERMAL].start;
    m->supply = (int32_t)model_variables[VR_SUPPLY].start;
    m->n_table = (int32_t)model_variables[VR_N_TABLE].start;
    m->R = model_variables[VR_R].start;
    m->gamma = model_variables[VR_GAMMA].start;
    m->T0 = model_variables[VR_T0].start;
    m->p_ambient = model_variables[VR_P_AMBIENT].start;
    m->p_start = model_variables[VR_P_START].start;
    m->m_start = model_variables[VR_M_START].start;
    m->T_s = model_variables[VR_T_S].start;
    m->p_s = model_variables[VR_P_S].start;
    m->A = model_variables[VR_A].start;
    m->Cd = model_variables[VR_CD].start;
    for (i = 0; i < GAS_TABLE_MAX; i++) {
        m->t_table[i] = model_variables[VR_T_TABLE_1 + i].start;
        m->mdot_table[i] = model_variables[VR_MDOT_TABLE_1 + i].start;
    }
}

/* ------------------------------------------------------------------ parameters */

/* Check the parameters together and derive the gas; 0 with a message otherwise. */
static int derive(Model *m, const ModelLog *log)
{
    char a[32], b[32];
    int i;
    if (!(m->gamma > 1.0)) {
        log->log(log->env, STATUS_ERROR, NULL, "gamma = %s: the ratio of specific heats of an ideal gas must be "
                 "in (1, 5/3]", model_repr(m->gamma, a));
        return 0;
    }
    if (!(m->m_start > 0.0) && !(m->p_start > 0.0)) {
        log->log(log->env, STATUS_ERROR, NULL, "the residual gas at the start: p_start = %s Pa and m_start = %s kg; "
                 "give p_start > 0 (or m_start > 0): a uniform temperature needs some gas",
                 model_repr(m->p_start, a), model_repr(m->m_start, b));
        return 0;
    }
    if (m->supply == GAS_MASS_FLOW)
        for (i = 1; i < m->n_table; i++)
            if (!(m->t_table[i] > m->t_table[i - 1])) {
                log->log(log->env, STATUS_ERROR, NULL, "the mass-flow table's times must increase strictly over "
                         "its n_table = %d points: t_table[%d] = %s s follows t_table[%d] = %s s", (int)m->n_table,
                         i + 1, model_repr(m->t_table[i], a), i, model_repr(m->t_table[i - 1], b));
                return 0;
            }
    if (m->supply == GAS_MASS_FLOW)
        gas_table_init(&m->gas.supply, m->T_s, m->n_table, m->t_table, m->mdot_table);
    else
        gas_orifice_init(&m->gas.supply, m->T_s, m->p_s, m->A, m->Cd, m->R, m->gamma);
    gas_volume_init(&m->gas, m->thermal == 1, m->R, m->gamma, m->T0, m->p_ambient);
    return 1;
}

/* The absolute pressure of the current values (co-simulation: the step's; model
 * exchange: of the states in V). */
static double pressure_now(const Model *m)
{
    if (m->cosim)
        return m->cs.p_abs;
    return m->gas.adiabatic ? m->gas.gm1 * m->x[X_U] / m->V : m->x[X_M] * m->gas.R * m->gas.T0 / m->V;
}

/* ControlVolume.start in the current V. */
static void start_state(Model *m)
{
    gas_start(&m->gas, m->V, m->time, m->p_start, m->m_start, &m->cs);
    m->x[X_M] = m->cs.m;
    m->x[X_U] = m->cs.U;
    m->x[X_W] = 0.0;
    m->regime = (int32_t)gas_regime(&m->gas.supply, pressure_now(m));
    m->domain_logged = 0;
    m->fresh = 0;
}

Status model_set_real(Model *m, unsigned vr, double value, const ModelLog *log)
{
    double *p;
    m->fresh = 0;
    switch (vr) {
    case VR_V:
        if (value != m->V) {
            m->V = value;
            m->domain_logged = 0;
            if (m->configured && !m->started && !m->cosim && value > 0.0)
                start_state(m); /* the start volume */
        }
        return STATUS_OK;
    case VR_DV_DT: m->dV_dt = value; return STATUS_OK;
    case VR_R: p = &m->R; break;
    case VR_GAMMA: p = &m->gamma; break;
    case VR_T0: p = &m->T0; break;
    case VR_P_AMBIENT: p = &m->p_ambient; break;
    case VR_P_START: p = &m->p_start; break;
    case VR_M_START: p = &m->m_start; break;
    case VR_T_S: p = &m->T_s; break;
    case VR_P_S: p = &m->p_s; break;
    case VR_A: p = &m->A; break;
    case VR_CD: p = &m->Cd; break;
    default:
        if (vr >= VR_T_TABLE_1 && vr < VR_T_TABLE_1 + GAS_TABLE_MAX) {
            p = &m->t_table[vr - VR_T_TABLE_1];
            break;
        }
        if (vr >= VR_MDOT_TABLE_1 && vr < VR_MDOT_TABLE_1 + GAS_TABLE_MAX) {
            p = &m->mdot_table[vr - VR_MDOT_TABLE_1];
            break;
        }
        log->log(log->env, STATUS_ERROR, NULL, "the model has no settable Real variable with valueReference %u", vr);
        return STATUS_ERROR;
    }
    *p = value;
    m->configured = 0;
    return STATUS_OK;
}

Status model_set_integer(Model *m, unsigned vr, int value, const ModelLog *log)
{
    m->fresh = 0;
    switch (vr) {
    case VR_THERMAL: m->thermal = value; break;
    case VR_SUPPLY: m->supply = value; break;
    case VR_N_TABLE: m->n_table = value; break;
    default:
        log->log(log->env, STATUS_ERROR, NULL, "the model has no settable Integer variable with valueReference %u",
                 vr);
        return STATUS_ERROR;
    }
    m->configured = 0;
    return STATUS_OK;
}

Status model_configure(Model *m, const ModelLog *log)
{
    char a[32];
    m->configured = 0;
    if (!derive(m, log))
        return STATUS_ERROR;
    if (!(m->V > 0.0)) {
        log->log(log->env, STATUS_ERROR, NULL, "the start volume V = %s m^3 must be > 0", model_repr(m->V, a));
        return STATUS_ERROR;
    }
    m->started = m->cosim = 0;
    start_state(m);
    m->configured = 1;
    return STATUS_OK;
}

int model_configured(const Model *m)
{
    return m->configured;
}

void model_set_time(Model *m, double time)
{
    if (time != m->time) {
        m->time = time;
        m->fresh = 0;
    }
}

static Status ensure_configured(Model *m, const ModelLog *log)
{
    return m->configured ? STATUS_OK : model_configure(m, log);
}

/* ------------------------------------------------------------------ evaluation */

/* Are the current values in the domain?  STATUS_DISCARD with the message (once)
 * otherwise. */
static Status in_domain(Model *m, const ModelLog *log)
{
    char a[32], b[32];
    if (m->cosim)
        return STATUS_OK; /* the step's state is in it; the next V is checked by the step */
    if (m->V > 0.0 && m->x[X_M] > 0.0 && (!m->gas.adiabatic || m->x[X_U] > 0.0))
        return STATUS_OK;
    if (!m->domain_logged) {
        m->domain_logged = 1;
        if (!(m->V > 0.0))
            log->log(log->env, STATUS_DISCARD, NULL, "V = %s m^3: the gas volume must be > 0", model_repr(m->V, a));
        else if (!(m->x[X_M] > 0.0))
            log->log(log->env, STATUS_DISCARD, NULL, "the state m = %s kg: the gas mass must be > 0",
                     model_repr(m->x[X_M], a));
        else
            log->log(log->env, STATUS_DISCARD, NULL, "the state U = %s J (m = %s kg): the adiabatic gas's internal "
                     "energy must be > 0", model_repr(m->x[X_U], a), model_repr(m->x[X_M], b));
    }
    return STATUS_DISCARD;
}

static Status compute(Model *m, Values *v, const ModelLog *log);

/* The values at the current states and inputs, computed once for them. */
static Status evaluate(Model *m, Values *v, const ModelLog *log)
{
    Status st;
    if (ensure_configured(m, log) != STATUS_OK) {
        memset(v, 0, sizeof *v);
        return STATUS_ERROR;
    }
    if (!m->fresh) {
        m->status = (int32_t)compute(m, &m->values, log);
        m->fresh = 1;
    }
    *v = m->values;
    st = (Status)m->status;
    return st;
}

static Status compute(Model *m, Values *v, const ModelLog *log)
{
    Status st;
    int i;
    st = in_domain(m, log);
    if (st != STATUS_OK) {
        double nan = NAN;
        v->m = v->U = v->W = v->V = v->p_abs = v->T = v->mdot = v->dm = v->dU = v->dW = nan;
        return st;
    }
    if (m->cosim) { /* the library's GasState */
        v->m = m->cs.m;
        v->U = m->cs.U;
        v->W = m->cs.work;
        v->V = m->cs.V;
        v->p_abs = m->cs.p_abs;
        v->T = m->cs.T;
        v->mdot = m->cs.mdot;
        v->dm = v->mdot;
        v->dU = m->gas.adiabatic ? v->mdot * m->gas.cpTs - v->p_abs * m->dV_dt : v->mdot * m->gas.cv * m->gas.T0;
    } else {
        v->m = m->x[X_M];
        v->U = m->x[X_U];
        v->W = m->x[X_W];
        v->V = m->V;
        gas_rates(&m->gas, m->time, v->m, v->U, v->V, m->dV_dt, &v->p_abs, &v->dm, &v->dU);
        v->mdot = v->dm;
        v->T = m->gas.adiabatic ? v->U / (v->m * m->gas.cv) : m->gas.T0;
    }
    v->dW = v->p_abs * m->dV_dt;
    {
        const double *all = &v->m;
        for (i = 0; i < (int)(sizeof *v / sizeof(double)); i++)
            if (!isfinite(all[i])) {
                char a[32], b[32], c[32];
                if (!m->domain_logged) {
                    m->domain_logged = 1;
                    log->log(log->env, STATUS_DISCARD, NULL, "the gas overflows at m = %s kg, U = %s J, V = %s m^3",
                             model_repr(v->m, a), model_repr(v->U, b), model_repr(v->V, c));
                }
                return STATUS_DISCARD;
            }
    }
    return STATUS_OK;
}

Status model_get_real(Model *m, unsigned vr, Evaluation how, double *value, const ModelLog *log)
{
    Values v;
    Status st;
    (void)how; /* every value follows the states and inputs */
    switch (vr) {
    case VR_V: *value = m->V; return STATUS_OK;
    case VR_DV_DT: *value = m->dV_dt; return STATUS_OK;
    case VR_R: *value = m->R; return STATUS_OK;
    case VR_GAMMA: *value = m->gamma; return STATUS_OK;
    case VR_T0: *value = m->T0; return STATUS_OK;
    case VR_P_AMBIENT: *value = m->p_ambient; return STATUS_OK;
    case VR_P_START: *value = m->p_start; return STATUS_OK;
    case VR_M_START: *value = m->m_start; return STATUS_OK;
    case VR_T_S: *value = m->T_s; return STATUS_OK;
    case VR_P_S: *value = m->p_s; return STATUS_OK;
    case VR_A: *value = m->A; return STATUS_OK;
    case VR_CD: *value = m->Cd; return STATUS_OK;
    default: break;
    }
    if (vr >= VR_T_TABLE_1 && vr < VR_T_TABLE_1 + GAS_TABLE_MAX) {
        *value = m->t_table[vr - VR_T_TABLE_1];
        return STATUS_OK;
    }
    if (vr >= VR_MDOT_TABLE_1 && vr < VR_MDOT_TABLE_1 + GAS_TABLE_MAX) {
        *value = m->mdot_table[vr - VR_MDOT_TABLE_1];
        return STATUS_OK;
    }
    st = evaluate(m, &v, log);
    if (st >= STATUS_ERROR)
        return st;
    switch (vr) {
    case VR_P: *value = v.p_abs - m->gas.p_ambient; break;
    case VR_P_ABS: *value = v.p_abs; break;
    case VR_T: *value = v.T; break;
    case VR_M: *value = v.m; break;
    case VR_MDOT: *value = v.mdot; break;
    case VR_U: *value = v.U; break;
    case VR_W: *value = v.W; break;
    case VR_DER_M: *value = v.dm; break;
    case VR_DER_U: *value = v.dU; break;
    case VR_DER_W: *value = v.dW; break;
    default:
        log->log(log->env, STATUS_ERROR, NULL, "the model has no Real variable with valueReference %u", vr);
        return STATUS_ERROR;
    }
    return st;
}

Status model_get_integer(Model *m, unsigned vr, int *value, const ModelLog *log)
{
    switch (vr) {
    case VR_THERMAL: *value = m->thermal; return STATUS_OK;
    case VR_SUPPLY: *value = m->supply; return STATUS_OK;
    case VR_N_TABLE: *value = m->n_table; return STATUS_OK;
    case VR_REGIME:
        if (ensure_configured(m, log) != STATUS_OK)
            return STATUS_ERROR;
        *value = m->regime;
        return STATUS_OK;
    default:
        log->log(log->env, STATUS_ERROR, NULL, "the model has no Integer variable with valueReference %u", vr);
        return STATUS_ERROR;
    }
}

Status model_check_domain(Model *m, const ModelLog *log)
{
    char a[32];
    if (ensure_configured(m, log) != STATUS_OK)
        return STATUS_ERROR;
    if (m->V > 0.0)
        return STATUS_OK;
    log->log(log->env, STATUS_DISCARD, NULL, "V = %s m^3: the gas volume at the step's end must be > 0",
             model_repr(m->V, a));
    return STATUS_DISCARD;
}

/* ------------------------------------------------------------------ model exchange */

void model_get_states(const Model *m, double x[])
{
    int i;
    for (i = 0; i < N_CONTINUOUS_STATES; i++)
        x[i] = m->x[i];
}

Status model_set_states(Model *m, const double x[], const ModelLog *log)
{
    int i;
    m->started = 1;
    for (i = 0; i < N_CONTINUOUS_STATES; i++)
        if (x[i] != m->x[i]) {
            m->x[i] = x[i];
            m->domain_logged = 0;
            m->fresh = 0;
        }
    return in_domain(m, log);
}

Status model_get_derivatives(Model *m, double dx[], const ModelLog *log)
{
    Values v;
    Status st = evaluate(m, &v, log);
    dx[X_M] = v.dm;
    dx[X_U] = v.dU;
    dx[X_W] = v.dW;
    return st;
}

/* A scale > 0: x if it is one, else 1. */
static double scale_of(double x)
{
    return isfinite(x) && x > 0.0 ? x : 1.0;
}

void model_get_nominals(const Model *m, double nominal[])
{
    /* the start gas (from the parameters as they stand before configuration) */
    double cv = m->gamma > 1.0 ? m->R / (m->gamma - 1.0) : m->R;
    double mass = m->configured ? m->cs.m : m->m_start > 0.0 ? m->m_start : m->p_start * m->V / (m->R * m->T0);
    double U = scale_of(mass) * cv * m->T0;
    nominal[X_M] = scale_of(mass);
    nominal[X_U] = scale_of(U);
    nominal[X_W] = scale_of(U);
}

Status model_event_indicators(Model *m, double z[], const ModelLog *log)
{
    Values v;
    Status st;
    if (ensure_configured(m, log) != STATUS_OK)
        return STATUS_ERROR;
    if (m->gas.supply.kind == GAS_MASS_FLOW) {
        z[0] = z[1] = 1.0;
        return STATUS_OK;
    }
    st = evaluate(m, &v, log);
    if (st >= STATUS_ERROR)
        return st;
    z[0] = v.p_abs - m->gas.supply.p_c;
    z[1] = m->gas.supply.p_s - v.p_abs;
    return st;
}

static const char *const REGIME_TEXT[] = {"prescribed", "choked", "subsonic", "shut (check valve)"};

/* How close to a change of regime [relative] the pressure at an event may be for the
 * regime to be the one it is moving into: where an integrator stops at a root of an
 * indicator, the pressure sits on either side of it by the root's tolerance (at the
 * valve, where p_s - p_abs touches 0 with no slope, by its square root). */
#define REGIME_BAND 1e-6

/* Model exchange, at an event: the regime of p_abs, but within REGIME_BAND of a change
 * the one dp_abs/dt points to (as an event's crossing direction decides). */
static GasRegime regime_at_event(const Model *m, double p)
{
    const GasSupply *s = &m->gas.supply;
    GasRegime r = gas_regime(s, p);
    double dm, dU, p_abs, rate;
    if (s->kind == GAS_MASS_FLOW || m->cosim || !(m->V > 0.0))
        return r;
    gas_rates(&m->gas, m->time, m->x[X_M], m->x[X_U], m->V, m->dV_dt, &p_abs, &dm, &dU);
    rate = m->gas.adiabatic ? m->gas.gm1 * dU - p * m->dV_dt : m->gas.R * m->gas.T0 * dm - p * m->dV_dt;
    if (fabs(p - s->p_c) <= REGIME_BAND * s->p_c && rate != 0.0)
        return rate > 0.0 ? GAS_SUBSONIC : GAS_CHOKED;
    if (fabs(p - s->p_s) <= REGIME_BAND * s->p_s && rate != 0.0)
        return rate > 0.0 ? GAS_SHUT : GAS_SUBSONIC;
    return r;
}

/* The regime of the current values (model exchange at an event: regime_at_event),
 * logged where it changes. */
static void update_regime(Model *m, const ModelLog *log)
{
    char a[32], b[32];
    double p = pressure_now(m);
    int32_t next = (int32_t)regime_at_event(m, p);
    if (next == m->regime || !(p == p))
        return;
    log->log(log->env, STATUS_OK, "logEvents", "supply flow %s -> %s at t = %s s, p_abs = %s Pa",
             REGIME_TEXT[m->regime], REGIME_TEXT[next], model_repr(m->time, a), model_repr(p, b));
    m->regime = next;
}

Status model_update_discrete_states(Model *m, ModelEvent *ev, const ModelLog *log)
{
    double next;
    if (ensure_configured(m, log) != STATUS_OK)
        return STATUS_ERROR;
    m->started = 1;
    update_regime(m, log);
    next = gas_next_time(&m->gas.supply, m->time);
    ev->next_time_defined = isfinite(next);
    ev->next_time = isfinite(next) ? next : 0.0;
    return STATUS_OK;
}

int model_step_completed(Model *m)
{
    (void)m; /* events come from the indicators and the table's times */
    return 0;
}

/* ------------------------------------------------------------------ co-simulation */

void model_cosim_start(Model *m)
{
    m->fresh = 0;
    m->cosim = 1;
    m->started = 1;
    m->regime = (int32_t)gas_regime(&m->gas.supply, m->cs.p_abs);
}

Status model_cosim_step(Model *m, double t0, double h, const ModelLog *log)
{
    GasState next;
    double t1 = t0 + h;
    char a[32], b[32], c[32], d[32];
    m->cs.t = t0;
    if (!gas_advance(&m->gas, &m->cs, h, m->V, &next)) {
        log->log(log->env, STATUS_DISCARD, NULL, "the step from t = %s s to %s s expands the volume from %s to %s "
                 "m^3, more than the gas's internal energy allows in one step: take a smaller step",
                 model_repr(t0, a), model_repr(t1, b), model_repr(m->cs.V, c), model_repr(m->V, d));
        return STATUS_DISCARD;
    }
    if (!(isfinite(next.p_abs) && isfinite(next.U) && isfinite(next.m) && isfinite(next.mdot)
          && isfinite(next.work))) {
        log->log(log->env, STATUS_DISCARD, NULL, "the step from t = %s s to %s s into V = %s m^3 overflows",
                 model_repr(t0, a), model_repr(t1, b), model_repr(m->V, c));
        return STATUS_DISCARD;
    }
    next.t = t1;
    m->cs = next;
    m->fresh = 0;
    m->x[X_M] = next.m;
    m->x[X_U] = next.U;
    m->x[X_W] = next.work;
    m->time = t1;
    update_regime(m, log);
    return STATUS_OK;
}

/* ------------------------------------------------------------------ directional derivatives */

/* d p_abs / d (m, U, V) at the current values (p: p_abs). */
static void pressure_partials(const Model *m, const Values *v, double *dm, double *dU, double *dV)
{
    if (m->gas.adiabatic) {
        *dm = 0.0;
        *dU = m->gas.gm1 / v->V;
    } else {
        *dm = m->gas.R * m->gas.T0 / v->V;
        *dU = 0.0;
    }
    *dV = m->cosim ? 0.0 : -v->p_abs / v->V; /* co-simulation: the outputs are the step's */
}

Status model_partial_derivative(Model *m, unsigned unknown, unsigned known, Evaluation how, double *value,
                                const ModelLog *log)
{
    Values v;
    Status st;
    double pm, pU, pV, ds, dp = 0.0, dx = 0.0; /* d p_abs / d known; d unknown / d p_abs and directly */
    (void)how;
    *value = 0.0;
    if (known != VR_M && known != VR_U && known != VR_W && known != VR_V && known != VR_DV_DT) {
        log->log(log->env, STATUS_ERROR, NULL, "no partial derivative with respect to valueReference %u (the knowns "
                 "are the states m, U, W and the inputs V, dV_dt)", known);
        return STATUS_ERROR;
    }
    st = evaluate(m, &v, log);
    if (st >= STATUS_ERROR)
        return st;
    if (st == STATUS_DISCARD) {
        *value = NAN;
        return st;
    }
    pressure_partials(m, &v, &pm, &pU, &pV);
    dp = known == VR_M ? pm : known == VR_U ? pU : known == VR_V ? pV : 0.0;
    ds = gas_mass_flow_slope(&m->gas.supply, m->time, v.p_abs); /* d mdot / d p_abs */
    switch (unknown) {
    case VR_P: case VR_P_ABS: *value = dp; return st;
    case VR_M: *value = known == VR_M; return st;
    case VR_U: *value = known == VR_U; return st;
    case VR_W: *value = known == VR_W; return st;
    case VR_T:
        if (m->gas.adiabatic)
            *value = known == VR_U ? 1.0 / (v.m * m->gas.cv) : known == VR_M ? -v.T / v.m : 0.0;
        return st;
    case VR_MDOT: case VR_DER_M: *value = ds * dp; return st;
    case VR_DER_U:
        if (m->gas.adiabatic) { /* mdot c_p T_s - p_abs dV_dt */
            dx = known == VR_DV_DT ? -v.p_abs : 0.0;
            *value = m->gas.cpTs * ds * dp - dp * m->dV_dt + dx;
        } else {
            *value = ds * dp * m->gas.cv * m->gas.T0;
        }
        return st;
    case VR_DER_W: /* p_abs dV_dt */
        *value = dp * m->dV_dt + (known == VR_DV_DT ? v.p_abs : 0.0);
        return st;
    default:
        break;
    }
    log->log(log->env, STATUS_ERROR, NULL, "no partial derivative of valueReference %u (the unknowns are p, p_abs, "
             "T, m, mdot, U, W, der(m), der(U), der(W))", unknown);
    return STATUS_ERROR;
}

/* ------------------------------------------------------------------ FMU states */

size_t model_state_size(void)
{
    return sizeof(SavedState);
}

void model_state_save(const Model *m, unsigned char *bytes)
{
    SavedState s;
    memset(&s, 0, sizeof s);
    s.magic = STATE_MAGIC;
    s.size = (uint32_t)sizeof s;
    memcpy(&s.m, m, sizeof *m);
    memset(&s.m.gas, 0, sizeof s.m.gas); /* derived again on restore */
    memcpy(bytes, &s, sizeof s);
}

static int flag(int32_t x)
{
    return x == 0 || x == 1;
}

/* Every value of a saved model a state may hold. */
static int valid(const Model *n)
{
    const double *cs = &n->cs.t;
    int i;
    if (!isfinite(n->V) || !isfinite(n->dV_dt) || !isfinite(n->time) || !flag(n->configured) || !flag(n->started)
        || !flag(n->cosim) || !flag(n->domain_logged) || n->regime < 0 || n->regime > GAS_SHUT
        || !model_in_bounds(VR_THERMAL, n->thermal) || !model_in_bounds(VR_SUPPLY, n->supply)
        || !model_in_bounds(VR_N_TABLE, n->n_table) || !model_in_bounds(VR_R, n->R)
        || !model_in_bounds(VR_GAMMA, n->gamma) || !model_in_bounds(VR_T0, n->T0)
        || !model_in_bounds(VR_P_AMBIENT, n->p_ambient) || !model_in_bounds(VR_P_START, n->p_start)
        || !model_in_bounds(VR_M_START, n->m_start) || !model_in_bounds(VR_T_S, n->T_s)
        || !model_in_bounds(VR_P_S, n->p_s) || !model_in_bounds(VR_A, n->A) || !model_in_bounds(VR_CD, n->Cd))
        return 0;
    for (i = 0; i < GAS_TABLE_MAX; i++)
        if (!model_in_bounds(VR_T_TABLE_1 + i, n->t_table[i]) || !model_in_bounds(VR_MDOT_TABLE_1 + i,
                                                                                  n->mdot_table[i]))
            return 0;
    for (i = 0; i < N_CONTINUOUS_STATES; i++)
        if (!isfinite(n->x[i]))
            return 0;
    for (i = 0; i < (int)(sizeof n->cs / sizeof(double)); i++)
        if (!isfinite(cs[i]))
            return 0;
    return !n->cosim || (n->configured && n->cs.m > 0.0 && n->cs.V > 0.0 && n->cs.U > 0.0);
}

Status model_state_restore(Model *m, const unsigned char *bytes, const ModelLog *log)
{
    SavedState s;
    Model *n = &s.m;
    memcpy(&s, bytes, sizeof s);
    n->fresh = 0;
    if (s.magic != STATE_MAGIC || s.size != sizeof s || !valid(n) || (n->configured && !derive(n, log))) {
        log->log(log->env, STATUS_ERROR, NULL, "not a state of this model (bad header or values); state unchanged");
        return STATUS_ERROR;
    }
    *m = s.m;
    return STATUS_OK;
}
