/* TubeKink.fmu's FMI 2.0 entry points (binaries/linux64/TubeKink.so): a C layer in front
 * of pythonfmu 0.7.0's wrapper (binaries/linux64/TubeKink_pythonfmu.so), which runs the
 * Python slave.  The wrapper returns fmi2OK from every call the slave does not raise in,
 * forwards log messages only with logging on, decodes only %20 of the resource URI and
 * keeps no FMI state machine.  This layer owns what it cannot do (fmu_src/README.md,
 * "Statuses", "Native hosts", "Unusual paths", "FMU state"):
 *
 * - the co-simulation state machine of FMI 2.0 (section 4.2.4) and its error state:
 *   every function checks the state it is called in ("illegal call sequence", fmi2Error);
 *   after any fmi2Error only the getters, the FMU state functions, fmi2SetDebugLogging,
 *   fmi2Reset and fmi2FreeInstance remain; after fmi2Fatal (a Python exception: the
 *   wrapper has freed the slave) only fmi2FreeInstance;
 * - statuses: the wrapper is instantiated with logging on and this layer's logger, which
 *   takes the worst status the slave logs during a call as the call's status (the slave
 *   logs fmi2Error for a value it refuses, fmi2Discard for inputs outside the domain);
 *   messages with fmi2Discard, fmi2Error or fmi2Fatal reach the host's logger whatever
 *   loggingOn says, the others only with logging on; fmi2SetDebugLogging with categories
 *   lets only those through;
 * - fmi2DoStep: the law has no state, so a step changes nothing but the time.  A step of
 *   inputs inside the domain (|phi| <= the domain end the slave reports after
 *   initialization, p <= its max) returns fmi2OK here, without calling into Python; any
 *   other goes to the slave, which logs why and discards it (StepFailed);
 *   fmi2LastSuccessfulTime and fmi2Terminated are this layer's;
 * - fmi2Instantiate: the GUID must be this build's (TUBEKINK_GUID, from the content); the
 *   resource URI is decoded in full (RFC 3986 percent-encoding), and the folder must hold
 *   the slave;
 * - FMU states hold this layer's state (mode, times, inputs) besides the slave's; NULL,
 *   freed or foreign states get fmi2Error; serialized states carry a header (magic, GUID,
 *   length, this layer's fields) and a CRC-32, so that other bytes get fmi2Error;
 * - at process exit, the wrapper's Python state is released from an atexit handler,
 *   before the wrapper's own static destructors run (they would touch it once freed).
 *
 * Built by fmu_src/python/build.py (the values from fmu_src/models/TubeKink/variables.py):
 *   cc -O2 -std=c99 -shared -fPIC -fvisibility=hidden -DTUBEKINK_GUID="\"{...}\"" \
 *      -DTUBEKINK_VR_PHI=0 -DTUBEKINK_VR_P=7 -DTUBEKINK_P_MAX=<p's max> \
 *      -DTUBEKINK_VR_DOMAIN=<the slave's private value reference of the domain end> \
 *      -I<FMI 2.0 headers> guard.c -o TubeKink.so -Wl,--no-as-needed -l:libdl.so.2
 * It needs libc and libdl only, and on x86_64 no glibc symbol newer than 2.14 (the dl*
 * functions bound to their first version below; no stat).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#if defined(__GLIBC__) && defined(__x86_64__)
/* glibc 2.34 moved the dl* functions into libc under a new version; their first
 * versions (libdl before 2.34, compatibility symbols since) load on every glibc */
__asm__(".symver dlopen,dlopen@GLIBC_2.2.5");
__asm__(".symver dlsym,dlsym@GLIBC_2.2.5");
__asm__(".symver dladdr,dladdr@GLIBC_2.2.5");
__asm__(".symver dlerror,dlerror@GLIBC_2.2.5");
#endif

#if !defined(TUBEKINK_GUID) || !defined(TUBEKINK_VR_PHI) || !defined(TUBEKINK_VR_P) || !defined(TUBEKINK_P_MAX) \
    || !defined(TUBEKINK_VR_DOMAIN)
#error "compile with -DTUBEKINK_GUID=\"\\\"<guid>\\\"\" -DTUBEKINK_VR_PHI -DTUBEKINK_VR_P -DTUBEKINK_P_MAX -DTUBEKINK_VR_DOMAIN"
#endif

#define MODEL "TubeKink"
#define WRAPPED_LIBRARY "TubeKink_pythonfmu.so"
#define SLAVE_SCRIPT "tubekink_slave.py"
#define STATE_MAGIC "TubeKinkFMUstate"
#define STATE_MAGIC_LEN 16
#define GUID_LEN (sizeof TUBEKINK_GUID - 1)
/* serialized: magic, GUID, payload length (8), the layer (LAYER_BYTES), payload, CRC-32 (4) */
#define LAYER_BYTES (4 + 4 + 8 * 6)
#define STATE_HEADER (STATE_MAGIC_LEN + GUID_LEN + 8 + LAYER_BYTES)
#define STATE_TRAILER 4

