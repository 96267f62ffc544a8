/* VSJStiffnessController: paper Fig. 17 / Eqs. 31-32 in consistent units (docs/controller.md).
 * Every sample instant t_k = startTime + k Ts (k an integer, so no drift) executes, in mode 1:
 *   K_t       = K_ref limited to [K(l(theta_max), psi), K(l(theta_min), psi)]
 *   l_ref     = root of Eq. 22 for K_t at the measured psi            (Eq. 31)
 *   theta_ref = Eq. 27 inverted for l_ref on [theta_min, theta_max]    (feed-forward, e_l of Eq. 32)
 *   e_K       = K_t - K(l(theta_R), psi)                               (feedback, e_K of Eq. 32)
 *   delta    += Ts corr.k e_K / (dK/dtheta_R)                         (e_K converted to an angle)
 *   set       = theta_ref + delta;  e_theta = set - theta_R            (e_theta of Eq. 32)
 * (mode 2: set = theta_R_cmd) and then a discrete PID (derivative on c set - theta_R, filtered),
 * saturation at +-tauMax and conditional-integration anti-windup gives tau_R.
 * Sensors and timing: psi and theta_R are read through encoders (nearest count, psiSensor.counts and
 * thetaSensor.counts; 0 = ideal), and the torque computed at sample k is output from sample
 * k + delaySamples on (0 before the first computed torque arrives). slewRate > 0 limits how fast the set
 * point moves (from sample 1 on), so that a speed-limited drive is not asked for more than it can give.
 * Backlash (adjGear.backlash, or its estimate with est.backlash): the crank is estimated behind the play from
 * the motor-side measurement (a play operator) for K and the feed-forward, and the set point leads by half the
 * play in the demanded direction; the PID still closes on the measured angle (docs/controller.md 7.8).
 * Timing convention: the sample at t_k reads the inputs present at t_k and its outputs are reported at
 * every communication point in (t_k, t_k+1]; a doStep(t, h) executes the instants in [t, t + h). */
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model_api.h"

#define RAD2DEG 57.29577951308232
#define TWO_PI 6.283185307179586
/* Work cap of one doStep (docs/reliability.md): about 1 s of sampling. */
#define MAX_SAMPLES_PER_STEP 1000000L
/* Largest backlash (rad) the estimate reports: adjGear.backlash's max in model.toml. */
#define BACKLASH_MAX 0.2

static ModelStatus cap_exceeded(ModelInstance *inst, double h);

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* An encoder of `counts` per revolution of a shaft turning `ratio` times per revolution of the measured
 * angle reports the nearest count; counts = 0 is an ideal sensor (the value passes unchanged, bit for bit). */
static double encoder(double x, int counts, double ratio)
{
    double res;
    if (counts <= 0) return x;
    res = TWO_PI / ((double)counts * ratio);
    return res * floor(x / res + 0.5);
}

/* ---- modes beyond the paper (docs/controller.md section 7): reference-motion feed-forward and the
 * online stiffness-scale estimate. State in ModelInternal (ffw_*, est_*), plain data like the rest. */

/* Crank speed and acceleration that the reference demands: backward differences of theta_R_ref, each
 * through a first-order low-pass of time constant ff.Tf (backward Euler). The first sample has no past. */
static void reference_motion(const ModelVariables *v, ModelInternal *m, double theta_ref, int first)
{
    double a = v->Ts / (v->ff_Tf + v->Ts), w_prev = m->ffw_w;
    if (first) {
        m->ffw_theta = theta_ref;
        m->ffw_w = m->ffw_a = 0.0;
        return;
    }
    m->ffw_w += a * ((theta_ref - m->ffw_theta) / v->Ts - m->ffw_w);
    m->ffw_a += a * ((m->ffw_w - w_prev) / v->Ts - m->ffw_a);
    m->ffw_theta = theta_ref;
}

/* The sign of the demanded crank speed w, linear within +-ff.wSmooth (so that what it switches does not chatter
 * around a reversal); the plain sign when ff.wSmooth = 0. */
static double demanded_direction(const ModelVariables *v, double w)
{
    return v->ff_wSmooth > 0.0 ? clamp(w / v->ff_wSmooth, -1.0, 1.0) : (w > 0.0) - (w < 0.0);
}

/* The crank angle behind a gear backlash of total width b, from the angle th measured at the motor: the crank
 * moves only when the motor pushes it from one side of the play (the clamp friction holds it otherwise, as in
 * VSJPlant), so it stays within b/2 of the measurement and is dragged along at that distance: a play operator
 * on *crank. It starts centred, as the plant's motor does. b = 0 returns the measurement unchanged. */
static double behind_play(double *crank, double th, double b, int first)
{
    double half = 0.5 * b;
    *crank = first || !(half > 0.0) ? th : clamp(*crank, th - half, th + half);
    return *crank;
}

