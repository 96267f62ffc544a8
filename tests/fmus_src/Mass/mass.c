/* Mass: a FMI 2.0 co-simulation test FMU, one mass of the master's two-mass oscillator (issue 20; not a model of the
 * joint): m x'' = F with the force F an input held over each communication step, integrated exactly for it
 * (x += v h + F h^2 / (2 m), v += F h / m), so that the only error of a co-simulation of it is the coupling's.
 * Outputs x and v depend on no input directly. Its state can be got, set and freed. All state lives in the
 * instance. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { VR_F = 0, VR_X, VR_V, VR_M, VR_X0, VR_V0, N_VR };

typedef struct {
    double real[N_VR];
    double time;
} MassState;

typedef struct {
    fmi2CallbackFunctions cb;
    char name[64]; /* a copy: the importer's string need not outlive fmi2Instantiate */
    MassState s;
} Mass;

static void say(Mass *g, const char *msg)
{
    if (g->cb.logger) g->cb.logger(g->cb.componentEnvironment, g->name, fmi2Error, "logStatusError", "%s", msg);
}

static void update(Mass *g) { (void)g; }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    Mass *g;
    (void)guid; (void)location; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !cb) return NULL;
    g = (Mass *)calloc(1, sizeof *g);
    if (!g) return NULL;
    g->cb = *cb;
    strncpy(g->name, name ? name : "", sizeof g->name - 1);
    g->s.real[VR_M] = 1.0;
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
    ((Mass *)c)->s.time = t0;
    update((Mass *)c);
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { update((Mass *)c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c)
{
    Mass *g = (Mass *)c;
    memset(&g->s, 0, sizeof g->s);
    g->s.real[VR_M] = 1.0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Mass *g = (Mass *)c;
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
    Mass *g = (Mass *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != VR_F && vr[i] != VR_M && vr[i] != VR_X0 && vr[i] != VR_V0) {
            say(g, "only F, m, x0 and v0 can be set");
            return fmi2Error;
        }
        if (vr[i] == VR_M && !(v[i] > 0.0)) {
            say(g, "m must be > 0");
            return fmi2Error;
        }
        g->s.real[vr[i]] = v[i];
        if (vr[i] == VR_X0) g->s.real[VR_X] = v[i]; /* the start values: x and v until the first step */
        if (vr[i] == VR_V0) g->s.real[VR_V] = v[i];
    }
    update(g);
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    (void)vr; (void)v;
    if (n) say((Mass *)c, "no Integer variables");
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    (void)vr; (void)v;
    if (n) say((Mass *)c, "no Boolean variables");
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    (void)vr; (void)v;
    if (n) say((Mass *)c, "no String variables");
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    (void)vr; (void)v;
    if (n) say((Mass *)c, "no Integer variables");
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{
    (void)vr; (void)v;
    if (n) say((Mass *)c, "no Boolean variables");
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{
    (void)vr; (void)v;
    if (n) say((Mass *)c, "no String variables");
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Mass *g = (Mass *)c;
    double a = g->s.real[VR_F] / g->s.real[VR_M];
    (void)noSetPrior;
    g->s.real[VR_X] += g->s.real[VR_V] * h + 0.5 * a * h * h;
    g->s.real[VR_V] += a * h;
    g->s.time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Mass *)c)->s.time;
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
    MassState *copy;
    if (!s) return fmi2Error;
    copy = *s ? (MassState *)*s : (MassState *)malloc(sizeof *copy);
    if (!copy) {
        say((Mass *)c, "out of memory for an FMU state");
        return fmi2Error;
    }
    *copy = ((Mass *)c)->s;
    *s = copy;
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    if (!s) {
        say((Mass *)c, "fmi2SetFMUstate: no state");
        return fmi2Error;
    }
    ((Mass *)c)->s = *(const MassState *)s;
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
