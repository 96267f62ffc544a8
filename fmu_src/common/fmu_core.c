/* The version-neutral core of the FMI layers (see fmu_core.h). Misuse returns MODEL_ERROR with a
 * logged reason and moves the instance to the error state, as FMI 2.0 (section 4.2) and FMI 3.0
 * prescribe for illegal calls; the layer casts the status (ModelStatus has the FMI status values). */
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_core.h"

static const VarInfo VARIABLES[N_VARIABLES] = MODEL_VARIABLE_TABLE;
static const char *LOG_NAMES[N_LOG_CATEGORIES] = LOG_CATEGORY_NAMES;

/* Serialized FMU state: this header followed by the Snapshot's bytes (same build, same layout). The
 * header names the model twice (name and GUID, the digest of its model.toml) and, by `magic`, the FMI
 * version's layer that wrote it; docs/reliability.md documents the layout (tests/fuzz crafts states). */
#define SERIAL_FORMAT 3u
typedef struct {
    uint32_t magic;  /* "VSJ2" / "VSJ3": the FMI 2.0 / 3.0 layer */
    uint32_t format; /* SERIAL_FORMAT: layout of this header */
    uint64_t size;   /* sizeof(Snapshot) */
    char model[48];  /* MODEL_NAME */
    char guid[48];   /* MODEL_GUID */
    uint64_t checksum; /* FNV-1a of the Snapshot bytes: rejects corrupted or truncated data */
} SerialHeader;

/* An FMU state handed to the host (fmi2GetFMUstate, fmi3GetFMUState, deserialization): the Snapshot
 * behind a header naming the model, so that a state pointer of another model (whose Snapshot has
 * another size) is refused instead of being copied over this instance. */
#define STATE_MAGIC 0x4D4A5356u /* "VSJM" */
typedef struct {
    uint32_t magic;
    uint32_t size; /* sizeof(Snapshot) */
    char guid[48];
    Snapshot s;
} StateBlock;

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

ModelStatus core_fail(ModelInstance *inst, const char *fmt, ...)
{
    char msg[1024];
    va_list args;
    va_start(args, fmt);
    vsnprintf(msg, sizeof msg, fmt, args);
    va_end(args);
    fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR, "%s", msg);
    inst->s.state = ST_ERROR;
    return MODEL_ERROR;
}