/* ------------------------------------------------------------------ the wrapped library */
typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2SetupExperimentTYPE *setupExperiment;
    fmi2EnterInitializationModeTYPE *enterInitializationMode;
    fmi2ExitInitializationModeTYPE *exitInitializationMode;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *getReal;
    fmi2GetIntegerTYPE *getInteger;
    fmi2GetBooleanTYPE *getBoolean;
    fmi2GetStringTYPE *getString;
    fmi2SetRealTYPE *setReal;
    fmi2SetIntegerTYPE *setInteger;
    fmi2SetBooleanTYPE *setBoolean;
    fmi2SetStringTYPE *setString;
    fmi2GetFMUstateTYPE *getFMUstate;
    fmi2SetFMUstateTYPE *setFMUstate;
    fmi2FreeFMUstateTYPE *freeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *serializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *serializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *deSerializeFMUstate;
    fmi2DoStepTYPE *doStep;
    void (*finalize)(void); /* pythonfmu's finalizePythonInterpreter, if exported */
} Wrapped;

static Wrapped api;
static int api_loaded = 0;
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;

static void release_python_state(void)
{
    /* Empties the wrapper's static std::shared_ptr<PyState> while it is alive; the
     * wrapper's destructor function resets it again later, which is then harmless. */
    if (api.finalize) api.finalize();
}

/* Load the wrapped library next to this one, once; 0 and a message on failure. */
static int load_api(char *why, size_t n)
{
    Dl_info self;
    char path[4096];
    const char *slash;
    void *lib;
    size_t dir;

    if (api_loaded) return 1;
    if (!dladdr((void *)&load_api, &self) || !self.dli_fname || !(slash = strrchr(self.dli_fname, '/'))) {
        snprintf(why, n, "cannot find the folder of " MODEL ".so");
        return 0;
    }
    dir = (size_t)(slash - self.dli_fname) + 1;
    if (dir + sizeof WRAPPED_LIBRARY > sizeof path) {
        snprintf(why, n, "the path of " MODEL ".so is too long");
        return 0;
    }
    memcpy(path, self.dli_fname, dir);
    memcpy(path + dir, WRAPPED_LIBRARY, sizeof WRAPPED_LIBRARY);
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        const char *err = dlerror();
        snprintf(why, n, "cannot load %s: %s (%s; see the FMU's documentation)", path, err ? err : "?",
                 err && strstr(err, "version") ? "this system's glibc or libstdc++ is older than pythonfmu's "
                                                 "wrapper needs"
                                               : "a native host must preload libpython");
        return 0;
    }
#define BIND(field, symbol)                                                                  \
    *(void **)(&api.field) = dlsym(lib, symbol);                                             \
    if (!api.field) {                                                                        \
        snprintf(why, n, "%s has no %s", path, symbol);                                      \
        return 0;                                                                            \
    }
    BIND(instantiate, "fmi2Instantiate")
    BIND(freeInstance, "fmi2FreeInstance")
    BIND(setupExperiment, "fmi2SetupExperiment")
    BIND(enterInitializationMode, "fmi2EnterInitializationMode")
    BIND(exitInitializationMode, "fmi2ExitInitializationMode")
    BIND(terminate, "fmi2Terminate")
    BIND(reset, "fmi2Reset")
    BIND(getReal, "fmi2GetReal")
    BIND(getInteger, "fmi2GetInteger")
    BIND(getBoolean, "fmi2GetBoolean")
    BIND(getString, "fmi2GetString")
    BIND(setReal, "fmi2SetReal")
    BIND(setInteger, "fmi2SetInteger")
    BIND(setBoolean, "fmi2SetBoolean")
    BIND(setString, "fmi2SetString")
    BIND(getFMUstate, "fmi2GetFMUstate")
    BIND(setFMUstate, "fmi2SetFMUstate")
    BIND(freeFMUstate, "fmi2FreeFMUstate")
    BIND(serializedFMUstateSize, "fmi2SerializedFMUstateSize")
    BIND(serializeFMUstate, "fmi2SerializeFMUstate")
    BIND(deSerializeFMUstate, "fmi2DeSerializeFMUstate")
    BIND(doStep, "fmi2DoStep")
#undef BIND
    *(void **)(&api.finalize) = dlsym(lib, "finalizePythonInterpreter");
    /* Stay loaded until the process ends (fmpy unloads the FMU's library after each
     * instance): the atexit handler below must still be there to run. */
    dlopen(self.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
    atexit(release_python_state);
    api_loaded = 1;
    return 1;
}

/* ------------------------------------------------------------------ states, instances */
enum {
    S_INSTANTIATED = 1 << 0,
    S_INITIALIZATION = 1 << 1,
    S_STEP_COMPLETE = 1 << 2,
    S_STEP_FAILED = 1 << 3,
    S_TERMINATED = 1 << 4,
    S_ERROR = 1 << 5, /* after fmi2Error (FMI 2.0, section 4.2.4) */
    S_FATAL = 1 << 6  /* after fmi2Fatal: the wrapper has freed the slave */
};
#define ANY_STATE (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)
#define READABLE (S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)
#define SETTABLE (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE)
#define STATUS_STATES (S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED)

static const char *state_name(int s)
{
    switch (s) {
    case S_INSTANTIATED: return "Instantiated";
    case S_INITIALIZATION: return "InitializationMode";
    case S_STEP_COMPLETE: return "StepComplete";
    case S_STEP_FAILED: return "StepFailed";
    case S_TERMINATED: return "Terminated";
    case S_ERROR: return "Error";
    default: return "Fatal";
    }
}

