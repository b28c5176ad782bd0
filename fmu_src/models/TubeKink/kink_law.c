/* The kink joint law of TubeKinkNative.fmu (see kink_law.h).
 *
 * Mirrors tubefold/joint.py (JointLaw) operation for operation (same polynomials, same local
 * variable, same Horner order, same expressions), so that the outputs equal the library's
 * bit for bit.  With x = |phi|, lam = L/R0, M_w = p (pi/2 R0^3) (0 where p <= 0):
 *
 *     M*      = table M*(x), or M*(phi_reg) x / phi_reg for x <= phi_reg (the ramp)
 *     M       = sign(phi) M_w M*                 dM_dphi = M_w (M*)'(x)
 *     delta   = R0 (lam sin^2(x/2) + h(x))       h = x g(x), Eq. (49); at most L/2
 *     Q       = M_w M* / (R0 slope)              Q* = M* / (2 slope)
 *     slope   = (lam/2) sin x + h'(x)            (d delta / d phi) / R0, Eq. (50)
 *     V       = 2 R0^3 (pi lam/2 + W(x))         Eq. (51) integrated (docs/theory.md §9)
 *     dV_dphi = -pi R0^3 sign(phi) M*(x)         the table's M*, no ramp, Eq. (51)
 *
 * In cases (a) and (c) (x <= 1, and beyond the table's closed_above) h' = 2 (cos x -
 * x sin x) and slope = sin x (lam/2 - 2x) + 2 cos x, free of cancellation.
 */
#include "kink_law.h"
#include "repr.h"

#include <math.h>
#include <stdio.h>

#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------ tables */

/* Index j of the interval (b[j], b[j+1]] holding x (b[0] -> 0): Python's
 * bisect_left(breaks, x) - 1, clamped to the intervals. */
static int interval(const TkPoly *p, double x)
{
    int lo = 0, hi = p->n + 1;
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (p->breaks[mid] < x)
            lo = mid + 1;
        else
            hi = mid;
    }
    lo -= 1;
    return lo < 0 ? 0 : (lo > p->n - 1 ? p->n - 1 : lo);
}

static double horner(const double *c, int nc, double t)
{
    double acc = c[0];
    int k;
    for (k = 1; k < nc; k++)
        acc = acc * t + c[k];
    return acc;
}

/* p^(order)(x) on a located point. */
static double poly_at(const TkPoly *p, int order, int j, double t)
{
    return horner(p->c[order] + (size_t)j * (size_t)p->nc[order], p->nc[order], t);
}

typedef struct {
    double ms, dms, d2ms; /* M* and its derivatives */
    double h, dh, d2h;    /* h = x g and its derivatives */
    double w;             /* W, the volume's table */
} Local;

static int clamp(int j, int lo, int hi)
{
    return j < lo ? lo : (j > hi ? hi : j);
}

/* What an evaluation uses: the intervals it may take, the ramp, the closed form. */
typedef struct {
    int jm_lo, jm_hi, js_lo, js_hi, ramp, closed;
} Pick;

/* The table at x in [0, table_max] on the pieces pk allows; second derivatives only if asked. */
static void table_at(const TkTable *tb, double x, int second, const Pick *pk, Local *v)
{
    int j = clamp(interval(&tb->moment, x), pk->jm_lo, pk->jm_hi);
    double t = (x - tb->moment.mid[j]) * tb->moment.inv_half[j];
    v->ms = poly_at(&tb->moment, 0, j, t);
    v->dms = poly_at(&tb->moment, 1, j, t);
    v->d2ms = second ? poly_at(&tb->moment, 2, j, t) : 0.0;
    v->w = poly_at(&tb->volume, 0, j, t); /* on the moment's break points */
    if (tb->shift.breaks != tb->moment.breaks || pk->js_lo != pk->jm_lo || pk->js_hi != pk->jm_hi) {
        j = clamp(interval(&tb->shift, x), pk->js_lo, pk->js_hi); /* the generator shares equal break points */
        t = (x - tb->shift.mid[j]) * tb->shift.inv_half[j];
    }
    v->h = x * poly_at(&tb->shift, 0, j, t);
    v->dh = poly_at(&tb->shift, 1, j, t);
    v->d2h = second ? poly_at(&tb->shift, 2, j, t) : 0.0;
}