ModelInstance *core_enter(void *c, int allowed, const char *fn)
{
    ModelInstance *inst = (ModelInstance *)c;
    if (!inst) return NULL;
    if (inst->log_on[LOG_CALLS]) fmu_log(inst, MODEL_OK, LOG_CALLS, "%s", fn); /* every call: keep it cheap */
    if (!(inst->s.state & allowed)) {
        core_fail(inst, "%s: illegal call in the current state (0x%x)", fn, (unsigned)inst->s.state);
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

/* ---------------------------------------------------------------- instances and modes */

void core_prepare(ModelInstance *tmp, const char *name, int logging_on)
{
    int k;
    snprintf(tmp->name, sizeof tmp->name, "%s", name ? name : "?");
    for (k = 0; k < N_LOG_CATEGORIES; k++) tmp->log_on[k] = logging_on ? 1 : 0;
}

int core_name_ok(ModelInstance *tmp, const char *name, const char *fn)
{
    if (name && name[0]) return 1;
    fmu_log(tmp, MODEL_ERROR, LOG_STATUS_ERROR, "%s: instanceName must be a non-empty string", fn);
    return 0;
}

void *core_instantiate(const ModelInstance *tmp, size_t size, const char *token, const char *token_kind,
                       const char *fn)
{
    ModelInstance *inst;
    ModelInstance *log = (ModelInstance *)tmp; /* logging does not modify the instance */
    if (!token || strcmp(token, MODEL_GUID) != 0) {
        fmu_log(log, MODEL_ERROR, LOG_STATUS_ERROR, "%s: %s '%s' does not match %s's '%s'", fn, token_kind,
                token ? token : "(null)", MODEL_NAME, MODEL_GUID);
        return NULL;
    }
    inst = (ModelInstance *)calloc(1, size);
    if (!inst) {
        fmu_log(log, MODEL_ERROR, LOG_STATUS_ERROR, "%s: out of memory", fn);
        return NULL;
    }
    memcpy(inst, tmp, size);
    inst->logger_env = inst; /* the layer's instance starts with the ModelInstance */
    reset_snapshot(inst);
    return inst;
}

void core_free(void *c, const char *fn)
{
    ModelInstance *inst = (ModelInstance *)c;
    if (!inst) return;
    fmu_log(inst, MODEL_OK, LOG_CALLS, "%s", fn);
    free(inst);
}

ModelStatus core_set_debug_logging(void *c, int on, size_t n, const char *const cats[], const char *fn)
{
    size_t i;
    int k;
    ModelInstance *inst = core_enter(c, ANY_STATE, fn);
    if (!inst) return MODEL_ERROR;
    if (n > 0 && !cats) return core_fail(inst, "%s: categories is NULL with n = %u", fn, (unsigned)n);
    if (n == 0) {
        for (k = 0; k < N_LOG_CATEGORIES; k++) inst->log_on[k] = on ? 1 : 0;
        return MODEL_OK;
    }
    for (i = 0; i < n; i++) {
        int found = 0;
        for (k = 0; k < N_LOG_CATEGORIES; k++) {
            if (cats[i] && strcmp(cats[i], LOG_NAMES[k]) == 0) {
                inst->log_on[k] = on ? 1 : 0;
                found = 1;
            }
        }
        if (!found) return core_fail(inst, "%s: unknown log category '%s'", fn, cats[i] ? cats[i] : "(null)");
    }
    return MODEL_OK;
}

ModelStatus core_setup_experiment(void *c, double start, int stop_defined, double stop, int enter_init,
                                  const char *fn)
{
    ModelInstance *inst = core_enter(c, ST_INSTANTIATED, fn);
    if (!inst) return MODEL_ERROR;
    if (!isfinite(start)) return core_fail(inst, "%s: startTime is not finite", fn);
    if (stop_defined && !(isfinite(stop) && stop >= start))
        return core_fail(inst, "%s: stopTime %g must be finite and >= startTime %g", fn, stop, start);
    inst->s.start_time = inst->s.time = start;
    inst->s.stop_time = stop;
    inst->s.stop_time_defined = stop_defined ? 1 : 0;
    if (enter_init) {
        inst->s.state = ST_INIT_MODE;
        inst->s.outputs_valid = 0;
    }
    return MODEL_OK;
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
            return core_fail(inst, "%s = %g is outside [%g, %g]", vi->name, value, vi->min, vi->max);
    }
    return model_check_parameters(inst);
}

/* Non-finite values are never reported with OK: after initialization and every step, every Real
 * variable the model computes must be finite (one pass over the table, cheap beside a step). */
static ModelStatus outputs_finite(ModelInstance *inst, const char *when)
{
    int i;
    for (i = 0; i < N_VARIABLES; i++) {
        const VarInfo *vi = &VARIABLES[i];
        double value;
        if (vi->type != VT_REAL || vi->settable != SET_NEVER) continue;
        value = *(const double *)((const char *)&inst->s.v + vi->offset);
        if (!isfinite(value))
            return core_fail(inst, "%s: %s = %s is not finite at t = %.17g s (the model left its valid range: check "
                             "the inputs, parameters and times)", when, vi->name,
                             isnan(value) ? "NaN" : (value > 0.0 ? "+inf" : "-inf"), inst->s.time);
    }
    return MODEL_OK;
}

/* The initial outputs depend on the start values: computed once they are final. */
static ModelStatus ensure_outputs(ModelInstance *inst)
{
    ModelStatus status;
    if (inst->s.outputs_valid) return MODEL_OK;
    status = check_all_parameters(inst);
    if (status != MODEL_OK) {
        inst->s.state = ST_ERROR; /* a failed initialization check is an error like any other (FMI 2.0 4.2.1) */
        return MODEL_ERROR;
    }
    status = model_initialize(inst);
    if (status > MODEL_WARNING) {
        inst->s.state = ST_ERROR;
        return status;
    }
    if (outputs_finite(inst, "initialization") != MODEL_OK) return MODEL_ERROR;
    inst->s.outputs_valid = 1;
    return status;
}

ModelStatus core_enter_initialization(void *c, const char *fn)
{
    ModelInstance *inst = core_enter(c, ST_INSTANTIATED, fn);
    if (!inst) return MODEL_ERROR;
    inst->s.state = ST_INIT_MODE;
    inst->s.outputs_valid = 0;
    return MODEL_OK;
}

ModelStatus core_exit_initialization(void *c, const char *fn)
{
    ModelStatus status;
    ModelInstance *inst = core_enter(c, ST_INIT_MODE, fn);
    if (!inst) return MODEL_ERROR;
    status = ensure_outputs(inst);
    if (status > MODEL_WARNING) return status;
    inst->s.state = ST_STEP_COMPLETE;
    return status;
}

ModelStatus core_terminate(void *c, const char *fn)
{
    ModelInstance *inst = core_enter(c, ST_STEP_COMPLETE | ST_STEP_FAILED, fn);
    if (!inst) return MODEL_ERROR;
    inst->s.state = ST_TERMINATED;
    return MODEL_OK;
}

ModelStatus core_reset(void *c, const char *fn)
{
    ModelInstance *inst = core_enter(c, ANY_STATE, fn);
    if (!inst) return MODEL_ERROR;
    reset_snapshot(inst);
    return MODEL_OK;
}

/* ---------------------------------------------------------------- getting and setting values */

static const VarInfo *lookup(ModelInstance *inst, unsigned vr, const Accessor *a, const char *fn)
{
    if (vr >= N_VARIABLES) {
        core_fail(inst, "%s: unknown value reference %u", fn, vr);
        return NULL;
    }
    if (!(a->types & TYPE_BIT(VARIABLES[vr].type))) {
        core_fail(inst, "%s: value reference %u (%s) is not of type %s", fn, vr, VARIABLES[vr].name, a->name);
        return NULL;
    }
    return &VARIABLES[vr];
}

/* The fast path of lookup, inline at every value: only a miss calls it to log the reason. */
#define FIND(inst, v, a, fn) \
    ((v) < N_VARIABLES && ((a)->types & TYPE_BIT(VARIABLES[v].type)) ? &VARIABLES[v] : lookup(inst, v, a, fn))

static ModelStatus check_set(ModelInstance *inst, const VarInfo *vi, double value, const char *fn)
{
    int state = inst->s.state;
    switch (vi->settable) {
    case SET_NEVER:
        return core_fail(inst, "%s: %s is not an input or parameter and cannot be set", fn, vi->name);
    case SET_FIXED:
        if (!(state & (ST_INSTANTIATED | ST_INIT_MODE)))
            return core_fail(inst, "%s: fixed parameter %s can only be set before %.4sExitInitializationMode", fn,
                             vi->name, fn);
        break;
    case SET_TUNABLE:
    case SET_INPUT:
        if (!(state & SET_STATES)) return core_fail(inst, "%s: %s cannot be set in the current state", fn, vi->name);
        break;
    }
    if (!isfinite(value)) return core_fail(inst, "%s: %s = %g is not finite", fn, vi->name, value);
    if ((vi->has_min && value < vi->min) || (vi->has_max && value > vi->max))
        return core_fail(inst, "%s: %s = %.17g is outside [%.17g, %.17g]", fn, vi->name, value, vi->min, vi->max);
    return MODEL_OK;
}

static ModelStatus check_arrays(ModelInstance *inst, const unsigned vr[], size_t n, const void *value,
                                size_t n_values, const char *what)
{
    if (n > 0 && (!vr || !value)) return core_fail(inst, "%s: NULL array with nvr = %u", what, (unsigned)n);
    if (n_values != n)
        return core_fail(inst, "%s: nValues = %u differs from nValueReferences = %u (all variables are scalars)",
                         what, (unsigned)n_values, (unsigned)n);
    return MODEL_OK;
}

#define SLOT(inst, vi, T) ((T *)((char *)&(inst)->s.v + (vi)->offset))

/* One copy loop per C type: a master's hot path has no switch per value. */
#define COPY_OUT(CTYPE, EXPR)                                 \
    for (i = 0; i < n; i++) {                                 \
        const VarInfo *vi = FIND(inst, vr[i], a, fn);         \
        if (!vi) return MODEL_ERROR;                          \
        ((CTYPE *)value)[i] = (EXPR);                         \
    }                                                         \
    break

ModelStatus core_get(void *c, const unsigned vr[], size_t n, void *value, size_t n_values, const Accessor *a,
                     const char *fn)
{
    size_t i;
    ModelStatus status;
    ModelInstance *inst = core_enter(c, GET_STATES, fn);
    if (!inst) return MODEL_ERROR;
    if (check_arrays(inst, vr, n, value, n_values, "get") != MODEL_OK) return MODEL_ERROR;
    status = inst->s.state == ST_INIT_MODE ? ensure_outputs(inst) : MODEL_OK;
    if (status > MODEL_WARNING) return status;
    switch (a->repr) {
    case C_DOUBLE:
        for (i = 0; i < n; i++) {
            const VarInfo *vi;
            if (a->time_vr && vr[i] == N_VARIABLES) {
                ((double *)value)[i] = inst->s.time;
                continue;
            }
            vi = FIND(inst, vr[i], a, fn);
            if (!vi) return MODEL_ERROR;
            ((double *)value)[i] = *SLOT(inst, vi, double);
        }
        break;
    case C_INT: COPY_OUT(int, *SLOT(inst, vi, int));
    case C_INT32: COPY_OUT(int32_t, (int32_t)*SLOT(inst, vi, int));
    case C_INT64: COPY_OUT(int64_t, (int64_t)*SLOT(inst, vi, int));
    case C_BOOL_INT: COPY_OUT(int, *SLOT(inst, vi, int) ? 1 : 0);
    case C_BOOL: COPY_OUT(bool, *SLOT(inst, vi, int) ? true : false);
    }
    return status;
}

static double value_at(const void *value, size_t i, CRepr repr)
{
    switch (repr) {
    case C_DOUBLE: return ((const double *)value)[i];
    case C_INT: return (double)((const int *)value)[i];
    case C_INT32: return (double)((const int32_t *)value)[i];
    case C_INT64: return (double)((const int64_t *)value)[i];
    case C_BOOL_INT: return ((const int *)value)[i] ? 1.0 : 0.0;
    case C_BOOL: return ((const bool *)value)[i] ? 1.0 : 0.0;
    }
    return 0.0;
}

/* All values are checked before any is written; setting a value invalidates the initial outputs,
 * which depend on start values. */
ModelStatus core_set(void *c, const unsigned vr[], size_t n, const void *value, size_t n_values, const Accessor *a,
                     const char *fn)
{
    size_t i;
    ModelInstance *inst = core_enter(c, SET_STATES, fn);
    if (!inst) return MODEL_ERROR;
    if (check_arrays(inst, vr, n, value, n_values, fn) != MODEL_OK) return MODEL_ERROR;
    for (i = 0; i < n; i++) {
        const VarInfo *vi;
        if (a->time_vr && vr[i] == N_VARIABLES)
            return core_fail(inst, "%s: time (value reference %u) is the independent variable and cannot be set", fn,
                             vr[i]);
        vi = FIND(inst, vr[i], a, fn);
        if (!vi || check_set(inst, vi, value_at(value, i, a->repr), fn) != MODEL_OK) return MODEL_ERROR;
    }
    if (a->repr == C_DOUBLE) { /* only Real variables take doubles */
        for (i = 0; i < n; i++) *SLOT(inst, &VARIABLES[vr[i]], double) = ((const double *)value)[i];
    } else { /* exact: within the variable's int range, checked above */
        for (i = 0; i < n; i++) *SLOT(inst, &VARIABLES[vr[i]], int) = (int)value_at(value, i, a->repr);
    }
    if (inst->s.state & (ST_INSTANTIATED | ST_INIT_MODE)) inst->s.outputs_valid = 0;
    return MODEL_OK;
}

ModelStatus core_no_such_type(void *c, int allowed, const unsigned vr[], size_t n, const char *type_name,
                              const char *fn)
{
    ModelInstance *inst = core_enter(c, allowed, fn);
    if (!inst) return MODEL_ERROR;
    if (n > 0)
        return core_fail(inst, "%s: %s has no %s variables (value reference %u)", fn, MODEL_NAME, type_name,
                         vr ? vr[0] : 0u);
    return MODEL_OK;
}

/* ---------------------------------------------------------------- stepping */

ModelStatus core_do_step(void *c, double t, double h, const char *fn)
{
    ModelStatus status;
    double eps;
    ModelInstance *inst = core_enter(c, ST_STEP_COMPLETE, fn);
    if (!inst) return MODEL_ERROR;
    if (!isfinite(t) || !isfinite(h) || !(h > 0.0))
        return core_fail(inst, "%s: communicationStepSize %g must be finite and > 0", fn, h);
    /* Accept the master's communication point within rounding, then adopt it: no drift. */
    eps = 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0);
    if (fabs(t - inst->s.time) > eps)
        return core_fail(inst, "%s: currentCommunicationPoint %.17g does not match the FMU time %.17g", fn, t,
                         inst->s.time);
    if (inst->s.stop_time_defined && t + h > inst->s.stop_time + eps)
        return core_fail(inst, "%s: step to %.17g goes beyond stopTime %.17g", fn, t + h, inst->s.stop_time);
    inst->s.time = t;
    status = model_do_step(inst, h);
    if (status > MODEL_WARNING) {
        inst->s.state = status == MODEL_DISCARD ? ST_STEP_FAILED : ST_ERROR;
        return status;
    }
    inst->s.time = t + h;
    if (outputs_finite(inst, fn) != MODEL_OK) return MODEL_ERROR;
    return status;
}

