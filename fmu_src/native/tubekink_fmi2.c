/* TubeKinkNative.fmu: the FMI 2.0 co-simulation interface of the kink joint law.
 *
 * The same variables, defaults and error behaviour as TubeKink.fmu (fmu_src/slave.py,
 * fmu_src/README.md "Errors"), in C:
 *
 *  - a bad value is rejected at the call that brings it, with one log message of status
 *    fmi2Error (category logStatusError) naming the variable and the value; the previous
 *    good value is kept, so the outputs stay finite; the call returns fmi2OK;
 *  - fmi2DoStep returns fmi2Discard while a rejection is pending (fmi2GetBooleanStatus
 *    then reports fmi2Terminated = true); a good value of the same variable clears it;
 *  - a call the FMU cannot serve (unknown valueReference, setting an output, changing a
 *    fixed parameter after initialization) is logged (fmi2Error) and ignored.
 *
 * Messages reach the host only if logging is on (fmi2Instantiate's loggingOn or
 * fmi2SetDebugLogging).  Outputs are computed when read, from the current phi.
 * Added to TubeKink.fmu: fmi2GetDirectionalDerivative (exact derivatives of the table's
 * polynomials) and FMU states as plain structs.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "tubekink_law.h"

enum { VR_PHI, VR_M, VR_Q, VR_DELTA, VR_MSTAR, VR_QSTAR, VR_DMDPHI, VR_P, VR_R0, VR_L, VR_PARTITION, VR_PHIREG, N_VR };
static const char *const VAR_NAME[N_VR] = {"phi", "M", "Q", "delta", "M_star", "Q_star", "dM_dphi",
                                           "p", "R0", "L", "partition", "phi_reg"};

enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEP };

/* Pending rejections: the variable whose bad value was rejected (slave.py's _rejected). */
enum { R_PHI = 1, R_P = 2, R_R0 = 4, R_L = 8, R_PHIREG = 16, R_PARTITION = 32, R_CONFIGURATION = 64, R_ALL = 127 };

/* modelDescription.xml's LogCategories; a message's category follows its status. */
static const char *const CATEGORY[] = {"logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal",
                                       "logAll"};
enum { CAT_WARNING, CAT_DISCARD, CAT_ERROR, CAT_FATAL, CAT_ALL, N_CAT };

#define STATE_MAGIC 0x544b4e31u /* "TKN1" */

/* What fmi2GetFMUstate saves (slave.py's _get_fmu_state). */
typedef struct {
    unsigned magic, size;
    TkParams par;
    double phi;
    int mode;
    unsigned rejected;
} State;

typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char *name;
    int logging_on, filter; /* filter: only the categories in `categories` */
    unsigned categories;
    State s;
    int dirty, ok;       /* parameters changed since the last configure(); law valid */
    double limit;        /* largest |phi| that fmi2SetReal accepts now */
    TkLaw law;
    int fresh;           /* out[] is the law at s.phi */
    double out[TK_NOUT];
    double last_time;
    int terminated;      /* the last fmi2DoStep was discarded */
} Instance;

typedef char Repr[32];

/* ------------------------------------------------------------------ logging */

static void log_msg(Instance *c, fmi2Status status, const char *msg)
{
    int cat = status == fmi2Warning ? CAT_WARNING : status == fmi2Discard ? CAT_DISCARD
            : status == fmi2Error ? CAT_ERROR : status == fmi2Fatal ? CAT_FATAL : CAT_ALL;
    char esc[1400];
    size_t i, n = 0;
    if (!c->logging_on || !c->logger)
        return;
    if (c->filter && !(c->categories & ((1u << cat) | (1u << CAT_ALL))))
        return;
    for (i = 0; msg[i] && n + 2 < sizeof esc; i++) { /* the logger reads the message as a format */
        if (msg[i] == '%')
            esc[n++] = '%';
        esc[n++] = msg[i];
    }
    esc[n] = '\0';
    c->logger(c->env, c->name, status, CATEGORY[cat], esc);
}

static void reject(Instance *c, unsigned what, const char *msg)
{
    c->s.rejected |= what;
    log_msg(c, fmi2Error, msg);
}

