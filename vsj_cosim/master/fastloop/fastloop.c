/* Compiled co-simulation stepping loop; the call sequence is specified in fastloop.h.
 * The plan is first compiled into batches (one fmi2Get/Set call each) over a value store, so that
 * the loop itself is nothing but the FMU calls and a few copies. No globals: all state lives in
 * the Program and the Run. */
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

static const char *const KIND_NAMES2[3] = {"Real", "Integer", "Boolean"};
static const char *const KIND_NAMES3[NK] = {"Float64", "Int32",  "Boolean", "Float32", "Int8",  "UInt8",
                                            "Int16",   "UInt16", "UInt32",  "Int64",   "UInt64"};
static const int KIND_STORE[NK] = {FASTLOOP_REAL,    FASTLOOP_INTEGER, FASTLOOP_BOOLEAN, FASTLOOP_REAL,
                                   FASTLOOP_INTEGER, FASTLOOP_INTEGER, FASTLOOP_INTEGER, FASTLOOP_INTEGER,
                                   FASTLOOP_INTEGER, FASTLOOP_INTEGER, FASTLOOP_INTEGER};

/* One get call (fetch: into store[KIND_STORE[kind]] + offset) or set call (push: gathered from
 * store[...][src[j]]) of one kind. */
typedef struct {
    int inst;
    int kind;
    int n;
    int offset;
    fmi2ValueReference *vr;
    int *src;
    double *real; /* push buffers; fmi2Integer and fmi2Boolean are both int */
    int *integer;
    unsigned char *native; /* FMI 3.0 kinds other than Float64: n values of the native type */
} Batch;

typedef struct {
    double *real;
    int *integer[3]; /* [FASTLOOP_INTEGER], [FASTLOOP_BOOLEAN]; [0] unused */
    int size[3];
    Batch *fetch; /* per order position, NK slots (one per kind; n == 0 when unused) */
    Batch *push;  /* per order position, NK slots */
    int *column_type;
    int *column_index;
    int *table_slot; /* per input-table column: its index in the store of its kind */
} Program;

static void free_batch(Batch *b)
{
    free(b->vr);
    free(b->src);
    free(b->real);
    free(b->integer);
    free(b->native);
}

static void free_program(Program *p, int n_slots)
{
    int i;
    for (i = 0; i < n_slots; i++) {
        if (p->fetch) free_batch(&p->fetch[i]);
        if (p->push) free_batch(&p->push[i]);
    }
    free(p->fetch);
    free(p->push);
    free(p->real);
    free(p->integer[1]);
    free(p->integer[2]);
    free(p->column_type);
    free(p->column_index);
    free(p->table_slot);
}

static int bad_plan(char *errbuf, size_t errlen, const char *msg, int index)
{
    if (errbuf && errlen) snprintf(errbuf, errlen, "fastloop: %s (entry %d)", msg, index);
    return FASTLOOP_BAD_PLAN;
}

