/* FMI 2.0 co-simulation API over the generated variable table (model_vars.h) and the model hooks.
 * Every entry point checks the call sequence first; misuse returns fmi2Error with a logged reason
 * and moves the instance to the error state, as FMI 2.0 section 4.2 prescribes. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_layer.h"

#define ANY_STATE (ST_INSTANTIATED | ST_INIT_MODE | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)
#define GET_STATES (ST_INIT_MODE | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)
#define SNAPSHOT_MAGIC 0x324A5356u /* "VSJ2": format 2, with a checksum of the snapshot */

static const VarInfo VARIABLES[N_VARIABLES] = MODEL_VARIABLE_TABLE;
static const char *LOG_NAMES[N_LOG_CATEGORIES] = LOG_CATEGORY_NAMES;

/* Serialized FMU state: this header followed by the Snapshot's bytes (same build, same layout). */
typedef struct {
    unsigned int magic;
    unsigned int size;
    char guid[40];
    uint64_t checksum; /* FNV-1a of the Snapshot bytes: rejects corrupted or truncated data */
} SerialHeader;

static uint64_t fnv1a(const unsigned char *p, size_t n)
{
    uint64_t h = 14695981039346656037ull;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

void fmu_log(ModelInstance *inst, ModelStatus status, int category, const char *fmt, ...)
{
    char msg[1024];
    va_list args;
    if (!inst || !inst->logger) return;
    if (status < MODEL_ERROR && !inst->log_on[category]) return;
    va_start(args, fmt);
    vsnprintf(msg, sizeof msg, fmt, args);
    va_end(args);
    inst->logger(inst->logger_env, inst->name, status, LOG_NAMES[category], msg);
}

/* fmi2CallbackLogger takes a printf format: pass the finished message as one, with '%' escaped. */
static void fmi2_logger(void *env, const char *instance, ModelStatus status, const char *category,
                        const char *message)
{
    const Fmi2Instance *fi = (const Fmi2Instance *)env;
    char msg[2048];
    size_t i, j = 0;
    for (i = 0; message[i] && j + 2 < sizeof msg; i++) {
        if (message[i] == '%') msg[j++] = '%';
        msg[j++] = message[i];
    }
    msg[j] = '\0';
    fi->cb.logger(fi->cb.componentEnvironment, instance, (fmi2Status)status, category, msg);
}

static fmi2Status fail(ModelInstance *inst, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

static fmi2Status fail(ModelInstance *inst, const char *fmt, ...)
{
    char msg[1024];
    va_list args;
    va_start(args, fmt);
    vsnprintf(msg, sizeof msg, fmt, args);
    va_end(args);
    fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR, "%s", msg);
    inst->s.state = ST_ERROR;
    return fmi2Error;
}

/* Returns NULL (and logs when possible) if c is not a usable instance in one of `allowed`. */
static ModelInstance *enter(fmi2Component c, int allowed, const char *fn)
{
    ModelInstance *inst = (ModelInstance *)c;
    if (!inst) return NULL;
    fmu_log(inst, MODEL_OK, LOG_CALLS, "%s", fn);
    if (!(inst->s.state & allowed)) {
        fail(inst, "%s: illegal call in the current state (0x%x)", fn, (unsigned)inst->s.state);
        return NULL;
    }
    return inst;
}

static void reset_snapshot(ModelInstance *inst)
{
    memset(&inst->s, 0, sizeof inst->s);
    inst->s.state = ST_INSTANTIATED;
    model_vars_set_defaults(&inst->s.v);
}

/* ---------------------------------------------------------------- general functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[])
{
    size_t i;
    int k;
    ModelInstance *inst = enter(c, ANY_STATE, "fmi2SetDebugLogging");
    if (!inst) return fmi2Error;
    if (n > 0 && !cats) return fail(inst, "fmi2SetDebugLogging: categories is NULL with n = %u", (unsigned)n);
    if (n == 0) {
        for (k = 0; k < N_LOG_CATEGORIES; k++) inst->log_on[k] = on ? 1 : 0;
        return fmi2OK;
    }
    for (i = 0; i < n; i++) {
        int found = 0;
        for (k = 0; k < N_LOG_CATEGORIES; k++) {
            if (cats[i] && strcmp(cats[i], LOG_NAMES[k]) == 0) {
                inst->log_on[k] = on ? 1 : 0;
                found = 1;
            }
        }
        if (!found) return fail(inst, "fmi2SetDebugLogging: unknown log category '%s'", cats[i] ? cats[i] : "(null)");
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Fmi2Instance tmp, *inst;
    int k;
    (void)resources;
    (void)visible;
    memset(&tmp, 0, sizeof tmp);
    if (cb) tmp.cb = *cb;
    tmp.m.logger = fmi2_logger;
    tmp.m.logger_env = &tmp;
    snprintf(tmp.m.name, sizeof tmp.m.name, "%s", name ? name : "?");
    for (k = 0; k < N_LOG_CATEGORIES; k++) tmp.m.log_on[k] = loggingOn ? 1 : 0;
    if (!cb || !cb->logger) return NULL; /* FMI 2.0 requires a logger; without one nothing can be reported */
    if (!name || !name[0]) {
        fmu_log(&tmp.m, MODEL_ERROR, LOG_STATUS_ERROR, "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (type != fmi2CoSimulation) {
        fmu_log(&tmp.m, MODEL_ERROR, LOG_STATUS_ERROR, "fmi2Instantiate: %s supports fmi2CoSimulation only", MODEL_NAME);
        return NULL;
    }
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        fmu_log(&tmp.m, MODEL_ERROR, LOG_STATUS_ERROR, "fmi2Instantiate: GUID '%s' does not match %s's '%s'",
                guid ? guid : "(null)", MODEL_NAME, MODEL_GUID);
        return NULL;
    }
    inst = (Fmi2Instance *)calloc(1, sizeof *inst);
    if (!inst) {
        fmu_log(&tmp.m, MODEL_ERROR, LOG_STATUS_ERROR, "fmi2Instantiate: out of memory");
        return NULL;
    }
    *inst = tmp;
    inst->m.logger_env = inst;
    reset_snapshot(&inst->m);
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    ModelInstance *inst = (ModelInstance *)c;
    if (!inst) return;
    fmu_log(inst, MODEL_OK, LOG_CALLS, "fmi2FreeInstance");
    free(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop)
{
    ModelInstance *inst = enter(c, ST_INSTANTIATED, "fmi2SetupExperiment");
    (void)tolDefined;
    (void)tol; /* solver.tolerance is a parameter, so the tolerance is visible and recorded with the run */
    if (!inst) return fmi2Error;
    if (!isfinite(start)) return fail(inst, "fmi2SetupExperiment: startTime is not finite");
    if (stopDefined && !(isfinite(stop) && stop >= start))
        return fail(inst, "fmi2SetupExperiment: stopTime %g must be finite and >= startTime %g", stop, start);
    inst->s.start_time = inst->s.time = start;
    inst->s.stop_time = stop;
    inst->s.stop_time_defined = stopDefined ? 1 : 0;
    return fmi2OK;
}

static ModelStatus check_all_parameters(ModelInstance *inst)
{
    int i;
    for (i = 0; i < N_VARIABLES; i++) {
        const VarInfo *vi = &VARIABLES[i];
        const char *p = (const char *)&inst->s.v + vi->offset;
        double value = vi->type == VT_REAL ? *(const double *)p : (double)*(const int *)p;
        if (vi->settable == SET_NEVER) continue;
        if ((vi->has_min && value < vi->min) || (vi->has_max && value > vi->max))
            return (ModelStatus)fail(inst, "%s = %g is outside [%g, %g]", vi->name, value, vi->min, vi->max);
    }
    return model_check_parameters(inst);
}

static fmi2Status ensure_outputs(ModelInstance *inst)
{
    ModelStatus status;
    if (inst->s.outputs_valid) return fmi2OK;
    status = check_all_parameters(inst);
    if (status != MODEL_OK) return (fmi2Status)status;
    status = model_initialize(inst);
    if (status > MODEL_WARNING) {
        inst->s.state = ST_ERROR;
        return (fmi2Status)status;
    }
    inst->s.outputs_valid = 1;
    return (fmi2Status)status;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ModelInstance *inst = enter(c, ST_INSTANTIATED, "fmi2EnterInitializationMode");
    if (!inst) return fmi2Error;
    inst->s.state = ST_INIT_MODE;
    inst->s.outputs_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    fmi2Status status;
    ModelInstance *inst = enter(c, ST_INIT_MODE, "fmi2ExitInitializationMode");
    if (!inst) return fmi2Error;
    status = ensure_outputs(inst);
    if (status > fmi2Warning) return status;
    inst->s.state = ST_STEP_COMPLETE;
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    ModelInstance *inst = enter(c, ST_STEP_COMPLETE | ST_STEP_FAILED, "fmi2Terminate");
    if (!inst) return fmi2Error;
    inst->s.state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    ModelInstance *inst = enter(c, ANY_STATE, "fmi2Reset");
    if (!inst) return fmi2Error;
    reset_snapshot(inst);
    return fmi2OK;
}

/* ---------------------------------------------------------------- getting and setting values */

static const VarInfo *lookup(ModelInstance *inst, fmi2ValueReference vr, VarType type, const char *fn)
{
    static const char *type_names[] = {"Real", "Integer", "Boolean"};
    if (vr >= N_VARIABLES) {
        fail(inst, "%s: unknown value reference %u", fn, vr);
        return NULL;
    }
    if (VARIABLES[vr].type != type) {
        fail(inst, "%s: value reference %u (%s) is not of type %s", fn, vr, VARIABLES[vr].name, type_names[type]);
        return NULL;
    }
    return &VARIABLES[vr];
}

static fmi2Status check_get(ModelInstance *inst, const fmi2ValueReference vr[], size_t n, const void *value)
{
    if (n > 0 && (!vr || !value)) return fail(inst, "get: NULL array with nvr = %u", (unsigned)n);
    if (inst->s.state == ST_INIT_MODE) return ensure_outputs(inst);
    return fmi2OK;
}

static fmi2Status check_set(ModelInstance *inst, const VarInfo *vi, double value, const char *fn)
{
    int state = inst->s.state;
    switch (vi->settable) {
    case SET_NEVER:
        return fail(inst, "%s: %s is not an input or parameter and cannot be set", fn, vi->name);
    case SET_FIXED:
        if (!(state & (ST_INSTANTIATED | ST_INIT_MODE)))
            return fail(inst, "%s: fixed parameter %s can only be set before fmi2ExitInitializationMode", fn,
                        vi->name);
        break;
    case SET_TUNABLE:
    case SET_INPUT:
        if (!(state & (ST_INSTANTIATED | ST_INIT_MODE | ST_STEP_COMPLETE)))
            return fail(inst, "%s: %s cannot be set in the current state", fn, vi->name);
        break;
    }
    if (!isfinite(value)) return fail(inst, "%s: %s = %g is not finite", fn, vi->name, value);
    if ((vi->has_min && value < vi->min) || (vi->has_max && value > vi->max))
        return fail(inst, "%s: %s = %.17g is outside [%.17g, %.17g]", fn, vi->name, value, vi->min, vi->max);
    return fmi2OK;
}

#define SLOT(inst, vi, T) ((T *)((char *)&(inst)->s.v + (vi)->offset))

/* The three getters differ only in type: one body, like the setters below. */
#define GETTER_BODY(TYPE_ENUM, CTYPE, FN, CONVERT)                                              \
    size_t i;                                                                                   \
    fmi2Status status;                                                                          \
    ModelInstance *inst = enter(c, GET_STATES, FN);                                             \
    if (!inst) return fmi2Error;                                                                \
    status = check_get(inst, vr, n, value);                                                     \
    if (status > fmi2Warning) return status;                                                    \
    for (i = 0; i < n; i++) {                                                                   \
        const VarInfo *vi = lookup(inst, vr[i], TYPE_ENUM, FN);                                 \
        if (!vi) return fmi2Error;                                                              \
        value[i] = CONVERT(*SLOT(inst, vi, CTYPE));                                             \
    }                                                                                           \
    return status;

#define AS_IS(x) (x)
#define AS_FMI_BOOL(x) ((x) ? fmi2True : fmi2False)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    GETTER_BODY(VT_REAL, double, "fmi2GetReal", AS_IS)
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[])
{
    GETTER_BODY(VT_INTEGER, int, "fmi2GetInteger", AS_IS)
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[])
{
    GETTER_BODY(VT_BOOLEAN, int, "fmi2GetBoolean", AS_FMI_BOOL)
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[])
{
    ModelInstance *inst = enter(c, GET_STATES, "fmi2GetString");
    (void)value;
    if (!inst) return fmi2Error;
    if (n > 0) return fail(inst, "fmi2GetString: %s has no String variables (value reference %u)", MODEL_NAME,
                           vr ? vr[0] : 0u);
    return fmi2OK;
}

