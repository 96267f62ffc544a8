/* Probe: a small FMI 2.0 co-simulation test FMU for the master's tests (not a model of the joint).
 * Outputs follow inputs (every FMI 2.0 type: y_real = u_real, y_int = u_int, y_bool = u_bool,
 * y_str = u_str), plus ramp = t. Parameters make it misbehave at a set time: fail_time (fmi2DoStep
 * returns fmi2Error), terminate_time (fmi2Discard with fmi2Terminated = true, lastSuccessfulTime = t),
 * nan_time (ramp becomes NaN), crash_time (the process dies, as a crashing FMU's would: crash_how 0 raises
 * SIGSEGV, 1 calls abort(), 2 exit(3), 3 writes through a null pointer). All state lives in the instance. */
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { VR_U_REAL = 0, VR_U_INT, VR_U_BOOL, VR_U_STR, VR_Y_REAL, VR_Y_INT, VR_Y_BOOL, VR_Y_STR, VR_RAMP,
       VR_FAIL, VR_TERM, VR_NAN, VR_CRASH, VR_CRASH_HOW, N_VR };

typedef struct {
    fmi2CallbackFunctions cb;
    char name[64]; /* a copy: the importer's string need not outlive fmi2Instantiate */
    double real[N_VR];
    int integer[N_VR];
    char text[N_VR][256];
    double time;
    int terminated;
} Probe;

static int is_real(fmi2ValueReference vr) { return vr == VR_U_REAL || vr == VR_Y_REAL || vr == VR_RAMP || vr >= VR_FAIL; }
static int is_int(fmi2ValueReference vr) { return vr == VR_U_INT || vr == VR_Y_INT || vr == VR_U_BOOL || vr == VR_Y_BOOL; }
static int is_str(fmi2ValueReference vr) { return vr == VR_U_STR || vr == VR_Y_STR; }

static void say(Probe *p, fmi2Status s, const char *msg)
{
    if (p->cb.logger) p->cb.logger(p->cb.componentEnvironment, p->name, s, "logStatusError", "%s", msg);
}

static void update(Probe *p)
{
    p->real[VR_Y_REAL] = p->real[VR_U_REAL];
    p->integer[VR_Y_INT] = p->integer[VR_U_INT];
    p->integer[VR_Y_BOOL] = p->integer[VR_U_BOOL];
    memcpy(p->text[VR_Y_STR], p->text[VR_U_STR], sizeof p->text[VR_Y_STR]);
    p->real[VR_RAMP] = p->time >= p->real[VR_NAN] ? NAN : p->time;
}

static void crash(int how)
{
    volatile int *nowhere = NULL;
    if (how == 1) abort();
    if (how == 2) exit(3);
    if (how == 3) *nowhere = 1;
    raise(SIGSEGV);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    Probe *p;
    (void)guid; (void)location; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !cb) return NULL;
    p = (Probe *)calloc(1, sizeof *p);
    if (!p) return NULL;
    p->cb = *cb;
    strncpy(p->name, name ? name : "", sizeof p->name - 1);
    p->real[VR_FAIL] = p->real[VR_TERM] = p->real[VR_NAN] = p->real[VR_CRASH] = 1e300;
    return p;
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
    ((Probe *)c)->time = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { update((Probe *)c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

#define ACCESS(NAME, TYPE, CHECK, DIR, UPDATE)                                                          \
    fmi2Status NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, TYPE v[])                \
    {                                                                                                  \
        Probe *p = (Probe *)c;                                                                         \
        size_t i;                                                                                      \
        for (i = 0; i < n; i++) {                                                                      \
            if (vr[i] >= N_VR || !CHECK(vr[i])) {                                                      \
                say(p, fmi2Error, "unknown value reference");                                          \
                return fmi2Error;                                                                      \
            }                                                                                          \
            DIR;                                                                                       \
        }                                                                                              \
        if (UPDATE) update(p);                                                                         \
        return fmi2OK;                                                                                 \
    }
ACCESS(fmi2GetReal, fmi2Real, is_real, v[i] = p->real[vr[i]], 0)
ACCESS(fmi2GetInteger, fmi2Integer, is_int, v[i] = p->integer[vr[i]], 0)
ACCESS(fmi2GetBoolean, fmi2Boolean, is_int, v[i] = p->integer[vr[i]], 0)
ACCESS(fmi2SetReal, const fmi2Real, is_real, p->real[vr[i]] = v[i], 1)
ACCESS(fmi2SetInteger, const fmi2Integer, is_int, p->integer[vr[i]] = v[i], 1)
ACCESS(fmi2SetBoolean, const fmi2Boolean, is_int, p->integer[vr[i]] = v[i] ? 1 : 0, 1)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    Probe *p = (Probe *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_VR || !is_str(vr[i])) return fmi2Error;
        v[i] = p->text[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{
    Probe *p = (Probe *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_VR || !is_str(vr[i]) || !v[i] || strlen(v[i]) >= sizeof p->text[0]) return fmi2Error;
        strcpy(p->text[vr[i]], v[i]);
        /* A careless FMU: u_str starting "log:" is logged with the text as the format (as some FMUs pass a
         * message they did not write), so that the master's logger meets a "%n" it must not format. */
        if (vr[i] == VR_U_STR && strncmp(v[i], "log:", 4) == 0 && p->cb.logger)
            p->cb.logger(p->cb.componentEnvironment, p->name, fmi2Warning, "logStatusWarning", v[i] + 4);
    }
    update(p);
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Probe *p = (Probe *)c;
    (void)noSetPrior;
    if (p->terminated) return fmi2Error;
    if (t + h > p->real[VR_CRASH] + 1e-12) crash((int)p->real[VR_CRASH_HOW]);
    if (t + h > p->real[VR_FAIL] + 1e-12) {
        say(p, fmi2Error, "deliberate failure: fail_time reached");
        return fmi2Error;
    }
    if (t + h > p->real[VR_TERM] + 1e-12) {
        p->terminated = 1; /* the step is not taken: the FMU stays at t */
        return fmi2Discard;
    }
    p->time = t + h;
    update(p);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Probe *)c)->time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{
    if (s != fmi2Terminated) return fmi2Discard;
    *v = ((Probe *)c)->terminated;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { (void)c; (void)s; (void)v; return fmi2Discard; }

/* Not supported: every one says so with fmi2Error. */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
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
