/* Shared FMI 2.0 co-simulation layer: every model.c implements the four hooks at the bottom and
 * keeps all its state in ModelInternal (model.h) so that a Snapshot is plain data. */
#ifndef FMI2_LAYER_H
#define FMI2_LAYER_H

#include "fmi2Functions.h"
#include "model_vars.h"
#include "model.h"

typedef enum { VT_REAL, VT_INTEGER, VT_BOOLEAN } VarType;
/* Who may set a variable and when (FMI 2.0 section 4.2.4). */
typedef enum { SET_NEVER, SET_INPUT, SET_FIXED, SET_TUNABLE } Settable;

typedef struct {
    const char *name;
    VarType type;
    Settable settable;
    size_t offset;
    int has_min;
    double min;
    int has_max;
    double max;
} VarInfo;

typedef enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT_MODE = 1 << 1,
    ST_STEP_COMPLETE = 1 << 2,
    ST_STEP_FAILED = 1 << 3,
    ST_TERMINATED = 1 << 4,
    ST_ERROR = 1 << 5,
    ST_FATAL = 1 << 6
} FmiState;

/* Everything that defines the FMU state: no pointers, so it can be copied and serialized. */
typedef struct {
    double time;
    double start_time;
    double stop_time;
    int stop_time_defined;
    int state; /* FmiState */
    int outputs_valid;
    ModelVariables v;
    ModelInternal x;
} Snapshot;

typedef struct {
    fmi2CallbackFunctions cb;
    char name[128];
    int log_on[N_LOG_CATEGORIES];
    Snapshot s;
} ModelInstance;

/* Logging: the message is formatted here, so the host receives a finished string. */
void fmu_log(ModelInstance *inst, fmi2Status status, int category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* ---- hooks implemented by each model.c ---- */
/* Called once the start values are final (first output request in initialization mode, or
 * fmi2ExitInitializationMode): derive the initial state and compute the outputs. */
fmi2Status model_initialize(ModelInstance *inst);
/* Advance from inst->s.time by h. Inputs are held constant over the step. */
fmi2Status model_do_step(ModelInstance *inst, double h);
/* Cross-parameter checks that a per-variable [min, max] cannot express. */
fmi2Status model_check_parameters(ModelInstance *inst);

#endif
