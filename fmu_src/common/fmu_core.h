/* The version-neutral core of the FMI layers: the call-sequence state machine, the variable table
 * with its lookup, type, range and causality checks, the initial outputs, the FMU state and its
 * serialization, and logging. fmi2_layer.c and fmi3_layer.c only translate their API's arguments
 * and status codes, so a check exists once and both FMI versions refuse misuse alike.
 *
 * Every function takes `fn`, the FMI function name the host called, for its messages. A failure
 * logs the reason (category logStatusError), moves the instance to the error state and returns
 * MODEL_ERROR. Functions taking `void *c` accept the host's instance handle as given (NULL too). */
#ifndef FMU_CORE_H
#define FMU_CORE_H

#include "model_api.h"

#if MODEL_HAS_ME
#define ME_STATES (ST_EVENT_MODE | ST_CONT_TIME)
#else
#define ME_STATES 0
#endif
#define ANY_STATE (ST_INSTANTIATED | ST_INIT_MODE | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR | ME_STATES)
#define GET_STATES (ST_INIT_MODE | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR | ME_STATES)
#define SET_STATES (ST_INSTANTIATED | ST_INIT_MODE | ST_STEP_COMPLETE | ME_STATES)
#define STATUS_STATES (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED)

/* How a layer's getter/setter lays out its values in C. */
typedef enum { C_DOUBLE, C_INT, C_INT32, C_INT64, C_BOOL_INT, C_BOOL } CRepr;

/* One getter/setter of a layer: which variable types it reaches, its type's name in messages, and
 * the C type of its value array (e.g. FMI 2.0's fmi2GetInteger reaches Integer and Enumeration
 * variables as int; FMI 3.0's fmi3GetInt64 reaches Enumerations as int64_t). */
typedef struct {
    unsigned types; /* bit mask of 1u << VarType */
    const char *name;
    CRepr repr;
    int time_vr; /* 1: value reference N_VARIABLES is the independent variable `time` (FMI 3.0), read-only */
} Accessor;

#define TYPE_BIT(t) (1u << (t))

ModelStatus core_fail(ModelInstance *inst, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* Logs the call; returns NULL (and fails the instance) if it is not in one of `allowed`. */
ModelInstance *core_enter(void *c, int allowed, const char *fn);

/* ---- instantiation: the layer fills in its logger first ---- */
void core_prepare(ModelInstance *tmp, const char *name, int logging_on);
/* Refuses an empty instance name (logged through tmp's logger). */
int core_name_ok(ModelInstance *tmp, const char *name, const char *fn);
/* Checks `token` (called `token_kind` in messages) against the model's GUID, then moves the layer's
 * instance (`size` bytes, ModelInstance first) to the heap in its initial state; NULL on failure. */
void *core_instantiate(const ModelInstance *tmp, size_t size, const char *token, const char *token_kind,
                       const char *fn);
void core_free(void *c, const char *fn);

ModelStatus core_set_debug_logging(void *c, int on, size_t n, const char *const cats[], const char *fn);
/* FMI 2.0's fmi2SetupExperiment (enter_init 0), or with enter_init 1 FMI 3.0's
 * fmi3EnterInitializationMode, which takes the experiment and enters initialization mode at once. */
ModelStatus core_setup_experiment(void *c, double start, int stop_defined, double stop, int enter_init,
                                  const char *fn);
ModelStatus core_enter_initialization(void *c, const char *fn);
ModelStatus core_exit_initialization(void *c, const char *fn);
ModelStatus core_terminate(void *c, const char *fn);
ModelStatus core_reset(void *c, const char *fn);

/* ---- values: n_values is the length of the value array (FMI 3.0), n for FMI 2.0 ---- */
ModelStatus core_get(void *c, const unsigned vr[], size_t n, void *value, size_t n_values, const Accessor *a,
                     const char *fn);
ModelStatus core_set(void *c, const unsigned vr[], size_t n, const void *value, size_t n_values, const Accessor *a,
                     const char *fn);
/* A getter/setter of a type the model has no variables of: n = 0 is a no-op, anything else an error. */
ModelStatus core_no_such_type(void *c, int allowed, const unsigned vr[], size_t n, const char *type_name,
                              const char *fn);

/* ---- stepping: t must match the FMU's time within rounding; the FMU then adopts it ---- */
ModelStatus core_do_step(void *c, double t, double h, const char *fn);
/* The instance's time, for the status queries (NULL if not in `allowed`). */
ModelInstance *core_query(void *c, int allowed, const char *fn);

/* ---- FMU state: a plain copy of the Snapshot behind a header naming the model (GUID, size), so a
 * state pointer of another model is refused; serialized with a header carrying `magic` (which FMI
 * version's layer wrote it), the model's name and GUID and a checksum. Every restored Snapshot is
 * range-checked (the core's fields, every variable, then model_check_state) before it is used. ---- */
ModelStatus core_get_state(void *c, void **state, const char *fn);
ModelStatus core_set_state(void *c, const void *state, const char *fn);
ModelStatus core_free_state(void *c, void **state, const char *fn);
ModelStatus core_serialized_size(void *c, const void *state, size_t *size, const char *fn);
ModelStatus core_serialize(void *c, const void *state, unsigned char bytes[], size_t size, unsigned magic,
                           const char *fn);
ModelStatus core_deserialize(void *c, const unsigned char bytes[], size_t size, void **state, unsigned magic,
                             const char *fn);

#if MODEL_HAS_ME
/* ---- Model Exchange (ModelInstance.model_exchange): the modes, the time events, the continuous states
 * (MODEL_N_STATES) and event indicators (MODEL_N_EVENT_INDICATORS) of the model's hooks ---- */
ModelStatus core_enter_event_mode(void *c, const char *fn);
/* One event iteration step: the model's discrete state at the current time, the next time event;
 * *states_changed = 1 for a model with continuous states (the host re-reads them and restarts its
 * integrator: the right-hand side may have changed discontinuously). */
ModelStatus core_update_discrete_states(void *c, int *again, int *terminate, int *next_defined, double *next_time,
                                        int *states_changed, const char *fn);
ModelStatus core_enter_continuous_time_mode(void *c, const char *fn);
ModelStatus core_completed_integrator_step(void *c, int *enter_event_mode, int *terminate, const char *fn);
ModelStatus core_set_time(void *c, double t, const char *fn);
/* fmi2/fmi3 Get/SetContinuousStates, derivatives, nominals (n = MODEL_N_STATES) and event indicators
 * (n = MODEL_N_EVENT_INDICATORS): a Model Exchange instance only, with an array of exactly that length. */
ModelStatus core_get_states(void *c, double x[], size_t n, const char *fn);
ModelStatus core_set_states(void *c, const double x[], size_t n, const char *fn);
ModelStatus core_get_derivatives(void *c, double dx[], size_t n, const char *fn);
ModelStatus core_get_nominals(void *c, double nominal[], size_t n, const char *fn);
ModelStatus core_get_event_indicators(void *c, double z[], size_t n, const char *fn);
#endif

/* An optional function the FMU does not provide. */
ModelStatus core_unsupported(void *c, const char *fn);

#endif
