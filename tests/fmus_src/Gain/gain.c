/* Gain: a FMI 2.0 co-simulation test FMU with direct feed-through, for the master's algebraic-loop tests (not a
 * model of the joint): y = k u + b + c t at every point (set an input and y follows at once, as a declared
 * `dependencies` of y on u says), clock = t (no feed-through). Its state (values and time) can be got, set and
 * freed (the layer: ../common/real_cs.c). */
#include "real_cs.h"

enum { VR_U = 0, VR_Y, VR_CLOCK, VR_K, VR_B, VR_C, N_VR };

int model_n_vr(void) { return N_VR; }

void model_start(RealState *s) { s->real[VR_K] = 1.0; }

const char *model_set(RealState *s, unsigned vr, double v)
{
    if (vr != VR_U && vr != VR_K && vr != VR_B && vr != VR_C) return "only u, k, b and c can be set";
    s->real[vr] = v;
    return 0;
}

void model_outputs(RealState *s)
{
    s->real[VR_Y] = s->real[VR_K] * s->real[VR_U] + s->real[VR_B] + s->real[VR_C] * s->time;
    s->real[VR_CLOCK] = s->time;
}

void model_step(RealState *s, double t, double h) { (void)s; (void)t; (void)h; }
