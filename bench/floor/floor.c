/* The native floor of the benchmark: the scenario's FMU sources linked into this program (their
 * fmi2 symbols renamed <Model>_fmi2*, see bench/floor/build.py), stepped in a plain C loop with the
 * same communication pattern as vsj_cosim.master / vsj_cosim.fastloop: no FMU loader, no Python.
 * floor_plan.h (generated from the scenario) holds the instances, parameters and store layout.
 *
 *   floor STEP N_STEPS REPEATS [RECORD_FILE]
 * prints one JSON line per repeat: {"whole_s": ..., "loop_s": ...}; RECORD_FILE receives the
 * (N_STEPS + 1) x N_RECORD doubles of the last repeat, for the bit-for-bit check. */
#define _POSIX_C_SOURCE 199309L
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"

typedef struct {
    const char *name;
    const char *guid;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2DoStepTYPE *do_step;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2SetIntegerTYPE *set_integer;
    fmi2GetBooleanTYPE *get_boolean;
    fmi2SetBooleanTYPE *set_boolean;
} FloorModel;

/* One Get (fetch into store[type] + offset) or Set (push from store[type][src[j]]) of n values. */
typedef struct {
    int inst;
    int type; /* 0 Real, 1 Integer, 2 Boolean */
    int n;
    int offset;
    const fmi2ValueReference *vr;
    const int *src;
} FloorBatch;

typedef struct {
    int inst;
    int type;
    fmi2ValueReference vr;
    double real;
    int integer;
} FloorParameter;

#include "floor_plan.h"

#define MAX_BATCH 64

typedef struct {
    fmi2Component c[N_INSTANCES];
    double real[STORE_REAL + 1];
    int integer[STORE_INTEGER + 1];
    int boolean[STORE_BOOLEAN + 1];
} Floor;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    if (status >= fmi2Warning) fprintf(stderr, "%s [%s] %s\n", name ? name : "?", category ? category : "", message);
}

