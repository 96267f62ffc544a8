/* Compiled co-simulation stepping loop: calls the FMUs' fmi1/fmi2/fmi3 functions directly, so the per-step
 * cost is that of the FMUs plus a few indirect calls. Loading, instantiation and initialization stay in Python
 * (fmpy); this library only steps already-initialized co-simulation instances.
 *
 * It builds nothing: Python builds the plan once (vsj_cosim/master/plan.py) and the Python loop executes the
 * same plan (step_python.py), so both make the same calls in the same order and record the same values bit for
 * bit. The plan is
 *   the stores: one array per stored type (Real: double; Integer, Boolean: int), of the given sizes;
 *   per position of the stepping order, its fetch batches (one get call each, into store[store] + offset) and
 *   push batches (one set call each, values gathered from store[store][src[j]]), each of one kind;
 *   the operations of one communication step (an algorithm's, vsj_cosim/master/algorithms): at base step k,
 *   t = start_time + k * step, the operation runs iff k % every == phase: PUSH(position), STEP(position) =
 *   doStep(t, every * step), FETCH(position) (error messages name the time t + step).
 * Before the first step every position fetches (in order) and row 0 is recorded; after step k, row k + 1 is
 * the record columns (store, index) of the stores (Integer and Boolean values as doubles).
 * The kinds, stores and operation codes are generated from Python's tables (fastloop_gen.h, written by
 * _build.py from vsj_cosim/fmi/types.py and vsj_cosim/master/ops.py). FMI 3.0 values other than Float64 pass
 * through a native buffer of their type.
 */
#ifndef VSJ_FASTLOOP_H
#define VSJ_FASTLOOP_H

#include <stddef.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#include "fastloop_gen.h"

#define FASTLOOP_ABI_VERSION 4

/* Return codes of fastloop_run. */
enum {
    FASTLOOP_OK = 0, FASTLOOP_FMU_FAILED = 1, FASTLOOP_TERMINATED = 2, FASTLOOP_NONFINITE = 3, FASTLOOP_INTERRUPTED = 4,
    FASTLOOP_NOT_CONVERGED = 5,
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
    /* fmi2Get/Set/FreeFMUstate / fmi3Get/Set/FreeFMUState: needed when the plan iterates (max_iterations > 0) */
    FastLoopFunction get_state;
    FastLoopFunction set_state;
    FastLoopFunction free_state;
} FastLoopInstance;

/* One get call (fetch: into store[store] + offset) or set call (push: values from store[store][src[j]]). */
typedef struct {
    int inst;                     /* instance index */
    int kind;                     /* KIND_* */
    int store;                    /* FASTLOOP_REAL, _INTEGER or _BOOLEAN: KIND_STORE[kind] */
    int n;                        /* values (> 0) */
    int offset;                   /* fetch: store index of the first value */
    const fmi2ValueReference *vr; /* n value references */
    const int *src;               /* push: n store indices; NULL for a fetch */
} FastLoopBatch;

typedef struct {
    int code;     /* OP_PUSH, OP_STEP, OP_FETCH */
    int position; /* in the stepping order */
    int every;    /* >= 1: runs at the base steps k with k % every == phase */
    int phase;
} FastLoopOp;

typedef struct {
    int n_instances;
    const FastLoopInstance *instances;
    int n_positions;            /* == n_instances */
    const int *order;           /* position -> instance index, every instance once */
    const int *fetch_start;     /* n_positions + 1: the fetch batches of position p are fetch[fetch_start[p] ..] */
    const FastLoopBatch *fetch;
    const int *push_start;      /* n_positions + 1 */
    const FastLoopBatch *push;
    int store_size[FASTLOOP_N_STORES];
    int n_ops;
    const FastLoopOp *ops;
    double start_time;
    double step;
    long n_steps;
    int n_record;
    const int *column_store;    /* per record column: its store and index */
    const int *column_index;
    int check_nonfinite; /* non-zero: a NaN or Inf in the Real store after a step ends the run */
    /* Input tables: n_table store slots (table_store, table_slot), each given table_values[k * n_table + j]
     * before step k (the push batches read them like any fetched value). */
    int n_table;
    const int *table_store;
    const int *table_slot;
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
    /* [experiment.iterate]: max_iterations > 0 repeats each step, every instance's state restored (in order) and
     * the stores reset to the step's start but for the n_loop slots (loop_store, loop_index: the outputs closing
     * algebraic loops), which keep their newest values, until none of them changes by more than
     * iterate_tolerance * max(1, |value|) in a pass (FASTLOOP_NOT_CONVERGED after max_iterations passes). */
    int max_iterations;
    double iterate_tolerance;
    int n_loop;
    const int *loop_store;
    const int *loop_index;
    /* [experiment.adaptive]: non-zero covers each row interval with error-controlled steps (step doubling with
     * rollback, master/adaptive.py says how), estimated over the Real store's n_coupling slots coupling_index. */
    int adaptive;
    double adaptive_tolerance;
    double adaptive_min_step;
    double adaptive_max_step;
    int n_coupling;
    const int *coupling_index;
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
    double change;     /* FASTLOOP_NOT_CONVERGED: the last pass's largest relative change (store: store_index) */
    long accepted;     /* adaptive: steps kept, rolled back, doStep calls of all instances */
    long rejected;
    long do_steps;
    double error_squares; /* adaptive: the kept steps' error estimates, squared and summed, and summed */
    double error_bound;
    double smallest_step; /* adaptive: the kept steps' smallest and largest */
    double largest_step;
} FastLoopOutcome;

/* Steps the plan and writes (n_steps + 1) x n_record doubles, row-major, into record.
 * Returns FASTLOOP_OK, FASTLOOP_FMU_FAILED (see outcome), FASTLOOP_TERMINATED (an FMU asked to end the run:
 * fmi2Discard with fmi2Terminated, or fmi3DoStep's terminateSimulation; the step's remaining operations run as in any other
 * (a later request to end is not named), every instance is fetched and the row of the step recorded, steps_done
 * includes it), FASTLOOP_NONFINITE (the row with the value is recorded),
 * FASTLOOP_INTERRUPTED (*stop was set; rows 0..steps_done are recorded), FASTLOOP_NOT_CONVERGED (an iterated step;
 * outcome.time, .change, .store_index), or a negative code with errbuf set. */
int fastloop_run(const FastLoopPlan *plan, double *record, FastLoopOutcome *outcome, char *errbuf, size_t errlen);

int fastloop_abi_version(void);
size_t fastloop_sizeof_plan(void);
size_t fastloop_sizeof_outcome(void);

#endif
