/* model.c: the kink joint of TubeKinkNative.fmu as a model behind model.h
 * (fmu_src/native/model.h).
 *
 * Variables (config.h): the input phi, the outputs M, Q, delta, M_star, Q_star, dM_dphi
 * (kink_law.c computes them from the tables) and the fixed parameters p, R0, L,
 * partition, phi_reg.  The parameters are checked one by one by the layer (the bounds of
 * variables.py of this folder) and together here (model_configure: the tube long enough for the
 * partition's kink, phi_reg below the end of the domain).
 *
 * Discrete state: the active branch, signed: 0 for |phi| in [0, b0], +-k for +-phi in
 * (b[k-1], b[k]] (kink_law.h, "Branches").  It is set when the model is configured and
 * changes only in model_update_discrete_states (the layer calls it in event mode): to
 * the branch of phi, except with |phi| exactly on a break point and moving outwards
 * since the last accepted point (a solver that located the crossing to the bit): then
 * to the branch beyond, which the input is entering.  Evaluated EVALUATE_ACTIVE (model exchange, continuous-time mode) the
 * outputs follow the active branch, continued up to lo_reach / hi_reach past its ends
 * (at most TK_CONTINUATION = 0.01 rad, and at most half the width of either branch
 * there) so that a solver may overshoot a break point while it locates it; farther than
 * that, or on the other side of phi = 0, they are the law at phi itself (as
 * EVALUATE_FOLLOW, co-simulation and event mode, always).
 *
 * Event indicators: for the k-th break point b (k < n_breaks), z[2k] = phi - b and
 * z[2k+1] = -phi - b: each is > 0 exactly where |phi| lies beyond b on its side, the
 * branch rule (closed on the right).  Unused ones (partitions with fewer break points)
 * are 1.
 *
 * Domain: |phi| <= limit (kink_law.h).  Outside it the outputs and derivatives are those
 * at the nearest end, with STATUS_DISCARD.
 */
#include "model.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "kink_law.h"

struct Model {
    double phi;        /* the input, as set */
    TkParams par;      /* the parameters, as set (each inside its bounds) */
    int branch;        /* the active branch, signed */
    double accepted;   /* the input at the last accepted point */
    int last_move;     /* sign of the last change of phi between accepted points */
    int configured;    /* law is derived from par */
    TkLaw law;
    int fresh;         /* out[] holds the outputs at phi for cached_br */
    int fresh_m;       /* out[TK_M], out[TK_MSTAR] do (reading M alone evaluates one polynomial) */
    const TkBranch *cached_br;
    int cached_follow;
    double out[TK_NOUT];
    int fresh_d;       /* d[][] likewise */
    const TkBranch *cached_d_br;
    int cached_d_follow;
    double d[TK_NOUT][TK_NKNOWN];
    int domain_logged; /* the out-of-domain message for this phi was logged */
};

#define STATE_MAGIC 0x544b4d32u /* "TKM2" */

/* What model_state_save writes (no pointers, no padding left uninitialized). */
typedef struct {
    uint32_t magic, size;
    double phi, p, R0, L, phi_reg;
    int32_t partition, branch, configured, reserved;
} SavedState;

/* ------------------------------------------------------------------ life cycle */

size_t model_size(void)
{
    return sizeof(struct Model);
}

void model_reset(Model *m)
{
    memset(m, 0, sizeof *m);
    m->phi = model_variables[VR_PHI].start;
    m->par.p = model_variables[VR_P].start;
    m->par.R0 = model_variables[VR_R0].start;
    m->par.L = model_variables[VR_L].start;
    m->par.partition = (int)model_variables[VR_PARTITION].start;
    m->par.phi_reg = model_variables[VR_PHI_REG].start;
}

static void unconfigure(Model *m)
{
    m->configured = 0;
    m->fresh = m->fresh_m = m->fresh_d = 0;
}

/* ------------------------------------------------------------------ set */

Status model_set_real(Model *m, unsigned vr, double value, const ModelLog *log)
{
    switch (vr) {
    case VR_PHI:
        if (value != m->phi) {
            m->phi = value;
            m->fresh = m->fresh_m = m->fresh_d = 0;
            m->domain_logged = 0;
        }
        return STATUS_OK;
    case VR_P: m->par.p = value; break;
    case VR_R0: m->par.R0 = value; break;
    case VR_L: m->par.L = value; break;
    case VR_PHI_REG: m->par.phi_reg = value; break;
    default:
        log->log(log->env, STATUS_ERROR, NULL, "the model has no settable Real variable with valueReference %u", vr);
        return STATUS_ERROR;
    }
    unconfigure(m);
    return STATUS_OK;
}

