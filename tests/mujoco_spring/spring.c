/* spring.c: LinearSpring, a trivial rotational-spring FMU (FMI 2.0, model exchange and
 * co-simulation in one binary) for the tests of the MuJoCo plugin tubefold.fmu_joint.
 *
 *     tau = k * p * theta
 *
 * theta (vr 0, input), tau (vr 1, output), k (vr 2, parameter), p (vr 3, input, start 1),
 * nan_above (vr 4, parameter): tau is NaN for theta > nan_above; discard_above (vr 5,
 * parameter): fmi2GetReal returns fmi2Discard for theta > discard_above; steps (vr 6,
 * output): the number of fmi2DoStep calls.  No states, no event indicators.  GUID: the
 * macro SPRING_GUID.  Only what a host of a spring law calls; plain C99.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef SPRING_GUID
#define SPRING_GUID "{spring}"
#endif

enum { VR_THETA, VR_TAU, VR_K, VR_P, VR_NAN_ABOVE, VR_DISCARD_ABOVE, VR_STEPS, N_VR };

typedef struct {
    double v[N_VR];
    double time;
    fmi2CallbackFunctions cb;
    char name[64];
} Spring;

static void defaults(Spring *s)
{
    memset(s->v, 0, sizeof s->v);
    s->v[VR_K] = 1.0;
    s->v[VR_P] = 1.0;
    s->v[VR_NAN_ABOVE] = 1e300;
    s->v[VR_DISCARD_ABOVE] = 1e300;
    s->time = 0.0;
}

static void say(Spring *s, fmi2Status status, const char *msg)
{
    if (s->cb.logger)
        s->cb.logger(s->cb.componentEnvironment, s->name, status, "logStatusError", "%s", msg);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    Spring *s;
    (void)type; (void)resources; (void)visible; (void)logging;
    if (!guid || strcmp(guid, SPRING_GUID) != 0) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                       "wrong GUID %s (this binary is %s)", guid ? guid : "(null)", SPRING_GUID);
        return NULL;
    }
    s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    if (cb)
        s->cb = *cb;
    strncpy(s->name, name ? name : "", sizeof s->name - 1);
    defaults(s);
    return s;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol, fmi2Real t, fmi2Real t0, fmi2Boolean stop, fmi2Real ts)
{
    (void)tol; (void)t; (void)stop; (void)ts;
    ((Spring *)c)->time = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { defaults((Spring *)c); return fmi2OK; }

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    Spring *s = (Spring *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_VR || vr[i] == VR_TAU || vr[i] == VR_STEPS || !isfinite(value[i])) {
            say(s, fmi2Error, "fmi2SetReal: not settable, or not finite");
            return fmi2Error;
        }
        s->v[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    Spring *s = (Spring *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_VR)
            return fmi2Error;
        if (vr[i] == VR_TAU) {
            double theta = s->v[VR_THETA];
            if (theta > s->v[VR_DISCARD_ABOVE]) {
                say(s, fmi2Discard, "theta is beyond discard_above");
                return fmi2Discard;
            }
            value[i] = theta > s->v[VR_NAN_ABOVE] ? NAN : s->v[VR_K] * s->v[VR_P] * theta;
        } else {
            value[i] = s->v[vr[i]];
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    (void)c; (void)vr; (void)v;
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{
    (void)c; (void)vr; (void)v;
    return n ? fmi2Error : fmi2OK;
}

/* model exchange */
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((Spring *)c)->time = t; return fmi2OK; }
fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e)
{
    (void)c;
    memset(e, 0, sizeof *e);
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no, fmi2Boolean *enter, fmi2Boolean *stop)
{
    (void)c; (void)no;
    *enter = fmi2False;
    *stop = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n)
{
    (void)c; (void)z;
    return n ? fmi2Error : fmi2OK;
}

/* co-simulation */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no)
{
    Spring *s = (Spring *)c;
    (void)no;
    if (!(h > 0.0) || fabs(t - s->time) > 1e-9 * (1.0 + fabs(t))) {
        say(s, fmi2Error, "fmi2DoStep: the step does not start where the last one ended");
        return fmi2Error;
    }
    s->time = t + h;
    s->v[VR_STEPS] += 1.0;
    return fmi2OK;
}
