/* Dormand-Prince RK5(4)7M (Dormand & Prince 1980, Hairer/Norsett/Wanner I, table 5.2) with the
 * usual PI-free step size controller. Events are located by re-taking the step from its start with
 * shorter sizes (Illinois regula falsi), which keeps the located state fifth-order accurate
 * without needing dense output. */
#include <math.h>
#include <string.h>

#include "ode.h"

static const double C2 = 1.0 / 5, C3 = 3.0 / 10, C4 = 4.0 / 5, C5 = 8.0 / 9;
static const double A21 = 1.0 / 5;
static const double A31 = 3.0 / 40, A32 = 9.0 / 40;
static const double A41 = 44.0 / 45, A42 = -56.0 / 15, A43 = 32.0 / 9;
static const double A51 = 19372.0 / 6561, A52 = -25360.0 / 2187, A53 = 64448.0 / 6561, A54 = -212.0 / 729;
static const double A61 = 9017.0 / 3168, A62 = -355.0 / 33, A63 = 46732.0 / 5247, A64 = 49.0 / 176,
                    A65 = -5103.0 / 18656;
static const double B1 = 35.0 / 384, B3 = 500.0 / 1113, B4 = 125.0 / 192, B5 = -2187.0 / 6784, B6 = 11.0 / 84;
static const double E1 = 71.0 / 57600, E3 = -71.0 / 16695, E4 = 71.0 / 1920, E5 = -17253.0 / 339200,
                    E6 = 22.0 / 525, E7 = -1.0 / 40;

typedef struct {
    double k[7][ODE_MAX_STATES];
    double tmp[ODE_MAX_STATES];
} Work;

/* One step of size h from (t, x) with k1 = f(t, x) given in w->k[0]; result in xn, k7 = f(t+h, xn). */
static void rk_step(OdeSolver *s, OdeRhs f, void *ctx, double t, const double *x, double h, Work *w, double *xn)
{
    int i, n = s->n;
    double (*k)[ODE_MAX_STATES] = w->k;
    for (i = 0; i < n; i++) w->tmp[i] = x[i] + h * A21 * k[0][i];
    f(ctx, t + C2 * h, w->tmp, k[1]);
    for (i = 0; i < n; i++) w->tmp[i] = x[i] + h * (A31 * k[0][i] + A32 * k[1][i]);
    f(ctx, t + C3 * h, w->tmp, k[2]);
    for (i = 0; i < n; i++) w->tmp[i] = x[i] + h * (A41 * k[0][i] + A42 * k[1][i] + A43 * k[2][i]);
    f(ctx, t + C4 * h, w->tmp, k[3]);
    for (i = 0; i < n; i++) w->tmp[i] = x[i] + h * (A51 * k[0][i] + A52 * k[1][i] + A53 * k[2][i] + A54 * k[3][i]);
    f(ctx, t + C5 * h, w->tmp, k[4]);
    for (i = 0; i < n; i++)
        w->tmp[i] = x[i] + h * (A61 * k[0][i] + A62 * k[1][i] + A63 * k[2][i] + A64 * k[3][i] + A65 * k[4][i]);
    f(ctx, t + h, w->tmp, k[5]);
    for (i = 0; i < n; i++)
        xn[i] = x[i] + h * (B1 * k[0][i] + B3 * k[2][i] + B4 * k[3][i] + B5 * k[4][i] + B6 * k[5][i]);
    f(ctx, t + h, xn, k[6]);
    s->n_rhs += 6;
}

static double error_norm(const OdeSolver *s, const double *x, const double *xn, double h, const Work *w)
{
    int i;
    double sum = 0.0;
    for (i = 0; i < s->n; i++) {
        const double (*k)[ODE_MAX_STATES] = w->k;
        double e = h * (E1 * k[0][i] + E3 * k[2][i] + E4 * k[3][i] + E5 * k[4][i] + E6 * k[5][i] + E7 * k[6][i]);
        double scale = s->atol[i] + s->rtol * fmax(fabs(x[i]), fabs(xn[i]));
        sum += (e / scale) * (e / scale);
    }
    return sqrt(sum / s->n);
}