/* Setting a value invalidates the initial outputs, which depend on start values. */
#define SETTER_BODY(TYPE_ENUM, CTYPE, FN, CONVERT)                                               \
    size_t i;                                                                                    \
    ModelInstance *inst = enter(c, ST_INSTANTIATED | ST_INIT_MODE | ST_STEP_COMPLETE, FN);       \
    if (!inst) return fmi2Error;                                                                 \
    if (n > 0 && (!vr || !value)) return fail(inst, "%s: NULL array with nvr = %u", FN, (unsigned)n); \
    for (i = 0; i < n; i++) {                                                                    \
        const VarInfo *vi = lookup(inst, vr[i], TYPE_ENUM, FN);                                  \
        if (!vi || check_set(inst, vi, (double)value[i], FN) != fmi2OK) return fmi2Error;        \
    }                                                                                            \
    for (i = 0; i < n; i++) *SLOT(inst, &VARIABLES[vr[i]], CTYPE) = CONVERT(value[i]);           \
    if (inst->s.state & (ST_INSTANTIATED | ST_INIT_MODE)) inst->s.outputs_valid = 0;             \
    return fmi2OK;

#define AS_BOOL(x) ((x) ? 1 : 0)

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    SETTER_BODY(VT_REAL, double, "fmi2SetReal", AS_IS)
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[])
{
    SETTER_BODY(VT_INTEGER, int, "fmi2SetInteger", AS_IS)
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[])
{
    SETTER_BODY(VT_BOOLEAN, int, "fmi2SetBoolean", AS_BOOL)
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[])
{
    ModelInstance *inst = enter(c, ST_INSTANTIATED | ST_INIT_MODE | ST_STEP_COMPLETE, "fmi2SetString");
    (void)value;
    if (!inst) return fmi2Error;
    if (n > 0) return fail(inst, "fmi2SetString: %s has no String variables (value reference %u)", MODEL_NAME,
                           vr ? vr[0] : 0u);
    return fmi2OK;
}