ModelInstance *core_query(void *c, int allowed, const char *fn) { return core_enter(c, allowed, fn); }

/* ---------------------------------------------------------------- FMU state */

/* Exactly one FmiState bit, of those an instance can be in. */
static int valid_state_value(int state)
{
    return state > 0 && (state & ANY_STATE) == state && (state & (state - 1)) == 0;
}

/* Every check a restored Snapshot must pass before it replaces the instance's: the state machine
 * value, finite times, every variable finite and within its [min, max] (outputs may be non-finite
 * only in the error state, where they are never reported as valid), then the model's own fields
 * (model_check_state). On failure `why` holds the reason. */
static int snapshot_ok(const Snapshot *snap, char *why, size_t n)
{
    int i;
    double eps;
    if (!valid_state_value(snap->state)) {
        snprintf(why, n, "state machine value 0x%x is not a state", (unsigned)snap->state);
        return 0;
    }
    if ((snap->outputs_valid != 0 && snap->outputs_valid != 1) ||
        (snap->stop_time_defined != 0 && snap->stop_time_defined != 1)) {
        snprintf(why, n, "flags outputs_valid = %d, stop_time_defined = %d are not 0 or 1", snap->outputs_valid,
                 snap->stop_time_defined);
        return 0;
    }
    if ((snap->state & (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED)) && !snap->outputs_valid) {
        snprintf(why, n, "state 0x%x after initialization without initialized outputs", (unsigned)snap->state);
        return 0;
    }
    if (!isfinite(snap->time) || !isfinite(snap->start_time) ||
        (snap->stop_time_defined && !(isfinite(snap->stop_time) && snap->stop_time >= snap->start_time))) {
        snprintf(why, n, "times are not finite or ordered (start %g, time %g, stop %g)", snap->start_time, snap->time,
                 snap->stop_time);
        return 0;
    }
    eps = 1e-9 * (fabs(snap->start_time) > 1.0 ? fabs(snap->start_time) : 1.0);
    if (snap->time < snap->start_time - eps) {
        snprintf(why, n, "time %.17g lies before startTime %.17g", snap->time, snap->start_time);
        return 0;
    }
    for (i = 0; i < N_VARIABLES; i++) {
        const VarInfo *vi = &VARIABLES[i];
        const char *p = (const char *)&snap->v + vi->offset;
        double value = vi->type == VT_REAL ? *(const double *)p : (double)*(const int *)p;
        if (vi->type == VT_BOOLEAN && value != 0.0 && value != 1.0) {
            snprintf(why, n, "Boolean %s = %g is not 0 or 1", vi->name, value);
            return 0;
        }
        if (!isfinite(value) && (vi->settable != SET_NEVER || snap->state != ST_ERROR)) {
            snprintf(why, n, "%s = %g is not finite", vi->name, value);
            return 0;
        }
        if ((vi->has_min && value < vi->min) || (vi->has_max && value > vi->max)) {
            snprintf(why, n, "%s = %.17g is outside [%.17g, %.17g]", vi->name, value, vi->min, vi->max);
            return 0;
        }
    }
    why[0] = '\0';
    /* The model's fields matter once initialized, and not in the error state (only fmi2Reset, which
     * derives them anew, leads out of it). */
    if (!snap->outputs_valid || snap->state == ST_ERROR) return 1;
    return model_check_state(snap, why, n) == MODEL_OK;
}

