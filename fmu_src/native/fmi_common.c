/* fmi_common.c: the log categories and the variable-table checks of the FMI layers (fmi_common.h). */
#include "fmi_common.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

const char *const fmi_categories[N_CATEGORIES] = {"logStatusWarning", "logStatusDiscard", "logStatusError",
                                                  "logStatusFatal", "logEvents", "logAll"};

int fmi_category_index(const char *name)
{
    int k;
    for (k = 0; name && k < N_CATEGORIES; k++)
        if (strcmp(name, fmi_categories[k]) == 0)
            return k;
    return -1;
}

int fmi_message_category(const char *category, Status status)
{
    int k = fmi_category_index(category);
    if (k >= 0)
        return k;
    switch (status) {
    case STATUS_WARNING: return CAT_WARNING;
    case STATUS_DISCARD: return CAT_DISCARD;
    case STATUS_ERROR: return CAT_ERROR;
    case STATUS_FATAL: return CAT_FATAL;
    default: return CAT_ALL;
    }
}

int fmi_readable(unsigned vr, VariableType type, const char *type_name, const ModelLog *log)
{
    if (vr >= N_VARIABLES) {
        log->log(log->env, STATUS_ERROR, NULL, "no variable with valueReference %u", vr);
        return 0;
    }
    if (model_variables[vr].type != type) {
        log->log(log->env, STATUS_ERROR, NULL, "%s (valueReference %u) is not a%s variable", model_variables[vr].name,
                 vr, type_name);
        return 0;
    }
    return 1;
}

int fmi_settable(unsigned vr, VariableType type, const char *type_name, int initialized, int continuous_time,
                 const char *state, const ModelLog *log)
{
    const VariableInfo *v;
    if (!fmi_readable(vr, type, type_name, log))
        return 0;
    v = &model_variables[vr];
    if (v->causality == CAUSALITY_OUTPUT || v->causality == CAUSALITY_LOCAL) {
        log->log(log->env, STATUS_ERROR, NULL, "%s is %s; it cannot be set", v->name,
                 v->causality == CAUSALITY_OUTPUT ? "an output" : "a calculated local variable");
        return 0;
    }
    if (v->causality == CAUSALITY_PARAMETER && v->variability == VARIABILITY_FIXED && initialized) {
        log->log(log->env, STATUS_ERROR, NULL, "illegal call sequence: %s is a fixed parameter; it cannot change "
                 "after initialization (in %s)", v->name, state);
        return 0;
    }
    if (continuous_time && !(v->causality == CAUSALITY_INPUT && v->variability == VARIABILITY_CONTINUOUS)) {
        log->log(log->env, STATUS_ERROR, NULL, "illegal call sequence: only continuous inputs can be set in %s, "
                 "not %s", state, v->name);
        return 0;
    }
    return 1;
}

int fmi_real_value(unsigned vr, double value, const ModelLog *log)
{
    const VariableInfo *v = &model_variables[vr];
    char a[32], b[32], d[32];
    if (!isfinite(value)) {
        log->log(log->env, STATUS_ERROR, NULL, "%s = %s %s rejected: not a finite number (%s unchanged)", v->name,
                 model_repr(value, a), v->unit, v->name);
        return 0;
    }
    if (v->causality == CAUSALITY_PARAMETER && v->bounded && !(v->min <= value && value <= v->max)) {
        log->log(log->env, STATUS_ERROR, NULL, "%s = %s %s rejected: outside its range [%s, %s] %s (%s unchanged)",
                 v->name, model_repr(value, a), v->unit, model_repr(v->min, b), model_repr(v->max, d), v->unit,
                 v->name);
        return 0;
    }
    return 1;
}

/* Decimal text of v (not "%lld": not every C library of the platforms formats it). */
static const char *integer_text(long long v, char buf[24])
{
    char digits[24];
    unsigned long long u = v < 0 ? 0ull - (unsigned long long)v : (unsigned long long)v;
    int n = 0, i = 0;
    do {
        digits[n++] = (char)('0' + (int)(u % 10u));
        u /= 10u;
    } while (u);
    if (v < 0)
        buf[i++] = '-';
    while (n)
        buf[i++] = digits[--n];
    buf[i] = '\0';
    return buf;
}

int fmi_integer_value(unsigned vr, long long value, const ModelLog *log)
{
    const VariableInfo *v = &model_variables[vr];
    char a[24];
    if (v->bounded && !(v->min <= (double)value && (double)value <= v->max)) {
        log->log(log->env, STATUS_ERROR, NULL, "%s = %s rejected: outside its range [%d, %d] (%s unchanged)",
                 v->name, integer_text(value, a), (int)v->min, (int)v->max, v->name);
        return 0;
    }
    return 1;
}

int fmi_no_variables(const char *type_name, size_t nvr, unsigned first_vr, const ModelLog *log)
{
    if (nvr == 0)
        return 1;
    log->log(log->env, STATUS_ERROR, NULL, "no %s variable with valueReference %u (" MODEL_NAME " has none)",
             type_name, first_vr);
    return 0;
}

static void silent(void *env, Status status, const char *category, const char *format, ...)
{
    (void)env, (void)status, (void)category, (void)format;
}

