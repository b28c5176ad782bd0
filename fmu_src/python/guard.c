/* TubeKink.fmu's FMI 2.0 entry points (binaries/linux64/TubeKink.so): a thin C layer
 * in front of pythonfmu 0.7.0's wrapper (binaries/linux64/TubeKink_pythonfmu.so), which
 * runs the Python slave.  It forwards every call and fixes, in front of the wrapper, what
 * the wrapper gets wrong (fmu_src/README.md, "Native hosts", "Unusual paths", "FMU state"):
 *
 * - fmi2Instantiate: the GUID must be this build's (TUBEKINK_GUID, from the content); the
 *   resource URI is decoded in full (RFC 3986 percent-encoding; the wrapper decodes only
 *   %20 and crashes on a folder it cannot find), and the folder must hold the slave;
 * - fmi2Terminated is true after a discarded step and false again after a good one;
 * - FMU states: NULL or unknown states get fmi2Error; serialized states carry a header
 *   (magic, GUID, length, CRC-32) so that garbage bytes get fmi2Error, not a state;
 * - at process exit, the wrapper's Python state is released from an atexit handler,
 *   before the wrapper's own static destructors run (they would touch it once freed).
 *
 * Built by fmu_src/python/build.py: cc -shared -fPIC -DTUBEKINK_GUID="\"...\"" guard.c -ldl
 * against the FMI 2.0 headers.  It needs nothing but libc and libdl.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "fmi2Functions.h"

#ifndef TUBEKINK_GUID
#error "compile with -DTUBEKINK_GUID=\"\\\"<guid>\\\"\""
#endif

#define WRAPPED_LIBRARY "TubeKink_pythonfmu.so"
#define SLAVE_SCRIPT "tubekink_slave.py"
#define STATE_MAGIC "TubeKinkFMUstate"
#define STATE_MAGIC_LEN 16
#define GUID_LEN (sizeof TUBEKINK_GUID - 1)
#define STATE_HEADER (STATE_MAGIC_LEN + GUID_LEN + 8)
#define STATE_TRAILER 4

/* ------------------------------------------------------------------ the wrapped library */
typedef struct {
    fmi2SetDebugLoggingTYPE *setDebugLogging;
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
    fmi2GetRealStatusTYPE *getRealStatus;
    fmi2GetBooleanStatusTYPE *getBooleanStatus;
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
        snprintf(why, n, "cannot find the folder of TubeKink.so");
        return 0;
    }
    dir = (size_t)(slash - self.dli_fname) + 1;
    if (dir + sizeof WRAPPED_LIBRARY > sizeof path) {
        snprintf(why, n, "the path of TubeKink.so is too long");
        return 0;
    }
    memcpy(path, self.dli_fname, dir);
    memcpy(path + dir, WRAPPED_LIBRARY, sizeof WRAPPED_LIBRARY);
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        snprintf(why, n, "cannot load %s: %s (a native host must preload libpython, see the FMU's "
                 "documentation)", path, dlerror());
        return 0;
    }
#define BIND(field, symbol)                                                                  \
    *(void **)(&api.field) = dlsym(lib, symbol);                                             \
    if (!api.field) {                                                                        \
        snprintf(why, n, "%s has no %s", path, symbol);                                      \
        return 0;                                                                            \
    }
    BIND(setDebugLogging, "fmi2SetDebugLogging")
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
    BIND(getRealStatus, "fmi2GetRealStatus")
    BIND(getBooleanStatus, "fmi2GetBooleanStatus")
#undef BIND
    *(void **)(&api.finalize) = dlsym(lib, "finalizePythonInterpreter");
    /* Stay loaded until the process ends (fmpy unloads the FMU's library after each
     * instance): the atexit handler below must still be there to run. */
    dlopen(self.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
    atexit(release_python_state);
    api_loaded = 1;
    return 1;
}

/* ------------------------------------------------------------------ instances */
typedef struct {
    fmi2Component inner;
    const fmi2CallbackFunctions *cb;
    char *name;
    int terminated; /* fmi2Terminated: the last step was discarded */
} Instance;

static void log_error(const fmi2CallbackFunctions *cb, fmi2String name, const char *fmt, ...)
{
    char message[1024];
    va_list ap;

    char escaped[2 * sizeof message];
    size_t k = 0;

    if (!cb || !cb->logger) return;
    va_start(ap, fmt);
    vsnprintf(message, sizeof message, fmt, ap);
    va_end(ap);
    /* the logger takes a printf format (a host may not pass variadic arguments on, fmpy
     * does not): the message is the format, its '%' doubled */
    for (const char *p = message; *p; p++) {
        if (*p == '%') escaped[k++] = '%';
        escaped[k++] = *p;
    }
    escaped[k] = '\0';
    cb->logger(cb->componentEnvironment, name ? name : "TubeKink", fmi2Error, "logStatusError", escaped);
}

