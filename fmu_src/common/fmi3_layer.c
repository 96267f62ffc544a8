/* FMI 3.0 co-simulation API: a thin translation onto fmu_core.c, which holds the call-sequence
 * checks, the variable checks and the FMU state (shared with fmi2_layer.c), so both FMI versions
 * refuse misuse alike. Co-simulation only, without event mode, early return, intermediate update
 * or clocks: every function of those parts (and of Model Exchange and Scheduled Execution) exists
 * and returns fmi3Error with a logged reason. Types: Real is Float64, Integer Int32, an
 * Enumeration is reached with fmi3Get/SetInt64 (as FMI 3.0 prescribes), Boolean is Boolean. */
#include <string.h>

#include "fmi3_layer.h"
#include "fmu_core.h"

#define SNAPSHOT_MAGIC 0x334A5356u /* "VSJ3": an FMI 3.0 layer's state, not restorable by FMI 2.0 */
#define S(x) ((fmi3Status)(x))

/* The independent variable `time` has the value reference after the model's (xml_fmi3.py). */
static const Accessor FLOAT64 = {TYPE_BIT(VT_REAL), "Float64", C_DOUBLE, 1};
static const Accessor INT32 = {TYPE_BIT(VT_INTEGER), "Int32", C_INT32, 0};
static const Accessor INT64 = {TYPE_BIT(VT_ENUMERATION), "Int64 (Enumeration)", C_INT64, 0};
static const Accessor BOOLEAN = {TYPE_BIT(VT_BOOLEAN), "Boolean", C_BOOL, 0};

static void fmi3_logger(void *env, const char *instance, ModelStatus status, const char *category,
                        const char *message)
{
    const Fmi3Instance *fi = (const Fmi3Instance *)env;
    (void)instance; /* FMI 3.0's logger knows the instance by its environment */
    if (fi->log_message) fi->log_message(fi->env, (fmi3Status)status, category, message);
}

/* An instance on the stack that can log (through the host's logMessage) before it exists. */
static void prepare(Fmi3Instance *tmp, fmi3String name, fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                    fmi3LogMessageCallback logMessage)
{
    memset(tmp, 0, sizeof *tmp);
    tmp->env = env;
    tmp->log_message = logMessage;
    tmp->m.logger = fmi3_logger;
    tmp->m.logger_env = tmp;
    core_prepare(&tmp->m, name, loggingOn);
}

/* ---------------------------------------------------------------- general functions */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[])
{
    return S(core_set_debug_logging(c, on, n, cats, "fmi3SetDebugLogging"));
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference required[],
                                         size_t nRequired, fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    static const char fn[] = "fmi3InstantiateCoSimulation";
    Fmi3Instance tmp;
    (void)resources;
    (void)visible;
    (void)earlyReturnAllowed; /* fmi3DoStep never returns early, so either answer works */
    (void)required;
    (void)intermediateUpdate; /* providesIntermediateUpdate = false: never called */
    prepare(&tmp, name, loggingOn, env, logMessage);
    if (!core_name_ok(&tmp.m, name, fn)) return NULL;
    if (eventModeUsed) {
        fmu_log(&tmp.m, MODEL_ERROR, LOG_STATUS_ERROR,
                "%s: eventModeUsed = true, but %s has no event mode (hasEventMode = false)", fn, MODEL_NAME);
        return NULL;
    }
    if (nRequired > 0) {
        fmu_log(&tmp.m, MODEL_ERROR, LOG_STATUS_ERROR, "%s: %u required intermediate variables, but %s provides "
                "no intermediate update (providesIntermediateUpdate = false)", fn, (unsigned)nRequired, MODEL_NAME);
        return NULL;
    }
    return core_instantiate(&tmp.m, sizeof tmp, token, "instantiationToken", fn);
}

/* Only co-simulation: the other interface types are refused with a reason. */
static fmi3Instance refuse_interface(fmi3String name, fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                     fmi3LogMessageCallback logMessage, const char *fn)
{
    Fmi3Instance tmp;
    prepare(&tmp, name, loggingOn, env, logMessage);
    fmu_log(&tmp.m, MODEL_ERROR, LOG_STATUS_ERROR, "%s: %s supports Co-Simulation only", fn, MODEL_NAME);
    return NULL;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback logMessage)
{
#if MODEL_HAS_ME
    static const char fn[] = "fmi3InstantiateModelExchange";
    Fmi3Instance tmp;
    (void)resources;
    (void)visible;
    prepare(&tmp, name, loggingOn, env, logMessage);
    if (!core_name_ok(&tmp.m, name, fn)) return NULL;
    tmp.m.model_exchange = 1;
    return core_instantiate(&tmp.m, sizeof tmp, token, "instantiationToken", fn);
#else
    (void)token; (void)resources; (void)visible;
    return refuse_interface(name, loggingOn, env, logMessage, "fmi3InstantiateModelExchange");
#endif
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)token; (void)resources; (void)visible; (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    return refuse_interface(name, loggingOn, env, logMessage, "fmi3InstantiateScheduledExecution");
}

