/* FMI 2.0 co-simulation API (and Model Exchange for models with MODEL_HAS_ME): a thin translation onto fmu_core.c, which holds the call-sequence
 * checks, the variable checks and the FMU state (shared with fmi3_layer.c). This file keeps what
 * only FMI 2.0 has: its callbacks and printf-style logger, fmi2Type, setup-experiment and the
 * status queries. */
#include <string.h>

#include "fmi2_layer.h"
#include "fmu_core.h"

#define SNAPSHOT_MAGIC 0x324A5356u /* "VSJ2": format 2, with a checksum of the snapshot */
#define S(x) ((fmi2Status)(x))

/* Enumerations are reached with fmi2Get/SetInteger (FMI 2.0 section 3.2.2). */
static const Accessor REAL = {TYPE_BIT(VT_REAL), "Real", C_DOUBLE, 0};
static const Accessor INTEGER = {TYPE_BIT(VT_INTEGER) | TYPE_BIT(VT_ENUMERATION), "Integer", C_INT, 0};
static const Accessor BOOLEAN = {TYPE_BIT(VT_BOOLEAN), "Boolean", C_BOOL_INT, 0};

/* fmi2CallbackLogger takes a printf format: pass the finished message as one, with '%' escaped. */
static void fmi2_logger(void *env, const char *instance, ModelStatus status, const char *category,
                        const char *message)
{
    const Fmi2Instance *fi = (const Fmi2Instance *)env;
    char msg[2048];
    size_t i, j = 0;
    for (i = 0; message[i] && j + 2 < sizeof msg; i++) {
        if (message[i] == '%') msg[j++] = '%';
        msg[j++] = message[i];
    }
    msg[j] = '\0';
    fi->cb.logger(fi->cb.componentEnvironment, instance, (fmi2Status)status, category, msg);
}

/* ---------------------------------------------------------------- general functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[])
{
    return S(core_set_debug_logging(c, on, n, cats, "fmi2SetDebugLogging"));
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Fmi2Instance tmp;
    (void)resources;
    (void)visible;
    memset(&tmp, 0, sizeof tmp);
    if (cb) tmp.cb = *cb;
    tmp.m.logger = fmi2_logger;
    tmp.m.logger_env = &tmp;
    core_prepare(&tmp.m, name, loggingOn);
    if (!cb || !cb->logger) return NULL; /* FMI 2.0 requires a logger; without one nothing can be reported */
    if (!core_name_ok(&tmp.m, name, "fmi2Instantiate")) return NULL;
#if MODEL_HAS_ME
    if (type != fmi2CoSimulation && type != fmi2ModelExchange) {
        fmu_log(&tmp.m, MODEL_ERROR, LOG_STATUS_ERROR, "fmi2Instantiate: fmuType %d is neither fmi2ModelExchange nor "
                "fmi2CoSimulation", (int)type);
        return NULL;
    }
    tmp.m.model_exchange = type == fmi2ModelExchange;
#else
    if (type != fmi2CoSimulation) {
        fmu_log(&tmp.m, MODEL_ERROR, LOG_STATUS_ERROR, "fmi2Instantiate: %s supports fmi2CoSimulation only", MODEL_NAME);
        return NULL;
    }
#endif
    return core_instantiate(&tmp.m, sizeof tmp, guid, "GUID", "fmi2Instantiate");
}

void fmi2FreeInstance(fmi2Component c) { core_free(c, "fmi2FreeInstance"); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop)
{
    (void)tolDefined;
    (void)tol; /* solver.tolerance is a parameter, so the tolerance is visible and recorded with the run */
    return S(core_setup_experiment(c, start, stopDefined, stop, 0, "fmi2SetupExperiment"));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return S(core_enter_initialization(c, "fmi2EnterInitializationMode"));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return S(core_exit_initialization(c, "fmi2ExitInitializationMode"));
}

fmi2Status fmi2Terminate(fmi2Component c) { return S(core_terminate(c, "fmi2Terminate")); }
fmi2Status fmi2Reset(fmi2Component c) { return S(core_reset(c, "fmi2Reset")); }

/* ---------------------------------------------------------------- getting and setting values */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    return S(core_get(c, vr, n, value, n, &REAL, "fmi2GetReal"));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[])
{
    return S(core_get(c, vr, n, value, n, &INTEGER, "fmi2GetInteger"));
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[])
{
    return S(core_get(c, vr, n, value, n, &BOOLEAN, "fmi2GetBoolean"));
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[])
{
    (void)value;
    return S(core_no_such_type(c, GET_STATES, vr, n, "String", "fmi2GetString"));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    return S(core_set(c, vr, n, value, n, &REAL, "fmi2SetReal"));
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[])
{
    return S(core_set(c, vr, n, value, n, &INTEGER, "fmi2SetInteger"));
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[])
{
    return S(core_set(c, vr, n, value, n, &BOOLEAN, "fmi2SetBoolean"));
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[])
{
    (void)value;
    return S(core_no_such_type(c, SET_STATES, vr, n, "String", "fmi2SetString"));
}