/* "[1, 2, 3]" (Python's list repr), cut short if it does not fit. */
static const char *vr_list(char *buf, size_t size, const fmi2ValueReference vr[], size_t nvr)
{
    size_t i, n = 1;
    buf[0] = '[';
    buf[1] = '\0';
    for (i = 0; i < nvr && vr && n + 16 < size; i++)
        n += (size_t)snprintf(buf + n, size - n, i ? ", %u" : "%u", vr[i]);
    snprintf(buf + n, size - n, i < nvr ? ", ...]" : "]");
    return buf;
}

/* ------------------------------------------------------------------ the law's state */

static void init_state(Instance *c)
{
    memset(&c->s, 0, sizeof c->s);
    c->s.par.p = 6900.0; /* the experiment of the paper (Sec. 4) */
    c->s.par.R0 = 0.03;
    c->s.par.L = 1.38;
    c->s.par.partition = 0;
    c->s.par.phi_reg = 1.0e-3;
    c->s.phi = 0.0;
    c->s.mode = MODE_INSTANTIATED;
    c->dirty = 1;
    c->ok = 0;
    c->limit = TK_HALF_PI;
    c->fresh = 0;
    c->terminated = 0;
}

static void invalidate(Instance *c)
{
    c->dirty = 1;
    c->limit = TK_HALF_PI;
    c->fresh = 0;
}

/* Check the parameters together and derive the law; at the first output read or at
 * fmi2ExitInitializationMode, and again only after a parameter changed. */
static void configure(Instance *c)
{
    char problem[640];
    c->dirty = 0;
    c->ok = 0;
    c->limit = TK_HALF_PI;
    c->fresh = 0;
    c->s.rejected &= ~(unsigned)R_CONFIGURATION;
    if (!tk_configure(&c->law, &c->s.par, problem, sizeof problem)) {
        reject(c, R_CONFIGURATION, problem);
        return;
    }
    c->limit = c->law.limit;
    c->ok = 1;
}

static void outputs(Instance *c)
{
    if (c->fresh)
        return;
    if (c->dirty)
        configure(c);
    if (c->ok)
        tk_outputs(&c->law, c->s.phi, c->out);
    else
        memset(c->out, 0, sizeof c->out);
    c->fresh = 1;
}

static const char *domain_text(const Instance *c, char *buf, size_t size)
{
    Repr a;
    if (c->ok && !c->dirty)
        snprintf(buf, size, "the end of the domain of the %s partition for L/R0 = %s", c->law.table->name,
                 tk_repr(c->s.par.L / c->s.par.R0, a));
    else
        snprintf(buf, size, "pi/2");
    return buf;
}

static void set_phi(Instance *c, double v)
{
    char msg[640], dom[160];
    Repr a, b, d;
    if (-c->limit <= v && v <= c->limit) { /* false for NaN */
        c->s.phi = v;
        c->s.rejected &= ~(unsigned)R_PHI;
        c->fresh = 0;
    } else if (isnan(v) || isinf(v)) {
        snprintf(msg, sizeof msg, "phi = %s rad rejected: not a finite number (phi stays %s)", tk_repr(v, a),
                 tk_repr(c->s.phi, b));
        reject(c, R_PHI, msg);
    } else {
        snprintf(msg, sizeof msg, "phi = %s rad rejected: |phi| exceeds %s rad, %s (phi stays %s)", tk_repr(v, a),
                 tk_repr(c->limit, d), domain_text(c, dom, sizeof dom), tk_repr(c->s.phi, b));
        reject(c, R_PHI, msg);
    }
}