static double m_star(const TkTable *tb, double x)
{
    int j = interval(&tb->moment, x);
    return poly_at(&tb->moment, 0, j, (x - tb->moment.mid[j]) * tb->moment.inv_half[j]);
}

/* ------------------------------------------------------------------ geometry (straight partition) */
/* tubefold.kink.geometry's scalar path: straight_beta, straight_kink_length, straight_domain_end. */

static double odd_series(double x, const double *c, int n)
{
    double x2 = x * x, acc = c[n - 1];
    int k;
    for (k = n - 2; k >= 0; k--)
        acc = acc * x2 + c[k];
    return acc * x2 * x;
}

static double x_minus_sin(double x)
{
    const TkGeometry *g = &tk_geometry;
    return fabs(x) >= g->series_switch ? x - sin(x) : odd_series(x, g->x_minus_sin, g->n_series);
}

static double sin_minus_x_cos(double x)
{
    const TkGeometry *g = &tk_geometry;
    return fabs(x) >= g->series_switch ? sin(x) - x * cos(x) : odd_series(x, g->sin_minus_x_cos, g->n_series);
}

/* beta of Eq. (47), sin(beta)/beta = sin(phi), for 1 <= phi < pi/2 (Newton's method). */
static double straight_beta(double phi)
{
    double target = sqrt(2.0) * sin(0.5 * ((TK_HALF_PI - phi) + tk_geometry.half_pi_lo));
    double beta = sqrt(6.0) * target;
    int k;
    for (k = 0; k < tk_geometry.newton_steps; k++) {
        double g = sqrt(x_minus_sin(beta) / beta);
        double dq = sin_minus_x_cos(beta) / (beta * beta);
        beta = beta - (g - target) * 2.0 * g / dq;
    }
    return beta;
}

/* r_b beta, Eq. (48): the kink length of the straight partition (case b). */
static double straight_kink_length(double phi)
{
    double beta = straight_beta(phi), half = 0.5 * beta;
    double c = (TK_HALF_PI - phi) + tk_geometry.half_pi_lo;
    double r_b = sin(phi) / (sin(c + half) * sin(half));
    return r_b * beta;
}

/* Largest phi whose kink fits in the half tube of L/R0 = s (> 0), bisection to 1 ulp. */
static double straight_domain_end(double s)
{
    double half = 0.5 * s, lo = 1.0, hi = TK_HALF_PI;
    if (half <= 2.0 * 1.0)
        return half / 2.0; /* case (a): kink length 2 phi */
    for (;;) {
        double mid = 0.5 * (lo + hi);
        if (mid <= lo || mid >= hi)
            return lo;
        if (straight_kink_length(mid) <= half)
            lo = mid;
        else
            hi = mid;
    }
}

/* ------------------------------------------------------------------ the law */

/* Cases (a) and (c): r_b = 2, beta = phi, h = 2 x cos x (JointLaw's closed form, tubefold/joint.py). */
static int closed_form(const TkTable *tb, double x)
{
    return x <= 1.0 || x > tb->closed_above;
}

/* The law itself at x: every interval, the ramp below phi_reg, the closed form by regime. */
static void follow(const TkLaw *law, double x, Pick *pk)
{
    pk->jm_lo = pk->js_lo = 0;
    pk->jm_hi = law->table->moment.n - 1;
    pk->js_hi = law->table->shift.n - 1;
    pk->ramp = x <= law->phi_reg; /* closed on the right, as every break point */
    pk->closed = closed_form(law->table, x);
}

/* The intervals and regime at x: those of branch br if given (an event-driven host keeps
 * the one it is on), else those of the law itself. */
static void pick(const TkLaw *law, double x, const TkBranch *br, Pick *pk)
{
    if (!br) {
        follow(law, x, pk);
        return;
    }
    pk->jm_lo = br->jm_lo;
    pk->jm_hi = br->jm_hi;
    pk->js_lo = br->js_lo;
    pk->js_hi = br->js_hi;
    pk->ramp = br->ramp;
    pk->closed = br->closed;
}

/* First interval of p holding points just above lo (lo = 0: the first). */
static int first_interval(const TkPoly *p, double lo)
{
    return lo > 0.0 ? interval(p, nextafter(lo, 2.0 * lo)) : 0;
}