/* The log categories of the modelDescription (pythonfmu's); a message goes by its own
 * category, or by its status where it has none of these. */
static const char *const categories[] = {"logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal",
                                         "logAll"};
#define N_CATEGORIES (sizeof categories / sizeof categories[0])
#define CAT_ALL (N_CATEGORIES - 1)

static int category_index(const char *name)
{
    for (size_t k = 0; name && k < N_CATEGORIES; k++)
        if (strcmp(name, categories[k]) == 0) return (int)k;
    return -1;
}

/* finite: x - x is 0 for a finite x, NaN otherwise (no libm needed) */
static int is_finite(double x) { return x - x == 0.0; }

/* x as Python's repr writes it: the shortest %g that reads back as x, with ".0" where it
 * would look like an integer (the slave's and TubeKinkNative.fmu's messages write so) */
static const char *repr(double x, char buf[32])
{
    if (!is_finite(x)) return x != x ? "nan" : x > 0 ? "inf" : "-inf";
    for (int digits = 15; digits <= 17; digits++) {
        snprintf(buf, 32, "%.*g", digits, x);
        if (strtod(buf, NULL) == x) break;
    }
    if (!strpbrk(buf, ".e")) strcat(buf, ".0");
    return buf;
}

/* What this layer keeps of an instance besides the wrapper's component, and saves with
 * an FMU state: the FMI state, the times, the inputs as set and the domain. */
typedef struct {
    int32_t state;
    int32_t terminated; /* fmi2Terminated: the last step was discarded */
    double time, start_time, last_successful_time;
    double phi, p;
    double domain_end; /* |phi| the slave takes in a step; 0: not known (ask the slave) */
} Layer;

typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions host;    /* the host's callbacks */
    fmi2CallbackFunctions wrapped; /* what the wrapper gets: this layer's logger */
    char *name;
    int logging_on, filter;        /* filter: only the categories in `chosen` */
    unsigned chosen;
    const char *fn;                /* the FMI function being served (message prefix) */
    fmi2Status worst;              /* the worst status the slave logged in this call */
    Layer layer;
} Instance;

/* A message to the host's logger, if the filter lets it through; `text` is plain text
 * (no format): its '%' are doubled, as the logger reads its message as a format. */
static void deliver(Instance *g, fmi2Status status, const char *category, const char *text)
{
    char escaped[4200];
    size_t k = 0;
    int cat = category_index(category);

    if (!g->host.logger) return;
    if (cat < 0) cat = status == fmi2Warning ? 0 : status == fmi2Discard ? 1 : status == fmi2Error ? 2
                     : status == fmi2Fatal ? 3 : (int)CAT_ALL;
    if (g->filter ? !(g->chosen & ((1u << cat) | (1u << CAT_ALL))) : !(g->logging_on || status >= fmi2Discard))
        return;
    if (g->fn) {
        for (const char *p = g->fn; *p && k + 4 < sizeof escaped; p++) escaped[k++] = *p;
        escaped[k++] = ':';
        escaped[k++] = ' ';
    }
    for (const char *p = text; *p && k + 3 < sizeof escaped; p++) {
        if (*p == '%') escaped[k++] = '%';
        escaped[k++] = *p;
    }
    escaped[k] = '\0';
    g->host.logger(g->host.componentEnvironment, g->name, status, categories[cat], escaped);
}

static void log_message(Instance *g, fmi2Status status, const char *fmt, ...)
{
    char text[2048];
    va_list ap;

    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    deliver(g, status, NULL, text);
}

/* The wrapper's logger: the message is a format without arguments (the slave doubles its
 * '%'; the wrapper's own messages do not): "%%" is read as '%', any other '%' as itself. */
static void slave_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                         fmi2String message, ...)
{
    Instance *g = env;
    char text[2048];
    size_t k = 0;

    (void)name;
    if (!g) return;
    if (status > g->worst) g->worst = status;
    for (const char *p = message ? message : ""; *p && k + 1 < sizeof text; p++) {
        text[k++] = *p;
        if (p[0] == '%' && p[1] == '%') p++;
    }
    text[k] = '\0';
    deliver(g, status, category, text);
}

/* Enter an FMI function: 0 (and a message) for a NULL instance or a state outside `allowed`. */
static int enter(Instance *g, const char *fn, int allowed)
{
    if (!g) return 0;
    g->fn = fn;
    g->worst = fmi2OK;
    if (!(g->layer.state & allowed)) {
        if (g->layer.state == S_FATAL)
            log_message(g, fmi2Error, "not allowed after fmi2Fatal: only fmi2FreeInstance");
        else
            log_message(g, fmi2Error, "illegal call sequence: not allowed in %s", state_name(g->layer.state));
        return 0;
    }
    return 1;
}

/* fmi2Error (or fmi2Fatal) puts the instance in FMI 2.0's error (or fatal) state. */
static fmi2Status settled(Instance *g, fmi2Status s)
{
    if (g && s >= fmi2Error && g->layer.state != S_FATAL) g->layer.state = s == fmi2Fatal ? S_FATAL : S_ERROR;
    return s;
}