static ModelStatus check_snapshot(ModelInstance *inst, const Snapshot *snap, const char *what, const char *fn)
{
    char why[512];
    if (snapshot_ok(snap, why, sizeof why)) return MODEL_OK;
    return core_fail(inst, "%s: %s is not a valid %s state: %s", fn, what, MODEL_NAME, why[0] ? why : "(no reason)");
}

/* The host's state pointer as one of this model's StateBlocks, or NULL (logged) if another model
 * (or another build's layout) made it. */
static StateBlock *own_block(ModelInstance *inst, const void *state, const char *fn)
{
    StateBlock *b = (StateBlock *)state;
    char guid[sizeof b->guid];
    if (b->magic != STATE_MAGIC) {
        core_fail(inst, "%s: FMUstate was not made by a VSJ FMU's GetFMUstate or DeSerializeFMUstate", fn);
        return NULL;
    }
    memcpy(guid, b->guid, sizeof guid);
    guid[sizeof guid - 1] = '\0';
    if (b->size != sizeof(Snapshot) || strcmp(guid, MODEL_GUID) != 0) {
        core_fail(inst, "%s: FMUstate belongs to another model (GUID %s, %u bytes), not to %s (GUID %s, %u bytes)",
                  fn, guid, (unsigned)b->size, MODEL_NAME, MODEL_GUID, (unsigned)sizeof(Snapshot));
        return NULL;
    }
    return b;
}

