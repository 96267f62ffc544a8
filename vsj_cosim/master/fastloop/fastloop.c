/* Compiled co-simulation stepping loop; the call sequence is specified in fastloop.h.
 * The plan is first compiled into batches (one fmi2Get/Set call each) over a value store, so that
 * the loop itself is nothing but the FMU calls and a few copies. No globals: all state lives in
 * the Program and the Run. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fastloop.h"

static const char *const TYPE_NAMES[3] = {"Real", "Integer", "Boolean"};

/* One fmi2Get<T> (fetch: into store[type] + offset) or fmi2Set<T> (push: gathered from store[type][src[j]]). */
typedef struct {
    int inst;
    int type;
    int n;
    int offset;
    fmi2ValueReference *vr;
    int *src;
    double *real; /* push buffers; fmi2Integer and fmi2Boolean are both int */
    int *integer;
} Batch;

typedef struct {
    double *real;
    int *integer[3]; /* [FASTLOOP_INTEGER], [FASTLOOP_BOOLEAN]; [0] unused */
    int size[3];
    Batch *fetch; /* per order position, 3 slots (one per type; n == 0 when unused) */
    Batch *push;  /* per order position, 3 slots */
    int *column_type;
    int *column_index;
} Program;

static void free_batch(Batch *b)
{
    free(b->vr);
    free(b->src);
    free(b->real);
    free(b->integer);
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
        if (!in->component || !in->do_step || !in->get_real || !in->set_real || !in->get_integer ||
            !in->set_integer || !in->get_boolean || !in->set_boolean)
            return bad_plan(errbuf, errlen, "instance with a NULL component or function", i);
    }
    for (i = 0; i < pl->n_connections; i++) {
        const FastLoopConnection *c = &pl->connections[i];
        if (c->src < 0 || c->src >= pl->n_instances || c->dst < 0 || c->dst >= pl->n_instances || c->type < 0 ||
            c->type > 2)
            return bad_plan(errbuf, errlen, "connection with an unknown instance or type", i);
    }
    for (i = 0; i < pl->n_record; i++) {
        const FastLoopVariable *r = &pl->record[i];
        if (r->instance < 0 || r->instance >= pl->n_instances || r->type < 0 || r->type > 2)
            return bad_plan(errbuf, errlen, "record entry with an unknown instance or type", i);
    }
    return FASTLOOP_OK;
}

static int alloc_batch(Batch *b, int inst, int type, int capacity, int with_buffers)
{
    size_t cap = (size_t)(capacity > 0 ? capacity : 1);
    b->inst = inst;
    b->type = type;
    b->vr = (fmi2ValueReference *)calloc(cap, sizeof *b->vr);
    b->src = (int *)calloc(cap, sizeof *b->src);
    if (!b->vr || !b->src) return FASTLOOP_NO_MEMORY;
    if (with_buffers) {
        if (type == FASTLOOP_REAL) b->real = (double *)calloc(cap, sizeof *b->real);
        else b->integer = (int *)calloc(cap, sizeof *b->integer);
        if (type == FASTLOOP_REAL ? !b->real : !b->integer) return FASTLOOP_NO_MEMORY;
    }
    return FASTLOOP_OK;
}

static void add_fetch(Batch *b, fmi2ValueReference vr)
{
    int j;
    for (j = 0; j < b->n; j++)
        if (b->vr[j] == vr) return;
    b->vr[b->n++] = vr;
}

/* Store index of (instance at order position oi, type, vr); -1 if it is not fetched. */
static int store_index(const Program *p, int oi, int type, fmi2ValueReference vr)
{
    const Batch *b = &p->fetch[3 * oi + type];
    int j;
    for (j = 0; j < b->n; j++)
        if (b->vr[j] == vr) return b->offset + j;
    return -1;
}

static int compile_plan(const FastLoopPlan *pl, Program *p)
{
    int n = pl->n_order, oi, type, i, *position;
    int capacity = pl->n_connections + pl->n_record;
    p->fetch = (Batch *)calloc((size_t)(3 * n), sizeof *p->fetch);
    p->push = (Batch *)calloc((size_t)(3 * n), sizeof *p->push);
    p->column_type = (int *)calloc((size_t)(pl->n_record + 1), sizeof *p->column_type);
    p->column_index = (int *)calloc((size_t)(pl->n_record + 1), sizeof *p->column_index);
    position = (int *)calloc((size_t)pl->n_instances, sizeof *position);
    if (!p->fetch || !p->push || !p->column_type || !p->column_index || !position) {
        free(position);
        return FASTLOOP_NO_MEMORY;
    }
    for (oi = 0; oi < n; oi++) position[pl->order[oi]] = oi;
    for (oi = 0; oi < n; oi++) {
        int inst = pl->order[oi];
        for (type = 0; type < 3; type++) {
            Batch *f = &p->fetch[3 * oi + type];
            if (alloc_batch(f, inst, type, capacity, 0) || alloc_batch(&p->push[3 * oi + type], inst, type, capacity, 1)) {
                free(position);
                return FASTLOOP_NO_MEMORY;
            }
            for (i = 0; i < pl->n_connections; i++)
                if (pl->connections[i].src == inst && pl->connections[i].type == type)
                    add_fetch(f, pl->connections[i].src_vr);
            for (i = 0; i < pl->n_record; i++)
                if (pl->record[i].instance == inst && pl->record[i].type == type) add_fetch(f, pl->record[i].vr);
            f->offset = p->size[type];
            p->size[type] += f->n;
        }
    }
    for (i = 0; i < pl->n_connections; i++) {
        const FastLoopConnection *c = &pl->connections[i];
        Batch *b = &p->push[3 * position[c->dst] + c->type];
        b->vr[b->n] = c->dst_vr;
        b->src[b->n++] = store_index(p, position[c->src], c->type, c->src_vr);
    }
    for (i = 0; i < pl->n_record; i++) {
        const FastLoopVariable *r = &pl->record[i];
        p->column_type[i] = r->type;
        p->column_index[i] = store_index(p, position[r->instance], r->type, r->vr);
    }
    free(position);
    p->real = (double *)calloc((size_t)(p->size[0] + 1), sizeof *p->real);
    p->integer[1] = (int *)calloc((size_t)(p->size[1] + 1), sizeof(int));
    p->integer[2] = (int *)calloc((size_t)(p->size[2] + 1), sizeof(int));
    if (!p->real || !p->integer[1] || !p->integer[2]) return FASTLOOP_NO_MEMORY;
    return FASTLOOP_OK;
}

