/* Spring: a FMI 2.0 co-simulation test FMU, the coupling of the master's two-mass oscillator (issue 20; not a model
 * of the joint): a spring k and damper d between two masses, f1 = k (x2 - x1) + d (v2 - v1) on mass 1 and
 * f2 = -f1 on mass 2, at once from its inputs (direct feed-through, declared in ModelStructure). Its state
 * (values and time) can be got, set and freed. All state lives in the instance. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { VR_X1 = 0, VR_V1, VR_X2, VR_V2, VR_F1, VR_F2, VR_K, VR_D, N_VR };

typedef struct {
    double real[N_VR];
    double time;
} SpringState;

typedef struct {
    fmi2CallbackFunctions cb;
    char name[64]; /* a copy: the importer's string need not outlive fmi2Instantiate */
    SpringState s;
} Spring;

static void say(Spring *g, const char *msg)
{
    if (g->cb.logger) g->cb.logger(g->cb.componentEnvironment, g->name, fmi2Error, "logStatusError", "%s", msg);
}

static void update(Spring *g)
{
    double *r = g->s.real;
    r[VR_F1] = r[VR_K] * (r[VR_X2] - r[VR_X1]) + r[VR_D] * (r[VR_V2] - r[VR_V1]);
    r[VR_F2] = -r[VR_F1];
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    Spring *g;
    (void)guid; (void)location; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !cb) return NULL;
    g = (Spring *)calloc(1, sizeof *g);
    if (!g) return NULL;
    g->cb = *cb;
    strncpy(g->name, name ? name : "", sizeof g->name - 1);
    g->s.real[VR_K] = 1.0;
    return g;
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
    ((Spring *)c)->s.time = t0;
    update((Spring *)c);
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { update((Spring *)c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c)
{
    Spring *g = (Spring *)c;
    memset(&g->s, 0, sizeof g->s);
    g->s.real[VR_K] = 1.0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Spring *g = (Spring *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_VR) {
            say(g, "unknown value reference");
            return fmi2Error;
        }
        v[i] = g->s.real[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    Spring *g = (Spring *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] == VR_F1 || vr[i] == VR_F2) {
            say(g, "only x1, v1, x2, v2, k and d can be set");
            return fmi2Error;
        }
        g->s.real[vr[i]] = v[i];
    }
    update(g);
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    (void)vr; (void)v;
    if (n) say((Spring *)c, "no Integer variables");
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    (void)vr; (void)v;
    if (n) say((Spring *)c, "no Boolean variables");
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    (void)vr; (void)v;
    if (n) say((Spring *)c, "no String variables");
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    (void)vr; (void)v;
    if (n) say((Spring *)c, "no Integer variables");
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{
    (void)vr; (void)v;
    if (n) say((Spring *)c, "no Boolean variables");
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{
    (void)vr; (void)v;
    if (n) say((Spring *)c, "no String variables");
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Spring *g = (Spring *)c;
    (void)noSetPrior;
    g->s.time = t + h;
    update(g);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Spring *)c)->s.time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{
    if (s != fmi2Terminated) return fmi2Discard;
    *v = fmi2False;
    (void)c;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { (void)c; (void)s; (void)v; return fmi2Discard; }

/* The state is the instance's values and time: a copy of them. */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    SpringState *copy;
    if (!s) return fmi2Error;
    copy = *s ? (SpringState *)*s : (SpringState *)malloc(sizeof *copy);
    if (!copy) {
        say((Spring *)c, "out of memory for an FMU state");
        return fmi2Error;
    }
    *copy = ((Spring *)c)->s;
    *s = copy;
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    if (!s) {
        say((Spring *)c, "fmi2SetFMUstate: no state");
        return fmi2Error;
    }
    ((Spring *)c)->s = *(const SpringState *)s;
    return fmi2OK;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)c;
    if (s) {
        free(*s);
        *s = NULL;
    }
    return fmi2OK;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
                                        size_t nz, const fmi2Real dv[], fmi2Real dz[])
{
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[])
{
    (void)c; (void)vr; (void)n; (void)o; (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[])
{
    (void)c; (void)vr; (void)n; (void)o; (void)v;
    return fmi2Error;
}
