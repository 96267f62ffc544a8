/* LagME: an FMI 2.0 Model Exchange test FMU for the master's tests (not a model of the joint): the
 * first-order lag tau y' = k u - y, whose gain k steps from 1 to k_after at the time event t_switch
 * (announced through nextEventTime), and whose Boolean latched becomes true at the first completed
 * integrator step with y > threshold (a step event: fmi2CompletedIntegratorStep asks for event mode).
 * No event indicators. The API functions it does not need are generated at build time as stubs returning
 * fmi2Error (tests/fmus_src/testfmus.py). All state lives in the instance. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { VR_U = 1, VR_Y, VR_DER_Y, VR_TAU, VR_T_SWITCH, VR_K_AFTER, VR_THRESHOLD, VR_K, VR_LATCHED, N_VR };

typedef struct {
    fmi2CallbackFunctions cb;
    char name[64];
    double real[N_VR];
    int latched;
    double time;
} Lag;

static fmi2Status fail(Lag *m, const char *msg)
{
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Error, "logStatusError", "%s", msg);
    return fmi2Error;
}

static void defaults(Lag *m)
{
    memset(m->real, 0, sizeof m->real);
    m->real[VR_TAU] = 0.1;
    m->real[VR_T_SWITCH] = 0.5;
    m->real[VR_K_AFTER] = 2.0;
    m->real[VR_THRESHOLD] = 0.5;
    m->real[VR_K] = 1.0;
    m->latched = 0;
    m->time = 0.0;
}

static double derivative(const Lag *m)
{
    return (m->real[VR_K] * m->real[VR_U] - m->real[VR_Y]) / m->real[VR_TAU];
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    Lag *m;
    (void)guid; (void)location; (void)visible; (void)logging;
    if (type != fmi2ModelExchange || !cb) return NULL;
    m = (Lag *)calloc(1, sizeof *m);
    if (!m) return NULL;
    m->cb = *cb;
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
    ((Lag *)c)->time = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Lag *m = (Lag *)c;
    m->real[VR_K] = m->time >= m->real[VR_T_SWITCH] ? m->real[VR_K_AFTER] : 1.0;
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c)
{
    defaults((Lag *)c);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Lag *m = (Lag *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] < VR_U || vr[i] > VR_K) return fail(m, "fmi2GetReal: unknown value reference");
        v[i] = vr[i] == VR_DER_Y ? derivative(m) : m->real[vr[i]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    Lag *m = (Lag *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] < VR_U || vr[i] > VR_THRESHOLD || vr[i] == VR_DER_Y)
            return fail(m, "fmi2SetReal: not a settable value reference");
        m->real[vr[i]] = v[i];
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    Lag *m = (Lag *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != VR_LATCHED) return fail(m, "fmi2GetBoolean: unknown value reference");
        v[i] = m->latched ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    Lag *m = (Lag *)c;
    /* 1e-12 s: the importer may land a hair before the announced time */
    if (m->time >= m->real[VR_T_SWITCH] - 1e-12) m->real[VR_K] = m->real[VR_K_AFTER];
    if (m->real[VR_Y] > m->real[VR_THRESHOLD]) m->latched = 1;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = m->time < m->real[VR_T_SWITCH] - 1e-12 ? fmi2True : fmi2False;
    info->nextEventTime = m->real[VR_T_SWITCH];
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior, fmi2Boolean *event,
                                       fmi2Boolean *terminate)
{
    Lag *m = (Lag *)c;
    (void)noSetPrior;
    *event = !m->latched && m->real[VR_Y] > m->real[VR_THRESHOLD] ? fmi2True : fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t)
{
    ((Lag *)c)->time = t;
    return fmi2OK;
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    Lag *m = (Lag *)c;
    if (nx != 1) return fail(m, "fmi2SetContinuousStates: the lag has 1 state");
    m->real[VR_Y] = x[0];
    return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    Lag *m = (Lag *)c;
    if (nx != 1) return fail(m, "fmi2GetContinuousStates: the lag has 1 state");
    x[0] = m->real[VR_Y];
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx)
{
    Lag *m = (Lag *)c;
    if (nx != 1) return fail(m, "fmi2GetDerivatives: the lag has 1 state");
    dx[0] = derivative(m);
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz)
{
    (void)z;
    return nz == 0 ? fmi2OK : fail((Lag *)c, "fmi2GetEventIndicators: the lag has no event indicators");
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    Lag *m = (Lag *)c;
    if (nx != 1) return fail(m, "fmi2GetNominalsOfContinuousStates: the lag has 1 state");
    x[0] = 1.0;
    return fmi2OK;
}