/* *state as a StateBlock to write into: a new one if NULL, else the host's, which must be ours. */
static StateBlock *block_for_writing(ModelInstance *inst, void **state, const char *fn)
{
    StateBlock *b;
    if (*state) return own_block(inst, *state, fn);
    b = (StateBlock *)calloc(1, sizeof *b);
    if (!b) {
        core_fail(inst, "%s: out of memory", fn);
        return NULL;
    }
    b->magic = STATE_MAGIC;
    b->size = (uint32_t)sizeof(Snapshot);
    snprintf(b->guid, sizeof b->guid, "%s", MODEL_GUID);
    *state = b;
    return b;
}

ModelStatus core_get_state(void *c, void **state, const char *fn)
{
    StateBlock *b;
    ModelInstance *inst = core_enter(c, ANY_STATE, fn);
    if (!inst) return MODEL_ERROR;
    if (!state) return core_fail(inst, "%s: FMUstate pointer is NULL", fn);
    b = block_for_writing(inst, state, fn);
    if (!b) return MODEL_ERROR;
    memcpy(&b->s, &inst->s, sizeof(Snapshot));
    return MODEL_OK;
}

ModelStatus core_set_state(void *c, const void *state, const char *fn)
{
    const StateBlock *b;
    ModelInstance *inst = core_enter(c, ANY_STATE, fn);
    if (!inst) return MODEL_ERROR;
    if (!state) return core_fail(inst, "%s: FMUstate is NULL", fn);
    b = own_block(inst, state, fn);
    if (!b || check_snapshot(inst, &b->s, "FMUstate", fn) != MODEL_OK) return MODEL_ERROR;
    memcpy(&inst->s, &b->s, sizeof(Snapshot));
    return MODEL_OK;
}

