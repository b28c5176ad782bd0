/* gas.h: the gas of tubefold.gas in C (docs/theory.md §12), operation for operation:
 * GasFlow is tubefold/gas/orifice.py's FlowFunction, GasSupply the supplies of
 * supply.py (MassFlowSupply, OrificeSupply), GasVolume and GasState volume.py's
 * ControlVolume and GasState: gas_start is ControlVolume.start, gas_advance
 * ControlVolume.advance (the second-order step), gas_rates ControlVolume.energy_rates
 * (the ODE in (m, U)).  The tests hold the two to 1e-12 on the same inputs.
 *
 * No FMI here: model.c joins it to the layers.  The library's powers x**y are
 * expm1(y log x) + 1 with the logarithm as log1p (no exp, log or pow: their glibc 2.29
 * symbol versions would raise the glibc the binary needs).  Plain C99.
 */
#ifndef TUBEGAS_GAS_H
#define TUBEGAS_GAS_H

#include "strict_fp.h" /* no fused multiply-add (the layer's header): the library's roundings */

/* The points of the mass-flow table (variables.py, TABLE_POINTS). */
#define GAS_TABLE_MAX 16

/* The compressible flow function psi of one gamma (orifice.py, FlowFunction). */
typedef struct {
    double gamma;
    double critical_ratio; /* r_c = (2/(gamma+1))^(gamma/(gamma-1)) */
    double choked_squared; /* psi^2 of the choked branch, (2/(gamma+1))^((gamma+1)/(gamma-1)) */
    double a, b, k, c;     /* 2/gamma, (gamma-1)/gamma, 2/(gamma-1), (gamma+1)/gamma */
} GasFlow;

/* gamma in (1, 5/3]. */
void gas_flow_init(GasFlow *f, double gamma);
/* psi^2 for 0 <= p_down <= p_up, p_up > 0 (a p_down < 0 is choked). */
double gas_flow_squared(const GasFlow *f, double p_up, double p_down);
/* psi^2 and, in *slope, d psi^2/dr (0 on the choked branch). */
double gas_flow_squared_slope(const GasFlow *f, double p_up, double p_down, double *slope);

typedef enum { GAS_MASS_FLOW = 0, GAS_ORIFICE = 1 } GasSupplyKind;
typedef enum { GAS_PRESCRIBED = 0, GAS_CHOKED = 1, GAS_SUBSONIC = 2, GAS_SHUT = 3 } GasRegime;

/* A supply (supply.py): the table (n points, linear, held outside; n = 1: a constant)
 * or the orifice at (p_s, T_s) of effective area Cd A. */
typedef struct {
    int kind;
    double T_s;
    /* orifice */
    double p_s, scale, p_c; /* scale = Cd A p_s sqrt(gamma/(R T_s)); p_c = r_c p_s */
    GasFlow flow;
    /* mass-flow table */
    int n;
    double t[GAS_TABLE_MAX], r[GAS_TABLE_MAX];
    double cum[GAS_TABLE_MAX]; /* mass supplied from t[0] to t[i] (trapezoids) */
} GasSupply;

/* The table supply from n points (times increasing strictly: the caller checked). */
void gas_table_init(GasSupply *s, double T_s, int n, const double t[], const double r[]);
/* The orifice supply. */
void gas_orifice_init(GasSupply *s, double T_s, double p_s, double area, double discharge, double R, double gamma);

/* mdot [kg/s] at time t and the volume's absolute pressure p_abs. */
double gas_mass_flow(const GasSupply *s, double t, double p_abs);
/* d mdot / d p_abs [kg/(s Pa)] there (0 for the table, on the choked branch and where
 * the valve is shut; large near p_s, where mdot ~ sqrt(p_s - p_abs)). */
double gas_mass_flow_slope(const GasSupply *s, double t, double p_abs);
/* int_t0^t1 mdot dt [kg] of the table (exact for the linear pieces). */
double gas_supplied_mass(const GasSupply *s, double t0, double t1);
/* The supply's regime at p_abs (the branch gas_mass_flow takes). */
GasRegime gas_regime(const GasSupply *s, double p_abs);
/* The table's first time after t (where the flow's slope jumps), or INFINITY. */
double gas_next_time(const GasSupply *s, double t);

/* A control volume (volume.py, ControlVolume) without its start. */
typedef struct {
    int adiabatic;
    double R, gm1, cv, cpTs, T0, p_ambient;
    GasSupply supply;
} GasVolume;

/* gas in [0, 1] (isothermal, adiabatic); R, gamma, T0, p_ambient; the supply as set. */
void gas_volume_init(GasVolume *g, int adiabatic, double R, double gamma, double T0, double p_ambient);

/* The gas and its books (volume.py, GasState; p = p_abs - p_ambient). */
typedef struct {
    double t, m, T, V, p_abs, mdot, U;
    double mass_supplied, enthalpy_supplied, work;
} GasState;

/* ControlVolume.start at time t in `volume` > 0: the residual gas of mass start_mass if
 * > 0, else of absolute pressure start_pressure > 0. */
void gas_start(const GasVolume *g, double volume, double t, double start_pressure, double start_mass, GasState *out);
/* ControlVolume.advance: one step from s over h > 0, V linear in time from s->V to
 * v1 > 0.  0 (out untouched) where the step would leave no internal energy. */
int gas_advance(const GasVolume *g, const GasState *s, double h, double v1, GasState *out);
/* ControlVolume.energy_rates at (t, m, U, V, dV/dt): *p_abs, *dm = dm/dt, *dU = dU/dt. */
void gas_rates(const GasVolume *g, double t, double m, double U, double V, double dV_dt, double *p_abs, double *dm,
               double *dU);

#endif
