/* fmi_common.h: what the FMI 2.0 and FMI 3.0 layers (fmi2.c, fmi3.c) share.
 *
 * No FMI header, no FMI type: the log categories of the modelDescription and the checks
 * the variable table alone decides (model_variables[], model.h), with their messages.
 * A check that fails logs the reason with STATUS_ERROR through the layer's ModelLog (the
 * layer adds the name of the FMI function) and returns 0.  Plain C99.
 */
#ifndef FMI_COMMON_H
#define FMI_COMMON_H

#include <stddef.h>
#include <stdint.h>

#include "model.h"

/* The LogCategories of the modelDescription (fmu_src/model_description.py, LOG_CATEGORIES). */
enum { CAT_WARNING, CAT_DISCARD, CAT_ERROR, CAT_FATAL, CAT_EVENTS, CAT_ALL, N_CATEGORIES };
extern MODEL_INTERNAL const char *const fmi_categories[N_CATEGORIES];

/* The index of category `name`, or -1 if it is none of them. */
MODEL_INTERNAL int fmi_category_index(const char *name);
/* The category of a message: `category` if it is one, else the one of its status. */
MODEL_INTERNAL int fmi_message_category(const char *category, Status status);

/* May variable vr be set with a setter of `type` now?  type_name completes "is not a..."
 * (" Real", "n Integer", " Float64", ...); `initialized`: the initialization is over
 * (a fixed parameter cannot change); `continuous_time`: only continuous inputs may be
 * set (model exchange); `state`: the layer's name of the current state. */
MODEL_INTERNAL int fmi_settable(unsigned vr, VariableType type, const char *type_name, int initialized,
                                int continuous_time, const char *state, const ModelLog *log);
/* May variable vr be read with a getter of `type`? */
MODEL_INTERNAL int fmi_readable(unsigned vr, VariableType type, const char *type_name, const ModelLog *log);
/* A value for Real variable vr: finite, and inside the declared range for a parameter
 * (an input beyond its range is the model's to answer: STATUS_DISCARD, a solver may overshoot). */
MODEL_INTERNAL int fmi_real_value(unsigned vr, double value, const ModelLog *log);
/* A value for Integer variable vr: inside the declared range. */
MODEL_INTERNAL int fmi_integer_value(unsigned vr, long long value, const ModelLog *log);
/* A getter or setter of a type the model has no variables of: 1 if there is nothing to do
 * (nvr = 0), else 0 and the message for the first value reference. */
MODEL_INTERNAL int fmi_no_variables(const char *type_name, size_t nvr, unsigned first_vr, const ModelLog *log);

/* A new model with its start values, or NULL if out of memory; free() frees it. */
MODEL_INTERNAL Model *fmi_model_new(void);
/* The model as new: all zeros, then the start value of every parameter and input
 * through model_set_real / model_set_integer. */
MODEL_INTERNAL void fmi_model_reset(Model *m);

/* Values for the continuous states: every one finite (else the message for the first). */
MODEL_INTERNAL int fmi_finite_states(const double x[], size_t n, const ModelLog *log);

/* FMU states.  A state is one block: the layer's header, which begins with an FmiStateTag,
 * then the model's bytes (model_state_size, model.h).  A layer keeps its own header fields
 * and their checks; these functions frame the block, copy the model's bytes and restore
 * them. */
typedef struct {
    uint32_t magic; /* fmi_state_magic of the layer's */
    uint32_t size;  /* of the whole block, header included */
} FmiStateTag;

/* The tag's magic: the layer's, mixed with the model's name (a state of one model is not
 * another's). */
MODEL_INTERNAL uint32_t fmi_state_magic(uint32_t layer_magic);
/* The size of a state block whose layer header has header_size bytes. */
MODEL_INTERNAL size_t fmi_state_size(size_t header_size);
/* Write a state: tag the header (magic, size), then header and the model's bytes into
 * *state (a block of this layer, reused; a new one if *state is NULL).  0: out of memory
 * (logged), *state unchanged. */
MODEL_INTERNAL int fmi_state_save(void **state, uint32_t layer_magic, void *header, size_t header_size,
                                  const Model *m, const ModelLog *log);
/* Are `bytes` (size bytes) a state block of this layer (size, magic, the tag's size)?
 * 0: the message says why. */
MODEL_INTERNAL int fmi_state_tagged(const void *bytes, size_t size, uint32_t layer_magic, size_t header_size,
                                    const ModelLog *log);
/* Restore the model's bytes of a state block (its layer header checked): into a new model,
 * the parameters and inputs checked as their setters would, then model_state_restored.
 * STATUS_ERROR with the message, m unchanged, if they are not a state of this model. */
MODEL_INTERNAL Status fmi_state_restore(Model *m, const unsigned char *block, size_t header_size,
                                        const ModelLog *log);
/* A copy of the size bytes into *state (reused; a new block if *state is NULL).  0: out
 * of memory (logged), *state unchanged. */
MODEL_INTERNAL int fmi_state_copy(void **state, const void *bytes, size_t size, const ModelLog *log);

#endif