static int check_plan(const FastLoopPlan *pl, char *errbuf, size_t errlen)
{
    int i, *seen;
    if (pl->n_instances <= 0 || !pl->instances) return bad_plan(errbuf, errlen, "no instances", 0);
    if (pl->n_order != pl->n_instances || !pl->order)
        return bad_plan(errbuf, errlen, "the order must list every instance once", pl->n_order);
    if (pl->algorithm != FASTLOOP_GAUSS_SEIDEL && pl->algorithm != FASTLOOP_JACOBI)
        return bad_plan(errbuf, errlen, "algorithm must be 0 (Gauss-Seidel) or 1 (Jacobi)", pl->algorithm);
    if (!(pl->step > 0.0) || pl->n_steps < 0) return bad_plan(errbuf, errlen, "step must be > 0, n_steps >= 0", 0);
    if ((pl->n_connections > 0 && !pl->connections) || (pl->n_record > 0 && !pl->record) || pl->n_connections < 0 ||
        pl->n_record < 0)
        return bad_plan(errbuf, errlen, "NULL table with a nonzero count", 0);
    if (pl->n_table < 0 || (pl->n_table > 0 && (!pl->table || !pl->table_values)))
        return bad_plan(errbuf, errlen, "NULL input table with a nonzero count", 0);
    seen = (int *)calloc((size_t)pl->n_instances, sizeof *seen);
    if (!seen) return FASTLOOP_NO_MEMORY;
    for (i = 0; i < pl->n_order; i++) {
        int k = pl->order[i];
        if (k < 0 || k >= pl->n_instances || seen[k]++) {
            free(seen);
            return bad_plan(errbuf, errlen, "order has an unknown or repeated instance", i);
        }
    }
    free(seen);
    for (i = 0; i < pl->n_instances; i++) {
        const FastLoopInstance *in = &pl->instances[i];
        if (!in->component || !in->do_step)
            return bad_plan(errbuf, errlen, "instance with a NULL component or function", i);
        if (in->fmi_version < 1 || in->fmi_version > 3)
            return bad_plan(errbuf, errlen, "instance with an FMI version other than 1, 2 or 3", i);
    }
    for (i = 0; i < pl->n_connections; i++) {
        const FastLoopConnection *c = &pl->connections[i];
        if (c->src < 0 || c->src >= pl->n_instances || c->dst < 0 || c->dst >= pl->n_instances || c->src_kind < 0 ||
            c->src_kind >= NK || c->dst_kind < 0 || c->dst_kind >= NK || KIND_STORE[c->src_kind] != KIND_STORE[c->dst_kind])
            return bad_plan(errbuf, errlen, "connection with an unknown instance or type", i);
        if (!pl->instances[c->src].get[c->src_kind] || !pl->instances[c->dst].set[c->dst_kind])
            return bad_plan(errbuf, errlen, "instance with a NULL component or function", i);
    }
    for (i = 0; i < pl->n_record; i++) {
        const FastLoopVariable *r = &pl->record[i];
        if (r->instance < 0 || r->instance >= pl->n_instances || r->kind < 0 || r->kind >= NK)
            return bad_plan(errbuf, errlen, "record entry with an unknown instance or type", i);
        if (!pl->instances[r->instance].get[r->kind])
            return bad_plan(errbuf, errlen, "instance with a NULL component or function", i);
    }
    for (i = 0; i < pl->n_table; i++) {
        const FastLoopVariable *r = &pl->table[i];
        if (r->instance < 0 || r->instance >= pl->n_instances || r->kind < 0 || r->kind >= NK ||
            !pl->instances[r->instance].set[r->kind])
            return bad_plan(errbuf, errlen, "input-table entry with an unknown instance, type or function", i);
    }
    for (i = 0; i < pl->n_instances; i++) /* FMI 1.0 and 2.0 have the first three kinds only */
        if (pl->instances[i].fmi_version < 3) {
            int k;
            for (k = KIND_FLOAT32; k < NK; k++)
                if (pl->instances[i].get[k] || pl->instances[i].set[k])
                    return bad_plan(errbuf, errlen, "an FMI 2.0 instance with an FMI 3.0 kind", i);
        }
    return FASTLOOP_OK;
}

static int alloc_batch(Batch *b, int inst, int kind, int capacity, int with_buffers, int native)
{
    size_t cap = (size_t)(capacity > 0 ? capacity : 1);
    b->inst = inst;
    b->kind = kind;
    b->vr = (fmi2ValueReference *)calloc(cap, sizeof *b->vr);
    b->src = (int *)calloc(cap, sizeof *b->src);
    if (!b->vr || !b->src) return FASTLOOP_NO_MEMORY;
    if (with_buffers) {
        if (KIND_STORE[kind] == FASTLOOP_REAL) b->real = (double *)calloc(cap, sizeof *b->real);
        else b->integer = (int *)calloc(cap, sizeof *b->integer);
        if (KIND_STORE[kind] == FASTLOOP_REAL ? !b->real : !b->integer) return FASTLOOP_NO_MEMORY;
    }
    if (native) { /* 8 bytes per value holds every FMI 3.0 scalar kind */
        b->native = (unsigned char *)calloc(cap, 8);
        if (!b->native) return FASTLOOP_NO_MEMORY;
    }
    return FASTLOOP_OK;
}

/* (fetch batch slot, value reference) -> the value's position in that batch: an open-addressing table, so that
 * compile_plan is linear in connections + record entries (issue 25: a scan of the batch per value, and of every
 * connection and record entry per instance and kind, made 1e5 recorded outputs or 3000 instances take minutes). */
typedef struct {
    uint64_t *key; /* ((uint64_t)slot + 1) << 32 | vr; 0: empty */
    int *pos;
    size_t mask;
} VrIndex;

static int vr_index_init(VrIndex *t, size_t n)
{
    size_t cap = 16;
    while (cap < 2 * n + 16) cap <<= 1;
    t->key = (uint64_t *)calloc(cap, sizeof *t->key);
    t->pos = (int *)calloc(cap, sizeof *t->pos);
    t->mask = cap - 1;
    return t->key && t->pos ? FASTLOOP_OK : FASTLOOP_NO_MEMORY;
}

