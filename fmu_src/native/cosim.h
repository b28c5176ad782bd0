/* cosim.h: the co-simulation step of the FMI layers (fmi2.c, fmi3.c), over model.h.
 *
 * A model without continuous states (N_CONTINUOUS_STATES = 0) computes its outputs from
 * its inputs: a step only checks that the inputs lie in the model's domain and moves
 * the time; time events due in the step are handled at its end.
 *
 * A model with continuous states is integrated over the communication step with its
 * inputs held (canInterpolateInputs = false) by an embedded Runge-Kutta method of order
 * 5(4) (the Dormand-Prince pair) with step-size control: the error estimate of each
 * state is kept below rtol |x| + rtol nominal.  At every accepted internal step the
 * event indicators are compared with those at its start; where one changed side
 * (FMI's > 0 / <= 0) the first crossing is located by bisection, each trial point a
 * fresh Runge-Kutta step from the start of the internal step, to a few ulps of time;
 * the states there come from such a step too (no interpolation).  Time events
 * (ModelEvent.next_time) end an internal step exactly.  At an event the model's
 * discrete states are updated until they settle (at most COSIM_MAX_ITERATIONS) and the
 * integration restarts from the states the update leaves.
 *
 * A step whose derivatives the model refuses (STATUS_DISCARD, the states outside its
 * domain) is retried with a quarter of the internal step, down to a few ulps of time;
 * then the whole communication step is discarded and the model restored to where the
 * step began.
 *
 * A model with its own step (config.h: MODEL_COSIM_STEP; model.h) is not integrated
 * here: a communication step checks the inputs (model_check_domain), settles the
 * discrete states at the first step, and is the model's model_cosim_step from t0
 * over h.  Plain C99.
 */
#ifndef COSIM_H
#define COSIM_H

#include "model.h"

#define COSIM_DEFAULT_RTOL 1.0e-10 /* when the master gives no tolerance */
#define COSIM_MAX_ITERATIONS 100   /* updates of the discrete states at one event */
#define COSIM_MAX_STEPS 1000000    /* internal steps per communication step */

/* What the solver keeps between steps (part of an FMU state: plain values). */
typedef struct {
    double rtol;       /* relative tolerance of the internal steps */
    double h;          /* the last accepted internal step [s] (0: none yet) */
    double next_event; /* time of the next time event [s] (INFINITY: none) */
    int terminate;     /* the model asked to end the simulation */
    int started;       /* the discrete states were settled at the start */
} CoSim;

/* A solver with tolerance rtol (not finite or <= 0: COSIM_DEFAULT_RTOL). */
MODEL_INTERNAL void cosim_init(CoSim *s, double rtol);

/* Settle the discrete states at time t (the event iteration at the end of
 * initialization), once per run; then time events are known. */
MODEL_INTERNAL Status cosim_start(CoSim *s, Model *m, double t, const ModelLog *log);

/* Advance the model from t0 over h > 0 to t1 = t0 + h with the inputs held (h: the
 * master's step size, as it gave it).  STATUS_OK: the model is at
 * t1 (or where it asked to terminate: *reached, and s->terminate set); STATUS_DISCARD:
 * the step cannot be taken, the model is as it was at t0; STATUS_ERROR: the model
 * failed.  Messages say why. */
MODEL_INTERNAL Status cosim_step(CoSim *s, Model *m, double t0, double h, double *reached, const ModelLog *log);

/* Plain-value checks of a CoSim read back from bytes. */
MODEL_INTERNAL int cosim_valid(const CoSim *s);

#endif