static fmi2Status failed(Instance *g) { return g ? settled(g, g->layer.state == S_FATAL ? fmi2Fatal : fmi2Error)
                                                 : fmi2Error; }

/* The status of a forwarded call: the wrapper's, or worse if the slave logged worse. */
static fmi2Status outcome(Instance *g, fmi2Status s)
{
    return settled(g, g->worst > s ? g->worst : s);
}

static int null_argument(Instance *g, const char *what, const void *p, size_t n)
{
    if (n > 0 && !p) {
        log_message(g, fmi2Error, "argument %s is NULL", what);
        return 1;
    }
    return 0;
}

/* 1 if vr[] holds the slave's private value reference (the domain end) */
static int private_reference(Instance *g, const fmi2ValueReference vr[], size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (vr[i] == (fmi2ValueReference)TUBEKINK_VR_DOMAIN) {
            log_message(g, fmi2Error, "no variable with valueReference %u", (unsigned)vr[i]);
            return 1;
        }
    return 0;
}

/* Ask the slave for its inputs and the end of its domain (after initialization and reset). */
static void learn_domain(Instance *g)
{
    const fmi2ValueReference vr[3] = {TUBEKINK_VR_PHI, TUBEKINK_VR_P, TUBEKINK_VR_DOMAIN};
    fmi2Real v[3];
    fmi2Status worst = g->worst;

    g->worst = fmi2OK;
    if (api.getReal(g->inner, vr, 3, v) == fmi2OK && g->worst == fmi2OK) {
        g->layer.phi = v[0];
        g->layer.p = v[1];
        g->layer.domain_end = v[2];
    } else {
        g->layer.domain_end = 0.0;
    }
    g->worst = worst;
}

static void start_layer(Instance *g)
{
    memset(&g->layer, 0, sizeof g->layer);
    g->layer.state = S_INSTANTIATED;
    learn_domain(g); /* the inputs' start values; the domain is not known before initialization */
    g->layer.domain_end = 0.0;
}

/* ------------------------------------------------------------------ instantiation */

/* The file system path of a file: URI (RFC 8089; empty or "localhost" authority),
 * percent-decoded; NULL and a message if it is none. */
static int hex_digit(char c)
{
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : c >= 'A' && c <= 'F' ? c - 'A' + 10
                                                                                                         : -1;
}

static char *decode_file_uri(const char *uri, char *why, size_t n)
{
    const char *p;
    char *out, *q;

    if (!uri) {
        snprintf(why, n, "no resource location given");
        return NULL;
    }
    if (strncmp(uri, "file:", 5) != 0) {
        snprintf(why, n, "resource location %s is not a file: URI", uri);
        return NULL;
    }
    p = uri + 5;
    if (strncmp(p, "//", 2) == 0) {
        p += 2;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
        if (*p != '/') {
            snprintf(why, n, "resource location %s names another host", uri);
            return NULL;
        }
    }
    if (*p != '/') {
        snprintf(why, n, "resource location %s is not an absolute path", uri);
        return NULL;
    }
    out = q = malloc(strlen(p) + 1);
    if (!out) {
        snprintf(why, n, "out of memory");
        return NULL;
    }
    for (; *p; p++) {
        if (*p == '%') {
            int hi = hex_digit(p[1]), lo = hi < 0 ? -1 : hex_digit(p[2]);
            if (hi < 0 || lo < 0 || (hi | lo) == 0) {
                snprintf(why, n, "resource location %s has a bad percent-encoding", uri);
                free(out);
                return NULL;
            }
            *q++ = (char)(16 * hi + lo);
            p += 2;
        } else {
            *q++ = *p;
        }
    }
    *q = '\0';
    return out;
}

