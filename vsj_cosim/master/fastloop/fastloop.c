/* Compiled co-simulation stepping loop: executes the plan Python built (fastloop.h), nothing but the FMU calls
 * and a few copies. No globals: all state lives in the Program (the stores and each call's scratch memory) and
 * the Run. */
#define _POSIX_C_SOURCE 199309L /* clock_gettime, nanosleep: real-time pacing */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fastloop.h"
#include "fmi1Functions.h"

#define NK FASTLOOP_N_KINDS

/* Per batch, the scratch memory of its call: push buffers (fmi2Integer and fmi2Boolean are both int) and, for
 * the FMI 3.0 kinds other than Float64 and FMI 1.0 Booleans, n values of the native type. */
typedef struct {
    double *real;
    int *integer;
    unsigned char *native;
} Scratch;

typedef struct {
    double *real;
    int *integer[FASTLOOP_N_STORES]; /* [FASTLOOP_INTEGER], [FASTLOOP_BOOLEAN]; [0] unused */
    Scratch *fetch;                  /* per fetch batch */
    Scratch *push;                   /* per push batch */
    int n_fetch, n_push;
    /* [experiment.iterate]: each instance's saved state, the stores at the step's start, the loop slots' values */
    void **state;
    double *start_real;
    int *start_integer[FASTLOOP_N_STORES];
    double *used, *newest;
    /* [experiment.adaptive]: the coupling values after one full step, and the next step's size */
    double *one;
    double h;
} Program;

static void free_scratch(Scratch *s, int n)
{
    int i;
    if (!s) return;
    for (i = 0; i < n; i++) {
        free(s[i].real);
        free(s[i].integer);
        free(s[i].native);
    }
    free(s);
}

static void free_program(Program *p)
{
    free_scratch(p->fetch, p->n_fetch);
    free_scratch(p->push, p->n_push);
    free(p->real);
    free(p->integer[FASTLOOP_INTEGER]);
    free(p->integer[FASTLOOP_BOOLEAN]);
    free(p->state);
    free(p->start_real);
    free(p->start_integer[FASTLOOP_INTEGER]);
    free(p->start_integer[FASTLOOP_BOOLEAN]);
    free(p->used);
    free(p->newest);
    free(p->one);
}

static int bad_plan(char *errbuf, size_t errlen, const char *msg, int index)
{
    if (errbuf && errlen) snprintf(errbuf, errlen, "fastloop: %s (entry %d)", msg, index);
    return FASTLOOP_BAD_PLAN;
}

/* 0 if the batches [start[p], start[p + 1]) of every position are well formed: in range, of their position's
 * instance, with the functions they call. */
static int check_batches(const FastLoopPlan *pl, const int *start, const FastLoopBatch *b, int push, char *errbuf,
                         size_t errlen)
{
    int p, i, j;
    if (!start || start[0] != 0) return bad_plan(errbuf, errlen, "batch index without a start at 0", 0);
    for (p = 0; p < pl->n_positions; p++) {
        if (start[p + 1] < start[p]) return bad_plan(errbuf, errlen, "batch starts out of order", p);
        for (i = start[p]; i < start[p + 1]; i++) {
            const FastLoopBatch *x = &b[i];
            const FastLoopInstance *in;
            if (x->inst != pl->order[p] || x->kind < 0 || x->kind >= NK || x->store != KIND_STORE[x->kind] ||
                x->n <= 0 || !x->vr || (push && !x->src))
                return bad_plan(errbuf, errlen, "batch with an unknown instance, kind or store", i);
            in = &pl->instances[x->inst];
            if (!(push ? in->set[x->kind] : in->get[x->kind]))
                return bad_plan(errbuf, errlen, "instance with a NULL component or function", i);
            if (push) {
                for (j = 0; j < x->n; j++)
                    if (x->src[j] < 0 || x->src[j] >= pl->store_size[x->store])
                        return bad_plan(errbuf, errlen, "push batch reading outside its store", i);
            } else if (x->offset < 0 || x->offset > pl->store_size[x->store] - x->n) {
                return bad_plan(errbuf, errlen, "fetch batch writing outside its store", i);
            }
        }
    }
    return FASTLOOP_OK;
}

