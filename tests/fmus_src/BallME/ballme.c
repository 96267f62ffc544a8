/* BallME: an FMI 2.0 Model Exchange test FMU for the master's tests (ball_model.h). It refuses
 * fmi2CoSimulation; the API functions it does not need are generated at build time as stubs returning
 * fmi2Error (tests/fmus_src/testfmus.py). All state lives in the instance. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "ball_model.h"

typedef struct {
    fmi2CallbackFunctions cb;
    char name[64]; /* a copy: the importer's string need not outlive fmi2Instantiate */
    BallState b;
} Ball;

static fmi2Status fail(Ball *m, const char *msg)
{
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Error, "logStatusError", "%s", msg);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    Ball *m;
    (void)guid; (void)location; (void)visible; (void)logging;
    if (type != fmi2ModelExchange || !cb) return NULL;
    m = (Ball *)calloc(1, sizeof *m);
    if (!m) return NULL;
    m->cb = *cb;
    strncpy(m->name, name ? name : "", sizeof m->name - 1);
    ball_defaults(&m->b);
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[])
{
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0, fmi2Boolean stopDef,
                               fmi2Real stop)
{
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Ball *)c)->b.time = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c)
{
    ball_defaults(&((Ball *)c)->b);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Ball *m = (Ball *)c;
    double dx[2], *p;
    size_t i;
    for (i = 0; i < n; i++) {
        if (!(p = ball_real(&m->b, vr[i], dx))) return fail(m, "fmi2GetReal: unknown value reference");
        v[i] = *p;
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    Ball *m = (Ball *)c;
    double dx[2], *p;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] == VR_DER_H || vr[i] == VR_DER_V || !(p = ball_real(&m->b, vr[i], dx)))
            return fail(m, "fmi2SetReal: not a settable value reference");
        *p = v[i];
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    Ball *m = (Ball *)c;
    int *p;
    size_t i;
    for (i = 0; i < n; i++) {
        if (!(p = ball_int(&m->b, vr[i]))) return fail(m, "fmi2GetInteger: unknown value reference");
        v[i] = *p;
    }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    Ball *m = (Ball *)c;
    int *p;
    size_t i;
    for (i = 0; i < n; i++) {
        if (!(p = ball_int(&m->b, vr[i]))) return fail(m, "fmi2SetInteger: unknown value reference");
        *p = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    Ball *m = (Ball *)c;
    info->valuesOfContinuousStatesChanged = ball_event(&m->b) ? fmi2True : fmi2False;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = m->b.terminate ? fmi2True : fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior, fmi2Boolean *event,
                                       fmi2Boolean *terminate)
{
    (void)c; (void)noSetPrior;
    *event = fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t)
{
    ((Ball *)c)->b.time = t;
    return fmi2OK;
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    Ball *m = (Ball *)c;
    if (nx != 2) return fail(m, "fmi2SetContinuousStates: the ball has 2 states");
    m->b.h = x[0];
    m->b.v = x[1];
    return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    Ball *m = (Ball *)c;
    if (nx != 2) return fail(m, "fmi2GetContinuousStates: the ball has 2 states");
    x[0] = m->b.h;
    x[1] = m->b.v;
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx)
{
    Ball *m = (Ball *)c;
    if (nx != 2) return fail(m, "fmi2GetDerivatives: the ball has 2 states");
    ball_derivatives(&m->b, dx);
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz)
{
    Ball *m = (Ball *)c;
    if (nz != 1) return fail(m, "fmi2GetEventIndicators: the ball has 1 event indicator");
    z[0] = ball_indicator(&m->b);
    return fmi2OK;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    Ball *m = (Ball *)c;
    if (nx != 2) return fail(m, "fmi2GetNominalsOfContinuousStates: the ball has 2 states");
    x[0] = x[1] = 1.0;
    return fmi2OK;
}
