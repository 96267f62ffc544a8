/* Spring: a FMI 2.0 co-simulation test FMU, the coupling of the master's two-mass oscillator (issue 20; not a model
 * of the joint): a spring k and damper d between two masses, f1 = k (x2 - x1) + d (v2 - v1) on mass 1 and
 * f2 = -f1 on mass 2, at once from its inputs (direct feed-through, declared in ModelStructure). Its state
 * (values and time) can be got, set and freed (the layer: ../common/real_cs.c). */
#include "real_cs.h"

enum { VR_X1 = 0, VR_V1, VR_X2, VR_V2, VR_F1, VR_F2, VR_K, VR_D, N_VR };

int model_n_vr(void) { return N_VR; }

void model_start(RealState *s) { s->real[VR_K] = 1.0; }

const char *model_set(RealState *s, unsigned vr, double v)
{
    if (vr == VR_F1 || vr == VR_F2) return "only x1, v1, x2, v2, k and d can be set";
    s->real[vr] = v;
    return 0;
}

void model_outputs(RealState *s)
{
    double *r = s->real;
    r[VR_F1] = r[VR_K] * (r[VR_X2] - r[VR_X1]) + r[VR_D] * (r[VR_V2] - r[VR_V1]);
    r[VR_F2] = -r[VR_F1];
}

void model_step(RealState *s, double t, double h) { (void)s; (void)t; (void)h; }