static int check_plan(const FastLoopPlan *pl, char *errbuf, size_t errlen)
{
    int i, rc, *seen;
    if (pl->n_instances <= 0 || !pl->instances) return bad_plan(errbuf, errlen, "no instances", 0);
    if (pl->n_positions != pl->n_instances || !pl->order)
        return bad_plan(errbuf, errlen, "the order must list every instance once", pl->n_positions);
    if (!(pl->step > 0.0) || pl->n_steps < 0) return bad_plan(errbuf, errlen, "step must be > 0, n_steps >= 0", 0);
    for (i = 0; i < FASTLOOP_N_STORES; i++)
        if (pl->store_size[i] < 0) return bad_plan(errbuf, errlen, "negative store size", i);
    if (pl->n_record < 0 || (pl->n_record > 0 && (!pl->column_store || !pl->column_index)))
        return bad_plan(errbuf, errlen, "NULL record table with a nonzero count", 0);
    if (pl->n_table < 0 || (pl->n_table > 0 && (!pl->table_store || !pl->table_slot || !pl->table_values)))
        return bad_plan(errbuf, errlen, "NULL input table with a nonzero count", 0);
    if (pl->n_ops < 0 || (pl->n_ops > 0 && !pl->ops)) return bad_plan(errbuf, errlen, "NULL operations", 0);
    seen = (int *)calloc((size_t)pl->n_instances, sizeof *seen);
    if (!seen) return FASTLOOP_NO_MEMORY;
    for (i = 0; i < pl->n_positions; i++) {
        int k = pl->order[i];
        if (k < 0 || k >= pl->n_instances || seen[k]++) {
            free(seen);
            return bad_plan(errbuf, errlen, "order has an unknown or repeated instance", i);
        }
    }
    free(seen);
    for (i = 0; i < pl->n_instances; i++) {
        const FastLoopInstance *in = &pl->instances[i];
        int k;
        if (!in->component || !in->do_step)
            return bad_plan(errbuf, errlen, "instance with a NULL component or function", i);
        if (in->fmi_version < 1 || in->fmi_version > 3)
            return bad_plan(errbuf, errlen, "instance with an FMI version other than 1, 2 or 3", i);
        if (in->fmi_version < 3) /* FMI 1.0 and 2.0 have the first three kinds only */
            for (k = KIND_FLOAT32; k < NK; k++)
                if (in->get[k] || in->set[k])
                    return bad_plan(errbuf, errlen, "an FMI 2.0 instance with an FMI 3.0 kind", i);
    }
    if ((rc = check_batches(pl, pl->fetch_start, pl->fetch, 0, errbuf, errlen)) != FASTLOOP_OK) return rc;
    if ((rc = check_batches(pl, pl->push_start, pl->push, 1, errbuf, errlen)) != FASTLOOP_OK) return rc;
    for (i = 0; i < pl->n_record; i++) {
        int s = pl->column_store[i];
        if (s < 0 || s >= FASTLOOP_N_STORES || pl->column_index[i] < 0 || pl->column_index[i] >= pl->store_size[s])
            return bad_plan(errbuf, errlen, "record column outside the stores", i);
    }
    for (i = 0; i < pl->n_table; i++) {
        int s = pl->table_store[i];
        if (s < 0 || s >= FASTLOOP_N_STORES || pl->table_slot[i] < 0 || pl->table_slot[i] >= pl->store_size[s])
            return bad_plan(errbuf, errlen, "input-table slot outside the stores", i);
    }
    if (pl->max_iterations < 0 || pl->n_loop < 0 || (pl->n_loop > 0 && (!pl->loop_store || !pl->loop_index)))
        return bad_plan(errbuf, errlen, "negative iteration count or NULL loop slots", 0);
    for (i = 0; i < pl->n_loop; i++) {
        int s = pl->loop_store[i];
        if (s < 0 || s >= FASTLOOP_N_STORES || pl->loop_index[i] < 0 || pl->loop_index[i] >= pl->store_size[s])
            return bad_plan(errbuf, errlen, "loop slot outside the stores", i);
    }
    if (pl->adaptive && (pl->n_coupling < 0 || (pl->n_coupling > 0 && !pl->coupling_index) ||
                         !(pl->adaptive_min_step > 0.0) || !(pl->adaptive_max_step >= pl->adaptive_min_step)))
        return bad_plan(errbuf, errlen, "adaptive plan with bad steps or NULL coupling slots", 0);
    for (i = 0; pl->adaptive && i < pl->n_coupling; i++)
        if (pl->coupling_index[i] < 0 || pl->coupling_index[i] >= pl->store_size[FASTLOOP_REAL])
            return bad_plan(errbuf, errlen, "coupling slot outside the Real store", i);
    for (i = 0; (pl->max_iterations > 0 || pl->adaptive) && i < pl->n_instances; i++)
        if (!pl->instances[i].get_state || !pl->instances[i].set_state || !pl->instances[i].free_state)
            return bad_plan(errbuf, errlen, "an iterated plan with an instance without get/set/free state functions", i);
    for (i = 0; i < pl->n_ops; i++) {
        const FastLoopOp *op = &pl->ops[i];
        if (op->code < 0 || op->code >= FASTLOOP_N_OPS || op->position < 0 || op->position >= pl->n_positions ||
            op->every < 1 || op->phase < 0 || op->phase >= op->every)
            return bad_plan(errbuf, errlen, "operation with an unknown code or position, or every < 1", i);
    }
    return FASTLOOP_OK;
}

static int alloc_scratch(Scratch *s, const FastLoopBatch *b, int push)
{
    size_t n = (size_t)b->n;
    if (push) {
        if (b->store == FASTLOOP_REAL) s->real = (double *)calloc(n, sizeof *s->real);
        else s->integer = (int *)calloc(n, sizeof *s->integer);
        if (b->store == FASTLOOP_REAL ? !s->real : !s->integer) return FASTLOOP_NO_MEMORY;
    }
    s->native = (unsigned char *)calloc(n, 8); /* 8 bytes per value holds every FMI 3.0 scalar kind */
    return s->native ? FASTLOOP_OK : FASTLOOP_NO_MEMORY;
}