/* The file system path of a file: URI (RFC 8089; empty or "localhost" authority),
 * percent-decoded; NULL and a message if it is none. */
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
            unsigned v;
            if (sscanf(p + 1, "%2x", &v) != 1 || !p[1] || !p[2] || strchr("0123456789abcdefABCDEF", p[1]) == NULL ||
                strchr("0123456789abcdefABCDEF", p[2]) == NULL || v == 0) {
                snprintf(why, n, "resource location %s has a bad percent-encoding", uri);
                free(out);
                return NULL;
            }
            *q++ = (char)v;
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
    struct stat st;
    char *script;
    int found;

    /* the wrapper replaces "%20" by a blank and cuts the first "file://" out of the path
     * it is given: a path holding either would reach it changed */
    if (strstr(folder, "%20") || strstr(folder, "file://")) return "it contains \"%20\" or \"file://\"";
    script = malloc(strlen(folder) + sizeof SLAVE_SCRIPT + 1);
    if (!script) return "out of memory";
    sprintf(script, "%s/%s", folder, SLAVE_SCRIPT);
    found = stat(script, &st) == 0 && S_ISREG(st.st_mode);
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
    if (!instanceName) {
        log_error(functions, NULL, "fmi2Instantiate: instanceName is NULL");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_error(functions, instanceName, "fmi2Instantiate: TubeKink is a co-simulation FMU only");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, TUBEKINK_GUID) != 0) {
        log_error(functions, instanceName, "fmi2Instantiate: GUID %s is not this FMU's, %s (a modelDescription.xml "
                  "of another build?)", fmuGUID ? fmuGUID : "(null)", TUBEKINK_GUID);
        return NULL;
    }
    folder = decode_file_uri(fmuResourceLocation, why, sizeof why);
    if (!folder) {
        log_error(functions, instanceName, "fmi2Instantiate: %s", why);
        return NULL;
    }
    if ((bad = check_folder(folder)) != NULL) {
        log_error(functions, instanceName, "fmi2Instantiate: resource folder %s refused: %s", folder, bad);
        free(folder);
        return NULL;
    }
    pthread_mutex_lock(&lock);
    loaded = load_api(why, sizeof why);
    pthread_mutex_unlock(&lock);
    if (!loaded) {
        log_error(functions, instanceName, "fmi2Instantiate: %s", why);
        free(folder);
        return NULL;
    }
    g = calloc(1, sizeof *g);
    if (g) g->name = strdup(instanceName ? instanceName : "TubeKink");
    if (!g || !g->name) {
        log_error(functions, instanceName, "fmi2Instantiate: out of memory");
        if (g) free(g);
        free(folder);
        return NULL;
    }
    g->cb = functions;
    /* the wrapper takes a path as its "URI" (it strips nothing else and decodes %20 only) */
    g->inner = api.instantiate(instanceName, fmuType, fmuGUID, folder, functions, visible, loggingOn);
    free(folder);
    if (!g->inner) {
        free(g->name);
        free(g);
        return NULL;
    }
    return g;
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

/* Forward a call that takes the instance first; fmi2Error for a NULL instance. */
#define FORWARD(name, field, params, args)                                                   \
    fmi2Status name params                                                                   \
    {                                                                                        \
        Instance *g = c;                                                                     \
        if (!g) return fmi2Error;                                                            \
        return api.field args;                                                               \
    }

FORWARD(fmi2SetDebugLogging, setDebugLogging,
        (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]), (g->inner, on, n, categories))
FORWARD(fmi2SetupExperiment, setupExperiment,
        (fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start, fmi2Boolean stopDefined,
         fmi2Real stop),
        (g->inner, tolDefined, tol, start, stopDefined, stop))