/* NULL if folder is one the wrapper can use, else why not. */
static const char *check_folder(const char *folder)
{
    char *script, byte;
    int fd, found;

    /* the wrapper replaces "%20" by a blank and cuts the first "file://" out of the path
     * it is given: a path holding either would reach it changed */
    if (strstr(folder, "%20") || strstr(folder, "file://")) return "it contains \"%20\" or \"file://\"";
    script = malloc(strlen(folder) + sizeof SLAVE_SCRIPT + 1);
    if (!script) return "out of memory";
    sprintf(script, "%s/%s", folder, SLAVE_SCRIPT);
    /* a readable file (a folder opens, but does not read) */
    fd = open(script, O_RDONLY);
    found = fd >= 0 && read(fd, &byte, 1) >= 0;
    if (fd >= 0) close(fd);
    free(script);
    return found ? NULL : "it holds no " SLAVE_SCRIPT;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    char why[4600];
    char *folder;
    const char *bad;
    Instance *g;
    int loaded;

    if (!functions || (loggingOn && !functions->logger)) return NULL; /* nowhere to say why */
    g = calloc(1, sizeof *g);
    if (g) g->name = strdup(instanceName ? instanceName : MODEL);
    if (!g || !g->name) {
        if (g) free(g);
        return NULL;
    }
    g->host = *functions;
    g->wrapped = *functions;
    g->wrapped.logger = slave_logger;
    g->wrapped.componentEnvironment = g;
    g->logging_on = loggingOn == fmi2True;
    g->fn = "fmi2Instantiate";
    g->layer.state = S_INSTANTIATED;
    folder = NULL;
    if (!instanceName) {
        log_message(g, fmi2Error, "instanceName is NULL");
        goto fail;
    }
    if (fmuType != fmi2CoSimulation) {
        log_message(g, fmi2Error, MODEL " is a co-simulation FMU only (fmuType %d)", (int)fmuType);
        goto fail;
    }
    if (!fmuGUID || strcmp(fmuGUID, TUBEKINK_GUID) != 0) {
        log_message(g, fmi2Error, "GUID %s is not this FMU's, %s (a modelDescription.xml of another build?)",
                    fmuGUID ? fmuGUID : "(null)", TUBEKINK_GUID);
        goto fail;
    }
    folder = decode_file_uri(fmuResourceLocation, why, sizeof why);
    if (!folder) {
        log_message(g, fmi2Error, "%s", why);
        goto fail;
    }
    if ((bad = check_folder(folder)) != NULL) {
        log_message(g, fmi2Error, "resource folder %s refused: %s", folder, bad);
        goto fail;
    }
    pthread_mutex_lock(&lock);
    loaded = load_api(why, sizeof why);
    pthread_mutex_unlock(&lock);
    if (!loaded) {
        log_message(g, fmi2Error, "%s", why);
        goto fail;
    }
    /* the wrapper takes a path as its "URI" (it strips nothing else and decodes %20 only);
     * with logging on, it hands every message of the slave to this layer */
    g->inner = api.instantiate(instanceName, fmuType, fmuGUID, folder, &g->wrapped, visible, fmi2True);
    if (!g->inner) goto fail;
    free(folder);
    start_layer(g);
    g->fn = NULL;
    return g;
fail:
    free(folder);
    free(g->name);
    free(g);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *g = c;

    if (!g) return;
    api.freeInstance(g->inner);
    free(g->name);
    free(g);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String chosen[])
{
    Instance *g = c;
    unsigned mask = 0;

    if (!enter(g, "fmi2SetDebugLogging", ANY_STATE) || null_argument(g, "categories", chosen, n)) return failed(g);
    for (size_t i = 0; i < n; i++) {
        int k = category_index(chosen[i]);
        if (k < 0) {
            log_message(g, fmi2Error, "unknown log category \"%s\"", chosen[i] ? chosen[i] : "NULL");
            return failed(g);
        }
        mask |= 1u << k;
    }
    g->logging_on = loggingOn == fmi2True;
    g->filter = n > 0;
    g->chosen = mask;
    return fmi2OK;
}


fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop)
{
    Instance *g = c;

    if (!enter(g, "fmi2SetupExperiment", S_INSTANTIATED)) return failed(g);
    if (!is_finite(start)) {
        char a[32];
        log_message(g, fmi2Error, "startTime = %s s is not finite", repr(start, a));
        return failed(g);
    }
    if (tolDefined && !(is_finite(tol) && tol > 0.0)) {
        char a[32];
        log_message(g, fmi2Error, "tolerance = %s is not a finite number > 0", repr(tol, a));
        return failed(g);
    }
    g->layer.time = g->layer.start_time = g->layer.last_successful_time = start;
    return outcome(g, api.setupExperiment(g->inner, tolDefined, tol, start, stopDefined, stop));
}

/* A call that takes the instance from a state of `from` to `to`: forwarded, and the
 * state changed if it succeeds. */
static fmi2Status transition(Instance *g, const char *fn, int from, int to, fmi2Status (*call)(fmi2Component))
{
    fmi2Status s;

    if (!enter(g, fn, from)) return failed(g);
    s = outcome(g, call(g->inner));
    if (s <= fmi2Warning) g->layer.state = to;
    return s;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return transition(c, "fmi2EnterInitializationMode", S_INSTANTIATED, S_INITIALIZATION,
                      api.enterInitializationMode);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    fmi2Status s = transition(c, "fmi2ExitInitializationMode", S_INITIALIZATION, S_STEP_COMPLETE,
                              api.exitInitializationMode);

    if (s <= fmi2Warning) learn_domain(c);
    return s;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    return transition(c, "fmi2Terminate", S_STEP_COMPLETE | S_STEP_FAILED, S_TERMINATED, api.terminate);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    fmi2Status s = transition(c, "fmi2Reset", ANY_STATE, S_INSTANTIATED, api.reset);

    if (s <= fmi2Warning) start_layer(c);
    return s;
}

/* ------------------------------------------------------------------ get and set */

/* Enter a getter or setter of n values: its state, its arrays, no private value reference. */
static int values_call(Instance *g, const char *fn, int allowed, const fmi2ValueReference vr[], size_t n,
                       const void *v)
{
    return enter(g, fn, allowed) && !null_argument(g, "vr", vr, n) && !null_argument(g, "value", v, n)
           && !private_reference(g, vr, n);
}

