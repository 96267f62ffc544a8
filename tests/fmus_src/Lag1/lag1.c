/* Lag1: an FMI 1.0 co-simulation test FMU for the master's tests (not a model of the joint): a first-order
 * lag y' = (u - y) / tau solved exactly over each step, y(t + h) = a y + (1 - a) u with a = exp(-h / tau),
 * plus a Boolean output above = (y > 0.5) and an Integer output steps (steps taken). The functions carry
 * the model identifier as prefix, as FMI 1.0 requires; the types and signatures are those of fmpy's
 * fmi1Functions.h. All state lives in the instance. It logs an error (tau <= 0 at InitializeSlave) and a
 * warning (a step longer than tau, status fmi1Warning) through the FMI 1.0 logger. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi1Functions.h"

#define F(name) lag1_fmi##name
#define EXPORT __attribute__((visibility("default")))

enum { VR_U = 0, VR_Y = 1, VR_TAU = 2, VR_ABOVE = 3, VR_STEPS = 4 };

typedef struct {
    fmi1CallbackFunctions cb;
    char name[64];
    double u, y, tau;
    int steps;
} Lag;

EXPORT const char *F(GetTypesPlatform)(void) { return "standard32"; }
EXPORT const char *F(GetVersion)(void) { return "1.0"; }

EXPORT fmi1Component F(InstantiateSlave)(fmi1String name, fmi1String guid, fmi1String location, fmi1String mime,
                                         fmi1Real timeout, fmi1Boolean visible, fmi1Boolean interactive,
                                         fmi1CallbackFunctions cb, fmi1Boolean logging)
{
    Lag *m = (Lag *)calloc(1, sizeof *m);
    (void)guid; (void)location; (void)mime; (void)timeout; (void)visible; (void)interactive; (void)logging;
    if (!m) return NULL;
    m->cb = cb;
    strncpy(m->name, name ? name : "", sizeof m->name - 1);
    m->tau = 0.1;
    return m;
}

EXPORT fmi1Status F(InitializeSlave)(fmi1Component c, fmi1Real t0, fmi1Boolean stopDefined, fmi1Real stop)
{
    Lag *m = (Lag *)c;
    (void)t0; (void)stopDefined; (void)stop;
    if (!(m->tau > 0)) {
        if (m->cb.logger) m->cb.logger(c, m->name, fmi1Error, "error", "tau = %g must be > 0", m->tau);
        return fmi1Error;
    }
    m->y = 0.0;
    return fmi1OK;
}

EXPORT fmi1Status F(TerminateSlave)(fmi1Component c) { (void)c; return fmi1OK; }
EXPORT fmi1Status F(ResetSlave)(fmi1Component c) { (void)c; return fmi1Error; }
EXPORT void F(FreeSlaveInstance)(fmi1Component c) { free(c); }
EXPORT fmi1Status F(SetDebugLogging)(fmi1Component c, fmi1Boolean on) { (void)c; (void)on; return fmi1OK; }

EXPORT fmi1Status F(DoStep)(fmi1Component c, fmi1Real t, fmi1Real h, fmi1Boolean newStep)
{
    Lag *m = (Lag *)c;
    double a = exp(-h / m->tau);
    (void)t; (void)newStep;
    m->y = a * m->y + (1.0 - a) * m->u;
    m->steps++;
    if (h > m->tau) { /* a message for the master to show: the FMI 1.0 logger (no componentEnvironment) */
        if (m->cb.logger) m->cb.logger(c, m->name, fmi1Warning, "warning", "step %g s longer than tau = %g s: y jumps",
                                       h, m->tau);
        return fmi1Warning;
    }
    return fmi1OK;
}

EXPORT fmi1Status F(SetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1Real v[])
{
    Lag *m = (Lag *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] == VR_U) m->u = v[i];
        else if (vr[i] == VR_TAU) m->tau = v[i];
        else return fmi1Error;
    }
    return fmi1OK;
}

EXPORT fmi1Status F(GetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1Real v[])
{
    Lag *m = (Lag *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] == VR_U) v[i] = m->u;
        else if (vr[i] == VR_Y) v[i] = m->y;
        else if (vr[i] == VR_TAU) v[i] = m->tau;
        else return fmi1Error;
    }
    return fmi1OK;
}

EXPORT fmi1Status F(GetBoolean)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1Boolean v[])
{
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != VR_ABOVE) return fmi1Error;
        v[i] = ((Lag *)c)->y > 0.5 ? fmi1True : fmi1False;
    }
    return fmi1OK;
}

EXPORT fmi1Status F(GetInteger)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1Integer v[])
{
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != VR_STEPS) return fmi1Error;
        v[i] = ((Lag *)c)->steps;
    }
    return fmi1OK;
}

/* Not supported: every one says so with fmi1Error. */
EXPORT fmi1Status F(SetInteger)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1Integer v[]) { (void)c; (void)vr; (void)n; (void)v; return fmi1Error; }
EXPORT fmi1Status F(SetBoolean)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1Boolean v[]) { (void)c; (void)vr; (void)n; (void)v; return fmi1Error; }
EXPORT fmi1Status F(SetString)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1String v[]) { (void)c; (void)vr; (void)n; (void)v; return fmi1Error; }
EXPORT fmi1Status F(GetString)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1String v[]) { (void)c; (void)vr; (void)n; (void)v; return fmi1Error; }
EXPORT fmi1Status F(SetRealInputDerivatives)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1Integer o[], const fmi1Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi1Error; }
EXPORT fmi1Status F(GetRealOutputDerivatives)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1Integer o[], fmi1Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi1Error; }
EXPORT fmi1Status F(CancelStep)(fmi1Component c) { (void)c; return fmi1Error; }
EXPORT fmi1Status F(GetStatus)(fmi1Component c, const fmi1StatusKind s, fmi1Status *v) { (void)c; (void)s; (void)v; return fmi1Discard; }
EXPORT fmi1Status F(GetRealStatus)(fmi1Component c, const fmi1StatusKind s, fmi1Real *v) { (void)c; (void)s; (void)v; return fmi1Discard; }
EXPORT fmi1Status F(GetIntegerStatus)(fmi1Component c, const fmi1StatusKind s, fmi1Integer *v) { (void)c; (void)s; (void)v; return fmi1Discard; }
EXPORT fmi1Status F(GetBooleanStatus)(fmi1Component c, const fmi1StatusKind s, fmi1Boolean *v) { (void)c; (void)s; (void)v; return fmi1Discard; }
EXPORT fmi1Status F(GetStringStatus)(fmi1Component c, const fmi1StatusKind s, fmi1String *v) { (void)c; (void)s; (void)v; return fmi1Discard; }