FORWARD(fmi2EnterInitializationMode, enterInitializationMode, (fmi2Component c), (g->inner))
FORWARD(fmi2ExitInitializationMode, exitInitializationMode, (fmi2Component c), (g->inner))
FORWARD(fmi2Terminate, terminate, (fmi2Component c), (g->inner))
/* The same for the get/set calls of n values: fmi2Error for NULL arrays (n > 0). */
#define FORWARD_VALUES(fn, field, type)                                                    \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t n, type v[])     \
    {                                                                                        \
        Instance *g = c;                                                                     \
        if (!g) return fmi2Error;                                                            \
        if (n > 0 && (!vr || !v)) {                                                          \
            log_error(g->cb, g->name, #fn ": NULL value reference or value array");        \
            return fmi2Error;                                                                \
        }                                                                                    \
        return api.field(g->inner, vr, n, v);                                                \
    }

FORWARD_VALUES(fmi2GetReal, getReal, fmi2Real)
FORWARD_VALUES(fmi2GetInteger, getInteger, fmi2Integer)
FORWARD_VALUES(fmi2GetBoolean, getBoolean, fmi2Boolean)
FORWARD_VALUES(fmi2GetString, getString, fmi2String)
FORWARD_VALUES(fmi2SetReal, setReal, const fmi2Real)
FORWARD_VALUES(fmi2SetInteger, setInteger, const fmi2Integer)
FORWARD_VALUES(fmi2SetBoolean, setBoolean, const fmi2Boolean)
FORWARD_VALUES(fmi2SetString, setString, const fmi2String)
#undef FORWARD_VALUES

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *g = c;

    if (!g || !value) return fmi2Error;
    return api.getRealStatus(g->inner, s, value);
}
#undef FORWARD

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *g = c;

    if (!g) return fmi2Error;
    g->terminated = 0;
    return api.reset(g->inner);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Instance *g = c;
    fmi2Status status;

    if (!g) return fmi2Error;
    status = api.doStep(g->inner, t, h, noSetPrior);
    if (status == fmi2OK || status == fmi2Discard) g->terminated = status == fmi2Discard;
    return status;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *g = c;

    if (!g || !value) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = g->terminated ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return api.getBooleanStatus(g->inner, s, value);
}

/* ------------------------------------------------------------------ FMU states */
/* The states the wrapper handed out and not yet freed, in this process (a state may be
 * set on any instance of this FMU, as the wrapper allows). */
static fmi2FMUstate *states = NULL;
static size_t n_states = 0, cap_states = 0;

static int state_index(fmi2FMUstate s)
{
    for (size_t i = 0; i < n_states; i++)
        if (states[i] == s) return (int)i;
    return -1;
}