/* Break points inside (0, limit) (JointLaw.breakpoints: phi_reg, 1, the crossover) and
 * the branches between them; each is continued past an end by at most TK_CONTINUATION
 * and half the width of either branch that meets there. */
static void make_branches(TkLaw *law)
{
    const TkTable *tb = law->table;
    double cand[TK_MAX_BREAKS], width[TK_MAX_BREAKS + 1];
    int n = 0, k, i, nc = 0;
    cand[nc++] = law->phi_reg;
    cand[nc++] = 1.0;
    if (tb->crossover > 0.0)
        cand[nc++] = tb->crossover;
    for (i = 0; i < nc; i++) { /* insertion, sorted, unique, inside the domain */
        double b = cand[i];
        int j;
        if (!(b > 0.0 && b < law->limit))
            continue;
        for (j = 0; j < n && law->breaks[j] < b; j++)
            ;
        if (j < n && law->breaks[j] == b)
            continue;
        memmove(law->breaks + j + 1, law->breaks + j, sizeof(double) * (size_t)(n - j));
        law->breaks[j] = b;
        n++;
    }
    law->n_breaks = n;
    for (k = 0; k <= n; k++) {
        TkBranch *br = &law->branch[k];
        double mid;
        br->lo = k == 0 ? 0.0 : law->breaks[k - 1];
        br->hi = k == n ? law->limit : law->breaks[k];
        width[k] = br->hi - br->lo;
        mid = 0.5 * (br->lo + br->hi);
        br->jm_lo = first_interval(&tb->moment, br->lo);
        br->jm_hi = interval(&tb->moment, br->hi);
        br->js_lo = first_interval(&tb->shift, br->lo);
        br->js_hi = interval(&tb->shift, br->hi);
        br->ramp = br->hi <= law->phi_reg;
        br->closed = closed_form(tb, mid);
    }
    for (k = 0; k <= n; k++) {
        TkBranch *br = &law->branch[k];
        double own = 0.5 * width[k];
        br->lo_reach = k == 0 ? 0.0 : fmin(TK_CONTINUATION, fmin(own, 0.5 * width[k - 1]));
        br->hi_reach = k == n ? 0.0 : fmin(TK_CONTINUATION, fmin(own, 0.5 * width[k + 1]));
    }
}

int tk_branch_of(const TkLaw *law, double x)
{
    int k = 0;
    while (k < law->n_breaks && law->breaks[k] < x)
        k++;
    return k;
}

int tk_configure(TkLaw *law, const TkParams *par, char *problem, size_t size)
{
    const TkTable *tb = &tk_tables[par->partition];
    double lam = par->L / par->R0, limit;
    char a[32], b[32], c[32], d[32], e[32], f[32];

    if (tb->straight) {
        if (!(0.5 * lam > 0.0)) {
            snprintf(problem, size, "L = %s m rejected: the tube is too short for the kink (L/R0 = %s): "
                     "slenderness L/R0 must be positive, got %s", model_repr(par->L, a), model_repr(lam, b), b);
            return 0;
        }
        limit = straight_domain_end(lam);
        if (!(limit < tb->table_max))
            limit = tb->table_max;
    } else {
        if (lam < tb->need) {
            snprintf(problem, size, "L = %s m rejected: the tube is too short for the kink of the %s partition "
                     "up to phi = %s rad: L/R0 = %s < %s, i.e. L < %s m for R0 = %s m", model_repr(par->L, a),
                     tb->name, model_repr(tb->table_max, b), model_repr(lam, c), model_repr(tb->need, d),
                     model_repr(tb->need * par->R0, e), model_repr(par->R0, f));
            return 0;
        }
        limit = tb->table_max;
    }
    if (!(par->phi_reg < limit)) {
        int n = snprintf(problem, size, "phi_reg = %s rad rejected: it must be below the end of the domain, "
                         "%s rad, of the %s partition", model_repr(par->phi_reg, a), model_repr(limit, b), tb->name);
        if (tb->straight && n >= 0 && (size_t)n < size)
            snprintf(problem + n, size - (size_t)n, " for L/R0 = %s (L = %s m: the tube is too short for the kink)",
                     model_repr(lam, a), model_repr(par->L, b));
        return 0;
    }
    law->table = tb;
    law->R0 = par->R0;
    law->L = par->L;
    law->phi_reg = par->phi_reg;
    {
        /* R0^3 as two products, as tubefold/joint.py has it (no pow, whose glibc 2.29
         * symbol version would raise the glibc the binary needs) */
        double r3 = par->R0 * par->R0 * par->R0;
        law->mw_unit = TK_HALF_PI * r3;
        law->v_unit = 2.0 * r3;
    }
    law->v_straight = TK_HALF_PI * lam;
    law->half_length = 0.5 * par->L;
    law->half_lam = 0.5 * lam;
    law->reg_slope = m_star(tb, par->phi_reg) / par->phi_reg;
    law->limit = limit;
    {
        Local v;
        Pick all;
        follow(law, par->phi_reg, &all);
        table_at(tb, par->phi_reg, 0, &all, &v);
        law->reg_dslope = (v.dms - law->reg_slope) / par->phi_reg;
    }
    make_branches(law);
    return 1;
}

