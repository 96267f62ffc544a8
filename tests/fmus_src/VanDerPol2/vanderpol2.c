/* VanDerPol2: an FMI 2.0 test FMU for the master's tests (not a model of the joint) with both interfaces:
 * x0' = x1, x1' = mu (1 - x0^2) x1 - x0. Model Exchange exposes the two states; Co-Simulation integrates them
 * itself with `substeps` classic RK4 steps per fmi2DoStep. The API functions it does not need are generated at
 * build time as stubs returning fmi2Error (tests/fmus_src/testfmus.py). All state lives in the instance. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { VR_X0 = 1, VR_DER_X0, VR_X1, VR_DER_X1, VR_MU, VR_SUBSTEPS };

typedef struct {
    fmi2CallbackFunctions cb;
    char name[64];
    fmi2Type type;
    double x[2], mu, time;
    int substeps;
} Vdp;

static fmi2Status fail(Vdp *m, const char *msg)
{
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Error, "logStatusError", "%s", msg);
    return fmi2Error;
}

static void defaults(Vdp *m)
{
    m->x[0] = 2.0;
    m->x[1] = 0.0;
    m->mu = 1.0;
    m->time = 0.0;
    m->substeps = 100;
}

static void rhs(double mu, const double x[2], double dx[2])
{
    dx[0] = x[1];
    dx[1] = mu * (1.0 - x[0] * x[0]) * x[1] - x[0];
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    Vdp *m;
    (void)guid; (void)location; (void)visible; (void)logging;
    if (!cb) return NULL;
    m = (Vdp *)calloc(1, sizeof *m);
    if (!m) return NULL;
    m->cb = *cb;
    m->type = type;
    strncpy(m->name, name ? name : "", sizeof m->name - 1);
    defaults(m);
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
    ((Vdp *)c)->time = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c)
{
    defaults((Vdp *)c);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Vdp *m = (Vdp *)c;
    double dx[2];
    size_t i;
    rhs(m->mu, m->x, dx);
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_X0: v[i] = m->x[0]; break;
        case VR_DER_X0: v[i] = dx[0]; break;
        case VR_X1: v[i] = m->x[1]; break;
        case VR_DER_X1: v[i] = dx[1]; break;
        case VR_MU: v[i] = m->mu; break;
        default: return fail(m, "fmi2GetReal: unknown value reference");
        }
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    Vdp *m = (Vdp *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_X0: m->x[0] = v[i]; break;
        case VR_X1: m->x[1] = v[i]; break;
        case VR_MU: m->mu = v[i]; break;
        default: return fail(m, "fmi2SetReal: not a settable value reference");
        }
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    Vdp *m = (Vdp *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != VR_SUBSTEPS) return fail(m, "fmi2GetInteger: unknown value reference");
        v[i] = m->substeps;
    }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    Vdp *m = (Vdp *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != VR_SUBSTEPS || v[i] < 1) return fail(m, "fmi2SetInteger: substeps must be at least 1");
        m->substeps = v[i];
    }
    return fmi2OK;
}

/* Co-Simulation */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Vdp *m = (Vdp *)c;
    double dt = h / m->substeps, k1[2], k2[2], k3[2], k4[2], y[2];
    int s, i;
    (void)noSetPrior;
    if (m->type != fmi2CoSimulation) return fail(m, "fmi2DoStep: instantiated for Model Exchange");
    for (s = 0; s < m->substeps; s++) {
        rhs(m->mu, m->x, k1);
        for (i = 0; i < 2; i++) y[i] = m->x[i] + 0.5 * dt * k1[i];
        rhs(m->mu, y, k2);
        for (i = 0; i < 2; i++) y[i] = m->x[i] + 0.5 * dt * k2[i];
        rhs(m->mu, y, k3);
        for (i = 0; i < 2; i++) y[i] = m->x[i] + dt * k3[i];
        rhs(m->mu, y, k4);
        for (i = 0; i < 2; i++) m->x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    m->time = t + h;
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{
    (void)c; (void)s;
    *v = fmi2False;
    return fmi2Discard;
}

/* Model Exchange */
fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    (void)c;
    memset(info, 0, sizeof *info);
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior, fmi2Boolean *event,
                                       fmi2Boolean *terminate)
{
    (void)c; (void)noSetPrior;
    *event = *terminate = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t)
{
    ((Vdp *)c)->time = t;
    return fmi2OK;
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    Vdp *m = (Vdp *)c;
    if (nx != 2) return fail(m, "fmi2SetContinuousStates: 2 states");
    m->x[0] = x[0];
    m->x[1] = x[1];
    return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    Vdp *m = (Vdp *)c;
    if (nx != 2) return fail(m, "fmi2GetContinuousStates: 2 states");
    x[0] = m->x[0];
    x[1] = m->x[1];
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx)
{
    Vdp *m = (Vdp *)c;
    if (nx != 2) return fail(m, "fmi2GetDerivatives: 2 states");
    rhs(m->mu, m->x, dx);
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz)
{
    (void)z;
    return nz == 0 ? fmi2OK : fail((Vdp *)c, "fmi2GetEventIndicators: no event indicators");
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    Vdp *m = (Vdp *)c;
    if (nx != 2) return fail(m, "fmi2GetNominalsOfContinuousStates: 2 states");
    x[0] = x[1] = 1.0;
    return fmi2OK;
}
