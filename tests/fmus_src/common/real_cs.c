/* The FMI 2.0 co-simulation layer of the Real-only test FMUs (real_cs.h). All state lives in the instance; an
 * FMU state is a copy of its values and time. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "real_cs.h"

typedef struct {
    fmi2CallbackFunctions cb;
    char name[64]; /* a copy: the importer's string need not outlive fmi2Instantiate */
    RealState s;
} Instance;

static void say(Instance *g, const char *msg)
{
    if (g->cb.logger) g->cb.logger(g->cb.componentEnvironment, g->name, fmi2Error, "logStatusError", "%s", msg);
}

static fmi2Status none_of(fmi2Component c, size_t n, const char *msg)
{
    if (n) say((Instance *)c, msg);
    return n ? fmi2Error : fmi2OK;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    Instance *g;
    (void)guid; (void)location; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !cb || model_n_vr() > REAL_CS_MAX_VR) return NULL;
    g = (Instance *)calloc(1, sizeof *g);
    if (!g) return NULL;
    g->cb = *cb;
    strncpy(g->name, name ? name : "", sizeof g->name - 1);
    model_start(&g->s);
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
    ((Instance *)c)->s.time = t0;
    model_outputs(&((Instance *)c)->s);
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { model_outputs(&((Instance *)c)->s); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *g = (Instance *)c;
    memset(&g->s, 0, sizeof g->s);
    model_start(&g->s);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Instance *g = (Instance *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= (fmi2ValueReference)model_n_vr()) {
            say(g, "unknown value reference");
            return fmi2Error;
        }
        v[i] = g->s.real[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    Instance *g = (Instance *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        const char *refused = vr[i] < (fmi2ValueReference)model_n_vr() ? model_set(&g->s, vr[i], v[i])
                                                                       : "unknown value reference";
        if (refused) {
            say(g, refused);
            return fmi2Error;
        }
    }
    model_outputs(&g->s);
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    (void)vr; (void)v;
    return none_of(c, n, "no Integer variables");
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    (void)vr; (void)v;
    return none_of(c, n, "no Boolean variables");
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    (void)vr; (void)v;
    return none_of(c, n, "no String variables");
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    (void)vr; (void)v;
    return none_of(c, n, "no Integer variables");
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{
    (void)vr; (void)v;
    return none_of(c, n, "no Boolean variables");
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{
    (void)vr; (void)v;
    return none_of(c, n, "no String variables");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Instance *g = (Instance *)c;
    (void)noSetPrior;
    model_step(&g->s, t, h);
    g->s.time = t + h;
    model_outputs(&g->s);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
{
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Instance *)c)->s.time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{
    (void)c;
    if (s != fmi2Terminated) return fmi2Discard;
    *v = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{
    (void)c; (void)s; (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    RealState *copy;
    if (!s) return fmi2Error;
    copy = *s ? (RealState *)*s : (RealState *)malloc(sizeof *copy);
    if (!copy) {
        say((Instance *)c, "out of memory for an FMU state");
        return fmi2Error;
    }
    *copy = ((Instance *)c)->s;
    *s = copy;
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    if (!s) {
        say((Instance *)c, "fmi2SetFMUstate: no state");
        return fmi2Error;
    }
    ((Instance *)c)->s = *(const RealState *)s;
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
