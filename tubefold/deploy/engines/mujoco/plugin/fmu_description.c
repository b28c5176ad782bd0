/* fmu_description.c: read an FMI 2.0 modelDescription.xml (fmu_description.h). */
#define _POSIX_C_SOURCE 200809L
#include "fmu_description.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_DEPTH 64
#define MAX_ATTRIBUTES 64
#define NAME_LEN 64

typedef struct {
    const char *name[MAX_ATTRIBUTES];
    const char *value[MAX_ATTRIBUTES];
    int n;
} Attributes;

static const char *attribute(const Attributes *a, const char *name)
{
    int i;
    for (i = 0; i < a->n; i++)
        if (strcmp(a->name[i], name) == 0)
            return a->value[i];
    return NULL;
}

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

/* Append code point u to *out as UTF-8. */
static void put_utf8(char **out, unsigned long u)
{
    char *o = *out;
    if (u < 0x80) {
        *o++ = (char)u;
    } else if (u < 0x800) {
        *o++ = (char)(0xC0 | (u >> 6));
        *o++ = (char)(0x80 | (u & 0x3F));
    } else if (u < 0x10000) {
        *o++ = (char)(0xE0 | (u >> 12));
        *o++ = (char)(0x80 | ((u >> 6) & 0x3F));
        *o++ = (char)(0x80 | (u & 0x3F));
    } else {
        *o++ = (char)(0xF0 | (u >> 18));
        *o++ = (char)(0x80 | ((u >> 12) & 0x3F));
        *o++ = (char)(0x80 | ((u >> 6) & 0x3F));
        *o++ = (char)(0x80 | (u & 0x3F));
    }
    *out = o;
}

/* Decode the entities of [s, end) in place (the result is never longer); NUL-terminated.
 * Returns 0, or -1 for an unknown or malformed entity. */
static int decode(char *s, char *end)
{
    static const struct { const char *name; char c; } named[] = {
        {"lt;", '<'}, {"gt;", '>'}, {"amp;", '&'}, {"quot;", '"'}, {"apos;", '\''}};
    char *in = s, *out = s;
    while (in < end) {
        if (*in != '&') {
            *out++ = *in++;
            continue;
        }
        in++;
        if (*in == '#') {
            char *stop;
            unsigned long u = in[1] == 'x' ? strtoul(in + 2, &stop, 16) : strtoul(in + 1, &stop, 10);
            if (stop >= end || *stop != ';' || u == 0 || u > 0x10FFFF)
                return -1;
            put_utf8(&out, u);
            in = stop + 1;
        } else {
            size_t k;
            for (k = 0; k < sizeof named / sizeof named[0]; k++) {
                size_t len = strlen(named[k].name);
                if ((size_t)(end - in) >= len && strncmp(in, named[k].name, len) == 0) {
                    *out++ = named[k].c;
                    in += len;
                    break;
                }
            }
            if (k == sizeof named / sizeof named[0])
                return -1;
        }
    }
    *out = '\0';
    return 0;
}

typedef struct {
    FmuDescription *d;
    int in_variable; /* the last ScalarVariable's depth, 0: none open */
    char *err;
    size_t errlen;
} Reader;

static int flag(const Attributes *a, const char *name)
{
    const char *v = attribute(a, name);
    return v && (strcmp(v, "true") == 0 || strcmp(v, "1") == 0);
}

static int read_interface(FmuInterface *it, const Attributes *a, Reader *r, const char *element)
{
    const char *id = attribute(a, "modelIdentifier");
    if (!id || !*id) {
        snprintf(r->err, r->errlen, "<%s> has no modelIdentifier", element);
        return -1;
    }
    free(it->identifier);
    it->identifier = strdup(id);
    it->can_get_and_set_state = flag(a, "canGetAndSetFMUstate");
    it->can_serialize_state = flag(a, "canSerializeFMUstate");
    it->once_per_process = flag(a, "canBeInstantiatedOnlyOncePerProcess");
    it->variable_step = flag(a, "canHandleVariableCommunicationStepSize");
    it->completed_step_not_needed = flag(a, "completedIntegratorStepNotNeeded");
    return it->identifier ? 0 : -1;
}