void fmi3FreeInstance(fmi3Instance c) { core_free(c, "fmi3FreeInstance"); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    (void)toleranceDefined;
    (void)tolerance; /* solver.tolerance is a parameter, so the tolerance is visible and recorded with the run */
    return S(core_setup_experiment(c, startTime, stopTimeDefined, stopTime, 1, "fmi3EnterInitializationMode"));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    return S(core_exit_initialization(c, "fmi3ExitInitializationMode"));
}

fmi3Status fmi3Terminate(fmi3Instance c) { return S(core_terminate(c, "fmi3Terminate")); }
fmi3Status fmi3Reset(fmi3Instance c) { return S(core_reset(c, "fmi3Reset")); }

/* ---------------------------------------------------------------- getting and setting values */

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv)
{
    return S(core_get(c, vr, n, v, nv, &FLOAT64, "fmi3GetFloat64"));
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[], size_t nv)
{
    return S(core_get(c, vr, n, v, nv, &INT32, "fmi3GetInt32"));
}

fmi3Status fmi3GetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int64 v[], size_t nv)
{
    return S(core_get(c, vr, n, v, nv, &INT64, "fmi3GetInt64"));
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Boolean v[], size_t nv)
{
    return S(core_get(c, vr, n, v, nv, &BOOLEAN, "fmi3GetBoolean"));
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv)
{
    return S(core_set(c, vr, n, v, nv, &FLOAT64, "fmi3SetFloat64"));
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 v[], size_t nv)
{
    return S(core_set(c, vr, n, v, nv, &INT32, "fmi3SetInt32"));
}

fmi3Status fmi3SetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int64 v[], size_t nv)
{
    return S(core_set(c, vr, n, v, nv, &INT64, "fmi3SetInt64"));
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Boolean v[], size_t nv)
{
    return S(core_set(c, vr, n, v, nv, &BOOLEAN, "fmi3SetBoolean"));
}

/* Types the models have no variables of: nothing to get or set (n = 0 is fine, anything else an error). */
#define NO_SUCH_GETTER(FN, CTYPE, TYPE_NAME)                                                               \
    fmi3Status FN(fmi3Instance c, const fmi3ValueReference vr[], size_t n, CTYPE v[], size_t nv)           \
    {                                                                                                      \
        (void)v;                                                                                           \
        (void)nv;                                                                                          \
        return S(core_no_such_type(c, GET_STATES, vr, n, TYPE_NAME, #FN));                                 \
    }
#define NO_SUCH_SETTER(FN, CTYPE, TYPE_NAME)                                                               \
    fmi3Status FN(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const CTYPE v[], size_t nv)     \
    {                                                                                                      \
        (void)v;                                                                                           \
        (void)nv;                                                                                          \
        return S(core_no_such_type(c, SET_STATES, vr, n, TYPE_NAME, #FN));                                 \
    }

NO_SUCH_GETTER(fmi3GetFloat32, fmi3Float32, "Float32")
NO_SUCH_GETTER(fmi3GetInt8, fmi3Int8, "Int8")
NO_SUCH_GETTER(fmi3GetUInt8, fmi3UInt8, "UInt8")
NO_SUCH_GETTER(fmi3GetInt16, fmi3Int16, "Int16")
NO_SUCH_GETTER(fmi3GetUInt16, fmi3UInt16, "UInt16")
NO_SUCH_GETTER(fmi3GetUInt32, fmi3UInt32, "UInt32")
NO_SUCH_GETTER(fmi3GetUInt64, fmi3UInt64, "UInt64")
NO_SUCH_GETTER(fmi3GetString, fmi3String, "String")
NO_SUCH_SETTER(fmi3SetFloat32, fmi3Float32, "Float32")
NO_SUCH_SETTER(fmi3SetInt8, fmi3Int8, "Int8")
NO_SUCH_SETTER(fmi3SetUInt8, fmi3UInt8, "UInt8")
NO_SUCH_SETTER(fmi3SetInt16, fmi3Int16, "Int16")
NO_SUCH_SETTER(fmi3SetUInt16, fmi3UInt16, "UInt16")
NO_SUCH_SETTER(fmi3SetUInt32, fmi3UInt32, "UInt32")
NO_SUCH_SETTER(fmi3SetUInt64, fmi3UInt64, "UInt64")
NO_SUCH_SETTER(fmi3SetString, fmi3String, "String")

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, size_t sizes[], fmi3Binary v[],
                         size_t nv)
{
    (void)sizes; (void)v; (void)nv;
    return S(core_no_such_type(c, GET_STATES, vr, n, "Binary", "fmi3GetBinary"));
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary v[], size_t nv)
{
    (void)sizes; (void)v; (void)nv;
    return S(core_no_such_type(c, SET_STATES, vr, n, "Binary", "fmi3SetBinary"));
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock v[])
{
    (void)v;
    return S(core_no_such_type(c, GET_STATES, vr, n, "Clock", "fmi3GetClock"));
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[])
{
    (void)v;
    return S(core_no_such_type(c, SET_STATES, vr, n, "Clock", "fmi3SetClock"));
}

/* ---------------------------------------------------------------- FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s) { return S(core_get_state(c, s, "fmi3GetFMUState")); }
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s) { return S(core_set_state(c, s, "fmi3SetFMUState")); }
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s) { return S(core_free_state(c, s, "fmi3FreeFMUState")); }

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size)
{
    return S(core_serialized_size(c, state, size, "fmi3SerializedFMUStateSize"));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte bytes[], size_t size)
{
    return S(core_serialize(c, state, bytes, size, SNAPSHOT_MAGIC, "fmi3SerializeFMUState"));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte bytes[], size_t size, fmi3FMUState *state)
{
    return S(core_deserialize(c, bytes, size, state, SNAPSHOT_MAGIC, "fmi3DeserializeFMUState"));
}

/* ---------------------------------------------------------------- stepping */

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime)
{
    ModelStatus status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!c) return fmi3Error;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime) {
        core_enter(c, ST_STEP_COMPLETE, "fmi3DoStep");
        return S(core_fail((ModelInstance *)c, "fmi3DoStep: an output argument (eventHandlingNeeded, "
                           "terminateSimulation, earlyReturn or lastSuccessfulTime) is NULL"));
    }
    status = core_do_step(c, t, h, "fmi3DoStep");
    /* No events, no request to stop, never an early return: the step ends where it was asked to,
     * or (failed) where the previous one ended. */
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = ((const ModelInstance *)c)->s.time;
    return S(status);
}

