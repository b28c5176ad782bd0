/* model.c: the kink joint of TubeKinkNative.fmu as a model behind model.h
 * (fmu_src/native/model.h).
 *
 * Variables (config.h): the inputs phi and p (the gauge pressure), the outputs M, Q,
 * delta, M_star, Q_star, dM_dphi, V, dV_dphi (kink_law.c computes them from the tables)
 * and the fixed parameters R0, L, partition, phi_reg.  The parameters are checked one
 * by one by the layer (the bounds of variables.py of this folder) and together here
 * (model_configure: the tube long enough for the partition's kink, phi_reg below the end
 * of the domain).  p scales M, Q and dM_dphi (M_w = p pi R0^3 / 2; p <= 0: 0).
 *
 * Discrete state: the active branch, signed: 0 for |phi| in [0, b0], +-k for +-phi in
 * (b[k-1], b[k]] (kink_law.h, "Branches"): closed on the right, the side FMI puts an
 * event indicator z = |phi| - b on when it is 0 (z <= 0), so the branch never moves
 * past a break point phi has only touched.  It is set when the model is configured and
 * changes only in model_update_discrete_states (the layer calls it in event mode): to
 * the branch of phi.  Evaluated EVALUATE_ACTIVE (model exchange, event and continuous-
 * time mode) the outputs follow the active branch, continued up to lo_reach / hi_reach
 * past its ends (at most TK_CONTINUATION = 0.01 rad, and at most half the width of
 * either branch there) so that a solver may overshoot a break point while it locates
 * it; farther than that, or on the other side of phi = 0, they are the law at phi itself
 * (as EVALUATE_FOLLOW, co-simulation and initialization, always).  After an update the
 * active branch holds phi, and the two evaluations agree.
 *
 * Event indicators: for the k-th break point b (k < n_breaks), z[2k] = phi - b and
 * z[2k+1] = -phi - b: each is > 0 exactly where |phi| lies beyond b on its side, the
 * branch rule.  Unused ones (partitions with fewer break points) are 1.  They do not
 * depend on p.
 *
 * Domain: |phi| <= limit (kink_law.h) and p <= P_MAX (its declared max).  Outside it the
 * outputs and derivatives are those at the nearest end, with STATUS_DISCARD.
 */
#include "model.h"

#include <math.h>

#include "kink_law.h"

#define P_MAX (model_variables[VR_P].max)

struct Model {
    /* an FMU state holds these (model_state_size) */
    double phi, p;     /* the inputs, as set */
    TkParams par;      /* the parameters, as set (each inside its bounds) */
    int branch;        /* the active branch, signed */
    int configured;    /* law is derived from par */
    /* derived from them */
    TkLaw law;
    int fresh;         /* out[] holds the outputs at (phi, p) for cached_br */
    int fresh_m;       /* out[TK_M], out[TK_MSTAR] do (reading M alone evaluates one polynomial) */
    const TkBranch *cached_br;
    int cached_follow;
    double out[TK_NOUT];
    int fresh_d;       /* d[][] likewise */
    const TkBranch *cached_d_br;
    int cached_d_follow;
    double d[TK_NOUT][TK_NKNOWN];
    int domain_logged; /* the out-of-domain message for these inputs was logged */
};

/* ------------------------------------------------------------------ life cycle */

size_t model_size(void)
{
    return sizeof(struct Model);
}

static void stale(Model *m)
{
    m->fresh = m->fresh_m = m->fresh_d = 0;
    m->domain_logged = 0;
}

static void unconfigure(Model *m)
{
    m->configured = 0;
    stale(m);
}

/* ------------------------------------------------------------------ set */

Status model_set_real(Model *m, unsigned vr, double value, const ModelLog *log)
{
    switch (vr) {
    case VR_PHI:
        if (value != m->phi) {
            m->phi = value;
            stale(m);
        }
        return STATUS_OK;
    case VR_P:
        if (value != m->p) {
            m->p = value;
            stale(m);
        }
        return STATUS_OK;
    case VR_R0: m->par.R0 = value; break;
    case VR_L: m->par.L = value; break;
    case VR_PHI_REG: m->par.phi_reg = value; break;
    default:
        return model_no_variable(log, "settable Real", vr);
    }
    unconfigure(m);
    return STATUS_OK;
}

Status model_set_integer(Model *m, unsigned vr, int value, const ModelLog *log)
{
    if (vr != VR_PARTITION)
        return model_no_variable(log, "settable Integer", vr);
    m->par.partition = value;
    unconfigure(m);
    return STATUS_OK;
}

void model_set_time(Model *m, double time)
{
    (void)m, (void)time; /* the law does not depend on time */
}