static int remember_state(fmi2FMUstate s)
{
    int ok = 1;

    pthread_mutex_lock(&lock);
    if (n_states == cap_states) {
        size_t cap = cap_states ? 2 * cap_states : 16;
        fmi2FMUstate *more = realloc(states, cap * sizeof *states);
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

static int known_state(fmi2FMUstate s)
{
    int known;

    pthread_mutex_lock(&lock);
    known = s != NULL && state_index(s) >= 0;
    pthread_mutex_unlock(&lock);
    return known;
}

static int forget_state(fmi2FMUstate s)
{
    int i;

    pthread_mutex_lock(&lock);
    i = s != NULL ? state_index(s) : -1;
    if (i >= 0) states[i] = states[--n_states];
    pthread_mutex_unlock(&lock);
    return i >= 0;
}

/* A state the wrapper has just made: kept on the list, or freed and fmi2Error. */
static fmi2Status adopt_state(Instance *g, fmi2FMUstate *state, const char *where)
{
    if (!*state) {
        log_error(g->cb, g->name, "%s: no state made", where);
        return fmi2Error;
    }
    if (!remember_state(*state)) {
        api.freeFMUstate(g->inner, state);
        *state = NULL;
        log_error(g->cb, g->name, "%s: out of memory", where);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Instance *g = c;
    fmi2Status status;

    if (!g) return fmi2Error;
    if (!state) {
        log_error(g->cb, g->name, "fmi2GetFMUstate: FMUstate is NULL");
        return fmi2Error;
    }
    if (*state) { /* update a state in place: the wrapper always makes a new one */
        if (!known_state(*state)) {
            log_error(g->cb, g->name, "fmi2GetFMUstate: %p is not an FMU state of TubeKink", *state);
            return fmi2Error;
        }
        status = fmi2FreeFMUstate(c, state);
        if (status != fmi2OK) return status;
    }
    status = api.getFMUstate(g->inner, state);
    return status == fmi2OK ? adopt_state(g, state, "fmi2GetFMUstate") : status;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    Instance *g = c;

    if (!g) return fmi2Error;
    if (!known_state(state)) {
        log_error(g->cb, g->name, "fmi2SetFMUstate: %s; the instance is unchanged",
                  state ? "not an FMU state of TubeKink (freed, or never made)" : "FMUstate is NULL");
        return fmi2Error;
    }
    return api.setFMUstate(g->inner, state);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Instance *g = c;

    if (!g) return fmi2Error;
    if (!state || !*state) return fmi2OK; /* nothing to free */
    if (!forget_state(*state)) {
        log_error(g->cb, g->name, "fmi2FreeFMUstate: %p is not an FMU state of TubeKink", *state);
        return fmi2Error;
    }
    return api.freeFMUstate(g->inner, state);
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

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    Instance *g = c;
    fmi2Status status;

    if (!g || !size) return fmi2Error;
    if (!known_state(state)) {
        log_error(g->cb, g->name, "fmi2SerializedFMUstateSize: not an FMU state of TubeKink");
        return fmi2Error;
    }
    status = api.serializedFMUstateSize(g->inner, state, size);
    if (status == fmi2OK) *size += STATE_HEADER + STATE_TRAILER;
    return status;
}

/* Serialized: magic (16 bytes), GUID (36), payload length (8, little-endian), the
 * wrapper's payload, CRC-32 of all that came before (4, little-endian). */
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    Instance *g = c;
    size_t payload;
    fmi2Status status;

    if (!g) return fmi2Error;
    if (!known_state(state) || !bytes) {
        log_error(g->cb, g->name, "fmi2SerializeFMUstate: %s", bytes ? "not an FMU state of TubeKink" : "no buffer");
        return fmi2Error;
    }
    status = api.serializedFMUstateSize(g->inner, state, &payload);
    if (status != fmi2OK) return status;
    if (size != payload + STATE_HEADER + STATE_TRAILER) {
        log_error(g->cb, g->name, "fmi2SerializeFMUstate: size %zu is not fmi2SerializedFMUstateSize's %zu", size,
                  payload + STATE_HEADER + STATE_TRAILER);
        return fmi2Error;
    }
    memcpy(bytes, STATE_MAGIC, STATE_MAGIC_LEN);
    memcpy(bytes + STATE_MAGIC_LEN, TUBEKINK_GUID, GUID_LEN);
    put_le(bytes + STATE_MAGIC_LEN + GUID_LEN, payload, 8);
    status = api.serializeFMUstate(g->inner, state, bytes + STATE_HEADER, payload);
    if (status != fmi2OK) return status;
    put_le(bytes + STATE_HEADER + payload, crc32(bytes, STATE_HEADER + payload), 4);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    Instance *g = c;
    const char *bad = NULL;
    size_t payload = 0;
    fmi2Status status;

    if (!g) return fmi2Error;
    if (!state || !bytes)
        bad = "FMUstate or the bytes are NULL";
    else if (size < STATE_HEADER + STATE_TRAILER || memcmp(bytes, STATE_MAGIC, STATE_MAGIC_LEN) != 0)
        bad = "the bytes are not a serialized TubeKink state";
    else if (memcmp(bytes + STATE_MAGIC_LEN, TUBEKINK_GUID, GUID_LEN) != 0)
        bad = "the state was serialized by another build of TubeKink (GUID differs)";
    else if ((payload = (size_t)get_le(bytes + STATE_MAGIC_LEN + GUID_LEN, 8)) != size - STATE_HEADER - STATE_TRAILER)
        bad = "the length of the bytes is not the serialized state's";
    else if (crc32(bytes, STATE_HEADER + payload) != (uint32_t)get_le(bytes + STATE_HEADER + payload, 4))
        bad = "the bytes are damaged (CRC-32 differs)";
    if (bad) {
        log_error(g->cb, g->name, "fmi2DeSerializeFMUstate: %s; no state made", bad);
        return fmi2Error;
    }
    *state = NULL;
    status = api.deSerializeFMUstate(g->inner, bytes + STATE_HEADER, payload, state);
    return status == fmi2OK ? adopt_state(g, state, "fmi2DeSerializeFMUstate") : status;
}

/* ------------------------------------------------------------------ not supported */
static fmi2Status unsupported(fmi2Component c, const char *what)
{
    Instance *g = c;

    if (g) log_error(g->cb, g->name, "%s is not supported by TubeKink", what);
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{
    (void)u, (void)nu, (void)z, (void)nz, (void)dv, (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{
    (void)vr, (void)n, (void)order, (void)v;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[])
{
    (void)vr, (void)n, (void)order, (void)v;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
{
    (void)s, (void)v;
    return unsupported(c, "fmi2GetStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{
    (void)s, (void)v;
    return unsupported(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{
    (void)s, (void)v;
    return unsupported(c, "fmi2GetStringStatus");
}