ModelStatus core_free_state(void *c, void **state, const char *fn)
{
    ModelInstance *inst = core_enter(c, ANY_STATE, fn);
    if (!inst) return MODEL_ERROR;
    if (!state) return core_fail(inst, "%s: FMUstate pointer is NULL", fn);
    if (*state && !own_block(inst, *state, fn)) return MODEL_ERROR;
    free(*state);
    *state = NULL;
    return MODEL_OK;
}

ModelStatus core_serialized_size(void *c, const void *state, size_t *size, const char *fn)
{
    ModelInstance *inst = core_enter(c, ANY_STATE, fn);
    if (!inst) return MODEL_ERROR;
    if (!state || !size) return core_fail(inst, "%s: NULL argument", fn);
    if (!own_block(inst, state, fn)) return MODEL_ERROR;
    *size = sizeof(SerialHeader) + sizeof(Snapshot);
    return MODEL_OK;
}

ModelStatus core_serialize(void *c, const void *state, unsigned char bytes[], size_t size, unsigned magic,
                           const char *fn)
{
    SerialHeader h;
    const StateBlock *b;
    ModelInstance *inst = core_enter(c, ANY_STATE, fn);
    if (!inst) return MODEL_ERROR;
    if (!state || !bytes) return core_fail(inst, "%s: NULL argument", fn);
    b = own_block(inst, state, fn);
    if (!b) return MODEL_ERROR;
    if (size < sizeof h + sizeof(Snapshot))
        return core_fail(inst, "%s: buffer of %u bytes is too small (%u needed)", fn, (unsigned)size,
                         (unsigned)(sizeof h + sizeof(Snapshot)));
    memset(&h, 0, sizeof h);
    h.magic = magic;
    h.format = SERIAL_FORMAT;
    h.size = sizeof(Snapshot);
    snprintf(h.model, sizeof h.model, "%s", MODEL_NAME);
    snprintf(h.guid, sizeof h.guid, "%s", MODEL_GUID);
    h.checksum = fnv1a((const unsigned char *)&b->s, sizeof(Snapshot));
    memcpy(bytes, &h, sizeof h);
    memcpy(bytes + sizeof h, &b->s, sizeof(Snapshot));
    return MODEL_OK;
}