static void die(const char *what, int inst, double t)
{
    fprintf(stderr, "floor: %s failed for instance %s at t = %.17g\n", what, MODELS[inst].name, t);
    exit(1);
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void fetch(Floor *f, int oi, double t)
{
    int k;
    for (k = FETCH_FIRST[oi]; k < FETCH_FIRST[oi + 1]; k++) {
        const FloorBatch *b = &FETCH[k];
        const FloorModel *m = &MODELS[b->inst];
        fmi2Status s;
        if (b->type == 0) s = m->get_real(f->c[b->inst], b->vr, (size_t)b->n, f->real + b->offset);
        else if (b->type == 1) s = m->get_integer(f->c[b->inst], b->vr, (size_t)b->n, f->integer + b->offset);
        else s = m->get_boolean(f->c[b->inst], b->vr, (size_t)b->n, f->boolean + b->offset);
        if (s > fmi2Warning) die("fmi2Get", b->inst, t);
    }
}

static void push(Floor *f, int oi, double t)
{
    int k, j;
    for (k = PUSH_FIRST[oi]; k < PUSH_FIRST[oi + 1]; k++) {
        const FloorBatch *b = &PUSH[k];
        const FloorModel *m = &MODELS[b->inst];
        fmi2Status s;
        if (b->type == 0) {
            double v[MAX_BATCH];
            for (j = 0; j < b->n; j++) v[j] = f->real[b->src[j]];
            s = m->set_real(f->c[b->inst], b->vr, (size_t)b->n, v);
        } else {
            int v[MAX_BATCH];
            const int *store = b->type == 1 ? f->integer : f->boolean;
            for (j = 0; j < b->n; j++) v[j] = store[b->src[j]];
            s = b->type == 1 ? m->set_integer(f->c[b->inst], b->vr, (size_t)b->n, v)
                             : m->set_boolean(f->c[b->inst], b->vr, (size_t)b->n, v);
        }
        if (s > fmi2Warning) die("fmi2Set", b->inst, t);
    }
}

static void record_row(const Floor *f, double *row)
{
    int i;
    for (i = 0; i < N_RECORD; i++) {
        int idx = COLUMN_INDEX[i];
        row[i] = COLUMN_TYPE[i] == 0 ? f->real[idx] : (double)(COLUMN_TYPE[i] == 1 ? f->integer[idx] : f->boolean[idx]);
    }
}

static void set_parameters(Floor *f)
{
    int i;
    for (i = 0; i < N_PARAMETERS; i++) {
        const FloorParameter *p = &PARAMETERS[i];
        const FloorModel *m = &MODELS[p->inst];
        fmi2Status s;
        if (p->type == 0) s = m->set_real(f->c[p->inst], &p->vr, 1, &p->real);
        else if (p->type == 1) s = m->set_integer(f->c[p->inst], &p->vr, 1, &p->integer);
        else s = m->set_boolean(f->c[p->inst], &p->vr, 1, &p->integer);
        if (s > fmi2Warning) die("setting a parameter", p->inst, START_TIME);
    }
}

/* One run: instantiate, initialize (the master's exchange), step, terminate, free. */
static void run(double step, long n_steps, double *record, double *loop_s)
{
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    Floor f;
    int i, oi, round;
    long k;
    double t0, stop = START_TIME + (double)n_steps * step;
    memset(&f, 0, sizeof f);
    for (oi = 0; oi < N_INSTANCES; oi++) {
        i = ORDER[oi];
        f.c[i] = MODELS[i].instantiate(MODELS[i].name, fmi2CoSimulation, MODELS[i].guid, "", &cb, fmi2False,
                                       fmi2False);
        if (!f.c[i]) die("fmi2Instantiate", i, START_TIME);
        if (MODELS[i].setup_experiment(f.c[i], TOLERANCE_DEFINED, TOLERANCE, START_TIME, fmi2True, stop) > fmi2Warning)
            die("fmi2SetupExperiment", i, START_TIME);
    }
    set_parameters(&f);
    for (oi = 0; oi < N_INSTANCES; oi++)
        if (MODELS[ORDER[oi]].enter_init(f.c[ORDER[oi]]) > fmi2Warning) die("fmi2EnterInitializationMode", ORDER[oi], 0);
    for (oi = 0; oi < N_INSTANCES; oi++) fetch(&f, oi, START_TIME); /* no input set from an empty store */
    for (round = 0; round < N_INSTANCES; round++)
        for (oi = 0; oi < N_INSTANCES; oi++) {
            push(&f, oi, START_TIME);
            fetch(&f, oi, START_TIME);
        }
    for (oi = 0; oi < N_INSTANCES; oi++)
        if (MODELS[ORDER[oi]].exit_init(f.c[ORDER[oi]]) > fmi2Warning) die("fmi2ExitInitializationMode", ORDER[oi], 0);
    for (oi = 0; oi < N_INSTANCES; oi++) {
        push(&f, oi, START_TIME);
        fetch(&f, oi, START_TIME);
    }
    record_row(&f, record);
    t0 = now();
    for (k = 0; k < n_steps; k++) {
        double t = START_TIME + (double)k * step, t_next = START_TIME + (double)(k + 1) * step;
        if (ALGORITHM == 0) {
            for (oi = 0; oi < N_INSTANCES; oi++) {
                push(&f, oi, t);
                if (MODELS[ORDER[oi]].do_step(f.c[ORDER[oi]], t, step, fmi2True) > fmi2Warning)
                    die("fmi2DoStep", ORDER[oi], t);
                fetch(&f, oi, t_next);
            }
        } else {
            for (oi = 0; oi < N_INSTANCES; oi++) push(&f, oi, t);
            for (oi = 0; oi < N_INSTANCES; oi++)
                if (MODELS[ORDER[oi]].do_step(f.c[ORDER[oi]], t, step, fmi2True) > fmi2Warning)
                    die("fmi2DoStep", ORDER[oi], t);
            for (oi = 0; oi < N_INSTANCES; oi++) fetch(&f, oi, t_next);
        }
        record_row(&f, record + (size_t)(k + 1) * N_RECORD);
    }
    *loop_s = now() - t0;
    for (oi = 0; oi < N_INSTANCES; oi++) {
        i = ORDER[oi];
        if (MODELS[i].terminate(f.c[i]) > fmi2Warning) die("fmi2Terminate", i, stop);
        MODELS[i].free_instance(f.c[i]);
    }
}

int main(int argc, char **argv)
{
    double step, loop_s = 0.0;
    long n_steps, repeats, r;
    double *record;
    if (argc < 4) {
        fprintf(stderr, "usage: %s STEP N_STEPS REPEATS [RECORD_FILE]\n", argv[0]);
        return 2;
    }
    step = strtod(argv[1], NULL);
    n_steps = strtol(argv[2], NULL, 10);
    repeats = strtol(argv[3], NULL, 10);
    if (!(step > 0.0) || n_steps < 1 || repeats < 1) {
        fprintf(stderr, "floor: STEP must be > 0, N_STEPS and REPEATS >= 1\n");
        return 2;
    }
    record = (double *)calloc((size_t)(n_steps + 1) * N_RECORD, sizeof *record);
    if (!record) return 3;
    for (r = 0; r < repeats; r++) {
        double t0 = now(), whole;
        run(step, n_steps, record, &loop_s);
        whole = now() - t0;
        printf("{\"whole_s\": %.9e, \"loop_s\": %.9e}\n", whole, loop_s);
        fflush(stdout);
    }
    if (argc > 4) {
        FILE *out = fopen(argv[4], "wb");
        if (!out || fwrite(record, sizeof *record, (size_t)(n_steps + 1) * N_RECORD, out) !=
                        (size_t)(n_steps + 1) * N_RECORD) {
            fprintf(stderr, "floor: cannot write %s\n", argv[4]);
            return 3;
        }
        fclose(out);
    }
    free(record);
    return 0;
}