double tk_wrinkling_moment(const TkLaw *law, double p)
{
    return p > 0.0 ? p * law->mw_unit : 0.0;
}

void tk_outputs(const TkLaw *law, double phi, const TkBranch *br, double Mw, double out[TK_NOUT])
{
    double x = phi < 0.0 ? -phi : phi, ms, dms, slope, s_half, dv, vol, delta;
    Local v;
    Pick pk;
    pick(law, x, br, &pk);
    table_at(law->table, x, 0, &pk, &v);
    ms = v.ms;
    dms = v.dms;
    dv = -TK_HALF_PI * law->v_unit * ms; /* Eq. (51), the table's M* (no ramp) */
    vol = law->v_unit * (law->v_straight + v.w);
    if (pk.ramp) {
        ms = law->reg_slope * x;
        dms = law->reg_slope;
    }
    slope = pk.closed ? sin(x) * (law->half_lam - 2.0 * x) + 2.0 * cos(x) : law->half_lam * sin(x) + v.dh;
    out[TK_DMDPHI] = Mw * dms;
    s_half = sin(0.5 * x); /* (lam/2)(1 - cos x) = lam sin^2(x/2): exact at small x */
    delta = law->R0 * (2.0 * law->half_lam * s_half * s_half + v.h);
    out[TK_DELTA] = delta > law->half_length ? law->half_length : delta; /* exactly L/2 at the straight end */
    if (slope > 0.0) {
        out[TK_Q] = ms * Mw / (law->R0 * slope);
        out[TK_QSTAR] = ms / (2.0 * slope);
    } else { /* only where the kink region fills the tube exactly (shortest L, phi = pi/2) */
        out[TK_QSTAR] = HUGE_VAL;
        out[TK_Q] = Mw > 0.0 ? HUGE_VAL : 0.0;
    }
    if (phi < 0.0) {
        ms = -ms;
        dv = -dv;
    }
    out[TK_MSTAR] = ms;
    out[TK_M] = Mw * ms;
    out[TK_V] = vol;
    out[TK_DV] = dv;
}

double tk_moment_factor(const TkLaw *law, double phi, const TkBranch *br)
{
    const TkPoly *p = &law->table->moment;
    double x = phi < 0.0 ? -phi : phi, ms;
    Pick pk;
    pick(law, x, br, &pk);
    if (pk.ramp) {
        ms = law->reg_slope * x;
    } else {
        int j = clamp(interval(p, x), pk.jm_lo, pk.jm_hi);
        ms = poly_at(p, 0, j, (x - p->mid[j]) * p->inv_half[j]);
    }
    return phi < 0.0 ? -ms : ms;
}