Status model_set_integer(Model *m, unsigned vr, int value, const ModelLog *log)
{
    if (vr != VR_PARTITION) {
        log->log(log->env, STATUS_ERROR, NULL, "the model has no settable Integer variable with valueReference %u",
                 vr);
        return STATUS_ERROR;
    }
    m->par.partition = value;
    unconfigure(m);
    return STATUS_OK;
}

/* ------------------------------------------------------------------ configure, branches */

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
    m->accepted = m->phi;
    m->last_move = 0;
    return STATUS_OK;
}

int model_configured(const Model *m)
{
    return m->configured;
}

/* The branch across the break point |phi| sits on exactly, on phi's side (0: none). */
static int beyond_break(const Model *m)
{
    double x = fabs(m->phi);
    int k;
    for (k = 0; k < m->law.n_breaks; k++)
        if (x == m->law.breaks[k])
            return m->phi < 0.0 ? -(k + 1) : k + 1;
    return 0;
}

static int sign(double x)
{
    return (x > 0.0) - (x < 0.0);
}

/* The branch the input belongs to: its own, except with |phi| exactly on a break point
 * and moving away from 0 (since the last accepted point, or in the last move between
 * accepted points): the one beyond, which it is entering. */
static int desired_branch(const Model *m)
{
    int beyond = beyond_break(m);
    int move = m->phi != m->accepted ? sign(m->phi - m->accepted) : m->last_move;
    if (beyond != 0 && move * sign(m->phi) > 0)
        return beyond;
    return natural_branch(m);
}

Status model_update_discrete_states(Model *m, ModelEvent *ev, const ModelLog *log)
{
    int next;
    char a[32];
    (void)ev; /* no time events, no continuous states: nothing else happens */
    if (!m->configured)
        return STATUS_OK;
    next = desired_branch(m);
    if (next == m->branch)
        return STATUS_OK;
    log->log(log->env, STATUS_OK, "logEvents", "branch %d -> %d at phi = %s rad", m->branch, next,
             model_repr(m->phi, a));
    m->branch = next;
    m->fresh = m->fresh_m = m->fresh_d = 0;
    return STATUS_OK;
}

void model_set_time(Model *m, double time)
{
    (void)m, (void)time; /* the law does not depend on time */
}

int model_step_completed(Model *m)
{
    if (!m->configured)
        return 0;
    if (m->phi != m->accepted)
        m->last_move = sign(m->phi - m->accepted);
    m->accepted = m->phi;
    return desired_branch(m) != m->branch;
}

/* ------------------------------------------------------------------ evaluation */