/* The getters and setters the wrapper serves as they are. */
#define FORWARD_VALUES(fn, field, type, allowed)                                           \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t n, type v[])       \
    {                                                                                        \
        Instance *g = c;                                                                     \
        if (!values_call(g, #fn, allowed, vr, n, v)) return failed(g);                       \
        return outcome(g, api.field(g->inner, vr, n, v));                                    \
    }
FORWARD_VALUES(fmi2GetReal, getReal, fmi2Real, READABLE)
FORWARD_VALUES(fmi2GetInteger, getInteger, fmi2Integer, READABLE)
FORWARD_VALUES(fmi2GetBoolean, getBoolean, fmi2Boolean, READABLE)
FORWARD_VALUES(fmi2GetString, getString, fmi2String, READABLE)
FORWARD_VALUES(fmi2SetInteger, setInteger, const fmi2Integer, SETTABLE)
FORWARD_VALUES(fmi2SetBoolean, setBoolean, const fmi2Boolean, SETTABLE)
FORWARD_VALUES(fmi2SetString, setString, const fmi2String, SETTABLE)
#undef FORWARD_VALUES

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    Instance *g = c;
    fmi2Status s;

    if (!values_call(g, "fmi2SetReal", SETTABLE, vr, n, v)) return failed(g);
    s = outcome(g, api.setReal(g->inner, vr, n, v));
    if (s <= fmi2Warning) /* taken: the inputs a step will see */
        for (size_t i = 0; i < n; i++) {
            if (vr[i] == TUBEKINK_VR_PHI) g->layer.phi = v[i];
            else if (vr[i] == TUBEKINK_VR_P) g->layer.p = v[i];
        }
    return s;
}

/* ------------------------------------------------------------------ co-simulation */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Instance *g = c;
    Layer *l;
    fmi2Status s;

    if (!enter(g, "fmi2DoStep", S_STEP_COMPLETE)) return failed(g);
    l = &g->layer;
    if (!(is_finite(h) && h > 0.0) || !is_finite(t) || !(t + h > t)) {
        char a[32], b[32];
        log_message(g, fmi2Error, "communicationStepSize = %s s at currentCommunicationPoint = %s s: the step "
                    "must be finite and > 0 and the point finite", repr(h, a), repr(t, b));
        return failed(g);
    }
    if (l->domain_end > 0.0 && l->phi <= l->domain_end && -l->phi <= l->domain_end && l->p <= TUBEKINK_P_MAX) {
        s = fmi2OK; /* the law has no state: nothing to compute */
    } else {
        s = outcome(g, api.doStep(g->inner, t, h, noSetPrior)); /* the slave says why it cannot */
        if (s >= fmi2Error) return s;
    }
    if (s == fmi2Discard) {
        l->time = l->last_successful_time = t;
        l->terminated = 1;
        l->state = S_STEP_FAILED;
        return fmi2Discard;
    }
    l->time = l->last_successful_time = t + h;
    l->terminated = 0;
    return s;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    Instance *g = c;

    enter(g, "fmi2CancelStep", 0); /* fmi2DoStep never returns fmi2Pending: never a step in progress */
    return failed(g);
}

/* Enter a status inquiry of kind s: 1 if it is the kind the function serves (`served`),
 * else 0 and the status to return in *status (fmi2Discard: not available). */
static int status_inquiry(Instance *g, const char *fn, fmi2StatusKind s, int served, const void *value,
                          fmi2Status *status)
{
    *status = fmi2OK;
    if (!enter(g, fn, STATUS_STATES) || null_argument(g, "value", value, 1)) {
        *status = failed(g);
        return 0;
    }
    if (!served) {
        log_message(g, fmi2Discard, "status kind %d is not available", (int)s);
        *status = fmi2Discard;
    }
    return served;
}