/* ---------------------------------------------------------------- not provided (see modelDescription.xml) */

#define UNSUPPORTED(FN) return S(core_unsupported(c, #FN))

#if MODEL_HAS_ME
fmi3Status fmi3EnterEventMode(fmi3Instance c) { return S(core_enter_event_mode(c, "fmi3EnterEventMode")); }
#else
fmi3Status fmi3EnterEventMode(fmi3Instance c) { UNSUPPORTED(fmi3EnterEventMode); }
#endif
fmi3Status fmi3EnterStepMode(fmi3Instance c) { UNSUPPORTED(fmi3EnterStepMode); }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { UNSUPPORTED(fmi3EnterConfigurationMode); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { UNSUPPORTED(fmi3ExitConfigurationMode); }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { UNSUPPORTED(fmi3EvaluateDiscreteStates); }
#if MODEL_HAS_ME
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c)
{
    return S(core_enter_continuous_time_mode(c, "fmi3EnterContinuousTimeMode"));
}
#else
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { UNSUPPORTED(fmi3EnterContinuousTimeMode); }
#endif

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n)
{
    (void)vr; (void)n;
    UNSUPPORTED(fmi3GetNumberOfVariableDependencies);
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t n)
{
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)n;
    UNSUPPORTED(fmi3GetVariableDependencies);
}

/* Directional and adjoint derivatives share one signature. */
#define UNSUPPORTED_DERIVATIVE(FN)                                                                              \
    fmi3Status FN(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,                        \
                  const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,     \
                  fmi3Float64 sensitivity[], size_t nSensitivity)                                               \
    {                                                                                                           \
        (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;                   \
        (void)sensitivity; (void)nSensitivity;                                                                  \
        UNSUPPORTED(FN);                                                                                        \
    }

UNSUPPORTED_DERIVATIVE(fmi3GetDirectionalDerivative)
UNSUPPORTED_DERIVATIVE(fmi3GetAdjointDerivative)

fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)vr; (void)n; (void)intervals; (void)qualifiers;
    UNSUPPORTED(fmi3GetIntervalDecimal);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)vr; (void)n; (void)counters; (void)resolutions; (void)qualifiers;
    UNSUPPORTED(fmi3GetIntervalFraction);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 shifts[])
{
    (void)vr; (void)n; (void)shifts;
    UNSUPPORTED(fmi3GetShiftDecimal);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)vr; (void)n; (void)counters; (void)resolutions;
    UNSUPPORTED(fmi3GetShiftFraction);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 intervals[])
{
    (void)vr; (void)n; (void)intervals;
    UNSUPPORTED(fmi3SetIntervalDecimal);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr; (void)n; (void)counters; (void)resolutions;
    UNSUPPORTED(fmi3SetIntervalFraction);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 shifts[])
{
    (void)vr; (void)n; (void)shifts;
    UNSUPPORTED(fmi3SetShiftDecimal);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)vr; (void)n; (void)counters; (void)resolutions;
    UNSUPPORTED(fmi3SetShiftFraction);
}