/* One start tag: name, its attributes, its depth (root: 1) and its parent's name. */
static int element(Reader *r, const char *name, const Attributes *a, int depth, const char *parent)
{
    FmuDescription *d = r->d;
    if (depth == 1) {
        const char *v;
        if (strcmp(name, "fmiModelDescription") != 0) {
            snprintf(r->err, r->errlen, "the root element is <%s>, not <fmiModelDescription>", name);
            return -1;
        }
        v = attribute(a, "fmiVersion");
        snprintf(d->fmi_version, sizeof d->fmi_version, "%s", v ? v : "");
        d->guid = strdup((v = attribute(a, "guid")) ? v : "");
        d->model_name = strdup((v = attribute(a, "modelName")) ? v : "");
        v = attribute(a, "numberOfEventIndicators");
        d->event_indicators = v ? atoi(v) : 0;
        return d->guid && d->model_name ? 0 : -1;
    }
    if (depth == 2 && strcmp(name, "ModelExchange") == 0)
        return read_interface(&d->me, a, r, name);
    if (depth == 2 && strcmp(name, "CoSimulation") == 0)
        return read_interface(&d->cs, a, r, name);
    if (depth == 3 && strcmp(name, "ScalarVariable") == 0 && strcmp(parent, "ModelVariables") == 0) {
        const char *nm = attribute(a, "name"), *vr = attribute(a, "valueReference");
        const char *c = attribute(a, "causality"), *v = attribute(a, "variability");
        FmuVariable *var, *grown;
        char *stop;
        if (!nm || !vr) {
            snprintf(r->err, r->errlen, "ScalarVariable %d has no name or valueReference", d->n_variables + 1);
            return -1;
        }
        grown = realloc(d->variables, (size_t)(d->n_variables + 1) * sizeof *grown);
        if (!grown)
            return -1;
        d->variables = grown;
        var = &d->variables[d->n_variables++];
        memset(var, 0, sizeof *var);
        var->type = FMU_UNKNOWN_TYPE;
        var->value_reference = (unsigned)strtoul(vr, &stop, 10);
        var->name = strdup(nm);
        snprintf(var->causality, sizeof var->causality, "%s", c ? c : "local");
        snprintf(var->variability, sizeof var->variability, "%s", v ? v : "continuous");
        r->in_variable = depth;
        if (!var->name)
            return -1;
        if (*stop || !*vr) {
            snprintf(r->err, r->errlen, "ScalarVariable '%s' has valueReference '%s'", nm, vr);
            return -1;
        }
        return 0;
    }
    if (r->in_variable && depth == r->in_variable + 1 && strcmp(parent, "ScalarVariable") == 0) {
        static const char *types[] = {"Real", "Integer", "Boolean", "String", "Enumeration"};
        FmuVariable *var = &d->variables[d->n_variables - 1];
        int k;
        for (k = 0; k < 5; k++)
            if (strcmp(name, types[k]) == 0 && var->type == FMU_UNKNOWN_TYPE)
                var->type = (FmuType)k;
        if (var->type == FMU_REAL) {
            const char *lo = attribute(a, "min"), *hi = attribute(a, "max");
            char *stop;
            if (lo) {
                var->min = strtod(lo, &stop);
                var->has_min = stop != lo && *stop == '\0';
            }
            if (hi) {
                var->max = strtod(hi, &stop);
                var->has_max = stop != hi && *stop == '\0';
            }
        }
        return 0;
    }
    if (depth == 4 && strcmp(name, "Unknown") == 0 && strcmp(parent, "Derivatives") == 0)
        d->continuous_states++;
    return 0;
}