/* The run's working memory: the stores (zeroed) and each batch's scratch. */
static int alloc_program(const FastLoopPlan *pl, Program *p)
{
    int i;
    p->n_fetch = pl->fetch_start[pl->n_positions];
    p->n_push = pl->push_start[pl->n_positions];
    p->real = (double *)calloc((size_t)(pl->store_size[FASTLOOP_REAL] + 1), sizeof *p->real);
    p->integer[FASTLOOP_INTEGER] = (int *)calloc((size_t)(pl->store_size[FASTLOOP_INTEGER] + 1), sizeof(int));
    p->integer[FASTLOOP_BOOLEAN] = (int *)calloc((size_t)(pl->store_size[FASTLOOP_BOOLEAN] + 1), sizeof(int));
    p->fetch = (Scratch *)calloc((size_t)p->n_fetch + 1, sizeof *p->fetch);
    p->push = (Scratch *)calloc((size_t)p->n_push + 1, sizeof *p->push);
    if (!p->real || !p->integer[FASTLOOP_INTEGER] || !p->integer[FASTLOOP_BOOLEAN] || !p->fetch || !p->push)
        return FASTLOOP_NO_MEMORY;
    for (i = 0; i < p->n_fetch; i++)
        if (alloc_scratch(&p->fetch[i], &pl->fetch[i], 0) != FASTLOOP_OK) return FASTLOOP_NO_MEMORY;
    for (i = 0; i < p->n_push; i++)
        if (alloc_scratch(&p->push[i], &pl->push[i], 1) != FASTLOOP_OK) return FASTLOOP_NO_MEMORY;
    if (pl->adaptive) {
        p->one = (double *)calloc((size_t)pl->n_coupling + 1, sizeof *p->one);
        if (!p->one) return FASTLOOP_NO_MEMORY;
        p->h = pl->adaptive_max_step;
    }
    if (pl->max_iterations > 0 || pl->adaptive) {
        p->state = (void **)calloc((size_t)pl->n_instances, sizeof *p->state);
        p->start_real = (double *)calloc((size_t)(pl->store_size[FASTLOOP_REAL] + 1), sizeof *p->start_real);
        for (i = FASTLOOP_INTEGER; i <= FASTLOOP_BOOLEAN; i++)
            p->start_integer[i] = (int *)calloc((size_t)(pl->store_size[i] + 1), sizeof(int));
        p->used = (double *)calloc((size_t)pl->n_loop + 1, sizeof *p->used);
        p->newest = (double *)calloc((size_t)pl->n_loop + 1, sizeof *p->newest);
        if (!p->state || !p->start_real || !p->start_integer[FASTLOOP_INTEGER] || !p->start_integer[FASTLOOP_BOOLEAN] ||
            !p->used || !p->newest)
            return FASTLOOP_NO_MEMORY;
    }
    return FASTLOOP_OK;
}

typedef struct {
    const FastLoopPlan *plan;
    Program *prog;
    FastLoopOutcome *out;
} Run;

static void name_function(Run *r, int inst, const char *what, int kind)
{
    int version = r->plan->instances[inst].fmi_version;
    const char *type = kind < 0 ? "" : version == 3 ? KIND_NAMES3[kind] : KIND_NAMES2[kind];
    snprintf(r->out->function, sizeof r->out->function, "fmi%d%s%s", version, what, type);
}

/* Non-zero (and outcome filled) if status ends the run; warnings are counted and passed over. */
static int failed(Run *r, int status, int inst, double t, const char *what, int kind)
{
    if (status == fmi2OK) return 0;
    if (status == fmi2Warning) {
        r->out->n_warnings++;
        return 0;
    }
    r->out->instance = inst;
    r->out->time = t;
    r->out->status = status;
    name_function(r, inst, what, kind);
    return 1;
}

/* FMI 3.0 native values -> the store; 0, or fmi3Error for an integer outside the int store's range. */
static int from_native(const FastLoopBatch *b, const unsigned char *nat, double *real, int *integer)
{
    int j;
    for (j = 0; j < b->n; j++) {
        long long v;
        switch (b->kind) {
        case KIND_BOOLEAN: integer[j] = ((const fmi3Boolean *)nat)[j] ? 1 : 0; continue;
        case KIND_FLOAT32: real[j] = (double)((const fmi3Float32 *)nat)[j]; continue;
        case KIND_INTEGER: integer[j] = (int)((const fmi3Int32 *)nat)[j]; continue;
        case KIND_INT8: integer[j] = ((const fmi3Int8 *)nat)[j]; continue;
        case KIND_UINT8: integer[j] = ((const fmi3UInt8 *)nat)[j]; continue;
        case KIND_INT16: integer[j] = ((const fmi3Int16 *)nat)[j]; continue;
        case KIND_UINT16: integer[j] = ((const fmi3UInt16 *)nat)[j]; continue;
        case KIND_UINT32: v = (long long)((const fmi3UInt32 *)nat)[j]; break;
        case KIND_INT64: v = (long long)((const fmi3Int64 *)nat)[j]; break;
        default: {
            fmi3UInt64 u = ((const fmi3UInt64 *)nat)[j];
            if (u > (fmi3UInt64)INT_MAX) return fmi3Error;
            v = (long long)u;
        }
        }
        if (v < INT_MIN || v > INT_MAX) return fmi3Error;
        integer[j] = (int)v;
    }
    return fmi3OK;
}