/* The backlash the controller works with: its estimate (est.backlash, mode stiffnessEst) or adjGear.backlash. */
static double backlash_in_use(const ModelVariables *v, const ModelInternal *m)
{
    return v->mode == ControlMode_stiffnessEst && v->est_backlash ? m->est_b : v->adjGear_backlash;
}

/* Which side of a play of width b the motor touches, for the crank `crank` behind it: +1 pushing the crank
 * towards larger angles (the crank b/2 behind the measurement th), -1 the other way, 0 inside the play. */
static int contact_side(double crank, double th, double b)
{
    /* th - (th - b/2) is b/2 only to the rounding of th */
    double gap = th - crank, half = 0.5 * b, tol = 8.0 * DBL_EPSILON * fabs(th);
    return gap >= half - tol ? 1 : (gap <= -half + tol ? -1 : 0);
}

/* Motor torque that moves the crank as the reference does (Eq. 30 of the adjustment drive seen from the
 * motor shaft): inertia and damping at the crank, J = J_R N_R and B = B_R N_R (ff.J, ff.B), plus the clamp
 * friction 2 T_f / (N_R eta_R), T_f = f F_B(|T_J|, l) L3 (Eqs. 28-29), signed by the demanded speed w
 * (linear within +-ff.wSmooth, so the feed-forward does not chatter around a reversal). */
static double feedforward_torque(const ModelVariables *v, const VsjGeometry *g, double l, double dl, double T_J,
                                 double react, double w, double acc)
{
    double lever = v->ff_lever == FrictionLever_kinematic ? fabs(dl) : g->L3;
    double T_f = v->ff_f * vsj_clamp_force(g, l, T_J) * lever;
    double dir = demanded_direction(v, w);
    double tau = v->ff_J * acc + v->ff_B * w + dir * 2.0 * T_f / (v->adjGear_ratio * v->ff_eta);
    if (v->ff_reaction) {
        /* The reaction reaches the motor through the gearbox against the power flow: times eta where it helps
         * the motion (it back-drives), divided by eta where the motor works against it. Blended over the same
         * +-ff.wSmooth as the friction, so that the torque does not jump at a reversal. */
        double mid = 0.5 * (1.0 / v->ff_eta + v->ff_eta), half = 0.5 * (1.0 / v->ff_eta - v->ff_eta);
        double helps = (react > 0.0) - (react < 0.0);
        tau -= react / v->adjGear_ratio * (mid - dir * helps * half);
    }
    return tau;
}

/* The driver's current loop makes the delivered torque a first-order lag, time constant T_c = 1 / (2 pi f_c),
 * behind the zero-order-held command. Over a sample with command u and delivered torque tau_k at its start the
 * delivered torque is u + (tau_k - u) exp(-t / T_c): its mean over the sample is u + (tau_k - u) beta,
 * beta = (T_c / Ts) (1 - a), a = exp(-Ts / T_c), and it ends at u + (tau_k - u) a. The command whose mean is the
 * torque `want` the controller computed is therefore u = (want - beta tau_k) / (1 - beta), clipped at +-tauMax
 * (the driver's current limit); tau_k is the controller's own model of the delivered torque, advanced from its
 * past commands (nothing of the plant is read). The driver starts settled on the first command. */
static double current_loop_compensation(const ModelVariables *v, ModelInternal *m, double want, int first)
{
    double Tc, a, beta, u;
    if (!(v->ff_currentLoopBandwidth > 0.0)) return want;
    if (first) {
        m->drv_tau = want;
        return want;
    }
    Tc = 1.0 / (TWO_PI * v->ff_currentLoopBandwidth);
    a = exp(-v->Ts / Tc);
    beta = Tc / v->Ts * (1.0 - a);
    u = clamp((want - beta * m->drv_tau) / (1.0 - beta), -v->tauMax, v->tauMax);
    m->drv_tau = u + (m->drv_tau - u) * a;
    return u;
}

/* est.backlash: the line of estimate_scale with a third unknown gamma = c (b - b0), b0 = adjGear.backlash. Where
 * the motor touches the crank on side s (+1 pushing it towards larger angles), a backlash b puts the crank
 * (b - b0)/2 further behind the measurement than the crank estimate behind b0, so the model torque there changes
 * by X gamma, X = -s dT/dtheta / 2 at that estimate: linear in b - b0 to about 1.5 % of the correction per degree
 * (K's slope changes by some 3 % per degree). The prior is b ~ b0 +- est.backlashPrior. Unknowns (c, o, gamma),
 * o fixed at 0 without an offset prior. A bound reached by c ([est.cMin, est.cMax]) or by b ([0, 0.2] rad) fixes
 * that unknown there and the rest are solved again. Normal equations, W the priors' weights:
 *   [S_TT + W_c  S_T        S_TX       ] [c]   [S_Ty + W_c]
 *   [S_T         S_1 + W_o  S_X        ] [o] = [S_y       ]
 *   [S_TX        S_X        S_XX + W_b ] [g]   [S_Xy      ]
 * positive definite through the priors, so elimination without pivoting is safe. */
