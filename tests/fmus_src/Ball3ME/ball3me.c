/* Ball3ME: the bouncing ball of ball_model.h as an FMI 3.0 Model Exchange test FMU for the master's tests.
 * Only fmi3InstantiateModelExchange is defined; the API functions it does not need are generated at build
 * time as stubs returning fmi3Error (tests/fmus_src/testfmus.py). All state lives in the instance. */
#include <stdlib.h>

#include "fmi3Functions.h"
#include "../BallME/ball_model.h"

typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    BallState b;
} Ball;

static fmi3Status fail(Ball *m, const char *msg)
{
    if (m->log) m->log(m->env, fmi3Error, "logStatusError", msg);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean logging, fmi3InstanceEnvironment env, fmi3LogMessageCallback log)
{
    Ball *m;
    (void)name; (void)token; (void)resources; (void)visible; (void)logging;
    m = (Ball *)calloc(1, sizeof *m);
    if (!m) return NULL;
    m->env = env;
    m->log = log;
    ball_defaults(&m->b);
    return m;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[])
{
    (void)c; (void)on; (void)n; (void)cats;
    return fmi3OK;
}
fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDef, fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean stopDef, fmi3Float64 stop)
{
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Ball *)c)->b.time = t0;
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c)
{
    ball_defaults(&((Ball *)c)->b);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv)
{
    Ball *m = (Ball *)c;
    double dx[2], *p;
    size_t i;
    if (nv != n) return fail(m, "fmi3GetFloat64: nValues != nValueReferences");
    for (i = 0; i < n; i++) {
        if (vr[i] == 0) { v[i] = m->b.time; continue; }
        if (!(p = ball_real(&m->b, vr[i], dx))) return fail(m, "fmi3GetFloat64: unknown value reference");
        v[i] = *p;
    }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv)
{
    Ball *m = (Ball *)c;
    double dx[2], *p;
    size_t i;
    if (nv != n) return fail(m, "fmi3SetFloat64: nValues != nValueReferences");
    for (i = 0; i < n; i++) {
        if (vr[i] == VR_DER_H || vr[i] == VR_DER_V || !(p = ball_real(&m->b, vr[i], dx)))
            return fail(m, "fmi3SetFloat64: not a settable value reference");
        *p = v[i];
    }
    return fmi3OK;
}
fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[], size_t nv)
{
    Ball *m = (Ball *)c;
    int *p;
    size_t i;
    if (nv != n) return fail(m, "fmi3GetInt32: nValues != nValueReferences");
    for (i = 0; i < n; i++) {
        if (!(p = ball_int(&m->b, vr[i]))) return fail(m, "fmi3GetInt32: unknown value reference");
        v[i] = *p;
    }
    return fmi3OK;
}
fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 v[], size_t nv)
{
    Ball *m = (Ball *)c;
    int *p;
    size_t i;
    if (nv != n) return fail(m, "fmi3SetInt32: nValues != nValueReferences");
    for (i = 0; i < n; i++) {
        if (!(p = ball_int(&m->b, vr[i]))) return fail(m, "fmi3SetInt32: unknown value reference");
        *p = v[i];
    }
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *again, fmi3Boolean *terminate,
                                    fmi3Boolean *nominalsChanged, fmi3Boolean *statesChanged,
                                    fmi3Boolean *timeDefined, fmi3Float64 *nextTime)
{
    Ball *m = (Ball *)c;
    *statesChanged = ball_event(&m->b) ? fmi3True : fmi3False;
    *again = fmi3False;
    *terminate = m->b.terminate ? fmi3True : fmi3False;
    *nominalsChanged = fmi3False;
    *timeDefined = fmi3False;
    *nextTime = 0.0;
    return fmi3OK;
}
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetPrior, fmi3Boolean *event,
                                       fmi3Boolean *terminate)
{
    (void)c; (void)noSetPrior;
    *event = fmi3False;
    *terminate = fmi3False;
    return fmi3OK;
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t)
{
    ((Ball *)c)->b.time = t;
    return fmi3OK;
}
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx)
{
    Ball *m = (Ball *)c;
    if (nx != 2) return fail(m, "fmi3SetContinuousStates: the ball has 2 states");
    m->b.h = x[0];
    m->b.v = x[1];
    return fmi3OK;
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx)
{
    Ball *m = (Ball *)c;
    if (nx != 2) return fail(m, "fmi3GetContinuousStates: the ball has 2 states");
    x[0] = m->b.h;
    x[1] = m->b.v;
    return fmi3OK;
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t nx)
{
    Ball *m = (Ball *)c;
    if (nx != 2) return fail(m, "fmi3GetContinuousStateDerivatives: the ball has 2 states");
    ball_derivatives(&m->b, dx);
    return fmi3OK;
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t nz)
{
    Ball *m = (Ball *)c;
    if (nz != 1) return fail(m, "fmi3GetEventIndicators: the ball has 1 event indicator");
    z[0] = ball_indicator(&m->b);
    return fmi3OK;
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx)
{
    Ball *m = (Ball *)c;
    if (nx != 2) return fail(m, "fmi3GetNominalsOfContinuousStates: the ball has 2 states");
    x[0] = x[1] = 1.0;
    return fmi3OK;
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nx) { (void)c; *nx = 2; return fmi3OK; }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nz) { (void)c; *nz = 1; return fmi3OK; }
