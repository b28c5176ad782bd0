/* The kink joint law of TubeKinkNative.fmu: tables, domain, branches, outputs and their
 * derivatives.
 *
 * Plain C99, no FMI types: model.c wraps it.  The tables (kink_tables.c)
 * are generated at build time by tables.py (this folder) from tubefold's verified
 * KinkTable of each partition; this file only declares their layout.
 *
 * A piecewise polynomial holds, for each interval j of its break points, the
 * coefficients of a polynomial in t = (x - mid[j]) * inv_half[j], highest power first.
 * Intervals are closed on the right: x in (b[j], b[j+1]] -> j, x = b[0] -> 0.
 *
 * Branches: the break points of x = |phi| where the law or its slope jumps (phi_reg, 1
 * and, for the minimum-energy partition, the crossover angle; those inside the domain)
 * cut [0, limit] into branches, closed on the right: branch 0 = [0, b0], branch k =
 * (b[k-1], b[k]].  Evaluated on a given branch, the law uses that branch's pieces only
 * (interval search clamped to them, its ramp and closed-form choice), so that for x a
 * little outside the branch it continues the branch's polynomials.
 */
#ifndef TUBEKINK_LAW_H
#define TUBEKINK_LAW_H

#include <stddef.h>

#include "strict_fp.h" /* no fused multiply-add (the layer's header) */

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

/* One partition's table (R0 = 1): M*(x), g(x) = h(x)/x (Eq. 49) and W(x), the
 * antiderivative -(pi/2) int_0^x M* (Eq. 51 integrated: the half volume less pi lam/2). */
typedef struct {
    const char *name;   /* "minimum-energy", "straight", "wrinkled" */
    int straight;       /* domain ends where the kink fills the half tube (depends on L/R0) */
    double table_max;   /* min(phi_max of the table, pi/2) */
    double need;        /* least L/R0 (not straight): geometry.min_slenderness */
    double closed_above;/* for x <= 1 and x > this, cases (a)/(c): d delta/dphi in closed form */
    double crossover;   /* minimum-energy: the crossover angle (M* jumps there); others 0 */
    TkPoly moment;      /* M* and its first and second derivative */
    TkPoly shift;       /* g = h/phi, h' = (x g)', h'' = (x g)'' */
    TkPoly volume;      /* W, on the moment's break points (c[0] only) */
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

#define TK_MAX_BREAKS 3           /* phi_reg, 1, the crossover */
#define TK_CONTINUATION 1.0e-2    /* rad: the farthest a branch is continued past its ends */

/* One branch of x = |phi|: (lo, hi] (branch 0: [0, hi]) and what evaluating on it uses. */
typedef struct {
    double lo, hi;           /* its ends */
    double lo_reach, hi_reach; /* how far past each end it is continued */
    int jm_lo, jm_hi;        /* its intervals of the moment table */
    int js_lo, js_hi;        /* and of the shift table */
    int ramp;                /* M* on the regularization ramp */
    int closed;              /* d delta/dphi in closed form (cases a, c) */
} TkBranch;

/* Parameters of the FMU (the values it holds, always good ones); the pressure is an
 * input, an argument of the evaluations (M_w). */
typedef struct {
    double R0, L, phi_reg;
    int partition;
} TkParams;

/* A configured law: what the outputs need, derived from the parameters. */
typedef struct {
    const TkTable *table;
    double R0, L, phi_reg;
    double mw_unit;   /* M_w per pascal: pi/2 R0^3 */
    double v_unit;    /* 2 R0^3: the volume of both halves per unit of the dimensionless half volume */
    double v_straight;/* pi lam/2: the straight half tube's dimensionless volume */
    double half_length; /* L/2: the largest delta */
    double half_lam;  /* L / (2 R0) */
    double reg_slope; /* M*(phi_reg) / phi_reg */
    double reg_dslope;/* d reg_slope / d phi_reg */
    double limit;     /* largest |phi| */
    int n_breaks;     /* break points inside (0, limit), sorted */
    double breaks[TK_MAX_BREAKS];
    TkBranch branch[TK_MAX_BREAKS + 1];
} TkLaw;

/* Outputs: M .. dM_dphi (value references 1..6), then V and dV_dphi. */
enum { TK_M, TK_Q, TK_DELTA, TK_MSTAR, TK_QSTAR, TK_DMDPHI, TK_V, TK_DV, TK_NOUT };
/* Knowns of the partial derivatives. */
enum { TK_D_PHI, TK_D_P, TK_D_R0, TK_D_L, TK_D_PHIREG, TK_NKNOWN };

/* Check the parameters together and derive the law and its branches.  Returns 1, or 0
 * with the reason (naming the variables and the values) in problem. */
TK_INTERNAL int tk_configure(TkLaw *law, const TkParams *par, char *problem, size_t size);

/* The branch holding x = |phi| >= 0: the number of break points below x. */
TK_INTERNAL int tk_branch_of(const TkLaw *law, double x);

/* M_w [N m] at the gauge pressure p: p pi/2 R0^3, 0 where p <= 0 (the tube is slack). */
TK_INTERNAL double tk_wrinkling_moment(const TkLaw *law, double p);

/* The outputs at phi and M_w; br: evaluate on this branch (NULL: on the branch holding
 * |phi|, the law itself).  |phi| <= law->limit. */
TK_INTERNAL void tk_outputs(const TkLaw *law, double phi, const TkBranch *br, double Mw, double out[TK_NOUT]);

/* M* at phi (signed, with the ramp) as tk_outputs has it, from the moment table alone. */
TK_INTERNAL double tk_moment_factor(const TkLaw *law, double phi, const TkBranch *br);

/* d out[i] / d known[k] at phi and the gauge pressure p, exact derivatives of the same
 * polynomials; br as above. */
TK_INTERNAL void tk_partials(const TkLaw *law, double phi, const TkBranch *br, double p,
                             double d[TK_NOUT][TK_NKNOWN]);

#endif