static void to_native(const FastLoopBatch *b, const double *real, const int *integer, unsigned char *nat)
{
    int j;
    for (j = 0; j < b->n; j++) switch (b->kind) {
        case KIND_BOOLEAN: ((fmi3Boolean *)nat)[j] = integer[j] != 0; break;
        case KIND_FLOAT32: ((fmi3Float32 *)nat)[j] = (fmi3Float32)real[j]; break;
        case KIND_INTEGER: ((fmi3Int32 *)nat)[j] = (fmi3Int32)integer[j]; break;
        case KIND_INT8: ((fmi3Int8 *)nat)[j] = (fmi3Int8)integer[j]; break;
        case KIND_UINT8: ((fmi3UInt8 *)nat)[j] = (fmi3UInt8)integer[j]; break;
        case KIND_INT16: ((fmi3Int16 *)nat)[j] = (fmi3Int16)integer[j]; break;
        case KIND_UINT16: ((fmi3UInt16 *)nat)[j] = (fmi3UInt16)integer[j]; break;
        case KIND_UINT32: ((fmi3UInt32 *)nat)[j] = (fmi3UInt32)integer[j]; break;
        case KIND_INT64: ((fmi3Int64 *)nat)[j] = (fmi3Int64)integer[j]; break;
        default: ((fmi3UInt64 *)nat)[j] = (fmi3UInt64)integer[j]; break;
        }
}

/* The fmi3Get<T> / fmi3Set<T> signatures differ only in the value type: call through one of them. */
typedef fmi3Status GetAny3(fmi3Instance, const fmi3ValueReference[], size_t, void *, size_t);
typedef fmi3Status SetAny3(fmi3Instance, const fmi3ValueReference[], size_t, const void *, size_t);

static int get_batch(const FastLoopInstance *in, const FastLoopBatch *b, unsigned char *native, double *real,
                     int *integer)
{
    if (in->fmi_version == 1) { /* fmi1Real and fmi1Integer are the store's types; fmi1Boolean is a char */
        int j, s;
        if (b->kind == KIND_REAL) return ((fmi1GetRealTYPE *)in->get[0])(in->component, b->vr, (size_t)b->n, real);
        if (b->kind == KIND_INTEGER)
            return ((fmi1GetIntegerTYPE *)in->get[1])(in->component, b->vr, (size_t)b->n, integer);
        s = ((fmi1GetBooleanTYPE *)in->get[2])(in->component, b->vr, (size_t)b->n, (fmi1Boolean *)native);
        for (j = 0; j < b->n; j++) integer[j] = ((const fmi1Boolean *)native)[j] ? 1 : 0;
        return s;
    }
    if (in->fmi_version == 2) {
        if (b->kind == KIND_REAL) return ((fmi2GetRealTYPE *)in->get[0])(in->component, b->vr, (size_t)b->n, real);
        if (b->kind == KIND_INTEGER)
            return ((fmi2GetIntegerTYPE *)in->get[1])(in->component, b->vr, (size_t)b->n, integer);
        return ((fmi2GetBooleanTYPE *)in->get[2])(in->component, b->vr, (size_t)b->n, integer);
    }
    if (b->kind == KIND_REAL)
        return ((fmi3GetFloat64TYPE *)in->get[0])(in->component, b->vr, (size_t)b->n, real, (size_t)b->n);
    {
        int s = ((GetAny3 *)in->get[b->kind])(in->component, b->vr, (size_t)b->n, native, (size_t)b->n);
        int c = from_native(b, native, real, integer);
        return s > c ? s : c;
    }
}

static int set_batch(const FastLoopInstance *in, const FastLoopBatch *b, const Scratch *x)
{
    if (in->fmi_version == 1) {
        int j;
        if (b->kind == KIND_REAL) return ((fmi1SetRealTYPE *)in->set[0])(in->component, b->vr, (size_t)b->n, x->real);
        if (b->kind == KIND_INTEGER)
            return ((fmi1SetIntegerTYPE *)in->set[1])(in->component, b->vr, (size_t)b->n, x->integer);
        for (j = 0; j < b->n; j++) ((fmi1Boolean *)x->native)[j] = x->integer[j] ? fmi1True : fmi1False;
        return ((fmi1SetBooleanTYPE *)in->set[2])(in->component, b->vr, (size_t)b->n, (const fmi1Boolean *)x->native);
    }
    if (in->fmi_version == 2) {
        if (b->kind == KIND_REAL) return ((fmi2SetRealTYPE *)in->set[0])(in->component, b->vr, (size_t)b->n, x->real);
        if (b->kind == KIND_INTEGER)
            return ((fmi2SetIntegerTYPE *)in->set[1])(in->component, b->vr, (size_t)b->n, x->integer);
        return ((fmi2SetBooleanTYPE *)in->set[2])(in->component, b->vr, (size_t)b->n, x->integer);
    }
    if (b->kind == KIND_REAL)
        return ((fmi3SetFloat64TYPE *)in->set[0])(in->component, b->vr, (size_t)b->n, x->real, (size_t)b->n);
    to_native(b, x->real, x->integer, x->native);
    return ((SetAny3 *)in->set[b->kind])(in->component, b->vr, (size_t)b->n, x->native, (size_t)b->n);
}