typedef struct {
    const FastLoopPlan *plan;
    Program *prog;
    FastLoopOutcome *out;
} Run;

/* Non-zero (and outcome filled) if status ends the run; warnings are counted and passed over. */
static int failed(Run *r, fmi2Status status, int inst, double t, const char *what, int type)
{
    if (status == fmi2OK) return 0;
    if (status == fmi2Warning) {
        r->out->n_warnings++;
        return 0;
    }
    r->out->instance = inst;
    r->out->time = t;
    r->out->status = (int)status;
    if (type >= 0) snprintf(r->out->function, sizeof r->out->function, "fmi2%s%s", what, TYPE_NAMES[type]);
    else snprintf(r->out->function, sizeof r->out->function, "fmi2%s", what);
    return 1;
}

static int fetch(Run *r, int oi, double t)
{
    int type;
    for (type = 0; type < 3; type++) {
        const Batch *b = &r->prog->fetch[3 * oi + type];
        const FastLoopInstance *in = &r->plan->instances[b->inst];
        fmi2Status s;
        if (b->n == 0) continue;
        if (type == FASTLOOP_REAL) s = in->get_real(in->component, b->vr, (size_t)b->n, r->prog->real + b->offset);
        else if (type == FASTLOOP_INTEGER)
            s = in->get_integer(in->component, b->vr, (size_t)b->n, r->prog->integer[1] + b->offset);
        else s = in->get_boolean(in->component, b->vr, (size_t)b->n, r->prog->integer[2] + b->offset);
        if (failed(r, s, b->inst, t, "Get", type)) return 1;
    }
    return 0;
}

static int push(Run *r, int oi, double t)
{
    int type, j;
    for (type = 0; type < 3; type++) {
        Batch *b = &r->prog->push[3 * oi + type];
        const FastLoopInstance *in = &r->plan->instances[b->inst];
        fmi2Status s;
        if (b->n == 0) continue;
        if (type == FASTLOOP_REAL) {
            for (j = 0; j < b->n; j++) b->real[j] = r->prog->real[b->src[j]];
            s = in->set_real(in->component, b->vr, (size_t)b->n, b->real);
        } else {
            const int *store = r->prog->integer[type];
            for (j = 0; j < b->n; j++) b->integer[j] = store[b->src[j]];
            s = type == FASTLOOP_INTEGER ? in->set_integer(in->component, b->vr, (size_t)b->n, b->integer)
                                         : in->set_boolean(in->component, b->vr, (size_t)b->n, b->integer);
        }
        if (failed(r, s, b->inst, t, "Set", type)) return 1;
    }
    return 0;
}

static int step(Run *r, int oi, double t)
{
    int inst = r->plan->order[oi];
    const FastLoopInstance *in = &r->plan->instances[inst];
    return failed(r, in->do_step(in->component, t, r->plan->step, fmi2True), inst, t, "DoStep", -1);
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

static int run_loop(Run *r, double *record)
{
    const FastLoopPlan *pl = r->plan;
    long k;
    int oi, n = pl->n_order;
    size_t width = (size_t)pl->n_record;
    for (oi = 0; oi < n; oi++)
        if (fetch(r, oi, pl->start_time)) return FASTLOOP_FMU_FAILED;
    record_row(r, record);
    for (k = 0; k < pl->n_steps; k++) {
        double t = pl->start_time + (double)k * pl->step, t_next = pl->start_time + (double)(k + 1) * pl->step;
        if (pl->algorithm == FASTLOOP_GAUSS_SEIDEL) {
            for (oi = 0; oi < n; oi++)
                if (push(r, oi, t) || step(r, oi, t) || fetch(r, oi, t_next)) return FASTLOOP_FMU_FAILED;
        } else {
            for (oi = 0; oi < n; oi++)
                if (push(r, oi, t)) return FASTLOOP_FMU_FAILED;
            for (oi = 0; oi < n; oi++)
                if (step(r, oi, t)) return FASTLOOP_FMU_FAILED;
            for (oi = 0; oi < n; oi++)
                if (fetch(r, oi, t_next)) return FASTLOOP_FMU_FAILED;
        }
        r->out->steps_done = k + 1;
        record_row(r, record + (size_t)(k + 1) * width);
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
    free_program(&prog, 3 * plan->n_order);
    return rc;
}

int fastloop_abi_version(void) { return FASTLOOP_ABI_VERSION; }
size_t fastloop_sizeof_plan(void) { return sizeof(FastLoopPlan); }
size_t fastloop_sizeof_outcome(void) { return sizeof(FastLoopOutcome); }
