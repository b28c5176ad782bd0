/* fmu_library.c: open, share and release FMUs (fmu_library.h). */
#define _XOPEN_SOURCE 700
#include "fmu_library.h"

#include <dlfcn.h>
#include <errno.h>
#include <ftw.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "fmu_unzip.h"

#if defined(__APPLE__)
static const char *const PLATFORMS[] = {"darwin64", NULL};
#define LIBRARY_SUFFIX ".dylib"
#elif defined(__aarch64__)
static const char *const PLATFORMS[] = {"aarch64-linux", "linuxaarch64", NULL};
#define LIBRARY_SUFFIX ".so"
#else
static const char *const PLATFORMS[] = {"linux64", NULL};
#define LIBRARY_SUFFIX ".so"
#endif

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static FmuLibrary *opened = NULL;

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st;
    (void)flag;
    (void)ftw;
    return remove(path);
}

static void remove_tree(const char *dir) { nftw(dir, remove_entry, 16, FTW_DEPTH | FTW_PHYS); }

/* file:// URI of dir/resources, unreserved characters and '/' kept, the rest %XX. */
static char *resource_uri(const char *dir)
{
    static const char hex[] = "0123456789ABCDEF";
    const char *tail = "/resources";
    size_t n = strlen(dir), i;
    char *uri = malloc(7 + 3 * n + strlen(tail) + 1), *o;
    if (!uri)
        return NULL;
    o = uri + sprintf(uri, "file://");
    for (i = 0; i < n; i++) {
        unsigned char c = (unsigned char)dir[i];
        if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '.'
            || c == '_' || c == '~' || c == '/') {
            *o++ = (char)c;
        } else {
            *o++ = '%';
            *o++ = hex[c >> 4];
            *o++ = hex[c & 15];
        }
    }
    strcpy(o, tail);
    return uri;
}

static void unload(FmuLibrary *lib)
{
    if (lib->handle)
        dlclose(lib->handle);
    if (lib->owns_dir && lib->dir)
        remove_tree(lib->dir);
    fmu_description_free(&lib->description);
    free(lib->path);
    free(lib->dir);
    free(lib->resource_uri);
    free(lib);
}

#define RESOLVE(field, symbol, required)                                                                   \
    do {                                                                                                    \
        *(void **)(&lib->field) = dlsym(lib->handle, symbol);                                               \
        if (!lib->field && (required)) {                                                                    \
            snprintf(err, errlen, "%s: the binary %s does not export %s", lib->path, binary, symbol);      \
            return -1;                                                                                      \
        }                                                                                                   \
    } while (0)

