/* model.h: the interface between a model (fmu_src/models/<Name>/model.c) and the FMI
 * layers (fmi2.c, fmi3.c, and cosim.c, the co-simulation solver they share).
 *
 * The layers own everything FMI: the state machines, argument checks, the checks that
 * the variable table alone decides (value reference known, type, causality and
 * variability allow the call in the current state, value finite, a parameter within its
 * declared min and max), variadic logging, the FMU states as bytes, time, statuses, the
 * event iteration and, in co-simulation, the integration of the continuous states.  They
 * know a model only through model_variables[] (generated from its variable table) and
 * the counts of its config.h.
 *
 * A model owns its variables' values and what they mean: it stores what a layer has
 * already checked, checks the parameters together (model_configure), computes the
 * outputs, the derivatives of its continuous states, the event indicators and the
 * directional derivatives, and keeps its discrete states.  It knows nothing of FMI: no
 * FMI type, no FMI header, no mode; where evaluation differs between modes the layer
 * says which rule applies (Evaluation).  Messages go through the ModelLog a layer passes.
 *
 * config.h of each model (generated): MODEL_IDENTIFIER, MODEL_NAME, N_VARIABLES,
 * N_CONTINUOUS_STATES, N_EVENT_INDICATORS and the value references VR_<NAME>.  A model
 * with continuous states implements the state functions below, one with event
 * indicators model_event_indicators; the layers call them only then.  A model whose
 * config.h defines MODEL_COSIM_STEP integrates its states in co-simulation itself
 * (model_cosim_start, model_cosim_step) instead of the layers' solver (cosim.h).
 *
 * Value references are the indices of model_variables[].  Plain C99.
 */
#ifndef MODEL_H
#define MODEL_H

#include <math.h>
#include <stddef.h>

#include "strict_fp.h" /* no fused multiply-add: outputs as tubefold's, bit for bit */
#include "config.h" /* MODEL_IDENTIFIER, N_VARIABLES, N_CONTINUOUS_STATES, N_EVENT_INDICATORS, VR_* */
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
typedef enum { CAUSALITY_PARAMETER, CAUSALITY_INPUT, CAUSALITY_OUTPUT, CAUSALITY_LOCAL } Causality;
typedef enum { VARIABILITY_FIXED, VARIABILITY_TUNABLE, VARIABILITY_DISCRETE, VARIABILITY_CONTINUOUS } Variability;

/* One row of the variable table (generated from the model's variables.py). */
typedef struct {
    const char *name;
    const char *unit;        /* "" for none */
    VariableType type;
    Causality causality;
    Variability variability;
    int bounded;             /* min or max is declared */
    double min, max;         /* inclusive; an undeclared one is infinite */
    double start;            /* the default (calculated variables: 0, unused) */
} VariableInfo;

/* Index = value reference (model_variables.c, generated). */
extern MODEL_INTERNAL const VariableInfo model_variables[N_VARIABLES];
/* The GUID / instantiation token of this build (token.c, written by the build). */
extern MODEL_INTERNAL const char model_instantiation_token[];

/* Is v finite and inside the declared bounds of variable vr?  (A model checks restored
 * FMU states with it.) */
static inline int model_in_bounds(unsigned vr, double v)
{
    const VariableInfo *info = &model_variables[vr];
    return isfinite(v) && (!info->bounded || (info->min <= v && v <= info->max));
}

/* Messages from the model: the layer's variadic logger (printf format) and its context.
 * category NULL: the layer picks it from the status. */
typedef void (*ModelLogger)(void *env, Status status, const char *category, const char *format, ...);
typedef struct {
    ModelLogger log;
    void *env;
} ModelLog;

/* Which discrete state the outputs follow. */
typedef enum {
    EVALUATE_FOLLOW, /* the one of the current inputs and states: co-simulation, initialization */
    EVALUATE_ACTIVE  /* the model's discrete state as it stands: model exchange, event and
                        continuous-time mode (it changes only in model_update_discrete_states) */
} Evaluation;

/* What an event update did (model_update_discrete_states). */
typedef struct {
    int again;             /* the discrete states need another update at the same time */
    int states_changed;    /* the continuous states jumped */
    int nominals_changed;  /* their nominal values changed */
    int terminate;         /* the model asks to end the simulation */
    int next_time_defined; /* a time event is due at next_time */
    double next_time;
} ModelEvent;

typedef struct Model Model;

/* Life cycle: a layer allocates model_size() bytes (fmi_model_new, zeroed) and frees
 * them; model_reset sets the start values, nothing configured. */