/* ------------------------------------------------------------------ configure, branches */

/* The branch of phi: closed on the right in |phi| (a break point belongs to the branch below it). */
static int natural_branch(const Model *m)
{
    double x = fabs(m->phi);
    int k;
    if (!(x <= m->law.limit)) /* NaN cannot be set; beyond the domain: the last branch */
        x = m->law.limit;
    k = tk_branch_of(&m->law, x);
    return m->phi < 0.0 ? -k : k;
}

Status model_configure(Model *m, const ModelLog *log)
{
    char problem[640];
    unconfigure(m);
    if (!tk_configure(&m->law, &m->par, problem, sizeof problem)) {
        log->log(log->env, STATUS_ERROR, NULL, "%s", problem);
        return STATUS_ERROR;
    }
    m->configured = 1;
    m->branch = natural_branch(m);
    return STATUS_OK;
}

int model_configured(const Model *m)
{
    return m->configured;
}

Status model_update_discrete_states(Model *m, ModelEvent *ev, const ModelLog *log)
{
    int next;
    char a[32];
    (void)ev; /* no time events, no continuous states: nothing else happens */
    if (!m->configured)
        return STATUS_OK;
    next = natural_branch(m);
    if (next == m->branch)
        return STATUS_OK;
    log->log(log->env, STATUS_OK, "logEvents", "branch %d -> %d at phi = %s rad", m->branch, next,
             model_repr(m->phi, a));
    m->branch = next;
    m->fresh = m->fresh_m = m->fresh_d = 0;
    return STATUS_OK;
}

int model_step_completed(Model *m)
{
    return m->configured && natural_branch(m) != m->branch;
}

/* ------------------------------------------------------------------ evaluation */

/* The angle and pressure to evaluate at (the inputs, or the nearest end of the domain)
 * and their status. */
static Status domain(Model *m, double *phi, double *p, const ModelLog *log)
{
    double limit = m->law.limit;
    char a[32], b[32], c[32];
    Status s = STATUS_OK;
    *phi = m->phi;
    *p = m->p;
    if (!(-limit <= m->phi && m->phi <= limit)) {
        *phi = m->phi > 0.0 ? limit : -limit;
        if (!m->domain_logged)
            log->log(log->env, STATUS_DISCARD, NULL,
                     "phi = %s rad is outside the domain |phi| <= %s rad of the %s partition for L/R0 = %s; "
                     "the outputs are those at phi = %s rad", model_repr(m->phi, a), model_repr(limit, b),
                     m->law.table->name, model_repr(m->par.L / m->par.R0, c), model_repr(*phi, b));
        s = STATUS_DISCARD;
    }
    if (!(m->p <= P_MAX)) {
        *p = P_MAX;
        if (!m->domain_logged)
            log->log(log->env, STATUS_DISCARD, NULL, "p = %s Pa is above its range, p <= %s Pa; the outputs are "
                     "those at p = %s Pa", model_repr(m->p, a), model_repr(P_MAX, b), model_repr(P_MAX, c));
        s = STATUS_DISCARD;
    }
    if (s != STATUS_OK)
        m->domain_logged = 1;
    return s;
}

/* The branch to evaluate on (NULL: the law itself at phi). */
static const TkBranch *branch_for(const Model *m, double phi, Evaluation how)
{
    const TkBranch *br;
    double x = fabs(phi);
    int k = m->branch < 0 ? -m->branch : m->branch;
    if (how == EVALUATE_FOLLOW)
        return NULL;
    if ((m->branch > 0 && phi < 0.0) || (m->branch < 0 && phi > 0.0))
        return NULL;
    br = &m->law.branch[k];
    if (x > br->hi + br->hi_reach || (k > 0 && x <= br->lo - br->lo_reach))
        return NULL;
    return br;
}

Status model_check_domain(Model *m, const ModelLog *log)
{
    double phi, p;
    Status s = model_ensure_configured(m, log);
    return s != STATUS_OK ? s : domain(m, &phi, &p, log);
}

/* The index in out[] of output vr, or -1. */
static int output_index(unsigned vr)
{
    switch (vr) {
    case VR_M: return TK_M;
    case VR_Q: return TK_Q;
    case VR_DELTA: return TK_DELTA;
    case VR_M_STAR: return TK_MSTAR;
    case VR_Q_STAR: return TK_QSTAR;
    case VR_DM_DPHI: return TK_DMDPHI;
    case VR_V: return TK_V;
    case VR_DV_DPHI: return TK_DV;
    default: return -1;
    }
}