/* The angle to evaluate at (phi, or the nearest end of the domain) and its status. */
static Status domain(Model *m, double *phi, const ModelLog *log)
{
    double limit = m->law.limit;
    char a[32], b[32], c[32];
    if (-limit <= m->phi && m->phi <= limit) {
        *phi = m->phi;
        return STATUS_OK;
    }
    *phi = m->phi > 0.0 ? limit : -limit;
    if (!m->domain_logged) {
        m->domain_logged = 1;
        log->log(log->env, STATUS_DISCARD, NULL,
                 "phi = %s rad is outside the domain |phi| <= %s rad of the %s partition for L/R0 = %s; "
                 "the outputs are those at phi = %s rad", model_repr(m->phi, a), model_repr(limit, b),
                 m->law.table->name, model_repr(m->par.L / m->par.R0, c), model_repr(*phi, b));
    }
    return STATUS_DISCARD;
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

static Status ensure_configured(Model *m, const ModelLog *log)
{
    return m->configured ? STATUS_OK : model_configure(m, log);
}

Status model_check_domain(Model *m, const ModelLog *log)
{
    double phi;
    Status s = ensure_configured(m, log);
    return s != STATUS_OK ? s : domain(m, &phi, log);
}

Status model_get_real(Model *m, unsigned vr, Evaluation how, double *value, const ModelLog *log)
{
    Status s;
    double phi;
    const TkBranch *br;
    switch (vr) {
    case VR_PHI: *value = m->phi; return STATUS_OK;
    case VR_P: *value = m->par.p; return STATUS_OK;
    case VR_R0: *value = m->par.R0; return STATUS_OK;
    case VR_L: *value = m->par.L; return STATUS_OK;
    case VR_PHI_REG: *value = m->par.phi_reg; return STATUS_OK;
    case VR_M: case VR_Q: case VR_DELTA: case VR_M_STAR: case VR_Q_STAR: case VR_DM_DPHI:
        break;
    default:
        log->log(log->env, STATUS_ERROR, NULL, "the model has no Real variable with valueReference %u", vr);
        return STATUS_ERROR;
    }
    s = ensure_configured(m, log);
    if (s != STATUS_OK) {
        *value = 0.0;
        return s;
    }
    s = domain(m, &phi, log);
    br = branch_for(m, phi, how);
    if (m->cached_br != br || m->cached_follow != (how == EVALUATE_FOLLOW)) {
        m->fresh = m->fresh_m = 0;
        m->cached_br = br;
        m->cached_follow = how == EVALUATE_FOLLOW;
    }
    if (vr == VR_M || vr == VR_M_STAR) {
        if (!m->fresh && !m->fresh_m) {
            m->out[TK_MSTAR] = tk_moment_factor(&m->law, phi, br);
            m->out[TK_M] = m->law.Mw * m->out[TK_MSTAR];
            m->fresh_m = 1;
        }
    } else if (!m->fresh) {
        tk_outputs(&m->law, phi, br, m->out);
        m->fresh = m->fresh_m = 1;
    }
    *value = m->out[vr - VR_M]; /* VR_M .. VR_DM_DPHI are the outputs in TK_M .. order */
    return s;
}

Status model_get_integer(Model *m, unsigned vr, int *value, const ModelLog *log)
{
    if (vr != VR_PARTITION) {
        log->log(log->env, STATUS_ERROR, NULL, "the model has no Integer variable with valueReference %u", vr);
        return STATUS_ERROR;
    }
    *value = m->par.partition;
    return STATUS_OK;
}

Status model_event_indicators(Model *m, double z[], const ModelLog *log)
{
    size_t i;
    Status s = ensure_configured(m, log);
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
    double phi;
    const TkBranch *br;
    int k = known_index(known);
    if (!(unknown >= VR_M && unknown <= VR_DM_DPHI)) {
        log->log(log->env, STATUS_ERROR, NULL, "valueReference %u is not an output (the unknowns of a derivative "
                 "are the outputs, %u to %u)", unknown, (unsigned)VR_M, (unsigned)VR_DM_DPHI);
        return STATUS_ERROR;
    }
    if (k < 0) {
        log->log(log->env, STATUS_ERROR, NULL, "valueReference %u is neither the input phi nor a Real parameter "
                 "(the knowns of a derivative are phi, p, R0, L, phi_reg)", known);
        return STATUS_ERROR;
    }
    s = ensure_configured(m, log);
    if (s != STATUS_OK)
        return s;
    s = domain(m, &phi, log);
    br = branch_for(m, phi, how);
    if (!m->fresh_d || m->cached_d_br != br || m->cached_d_follow != (how == EVALUATE_FOLLOW)) {
        tk_partials(&m->law, phi, br, m->d);
        m->fresh_d = 1;
        m->cached_d_br = br;
        m->cached_d_follow = how == EVALUATE_FOLLOW;
    }
    *value = m->d[unknown - VR_M][k];
    return s;
}

/* ------------------------------------------------------------------ state */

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
    s.phi = m->phi;
    s.p = m->par.p;
    s.R0 = m->par.R0;
    s.L = m->par.L;
    s.phi_reg = m->par.phi_reg;
    s.partition = m->par.partition;
    s.branch = m->branch;
    s.configured = m->configured;
    memcpy(bytes, &s, sizeof s);
}

Status model_state_restore(Model *m, const unsigned char *bytes, const ModelLog *log)
{
    SavedState s;
    Model next;
    memcpy(&s, bytes, sizeof s);
    if (s.magic != STATE_MAGIC || s.size != sizeof s || !isfinite(s.phi) || !model_in_bounds(VR_P, s.p)
        || !model_in_bounds(VR_R0, s.R0) || !model_in_bounds(VR_L, s.L) || !model_in_bounds(VR_PHI_REG, s.phi_reg)
        || !model_in_bounds(VR_PARTITION, (double)s.partition) || (s.configured != 0 && s.configured != 1)) {
        log->log(log->env, STATUS_ERROR, NULL, "not a state of this model (bad header or values); state unchanged");
        return STATUS_ERROR;
    }
    model_reset(&next);
    next.phi = s.phi;
    next.par.p = s.p;
    next.par.R0 = s.R0;
    next.par.L = s.L;
    next.par.phi_reg = s.phi_reg;
    next.par.partition = s.partition;
    if (s.configured) {
        char problem[640];
        if (!tk_configure(&next.law, &next.par, problem, sizeof problem) || s.branch < -next.law.n_breaks
            || s.branch > next.law.n_breaks) {
            log->log(log->env, STATUS_ERROR, NULL, "not a state of this model (its parameters or branch do not "
                     "configure); state unchanged");
            return STATUS_ERROR;
        }
        next.configured = 1;
        next.branch = s.branch;
    }
    *m = next;
    return STATUS_OK;
}
