/* gas.c: the gas of tubefold.gas in C (see gas.h; docs/theory.md §12).  Each function
 * names the Python it mirrors; the order of the operations is the library's. */
#include "gas.h"

#include <math.h>

/* x**y for x > 0 given as log x: expm1(y log x) + 1 (gas.h: no exp, log or pow). */
static double power_of_log(double log_x, double y)
{
    return expm1(y * log_x) + 1.0;
}

/* orifice.py, FlowFunction.__init__ */
void gas_flow_init(GasFlow *f, double g)
{
    double log_base = log1p((1.0 - g) / (g + 1.0)); /* log(2/(gamma + 1)) */
    f->gamma = g;
    f->critical_ratio = power_of_log(log_base, g / (g - 1.0));
    f->choked_squared = power_of_log(log_base, (g + 1.0) / (g - 1.0));
    f->a = 2.0 / g;
    f->b = (g - 1.0) / g;
    f->k = 2.0 / (g - 1.0);
    f->c = (g + 1.0) / g;
}

/* FlowFunction.squared: psi^2 = -2/(gamma-1) r^(2/gamma) expm1(((gamma-1)/gamma) log r) */
double gas_flow_squared(const GasFlow *f, double p_up, double p_down)
{
    double x = (p_up - p_down) / p_up; /* 1 - r, without rounding r first */
    double L;
    if (1.0 - x <= f->critical_ratio)
        return f->choked_squared;
    L = log1p(-x);
    return -f->k * power_of_log(L, f->a) * expm1(f->b * L);
}

/* FlowFunction.squared_slope */
double gas_flow_squared_slope(const GasFlow *f, double p_up, double p_down, double *slope)
{
    double x = (p_up - p_down) / p_up;
    double r = 1.0 - x, L, q, psi2;
    if (r <= f->critical_ratio) {
        *slope = 0.0;
        return f->choked_squared;
    }
    L = log1p(-x);
    q = power_of_log(L, 1.0 / f->gamma); /* r^(1/gamma) */
    psi2 = -f->k * q * q * expm1(f->b * L);
    *slope = f->k * q * (f->a * q / r - f->c);
    return psi2;
}

/* supply.py, MassFlowSupply.__init__ (a table already checked) */
void gas_table_init(GasSupply *s, double T_s, int n, const double t[], const double r[])
{
    int i;
    s->kind = GAS_MASS_FLOW;
    s->T_s = T_s;
    s->n = n;
    for (i = 0; i < n; i++) {
        s->t[i] = t[i];
        s->r[i] = r[i];
    }
    s->cum[0] = 0.0;
    for (i = 1; i < n; i++)
        s->cum[i] = s->cum[i - 1] + 0.5 * (s->r[i - 1] + s->r[i]) * (s->t[i] - s->t[i - 1]);
}

/* OrificeSupply.__init__ */
void gas_orifice_init(GasSupply *s, double T_s, double p_s, double area, double discharge, double R, double gamma)
{
    s->kind = GAS_ORIFICE;
    s->T_s = T_s;
    s->p_s = p_s;
    gas_flow_init(&s->flow, gamma);
    s->scale = discharge * area * p_s * sqrt(gamma / (R * T_s));
    s->p_c = s->flow.critical_ratio * p_s;
    s->n = 0;
}

/* The index of the first table time > t (bisect.bisect_right). */
static int after(const GasSupply *s, double t)
{
    int i = 0;
    while (i < s->n && s->t[i] <= t)
        i++;
    return i;
}

/* MassFlowSupply.mass_flow */
static double table_flow(const GasSupply *s, double t)
{
    int i;
    double f;
    if (s->n == 1)
        return s->r[0];
    if (t <= s->t[0])
        return s->r[0];
    i = after(s, t);
    if (i == s->n)
        return s->r[s->n - 1];
    f = (t - s->t[i - 1]) / (s->t[i] - s->t[i - 1]);
    return s->r[i - 1] + f * (s->r[i] - s->r[i - 1]);
}

/* OrificeSupply.mass_flow, MassFlowSupply.mass_flow */
double gas_mass_flow(const GasSupply *s, double t, double p_abs)
{
    if (s->kind == GAS_MASS_FLOW)
        return table_flow(s, t);
    if (p_abs >= s->p_s)
        return 0.0;
    return s->scale * sqrt(gas_flow_squared(&s->flow, s->p_s, p_abs));
}

double gas_mass_flow_slope(const GasSupply *s, double t, double p_abs)
{
    double psi2, slope;
    (void)t;
    if (s->kind == GAS_MASS_FLOW || p_abs >= s->p_s)
        return 0.0;
    psi2 = gas_flow_squared_slope(&s->flow, s->p_s, p_abs, &slope);
    if (slope == 0.0)
        return 0.0;
    /* mdot = scale sqrt(psi^2(r)), r = p_abs / p_s */
    return s->scale * slope / (2.0 * sqrt(psi2) * s->p_s);
}