void tk_partials(const TkLaw *law, double phi, const TkBranch *br, double p, double d[TK_NOUT][TK_NKNOWN])
{
    double x = phi < 0.0 ? -phi : phi;
    double s = phi > 0.0 ? 1.0 : (phi < 0.0 ? -1.0 : 0.0); /* d|phi|/dphi; 0 at the kink of |phi| */
    double R0 = law->R0, Mw = tk_wrinkling_moment(law, p), hl = law->half_lam, a = law->reg_slope;
    double unit = p > 0.0 ? law->mw_unit : 0.0; /* d M_w / d p */
    double ms, dms, d2ms, sx = sin(x), cx = cos(x), s_half = sin(0.5 * x), dh, slope, dslope, dv;
    int ramp;
    Local v;
    Pick pk;

    pick(law, x, br, &pk);
    ramp = pk.ramp;
    memset(d, 0, sizeof(double) * TK_NOUT * TK_NKNOWN);
    table_at(law->table, x, 1, &pk, &v);
    ms = ramp ? a * x : v.ms;
    dms = ramp ? a : v.dms;
    d2ms = ramp ? 0.0 : v.d2ms;
    if (pk.closed) { /* h = 2 x cos x: as tk_outputs */
        dh = 2.0 * (cx - x * sx);
        slope = sx * (hl - 2.0 * x) + 2.0 * cx;
        dslope = cx * (hl - 2.0 * x) - 4.0 * sx;
    } else {
        dh = v.dh;
        slope = hl * sx + v.dh;
        dslope = hl * cx + v.d2h;
    }

    /* M = sign M_w M*(x), M* likewise, dM_dphi = M_w M*'(x), delta = R0 ((lam/2)(1 - cos x) + h) */
    d[TK_M][TK_D_PHI] = Mw * dms;
    d[TK_MSTAR][TK_D_PHI] = dms;
    d[TK_DMDPHI][TK_D_PHI] = s * Mw * d2ms;
    d[TK_DELTA][TK_D_PHI] = s * R0 * slope;
    d[TK_M][TK_D_P] = s * ms * unit;
    d[TK_DMDPHI][TK_D_P] = dms * unit;
    d[TK_M][TK_D_R0] = s * ms * (3.0 * Mw / R0);
    d[TK_DMDPHI][TK_D_R0] = dms * (3.0 * Mw / R0);
    d[TK_DELTA][TK_D_R0] = v.h;
    d[TK_DELTA][TK_D_L] = s_half * s_half;
    if (ramp) { /* M* = (M*(phi_reg) / phi_reg) x */
        double da = law->reg_dslope;
        d[TK_M][TK_D_PHIREG] = s * Mw * x * da;
        d[TK_MSTAR][TK_D_PHIREG] = s * x * da;
        d[TK_DMDPHI][TK_D_PHIREG] = Mw * da;
    }
    /* V = pi L R0^2 + 2 R0^3 W(x), dV_dphi = -pi R0^3 sign M*_table(x) (no ramp) */
    dv = -TK_HALF_PI * law->v_unit * v.ms;
    d[TK_V][TK_D_PHI] = s * dv;
    d[TK_V][TK_D_R0] = 2.0 * TK_PI * law->L * R0 + 6.0 * R0 * R0 * v.w;
    d[TK_V][TK_D_L] = TK_PI * R0 * R0;
    d[TK_DV][TK_D_PHI] = s * s * (-TK_HALF_PI * law->v_unit * v.dms);
    d[TK_DV][TK_D_R0] = s * dv * 3.0 / R0;
    /* Q = M_w M* / (R0 slope), Q* = M* / (2 slope) */
    if (slope > 0.0) {
        double Q = ms * Mw / (R0 * slope), Qs = ms / (2.0 * slope);
        double dq = (dms * slope - ms * dslope) / (slope * slope);
        d[TK_Q][TK_D_PHI] = s * (Mw / R0) * dq;
        d[TK_QSTAR][TK_D_PHI] = s * 0.5 * dq;
        d[TK_Q][TK_D_P] = ms * unit / (R0 * slope);
        d[TK_Q][TK_D_R0] = Q * (3.0 * slope - dh) / (R0 * slope);
        d[TK_QSTAR][TK_D_R0] = Qs * hl * sx / (R0 * slope);
        d[TK_Q][TK_D_L] = -Q * sx / (2.0 * R0 * slope);
        d[TK_QSTAR][TK_D_L] = -Qs * sx / (2.0 * R0 * slope);
        if (ramp) {
            d[TK_Q][TK_D_PHIREG] = x * law->reg_dslope * Mw / (R0 * slope);
            d[TK_QSTAR][TK_D_PHIREG] = x * law->reg_dslope / (2.0 * slope);
        }
    } else { /* Q is infinite there */
        int k;
        for (k = 0; k < TK_NKNOWN; k++)
            d[TK_Q][k] = d[TK_QSTAR][k] = HUGE_VAL;
    }
}