/* ---------------------------------------------------------------- FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    return S(core_get_state(c, state, "fmi2GetFMUstate"));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    return S(core_set_state(c, state, "fmi2SetFMUstate"));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    return S(core_free_state(c, state, "fmi2FreeFMUstate"));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    return S(core_serialized_size(c, state, size, "fmi2SerializedFMUstateSize"));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    return S(core_serialize(c, state, (unsigned char *)bytes, size, SNAPSHOT_MAGIC, "fmi2SerializeFMUstate"));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    return S(core_deserialize(c, (const unsigned char *)bytes, size, state, SNAPSHOT_MAGIC,
                              "fmi2DeSerializeFMUstate"));
}

/* ---------------------------------------------------------------- unsupported optional features */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return S(core_unsupported(c, "fmi2GetDirectionalDerivative"));
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)n; (void)order; (void)value;
    return S(core_unsupported(c, "fmi2SetRealInputDerivatives"));
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)n; (void)order; (void)value;
    return S(core_unsupported(c, "fmi2GetRealOutputDerivatives"));
}

fmi2Status fmi2CancelStep(fmi2Component c) { return S(core_unsupported(c, "fmi2CancelStep")); }

/* ---------------------------------------------------------------- stepping */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    (void)noSetPrior;
    return S(core_do_step(c, t, h, "fmi2DoStep"));
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s;
    (void)value;
    if (!core_query(c, STATUS_STATES, "fmi2GetStatus")) return fmi2Error;
    return fmi2Discard; /* fmi2DoStep is synchronous: there is never a pending status to report */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    ModelInstance *inst = core_query(c, STATUS_STATES, "fmi2GetRealStatus");
    if (!inst) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || !value) return fmi2Discard;
    *value = inst->s.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    if (!core_query(c, STATUS_STATES, "fmi2GetIntegerStatus")) return fmi2Error;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (!core_query(c, STATUS_STATES, "fmi2GetBooleanStatus")) return fmi2Error;
    if (s != fmi2Terminated || !value) return fmi2Discard;
    *value = fmi2False; /* the model never requests the end of the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    if (!core_query(c, STATUS_STATES, "fmi2GetStringStatus")) return fmi2Error;
    return fmi2Discard;
}

#if MODEL_HAS_ME
/* ---------------------------------------------------------------- Model Exchange */

fmi2Status fmi2EnterEventMode(fmi2Component c) { return S(core_enter_event_mode(c, "fmi2EnterEventMode")); }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    int again = 0, terminate = 0, defined = 0, changed = 0;
    double next = 0.0;
    ModelStatus st;
    if (!c) return fmi2Error;
    if (!info) return S(core_fail((ModelInstance *)c, "fmi2NewDiscreteStates: eventInfo is NULL"));
    st = core_update_discrete_states(c, &again, &terminate, &defined, &next, &changed, "fmi2NewDiscreteStates");
    info->newDiscreteStatesNeeded = again ? fmi2True : fmi2False;
    info->terminateSimulation = terminate ? fmi2True : fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = defined ? fmi2True : fmi2False;
    info->nextEventTime = next;
    return S(st);
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    return S(core_enter_continuous_time_mode(c, "fmi2EnterContinuousTimeMode"));
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior, fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    int event = 0, terminate = 0;
    ModelStatus st;
    (void)noSetPrior;
    if (!c) return fmi2Error;
    if (!enterEventMode || !terminateSimulation)
        return S(core_fail((ModelInstance *)c, "fmi2CompletedIntegratorStep: an output argument is NULL"));
    st = core_completed_integrator_step(c, &event, &terminate, "fmi2CompletedIntegratorStep");
    *enterEventMode = event ? fmi2True : fmi2False;
    *terminateSimulation = terminate ? fmi2True : fmi2False;
    return S(st);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) { return S(core_set_time(c, time, "fmi2SetTime")); }

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    return S(core_set_states(c, x, nx, "fmi2SetContinuousStates"));
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx)
{
    return S(core_get_derivatives(c, dx, nx, "fmi2GetDerivatives"));
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz)
{
    return S(core_get_event_indicators(c, z, nz, "fmi2GetEventIndicators"));
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    return S(core_get_states(c, x, nx, "fmi2GetContinuousStates"));
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    return S(core_get_nominals(c, x, nx, "fmi2GetNominalsOfContinuousStates"));
}
#endif