/* ---------------------------------------------------------------- FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    ModelInstance *inst = enter(c, ANY_STATE, "fmi2GetFMUstate");
    if (!inst) return fmi2Error;
    if (!state) return fail(inst, "fmi2GetFMUstate: FMUstate pointer is NULL");
    if (!*state) {
        *state = malloc(sizeof(Snapshot));
        if (!*state) return fail(inst, "fmi2GetFMUstate: out of memory");
    }
    memcpy(*state, &inst->s, sizeof(Snapshot));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    ModelInstance *inst = enter(c, ANY_STATE, "fmi2SetFMUstate");
    if (!inst) return fmi2Error;
    if (!state) return fail(inst, "fmi2SetFMUstate: FMUstate is NULL");
    memcpy(&inst->s, state, sizeof(Snapshot));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    ModelInstance *inst = enter(c, ANY_STATE, "fmi2FreeFMUstate");
    if (!inst) return fmi2Error;
    if (!state) return fail(inst, "fmi2FreeFMUstate: FMUstate pointer is NULL");
    free(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    ModelInstance *inst = enter(c, ANY_STATE, "fmi2SerializedFMUstateSize");
    if (!inst) return fmi2Error;
    if (!state || !size) return fail(inst, "fmi2SerializedFMUstateSize: NULL argument");
    *size = sizeof(SerialHeader) + sizeof(Snapshot);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    SerialHeader h;
    ModelInstance *inst = enter(c, ANY_STATE, "fmi2SerializeFMUstate");
    if (!inst) return fmi2Error;
    if (!state || !bytes) return fail(inst, "fmi2SerializeFMUstate: NULL argument");
    if (size < sizeof h + sizeof(Snapshot))
        return fail(inst, "fmi2SerializeFMUstate: buffer of %u bytes is too small (%u needed)", (unsigned)size,
                    (unsigned)(sizeof h + sizeof(Snapshot)));
    memset(&h, 0, sizeof h);
    h.magic = SNAPSHOT_MAGIC;
    h.size = (unsigned)sizeof(Snapshot);
    snprintf(h.guid, sizeof h.guid, "%s", MODEL_GUID);
    h.checksum = fnv1a((const unsigned char *)state, sizeof(Snapshot));
    memcpy(bytes, &h, sizeof h);
    memcpy(bytes + sizeof h, state, sizeof(Snapshot));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    SerialHeader h;
    Snapshot snap;
    ModelInstance *inst = enter(c, ANY_STATE, "fmi2DeSerializeFMUstate");
    if (!inst) return fmi2Error;
    if (!bytes || !state) return fail(inst, "fmi2DeSerializeFMUstate: NULL argument");
    if (size != sizeof h + sizeof(Snapshot))
        return fail(inst, "fmi2DeSerializeFMUstate: %u bytes given, a %s state has %u", (unsigned)size, MODEL_NAME,
                    (unsigned)(sizeof h + sizeof(Snapshot)));
    memcpy(&h, bytes, sizeof h);
    h.guid[sizeof h.guid - 1] = '\0';
    if (h.magic != SNAPSHOT_MAGIC || h.size != sizeof(Snapshot) || strcmp(h.guid, MODEL_GUID) != 0)
        return fail(inst, "fmi2DeSerializeFMUstate: bytes are not a serialized %s state of this version", MODEL_NAME);
    memcpy(&snap, bytes + sizeof h, sizeof snap);
    if (fnv1a((const unsigned char *)&snap, sizeof snap) != h.checksum)
        return fail(inst, "fmi2DeSerializeFMUstate: checksum mismatch, the serialized %s state is corrupted",
                    MODEL_NAME);
    if (!(snap.state & ANY_STATE)) return fail(inst, "fmi2DeSerializeFMUstate: corrupt state");
    if (!*state) {
        *state = malloc(sizeof(Snapshot));
        if (!*state) return fail(inst, "fmi2DeSerializeFMUstate: out of memory");
    }
    memcpy(*state, &snap, sizeof snap);
    return fmi2OK;
}

/* ---------------------------------------------------------------- unsupported optional features */