static void solve_normal(double A[3][3], const double r[3], const int free_[3], double x[3])
{
    double M[3][4];
    int idx[3], n = 0, i, j, k;
    for (i = 0; i < 3; i++)
        if (free_[i]) idx[n++] = i;
    for (i = 0; i < n; i++) {
        M[i][n] = r[idx[i]];
        for (j = 0; j < 3; j++)
            if (!free_[j]) M[i][n] -= A[idx[i]][j] * x[j];
        for (j = 0; j < n; j++) M[i][j] = A[idx[i]][idx[j]];
    }
    for (k = 0; k < n; k++)
        for (i = k + 1; i < n; i++) {
            double f = M[i][k] / M[k][k];
            for (j = k; j <= n; j++) M[i][j] -= f * M[k][j];
        }
    for (i = n - 1; i >= 0; i--) {
        double acc = M[i][n];
        for (j = i + 1; j < n; j++) acc -= M[i][j] * x[idx[j]];
        x[idx[i]] = acc / M[i][i];
    }
}

static void solve_with_backlash(const ModelVariables *v, ModelInternal *m)
{
    double W_c = 1.0 / (v->est_cPrior * v->est_cPrior), W_b = 1.0 / (v->est_backlashPrior * v->est_backlashPrior);
    double W_o = v->est_offsetPrior > 0.0 ? 1.0 / (v->est_offsetPrior * v->est_offsetPrior) : 0.0;
    double A[3][3] = {{m->est_STT + W_c, m->est_ST, m->est_STX},
                      {m->est_ST, m->est_S1 + W_o, m->est_SX},
                      {m->est_STX, m->est_SX, m->est_SXX + W_b}};
    double r[3] = {m->est_STy + W_c, m->est_Sy, m->est_SXy}, x[3] = {1.0, 0.0, 0.0};
    double b0 = v->adjGear_backlash, b = b0;
    int free_[3] = {1, v->est_offsetPrior > 0.0, 1}, pass;
    for (pass = 0; pass < 3; pass++) {
        int again = 0;
        solve_normal(A, r, free_, x);
        if (free_[0] && !(x[0] >= v->est_cMin && x[0] <= v->est_cMax)) {
            x[0] = clamp(isfinite(x[0]) ? x[0] : 1.0, v->est_cMin, v->est_cMax);
            free_[0] = 0;
            again = 1;
        }
        if (free_[2]) {
            b = b0 + x[2] / x[0];
            if (!(b >= 0.0 && b <= BACKLASH_MAX)) {
                b = clamp(isfinite(b) ? b : b0, 0.0, BACKLASH_MAX);
                free_[2] = 0;
                again = 1;
            }
        }
        if (!free_[2]) x[2] = x[0] * (b - b0); /* with b fixed, gamma moves with c */
        if (!again) break;
    }
    m->est_c = clamp(x[0], v->est_cMin, v->est_cMax);
    m->est_o = x[1];
    m->est_b = clamp(b, 0.0, BACKLASH_MAX);
}

/* Scale c of the real stiffness against the controller's model, K_real = c K_model(l, psi), and the offset o of
 * the torque sensor, tau_J = c T_model(l, psi) + o + noise, from the measured joint torque tau_J and the psi
 * encoder (docs/controller.md 7.2).
 * Where: a quantized psi says little while it stays on one count (the error is up to half a count, about 20 % of
 * psi at 2 N.m and 2000 N.m/rad with 14 bits, and it does not average out while psi is steady). But when the
 * reading moves to the next count, the true psi has just crossed the edge between the two counts, a known angle
 * psi_b: such an edge event gives tau_J at a known psi. An event is accepted only if tau_J changed by less than
 * est.tol (relative, default 10 %) over the sample, so that the torque at the crossing is known that well, and
 * only if |psi_b| >= est.psiMin (an unloaded joint gives no information). With an ideal psi sensor (counts 0)
 * every sample is an event at the measured psi.
 * How: (c, o) is the weighted least-squares line through the events (T_model,b, tau_b): an offset is the line's
 * intercept, so it does not bias the slope c (a ratio tau / T_model would be off by o / tau). Each event is
 * weighed by the inverse variance of its torque, w = 1 / (est.sigma^2 / 2 + dtau^2 / 12): the sensor's noise
 * averaged over two samples, and the crossing anywhere in a sample over which tau_J changed by dtau. The
 * weights decay as exp(-age / est.T), long against the event spacing, so that noise averages out (scale and
 * offset are constants of joint and sensor). Two priors, never forgotten, keep the line defined when the torque
 * does not vary (a line through one point): c ~ 1 +- est.cPrior (the model), o ~ 0 +- est.offsetPrior (the
 * sensor's zero-offset spec). est.offsetPrior = 0 fixes o = 0 (the ratio estimate). Normal equations of
 * sum w (tau_b - c T_b - o)^2 + (c - 1)^2 / cPrior^2 + o^2 / offsetPrior^2, with S_x = sum w x:
 *   [S_TT + 1/cPrior^2   S_T                    ] [c]   [S_Ty + 1/cPrior^2]
 *   [S_T                 S_1 + 1/offsetPrior^2  ] [o] = [S_y              ]
 * Without events (joint at rest, or psi steady) nothing changes: c and o are held. */