/* The status functions: each serves one kind (or none) and answers `answer` to it. */
#define STATUS_FUNCTION(fn, type, kind, answer)                                            \
    fmi2Status fn(fmi2Component c, const fmi2StatusKind s, type *value)                      \
    {                                                                                        \
        Instance *g = c;                                                                     \
        fmi2Status st;                                                                       \
        if (status_inquiry(g, #fn, s, (int)s == (kind), value, &st)) *value = (answer);      \
        return st;                                                                           \
    }
#define NONE (-1)

STATUS_FUNCTION(fmi2GetStatus, fmi2Status, NONE, fmi2OK)
STATUS_FUNCTION(fmi2GetRealStatus, fmi2Real, fmi2LastSuccessfulTime, g->layer.last_successful_time)
STATUS_FUNCTION(fmi2GetIntegerStatus, fmi2Integer, NONE, 0)
STATUS_FUNCTION(fmi2GetBooleanStatus, fmi2Boolean, fmi2Terminated, g->layer.terminated ? fmi2True : fmi2False)
STATUS_FUNCTION(fmi2GetStringStatus, fmi2String, NONE, NULL)
#undef NONE
#undef STATUS_FUNCTION

/* ------------------------------------------------------------------ not supported */
static fmi2Status unsupported(Instance *g, const char *fn, int allowed, const char *why)
{
    if (enter(g, fn, allowed)) log_message(g, fmi2Error, "not supported (%s)", why);
    return failed(g);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{
    (void)u, (void)nu, (void)z, (void)nz, (void)dv, (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative", READABLE,
                       "providesDirectionalDerivative=\"false\": pythonfmu offers none");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{
    (void)vr, (void)n, (void)order, (void)v;
    return unsupported(c, "fmi2SetRealInputDerivatives", SETTABLE, "canInterpolateInputs=\"false\"");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[])
{
    (void)vr, (void)n, (void)order, (void)v;
    return unsupported(c, "fmi2GetRealOutputDerivatives", STATUS_STATES | S_ERROR, "maxOutputDerivativeOrder=\"0\"");
}

/* ------------------------------------------------------------------ FMU states */
/* An FMU state of this layer: its own part and the wrapper's.  The states made and not
 * yet freed, in this process, are listed (a state may be set on any instance of this
 * FMU, as the wrapper allows). */
typedef struct {
    fmi2FMUstate inner;
    Layer layer;
} State;

static State **states = NULL;
static size_t n_states = 0, cap_states = 0;

static int state_index(const State *s)
{
    for (size_t i = 0; i < n_states; i++)
        if (states[i] == s) return (int)i;
    return -1;
}

static int remember_state(State *s)
{
    int ok = 1;

    pthread_mutex_lock(&lock);
    if (n_states == cap_states) {
        size_t cap = cap_states ? 2 * cap_states : 16;
        State **more = realloc(states, cap * sizeof *states);
        if (more) {
            states = more;
            cap_states = cap;
        } else {
            ok = 0;
        }
    }
    if (ok) states[n_states++] = s;
    pthread_mutex_unlock(&lock);
    return ok;
}

static int known_state(const State *s)
{
    int known;

    pthread_mutex_lock(&lock);
    known = s != NULL && state_index(s) >= 0;
    pthread_mutex_unlock(&lock);
    return known;
}

static int forget_state(const State *s)
{
    int i;

    pthread_mutex_lock(&lock);
    i = s != NULL ? state_index(s) : -1;
    if (i >= 0) states[i] = states[--n_states];
    pthread_mutex_unlock(&lock);
    return i >= 0;
}

/* A new state around the wrapper's `inner`, listed; NULL (inner freed) and a message if out of memory. */
static State *adopt_state(Instance *g, fmi2FMUstate inner, const Layer *layer)
{
    State *s = malloc(sizeof *s);

    if (!s || !remember_state(s)) {
        free(s);
        api.freeFMUstate(g->inner, &inner);
        log_message(g, fmi2Error, "out of memory");
        return NULL;
    }
    s->inner = inner;
    s->layer = *layer;
    return s;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Instance *g = c;
    State *old;
    fmi2FMUstate inner = NULL;
    fmi2Status s;

    if (!enter(g, "fmi2GetFMUstate", ANY_STATE) || null_argument(g, "FMUstate", state, 1)) return failed(g);
    old = *state;
    if (old && !known_state(old)) {
        log_message(g, fmi2Error, "%p is not an FMU state of " MODEL, (void *)old);
        return failed(g);
    }
    s = outcome(g, api.getFMUstate(g->inner, &inner));
    if (s >= fmi2Error) return s;
    if (!inner) {
        log_message(g, fmi2Error, "no state made");
        return failed(g);
    }
    if (old) { /* updated in place: the same pointer holds the new state */
        api.freeFMUstate(g->inner, &old->inner);
        old->inner = inner;
        old->layer = g->layer;
        return s;
    }
    *state = adopt_state(g, inner, &g->layer);
    return *state ? s : failed(g);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    Instance *g = c;
    State *saved = state;
    fmi2Status s;

    if (!enter(g, "fmi2SetFMUstate", ANY_STATE)) return failed(g);
    if (!known_state(saved)) {
        log_message(g, fmi2Error, "%s; the instance is unchanged",
                    saved ? "not an FMU state of " MODEL " (freed, or never made)" : "FMUstate is NULL");
        return failed(g);
    }
    s = outcome(g, api.setFMUstate(g->inner, saved->inner));
    if (s <= fmi2Warning) g->layer = saved->layer;
    return s;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Instance *g = c;
    State *saved;

    if (!enter(g, "fmi2FreeFMUstate", ANY_STATE)) return failed(g);
    if (!state || !*state) return fmi2OK; /* nothing to free */
    saved = *state;
    if (!forget_state(saved)) {
        log_message(g, fmi2Error, "%p is not an FMU state of " MODEL, (void *)saved);
        return failed(g);
    }
    api.freeFMUstate(g->inner, &saved->inner);
    free(saved);
    *state = NULL;
    return fmi2OK;
}

static uint32_t crc32(const fmi2Byte *data, size_t n)
{
    uint32_t crc = 0xFFFFFFFFu;

    for (size_t i = 0; i < n; i++) {
        crc ^= (uint8_t)data[i];
        for (int k = 0; k < 8; k++) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

static void put_le(fmi2Byte *p, uint64_t v, int n)
{
    for (int i = 0; i < n; i++) p[i] = (fmi2Byte)((v >> (8 * i)) & 0xFF);
}

static uint64_t get_le(const fmi2Byte *p, int n)
{
    uint64_t v = 0;

    for (int i = 0; i < n; i++) v |= (uint64_t)(uint8_t)p[i] << (8 * i);
    return v;
}

static void put_double(fmi2Byte *p, double x)
{
    uint64_t v;

    memcpy(&v, &x, sizeof v);
    put_le(p, v, 8);
}

static double get_double(const fmi2Byte *p)
{
    uint64_t v = get_le(p, 8);
    double x;

    memcpy(&x, &v, sizeof x);
    return x;
}

static void put_layer(fmi2Byte *p, const Layer *l)
{
    put_le(p, (uint32_t)l->state, 4);
    put_le(p + 4, (uint32_t)l->terminated, 4);
    put_double(p + 8, l->time);
    put_double(p + 16, l->start_time);
    put_double(p + 24, l->last_successful_time);
    put_double(p + 32, l->phi);
    put_double(p + 40, l->p);
    put_double(p + 48, l->domain_end);
}

/* The layer of serialized bytes; 0 if its fields are not those of a state. */
static int get_layer(const fmi2Byte *p, Layer *l)
{
    int32_t st = (int32_t)get_le(p, 4);

    l->state = st;
    l->terminated = (int32_t)get_le(p + 4, 4);
    l->time = get_double(p + 8);
    l->start_time = get_double(p + 16);
    l->last_successful_time = get_double(p + 24);
    l->phi = get_double(p + 32);
    l->p = get_double(p + 40);
    l->domain_end = get_double(p + 48);
    return (st & ANY_STATE) && (st & (st - 1)) == 0 && (l->terminated == 0 || l->terminated == 1)
           && is_finite(l->time) && is_finite(l->start_time) && is_finite(l->last_successful_time) && is_finite(l->phi)
           && is_finite(l->p) && is_finite(l->domain_end) && l->domain_end >= 0.0;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    Instance *g = c;
    State *saved = state;
    fmi2Status s;

    if (!enter(g, "fmi2SerializedFMUstateSize", ANY_STATE) || null_argument(g, "size", size, 1)) return failed(g);
    if (!known_state(saved)) {
        log_message(g, fmi2Error, "not an FMU state of " MODEL);
        return failed(g);
    }
    s = outcome(g, api.serializedFMUstateSize(g->inner, saved->inner, size));
    if (s <= fmi2Warning) *size += STATE_HEADER + STATE_TRAILER;
    return s;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    Instance *g = c;
    State *saved = state;
    size_t payload;
    fmi2Status s;

    if (!enter(g, "fmi2SerializeFMUstate", ANY_STATE)) return failed(g);
    if (!known_state(saved) || !bytes) {
        log_message(g, fmi2Error, "%s", bytes ? "not an FMU state of " MODEL : "no buffer");
        return failed(g);
    }
    s = outcome(g, api.serializedFMUstateSize(g->inner, saved->inner, &payload));
    if (s >= fmi2Error) return s;
    if (size != payload + STATE_HEADER + STATE_TRAILER) {
        log_message(g, fmi2Error, "size %zu is not fmi2SerializedFMUstateSize's %zu", size,
                    payload + STATE_HEADER + STATE_TRAILER);
        return failed(g);
    }
    memcpy(bytes, STATE_MAGIC, STATE_MAGIC_LEN);
    memcpy(bytes + STATE_MAGIC_LEN, TUBEKINK_GUID, GUID_LEN);
    put_le(bytes + STATE_MAGIC_LEN + GUID_LEN, payload, 8);
    put_layer(bytes + STATE_MAGIC_LEN + GUID_LEN + 8, &saved->layer);
    s = outcome(g, api.serializeFMUstate(g->inner, saved->inner, bytes + STATE_HEADER, payload));
    if (s >= fmi2Error) return s;
    put_le(bytes + STATE_HEADER + payload, crc32(bytes, STATE_HEADER + payload), 4);
    return s;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    Instance *g = c;
    const char *bad = NULL;
    size_t payload = 0;
    fmi2FMUstate inner = NULL;
    Layer layer;
    fmi2Status s;

    if (!enter(g, "fmi2DeSerializeFMUstate", ANY_STATE)) return failed(g);
    if (!state || !bytes)
        bad = "FMUstate or the bytes are NULL";
    else if (size < STATE_HEADER + STATE_TRAILER || memcmp(bytes, STATE_MAGIC, STATE_MAGIC_LEN) != 0)
        bad = "the bytes are not a serialized " MODEL " state";
    else if (memcmp(bytes + STATE_MAGIC_LEN, TUBEKINK_GUID, GUID_LEN) != 0)
        bad = "the state was serialized by another build of " MODEL " (GUID differs)";
    else if ((payload = (size_t)get_le(bytes + STATE_MAGIC_LEN + GUID_LEN, 8)) != size - STATE_HEADER - STATE_TRAILER)
        bad = "the length of the bytes is not the serialized state's";
    else if (crc32(bytes, STATE_HEADER + payload) != (uint32_t)get_le(bytes + STATE_HEADER + payload, 4))
        bad = "the bytes are damaged (CRC-32 differs)";
    else if (!get_layer(bytes + STATE_MAGIC_LEN + GUID_LEN + 8, &layer))
        bad = "the state's header is not one of a " MODEL " state (mode, times or inputs)";
    if (bad) {
        log_message(g, fmi2Error, "%s; no state made", bad);
        return failed(g);
    }
    s = outcome(g, api.deSerializeFMUstate(g->inner, bytes + STATE_HEADER, payload, &inner));
    if (s >= fmi2Error) return s;
    if (!inner) {
        log_message(g, fmi2Error, "no state made");
        return failed(g);
    }
    *state = adopt_state(g, inner, &layer);
    return *state ? s : failed(g);
}