/* The caller's String exchange (see fastloop.h); 1 if it failed (outcome filled). */
static int string_hook(Run *r, int phase, int oi, long row, double t)
{
    if (!r->plan->hook || r->plan->hook(phase, oi, row) == 0) return 0;
    r->out->instance = phase == 2 ? -1 : r->plan->order[oi];
    r->out->time = t;
    r->out->status = fmi2Error;
    snprintf(r->out->function, sizeof r->out->function, "string exchange");
    return 1;
}

static int fetch(Run *r, int oi, double t)
{
    const FastLoopPlan *pl = r->plan;
    int i;
    for (i = pl->fetch_start[oi]; i < pl->fetch_start[oi + 1]; i++) {
        const FastLoopBatch *b = &pl->fetch[i];
        if (failed(r, get_batch(&pl->instances[b->inst], b, r->prog->fetch[i].native, r->prog->real + b->offset,
                                b->store == FASTLOOP_REAL ? NULL : r->prog->integer[b->store] + b->offset),
                   b->inst, t, "Get", b->kind))
            return 1;
    }
    return string_hook(r, 1, oi, 0, t);
}

static int push(Run *r, int oi, double t)
{
    const FastLoopPlan *pl = r->plan;
    int i, j;
    for (i = pl->push_start[oi]; i < pl->push_start[oi + 1]; i++) {
        const FastLoopBatch *b = &pl->push[i];
        const Scratch *x = &r->prog->push[i];
        if (b->store == FASTLOOP_REAL) {
            for (j = 0; j < b->n; j++) x->real[j] = r->prog->real[b->src[j]];
        } else {
            const int *values = r->prog->integer[b->store];
            for (j = 0; j < b->n; j++) x->integer[j] = values[b->src[j]];
        }
        if (failed(r, set_batch(&pl->instances[b->inst], b, x), b->inst, t, "Set", b->kind)) return 1;
    }
    return string_hook(r, 0, oi, 0, t);
}

/* 0: stepped; FASTLOOP_FMU_FAILED; FASTLOOP_TERMINATED: the FMU asked to end the run (outcome names it). */
static int step(Run *r, int oi, double t, double h)
{
    int inst = r->plan->order[oi], status, terminate = 0;
    const FastLoopInstance *in = &r->plan->instances[inst];
    if (in->fmi_version == 1) {
        status = ((fmi1DoStepTYPE *)in->do_step)(in->component, t, h, fmi1True);
    } else if (in->fmi_version == 2) {
        status = ((fmi2DoStepTYPE *)in->do_step)(in->component, t, h, fmi2True);
        if (status == fmi2Discard && in->get_boolean_status) {
            fmi2Boolean value = fmi2False;
            terminate = ((fmi2GetBooleanStatusTYPE *)in->get_boolean_status)(in->component, fmi2Terminated, &value) ==
                            fmi2OK && value;
        }
    } else {
        fmi3Boolean event = fmi3False, stop = fmi3False, early = fmi3False;
        fmi3Float64 last = t;
        status = ((fmi3DoStepTYPE *)in->do_step)(in->component, t, h, fmi3True, &event, &stop, &early, &last);
        terminate = status <= fmi3Warning && stop;
    }
    if (terminate) {
        r->out->instance = inst;
        r->out->time = t;
        r->out->status = status;
        name_function(r, inst, "DoStep", -1);
        return FASTLOOP_TERMINATED;
    }
    return failed(r, status, inst, t, "DoStep", -1) ? FASTLOOP_FMU_FAILED : 0;
}

static void record_row(const Run *r, double *row)
{
    const Program *p = r->prog;
    int i;
    for (i = 0; i < r->plan->n_record; i++) {
        int type = r->plan->column_store[i], idx = r->plan->column_index[i];
        row[i] = type == FASTLOOP_REAL ? p->real[idx] : (double)p->integer[type][idx];
    }
}

static double wall_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#define PACE_SLICE_S 0.05