static int load(FmuLibrary *lib, FmuInterfaceKind kind, char *err, size_t errlen)
{
    FmuDescription *d = &lib->description;
    char md[4096], binary[4096];
    const char *const *platform;
    struct stat st;
    int has_me, has_cs;

    if (stat(lib->path, &st) != 0) {
        snprintf(err, errlen, "FMU %s: %s", lib->path, strerror(errno));
        return -1;
    }
    if (S_ISDIR(st.st_mode)) {
        char *real = realpath(lib->path, NULL);
        if (!real) {
            snprintf(err, errlen, "FMU %s: %s", lib->path, strerror(errno));
            return -1;
        }
        lib->dir = real;
    } else {
        const char *tmp = getenv("TMPDIR");
        char pattern[4096];
        snprintf(pattern, sizeof pattern, "%s/tubefold-fmu-XXXXXX", tmp && *tmp ? tmp : "/tmp");
        if (!mkdtemp(pattern)) {
            snprintf(err, errlen, "FMU %s: cannot make a directory to unpack it in (%s): %s", lib->path, pattern,
                     strerror(errno));
            return -1;
        }
        lib->dir = strdup(pattern);
        lib->owns_dir = 1;
        if (!lib->dir) {
            remove_tree(pattern);
            snprintf(err, errlen, "out of memory");
            return -1;
        }
        if (fmu_unzip(lib->path, lib->dir, err, errlen) != 0)
            return -1;
    }
    if (!(lib->resource_uri = resource_uri(lib->dir))) {
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    snprintf(md, sizeof md, "%s/modelDescription.xml", lib->dir);
    if (fmu_description_read(md, d, err, errlen) != 0)
        return -1;
    if (strncmp(d->fmi_version, "2.", 2) != 0) {
        snprintf(err, errlen, "FMU %s: fmiVersion is '%s': this host loads FMI 2.0 FMUs", lib->path, d->fmi_version);
        return -1;
    }
    has_me = d->me.identifier != NULL && d->continuous_states == 0;
    has_cs = d->cs.identifier != NULL;
    if (kind == FMU_MODEL_EXCHANGE && !has_me) {
        snprintf(err, errlen, "FMU %s has no model-exchange interface%s", lib->path,
                 d->me.identifier ? " without continuous states (this host integrates none: use co-simulation)" : "");
        return -1;
    }
    if (kind == FMU_CO_SIMULATION && !has_cs) {
        snprintf(err, errlen, "FMU %s has no co-simulation interface", lib->path);
        return -1;
    }
    if (!has_me && !has_cs) {
        snprintf(err, errlen, "FMU %s has neither a co-simulation interface nor model exchange without "
                 "continuous states", lib->path);
        return -1;
    }
    lib->model_exchange = kind == FMU_MODEL_EXCHANGE || (kind == FMU_AUTO && has_me);
    lib->interface = lib->model_exchange ? &d->me : &d->cs;
    binary[0] = '\0';
    for (platform = PLATFORMS; *platform; platform++) {
        snprintf(binary, sizeof binary, "%s/binaries/%s/%s" LIBRARY_SUFFIX, lib->dir, *platform,
                 lib->interface->identifier);
        if (access(binary, F_OK) == 0)
            break;
    }
    if (!*platform) {
        snprintf(err, errlen, "FMU %s has no binary for this platform (binaries/%s/%s" LIBRARY_SUFFIX ")", lib->path,
                 PLATFORMS[0], lib->interface->identifier);
        return -1;
    }
    lib->handle = dlopen(binary, RTLD_NOW | RTLD_LOCAL);
    if (!lib->handle) {
        snprintf(err, errlen, "FMU %s: cannot load its binary: %s", lib->path, dlerror());
        return -1;
    }
    RESOLVE(instantiate, "fmi2Instantiate", 1);
    RESOLVE(free_instance, "fmi2FreeInstance", 1);
    RESOLVE(setup_experiment, "fmi2SetupExperiment", 1);
    RESOLVE(enter_initialization_mode, "fmi2EnterInitializationMode", 1);
    RESOLVE(exit_initialization_mode, "fmi2ExitInitializationMode", 1);
    RESOLVE(terminate, "fmi2Terminate", 1);
    RESOLVE(reset, "fmi2Reset", 1);
    RESOLVE(get_real, "fmi2GetReal", 1);
    RESOLVE(set_real, "fmi2SetReal", 1);
    RESOLVE(set_integer, "fmi2SetInteger", 1);
    RESOLVE(set_boolean, "fmi2SetBoolean", 1);
    if (lib->interface->can_get_and_set_state) {
        RESOLVE(get_state, "fmi2GetFMUstate", 1);
        RESOLVE(set_state, "fmi2SetFMUstate", 1);
        RESOLVE(free_state, "fmi2FreeFMUstate", 1);
        if (lib->interface->can_serialize_state) {
            RESOLVE(serialized_state_size, "fmi2SerializedFMUstateSize", 1);
            RESOLVE(serialize_state, "fmi2SerializeFMUstate", 1);
            RESOLVE(deserialize_state, "fmi2DeSerializeFMUstate", 1);
        }
    }
    if (lib->model_exchange) {
        RESOLVE(enter_event_mode, "fmi2EnterEventMode", 1);
        RESOLVE(new_discrete_states, "fmi2NewDiscreteStates", 1);
        RESOLVE(enter_continuous_time_mode, "fmi2EnterContinuousTimeMode", 1);
        RESOLVE(completed_integrator_step, "fmi2CompletedIntegratorStep", 1);
        RESOLVE(set_time, "fmi2SetTime", 1);
        RESOLVE(get_event_indicators, "fmi2GetEventIndicators", 1);
    } else {
        RESOLVE(do_step, "fmi2DoStep", 1);
    }
    return 0;
}

FmuLibrary *fmu_library_open(const char *path, FmuInterfaceKind kind, char *err, size_t errlen)
{
    FmuLibrary *lib;
    pthread_mutex_lock(&lock);
    for (lib = opened; lib; lib = lib->next) {
        const FmuDescription *d = &lib->description;
        int want_me = kind == FMU_MODEL_EXCHANGE
                   || (kind == FMU_AUTO && d->me.identifier != NULL && d->continuous_states == 0);
        if (strcmp(lib->path, path) == 0 && want_me == lib->model_exchange) {
            lib->refs++;
            pthread_mutex_unlock(&lock);
            return lib;
        }
    }
    lib = calloc(1, sizeof *lib);
    if (!lib || !(lib->path = strdup(path))) {
        free(lib);
        pthread_mutex_unlock(&lock);
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    if (load(lib, kind, err, errlen) != 0) {
        unload(lib);
        pthread_mutex_unlock(&lock);
        return NULL;
    }
    lib->refs = 1;
    lib->next = opened;
    opened = lib;
    pthread_mutex_unlock(&lock);
    return lib;
}

void fmu_library_release(FmuLibrary *lib)
{
    FmuLibrary **p;
    if (!lib)
        return;
    pthread_mutex_lock(&lock);
    if (--lib->refs > 0) {
        pthread_mutex_unlock(&lock);
        return;
    }
    for (p = &opened; *p; p = &(*p)->next) {
        if (*p == lib) {
            *p = lib->next;
            break;
        }
    }
    pthread_mutex_unlock(&lock);
    unload(lib);
}
