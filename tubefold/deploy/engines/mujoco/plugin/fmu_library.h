/* fmu_library.h: an FMI 2.0 FMU opened for hosting: unpacked, described, its binary
 * loaded and its functions resolved.
 *
 * fmu_library_open(path, interface) unpacks an .fmu into a fresh temporary directory
 * (or takes a directory that holds an unpacked FMU), reads its modelDescription.xml,
 * picks the interface (model exchange where offered and the FMU has no continuous
 * states, else co-simulation; or the one asked for) and dlopens
 * binaries/<platform>/<modelIdentifier>.so.  Opened FMUs are shared: the same path and
 * interface give the same FmuLibrary (reference counted, thread-safe); the last
 * fmu_library_release unloads the binary and removes the temporary directory.
 * POSIX (dlopen, mkdtemp, nftw).
 */
#ifndef FMU_LIBRARY_H
#define FMU_LIBRARY_H

#include <stddef.h>

#include "fmi2FunctionTypes.h"
#include "fmu_description.h"

typedef enum { FMU_AUTO, FMU_MODEL_EXCHANGE, FMU_CO_SIMULATION } FmuInterfaceKind;

typedef struct FmuLibrary {
    char *path;          /* as given */
    char *dir;           /* the unpacked FMU */
    char *resource_uri;  /* file:// URI of dir/resources */
    int owns_dir;        /* dir is a temporary directory of ours */
    FmuDescription description;
    int model_exchange;  /* the interface in use: 1 model exchange, 0 co-simulation */
    const FmuInterface *interface;
    void *handle;
    int refs;
    struct FmuLibrary *next;

    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization_mode;
    fmi2ExitInitializationModeTYPE *exit_initialization_mode;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2GetFMUstateTYPE *get_state;       /* NULL unless canGetAndSetFMUstate */
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *serialized_state_size; /* NULL unless canSerializeFMUstate too */
    fmi2SerializeFMUstateTYPE *serialize_state;
    fmi2DeSerializeFMUstateTYPE *deserialize_state;
    /* model exchange */
    fmi2EnterEventModeTYPE *enter_event_mode;
    fmi2NewDiscreteStatesTYPE *new_discrete_states;
    fmi2EnterContinuousTimeModeTYPE *enter_continuous_time_mode;
    fmi2CompletedIntegratorStepTYPE *completed_integrator_step;
    fmi2SetTimeTYPE *set_time;
    fmi2GetEventIndicatorsTYPE *get_event_indicators;
    /* co-simulation */
    fmi2DoStepTYPE *do_step;
} FmuLibrary;

/* The FMU at path (an .fmu file or a directory with modelDescription.xml), through
 * interface; NULL with a message in err. */
FmuLibrary *fmu_library_open(const char *path, FmuInterfaceKind interface, char *err, size_t errlen);
void fmu_library_release(FmuLibrary *lib);

#endif