/* Real-time pacing after the step that reached t: sleep until its wall-clock time, or count the lag. */
static void pace(Run *r, double wall0, double t)
{
    double target = wall0 + (t - r->plan->start_time) / r->plan->real_time, now = wall_now();
    if (now > target) {
        r->out->overruns++;
        if (now - target > r->out->worst_lag) r->out->worst_lag = now - target;
        return;
    }
    /* Sleep in slices of at most PACE_SLICE_S, so that Ctrl-C (*stop) is seen within one slice and no wait,
     * however long a tiny factor makes it (1e-308: inf), overflows time_t; a failing nanosleep other than a
     * signal's EINTR ends the wait instead of spinning. */
    while (now < target && !(r->plan->stop && *r->plan->stop)) {
        double wait = target - now < PACE_SLICE_S ? target - now : PACE_SLICE_S;
        struct timespec ts;
        ts.tv_sec = (time_t)wait;
        ts.tv_nsec = (long)((wait - (double)ts.tv_sec) * 1e9);
        if (nanosleep(&ts, NULL) != 0 && errno != EINTR) break;
        now = wall_now();
    }
}

/* The input tables' values before step k into their store slots. */
static void feed_tables(Run *r, long k)
{
    const FastLoopPlan *pl = r->plan;
    const double *row = pl->table_values + (size_t)k * (size_t)pl->n_table;
    int j;
    for (j = 0; j < pl->n_table; j++) {
        int store = pl->table_store[j], slot = pl->table_slot[j];
        if (store == FASTLOOP_REAL) r->prog->real[slot] = row[j];
        else r->prog->integer[store][slot] = (int)row[j];
    }
}

/* FASTLOOP_NONFINITE (outcome names the store index) if the Real store holds a NaN or Inf. */
static int nonfinite(Run *r, double t)
{
    int i;
    if (!r->plan->check_nonfinite) return 0;
    for (i = 0; i < r->plan->store_size[FASTLOOP_REAL]; i++)
        if (!isfinite(r->prog->real[i])) {
            r->out->store_index = i;
            r->out->time = t;
            return FASTLOOP_NONFINITE;
        }
    return 0;
}

/* The operations of base step k from t to t_next. An instance's request to end the run (FASTLOOP_TERMINATED) does
 * not stop the step: FMI says its own step is not completed and only fmi2Terminate may follow for it, but the
 * step's remaining operations run as in any other (Gauss-Seidel: every later instance is pushed, reading the
 * terminating instance's final outputs, stepped and fetched; Jacobi: every later instance steps on the inputs of
 * t, then all are fetched), so the last row holds each other instance at the end of the step and the terminating
 * one as it stopped, never an instance's output of the step before (issue 25). The outcome names the first
 * instance that asked; the warnings of the whole step are counted. */
static int run_step(Run *r, long k, double t, double h, double t_next)
{
    const FastLoopPlan *pl = r->plan;
    int i, rc, ended = 0, instance = -1, status = 0;
    char function[sizeof r->out->function];
    double at = t;
    for (i = 0; i < pl->n_ops; i++) {
        const FastLoopOp *op = &pl->ops[i];
        if (op->every > 1 && k % op->every != op->phase) continue;
        switch (op->code) {
        case OP_PUSH:
            if (push(r, op->position, t)) return FASTLOOP_FMU_FAILED;
            break;
        case OP_STEP:
            rc = step(r, op->position, t, op->every > 1 ? h * (double)op->every : h);
            if (rc == FASTLOOP_FMU_FAILED) return rc;
            if (rc == FASTLOOP_TERMINATED && !ended) {
                ended = 1;
                instance = r->out->instance;
                status = r->out->status;
                at = r->out->time;
                memcpy(function, r->out->function, sizeof function);
            }
            break;
        default:
            if (fetch(r, op->position, t_next)) return FASTLOOP_FMU_FAILED;
        }
    }
    if (!ended) return FASTLOOP_OK;
    r->out->instance = instance;
    r->out->status = status;
    r->out->time = at;
    memcpy(r->out->function, function, sizeof function);
    return FASTLOOP_TERMINATED;
}

/* Every instance's state saved (what = "Get") or restored ("Set"), in stepping order; 1 if a call failed. */
static int states(Run *r, int save, double t)
{
    const FastLoopPlan *pl = r->plan;
    int oi;
    for (oi = 0; oi < pl->n_positions; oi++) {
        int inst = pl->order[oi], status;
        const FastLoopInstance *in = &pl->instances[inst];
        if (in->fmi_version == 3)
            status = save ? ((fmi3GetFMUStateTYPE *)in->get_state)(in->component, &r->prog->state[inst])
                          : ((fmi3SetFMUStateTYPE *)in->set_state)(in->component, r->prog->state[inst]);
        else
            status = save ? ((fmi2GetFMUstateTYPE *)in->get_state)(in->component, &r->prog->state[inst])
                          : ((fmi2SetFMUstateTYPE *)in->set_state)(in->component, r->prog->state[inst]);
        if (status > fmi2Warning) {
            failed(r, status, inst, t, "", -1);
            snprintf(r->out->function, sizeof r->out->function, "fmi%d%s", in->fmi_version,
                     in->fmi_version == 3 ? (save ? "GetFMUState" : "SetFMUState")
                                          : (save ? "GetFMUstate" : "SetFMUstate"));
            return 1;
        }
    }
    return 0;
}

static double slot_value(const Run *r, int j)
{
    int s = r->plan->loop_store[j], idx = r->plan->loop_index[j];
    return s == FASTLOOP_REAL ? r->prog->real[idx] : (double)r->prog->integer[s][idx];
}

