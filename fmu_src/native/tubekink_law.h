/* The kink joint law of TubeKinkNative.fmu: tables, domain, outputs and their derivatives.
 *
 * Plain C99, no FMI types: tubekink_fmi2.c wraps it.  The tables (tubekink_tables.c)
 * are generated at build time by fmu_src/native/generate.py from tubefold's verified
 * KinkTable of each partition; this file only declares their layout.
 *
 * A piecewise polynomial holds, for each interval j of its break points, the
 * coefficients of a polynomial in t = (x - mid[j]) * inv_half[j], highest power first.
 * Intervals are closed on the right: x in (b[j], b[j+1]] -> j, x = b[0] -> 0.
 */
#ifndef TUBEKINK_LAW_H
#define TUBEKINK_LAW_H

#include <stddef.h>

/* Symbols shared between the FMU's C files, not exported from the shared library. */
#if defined(__GNUC__) && !defined(_WIN32) && !defined(__CYGWIN__)
#define TK_INTERNAL __attribute__((visibility("hidden")))
#else
#define TK_INTERNAL
#endif

#define TK_HALF_PI 1.5707963267948966 /* math.pi / 2 */
#define TK_PI 3.141592653589793       /* math.pi */

/* Polynomials on one set of break points: value, first and second derivative. */
typedef struct {
    int n;                   /* number of intervals */
    const double *breaks;    /* n + 1 break points, increasing */
    const double *mid;       /* n: 0.5 (b[j] + b[j+1]) */
    const double *inv_half;  /* n: 2 / (b[j+1] - b[j]) */
    int nc[3];               /* coefficients per interval of p, p', p'' */
    const double *c[3];      /* n * nc[k] coefficients, interval by interval */
} TkPoly;

/* One partition's table (R0 = 1): M*(x) and g(x) = h(x)/x, Eq. (49). */
typedef struct {
    const char *name;   /* "minimum-energy", "straight", "wrinkled" */
    int straight;       /* domain ends where the kink fills the half tube (depends on L/R0) */
    double table_max;   /* min(phi_max of the table, pi/2) */
    double need;        /* least L/R0 (not straight): geometry.min_slenderness */
    double closed_above;/* for x <= 1 and x > this, cases (a)/(c): d delta/dphi in closed form */
    TkPoly moment;      /* M* and its first and second derivative */
    TkPoly shift;       /* g = h/phi, h' = (x g)', h'' = (x g)'' */
} TkTable;

/* Constants of tubefold.kink.geometry (straight_beta), copied by the generator. */
typedef struct {
    int n_series;              /* terms of the small-x series */
    const double *x_minus_sin; /* x - sin x = sum c[k] x^(2k+3) */
    const double *sin_minus_x_cos;
    double series_switch;      /* |x| below: use the series */
    int newton_steps;
    double half_pi_lo;         /* pi/2 - float(pi/2) */
} TkGeometry;

extern TK_INTERNAL const TkTable tk_tables[3];
extern TK_INTERNAL const TkGeometry tk_geometry;
extern TK_INTERNAL const char tk_guid[];

/* Parameters of the FMU (the values it holds, always good ones). */
typedef struct {
    double p, R0, L, phi_reg;
    int partition;
} TkParams;

/* A configured law: what the outputs need, derived from the parameters. */
typedef struct {
    const TkTable *table;
    double p, R0, L, phi_reg;
    double Mw;        /* p pi R0^3 / 2 */
    double half_lam;  /* L / (2 R0) */
    double reg_slope; /* M*(phi_reg) / phi_reg */
    double reg_dslope;/* d reg_slope / d phi_reg */
    double limit;     /* largest |phi| */
} TkLaw;

/* Outputs, in value-reference order 1..6. */
enum { TK_M, TK_Q, TK_DELTA, TK_MSTAR, TK_QSTAR, TK_DMDPHI, TK_NOUT };
/* Knowns of the partial derivatives. */
enum { TK_D_PHI, TK_D_P, TK_D_R0, TK_D_L, TK_D_PHIREG, TK_NKNOWN };

/* Check the parameters together and derive the law.  Returns 1, or 0 with the reason
 * (naming the variable and the value) in problem. */
TK_INTERNAL int tk_configure(TkLaw *law, const TkParams *par, char *problem, size_t size);

/* The six outputs at phi (|phi| <= law->limit). */
TK_INTERNAL void tk_outputs(const TkLaw *law, double phi, double out[TK_NOUT]);

/* d out[i] / d known[k] at phi, exact derivatives of the same polynomials. */
TK_INTERNAL void tk_partials(const TkLaw *law, double phi, double d[TK_NOUT][TK_NKNOWN]);

/* Python's repr() of a float (shortest text that reads back as the same number). */
TK_INTERNAL const char *tk_repr(double v, char buf[32]);

#endif