MODEL_INTERNAL size_t model_size(void);
MODEL_INTERNAL void model_reset(Model *m);

/* Setters: the layer has checked that vr is a variable of this type that may be set
 * now and that value is finite (and, for a parameter, inside the declared bounds). */
MODEL_INTERNAL Status model_set_real(Model *m, unsigned vr, double value, const ModelLog *log);
MODEL_INTERNAL Status model_set_integer(Model *m, unsigned vr, int value, const ModelLog *log);

/* Check the parameters together and derive what the outputs need; at the end of
 * initialization (and before any output is read).  STATUS_ERROR with a message naming
 * the variables and values otherwise.  A model with states sets them from the
 * parameters here. */
MODEL_INTERNAL Status model_configure(Model *m, const ModelLog *log);
MODEL_INTERNAL int model_configured(const Model *m);

/* Getters of any variable of the type.  Outputs need a configured model; an input
 * outside the model's domain gives STATUS_DISCARD (values: at the nearest end of it). */
MODEL_INTERNAL Status model_get_real(Model *m, unsigned vr, Evaluation how, double *value, const ModelLog *log);
MODEL_INTERNAL Status model_get_integer(Model *m, unsigned vr, int *value, const ModelLog *log);

/* Do the current inputs lie in the model's domain? (co-simulation: the step is
 * discarded if not) */
MODEL_INTERNAL Status model_check_domain(Model *m, const ModelLog *log);

/* The independent variable: the layer tells the model the time of the values. */
MODEL_INTERNAL void model_set_time(Model *m, double time);

#if N_CONTINUOUS_STATES > 0
/* The continuous states x (N_CONTINUOUS_STATES of them), configured model. */
MODEL_INTERNAL void model_get_states(const Model *m, double x[]);
/* The layer has checked that every x[i] is finite.  STATUS_DISCARD: outside the
 * model's domain (the solver retries a smaller step). */
MODEL_INTERNAL Status model_set_states(Model *m, const double x[], const ModelLog *log);
MODEL_INTERNAL Status model_get_derivatives(Model *m, double dx[], const ModelLog *log);
MODEL_INTERNAL void model_get_nominals(const Model *m, double nominal[]);
#endif

#if N_EVENT_INDICATORS > 0
/* Event indicators (N_EVENT_INDICATORS of them), configured model.  Each is > 0 on one
 * side of an event and <= 0 on the other (FMI's convention: a change between the two is
 * an event). */
MODEL_INTERNAL Status model_event_indicators(Model *m, double z[], const ModelLog *log);
#endif

/* Event mode: the discrete states become those of the current inputs and states; *ev
 * says what else happened (time events included). */
MODEL_INTERNAL Status model_update_discrete_states(Model *m, ModelEvent *ev, const ModelLog *log);
/* The current values are an accepted point (the solver completed a step there, or
 * continuous-time mode starts there).  Returns 1 if an event must be handled now. */
MODEL_INTERNAL int model_step_completed(Model *m);

#ifdef MODEL_COSIM_STEP
/* Co-simulation with the model's own step.  model_cosim_start: the instance is a
 * co-simulation one, configured, at the start of its run (the end of initialization).
 * model_cosim_step: advance from t0 over h > 0 (the master's step size as given; the
 * step ends at t0 + h) with the current inputs (the layer has checked them with
 * model_check_domain and settled the discrete states at the start); the model's
 * discrete states follow its values at the step's end.  STATUS_DISCARD: the step cannot
 * be taken (the message says why) and the model is as it was at t0. */
MODEL_INTERNAL void model_cosim_start(Model *m);
MODEL_INTERNAL Status model_cosim_step(Model *m, double t0, double h, const ModelLog *log);
#endif

/* d unknown / d known at the current values; STATUS_ERROR with a message for a pair
 * that is not one. */
MODEL_INTERNAL Status model_partial_derivative(Model *m, unsigned unknown, unsigned known, Evaluation how,
                                              double *value, const ModelLog *log);

/* The model's state as bytes (values and discrete states, no pointers): for FMU states. */
MODEL_INTERNAL size_t model_state_size(void);
MODEL_INTERNAL void model_state_save(const Model *m, unsigned char *bytes);
/* STATUS_ERROR (model unchanged) if the bytes are not a state of this model. */
MODEL_INTERNAL Status model_state_restore(Model *m, const unsigned char *bytes, const ModelLog *log);

#endif
