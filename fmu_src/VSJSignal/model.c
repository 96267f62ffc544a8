/* VSJSignal: reference and disturbance signals (docs/signal.md is the specification of the random
 * mode; tests/test_signal.py reimplements it independently and compares bit for bit).
 * Random mode, per sample k at t_k = startTime + k Ts:
 *   g_k   = sum of 12 uniforms u = ((splitmix64() >> 11) + 0.5) 2^-53, minus 6   (mean 0, variance 1)
 *   x1    : x1_{k+1} = a x1_k + sqrt(1 - a^2) g_{k+1}                         (AR(1), unit variance)
 *   X     : X_{k+1}  = a X_k + b x1_k,  b = (1 - a^2) / sqrt(1 + a^2)          (unit variance)
 *   a     = exp(-2 pi fc Ts), fc = bandwidth / sqrt(sqrt(2) - 1)   (-3 dB of the cascade at bandwidth)
 * started from the stationary joint law of (x1, X), so the signal is stationary from t_0 on, and
 *   y(t)  = mean + sqrt(variance) (X_k + (t - t_k)/Ts (X_{k+1} - X_k)),  t_k <= t < t_{k+1}.
 * Only +, -, *, / and sqrt (correctly rounded in IEEE 754) touch the random path: exp is a fixed
 * Horner polynomial here, so the numbers do not depend on the platform's libm. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model_api.h"

#define TWO_PI 6.283185307179586
#define GRID_TOL 1e-6 /* a time within 1e-6 Ts of a sample instant is that instant */
/* Work cap of one doStep in random mode (docs/reliability.md): about 0.5 s of sampling. A step that
 * needs more samples is refused, so a call's time stays bounded whatever h/Ts. */
#define MAX_SAMPLES_PER_STEP 10000000.0
/* Sample indices up to 2^53: exact in a double, far from the long long limit. */
#define MAX_SAMPLE_INDEX 9007199254740992.0

static uint64_t splitmix64(uint64_t *state)
{
    uint64_t z = (*state += UINT64_C(0x9E3779B97F4A7C15));
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

/* Irwin-Hall(12): exactly mean 0 and variance 1 - 2^-106; the two low-passes average ~1/(2 pi fc Ts)
 * of them, which makes the output Gaussian to high accuracy (central limit theorem). */
static double normal(uint64_t *state)
{
    double g = 0.0;
    int i;
    for (i = 0; i < 12; i++) g += ((double)(splitmix64(state) >> 11) + 0.5) * 0x1p-53;
    return g - 6.0;
}

/* exp(-x) for 0 <= x <= 0.1 (guaranteed by model_check_parameters): Taylor series to x^17/17!,
 * whose truncation error is below 1e-30, evaluated by Horner's rule in a fixed order. */
static double exp_neg_small(double x)
{
    double r = 1.0;
    int n;
    for (n = 17; n >= 1; n--) r = 1.0 - x * r / (double)n;
    return r;
}

static void random_init(ModelInstance *inst)
{
    const ModelVariables *v = &inst->s.v;
    ModelInternal *m = &inst->s.x;
    double fc = v->bandwidth / sqrt(sqrt(2.0) - 1.0), a, c, x1, X;
    memset(m, 0, sizeof *m);
    m->rng = (uint64_t)(int64_t)v->seed;
    a = exp_neg_small(TWO_PI * fc * v->Ts);
    m->a = a;
    m->b = (1.0 - a * a) / sqrt(1.0 + a * a);
    m->s1 = sqrt(1.0 - a * a);
    c = a / sqrt(1.0 + a * a); /* stationary correlation of x1_k and X_k */
    x1 = normal(&m->rng);
    X = c * x1 + sqrt(1.0 - c * c) * normal(&m->rng);
    m->k = 0;
    m->X_k = X;
    m->X_next = a * X + m->b * x1;
    m->x1_next = a * x1 + m->s1 * normal(&m->rng);
}

static void random_advance(ModelInternal *m)
{
    double X = m->a * m->X_next + m->b * m->x1_next;
    m->x1_next = m->a * m->x1_next + m->s1 * normal(&m->rng);
    m->X_k = m->X_next;
    m->X_next = X;
    m->k++;
}

static ModelStatus random_value(ModelInstance *inst, double t, double *y)
{
    const ModelVariables *v = &inst->s.v;
    ModelInternal *m = &inst->s.x;
    double r = (t - inst->s.start_time) / v->Ts, frac;
    long long k;
    if (!(r > -MAX_SAMPLE_INDEX && r < MAX_SAMPLE_INDEX && r - (double)m->k <= MAX_SAMPLES_PER_STEP)) {
        fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR,
                "doStep: the step to t = %.17g s needs %.4g samples of the random signal (Ts = %g s), more than the "
                "cap of %.0f samples per doStep (or sample index %.4g beyond 2^53): use communication steps of at "
                "most %g s", t, r - (double)m->k, v->Ts, MAX_SAMPLES_PER_STEP, r, MAX_SAMPLES_PER_STEP * v->Ts);
        return MODEL_ERROR;
    }
    k = (long long)floor(r);
    frac = r - (double)k;
    if (frac > 1.0 - GRID_TOL) {
        k++;
        frac = 0.0;
    } else if (frac < GRID_TOL) {
        frac = 0.0;
    }
    while (m->k < k) random_advance(m);
    *y = v->mean + sqrt(v->variance) * (m->X_k + frac * (m->X_next - m->X_k));
    return MODEL_OK;
}

