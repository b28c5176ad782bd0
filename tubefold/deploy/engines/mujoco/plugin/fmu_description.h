/* fmu_description.h: what a host needs from an FMI 2.0 modelDescription.xml.
 *
 * The root's fmiVersion, guid and numberOfEventIndicators, each interface's
 * modelIdentifier and capability flags, every ScalarVariable's name, value reference,
 * causality and type, and the number of continuous states (ModelStructure/Derivatives).
 * A small XML reader of its own: elements, attributes, the five named entities and
 * character references; comments, processing instructions, CDATA and a DOCTYPE are
 * skipped.  Plain C99.
 */
#ifndef FMU_DESCRIPTION_H
#define FMU_DESCRIPTION_H

#include <stddef.h>

typedef enum { FMU_REAL, FMU_INTEGER, FMU_BOOLEAN, FMU_STRING, FMU_ENUMERATION, FMU_UNKNOWN_TYPE } FmuType;

typedef struct {
    char *name;
    unsigned value_reference;
    FmuType type;
    char causality[24];   /* "parameter", "input", "output", "local", ... ("local" if absent) */
    char variability[24]; /* "fixed", "tunable", "continuous", ... ("continuous" if absent) */
    int has_min, has_max; /* Real: the declared min and max (inclusive) */
    double min, max;
} FmuVariable;

typedef struct {
    char *identifier;           /* modelIdentifier; NULL: the interface is not offered */
    int can_get_and_set_state;  /* canGetAndSetFMUstate */
    int can_serialize_state;    /* canSerializeFMUstate */
    int once_per_process;       /* canBeInstantiatedOnlyOncePerProcess */
    int variable_step;          /* CS: canHandleVariableCommunicationStepSize */
    int completed_step_not_needed; /* ME: completedIntegratorStepNotNeeded */
} FmuInterface;

typedef struct {
    char fmi_version[16];
    char *guid;
    char *model_name;
    int event_indicators;
    int continuous_states;
    FmuInterface me, cs;
    FmuVariable *variables;
    int n_variables;
} FmuDescription;

/* Read path into d (zeroed first).  Returns 0, or -1 with a message in err. */
int fmu_description_read(const char *path, FmuDescription *d, char *err, size_t errlen);
void fmu_description_free(FmuDescription *d);
/* The variable called name, or NULL. */
const FmuVariable *fmu_description_find(const FmuDescription *d, const char *name);
const char *fmu_type_name(FmuType t);

#endif