static void copy_stores(const Run *r, int to_start)
{
    const Program *p = r->prog;
    int s;
    size_t n = (size_t)r->plan->store_size[FASTLOOP_REAL];
    if (to_start) memcpy(p->start_real, p->real, n * sizeof *p->real);
    else memcpy(p->real, p->start_real, n * sizeof *p->real);
    for (s = FASTLOOP_INTEGER; s <= FASTLOOP_BOOLEAN; s++) {
        n = (size_t)r->plan->store_size[s];
        if (to_start) memcpy(p->start_integer[s], p->integer[s], n * sizeof(int));
        else memcpy(p->integer[s], p->start_integer[s], n * sizeof(int));
    }
}

/* [experiment.iterate] around run_step, as step_python.Iteration: the step is taken again from the restored states
 * and stores, the loop slots set to their newest values, until no loop slot changes by more than the tolerance
 * relative to max(1, |value|) (a NaN counts as the largest change). */
static int iterated_step(Run *r, long k, double t, double t_next)
{
    const FastLoopPlan *pl = r->plan;
    int n, j, rc, where = 0;
    double worst = 0.0;
    if (states(r, 1, t)) return FASTLOOP_FMU_FAILED;
    copy_stores(r, 1);
    for (j = 0; j < pl->n_loop; j++) r->prog->used[j] = slot_value(r, j);
    for (n = 1; n <= pl->max_iterations; n++) {
        if (n > 1) {
            if (states(r, 0, t)) return FASTLOOP_FMU_FAILED;
            for (j = 0; j < pl->n_loop; j++) r->prog->newest[j] = slot_value(r, j);
            copy_stores(r, 0);
            for (j = 0; j < pl->n_loop; j++) {
                int s = pl->loop_store[j], idx = pl->loop_index[j];
                if (s == FASTLOOP_REAL) r->prog->real[idx] = r->prog->newest[j];
                else r->prog->integer[s][idx] = (int)r->prog->newest[j];
                r->prog->used[j] = r->prog->newest[j];
            }
        }
        rc = run_step(r, k, t, pl->step, t_next);
        if (rc != FASTLOOP_OK) return rc;
        worst = 0.0;
        for (j = 0; j < pl->n_loop; j++) {
            double now = slot_value(r, j), change = fabs(now - r->prog->used[j]) / fmax(1.0, fabs(now));
            if (!(change <= worst)) {
                worst = change;
                where = pl->loop_store[j];
            }
        }
        if (worst <= pl->iterate_tolerance) return FASTLOOP_OK;
    }
    r->out->time = t;
    r->out->change = worst;
    r->out->store_index = where;
    return FASTLOOP_NOT_CONVERGED;
}

/* [experiment.adaptive], as master/adaptive.py's AdaptiveStep (the same arithmetic, so both loops take the same
 * steps): the row interval [t_row, t_end] in steps h, each taken once and, from the restored states and stores,
 * twice with h / 2; the difference of the coupling values relative to max(1, |value|) is the step's error
 * estimate; a step within the tolerance (or at min_step) is kept, else rolled back and taken again smaller. */
#define ADAPTIVE_GROW 5.0
#define ADAPTIVE_SHRINK 0.2
#define ADAPTIVE_SAFETY 0.9

static int adaptive_row(Run *r, long k, double t_row, double t_end)
{
    const FastLoopPlan *pl = r->plan;
    Program *p = r->prog;
    double t = t_row;
    int j, rc;
    while (t < t_end) {
        double left = t_end - t, h, end, mid, err = 0.0, factor;
        int last;
        h = left >= 2 * p->h ? p->h : left <= p->h ? left : 0.5 * left; /* no sliver before the row */
        last = t + h >= t_end - 1e-9 * pl->step;
        end = last ? t_end : t + h;
        h = end - t;
        if (states(r, 1, t)) return FASTLOOP_FMU_FAILED;
        copy_stores(r, 1);
        if ((rc = run_step(r, k, t, h, end)) != FASTLOOP_OK) return rc;
        for (j = 0; j < pl->n_coupling; j++) p->one[j] = p->real[pl->coupling_index[j]];
        if (states(r, 0, t)) return FASTLOOP_FMU_FAILED;
        copy_stores(r, 0);
        mid = t + 0.5 * h;
        if ((rc = run_step(r, k, t, mid - t, mid)) != FASTLOOP_OK) return rc;
        if ((rc = run_step(r, k, mid, end - mid, end)) != FASTLOOP_OK) return rc;
        r->out->do_steps += 3L * pl->n_instances;
        for (j = 0; j < pl->n_coupling; j++) { /* the largest; a NaN is kept, as numpy's max keeps it */
            double two = p->real[pl->coupling_index[j]], d = fabs(two - p->one[j]) / fmax(1.0, fabs(two));
            if (!isnan(err) && !(d <= err)) err = d;
        }
        factor = err > 0 ? ADAPTIVE_SAFETY * pow(pl->adaptive_tolerance / err, 0.5) : ADAPTIVE_GROW;
        if (err <= pl->adaptive_tolerance || h <= pl->adaptive_min_step * (1 + 1e-9) || !isfinite(err)) {
            double grown = factor < ADAPTIVE_SHRINK ? ADAPTIVE_SHRINK : factor;
            r->out->accepted++;
            r->out->error_squares += err * err;
            r->out->error_bound += err;
            if (h < r->out->smallest_step) r->out->smallest_step = h;
            if (h > r->out->largest_step) r->out->largest_step = h;
            t = end;
            if (!last || h >= p->h) {
                double next = h * (ADAPTIVE_GROW < grown ? ADAPTIVE_GROW : grown);
                next = pl->adaptive_min_step > next ? pl->adaptive_min_step : next;
                p->h = pl->adaptive_max_step < next ? pl->adaptive_max_step : next;
            }
        } else {
            double shrunk = h * (ADAPTIVE_SHRINK > (factor < 1.0 ? factor : 1.0) ? ADAPTIVE_SHRINK
                                                                                : (factor < 1.0 ? factor : 1.0));
            r->out->rejected++;
            if (states(r, 0, t)) return FASTLOOP_FMU_FAILED;
            copy_stores(r, 0);
            p->h = pl->adaptive_min_step > shrunk ? pl->adaptive_min_step : shrunk;
        }
    }
    return FASTLOOP_OK;
}

