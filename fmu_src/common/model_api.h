/* What every model.c sees, independent of the FMI version: the instance, its plain-data snapshot,
 * logging and the hooks a model implements. fmu_core.c (shared) with fmi2_layer.c or fmi3_layer.c maps
 * an FMI API onto this, so the physics is written once. */
#ifndef MODEL_API_H
#define MODEL_API_H

#include <stddef.h>

#include "model_vars.h"
#include "model.h"

/* Same order and values as fmi2Status and fmi3Status (OK .. Fatal), so a layer can cast. */
typedef enum { MODEL_OK, MODEL_WARNING, MODEL_DISCARD, MODEL_ERROR, MODEL_FATAL } ModelStatus;

/* An Enumeration is stored as an int like an Integer, but FMI 3.0 reaches it with fmi3Get/SetInt64
 * and an Integer with fmi3Get/SetInt32, so the table keeps the two apart. */
typedef enum { VT_REAL, VT_INTEGER, VT_BOOLEAN, VT_ENUMERATION } VarType;
/* Who may set a variable and when (FMI 2.0 section 4.2.4, FMI 3.0 section 2.4.7.4). */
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
    int derived; /* computed when read (model_derived_variables) */
} VarInfo;

typedef enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT_MODE = 1 << 1,
    ST_STEP_COMPLETE = 1 << 2,
    ST_STEP_FAILED = 1 << 3,
    ST_TERMINATED = 1 << 4,
    ST_ERROR = 1 << 5,
    ST_FATAL = 1 << 6,
    /* Model Exchange (models with MODEL_HAS_ME): event mode, continuous time mode */
    ST_EVENT_MODE = 1 << 7,
    ST_CONT_TIME = 1 << 8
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

/* The layer's logger: receives a finished message (no format directives left in it). */
typedef void (*ModelLogger)(void *env, const char *instance, ModelStatus status, const char *category,
                            const char *message);

typedef struct {
    ModelLogger logger;
    void *logger_env;
    char name[128];
    int log_on[N_LOG_CATEGORIES];
    int model_exchange; /* instantiated for Model Exchange (fixed for the instance's life; not FMU state) */
    Snapshot s;
} ModelInstance;

/* Logging: the message is formatted here, so the host receives a finished string. Errors are always
 * reported; everything else only when its category is switched on. */
void fmu_log(ModelInstance *inst, ModelStatus status, int category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* ---- hooks implemented by each model.c ---- */
/* Called once the start values are final (first output request in initialization mode, or on leaving
 * initialization mode): derive the initial state and compute the outputs. */
ModelStatus model_initialize(ModelInstance *inst);
/* Advance from inst->s.time by h. Inputs are held constant over the step. */
ModelStatus model_do_step(ModelInstance *inst, double h);
/* Cross-parameter checks that a per-variable [min, max] cannot express. */
ModelStatus model_check_parameters(ModelInstance *inst);
/* A restored FMU state (fmi2SetFMUstate, fmi2DeSerializeFMUstate and their FMI 3.0 twins) that has
 * passed the core's checks (state machine value, finite times, every variable finite and within its
 * [min, max]): check the model's own part s->x. Called only when s->outputs_valid and not in the error
 * state (otherwise model_initialize or fmi2Reset derives s->x anew). Returns MODEL_OK, or MODEL_ERROR
 * with the reason in why[n]. Range checks of every field that sizes, indexes or counts anything, so
 * that no crafted state overflows a buffer or makes a step loop without bound. */
ModelStatus model_check_state(const Snapshot *s, char *why, size_t n);

#if MODEL_N_DERIVED > 0
/* Compute the variables model.toml marks derived (the ME derivatives, event indicators and the states that
 * are no output) from the current state and inputs: the core calls it when a get reads one, in either
 * interface, so that a co-simulation step never pays for them. Writes those variables only. */
void model_derived_variables(ModelInstance *inst);
#endif

#if MODEL_HAS_ME
/* ---- Model Exchange hooks (models whose model.toml lists "ME" in [model].interfaces). The co-simulation
 * path (model_do_step) does not call them; a model with continuous states shares its right-hand side,
 * event functions and event handling between its own integrator (model_do_step) and these. ---- */
/* Continuous time mode at inst->s.time: the outputs as functions of time, inputs and continuous states
 * with the discrete state held (called after fmi2SetTime / fmi3SetTime, a set of the continuous states
 * and a set of inputs). */
ModelStatus model_me_outputs(ModelInstance *inst);
/* Event mode at inst->s.time (the initial event right after initialization too): update the discrete
 * state (and, at an impact, continuous states) and the outputs; *next_defined = 1 and *next_time the next
 * time event, or *next_defined = 0. */
ModelStatus model_me_event(ModelInstance *inst, int *next_defined, double *next_time);
#if MODEL_N_STATES > 0
/* The continuous states: MODEL_N_STATES doubles inside inst->s (so that they are FMU state), in the order
 * of MODEL_STATE_VRS. The host writes them in continuous time mode, then model_me_outputs follows. */
double *model_me_states(ModelInstance *inst);
/* Typical magnitudes of the states (constants: also asked before initialization). */
void model_me_nominals(const ModelInstance *inst, double nominal[]);
/* The time derivatives of the states at inst->s.time, the inputs and the states, discrete state held. */
void model_me_derivatives(ModelInstance *inst, double dx[]);
/* The host accepted an integrator step: the checks model_do_step makes at the end of a step. */
ModelStatus model_me_step_completed(ModelInstance *inst);
#endif
#if MODEL_N_EVENT_INDICATORS > 0
/* The event indicators at the current time, inputs and states: the host locates their sign changes
 * and enters event mode there, where model_me_event finds out which one changed and what it means. */
void model_me_event_indicators(ModelInstance *inst, double z[]);
#endif
#endif

#endif