static ModelStatus value_at(ModelInstance *inst, double t, double *y)
{
    const ModelVariables *v = &inst->s.v;
    switch (v->mode) {
    case SignalShape_step:
        *y = v->offset + (t >= v->stepTime - 1e-9 * fmax(1.0, fabs(t)) ? v->stepHeight : 0.0);
        return MODEL_OK;
    case SignalShape_sine:
        *y = v->offset + v->amplitude * sin(TWO_PI * v->frequency * t + v->phase);
        return MODEL_OK;
    case SignalShape_random:
        return random_value(inst, t, y);
    default:
        *y = v->offset;
        return MODEL_OK;
    }
}

ModelStatus model_check_parameters(ModelInstance *inst)
{
    const ModelVariables *v = &inst->s.v;
    if (v->mode == SignalShape_random && !(v->bandwidth * v->Ts <= 0.01 * (1.0 + 1e-9))) {
        fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR,
                "parameters: bandwidth * Ts = %g * %g = %g must be <= 0.01 (at least 100 samples per 1/bandwidth, "
                "so that linear interpolation does not shape the spectrum): decrease Ts", v->bandwidth, v->Ts,
                v->bandwidth * v->Ts);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

ModelStatus model_initialize(ModelInstance *inst)
{
    if (inst->s.v.mode == SignalShape_random) random_init(inst);
    else memset(&inst->s.x, 0, sizeof inst->s.x);
    return value_at(inst, inst->s.time, &inst->s.v.y);
}

ModelStatus model_do_step(ModelInstance *inst, double h)
{
    return value_at(inst, inst->s.time + h, &inst->s.v.y);
}

/* Random mode only (the other modes keep no state): the filter coefficients are those of the
 * parameters, the samples finite and the sample index where the time puts it. */
ModelStatus model_check_state(const Snapshot *s, char *why, size_t n)
{
    const ModelInternal *m = &s->x;
    double fc, a, r;
    if (s->v.mode != SignalShape_random) return MODEL_OK;
    fc = s->v.bandwidth / sqrt(sqrt(2.0) - 1.0);
    a = exp_neg_small(TWO_PI * fc * s->v.Ts);
    if (m->a != a || m->b != (1.0 - a * a) / sqrt(1.0 + a * a) || m->s1 != sqrt(1.0 - a * a)) {
        snprintf(why, n, "filter coefficients do not match bandwidth and Ts");
        return MODEL_ERROR;
    }
    if (!isfinite(m->x1_next) || !isfinite(m->X_k) || !isfinite(m->X_next)) {
        snprintf(why, n, "random samples are not finite");
        return MODEL_ERROR;
    }
    r = (s->time - s->start_time) / s->v.Ts;
    if (!(r > -MAX_SAMPLE_INDEX && r < MAX_SAMPLE_INDEX) || (double)m->k < floor(r) - 1.0 ||
        (double)m->k > floor(r) + 2.0) {
        snprintf(why, n, "sample index %lld does not match time %.17g s (Ts %g s)", m->k, s->time, s->v.Ts);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

/* ---- Model Exchange: y is a function of time whose discontinuities (the step; the kinks of the random
 * signal at its sample instants) are time events. Between events the discrete state is held: step mode
 * keeps "stepped" in x.k (0 or 1; the random fields are unused in that mode and zero), random mode the two
 * samples X_k, X_next bracketing t (advanced only at the sample instants, by the event update). The
 * co-simulation path (model_do_step) is unchanged. ---- */

/* y at inst->s.time from the held discrete state */
static double me_value(const ModelInstance *inst)
{
    const ModelVariables *v = &inst->s.v;
    const ModelInternal *m = &inst->s.x;
    double t = inst->s.time, frac;
    switch (v->mode) {
    case SignalShape_step:
        return v->offset + (m->k ? v->stepHeight : 0.0);
    case SignalShape_sine:
        return v->offset + v->amplitude * sin(TWO_PI * v->frequency * t + v->phase);
    case SignalShape_random:
        frac = (t - inst->s.start_time) / v->Ts - (double)m->k;
        return v->mean + sqrt(v->variance) * (m->X_k + frac * (m->X_next - m->X_k));
    default:
        return v->offset;
    }
}

ModelStatus model_me_outputs(ModelInstance *inst)
{
    inst->s.v.y = me_value(inst);
    return MODEL_OK;
}

ModelStatus model_me_event(ModelInstance *inst, int *next_defined, double *next_time)
{
    const ModelVariables *v = &inst->s.v;
    ModelInternal *m = &inst->s.x;
    double t = inst->s.time;
    ModelStatus status;
    *next_defined = 0;
    switch (v->mode) {
    case SignalShape_step:
        /* the same instant as the co-simulation path's comparison */
        if (t >= v->stepTime - 1e-9 * fmax(1.0, fabs(t))) m->k = 1;
        if (!m->k) {
            *next_defined = 1;
            *next_time = v->stepTime;
        }
        break;
    case SignalShape_random:
        /* advance the samples to the one at or before t (a time within GRID_TOL Ts of an instant is it) */
        status = random_value(inst, t, &inst->s.v.y);
        if (status != MODEL_OK) return status;
        *next_defined = 1;
        *next_time = inst->s.start_time + (double)(m->k + 1) * v->Ts;
        return MODEL_OK;
    default:
        break;
    }
    inst->s.v.y = me_value(inst);
    return MODEL_OK;
}
