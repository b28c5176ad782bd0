/* model.h: the interface between a model (model.c, the kink joint) and an FMI layer
 * (fmi2.c; an FMI 3.0 layer can sit on the same model).
 *
 * The layer owns everything FMI: the state machine, argument checks, the checks that
 * the variable table alone decides (value reference known, type, causality and
 * variability allow the call in the current state, value finite, within the declared
 * min and max), variadic logging, the FMU states as bytes, time and statuses.  It knows
 * the variables only through model_variables[] (generated from fmu_src/variables.py)
 * and the counts in config.h.
 *
 * The model owns the variables' values and what they mean: it stores what the layer
 * has already checked, checks the parameters together (model_configure), computes the
 * outputs, the event indicators and the directional derivatives, and keeps its
 * discrete state (the active branch of the law).  It knows nothing of FMI: no FMI type,
 * no FMI header, no mode; where evaluation differs between modes the layer says which
 * rule applies (Evaluation).  Messages go through the ModelLog the layer passes.
 *
 * Value references are the indices of model_variables[].  Plain C99.
 */
#ifndef MODEL_H
#define MODEL_H

#include <stddef.h>

#include "config.h" /* MODEL_IDENTIFIER, N_VARIABLES, N_EVENT_INDICATORS, the value references */
#include "repr.h"   /* model_repr(): Python's repr() of a double, for messages */

/* Symbols shared between the FMU's C files, not exported from the shared library. */
#if defined(__GNUC__) && !defined(_WIN32) && !defined(__CYGWIN__)
#define MODEL_INTERNAL __attribute__((visibility("hidden")))
#else
#define MODEL_INTERNAL
#endif

/* Statuses in FMI's order (a layer converts them one to one). */
typedef enum { STATUS_OK, STATUS_WARNING, STATUS_DISCARD, STATUS_ERROR, STATUS_FATAL } Status;

typedef enum { TYPE_REAL, TYPE_INTEGER } VariableType;
typedef enum { CAUSALITY_PARAMETER, CAUSALITY_INPUT, CAUSALITY_OUTPUT } Causality;
typedef enum { VARIABILITY_FIXED, VARIABILITY_TUNABLE, VARIABILITY_CONTINUOUS } Variability;

/* One row of the variable table (fmu_src/variables.py). */
typedef struct {
    const char *name;
    const char *unit;        /* "" for none */
    VariableType type;
    Causality causality;
    Variability variability;
    int bounded;             /* min and max are declared */
    double min, max;         /* inclusive */
    double start;            /* the default (outputs: 0, unused) */
} VariableInfo;

/* Index = value reference (model_variables.c, generated). */
extern MODEL_INTERNAL const VariableInfo model_variables[N_VARIABLES];
/* The GUID / instantiation token of this build (kink_tables.c, generated). */
extern MODEL_INTERNAL const char model_instantiation_token[];

/* Messages from the model: the layer's variadic logger (printf format) and its context.
 * category NULL: the layer picks it from the status. */
typedef void (*ModelLogger)(void *env, Status status, const char *category, const char *format, ...);
typedef struct {
    ModelLogger log;
    void *env;
} ModelLog;

/* Which branch of the law the outputs follow. */
typedef enum {
    EVALUATE_FOLLOW, /* the branch of the current input: co-simulation, initialization, event mode */
    EVALUATE_ACTIVE  /* the active branch (the discrete state), continued: ME continuous-time mode */
} Evaluation;

typedef struct Model Model;

/* Life cycle.  model_create returns NULL if out of memory; the model holds the start values. */
MODEL_INTERNAL Model *model_create(void);
MODEL_INTERNAL void model_free(Model *m);
MODEL_INTERNAL void model_reset(Model *m); /* start values, nothing configured */

/* Setters: the layer has checked that vr is a variable of this type that may be set
 * now and that value is finite and inside the declared bounds.  A parameter set
 * un-configures the model (model_configure must run again). */
MODEL_INTERNAL Status model_set_real(Model *m, unsigned vr, double value, const ModelLog *log);
MODEL_INTERNAL Status model_set_integer(Model *m, unsigned vr, int value, const ModelLog *log);

/* Check the parameters together and derive what the outputs need; at the end of
 * initialization (and before any output is read).  STATUS_ERROR with a message naming
 * the variables and values otherwise. */
MODEL_INTERNAL Status model_configure(Model *m, const ModelLog *log);
MODEL_INTERNAL int model_configured(const Model *m);

/* Getters of any variable of the type.  Outputs need a configured model; an input
 * outside the model's domain gives STATUS_DISCARD (values: at the nearest end of it). */
MODEL_INTERNAL Status model_get_real(Model *m, unsigned vr, Evaluation how, double *value, const ModelLog *log);
MODEL_INTERNAL Status model_get_integer(Model *m, unsigned vr, int *value, const ModelLog *log);

/* Does the current input lie in the domain? (co-simulation: the step is discarded if not) */
MODEL_INTERNAL Status model_check_domain(Model *m, const ModelLog *log);

/* Event indicators (N_EVENT_INDICATORS of them), configured model. */
MODEL_INTERNAL Status model_event_indicators(Model *m, double z[], size_t nz, const ModelLog *log);
/* Event mode: the active branch becomes the input's (at a break point exactly, the one
 * the input moves into since the last accepted point); returns 1 if it changed. */
MODEL_INTERNAL int model_update_discrete_states(Model *m, const ModelLog *log);
/* The current input is an accepted point (the solver completed a step there, or
 * continuous-time mode starts there).  Returns 1 if the input has left the active
 * branch: an event must be handled. */
MODEL_INTERNAL int model_step_completed(Model *m);

/* d unknown / d known (Real outputs w.r.t. Real inputs or parameters) at the current
 * values; STATUS_ERROR with a message for a pair that is not one. */
MODEL_INTERNAL Status model_partial_derivative(Model *m, unsigned unknown, unsigned known, Evaluation how,
                                              double *value, const ModelLog *log);

/* The model's state as bytes (values and discrete state, no pointers): for FMU states. */
MODEL_INTERNAL size_t model_state_size(void);
MODEL_INTERNAL void model_state_save(const Model *m, unsigned char *bytes);
/* STATUS_ERROR (model unchanged) if the bytes are not a state of this model. */
MODEL_INTERNAL Status model_state_restore(Model *m, const unsigned char *bytes, const ModelLog *log);

#endif