static int all_finite(const double *v, int n)
{
    int i;
    for (i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* Smallest g_i over the events that fire between g0 and g1 (those with g0 >= 0 > g1 at the bracket end). */
static double watched_min(const int *armed, const double *g, int m, int *which)
{
    int i;
    double best = INFINITY;
    for (i = 0; i < m; i++) {
        if (armed[i] && g[i] < best) {
            best = g[i];
            *which = i;
        }
    }
    return best;
}

/* Locate the first event in (t, t+h]: returns tau in (0, h] with xe the state there and g(xe) < 0. */
static double locate(OdeSolver *s, OdeRhs f, OdeEvents g, void *ctx, double t, const double *x, double h,
                     const double *g0, const double *g1, Work *w, double *xe, int *which)
{
    int i, armed[ODE_MAX_EVENTS], side = 0, iter;
    double k1[ODE_MAX_STATES], gv[ODE_MAX_EVENTS];
    double a = 0.0, b = h, fa, fb;
    memcpy(k1, w->k[0], sizeof k1);
    for (i = 0; i < s->n_events; i++) armed[i] = g0[i] >= 0.0 && g1[i] < 0.0;
    fa = watched_min(armed, g0, s->n_events, which);
    fb = watched_min(armed, g1, s->n_events, which);
    /* xe holds the state at b (the end of the bracket, past the event) throughout. */
    for (iter = 0; iter < 200 && b - a > s->t_resolution; iter++) {
        double tau = b - fb * (b - a) / (fb - fa), fc;
        int w_idx = *which;
        double xc[ODE_MAX_STATES];
        if (!(tau > a && tau < b)) tau = 0.5 * (a + b);
        memcpy(w->k[0], k1, sizeof k1);
        rk_step(s, f, ctx, t, x, tau, w, xc);
        g(ctx, t + tau, xc, gv);
        fc = watched_min(armed, gv, s->n_events, &w_idx);
        if (fc < 0.0) {
            b = tau;
            fb = fc;
            *which = w_idx;
            memcpy(xe, xc, sizeof xc);
            if (side == -1) fa *= 0.5;
            side = -1;
        } else {
            a = tau;
            fa = fc;
            if (side == 1) fb *= 0.5;
            side = 1;
        }
    }
    return b;
}

OdeResult ode_advance(OdeSolver *s, OdeRhs f, OdeEvents g, void *ctx, double *t, double *x, double t_end,
                      int *event)
{
    Work w;
    double xn[ODE_MAX_STATES], g0[ODE_MAX_EVENTS], g1[ODE_MAX_EVENTS];
    long steps = 0;
    int i, have_k1 = 0;
    /* Without a usable proposal (first call, or only sub-resolution steps so far) try the whole interval. */
    if (!(s->h_next > 1e-15 * fmax(1.0, fabs(*t)))) s->h_next = t_end - *t;
    if (g && s->n_events > 0) {
        g(ctx, *t, x, g0);
        /* An event function already negative at the start is a pending event (two events located
         * in the same bracket, or a mode change that arms a condition that already holds): report
         * it at once, otherwise the ">= 0 to < 0" test below would never see it. */
        for (i = 0; i < s->n_events; i++) {
            if (g0[i] < 0.0) {
                *event = i;
                return ODE_EVENT;
            }
        }
    }
    while (*t < t_end) {
        double h = s->h_next, proposal = s->h_next, err;
        int last = 0;
        if (++steps > ODE_MAX_STEPS_PER_CALL) return ODE_FAIL_STEPS;
        if (h >= t_end - *t) {
            h = t_end - *t;
            last = 1;
        }
        if (h < 1e-15 * fmax(1.0, fabs(*t))) {
            /* An event located just before t_end can leave a remainder below the resolution of t:
             * there is nothing left to integrate (|x'| * 1e-15), so finish instead of failing. */
            if (last) {
                *t = t_end;
                break;
            }
            return ODE_FAIL_STEP;
        }
        if (!have_k1) {
            f(ctx, *t, x, w.k[0]);
            s->n_rhs++;
            have_k1 = 1;
            if (!all_finite(w.k[0], s->n)) return ODE_FAIL_NAN;
        }
        rk_step(s, f, ctx, *t, x, h, &w, xn);
        err = all_finite(xn, s->n) && all_finite(w.k[6], s->n) ? error_norm(s, x, xn, h, &w) : INFINITY;
        if (!(err <= 1.0)) {
            s->n_rejected++;
            s->h_next = h * (isfinite(err) ? fmax(0.2, 0.9 * pow(err, -0.2)) : 0.25);
            continue;
        }
        if (g && s->n_events > 0) {
            int fired = 0;
            g(ctx, *t + h, xn, g1);
            for (i = 0; i < s->n_events; i++) fired |= g0[i] >= 0.0 && g1[i] < 0.0;
            if (fired) {
                double tau = locate(s, f, g, ctx, *t, x, h, g0, g1, &w, xn, event);
                memcpy(x, xn, sizeof(double) * (size_t)s->n);
                *t = (tau == h && last) ? t_end : *t + tau;
                s->n_steps++;
                return ODE_EVENT;
            }
            memcpy(g0, g1, sizeof g0);
        }
        s->n_steps++;
        memcpy(x, xn, sizeof(double) * (size_t)s->n);
        memcpy(w.k[0], w.k[6], sizeof w.k[0]); /* first-same-as-last */
        *t = last ? t_end : *t + h;
        s->h_next = h * fmin(5.0, fmax(0.2, 0.9 * pow(fmax(err, 1e-10), -0.2)));
        /* A last step shortened to hit t_end says nothing against the longer proposal: keep it for
         * the next communication step instead of shrinking the step size at every communication point. */
        if (last && h < proposal) s->h_next = fmax(s->h_next, proposal);
    }
    return ODE_DONE;
}