/* Walk the document in buf (NUL-terminated, modified in place). */
static int parse(char *buf, Reader *r)
{
    char stack[MAX_DEPTH][NAME_LEN];
    int depth = 0;
    char *p = buf;
    while (*p) {
        if (*p != '<') {
            p++;
            continue;
        }
        if (strncmp(p, "<!--", 4) == 0 || strncmp(p, "<?", 2) == 0 || strncmp(p, "<![CDATA[", 9) == 0) {
            const char *close = p[1] == '?' ? "?>" : (p[2] == '-' ? "-->" : "]]>");
            char *q = strstr(p + 2, close);
            if (!q)
                goto malformed;
            p = q + strlen(close);
        } else if (p[1] == '!') { /* DOCTYPE, with an internal subset in [ ] */
            int brackets = 0;
            for (p += 2; *p && (*p != '>' || brackets); p++)
                brackets += (*p == '[') - (*p == ']');
            if (!*p)
                goto malformed;
            p++;
        } else if (p[1] == '/') {
            if (depth == 0)
                goto malformed;
            if (r->in_variable == depth)
                r->in_variable = 0;
            depth--;
            p = strchr(p, '>');
            if (!p)
                goto malformed;
            p++;
        } else {
            Attributes a;
            char name[NAME_LEN];
            size_t len = 0;
            int closed = 0;
            p++;
            while (*p && !is_space(*p) && *p != '/' && *p != '>') {
                if (len + 1 < NAME_LEN)
                    name[len++] = *p;
                p++;
            }
            name[len] = '\0';
            a.n = 0;
            for (;;) {
                char *an, *value, quote;
                while (is_space(*p))
                    p++;
                if (*p == '>') {
                    p++;
                    break;
                }
                if (p[0] == '/' && p[1] == '>') {
                    p += 2;
                    closed = 1;
                    break;
                }
                if (!*p)
                    goto malformed;
                an = p;
                while (*p && *p != '=' && !is_space(*p) && *p != '>')
                    p++;
                if (*p == '\0')
                    goto malformed;
                {
                    char *name_end = p;
                    while (is_space(*p))
                        p++;
                    if (*p != '=')
                        goto malformed;
                    *name_end = '\0';
                }
                p++;
                while (is_space(*p))
                    p++;
                quote = *p;
                if (quote != '"' && quote != '\'')
                    goto malformed;
                value = ++p;
                p = strchr(p, quote);
                if (!p)
                    goto malformed;
                if (decode(value, p) != 0) {
                    snprintf(r->err, r->errlen, "malformed entity in attribute '%s' of <%s>", an, name);
                    return -1;
                }
                p++;
                if (a.n < MAX_ATTRIBUTES) {
                    a.name[a.n] = an;
                    a.value[a.n++] = value;
                }
            }
            if (depth + 1 >= MAX_DEPTH)
                goto malformed;
            if (element(r, name, &a, depth + 1, depth ? stack[depth - 1] : "") != 0)
                return -1;
            if (!closed)
                memcpy(stack[depth++], name, NAME_LEN);
            else if (r->in_variable == depth + 1)
                r->in_variable = 0;
        }
    }
    if (depth != 0)
        goto malformed;
    return 0;
malformed:
    snprintf(r->err, r->errlen, "malformed XML near byte %ld", (long)(p ? p - buf : -1));
    return -1;
}

int fmu_description_read(const char *path, FmuDescription *d, char *err, size_t errlen)
{
    FILE *f = fopen(path, "rb");
    char *buf, msg[512];
    long len;
    Reader r;
    int rc;
    memset(d, 0, sizeof *d);
    if (!f) {
        snprintf(err, errlen, "cannot read %s", path);
        return -1;
    }
    if (fseek(f, 0, SEEK_END) != 0 || (len = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0
        || !(buf = malloc((size_t)len + 1))) {
        fclose(f);
        snprintf(err, errlen, "cannot read %s", path);
        return -1;
    }
    if (fread(buf, 1, (size_t)len, f) != (size_t)len) {
        fclose(f);
        free(buf);
        snprintf(err, errlen, "cannot read %s", path);
        return -1;
    }
    fclose(f);
    buf[len] = '\0';
    msg[0] = '\0';
    r.d = d;
    r.in_variable = 0;
    r.err = msg;
    r.errlen = sizeof msg;
    rc = parse(buf, &r);
    free(buf);
    if (rc == 0 && !d->guid) {
        snprintf(msg, sizeof msg, "no <fmiModelDescription> element");
        rc = -1;
    }
    if (rc != 0) {
        snprintf(err, errlen, "%s: %s", path, msg[0] ? msg : "out of memory");
        fmu_description_free(d);
    }
    return rc;
}

void fmu_description_free(FmuDescription *d)
{
    int i;
    for (i = 0; i < d->n_variables; i++)
        free(d->variables[i].name);
    free(d->variables);
    free(d->guid);
    free(d->model_name);
    free(d->me.identifier);
    free(d->cs.identifier);
    memset(d, 0, sizeof *d);
}

const FmuVariable *fmu_description_find(const FmuDescription *d, const char *name)
{
    int i;
    for (i = 0; i < d->n_variables; i++)
        if (strcmp(d->variables[i].name, name) == 0)
            return &d->variables[i];
    return NULL;
}

const char *fmu_type_name(FmuType t)
{
    static const char *names[] = {"Real", "Integer", "Boolean", "String", "Enumeration", "unknown"};
    return names[t];
}