static void free_states(Run *r)
{
    const FastLoopPlan *pl = r->plan;
    int i;
    if (!r->prog->state) return;
    for (i = 0; i < pl->n_instances; i++) {
        const FastLoopInstance *in = &pl->instances[i];
        if (!r->prog->state[i]) continue;
        if (in->fmi_version == 3) ((fmi3FreeFMUStateTYPE *)in->free_state)(in->component, &r->prog->state[i]);
        else ((fmi2FreeFMUstateTYPE *)in->free_state)(in->component, &r->prog->state[i]);
    }
}

static int run_loop(Run *r, double *record)
{
    const FastLoopPlan *pl = r->plan;
    long k;
    int oi, rc;
    size_t width = (size_t)pl->n_record;
    double wall0 = pl->real_time > 0.0 ? wall_now() : 0.0;
    for (oi = 0; oi < pl->n_positions; oi++)
        if (fetch(r, oi, pl->start_time)) return FASTLOOP_FMU_FAILED;
    record_row(r, record);
    if (string_hook(r, 2, 0, 0, pl->start_time)) return FASTLOOP_FMU_FAILED;
    if (nonfinite(r, pl->start_time)) return FASTLOOP_NONFINITE;
    for (k = 0; k < pl->n_steps; k++) {
        double t = pl->start_time + (double)k * pl->step, t_next = pl->start_time + (double)(k + 1) * pl->step;
        if (pl->n_table) feed_tables(r, k);
        rc = pl->adaptive ? adaptive_row(r, k, t, t_next)
             : pl->max_iterations > 0 && pl->n_loop > 0 ? iterated_step(r, k, t, t_next)
                                                         : run_step(r, k, t, pl->step, t_next);
        if (rc == FASTLOOP_FMU_FAILED || rc == FASTLOOP_NOT_CONVERGED) return rc;
        r->out->steps_done = k + 1;
        record_row(r, record + (size_t)(k + 1) * width);
        if (string_hook(r, 2, 0, k + 1, t_next)) return FASTLOOP_FMU_FAILED;
        if (rc == FASTLOOP_TERMINATED) return rc;
        if (nonfinite(r, t_next)) return FASTLOOP_NONFINITE;
        if (pl->real_time > 0.0) {
            pace(r, wall0, t_next);
            r->out->wall = wall_now() - wall0;
        }
        if (pl->stop && *pl->stop) return FASTLOOP_INTERRUPTED;
    }
    return FASTLOOP_OK;
}

int fastloop_run(const FastLoopPlan *plan, double *record, FastLoopOutcome *outcome, char *errbuf, size_t errlen)
{
    Program prog;
    Run run;
    int rc;
    if (errbuf && errlen) errbuf[0] = '\0';
    if (!plan || !outcome || (!record && plan->n_record > 0))
        return bad_plan(errbuf, errlen, "NULL plan, outcome or record buffer", 0);
    memset(outcome, 0, sizeof *outcome);
    outcome->instance = -1;
    outcome->smallest_step = HUGE_VAL;
    rc = check_plan(plan, errbuf, errlen);
    if (rc != FASTLOOP_OK) return rc;
    memset(&prog, 0, sizeof prog);
    rc = alloc_program(plan, &prog);
    if (rc == FASTLOOP_OK) {
        run.plan = plan;
        run.prog = &prog;
        run.out = outcome;
        rc = run_loop(&run, record);
        free_states(&run);
    } else if (errbuf && errlen) {
        snprintf(errbuf, errlen, "fastloop: out of memory for the stores");
    }
    free_program(&prog);
    return rc;
}

int fastloop_abi_version(void) { return FASTLOOP_ABI_VERSION; }
size_t fastloop_sizeof_plan(void) { return sizeof(FastLoopPlan); }
size_t fastloop_sizeof_outcome(void) { return sizeof(FastLoopOutcome); }