static int estimate_scale(const ModelVariables *v, ModelInternal *m, const VsjGeometry *g, double l, double th,
                          int side, double psi, double t_k)
{
    double q = v->psiSensor_counts > 0 ? TWO_PI / (double)v->psiSensor_counts : 0.0;
    double n = q > 0.0 ? floor(psi / q + 0.5) : 0.0, psi_b = psi, tau_b = v->tau_J, T_b, lambda;
    double var_b = v->est_sigma * v->est_sigma, w, W_c, W_o, a11, a12, a22, b1, b2, det, X = 0.0;
    int first = !m->est_started, event = q == 0.0;
    if (!first && q > 0.0 && fabs(n - m->est_count) == 1.0) {
        double dtau = v->tau_J - m->est_tau;
        psi_b = 0.5 * (n + m->est_count) * q;
        tau_b = 0.5 * (v->tau_J + m->est_tau);
        event = fabs(dtau) <= v->est_tol * fabs(tau_b - m->est_o);
        /* the crossing lies anywhere in the sample: tau at the crossing is tau_b +- dtau / 2, uniform (variance
         * dtau^2 / 12); the sensor's noise is averaged over the two samples (variance sigma^2 / 2) */
        var_b = 0.5 * v->est_sigma * v->est_sigma + dtau * dtau / 12.0;
    }
    /* The crossing lies between the two samples, and so does the crank: the model's torque at the edge is taken
     * at the mean of the two samples' lengths (at 1 rad/s of crank speed l changes K by some 0.2 % per sample, so
     * the length of one end biases every event by half that, with the sign of the crank's motion). */
    T_b = first || q == 0.0 ? vsj_spring_torque(g, l, psi_b)
                            : 0.5 * (vsj_spring_torque(g, l, psi_b) + vsj_spring_torque(g, m->est_l, psi_b));
    if (v->est_backlash) {
        /* X = dT/dgamma (see solve_with_backlash); where the motor is not surely touching the crank, where the
         * crank is is not known and the event is not used */
        const double e = 1e-6;
        if (side == 0) event = 0;
        X = -0.5 * side * (vsj_spring_torque(g, vsj_length(g, th + e, NULL), psi_b) -
                           vsj_spring_torque(g, vsj_length(g, th - e, NULL), psi_b)) / (2.0 * e);
    }
    m->est_started = 1;
    m->est_count = n;
    m->est_tau = v->tau_J;
    m->est_l = l;
    if (!event || fabs(psi_b) < v->est_psiMin || !(fabs(T_b) > 0.0) || !isfinite(tau_b)) return 0;
    /* A torque of the wrong sign (or none) at a clear deflection is not a measurement: most likely tau_J
     * is not connected. Ignored, and reported to the caller. */
    if (!((tau_b - m->est_o) * T_b > 0.0)) return 1;
    /* each event weighed by the inverse variance of its torque; the sums forget with est.T */
    lambda = m->est_events > 0 ? exp(-(t_k - m->est_t) / v->est_T) : 0.0;
    w = 1.0 / fmax(var_b, 1e-12);
    m->est_S1 = lambda * m->est_S1 + w;
    m->est_ST = lambda * m->est_ST + w * T_b;
    m->est_STT = lambda * m->est_STT + w * T_b * T_b;
    m->est_Sy = lambda * m->est_Sy + w * tau_b;
    m->est_STy = lambda * m->est_STy + w * T_b * tau_b;
    m->est_t = t_k;
    m->est_events++;
    if (v->est_backlash) {
        m->est_SX = lambda * m->est_SX + w * X;
        m->est_SXX = lambda * m->est_SXX + w * X * X;
        m->est_STX = lambda * m->est_STX + w * T_b * X;
        m->est_SXy = lambda * m->est_SXy + w * X * tau_b;
        solve_with_backlash(v, m);
        return 0;
    }
    W_c = 1.0 / (v->est_cPrior * v->est_cPrior);
    a11 = m->est_STT + W_c;
    b1 = m->est_STy + W_c;
    if (v->est_offsetPrior > 0.0) {
        W_o = 1.0 / (v->est_offsetPrior * v->est_offsetPrior);
        a12 = m->est_ST;
        a22 = m->est_S1 + W_o;
        b2 = m->est_Sy;
        det = a11 * a22 - a12 * a12; /* > 0: the priors make the matrix positive definite */
        m->est_c = clamp((a22 * b1 - a12 * b2) / det, v->est_cMin, v->est_cMax);
        m->est_o = (b2 - a12 * m->est_c) / a22; /* the intercept that goes with the (limited) slope */
    } else {
        m->est_c = clamp(b1 / a11, v->est_cMin, v->est_cMax);
        m->est_o = 0.0;
    }
    return 0;
}


