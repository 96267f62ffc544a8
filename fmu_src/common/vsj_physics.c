#include <math.h>
#include <stddef.h>

#include "vsj_physics.h"

#define PI 3.14159265358979323846

void vsj_geometry_init(VsjGeometry *g)
{
    double arm = g->L + 0.5 * g->d_cube;
    g->C = 3.0 * g->E * PI * pow(g->d_T, 4) * arm * arm / 8.0;
}

void vsj_geometry_set(VsjGeometry *g, double E, double d_T, double L, double d_cube, double L0, double L1, double L2,
                      double L3)
{
    g->E = E;
    g->d_T = d_T;
    g->L = L;
    g->d_cube = d_cube;
    g->L0 = L0;
    g->L1 = L1;
    g->L2 = L2;
    g->L3 = L3;
    vsj_geometry_init(g);
}

const char *vsj_check_crank_range(const VsjGeometry *g, double lo, double hi)
{
    int i;
    if (!(lo < hi)) return "crank.theta_R_min must be < crank.theta_R_max";
    for (i = 0; i <= 64; i++) {
        double d, l = vsj_length(g, lo + (hi - lo) * i / 64.0, &d);
        if (!(l > 0.0 && l < g->L))
            return "the crank geometry gives an effective length outside (0, spring.L) between the end stops";
        if (!(d > 0.0)) return "l(theta_R) must be defined and increasing between the crank end stops";
    }
    return NULL;
}

double vsj_length(const VsjGeometry *g, double theta_R, double *dl_dtheta)
{
    double s = (g->L3 - g->L1 * cos(theta_R)) / g->L2; /* sin(theta_L), Eq. 24 */
    double c, L4;
    if (!(fabs(s) < 1.0)) return NAN;
    c = sqrt(1.0 - s * s); /* cos(theta_L) */
    L4 = g->L1 * sin(theta_R) + g->L2 * c;
    if (dl_dtheta) {
        /* dL4/dtheta = L1 cos(theta) - L2 sin(theta_L) dtheta_L/dtheta, dtheta_L/dtheta = L1 sin(theta)/(L2 c) */
        double dL4 = g->L1 * cos(theta_R) - s * g->L1 * sin(theta_R) / c;
        *dl_dtheta = -dL4;
    }
    return g->L + 0.5 * g->d_cube - g->L0 - L4;
}

static double denominator(const VsjGeometry *g, double l, double *ddl)
{
    if (ddl) *ddl = 3.0 * l * l + 6.0 * g->L * l;
    return l * l * l + 3.0 * g->L * l * l;
}

double vsj_stiffness(const VsjGeometry *g, double l, double psi, double *dK_dl)
{
    double dd, den = denominator(g, l, &dd);
    double K = g->C * cos(psi) / den;
    if (dK_dl) *dK_dl = -K * dd / den;
    return K;
}

double vsj_spring_torque(const VsjGeometry *g, double l, double psi)
{
    return g->C * sin(psi) / denominator(g, l, NULL);
}

double vsj_spring_energy(const VsjGeometry *g, double l, double psi, double *dU_dl)
{
    double dd, den = denominator(g, l, &dd);
    /* 1 - cos(psi) = 2 sin^2(psi/2) avoids cancellation at small deflections. */
    double sh = sin(0.5 * psi);
    double U = g->C * 2.0 * sh * sh / den;
    if (dU_dl) *dU_dl = -U * dd / den;
    return U;
}

double vsj_clamp_force(const VsjGeometry *g, double l, double T)
{
    return fabs(T) * (2.0 * g->L + l) / (2.0 * (g->L + 0.5 * g->d_cube) * (g->L - l));
}

double vsj_length_for_stiffness(const VsjGeometry *g, double K, double psi)
{
    /* p(l) = l^3 + 3 L l^2 - q is increasing for l > 0 with p(0) = -q < 0: Newton from an upper
     * bound converges monotonically to the single positive root. */
    double q = g->C * cos(psi) / K;
    double l = fmax(cbrt(q), sqrt(q / (3.0 * g->L)));
    int i;
    if (!(q > 0.0) || !isfinite(q)) return NAN;
    for (i = 0; i < 60; i++) {
        double p = l * l * l + 3.0 * g->L * l * l - q;
        double dp = 3.0 * l * l + 6.0 * g->L * l;
        double step = p / dp;
        l -= step;
        if (fabs(step) <= 1e-15 * l) break;
    }
    return l;
}

double vsj_angle_for_length(const VsjGeometry *g, double l, double lo, double hi)
{
    double l_lo = vsj_length(g, lo, NULL), l_hi = vsj_length(g, hi, NULL);
    double a = lo, b = hi, th;
    int i, increasing = l_hi > l_lo;
    if (increasing ? l <= l_lo : l >= l_lo) return lo;
    if (increasing ? l >= l_hi : l <= l_hi) return hi;
    th = lo + (hi - lo) * (l - l_lo) / (l_hi - l_lo);
    /* Safeguarded Newton: keep a bracket [a, b] and fall back to bisection when Newton leaves it. */
    for (i = 0; i < 100; i++) {
        double d, r = vsj_length(g, th, &d) - l, next;
        if ((r < 0.0) == increasing) a = th; else b = th;
        next = (d != 0.0) ? th - r / d : 0.5 * (a + b);
        if (!(next > a && next < b)) next = 0.5 * (a + b);
        if (fabs(next - th) <= 1e-15 * fabs(th) || b - a <= 1e-15) {
            th = next;
            break;
        }
        th = next;
    }
    return th;
}

double vsj_stiffness_at_angle(const VsjGeometry *g, double theta_R, double psi, double *dK_dtheta)
{
    double dl = NAN, dK, l = vsj_length(g, theta_R, &dl);
    double K = vsj_stiffness(g, l, psi, &dK);
    if (dK_dtheta) *dK_dtheta = isnan(l) ? NAN : dK * dl;
    return K;
}
