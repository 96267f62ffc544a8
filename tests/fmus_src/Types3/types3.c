/* Types3: an FMI 3.0 co-simulation test FMU for the master's tests (not a model of the joint): every FMI 3.0
 * scalar type but String and Binary is fed through, y_<t> = u_<t>, so a run shows how each type is
 * exchanged and recorded; the parameter terminate_time (value reference 200) makes fmi3DoStep ask to end
 * the run (terminateSimulation) with the step that passes it. The API functions it does not need are generated at build time as stubs that
 * return fmi3Error (tests/fmus_src/testfmus.py). All state lives in the instance. */
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

/* value references: u_<t> = 1..11, y_<t> = 101..111, in the order of the type list below */
enum { F64 = 0, F32, I8, U8, I16, U16, I32, U32, I64, U64, BOOL, N_TYPES };

typedef struct {
    double f64[2];
    float f32[2];
    int8_t i8[2];
    uint8_t u8[2];
    int16_t i16[2];
    uint16_t u16[2];
    int32_t i32[2];
    uint32_t u32[2];
    int64_t i64[2];
    uint64_t u64[2];
    bool b[2];
    double terminate_time;
} Types;

/* (type, slot: 0 = u, 1 = y) of a value reference; -1 if unknown */
static int decode(fmi3ValueReference vr, int *slot)
{
    if (vr >= 1 && vr <= N_TYPES) {
        *slot = 0;
        return (int)vr - 1;
    }
    if (vr >= 101 && vr <= 100 + N_TYPES) {
        *slot = 1;
        return (int)vr - 101;
    }
    return -1;
}

static void feed(Types *m)
{
    m->f64[1] = m->f64[0];
    m->f32[1] = m->f32[0];
    m->i8[1] = m->i8[0];
    m->u8[1] = m->u8[0];
    m->i16[1] = m->i16[0];
    m->u16[1] = m->u16[0];
    m->i32[1] = m->i32[0];
    m->u32[1] = m->u32[0];
    m->i64[1] = m->i64[0];
    m->u64[1] = m->u64[0];
    m->b[1] = m->b[0];
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean eventMode, fmi3Boolean earlyReturn,
                                         const fmi3ValueReference required[], size_t nRequired,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback update)
{
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)eventMode; (void)earlyReturn;
    (void)required; (void)nRequired; (void)env; (void)log; (void)update;
    {
        Types *m = (Types *)calloc(1, sizeof(Types));
        if (m) m->terminate_time = 1e300;
        return m;
    }
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[])
{
    (void)c; (void)on; (void)n; (void)cats;
    return fmi3OK;
}
fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDef, fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean stopDef, fmi3Float64 stop)
{
    (void)c; (void)tolDef; (void)tol; (void)t0; (void)stopDef; (void)stop;
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { feed((Types *)c); return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior, fmi3Boolean *event,
                      fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last)
{
    (void)noSetPrior;
    feed((Types *)c);
    *event = fmi3False;
    *terminate = t + h > ((Types *)c)->terminate_time + 1e-12;
    *early = fmi3False;
    *last = t + h;
    return fmi3OK;
}

#define ACCESS(TYPE, FIELD, CODE)                                                                              \
    fmi3Status fmi3Get##TYPE(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3##TYPE v[], size_t nv) \
    {                                                                                                          \
        size_t i;                                                                                              \
        int slot;                                                                                              \
        if (nv != n) return fmi3Error;                                                                         \
        for (i = 0; i < n; i++) {                                                                              \
            if (decode(vr[i], &slot) != CODE) return fmi3Error;                                                \
            v[i] = ((Types *)c)->FIELD[slot];                                                                  \
        }                                                                                                      \
        return fmi3OK;                                                                                         \
    }                                                                                                          \
    fmi3Status fmi3Set##TYPE(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3##TYPE v[],     \
                             size_t nv)                                                                        \
    {                                                                                                          \
        size_t i;                                                                                              \
        int slot;                                                                                              \
        if (nv != n) return fmi3Error;                                                                         \
        for (i = 0; i < n; i++) {                                                                              \
            if (decode(vr[i], &slot) != CODE || slot != 0) return fmi3Error;                                   \
            ((Types *)c)->FIELD[0] = v[i];                                                                     \
        }                                                                                                      \
        return fmi3OK;                                                                                         \
    }
fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv)
{
    size_t i;
    int slot;
    if (nv != n) return fmi3Error;
    for (i = 0; i < n; i++) {
        if (vr[i] == 200) v[i] = ((Types *)c)->terminate_time;
        else if (decode(vr[i], &slot) == F64) v[i] = ((Types *)c)->f64[slot];
        else return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv)
{
    size_t i;
    int slot;
    if (nv != n) return fmi3Error;
    for (i = 0; i < n; i++) {
        if (vr[i] == 200) ((Types *)c)->terminate_time = v[i];
        else if (decode(vr[i], &slot) == F64 && slot == 0) ((Types *)c)->f64[0] = v[i];
        else return fmi3Error;
    }
    return fmi3OK;
}

ACCESS(Float32, f32, F32)
ACCESS(Int8, i8, I8)
ACCESS(UInt8, u8, U8)
ACCESS(Int16, i16, I16)
ACCESS(UInt16, u16, U16)
ACCESS(Int32, i32, I32)
ACCESS(UInt32, u32, U32)
ACCESS(Int64, i64, I64)
ACCESS(UInt64, u64, U64)
ACCESS(Boolean, b, BOOL)