/* The estimates of mode stiffnessEst at one sample. With est.backlash the scale and offset are fitted about the
 * crank behind b0 = adjGear.backlash (the point the backlash is linearised about), and an event enters only where
 * the motor touches the crank on the same side behind both b0 and the estimate in use: right after a reversal the
 * crank is still in the play, or the crank behind b0 is, and X would not describe where it is. */
static int estimate(const ModelVariables *v, ModelInternal *m, const VsjGeometry *g, double th_meas, double l,
                    double psi, double t_k, int first)
{
    double th0;
    int side;
    if (!v->est_backlash) return estimate_scale(v, m, g, l, 0.0, 0, psi, t_k);
    th0 = behind_play(&m->crank_ref, th_meas, v->adjGear_backlash, first);
    if (!first && th_meas != m->th_last) m->last_dir = th_meas > m->th_last ? 1 : -1;
    m->th_last = th_meas;
    side = m->est_b > 0.0 ? contact_side(m->crank_est, th_meas, m->est_b) : m->last_dir;
    if (v->adjGear_backlash > 0.0 && contact_side(m->crank_ref, th_meas, v->adjGear_backlash) != side) side = 0;
    return estimate_scale(v, m, g, vsj_length(g, th0, NULL), th0, side, psi, t_k);
}

/* A tau_J that repeats the same value bit for bit over est.stuckT while the measured psi moves by more than
 * est.psiMin is not a sensor (a real one has noise, and the torque follows psi): the input is most likely
 * unconnected, or connected to a constant. Returns 1 the first time this holds (the caller warns once). */
static int torque_input_stuck(const ModelVariables *v, ModelInternal *m, double psi, double t_k)
{
    if (!m->stuck_started || v->tau_J != m->stuck_tau) {
        m->stuck_started = 1;
        m->stuck_tau = v->tau_J;
        m->stuck_t0 = t_k;
        m->stuck_lo = m->stuck_hi = psi;
        return 0;
    }
    m->stuck_lo = fmin(m->stuck_lo, psi);
    m->stuck_hi = fmax(m->stuck_hi, psi);
    return !m->stuck_warned && t_k - m->stuck_t0 >= v->est_stuckT && m->stuck_hi - m->stuck_lo > v->est_psiMin;
}

/* One sample instant: reads the inputs in inst->s.v, writes the outputs there and advances *m.
 * `preview` (initialization) computes the outputs without logging; the caller discards *m. */