static void set_parameter(Instance *c, fmi2ValueReference vr, double v)
{
    double *slot = vr == VR_P ? &c->s.par.p : vr == VR_R0 ? &c->s.par.R0 : vr == VR_L ? &c->s.par.L
                 : &c->s.par.phi_reg;
    unsigned what = vr == VR_P ? R_P : vr == VR_R0 ? R_R0 : vr == VR_L ? R_L : R_PHIREG;
    const char *name = VAR_NAME[vr], *unit = vr == VR_P ? "Pa" : vr == VR_PHIREG ? "rad" : "m";
    char msg[640];
    Repr a, b;
    if (c->s.mode == MODE_STEP) {
        snprintf(msg, sizeof msg, "%s = %s %s rejected: %s is a fixed parameter, it cannot change after "
                 "initialization (%s stays %s)", name, tk_repr(v, a), unit, name, name, tk_repr(*slot, b));
        log_msg(c, fmi2Error, msg);
    } else if (!(isfinite(v) && v > 0.0)) {
        snprintf(msg, sizeof msg, "%s = %s %s rejected: it must be a finite number > 0 (%s stays %s)", name,
                 tk_repr(v, a), unit, name, tk_repr(*slot, b));
        reject(c, what, msg);
    } else {
        *slot = v;
        c->s.rejected &= ~what;
        invalidate(c);
    }
}

/* ------------------------------------------------------------------ life cycle */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Instance *c;
    const char *name = instanceName ? instanceName : "";
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    (void)fmuResourceLocation; /* the tables are compiled in */
    (void)visible;
    if (fmuType != fmi2CoSimulation) {
        if (logger)
            logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: TubeKinkNative is a co-simulation FMU (fmuType must be fmi2CoSimulation)");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, tk_guid) != 0) {
        if (logger)
            logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: the GUID does not match this TubeKinkNative binary's");
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->name = (char *)malloc(strlen(name) + 1);
    if (!c->name) {
        free(c);
        return NULL;
    }
    strcpy(c->name, name);
    c->logger = logger;
    c->env = functions ? functions->componentEnvironment : NULL;
    c->logging_on = loggingOn == fmi2True;
    init_state(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!c)
        return;
    free(c->name);
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *c = (Instance *)comp;
    size_t i;
    int k;
    if (!c)
        return fmi2Error;
    c->logging_on = loggingOn == fmi2True;
    c->filter = nCategories > 0;
    c->categories = 0;
    for (i = 0; i < nCategories && categories; i++)
        for (k = 0; k < N_CAT; k++)
            if (categories[i] && strcmp(categories[i], CATEGORY[k]) == 0)
                c->categories |= 1u << k;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *c = (Instance *)comp;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!c)
        return fmi2Error;
    c->last_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!c)
        return fmi2Error;
    c->s.mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!c)
        return fmi2Error;
    if (c->dirty)
        configure(c);
    c->s.mode = MODE_STEP;
    if (c->ok && !(-c->limit <= c->s.phi && c->s.phi <= c->limit)) {
        char msg[640], dom[160];
        Repr a, b;
        double bad = c->s.phi;
        c->s.phi = 0.0;
        c->fresh = 0;
        snprintf(msg, sizeof msg, "phi = %s rad rejected at initialization: |phi| exceeds %s rad, %s "
                 "(phi set to 0.0)", tk_repr(bad, a), tk_repr(c->limit, b), domain_text(c, dom, sizeof dom));
        reject(c, R_PHI, msg);
    }
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) { return comp ? fmi2OK : fmi2Error; }

fmi2Status fmi2Reset(fmi2Component comp)
{
    Instance *c = (Instance *)comp;
    if (!c)
        return fmi2Error;
    init_state(c); /* a new instance: defaults, instantiated mode, nothing pending */
    return fmi2OK;
}