#if MODEL_HAS_ME
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    int again = 0, terminate = 0, defined = 0, changed = 0;
    double next = 0.0;
    ModelStatus st;
    if (!c) return fmi3Error;
    if (!discreteStatesNeedUpdate || !terminateSimulation || !nominalsOfContinuousStatesChanged ||
        !valuesOfContinuousStatesChanged || !nextEventTimeDefined || !nextEventTime)
        return S(core_fail((ModelInstance *)c, "fmi3UpdateDiscreteStates: an output argument is NULL"));
    st = core_update_discrete_states(c, &again, &terminate, &defined, &next, &changed, "fmi3UpdateDiscreteStates");
    *discreteStatesNeedUpdate = again ? fmi3True : fmi3False;
    *terminateSimulation = terminate ? fmi3True : fmi3False;
    *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = changed ? fmi3True : fmi3False;
    *nextEventTimeDefined = defined ? fmi3True : fmi3False;
    *nextEventTime = next;
    return S(st);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    int event = 0, terminate = 0;
    ModelStatus st;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!c) return fmi3Error;
    if (!enterEventMode || !terminateSimulation)
        return S(core_fail((ModelInstance *)c, "fmi3CompletedIntegratorStep: an output argument is NULL"));
    st = core_completed_integrator_step(c, &event, &terminate, "fmi3CompletedIntegratorStep");
    *enterEventMode = event ? fmi3True : fmi3False;
    *terminateSimulation = terminate ? fmi3True : fmi3False;
    return S(st);
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time) { return S(core_set_time(c, time, "fmi3SetTime")); }

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx)
{
    return S(core_set_states(c, x, nx, "fmi3SetContinuousStates"));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t nx)
{
    return S(core_get_derivatives(c, dx, nx, "fmi3GetContinuousStateDerivatives"));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t nz)
{
    return S(core_get_event_indicators(c, z, nz, "fmi3GetEventIndicators"));
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx)
{
    return S(core_get_states(c, x, nx, "fmi3GetContinuousStates"));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx)
{
    return S(core_get_nominals(c, x, nx, "fmi3GetNominalsOfContinuousStates"));
}

/* The counts are those of the model description: asked before initialization too. */
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nz)
{
    if (!core_enter(c, ANY_STATE, "fmi3GetNumberOfEventIndicators")) return fmi3Error;
    if (!nz) return S(core_fail((ModelInstance *)c, "fmi3GetNumberOfEventIndicators: nEventIndicators is NULL"));
    *nz = MODEL_N_EVENT_INDICATORS;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nx)
{
    if (!core_enter(c, ANY_STATE, "fmi3GetNumberOfContinuousStates")) return fmi3Error;
    if (!nx) return S(core_fail((ModelInstance *)c, "fmi3GetNumberOfContinuousStates: nContinuousStates is NULL"));
    *nx = MODEL_N_STATES;
    return fmi3OK;
}
#else
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    UNSUPPORTED(fmi3UpdateDiscreteStates);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    UNSUPPORTED(fmi3CompletedIntegratorStep);
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time)
{
    (void)time;
    UNSUPPORTED(fmi3SetTime);
}

/* Model Exchange's array functions: one shape, (instance, array, length). */
#define UNSUPPORTED_ARRAY(FN, ARRAY_TYPE)                  \
    fmi3Status FN(fmi3Instance c, ARRAY_TYPE x, size_t nx) \
    {                                                      \
        (void)x;                                           \
        (void)nx;                                          \
        UNSUPPORTED(FN);                                   \
    }

UNSUPPORTED_ARRAY(fmi3SetContinuousStates, const fmi3Float64 *)
UNSUPPORTED_ARRAY(fmi3GetContinuousStateDerivatives, fmi3Float64 *)
UNSUPPORTED_ARRAY(fmi3GetEventIndicators, fmi3Float64 *)
UNSUPPORTED_ARRAY(fmi3GetContinuousStates, fmi3Float64 *)
UNSUPPORTED_ARRAY(fmi3GetNominalsOfContinuousStates, fmi3Float64 *)

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nz)
{
    (void)nz;
    UNSUPPORTED(fmi3GetNumberOfEventIndicators);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nx)
{
    (void)nx;
    UNSUPPORTED(fmi3GetNumberOfContinuousStates);
}

#endif

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 orders[],
                                    fmi3Float64 v[], size_t nv)
{
    (void)vr; (void)n; (void)orders; (void)v; (void)nv;
    UNSUPPORTED(fmi3GetOutputDerivatives);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference, fmi3Float64 activationTime)
{
    (void)clockReference; (void)activationTime;
    UNSUPPORTED(fmi3ActivateModelPartition);
}