static ModelStatus sample(ModelInstance *inst, ModelInternal *m, double t_k, int preview)
{
    ModelVariables *v = &inst->s.v;
    const VsjGeometry *g = &m->geo;
    double lo = v->crank_theta_R_min, hi = v->crank_theta_R_max;
    double psi = encoder(v->psi, v->psiSensor_counts, 1.0);
    double th_meas = encoder(v->theta_R, v->thetaSensor_counts,
                             v->thetaSensor_mount == EncoderMount_motorShaft ? v->adjGear_ratio : 1.0);
    int first_sample = preview || m->k_next == 0;
    double th = behind_play(&m->crank_est, th_meas, backlash_in_use(v, m), first_sample);
    double K_lo, K_hi, K_t, slope, set, e, ed, u, u_sat, d_int;
    ModelStatus status = MODEL_OK;
    int limited, sat;
    /* modes beyond the paper: stiffnessFF adds the feed-forward, stiffnessEst also the stiffness scale c */
    int stiff = v->mode != ControlMode_crankAngle, ffw = stiff && v->mode != ControlMode_stiffness;
    double dl_meas, c = v->mode == ControlMode_stiffnessEst ? m->est_c : 1.0, l_meas = vsj_length(g, th, &dl_meas);

    if (!(fabs(v->psi) < 1.5707963267948966) || !(cos(psi) > 0.0)) { /* cos(psi) alone took psi = 2 pi for 0 */
        fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR, "t = %.9g s: input psi = %g rad is not in (-pi/2, pi/2)", t_k, v->psi);
        return MODEL_ERROR;
    }
    v->K_est = c * vsj_stiffness_at_angle(g, th, psi, &slope);
    slope *= c;
    if (!isfinite(v->K_est) || !(slope < 0.0)) {
        fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR,
                "t = %.9g s: input theta_R = %g rad (%g deg) is outside the domain of Eq. 24/27 for this geometry",
                t_k, v->theta_R, v->theta_R * RAD2DEG);
        return MODEL_ERROR;
    }
    /* Reachable range at the measured deflection: l(theta_R) rises, so K falls, with theta_R. */
    K_lo = c * vsj_stiffness(g, vsj_length(g, hi, NULL), psi, NULL);
    K_hi = c * vsj_stiffness(g, vsj_length(g, lo, NULL), psi, NULL);
    K_t = clamp(v->K_ref, K_lo, K_hi);
    limited = K_t != v->K_ref;
    v->K_ref_limited = limited;
    if (limited && stiff && !preview && !m->limit_logged) {
        m->limit_logged = 1;
        status = MODEL_WARNING;
        fmu_log(inst, MODEL_WARNING, LOG_STATUS_WARNING,
                "t = %.9g s: K_ref = %g N.m/rad is outside the reachable range [%g, %g] N.m/rad at psi = %g rad; "
                "the nearest reachable stiffness %g is used while this lasts (output K_ref_limited; logged once)",
                t_k, v->K_ref, K_lo, K_hi, psi, K_t);
    }
    v->l_ref = vsj_length_for_stiffness(g, K_t / c, psi);
    v->theta_R_ref = vsj_angle_for_length(g, v->l_ref, lo, hi);
    v->e_K = K_t - v->K_est;

    if (ffw) reference_motion(v, m, v->theta_R_ref, preview || m->k_next == 0);
    v->w_ref = ffw ? m->ffw_w : 0.0;
    set = stiff ? clamp(v->theta_R_ref + m->dtheta + (ffw ? v->ff_lead * m->ffw_w : 0.0), lo, hi)
                : clamp(v->theta_R_cmd, lo, hi);
    /* Behind a backlash the motor must lead the crank by half the play in the direction of motion; the slew limit
     * below then also bounds how fast the motor crosses the play at a reversal. */
    if (ffw && backlash_in_use(v, m) > 0.0) set += 0.5 * backlash_in_use(v, m) * demanded_direction(v, m->ffw_w);
    if (v->slewRate > 0.0 && !(preview || m->k_next == 0)) {
        double dmax = v->slewRate * v->Ts;
        set = clamp(set, m->set_prev - dmax, m->set_prev + dmax);
    }
    m->set_prev = set;
    e = set - th_meas;
    ed = v->pid_c * set - th_meas;
    if (preview || m->k_next == 0) m->ed_prev = ed; /* no derivative kick from an undefined past */
    m->deriv = v->pid_Tf > 0.0 ? (v->pid_Tf * m->deriv + v->pid_Kd * (ed - m->ed_prev)) / (v->pid_Tf + v->Ts)
                               : v->pid_Kd * (ed - m->ed_prev) / v->Ts;
    m->ed_prev = ed;
    /* the clamp friction needs the joint torque: the model's at the measured psi, scaled by c in stiffnessEst
     * (the sensor's reading would bring its offset and noise into the torque command) */
    if (ffw) {
        /* the bar's reaction on the crank, -dU/dl dl/dtheta_R, from the model at the measured psi (scaled by c too) */
        double dU_dl = 0.0;
        if (v->ff_reaction) vsj_spring_energy(g, l_meas, psi, &dU_dl);
        v->tau_ff = feedforward_torque(v, g, l_meas, dl_meas, c * vsj_spring_torque(g, l_meas, psi),
                                       -c * dU_dl * dl_meas, m->ffw_w + v->ff_lead * m->ffw_a, m->ffw_a);
    } else {
        v->tau_ff = 0.0;
    }
    u = v->pid_Kp * e + m->integ + m->deriv + v->tau_ff;
    u_sat = clamp(u, -v->tauMax, v->tauMax);
    sat = u_sat != u;
    /* Anti-windup by conditional integration: no integration that would deepen the saturation. */
    d_int = v->pid_Ki * v->Ts * e;
    if (!(sat && d_int * u > 0.0)) m->integ = clamp(m->integ + d_int, -v->tauMax, v->tauMax);
    if (stiff) {
        /* e_K / (dK/dtheta_R) is the angle error that explains the stiffness error to first order.
         * The correction pauses while the motor saturates (it would only wind up) or the set point
         * is held at a crank end stop. */
        double d_corr = v->Ts * v->corr_k * v->e_K / slope;
        int pushes_stop = (set <= lo && d_corr < 0.0) || (set >= hi && d_corr > 0.0);
        if (!(sat && d_corr * u > 0.0) && !pushes_stop) m->dtheta = clamp(m->dtheta + d_corr, -v->corr_max, v->corr_max);
    }
    if (v->mode == ControlMode_stiffnessEst && !preview && estimate(v, m, g, th_meas, l_meas, psi, t_k, first_sample)
        && !m->est_warned) {
        m->est_warned = 1;
        status = MODEL_WARNING;
        fmu_log(inst, MODEL_WARNING, LOG_STATUS_WARNING,
                "t = %.9g s: mode stiffnessEst: the measured joint torque tau_J = %g N.m does not have the sign of "
                "the deflection psi = %g rad; such samples are ignored by the stiffness estimate (is tau_J connected "
                "to the joint torque, e.g. VSJPlant.tau_J?) (logged once)", t_k, v->tau_J, psi);
    }
    if (v->mode == ControlMode_stiffnessEst && !preview && torque_input_stuck(v, m, psi, t_k)) {
        m->stuck_warned = 1;
        status = MODEL_WARNING;
        fmu_log(inst, MODEL_WARNING, LOG_STATUS_WARNING,
                "t = %.9g s: mode stiffnessEst: the measured joint torque tau_J has stayed exactly %g N.m for %g s "
                "(est.stuckT) while psi moved over [%g, %g] rad: this is not a torque sensor; is tau_J connected "
                "(e.g. to VSJPlant.tau_J)? The stiffness estimate learns nothing from it (logged once)",
                t_k, v->tau_J, t_k - m->stuck_t0, m->stuck_lo, m->stuck_hi);
    }
    v->K_scale = c;
    v->est_offset = v->mode == ControlMode_stiffnessEst ? m->est_o : 0.0;
    v->est_events = m->est_events > INT_MAX ? INT_MAX : (int)m->est_events; /* saturated, never wrapped */
    v->theta_R_set = set;
    v->theta_R_est = th;
    v->backlash_est = backlash_in_use(v, m);
    v->e_theta = e;
    if (v->delaySamples > 0) {
        /* Slot k mod d holds the torque of sample k - d (0 while k < d): output it, store this one. */
        int slot = (int)(m->k_next % v->delaySamples);
        v->tau_R = m->tau_pipe[slot];
        m->tau_pipe[slot] = u_sat;
    } else {
        v->tau_R = u_sat;
    }
    /* the torque leaving the pipeline is the one the driver delivers over the coming sample */
    v->tau_R = current_loop_compensation(v, m, v->tau_R, preview || m->k_next == 0);
    v->saturated = sat;
    if (!preview && sat != m->was_saturated)
        fmu_log(inst, MODEL_OK, LOG_EVENTS, "t = %.9g s: tau_R %s (PID output %g N.m, limit %g N.m)", t_k,
                sat ? "saturates" : "leaves saturation", u, v->tauMax);
    m->was_saturated = sat;
    return status;
}