Status model_get_real(Model *m, unsigned vr, Evaluation how, double *value, const ModelLog *log)
{
    Status s;
    double phi, p;
    const TkBranch *br;
    int i;
    switch (vr) {
    case VR_PHI: *value = m->phi; return STATUS_OK;
    case VR_P: *value = m->p; return STATUS_OK;
    case VR_R0: *value = m->par.R0; return STATUS_OK;
    case VR_L: *value = m->par.L; return STATUS_OK;
    case VR_PHI_REG: *value = m->par.phi_reg; return STATUS_OK;
    default: break;
    }
    i = output_index(vr);
    if (i < 0)
        return model_no_variable(log, "Real", vr);
    s = model_ensure_configured(m, log);
    if (s != STATUS_OK) {
        *value = 0.0;
        return s;
    }
    s = domain(m, &phi, &p, log);
    br = branch_for(m, phi, how);
    if (m->cached_br != br || m->cached_follow != (how == EVALUATE_FOLLOW)) {
        m->fresh = m->fresh_m = 0;
        m->cached_br = br;
        m->cached_follow = how == EVALUATE_FOLLOW;
    }
    if (i == TK_M || i == TK_MSTAR) {
        if (!m->fresh && !m->fresh_m) {
            m->out[TK_MSTAR] = tk_moment_factor(&m->law, phi, br);
            m->out[TK_M] = tk_wrinkling_moment(&m->law, p) * m->out[TK_MSTAR];
            m->fresh_m = 1;
        }
    } else if (!m->fresh) {
        tk_outputs(&m->law, phi, br, tk_wrinkling_moment(&m->law, p), m->out);
        m->fresh = m->fresh_m = 1;
    }
    *value = m->out[i];
    return s;
}

Status model_get_integer(Model *m, unsigned vr, int *value, const ModelLog *log)
{
    if (vr != VR_PARTITION)
        return model_no_variable(log, "Integer", vr);
    *value = m->par.partition;
    return STATUS_OK;
}

Status model_event_indicators(Model *m, double z[], const ModelLog *log)
{
    size_t i;
    Status s = model_ensure_configured(m, log);
    if (s != STATUS_OK)
        return s;
    for (i = 0; i < N_EVENT_INDICATORS; i++) {
        size_t k = i / 2;
        if ((int)k < m->law.n_breaks)
            z[i] = (i % 2 == 0 ? m->phi : -m->phi) - m->law.breaks[k];
        else
            z[i] = 1.0;
    }
    return STATUS_OK;
}

static int known_index(unsigned vr)
{
    switch (vr) {
    case VR_PHI: return TK_D_PHI;
    case VR_P: return TK_D_P;
    case VR_R0: return TK_D_R0;
    case VR_L: return TK_D_L;
    case VR_PHI_REG: return TK_D_PHIREG;
    default: return -1;
    }
}

Status model_partial_derivative(Model *m, unsigned unknown, unsigned known, Evaluation how, double *value,
                                const ModelLog *log)
{
    Status s;
    double phi, p;
    const TkBranch *br;
    int i = output_index(unknown), k = known_index(known);
    if (i < 0) {
        log->log(log->env, STATUS_ERROR, NULL, "valueReference %u is not an output (the unknowns of a derivative "
                 "are the outputs M, Q, delta, M_star, Q_star, dM_dphi, V, dV_dphi)", unknown);
        return STATUS_ERROR;
    }
    if (k < 0) {
        log->log(log->env, STATUS_ERROR, NULL, "valueReference %u is neither an input nor a Real parameter "
                 "(the knowns of a derivative are phi, p, R0, L, phi_reg)", known);
        return STATUS_ERROR;
    }
    s = model_ensure_configured(m, log);
    if (s != STATUS_OK)
        return s;
    s = domain(m, &phi, &p, log);
    br = branch_for(m, phi, how);
    if (!m->fresh_d || m->cached_d_br != br || m->cached_d_follow != (how == EVALUATE_FOLLOW)) {
        tk_partials(&m->law, phi, br, p, m->d);
        m->fresh_d = 1;
        m->cached_d_br = br;
        m->cached_d_follow = how == EVALUATE_FOLLOW;
    }
    *value = m->d[i][k];
    return s;
}

/* ------------------------------------------------------------------ state */

size_t model_state_size(void)
{
    return offsetof(struct Model, law);
}

const char *model_state_restored(Model *m, const ModelLog *log)
{
    char problem[640];
    (void)log;
    if (m->configured != 0 && m->configured != 1)
        return "bad header or values";
    if (m->configured && (!tk_configure(&m->law, &m->par, problem, sizeof problem) || m->branch < -m->law.n_breaks
                          || m->branch > m->law.n_breaks))
        return "its parameters or branch do not configure";
    return NULL;
}