static fmi2Status unsupported(fmi2Component c, const char *fn)
{
    ModelInstance *inst = enter(c, ANY_STATE, fn);
    if (!inst) return fmi2Error;
    return fail(inst, "%s: not supported by %s (see modelDescription.xml capabilities)", fn, MODEL_NAME);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)n; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)n; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

/* ---------------------------------------------------------------- stepping */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    fmi2Status status;
    double eps;
    ModelInstance *inst = enter(c, ST_STEP_COMPLETE, "fmi2DoStep");
    (void)noSetPrior;
    if (!inst) return fmi2Error;
    if (!isfinite(t) || !isfinite(h) || !(h > 0.0))
        return fail(inst, "fmi2DoStep: communicationStepSize %g must be finite and > 0", h);
    /* Accept the master's communication point within rounding, then adopt it: no drift. */
    eps = 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0);
    if (fabs(t - inst->s.time) > eps)
        return fail(inst, "fmi2DoStep: currentCommunicationPoint %.17g does not match the FMU time %.17g", t,
                    inst->s.time);
    if (inst->s.stop_time_defined && t + h > inst->s.stop_time + eps)
        return fail(inst, "fmi2DoStep: step to %.17g goes beyond stopTime %.17g", t + h, inst->s.stop_time);
    inst->s.time = t;
    status = (fmi2Status)model_do_step(inst, h);
    if (status > fmi2Warning) {
        inst->s.state = status == fmi2Discard ? ST_STEP_FAILED : ST_ERROR;
        return status;
    }
    inst->s.time = t + h;
    return status;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    ModelInstance *inst = enter(c, ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED, "fmi2GetStatus");
    if (!inst) return fmi2Error;
    (void)s;
    (void)value;
    return fmi2Discard; /* fmi2DoStep is synchronous: there is never a pending status to report */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    ModelInstance *inst = enter(c, ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED, "fmi2GetRealStatus");
    if (!inst) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || !value) return fmi2Discard;
    *value = inst->s.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    ModelInstance *inst = enter(c, ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED, "fmi2GetIntegerStatus");
    (void)s;
    (void)value;
    if (!inst) return fmi2Error;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    ModelInstance *inst = enter(c, ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED, "fmi2GetBooleanStatus");
    if (!inst) return fmi2Error;
    if (s != fmi2Terminated || !value) return fmi2Discard;
    *value = fmi2False; /* the model never requests the end of the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    ModelInstance *inst = enter(c, ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED, "fmi2GetStringStatus");
    (void)s;
    (void)value;
    if (!inst) return fmi2Error;
    return fmi2Discard;
}