ModelStatus model_check_parameters(ModelInstance *inst)
{
    const ModelVariables *v = &inst->s.v;
    const char *bad;
    VSJ_GEOMETRY_FROM_PARAMETERS(&inst->s.x.geo, v);
    bad = vsj_check_crank_range(&inst->s.x.geo, v->crank_theta_R_min, v->crank_theta_R_max);
    if (bad) {
        fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR, "parameters: %s (theta_R in [%g, %g] rad)", bad,
                v->crank_theta_R_min, v->crank_theta_R_max);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

ModelStatus model_initialize(ModelInstance *inst)
{
    ModelVariables *v = &inst->s.v;
    ModelInternal *m = &inst->s.x, preview;
    memset(m, 0, sizeof *m);
    m->est_c = 1.0;
    m->est_b = v->adjGear_backlash;
    VSJ_GEOMETRY_FROM_PARAMETERS(&inst->s.x.geo, &inst->s.v);
    v->K_min = vsj_stiffness(&m->geo, vsj_length(&m->geo, v->crank_theta_R_max, NULL), 0.0, NULL);
    v->K_max = vsj_stiffness(&m->geo, vsj_length(&m->geo, v->crank_theta_R_min, NULL), 0.0, NULL);
    /* The outputs at startTime preview sample 0 from the initial inputs; sample 0 itself runs in
     * the first doStep with the inputs the master holds at startTime. */
    preview = *m;
    return sample(inst, &preview, inst->s.start_time, 1);
}

ModelStatus model_do_step(ModelInstance *inst, double h)
{
    ModelInternal *m = &inst->s.x;
    double Ts = inst->s.v.Ts, t0 = inst->s.start_time, t_end = inst->s.time + h;
    /* A sample instant within 1e-6 Ts of a communication point belongs to the step that starts
     * there, whatever rounding the master's time arithmetic carries. */
    double tol = 1e-6 * Ts;
    ModelStatus status = MODEL_OK;
    long n_samples = 0;
    if ((t_end - tol - t0) / Ts - (double)m->k_next > (double)MAX_SAMPLES_PER_STEP) return cap_exceeded(inst, h);
    while (t0 + (double)m->k_next * Ts < t_end - tol) {
        ModelStatus s;
        if (++n_samples > MAX_SAMPLES_PER_STEP) return cap_exceeded(inst, h);
        s = sample(inst, m, t0 + (double)m->k_next * Ts, 0);
        if (s > status) status = s;
        if (s > MODEL_WARNING) return s;
        m->k_next++;
    }
    return status;
}

static ModelStatus cap_exceeded(ModelInstance *inst, double h)
{
    fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR,
            "doStep: the step of %g s at t = %.17g s needs %.4g sample instants (Ts = %g s), more than the cap of %ld "
            "per doStep: use communication steps of at most %g s", h, inst->s.time, h / inst->s.v.Ts, inst->s.v.Ts,
            MAX_SAMPLES_PER_STEP, (double)MAX_SAMPLES_PER_STEP * inst->s.v.Ts);
    return MODEL_ERROR;
}