static void vr_index_free(VrIndex *t)
{
    free(t->key);
    free(t->pos);
}

/* The table entry of key: where it is, or the empty entry where it belongs (the table is never full). */
static size_t vr_entry(const VrIndex *t, uint64_t key)
{
    size_t i = (size_t)((key * UINT64_C(0x9E3779B97F4A7C15)) >> 32) & t->mask;
    while (t->key[i] != 0 && t->key[i] != key) i = (i + 1) & t->mask;
    return i;
}

static uint64_t vr_key(int slot, fmi2ValueReference vr) { return ((uint64_t)slot + 1) << 32 | (uint64_t)vr; }

/* vr into fetch batch `slot` unless it is there already (the first occurrence keeps its place). */
static void add_fetch(Program *p, VrIndex *t, int slot, fmi2ValueReference vr)
{
    Batch *b = &p->fetch[slot];
    uint64_t key = vr_key(slot, vr);
    size_t e = vr_entry(t, key);
    if (t->key[e] == key) return;
    t->key[e] = key;
    t->pos[e] = b->n;
    b->vr[b->n++] = vr;
}

/* Store index of (fetch batch slot, vr); -1 if it is not fetched. */
static int store_index(const Program *p, const VrIndex *t, int slot, fmi2ValueReference vr)
{
    uint64_t key = vr_key(slot, vr);
    size_t e = vr_entry(t, key);
    return t->key[e] == key ? p->fetch[slot].offset + t->pos[e] : -1;
}