/* MassFlowSupply._antiderivative: int_{t[0]}^t mdot dt' (negative before t[0]) */
static double antiderivative(const GasSupply *s, double t)
{
    int i;
    if (t <= s->t[0])
        return s->r[0] * (t - s->t[0]);
    i = after(s, t);
    if (i == s->n)
        return s->cum[s->n - 1] + s->r[s->n - 1] * (t - s->t[s->n - 1]);
    return s->cum[i - 1] + 0.5 * (s->r[i - 1] + table_flow(s, t)) * (t - s->t[i - 1]);
}

/* MassFlowSupply.supplied_mass */
double gas_supplied_mass(const GasSupply *s, double t0, double t1)
{
    if (s->n == 1)
        return s->r[0] * (t1 - t0);
    return antiderivative(s, t1) - antiderivative(s, t0);
}

GasRegime gas_regime(const GasSupply *s, double p_abs)
{
    if (s->kind == GAS_MASS_FLOW)
        return GAS_PRESCRIBED;
    if (p_abs >= s->p_s)
        return GAS_SHUT;
    /* the test of gas_flow_squared */
    return 1.0 - (s->p_s - p_abs) / s->p_s <= s->flow.critical_ratio ? GAS_CHOKED : GAS_SUBSONIC;
}

double gas_next_time(const GasSupply *s, double t)
{
    int i;
    if (s->kind != GAS_MASS_FLOW || s->n == 1)
        return INFINITY;
    i = after(s, t);
    return i < s->n ? s->t[i] : INFINITY;
}

/* volume.py, ControlVolume.__init__ (GasProperties.cv, cp) */
void gas_volume_init(GasVolume *g, int adiabatic, double R, double gamma, double T0, double p_ambient)
{
    g->adiabatic = adiabatic;
    g->R = R;
    g->gm1 = gamma - 1.0;
    g->cv = R / (gamma - 1.0);
    g->cpTs = gamma * R / (gamma - 1.0) * g->supply.T_s;
    g->T0 = T0;
    g->p_ambient = p_ambient;
}

/* ControlVolume.start (start_mass_in) */
void gas_start(const GasVolume *g, double volume, double t, double start_pressure, double start_mass, GasState *out)
{
    double m = start_mass > 0.0 ? start_mass : start_pressure * volume / (g->R * g->T0);
    out->t = t;
    out->m = m;
    out->T = g->T0;
    out->V = volume;
    out->U = m * g->cv * g->T0;
    out->p_abs = start_mass > 0.0 ? g->gm1 * out->U / volume : start_pressure;
    out->mdot = gas_mass_flow(&g->supply, t, out->p_abs);
    out->mass_supplied = out->enthalpy_supplied = out->work = 0.0;
}

/* ControlVolume.advance */
int gas_advance(const GasVolume *g, const GasState *s, double h, double v1, GasState *out)
{
    const GasSupply *supply = &g->supply;
    double m0 = s->m, U0 = s->U, p0 = s->p_abs, s0 = s->mdot;
    double t1 = s->t + h, dv = v1 - s->V, cpTs = g->cpTs;
    double dM, m_pred, U_pred, p_pred, m1, H, W, U1, T1, p1;
    int prescribed = supply->kind == GAS_MASS_FLOW;
    if (prescribed) {
        dM = gas_supplied_mass(supply, s->t, t1);
        m_pred = m0 + dM;
    } else {
        dM = 0.0;
        m_pred = m0 + h * s0;
    }
    if (g->adiabatic) {
        U_pred = U0 + cpTs * (m_pred - m0) - p0 * dv;
        p_pred = g->gm1 * U_pred / v1;
    } else {
        p_pred = m_pred * g->R * g->T0 / v1;
    }
    if (!prescribed)
        dM = 0.5 * h * (s0 + gas_mass_flow(supply, t1, p_pred));
    m1 = m0 + dM;
    H = cpTs * dM;
    if (g->adiabatic) {
        W = 0.5 * (p0 + p_pred) * dv;
        U1 = U0 + H - W;
        if (!(U1 > 0.0))
            return 0;
        T1 = U1 / (m1 * g->cv);
        p1 = g->gm1 * U1 / v1;
    } else {
        T1 = g->T0;
        U1 = m1 * g->cv * T1;
        p1 = m1 * g->R * T1 / v1;
        W = 0.5 * (p0 + p1) * dv;
    }
    out->t = t1;
    out->m = m1;
    out->T = T1;
    out->V = v1;
    out->p_abs = p1;
    out->mdot = gas_mass_flow(supply, t1, p1);
    out->U = U1;
    out->mass_supplied = s->mass_supplied + dM;
    out->enthalpy_supplied = s->enthalpy_supplied + H;
    out->work = s->work + W;
    return 1;
}

/* ControlVolume.energy_rates */
void gas_rates(const GasVolume *g, double t, double m, double U, double V, double dV_dt, double *p_abs, double *dm,
               double *dU)
{
    double p, mdot;
    if (g->adiabatic) {
        p = g->gm1 * U / V;
        mdot = gas_mass_flow(&g->supply, t, p);
        *dU = mdot * g->cpTs - p * dV_dt;
    } else {
        p = m * g->R * g->T0 / V;
        mdot = gas_mass_flow(&g->supply, t, p);
        *dU = mdot * g->cv * g->T0;
    }
    *p_abs = p;
    *dm = mdot;
}