/* A restored state: the sample index where the time puts it (a crafted one would make a step loop
 * over it, a negative one index the delay pipeline out of bounds), finite PID terms and delayed torques
 * within their limits, flags 0 or 1, the geometry that of the parameters. */
ModelStatus model_check_state(const Snapshot *s, char *why, size_t n)
{
    const ModelVariables *v = &s->v;
    const ModelInternal *m = &s->x;
    double k_now = (s->time - s->start_time) / v->Ts;
    /* the core adopts the master's time within 1e-9 |t| */
    double slack = 2.0 + 2e-9 * fmax(1.0, fabs(s->time)) / v->Ts;
    VsjGeometry geo;
    int i;
    if (!(m->k_next >= 0 && (double)m->k_next <= k_now + slack && (double)m->k_next >= k_now - slack)) {
        snprintf(why, n, "sample index %lld does not match time %.17g s (Ts %g s)", m->k_next, s->time, v->Ts);
        return MODEL_ERROR;
    }
    /* corr.max is tunable: delta_theta is bounded by its largest value */
    if (!(fabs(m->integ) <= v->tauMax) || !(fabs(m->dtheta) <= 6.283185307179586) || !isfinite(m->deriv) ||
        !isfinite(m->ed_prev) || (m->limit_logged != 0 && m->limit_logged != 1) ||
        (m->was_saturated != 0 && m->was_saturated != 1)) {
        snprintf(why, n, "PID state or flags out of range");
        return MODEL_ERROR;
    }
    for (i = 0; i < DELAY_MAX; i++) { /* the delay pipeline holds saturated torques (slot: k_next mod delaySamples) */
        if (!(fabs(m->tau_pipe[i]) <= v->tauMax)) {
            snprintf(why, n, "delayed torque %d (%g N.m) is beyond tauMax", i, m->tau_pipe[i]);
            return MODEL_ERROR;
        }
    }
    if (!(fabs(m->drv_tau) <= v->tauMax)) { /* the delivered-torque model follows clipped commands */
        snprintf(why, n, "modelled delivered torque (%g N.m) is beyond tauMax", m->drv_tau);
        return MODEL_ERROR;
    }
    if (!isfinite(m->set_prev) || !isfinite(m->crank_est)) {
        snprintf(why, n, "previous set point or crank estimate is not finite");
        return MODEL_ERROR;
    }
    /* the modes beyond the paper: finite feed-forward state, a scale inside its limits (1 before data), sums >= 0 */
    if (!isfinite(m->ffw_theta) || !isfinite(m->ffw_w) || !isfinite(m->ffw_a) || !(m->est_S1 >= 0.0) ||
        !isfinite(m->est_S1) || !isfinite(m->est_ST) || !(m->est_STT >= 0.0) || !isfinite(m->est_STT) ||
        !isfinite(m->est_Sy) || !isfinite(m->est_STy) || !isfinite(m->est_o) ||
        !isfinite(m->est_count) || !isfinite(m->est_tau) || !isfinite(m->est_l) ||
        !isfinite(m->est_t) || m->est_events < 0 || m->est_events > LLONG_MAX / 2 /* counting on never overflows */ || (m->est_started != 0 && m->est_started != 1) ||
        (m->est_warned != 0 && m->est_warned != 1) || (m->stuck_started != 0 && m->stuck_started != 1) ||
        (m->stuck_warned != 0 && m->stuck_warned != 1) || !isfinite(m->stuck_tau) || !isfinite(m->stuck_t0) ||
        !isfinite(m->stuck_lo) || !isfinite(m->stuck_hi) ||
        !(m->est_c == 1.0 || (m->est_c >= v->est_cMin && m->est_c <= v->est_cMax)) ||
        !(m->est_b >= 0.0 && m->est_b <= BACKLASH_MAX) || !isfinite(m->crank_ref) || !isfinite(m->th_last) ||
        m->last_dir < -1 || m->last_dir > 1 || !(m->est_SXX >= 0.0) || !isfinite(m->est_SXX) ||
        !isfinite(m->est_SX) || !isfinite(m->est_STX) || !isfinite(m->est_SXy)) {
        snprintf(why, n, "feed-forward or stiffness-estimate state out of range");
        return MODEL_ERROR;
    }
    VSJ_GEOMETRY_FROM_PARAMETERS(&geo, v);
    if (memcmp(&geo, &m->geo, sizeof geo) != 0) {
        snprintf(why, n, "geometry does not match the parameters");
        return MODEL_ERROR;
    }
    return MODEL_OK;
}