static int compile_plan(const FastLoopPlan *pl, Program *p)
{
    int n = pl->n_order, oi, kind, i, *position, *fetch_cap, *push_cap, rc = FASTLOOP_OK;
    VrIndex index;
    p->fetch = (Batch *)calloc((size_t)(NK * n), sizeof *p->fetch);
    p->push = (Batch *)calloc((size_t)(NK * n), sizeof *p->push);
    p->column_type = (int *)calloc((size_t)(pl->n_record + 1), sizeof *p->column_type);
    p->column_index = (int *)calloc((size_t)(pl->n_record + 1), sizeof *p->column_index);
    p->table_slot = (int *)calloc((size_t)(pl->n_table + 1), sizeof *p->table_slot);
    position = (int *)calloc((size_t)pl->n_instances, sizeof *position);
    fetch_cap = (int *)calloc((size_t)(NK * n), sizeof *fetch_cap);
    push_cap = (int *)calloc((size_t)(NK * n), sizeof *push_cap);
    if (vr_index_init(&index, (size_t)pl->n_connections + (size_t)pl->n_record) != FASTLOOP_OK || !p->fetch ||
        !p->push || !p->column_type || !p->column_index || !p->table_slot || !position || !fetch_cap || !push_cap) {
        rc = FASTLOOP_NO_MEMORY;
        goto done;
    }
    for (oi = 0; oi < n; oi++) position[pl->order[oi]] = oi;
    /* Each batch sized for what goes into it (not for every connection and record entry: n x NK x that). */
    for (i = 0; i < pl->n_connections; i++) {
        const FastLoopConnection *c = &pl->connections[i];
        fetch_cap[NK * position[c->src] + c->src_kind]++;
        push_cap[NK * position[c->dst] + c->dst_kind]++;
    }
    for (i = 0; i < pl->n_record; i++) fetch_cap[NK * position[pl->record[i].instance] + pl->record[i].kind]++;
    for (i = 0; i < pl->n_table; i++) push_cap[NK * position[pl->table[i].instance] + pl->table[i].kind]++;
    for (oi = 0; oi < n; oi++) {
        int inst = pl->order[oi];
        int version = pl->instances[inst].fmi_version;
        for (kind = 0; kind < NK; kind++) {
            int native = (version == 3 && kind != KIND_REAL) || (version == 1 && kind == KIND_BOOLEAN);
            if (alloc_batch(&p->fetch[NK * oi + kind], inst, kind, fetch_cap[NK * oi + kind] + 1, 0, native) ||
                alloc_batch(&p->push[NK * oi + kind], inst, kind, push_cap[NK * oi + kind] + 1, 1, native)) {
                rc = FASTLOOP_NO_MEMORY;
                goto done;
            }
        }
    }
    /* Per batch: the connections' sources, then the recorded values, each as listed (as before). */
    for (i = 0; i < pl->n_connections; i++) {
        const FastLoopConnection *c = &pl->connections[i];
        add_fetch(p, &index, NK * position[c->src] + c->src_kind, c->src_vr);
    }
    for (i = 0; i < pl->n_record; i++) {
        const FastLoopVariable *r = &pl->record[i];
        add_fetch(p, &index, NK * position[r->instance] + r->kind, r->vr);
    }
    for (oi = 0; oi < n; oi++)
        for (kind = 0; kind < NK; kind++) {
            Batch *f = &p->fetch[NK * oi + kind];
            f->offset = p->size[KIND_STORE[kind]];
            p->size[KIND_STORE[kind]] += f->n;
        }
    for (i = 0; i < pl->n_connections; i++) {
        const FastLoopConnection *c = &pl->connections[i];
        Batch *b = &p->push[NK * position[c->dst] + c->dst_kind];
        b->vr[b->n] = c->dst_vr;
        b->src[b->n++] = store_index(p, &index, NK * position[c->src] + c->src_kind, c->src_vr);
    }
    for (i = 0; i < pl->n_table; i++) {
        const FastLoopVariable *r = &pl->table[i];
        int store = KIND_STORE[r->kind];
        Batch *b = &p->push[NK * position[r->instance] + r->kind];
        p->table_slot[i] = p->size[store]++;
        b->vr[b->n] = r->vr;
        b->src[b->n++] = p->table_slot[i];
    }
    for (i = 0; i < pl->n_record; i++) {
        const FastLoopVariable *r = &pl->record[i];
        p->column_type[i] = KIND_STORE[r->kind];
        p->column_index[i] = store_index(p, &index, NK * position[r->instance] + r->kind, r->vr);
    }
    p->real = (double *)calloc((size_t)(p->size[0] + 1), sizeof *p->real);
    p->integer[1] = (int *)calloc((size_t)(p->size[1] + 1), sizeof(int));
    p->integer[2] = (int *)calloc((size_t)(p->size[2] + 1), sizeof(int));
    if (!p->real || !p->integer[1] || !p->integer[2]) rc = FASTLOOP_NO_MEMORY;
done:
    vr_index_free(&index);
    free(position);
    free(fetch_cap);
    free(push_cap);
    return rc;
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
static int from_native(const Batch *b, const unsigned char *nat, double *real, int *integer)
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

static void to_native(const Batch *b, const double *real, const int *integer, unsigned char *nat)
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

static int get_batch(const FastLoopInstance *in, const Batch *b, double *real, int *integer)
{
    if (in->fmi_version == 1) { /* fmi1Real and fmi1Integer are the store's types; fmi1Boolean is a char */
        int j, s;
        if (b->kind == KIND_REAL) return ((fmi1GetRealTYPE *)in->get[0])(in->component, b->vr, (size_t)b->n, real);
        if (b->kind == KIND_INTEGER)
            return ((fmi1GetIntegerTYPE *)in->get[1])(in->component, b->vr, (size_t)b->n, integer);
        s = ((fmi1GetBooleanTYPE *)in->get[2])(in->component, b->vr, (size_t)b->n, (fmi1Boolean *)b->native);
        for (j = 0; j < b->n; j++) integer[j] = ((const fmi1Boolean *)b->native)[j] ? 1 : 0;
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
        int s = ((GetAny3 *)in->get[b->kind])(in->component, b->vr, (size_t)b->n, b->native, (size_t)b->n);
        int c = from_native(b, b->native, real, integer);
        return s > c ? s : c;
    }
}

static int set_batch(const FastLoopInstance *in, Batch *b)
{
    if (in->fmi_version == 1) {
        int j;
        if (b->kind == KIND_REAL) return ((fmi1SetRealTYPE *)in->set[0])(in->component, b->vr, (size_t)b->n, b->real);
        if (b->kind == KIND_INTEGER)
            return ((fmi1SetIntegerTYPE *)in->set[1])(in->component, b->vr, (size_t)b->n, b->integer);
        for (j = 0; j < b->n; j++) ((fmi1Boolean *)b->native)[j] = b->integer[j] ? fmi1True : fmi1False;
        return ((fmi1SetBooleanTYPE *)in->set[2])(in->component, b->vr, (size_t)b->n, (const fmi1Boolean *)b->native);
    }
    if (in->fmi_version == 2) {
        if (b->kind == KIND_REAL) return ((fmi2SetRealTYPE *)in->set[0])(in->component, b->vr, (size_t)b->n, b->real);
        if (b->kind == KIND_INTEGER)
            return ((fmi2SetIntegerTYPE *)in->set[1])(in->component, b->vr, (size_t)b->n, b->integer);
        return ((fmi2SetBooleanTYPE *)in->set[2])(in->component, b->vr, (size_t)b->n, b->integer);
    }
    if (b->kind == KIND_REAL)
        return ((fmi3SetFloat64TYPE *)in->set[0])(in->component, b->vr, (size_t)b->n, b->real, (size_t)b->n);
    to_native(b, b->real, b->integer, b->native);
    return ((SetAny3 *)in->set[b->kind])(in->component, b->vr, (size_t)b->n, b->native, (size_t)b->n);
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
    int kind;
    for (kind = 0; kind < NK; kind++) {
        const Batch *b = &r->prog->fetch[NK * oi + kind];
        int store = KIND_STORE[kind];
        if (b->n == 0) continue;
        if (failed(r, get_batch(&r->plan->instances[b->inst], b, r->prog->real + b->offset,
                                store == FASTLOOP_REAL ? NULL : r->prog->integer[store] + b->offset),
                   b->inst, t, "Get", kind))
            return 1;
    }
    return string_hook(r, 1, oi, 0, t);
}

static int push(Run *r, int oi, double t)
{
    int kind, j;
    for (kind = 0; kind < NK; kind++) {
        Batch *b = &r->prog->push[NK * oi + kind];
        int store = KIND_STORE[kind];
        if (b->n == 0) continue;
        if (store == FASTLOOP_REAL) {
            for (j = 0; j < b->n; j++) b->real[j] = r->prog->real[b->src[j]];
        } else {
            const int *values = r->prog->integer[store];
            for (j = 0; j < b->n; j++) b->integer[j] = values[b->src[j]];
        }
        if (failed(r, set_batch(&r->plan->instances[b->inst], b), b->inst, t, "Set", kind)) return 1;
    }
    return string_hook(r, 0, oi, 0, t);
}

/* 0: stepped; FASTLOOP_FMU_FAILED; FASTLOOP_TERMINATED: the FMU asked to end the run (outcome names it). */
static int step(Run *r, int oi, double t)
{
    int inst = r->plan->order[oi], status, terminate = 0;
    const FastLoopInstance *in = &r->plan->instances[inst];
    if (in->fmi_version == 1) {
        status = ((fmi1DoStepTYPE *)in->do_step)(in->component, t, r->plan->step, fmi1True);
    } else if (in->fmi_version == 2) {
        status = ((fmi2DoStepTYPE *)in->do_step)(in->component, t, r->plan->step, fmi2True);
        if (status == fmi2Discard && in->get_boolean_status) {
            fmi2Boolean value = fmi2False;
            terminate = ((fmi2GetBooleanStatusTYPE *)in->get_boolean_status)(in->component, fmi2Terminated, &value) ==
                            fmi2OK && value;
        }
    } else {
        fmi3Boolean event = fmi3False, stop = fmi3False, early = fmi3False;
        fmi3Float64 last = t;
        status = ((fmi3DoStepTYPE *)in->do_step)(in->component, t, r->plan->step, fmi3True, &event, &stop, &early, &last);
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
        int type = p->column_type[i], idx = p->column_index[i];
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
        int store = KIND_STORE[pl->table[j].kind], slot = r->prog->table_slot[j];
        if (store == FASTLOOP_REAL) r->prog->real[slot] = row[j];
        else r->prog->integer[store][slot] = (int)row[j];
    }
}

/* FASTLOOP_NONFINITE (outcome names the store index) if the Real store holds a NaN or Inf. */
static int nonfinite(Run *r, double t)
{
    int i;
    if (!r->plan->check_nonfinite) return 0;
    for (i = 0; i < r->prog->size[FASTLOOP_REAL]; i++)
        if (!isfinite(r->prog->real[i])) {
            r->out->store_index = i;
            r->out->time = t;
            return FASTLOOP_NONFINITE;
        }
    return 0;
}

/* The rest of the communication step [t, t_next] after the instance at order position oi asked to end the run
 * (rc FASTLOOP_TERMINATED). FMI: its own step is not completed and only fmi2Terminate may follow for it, but the
 * other instances take the step as in any other: Gauss-Seidel, every later instance is pushed (reading the
 * terminating instance's final outputs), stepped and fetched; Jacobi, every later instance is stepped on the
 * inputs of t and then every instance fetched. So the last row holds each other instance at the end of the step
 * and the terminating one as it stopped, never an instance's output of the step before (issue 25). A later
 * instance that asks to end the run too is fetched like the first; outcome keeps naming the first. */
static int end_step(Run *r, int rc, int oi, long k, double t, double t_next, double *record, size_t width)
{
    int n = r->plan->n_order, j;
    FastLoopOutcome keep;
    if (rc != FASTLOOP_TERMINATED) return rc;
    keep = *r->out;
    if (r->plan->algorithm == FASTLOOP_GAUSS_SEIDEL) {
        if (fetch(r, oi, t_next)) return FASTLOOP_FMU_FAILED;
        for (j = oi + 1; j < n; j++) {
            if (push(r, j, t)) return FASTLOOP_FMU_FAILED;
            if (step(r, j, t) == FASTLOOP_FMU_FAILED) return FASTLOOP_FMU_FAILED;
            if (fetch(r, j, t_next)) return FASTLOOP_FMU_FAILED;
        }
    } else {
        for (j = oi + 1; j < n; j++)
            if (step(r, j, t) == FASTLOOP_FMU_FAILED) return FASTLOOP_FMU_FAILED;
        for (j = 0; j < n; j++)
            if (fetch(r, j, t_next)) return FASTLOOP_FMU_FAILED;
    }
    *r->out = keep;
    r->out->steps_done = k + 1;
    record_row(r, record + (size_t)(k + 1) * width);
    if (string_hook(r, 2, 0, k + 1, t_next)) return FASTLOOP_FMU_FAILED;
    return rc;
}

static int run_loop(Run *r, double *record)
{
    const FastLoopPlan *pl = r->plan;
    long k;
    int oi, n = pl->n_order, rc;
    size_t width = (size_t)pl->n_record;
    double wall0 = pl->real_time > 0.0 ? wall_now() : 0.0;
    for (oi = 0; oi < n; oi++)
        if (fetch(r, oi, pl->start_time)) return FASTLOOP_FMU_FAILED;
    record_row(r, record);
    if (string_hook(r, 2, 0, 0, pl->start_time)) return FASTLOOP_FMU_FAILED;
    if (nonfinite(r, pl->start_time)) return FASTLOOP_NONFINITE;
    for (k = 0; k < pl->n_steps; k++) {
        double t = pl->start_time + (double)k * pl->step, t_next = pl->start_time + (double)(k + 1) * pl->step;
        if (pl->n_table) feed_tables(r, k);
        if (pl->algorithm == FASTLOOP_GAUSS_SEIDEL) {
            for (oi = 0; oi < n; oi++) {
                if (push(r, oi, t)) return FASTLOOP_FMU_FAILED;
                if ((rc = step(r, oi, t)) != 0) return end_step(r, rc, oi, k, t, t_next, record, width);
                if (fetch(r, oi, t_next)) return FASTLOOP_FMU_FAILED;
            }
        } else {
            for (oi = 0; oi < n; oi++)
                if (push(r, oi, t)) return FASTLOOP_FMU_FAILED;
            for (oi = 0; oi < n; oi++)
                if ((rc = step(r, oi, t)) != 0) return end_step(r, rc, oi, k, t, t_next, record, width);
            for (oi = 0; oi < n; oi++)
                if (fetch(r, oi, t_next)) return FASTLOOP_FMU_FAILED;
        }
        r->out->steps_done = k + 1;
        record_row(r, record + (size_t)(k + 1) * width);
        if (string_hook(r, 2, 0, k + 1, t_next)) return FASTLOOP_FMU_FAILED;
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
    rc = check_plan(plan, errbuf, errlen);
    if (rc != FASTLOOP_OK) return rc;
    memset(&prog, 0, sizeof prog);
    rc = compile_plan(plan, &prog);
    if (rc == FASTLOOP_OK) {
        run.plan = plan;
        run.prog = &prog;
        run.out = outcome;
        rc = run_loop(&run, record);
    } else if (errbuf && errlen) {
        snprintf(errbuf, errlen, "fastloop: out of memory compiling the plan");
    }
    free_program(&prog, NK * plan->n_order);
    return rc;
}

int fastloop_abi_version(void) { return FASTLOOP_ABI_VERSION; }
size_t fastloop_sizeof_plan(void) { return sizeof(FastLoopPlan); }
size_t fastloop_sizeof_outcome(void) { return sizeof(FastLoopOutcome); }
