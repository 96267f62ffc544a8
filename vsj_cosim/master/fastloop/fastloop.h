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
 */
#ifndef VSJ_FASTLOOP_H
#define VSJ_FASTLOOP_H

#include <stddef.h>

#include "fmi2FunctionTypes.h"

#define FASTLOOP_ABI_VERSION 1

enum { FASTLOOP_REAL = 0, FASTLOOP_INTEGER = 1, FASTLOOP_BOOLEAN = 2 };
enum { FASTLOOP_GAUSS_SEIDEL = 0, FASTLOOP_JACOBI = 1 };

/* Return codes of fastloop_run. */
enum { FASTLOOP_OK = 0, FASTLOOP_FMU_FAILED = 1, FASTLOOP_BAD_PLAN = -1, FASTLOOP_NO_MEMORY = -2 };

typedef struct {
    fmi2Component component;
    fmi2DoStepTYPE *do_step;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2SetIntegerTYPE *set_integer;
    fmi2GetBooleanTYPE *get_boolean;
    fmi2SetBooleanTYPE *set_boolean;
} FastLoopInstance;

typedef struct {
    int src;
    fmi2ValueReference src_vr;
    int dst;
    fmi2ValueReference dst_vr;
    int type; /* FASTLOOP_REAL / _INTEGER / _BOOLEAN */
} FastLoopConnection;

typedef struct {
    int instance;
    fmi2ValueReference vr;
    int type;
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
} FastLoopPlan;

typedef struct {
    long steps_done;   /* completed communication steps; record rows 0..steps_done are valid */
    int instance;      /* index of the failing instance, -1 if none */
    double time;       /* communication point of the failing call */
    int status;        /* its fmi2Status */
    int n_warnings;    /* calls that returned fmi2Warning (the loop goes on after a warning) */
    char function[24]; /* name of the failing fmi2 function */
} FastLoopOutcome;

/* Steps the plan and writes (n_steps + 1) x n_record doubles, row-major, into record.
 * Returns FASTLOOP_OK, FASTLOOP_FMU_FAILED (see outcome), or a negative code with errbuf set. */
int fastloop_run(const FastLoopPlan *plan, double *record, FastLoopOutcome *outcome, char *errbuf, size_t errlen);

int fastloop_abi_version(void);
size_t fastloop_sizeof_plan(void);
size_t fastloop_sizeof_outcome(void);

#endif
