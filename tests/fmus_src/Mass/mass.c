/* Mass: a FMI 2.0 co-simulation test FMU, one mass of the master's two-mass oscillator (issue 20; not a model of the
 * joint): m x'' = F with the force F an input held over each communication step, integrated exactly for it
 * (x += v h + F h^2 / (2 m), v += F h / m), so that the only error of a co-simulation of it is the coupling's.
 * Outputs x and v depend on no input directly. Its state can be got, set and freed (the layer:
 * ../common/real_cs.c). */
#include "real_cs.h"

enum { VR_F = 0, VR_X, VR_V, VR_M, VR_X0, VR_V0, N_VR };

int model_n_vr(void) { return N_VR; }

void model_start(RealState *s) { s->real[VR_M] = 1.0; }

const char *model_set(RealState *s, unsigned vr, double v)
{
    if (vr != VR_F && vr != VR_M && vr != VR_X0 && vr != VR_V0) return "only F, m, x0 and v0 can be set";
    if (vr == VR_M && !(v > 0.0)) return "m must be > 0";
    s->real[vr] = v;
    if (vr == VR_X0) s->real[VR_X] = v; /* the start values: x and v until the first step */
    if (vr == VR_V0) s->real[VR_V] = v;
    return 0;
}

void model_outputs(RealState *s) { (void)s; }

void model_step(RealState *s, double t, double h)
{
    double a = s->real[VR_F] / s->real[VR_M];
    (void)t;
    s->real[VR_X] += s->real[VR_V] * h + 0.5 * a * h * h;
    s->real[VR_V] += a * h;
}