/* ------------------------------------------------------------------ get and set */

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Instance *c = (Instance *)comp;
    size_t i;
    if (!c || (nvr && (!vr || !value)))
        return fmi2Error;
    for (i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        double v = value[i];
        if (r == VR_PHI) {
            if (-c->limit <= v && v <= c->limit) { /* the hot path */
                c->s.phi = v;
                c->s.rejected &= ~(unsigned)R_PHI;
                c->fresh = 0;
            } else {
                set_phi(c, v);
            }
        } else if (r == VR_P || r == VR_R0 || r == VR_L || r == VR_PHIREG) {
            set_parameter(c, r, v);
        } else {
            char msg[640];
            Repr a;
            if (r >= VR_M && r <= VR_DMDPHI)
                snprintf(msg, sizeof msg, "%s = %s rejected: %s is an output, it cannot be set", VAR_NAME[r],
                         tk_repr(v, a), VAR_NAME[r]);
            else
                snprintf(msg, sizeof msg, "fmi2SetReal: TubeKink has no Real variable with valueReference %u "
                         "(value %s ignored)", r, tk_repr(v, a));
            log_msg(c, fmi2Error, msg);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Instance *c = (Instance *)comp;
    size_t i;
    if (!c || (nvr && (!vr || !value)))
        return fmi2Error;
    for (i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        if (r >= VR_M && r <= VR_DMDPHI) {
            outputs(c);
            value[i] = c->out[r - VR_M];
        } else if (r == VR_PHI) {
            value[i] = c->s.phi;
        } else if (r == VR_P) {
            value[i] = c->s.par.p;
        } else if (r == VR_R0) {
            value[i] = c->s.par.R0;
        } else if (r == VR_L) {
            value[i] = c->s.par.L;
        } else if (r == VR_PHIREG) {
            value[i] = c->s.par.phi_reg;
        } else {
            char msg[200];
            snprintf(msg, sizeof msg, "fmi2GetReal: TubeKink has no Real variable with valueReference %u "
                     "(returned 0.0)", r);
            log_msg(c, fmi2Error, msg);
            value[i] = 0.0;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    Instance *c = (Instance *)comp;
    size_t i;
    if (!c || (nvr && (!vr || !value)))
        return fmi2Error;
    for (i = 0; i < nvr; i++) {
        char msg[400];
        int v = value[i];
        if (vr[i] != VR_PARTITION) {
            snprintf(msg, sizeof msg, "fmi2SetInteger: TubeKink has no Integer variable with valueReference %u "
                     "(value %d ignored)", vr[i], v);
            log_msg(c, fmi2Error, msg);
        } else if (c->s.mode == MODE_STEP) {
            snprintf(msg, sizeof msg, "partition = %d rejected: partition is a fixed parameter, it cannot change "
                     "after initialization (partition stays %d)", v, c->s.par.partition);
            log_msg(c, fmi2Error, msg);
        } else if (v < 0 || v > 2) {
            snprintf(msg, sizeof msg, "partition = %d rejected: it must be 0 (minimum-energy), 1 (straight) or "
                     "2 (wrinkled) (partition stays %d)", v, c->s.par.partition);
            reject(c, R_PARTITION, msg);
        } else {
            c->s.par.partition = v;
            c->s.rejected &= ~(unsigned)R_PARTITION;
            invalidate(c);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    Instance *c = (Instance *)comp;
    size_t i;
    if (!c || (nvr && (!vr || !value)))
        return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] == VR_PARTITION) {
            value[i] = c->s.par.partition;
        } else {
            char msg[200];
            snprintf(msg, sizeof msg, "fmi2GetInteger: TubeKink has no Integer variable with valueReference %u "
                     "(returned 0)", vr[i]);
            log_msg(c, fmi2Error, msg);
            value[i] = 0;
        }
    }
    return fmi2OK;
}

static fmi2Status no_such_type(Instance *c, const char *what, const fmi2ValueReference vr[], size_t nvr)
{
    char msg[640], list[512];
    if (!c)
        return fmi2Error;
    snprintf(msg, sizeof msg, "%s (valueReferences %s)", what, vr_list(list, sizeof list, vr, nvr));
    log_msg(c, fmi2Error, msg);
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    (void)value;
    return no_such_type((Instance *)comp, "fmi2SetBoolean: TubeKink has no Boolean variables", vr, nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    size_t i;
    for (i = 0; value && i < nvr; i++)
        value[i] = fmi2False;
    return no_such_type((Instance *)comp, "fmi2GetBoolean: TubeKink has no Boolean variables", vr, nvr);
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    (void)value;
    return no_such_type((Instance *)comp, "fmi2SetString: TubeKink has no String variables", vr, nvr);
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    size_t i;
    for (i = 0; value && i < nvr; i++)
        value[i] = "";
    return no_such_type((Instance *)comp, "fmi2GetString: TubeKink has no String variables", vr, nvr);
}

/* ------------------------------------------------------------------ directional derivatives */

static int known_index(fmi2ValueReference r)
{
    return r == VR_PHI ? TK_D_PHI : r == VR_P ? TK_D_P : r == VR_R0 ? TK_D_R0 : r == VR_L ? TK_D_L
         : r == VR_PHIREG ? TK_D_PHIREG : -1;
}

/* Unknowns: the outputs; knowns: phi and the Real parameters (the InitialUnknowns'
 * dependencies).  Exact derivatives of the table's polynomials, at the current phi. */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    Instance *c = (Instance *)comp;
    double d[TK_NOUT][TK_NKNOWN];
    char msg[300];
    size_t i, j;
    if (!c || (nUnknown && (!vUnknown_ref || !dvUnknown)) || (nKnown && (!vKnown_ref || !dvKnown)))
        return fmi2Error;
    for (i = 0; i < nUnknown; i++)
        if (!(vUnknown_ref[i] >= VR_M && vUnknown_ref[i] <= VR_DMDPHI)) {
            snprintf(msg, sizeof msg, "fmi2GetDirectionalDerivative: valueReference %u is not an output of TubeKink "
                     "(the unknowns must be outputs: 1 to 6)", vUnknown_ref[i]);
            log_msg(c, fmi2Error, msg);
            return fmi2Error;
        }
    for (j = 0; j < nKnown; j++)
        if (known_index(vKnown_ref[j]) < 0) {
            snprintf(msg, sizeof msg, "fmi2GetDirectionalDerivative: valueReference %u is neither the input phi nor "
                     "a Real parameter of TubeKink (the knowns must be phi, p, R0, L or phi_reg: 0, 7, 8, 9, 11)",
                     vKnown_ref[j]);
            log_msg(c, fmi2Error, msg);
            return fmi2Error;
        }
    if (c->dirty)
        configure(c);
    if (c->ok)
        tk_partials(&c->law, c->s.phi, d);
    else
        memset(d, 0, sizeof d); /* the outputs are 0 */
    for (i = 0; i < nUnknown; i++) {
        int u = (int)vUnknown_ref[i] - VR_M;
        double sum = 0.0;
        for (j = 0; j < nKnown; j++)
            if (dvKnown[j] != 0.0)
                sum += d[u][known_index(vKnown_ref[j])] * dvKnown[j];
        dvUnknown[i] = sum;
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------ co-simulation */

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint)
{
    Instance *c = (Instance *)comp;
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    if (!c)
        return fmi2Error;
    if (c->s.rejected || c->s.mode != MODE_STEP) {
        if (c->s.mode != MODE_STEP)
            log_msg(c, fmi2Error, "fmi2DoStep rejected: called before fmi2ExitInitializationMode");
    } else if (!(communicationStepSize >= 0.0)) {
        char msg[200];
        Repr a;
        snprintf(msg, sizeof msg, "fmi2DoStep rejected: communicationStepSize = %s s must be >= 0",
                 tk_repr(communicationStepSize, a));
        log_msg(c, fmi2Error, msg);
    } else {
        c->last_time = currentCommunicationPoint + communicationStepSize;
        c->terminated = 0;
        return fmi2OK;
    }
    c->last_time = currentCommunicationPoint;
    c->terminated = 1;
    return fmi2Discard;
}

static fmi2Status unsupported(fmi2Component comp, const char *what)
{
    Instance *c = (Instance *)comp;
    char msg[300];
    if (c) {
        snprintf(msg, sizeof msg, "%s: not supported by TubeKink", what);
        log_msg(c, fmi2Error, msg);
    }
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(comp, "fmi2SetRealInputDerivatives (canInterpolateInputs=\"false\")");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(comp, "fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder=\"0\")");
}

fmi2Status fmi2CancelStep(fmi2Component comp)
{
    return unsupported(comp, "fmi2CancelStep (fmi2DoStep never returns fmi2Pending)");
}

static fmi2Status no_status(fmi2Component comp, const char *what, int kind)
{
    Instance *c = (Instance *)comp;
    char msg[200];
    if (!c)
        return fmi2Error;
    snprintf(msg, sizeof msg, "%s: status kind %d is not available from TubeKink", what, kind);
    log_msg(c, fmi2Discard, msg);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value)
{
    (void)value;
    return no_status(comp, "fmi2GetStatus", (int)s);
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *c = (Instance *)comp;
    if (c && value && s == fmi2LastSuccessfulTime) {
        *value = c->last_time;
        return fmi2OK;
    }
    return no_status(comp, "fmi2GetRealStatus", (int)s);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)value;
    return no_status(comp, "fmi2GetIntegerStatus", (int)s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *c = (Instance *)comp;
    if (c && value && s == fmi2Terminated) {
        *value = c->terminated ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return no_status(comp, "fmi2GetBooleanStatus", (int)s);
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value)
{
    (void)value;
    return no_status(comp, "fmi2GetStringStatus", (int)s);
}

/* ------------------------------------------------------------------ FMU state */

static fmi2Status bad_state(Instance *c, const char *what)
{
    char msg[300];
    snprintf(msg, sizeof msg, "%s: not a TubeKinkNative state; state unchanged", what);
    log_msg(c, fmi2Error, msg);
    return fmi2Error;
}

static int state_ok(const State *s)
{
    const TkParams *p = &s->par;
    return s->magic == STATE_MAGIC && s->size == sizeof *s && p->partition >= 0 && p->partition <= 2
        && isfinite(p->p) && p->p > 0.0 && isfinite(p->R0) && p->R0 > 0.0 && isfinite(p->L) && p->L > 0.0
        && isfinite(p->phi_reg) && p->phi_reg > 0.0 && fabs(s->phi) <= TK_HALF_PI
        && s->mode >= MODE_INSTANTIATED && s->mode <= MODE_STEP && (s->rejected & ~(unsigned)R_ALL) == 0;
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    Instance *c = (Instance *)comp;
    State *s;
    if (!c || !FMUstate)
        return fmi2Error;
    s = *FMUstate ? (State *)*FMUstate : (State *)malloc(sizeof *s);
    if (!s)
        return fmi2Error;
    memset(s, 0, sizeof *s);
    s->magic = STATE_MAGIC;
    s->size = sizeof *s;
    s->par = c->s.par;
    s->phi = c->s.phi;
    s->mode = c->s.mode;
    s->rejected = c->s.rejected;
    *FMUstate = s;
    return fmi2OK;
}

/* As slave.py's _set_fmu_state: the parameters, phi, the mode and the pending rejections. */
fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate)
{
    Instance *c = (Instance *)comp;
    const State *s = (const State *)FMUstate;
    const TkParams *p;
    if (!c)
        return fmi2Error;
    if (!s || !state_ok(s))
        return bad_state(c, "fmi2SetFMUstate");
    p = &s->par;
    if (p->p != c->s.par.p || p->R0 != c->s.par.R0 || p->L != c->s.par.L || p->partition != c->s.par.partition
        || p->phi_reg != c->s.par.phi_reg) {
        c->s.par = *p;
        c->dirty = 1;
    }
    c->s.phi = s->phi;
    c->s.mode = s->mode;
    c->s.rejected = s->rejected;
    c->fresh = 0;
    if (c->dirty) {
        configure(c);
        c->s.rejected = s->rejected;
    }
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate)
{
    if (!comp || !FMUstate)
        return fmi2Error;
    free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size)
{
    (void)FMUstate;
    if (!comp || !size)
        return fmi2Error;
    *size = sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    Instance *c = (Instance *)comp;
    if (!c || !serializedState)
        return fmi2Error;
    if (!FMUstate || !state_ok((const State *)FMUstate) || size < sizeof(State))
        return bad_state(c, "fmi2SerializeFMUstate");
    memcpy(serializedState, FMUstate, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    Instance *c = (Instance *)comp;
    State tmp;
    if (!c || !FMUstate)
        return fmi2Error;
    if (!serializedState || size != sizeof tmp)
        return bad_state(c, "fmi2DeSerializeFMUstate");
    memcpy(&tmp, serializedState, sizeof tmp);
    if (!state_ok(&tmp))
        return bad_state(c, "fmi2DeSerializeFMUstate");
    if (!*FMUstate) {
        *FMUstate = malloc(sizeof tmp);
        if (!*FMUstate)
            return fmi2Error;
    }
    memcpy(*FMUstate, &tmp, sizeof tmp);
    return fmi2OK;
}
