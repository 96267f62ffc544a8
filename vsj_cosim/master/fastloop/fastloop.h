/* Compiled co-simulation stepping loop: calls the FMUs' fmi2 functions directly, so the per-step
 * cost is that of the FMUs plus a few indirect calls. Loading, instantiation and initialization
 * stay in Python (fmpy); this library only steps already-initialized co-simulation instances.
 *
 * The plan and call sequence are those of the Python backend (vsj_cosim/master/plan.py,
 * layout.py, step_python.py), shared bit for bit:
 *   Store: one array per type. Instance i "fetches" (one fmi2Get<T> per type T, in the order Real,
 *   Integer, Boolean) its fetch list of type T into its own slice of the store: the sources of the
 *   connections leaving i (in connection order), then its recorded variables, without repeats.
 *   Slices are laid out in stepping order.
 *   "Push" into d: one fmi2Set<T>(d, dst vrs in connection order, values gathered from the store)
 *   per type with connections into d.
 *   Before the first step every instance fetches (in order) and row 0 is recorded from the store.
 *   Step k, t = start_time + k * step:
 *     Gauss-Seidel: for each d in order: push into d, fmi2DoStep(d, t, step, fmi2True), fetch d.
 *     Jacobi: push into every d (in order), then every fmi2DoStep, then every fetch.
 *   After step k, row k + 1 is copied from the store (Integer and Boolean values as doubles).
 *   Batches are per kind (see below), in kind order; an FMI 2.0 instance has the first three kinds only,
 *   so it makes one call per store type as above. FMI 3.0 values other than Float64 pass through a
 *   native buffer of their type.
 */
#ifndef VSJ_FASTLOOP_H
#define VSJ_FASTLOOP_H

#include <stddef.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#define FASTLOOP_ABI_VERSION 3

/* Stores: one per exchanged base type. */
enum { FASTLOOP_REAL = 0, FASTLOOP_INTEGER = 1, FASTLOOP_BOOLEAN = 2 };
/* Kinds: the native type of one get/set call (vsj_cosim/fmi/types.py KINDS, KIND_STORE). The first three
 * are FMI 2.0's Real/Integer/Boolean and FMI 3.0's Float64/Int32/Boolean; the others are FMI 3.0 only and
 * are kept in the Real store (Float32) or the int store (the integers; outside the int range a run stops). */
enum {
    KIND_REAL = 0, KIND_INTEGER, KIND_BOOLEAN, KIND_FLOAT32, KIND_INT8, KIND_UINT8, KIND_INT16, KIND_UINT16,
    KIND_UINT32, KIND_INT64, KIND_UINT64, FASTLOOP_N_KINDS
};
enum { FASTLOOP_GAUSS_SEIDEL = 0, FASTLOOP_JACOBI = 1 };

/* Return codes of fastloop_run. */
enum {
    FASTLOOP_OK = 0, FASTLOOP_FMU_FAILED = 1, FASTLOOP_TERMINATED = 2, FASTLOOP_NONFINITE = 3, FASTLOOP_INTERRUPTED = 4,
    FASTLOOP_BAD_PLAN = -1, FASTLOOP_NO_MEMORY = -2
};

/* Any function pointer; cast back to its fmi2/fmi3 type before the call (function pointer to function
 * pointer casts are portable C99, unlike void *). */
typedef void (*FastLoopFunction)(void);

typedef struct {
    void *component;                    /* fmi2Component / fmi3Instance */
    int fmi_version;                    /* 2 or 3 */
    FastLoopFunction do_step;           /* fmi2DoStep / fmi3DoStep */
    FastLoopFunction get_boolean_status; /* FMI 2.0: fmi2GetBooleanStatus (asked after fmi2Discard); may be NULL */
    FastLoopFunction get[FASTLOOP_N_KINDS]; /* per kind: fmi2GetReal.. / fmi3GetFloat64..; NULL if unused */
    FastLoopFunction set[FASTLOOP_N_KINDS];
} FastLoopInstance;

typedef struct {
    int src;
    fmi2ValueReference src_vr;
    int dst;
    fmi2ValueReference dst_vr;
    int src_kind; /* KIND_*; both kinds share a store */
    int dst_kind;
} FastLoopConnection;

typedef struct {
    int instance;
    fmi2ValueReference vr;
    int kind;
} FastLoopVariable;

typedef struct {
    int n_instances;
    const FastLoopInstance *instances;
    int n_connections;
    const FastLoopConnection *connections;
    int n_order; /* every instance exactly once */
    const int *order;
    int algorithm; /* FASTLOOP_GAUSS_SEIDEL or FASTLOOP_JACOBI */
    double start_time;
    double step;
    long n_steps;
    int n_record;
    const FastLoopVariable *record;
    int check_nonfinite; /* non-zero: a NaN or Inf in the Real store after a step ends the run */
    /* Input tables: n_table inputs (instance, vr, kind), each given table_values[k * n_table + j] before
     * step k: written into a store slot after the fetched values, pushed after the connections. */
    int n_table;
    const FastLoopVariable *table;
    const double *table_values;
    /* String variables (exchanged by the caller): hook(0, oi, 0) after the push into the instance at order
     * position oi, hook(1, oi, 0) after its fetch, hook(2, 0, row) after a row is recorded; non-zero ends
     * the run (FASTLOOP_FMU_FAILED, function "string exchange"). NULL: no String connections or records. */
    int (*hook)(int phase, int oi, long row);
    /* Real-time pacing: > 0 waits after each step until the wall clock reaches (t - start_time) / real_time
     * from the start of the loop (1 = real time); 0 runs as fast as it can. */
    double real_time;
    /* Ctrl-C: the caller sets *stop non-zero (from another thread: a signal arrives while this loop holds no
     * GIL); the loop ends after the step it is in, its row recorded (FASTLOOP_INTERRUPTED). NULL: never. */
    const volatile int *stop;
} FastLoopPlan;

typedef struct {
    long steps_done;   /* completed communication steps; record rows 0..steps_done are valid */
    int instance;      /* index of the failing instance, -1 if none */
    double time;       /* communication point of the failing call */
    int status;        /* its fmi2Status */
    int n_warnings;    /* calls that returned fmi2Warning (the loop goes on after a warning) */
    char function[24]; /* name of the failing fmi2/fmi3 function */
    int store_index;   /* FASTLOOP_NONFINITE: index of the first non-finite value in the Real store */
    double worst_lag;  /* real-time pacing: the largest lag of a step's end behind its wall-clock time (s) */
    long overruns;     /* real-time pacing: steps that ended after their wall-clock time */
    double wall;       /* real-time pacing: wall time of the loop (s) */
} FastLoopOutcome;

/* Steps the plan and writes (n_steps + 1) x n_record doubles, row-major, into record.
 * Returns FASTLOOP_OK, FASTLOOP_FMU_FAILED (see outcome), FASTLOOP_TERMINATED (an FMU asked to end the run:
 * fmi2Discard with fmi2Terminated, or fmi3DoStep's terminateSimulation; the other instances complete that
 * communication step as in any other, every instance is fetched and the row of the step recorded, steps_done
 * includes it), FASTLOOP_NONFINITE (the row with the value is recorded),
 * FASTLOOP_INTERRUPTED (*stop was set; rows 0..steps_done are recorded), or a negative code with errbuf set. */
int fastloop_run(const FastLoopPlan *plan, double *record, FastLoopOutcome *outcome, char *errbuf, size_t errlen);

int fastloop_abi_version(void);
size_t fastloop_sizeof_plan(void);
size_t fastloop_sizeof_outcome(void);

#endif
