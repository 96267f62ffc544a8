/* Static SCM-VSJ relations (paper Eqs. 20-29 with the corrected denominator l^3 + 3 L l^2),
 * shared by the plant and the controller so that the equations exist once. SI units. */
#ifndef VSJ_PHYSICS_H
#define VSJ_PHYSICS_H

typedef struct {
    double E, d_T, L, d_cube;   /* spring bar and central cube */
    double L0, L1, L2, L3;      /* crank slider */
    double C;                   /* derived by vsj_geometry_init */
} VsjGeometry;

/* Sets g->C = 3 E pi d_T^4 (L + d/2)^2 / 8, so that K = C cos(psi) / (l^3 + 3 L l^2). */
void vsj_geometry_init(VsjGeometry *g);
/* Both FMUs name their geometry parameters alike (spring.*, crank.*); v is a ModelVariables*. */
#define VSJ_GEOMETRY_FROM_PARAMETERS(g, v)                                                           \
    vsj_geometry_set((g), (v)->spring_E, (v)->spring_d_T, (v)->spring_L, (v)->spring_d_cube, (v)->crank_L0, \
                     (v)->crank_L1, (v)->crank_L2, (v)->crank_L3)
void vsj_geometry_set(VsjGeometry *g, double E, double d_T, double L, double d_cube, double L0, double L1, double L2,
                      double L3);
/* NULL when the crank range [lo, hi] is usable: lo < hi and l(theta_R) defined, within (0, L) and
 * increasing on it (Eq. 28 divides by L - l; the inversions need monotonicity). Else the reason. */
const char *vsj_check_crank_range(const VsjGeometry *g, double lo, double hi);
/* Eq. 27: effective length l(theta_R); optional derivative dl/dtheta_R. Returns NaN outside the
 * domain of Eq. 24 (|L3 - L1 cos theta_R| > L2). */
double vsj_length(const VsjGeometry *g, double theta_R, double *dl_dtheta);
/* Eq. 22: stiffness at length l and deflection psi; optional dK/dl. */
double vsj_stiffness(const VsjGeometry *g, double l, double psi, double *dK_dl);
/* Eq. 20 (both halves): spring torque. */
double vsj_spring_torque(const VsjGeometry *g, double l, double psi);
/* Potential energy of the spring bar, integral of Eq. 20 over psi; optional dU/dl. */
double vsj_spring_energy(const VsjGeometry *g, double l, double psi, double *dU_dl);
/* Eq. 28: clamp force for a joint torque of magnitude |T|. */
double vsj_clamp_force(const VsjGeometry *g, double l, double T);
/* Inverse of Eq. 22 for l > 0: the one positive root of l^3 + 3 L l^2 = C cos(psi) / K. */
double vsj_length_for_stiffness(const VsjGeometry *g, double K, double psi);
/* Inverse of Eq. 27 on [lo, hi], where l(theta_R) is monotonic; clamps to the interval ends. */
double vsj_angle_for_length(const VsjGeometry *g, double l, double lo, double hi);
/* Eqs. 22 and 27 composed: stiffness at crank angle theta_R and deflection psi; optional local
 * slope dK/dtheta_R = dK/dl * dl/dtheta_R (negative where l rises with theta_R). NaN outside the
 * domain of Eq. 24. */
double vsj_stiffness_at_angle(const VsjGeometry *g, double theta_R, double psi, double *dK_dtheta);

#endif