void fmi_model_reset(Model *m)
{
    static const ModelLog quiet = {silent, NULL}; /* the setters take any start value in silence */
    unsigned vr;
    memset(m, 0, model_size());
    for (vr = 0; vr < N_VARIABLES; vr++) {
        const VariableInfo *v = &model_variables[vr];
        if (v->causality != CAUSALITY_PARAMETER && v->causality != CAUSALITY_INPUT)
            continue;
        if (v->type == TYPE_REAL)
            model_set_real(m, vr, v->start, &quiet);
        else
            model_set_integer(m, vr, (int)v->start, &quiet);
    }
}

Model *fmi_model_new(void)
{
    Model *m = (Model *)malloc(model_size());
    if (m)
        fmi_model_reset(m);
    return m;
}

int fmi_finite_states(const double x[], size_t n, const ModelLog *log)
{
    size_t i;
    char a[32];
    for (i = 0; i < n; i++)
        if (!isfinite(x[i])) {
            log->log(log->env, STATUS_ERROR, NULL, "continuous state %u = %s rejected: not a finite number "
                     "(the states unchanged)", (unsigned)i, model_repr(x[i], a));
            return 0;
        }
    return 1;
}

/* ------------------------------------------------------------------ FMU states */

uint32_t fmi_state_magic(uint32_t layer_magic)
{
    const char *c;
    uint32_t h = layer_magic; /* FNV-1a over the model's name, from the layer's magic */
    for (c = MODEL_NAME; *c; c++)
        h = (h ^ (uint32_t)(unsigned char)*c) * 16777619u;
    return h;
}

size_t fmi_state_size(size_t header_size)
{
    return header_size + model_state_size();
}

static unsigned char *state_block(void *state, size_t size, const ModelLog *log)
{
    unsigned char *block = state ? (unsigned char *)state : (unsigned char *)malloc(size);
    if (!block)
        log->log(log->env, STATUS_ERROR, NULL, "out of memory");
    return block;
}

int fmi_state_save(void **state, uint32_t layer_magic, void *header, size_t header_size, const Model *m,
                   const ModelLog *log)
{
    FmiStateTag tag;
    unsigned char *block = state_block(*state, fmi_state_size(header_size), log);
    if (!block)
        return 0;
    tag.magic = fmi_state_magic(layer_magic);
    tag.size = (uint32_t)fmi_state_size(header_size);
    memcpy(header, &tag, sizeof tag);
    memcpy(block, header, header_size);
    memcpy(block + header_size, m, model_state_size());
    *state = block;
    return 1;
}

int fmi_state_tagged(const void *bytes, size_t size, uint32_t layer_magic, size_t header_size,
                     const ModelLog *log)
{
    FmiStateTag tag;
    size_t want = fmi_state_size(header_size);
    if (size != want) {
        log->log(log->env, STATUS_ERROR, NULL, "%u bytes are not an FMU state of this FMU (" MODEL_NAME
                 ": %u bytes)", (unsigned)size, (unsigned)want);
        return 0;
    }
    memcpy(&tag, bytes, sizeof tag);
    if (tag.magic != fmi_state_magic(layer_magic) || tag.size != want) {
        log->log(log->env, STATUS_ERROR, NULL, "not an FMU state of this FMU (" MODEL_NAME ")");
        return 0;
    }
    return 1;
}

/* Does every parameter and input of m hold a value its setter would take (fmi_real_value,
 * fmi_integer_value)? */
static int settable_values(Model *m, const ModelLog *log)
{
    unsigned vr;
    for (vr = 0; vr < N_VARIABLES; vr++) {
        const VariableInfo *v = &model_variables[vr];
        double x;
        int k;
        if (v->causality != CAUSALITY_PARAMETER && v->causality != CAUSALITY_INPUT)
            continue;
        if (v->type == TYPE_REAL) {
            if (model_get_real(m, vr, EVALUATE_FOLLOW, &x, log) != STATUS_OK || !isfinite(x))
                return 0;
            if (v->causality == CAUSALITY_INPUT)
                continue; /* an input beyond its range is the getters' to answer */
        } else {
            if (model_get_integer(m, vr, &k, log) != STATUS_OK)
                return 0;
            x = (double)k;
        }
        if (v->bounded && !(v->min <= x && x <= v->max))
            return 0;
    }
    return 1;
}

Status fmi_state_restore(Model *m, const unsigned char *block, size_t header_size, const ModelLog *log)
{
    const char *why = "bad header or values";
    Model *next = (Model *)malloc(model_size());
    if (!next) {
        log->log(log->env, STATUS_ERROR, NULL, "out of memory");
        return STATUS_ERROR;
    }
    fmi_model_reset(next);
    memcpy(next, block + header_size, model_state_size());
    if (settable_values(next, log) && (why = model_state_restored(next, log)) == NULL)
        memcpy(m, next, model_size());
    else
        log->log(log->env, STATUS_ERROR, NULL, "not a state of this model (%s); state unchanged", why);
    free(next);
    return why ? STATUS_ERROR : STATUS_OK;
}

int fmi_state_copy(void **state, const void *bytes, size_t size, const ModelLog *log)
{
    unsigned char *block = state_block(*state, size, log);
    if (!block)
        return 0;
    memcpy(block, bytes, size);
    *state = block;
    return 1;
}