ModelStatus core_deserialize(void *c, const unsigned char bytes[], size_t size, void **state, unsigned magic,
                             const char *fn)
{
    SerialHeader h;
    Snapshot snap;
    StateBlock *b;
    ModelInstance *inst = core_enter(c, ANY_STATE, fn);
    if (!inst) return MODEL_ERROR;
    if (!bytes || !state) return core_fail(inst, "%s: NULL argument", fn);
    if (size != sizeof h + sizeof(Snapshot))
        return core_fail(inst, "%s: %u bytes given, a %s state has %u", fn, (unsigned)size, MODEL_NAME,
                         (unsigned)(sizeof h + sizeof(Snapshot)));
    memcpy(&h, bytes, sizeof h);
    h.model[sizeof h.model - 1] = '\0';
    h.guid[sizeof h.guid - 1] = '\0';
    if (h.magic != magic || h.format != SERIAL_FORMAT || h.size != sizeof(Snapshot) ||
        strcmp(h.model, MODEL_NAME) != 0 || strcmp(h.guid, MODEL_GUID) != 0)
        return core_fail(inst, "%s: bytes are not a serialized %s state of this version", fn, MODEL_NAME);
    memcpy(&snap, bytes + sizeof h, sizeof snap);
    if (fnv1a((const unsigned char *)&snap, sizeof snap) != h.checksum)
        return core_fail(inst, "%s: checksum mismatch, the serialized %s state is corrupted", fn, MODEL_NAME);
    if (check_snapshot(inst, &snap, "the serialized state", fn) != MODEL_OK) return MODEL_ERROR;
    b = block_for_writing(inst, state, fn);
    if (!b) return MODEL_ERROR;
    memcpy(&b->s, &snap, sizeof snap);
    return MODEL_OK;
}

ModelStatus core_unsupported(void *c, const char *fn)
{
    ModelInstance *inst = core_enter(c, ANY_STATE, fn);
    if (!inst) return MODEL_ERROR;
    return core_fail(inst, "%s: not supported by %s (see modelDescription.xml capabilities)", fn, MODEL_NAME);
}
