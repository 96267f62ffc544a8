/* VSJPlant: Eq. 30 of the paper as interpreted in docs/model.md (MODEL_NOTES), in the FMU's names with
 * the paper's symbols in [brackets]; N = reducer.ratio [N], eta = reducer.eta [eta],
 * N_R = adjGear.ratio [N_R], eta_R = adjGear.eta [eta_R]:
 *   motor.J [J_M] N w_1'       = tau_M - motor.d [B_M] N w_1 - tau_J / (N eta)            [T_0 = T_1 / (N eta)]
 *   load.J [J_2] w_2'          = tau_J - load.d [B_2] w_2 - tau_L,
 *                                tau_J [T_1] = tau_spring [T] + module.d [B] psi' + tau_stop
 *   adjMotor.J [J_R] N_R w_R'  = tau_Rm - adjMotor.d [B_R] N_R w_R - 2 tau_f / (N_R eta_R) - adjGear.tau_noLoad
 *                                + tau_react(dir)
 * (Coulomb terms opposing the motion; tau_react the bent bar's reaction on the slider, -dU/dl dl/dtheta_R at
 * the crank, seen at the motor through the gearbox's efficiency against the power flow, clamp.springReaction) with l = l(theta_R) (Eq. 27), tau_spring from Eq. 20 and
 * tau_f [T_f] = clamp.f [f] F_B(|tau_spring + module.d psi'|, l) crank.L3 [L_3] (Eqs. 28-29), tau_Rm the
 * drive's torque (the command tau_R [T_R] + tau_R_dist [R_e], clipped to the DC motor's envelope for the
 * rated drive; for the electrical drive k i + tau_R_dist, with the armature current i of
 *   adjMotor.L di/dt = v - R i - k w_Rm,  v = clip(Kp (i_ref - i) + z, +-V),  i_ref = clip(tau_R / k, +-i_max),
 *   z' = Ki (i_ref - i) + (v - Kp (i_ref - i) - z) Ki / Kp   (PI current loop, back-calculation anti-windup)). The crank has no inertia of its own (all of [J_R] is the motor's); with backlash the
 * motor turns inside the gear play without moving the crank, which the clamp friction then holds. The
 * adjustment train is a hybrid system: the motor slides forward, backward or is held (stiction or an
 * end stop), and touches the crank on either side of the play or not at all; mode changes are located
 * as events inside the step. */
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model_api.h"

#define MAX_EVENTS_PER_STEP 10000
/* Work cap of one doStep (docs/reliability.md): integrator steps, accepted or rejected, over all the
 * events of the step; about 1-2 s of work. */
#define MAX_STEPS_PER_STEP ODE_MAX_STEPS_PER_CALL
/* Deepest penetration of the elastic deflection stop a working joint reaches (5.7 deg: at the
 * default stop.c that takes 1e4 N.m beyond what the spring bar holds); deeper, or |psi| >= pi/2,
 * where the spring law (periodic in psi) stops meaning anything, is an error. */
#define STOP_PENETRATION_MAX 0.1
#define HALF_PI 1.5707963267948966
#define RAD2DEG 57.29577951308232

/* model.toml declares the states (in the order of the X_ enum) and event indicators (EV_) of the Model
 * Exchange interface: the build fails here if the two disagree in number. */
typedef char me_sizes_match_model_toml[(MODEL_N_STATES == NX && MODEL_N_EVENT_INDICATORS == N_EVENTS) ? 1 : -1];

/* The Model Exchange event indicators are the event functions plus this margin (in their units: rad, rad/s,
 * N.m): an event is a sign change of the indicator, which a host locates to within rounding on either side
 * of zero (CVODE often returns it exactly zero), while the event update handles the functions that are
 * negative, as doStep's located events are. The margin puts the root strictly past that condition, about
 * 1e-12 / |g'| s (below a picosecond at the joint's speeds) after doStep's event. */
#define ME_EVENT_MARGIN 1e-12

/* Typical magnitudes of the states: psi, w_1, phi_2, w_2, theta_R, w_R, 5 energies, play; current (A),
 * loop integrator (V), 2 energies. The integrator's absolute tolerances are solver.tolerance times these. */
static const double NOMINAL[NX] = {1e-3, 1.0, 1.0, 1.0, 1e-1, 1.0, 1e-2, 1e-2, 1e-2, 1e-2, 1e-2, 1e-2, 1.0, 1.0, 1e-2, 1e-2};

typedef struct {
    double l, dl, K, T_spring, tau_stop, T_1, F_B, tau_f, T_0;
    double fric_clamp; /* clamp friction 2 T_f / (N_R eta_R) at the motor, when the gear drives the crank */
    double fric_gear;  /* gearbox no-load friction at the motor, always */
    double command, drive, drive_hi, drive_lo;
    int saturated;       /* the drive cannot deliver the command (clipped; electrical: voltage or current limit) */
    double i_err, v, v_u; /* electrical drive: current error, terminal voltage and the PI output before saturation */
    double pen, w_pen, dU_dl;
    double react; /* the bent bar's reaction on the crank, -dU/dl dl/dtheta_R (>= 0: towards longer l) */
} Terms;

/* Motion in direction `dir` moves the crank: always without backlash, else only from the side touched. */
static int pushes(const ModelInstance *inst, int dir)
{
    return inst->s.v.adjGear_backlash == 0.0 || (int)inst->s.x.gear == dir;
}

/* The crank rests against the stop in direction `dir` and the gear would push it further in. */
static int blocked(const ModelInstance *inst, int dir)
{
    return (int)inst->s.x.crank_stop == dir && pushes(inst, dir);
}

static double friction(const ModelInstance *inst, const Terms *o, int dir)
{
    return (pushes(inst, dir) ? o->fric_clamp : 0.0) + o->fric_gear;
}

/* The bar's reaction at the motor for motion in direction dir (0 where the gear does not push the
 * crank): through the gearbox against the power flow, divided by eta_R where the motor drives against
 * it (stiffening), multiplied by eta_R where it back-drives the motor (softening). */
static double reaction(const ModelInstance *inst, const Terms *o, int dir)
{
    double NR = inst->s.v.adjGear_ratio, eta = inst->s.v.adjGear_eta;
    if (!pushes(inst, dir)) return 0.0;
    return o->react * dir > 0.0 ? o->react * eta / NR : o->react / (NR * eta);
}

/* The rated drive's envelope at motor shaft speed w: a current limit tau_max and the back-EMF line
 * tau_stall (1 -+ w / w_noLoad) for full positive / negative voltage. */
static void drive_limits(const ModelInstance *inst, double w, double *lo, double *hi)
{
    const ModelInternal *m = &inst->s.x;
    double w0 = m->w_noLoad;
    *hi = fmin(m->tau_max, m->tau_stall * (1.0 - w / w0));
    *lo = -fmin(m->tau_max, m->tau_stall * (1.0 + w / w0));
}

/* Margins (>= 0) of every branch of the clipped torque as functions of the command c and speed w;
 * the branch in force is the one whose margin is largest. */
static double branch_margin(const ModelInstance *inst, DriveBranch b, double c, double w)
{
    const ModelInternal *m = &inst->s.x;
    double w0 = m->w_noLoad, slope = m->tau_stall / w0;
    double w_c = w0 * (1.0 - m->tau_max / m->tau_stall); /* corner of the envelope */
    double lo, hi;
    switch (b) {
    case DRIVE_CURRENT_HI: return fmin(c - m->tau_max, (w_c - w) * slope);
    case DRIVE_VOLTAGE_HI: return fmin((w - w_c) * slope, c - m->tau_stall * (1.0 - w / w0));
    case DRIVE_CURRENT_LO: return fmin(-m->tau_max - c, (w + w_c) * slope);
    case DRIVE_VOLTAGE_LO: return fmin((-w_c - w) * slope, -m->tau_stall * (1.0 + w / w0) - c);
    case DRIVE_COMMAND:
    default:
        drive_limits(inst, w, &lo, &hi);
        return fmin(hi - c, c - lo);
    }
}

static DriveBranch classify_drive(const ModelInstance *inst, double c, double w)
{
    DriveBranch b, best = DRIVE_COMMAND;
    if (inst->s.v.adjMotor_drive != AdjDrive_rated) return DRIVE_COMMAND;
    for (b = DRIVE_CURRENT_HI; b <= DRIVE_VOLTAGE_LO; b++)
        if (branch_margin(inst, b, c, w) > branch_margin(inst, best, c, w)) best = b;
    return best;
}

static void terms(const ModelInstance *inst, const double *x, Terms *o)
{
    const ModelVariables *v = &inst->s.v;
    const ModelInternal *m = &inst->s.x;
    double psi = x[X_PSI], w_psi = x[X_W1] - x[X_W2], T_bar, f, lever;
    o->l = vsj_length(&m->geo, x[X_THETA_R], &o->dl);
    o->K = vsj_stiffness(&m->geo, o->l, psi, NULL);
    if (v->springLaw == SpringLaw_linear) {
        double dK0, K0 = vsj_stiffness(&m->geo, o->l, 0.0, &dK0);
        o->T_spring = K0 * psi;
        o->dU_dl = 0.5 * psi * psi * dK0;
        o->K = K0;
    } else {
        o->T_spring = vsj_spring_torque(&m->geo, o->l, psi);
        vsj_spring_energy(&m->geo, o->l, psi, &o->dU_dl);
    }
    /* Elastic deflection stop, active beyond +-psi_max; it only pushes, never pulls. */
    o->pen = fabs(psi) - v->stop_psi_max;
    o->w_pen = (psi >= 0.0 ? 1.0 : -1.0) * w_psi;
    o->tau_stop = 0.0;
    if (m->psi_contact != SIDE_NONE && o->pen > 0.0) {
        double push = fmax(0.0, v->stop_c * o->pen + v->stop_d * o->w_pen);
        o->tau_stop = (psi >= 0.0 ? push : -push);
    } else {
        o->pen = fmin(o->pen, 0.0);
    }
    o->react = v->clamp_springReaction ? -o->dU_dl * o->dl : 0.0;
    T_bar = o->T_spring + v->module_d * w_psi;
    o->T_1 = T_bar + o->tau_stop;
    o->F_B = vsj_clamp_force(&m->geo, o->l, T_bar);
    /* Static coefficient while held; sliding, it decays from static to kinetic with the speed
     * (Stribeck). With clamp.staticRatio = 1 both are exactly clamp.f. */
    f = v->clamp_f * v->clamp_staticRatio;
    if (m->crank_mode != MOTION_HELD) {
        double r = x[X_W_R] / v->clamp_w_stribeck;
        f = v->clamp_f + (f - v->clamp_f) * exp(-r * r);
    }
    lever = v->clamp_lever == FrictionLever_kinematic ? fabs(o->dl) : v->crank_L3;
    o->tau_f = f * o->F_B * lever;
    o->fric_clamp = 2.0 * o->tau_f / (v->adjGear_ratio * v->adjGear_eta);
    o->fric_gear = v->adjGear_tau_noLoad;
    o->command = v->tau_R + v->tau_R_dist;
    o->drive = o->drive_hi = o->drive_lo = o->command;
    o->i_err = o->v = o->v_u = 0.0;
    if (v->adjMotor_drive == AdjDrive_rated) {
        drive_limits(inst, v->adjGear_ratio * x[X_W_R], &o->drive_lo, &o->drive_hi);
        o->drive = fmax(o->drive_lo, fmin(o->drive_hi, o->command));
    } else if (v->adjMotor_drive == AdjDrive_electrical) {
        double w = v->adjGear_ratio * x[X_W_R], i_ref = fmax(-m->i_max, fmin(m->i_max, v->tau_R / m->k));
        o->i_err = i_ref - x[X_I];
        o->v_u = m->Kp * o->i_err + x[X_Z];
        o->v = fmax(-v->adjMotor_V, fmin(v->adjMotor_V, o->v_u));
        o->drive = m->k * x[X_I] + v->tau_R_dist;
        /* the steady envelope (di/dt = 0 at full voltage, or the current limit), for the outputs only */
        o->drive_hi = fmin(m->k * m->i_max, m->k * (v->adjMotor_V - m->k * w) / m->R) + v->tau_R_dist;
        o->drive_lo = -fmin(m->k * m->i_max, m->k * (v->adjMotor_V + m->k * w) / m->R) + v->tau_R_dist;
    }
    o->saturated = v->adjMotor_drive == AdjDrive_electrical
                       ? fabs(o->v_u) > v->adjMotor_V || fabs(v->tau_R) > m->k * m->i_max
                       : o->drive != o->command;
    o->T_0 = o->T_1 / (v->reducer_ratio * v->reducer_eta);
    if (v->reducer_efficiencyMode == EfficiencyMode_directional && o->T_1 * x[X_W1] < 0.0)
        o->T_0 = o->T_1 * v->reducer_eta / v->reducer_ratio; /* power flows back through the reducer */
}

static void rhs(void *ctx, double t, const double *x, double *dx)
{
    const ModelInstance *inst = (const ModelInstance *)ctx;
    const ModelVariables *v = &inst->s.v;
    const ModelInternal *m = &inst->s.x;
    double N = v->reducer_ratio, NR = v->adjGear_ratio, w_M = N * x[X_W1], w_mR = NR * x[X_W_R];
    double w_psi = x[X_W1] - x[X_W2], fric_power = 0.0, stop_loss = 0.0, w_crank = 0.0;
    Terms o;
    (void)t;
    terms(inst, x, &o);
    dx[X_PSI] = w_psi;
    dx[X_W1] = (v->tau_M - v->motor_d * w_M - o.T_0) / (v->motor_J * N);
    dx[X_PHI2] = x[X_W2];
    dx[X_W2] = (o.T_1 - v->load_d * x[X_W2] - v->tau_L) / v->load_J;
    dx[X_THETA_R] = dx[X_W_R] = dx[X_GAP] = 0.0;
    if (m->crank_mode != MOTION_HELD) {
        int dir = (int)m->crank_mode;
        double fr = friction(inst, &o, dir), re = reaction(inst, &o, dir);
        dx[X_W_R] = (o.drive + re - v->adjMotor_d * w_mR + (dir > 0 ? -fr : fr)) / (v->adjMotor_J * NR);
        if (pushes(inst, dir)) {
            dx[X_THETA_R] = x[X_W_R];
            w_crank = x[X_W_R];
        } else {
            dx[X_GAP] = x[X_W_R];
        }
        /* clamp and gear friction; the gearbox's loss on the reaction (what the bar gives minus what reaches the motor) */
        fric_power = fr * fabs(w_mR) + o.react * w_crank - re * w_mR;
    }
    if (o.pen > 0.0) stop_loss = fabs(o.tau_stop) * o.w_pen - v->stop_c * o.pen * o.w_pen;
    dx[X_WORK_M] = v->tau_M * w_M;
    dx[X_WORK_R] = o.drive * w_mR;
    dx[X_WORK_L] = v->tau_L * x[X_W2];
    dx[X_DISS] = v->motor_d * w_M * w_M + v->module_d * w_psi * w_psi + v->load_d * x[X_W2] * x[X_W2] +
                 v->adjMotor_d * w_mR * w_mR + (o.T_0 * N - o.T_1) * x[X_W1] + fric_power + stop_loss;
    /* the exchange through changing l that no force balances: only without the reaction (the paper's Eq. 30) */
    dx[X_PARAM] = v->clamp_springReaction ? 0.0 : o.dU_dl * o.dl * w_crank;
    dx[X_I] = dx[X_Z] = dx[X_WORK_EL] = dx[X_E_CU] = 0.0;
    if (v->adjMotor_drive == AdjDrive_electrical) {
        double i = x[X_I];
        dx[X_I] = (o.v - m->R * i - m->k * w_mR) / v->adjMotor_L;
        dx[X_Z] = m->Ki * o.i_err + (o.v - o.v_u) * m->Ki / m->Kp;
        dx[X_WORK_EL] = o.v * i;
        dx[X_E_CU] = m->R * i * i;
    }
}

/* Tiny hysteresis on the drive's branch margins (N.m), so that a branch selected just past its
 * boundary never reads as already left because of rounding. */
#define DRIVE_HYSTERESIS 1e-13

static void events(void *ctx, double t, const double *x, double *g)
{
    const ModelInstance *inst = (const ModelInstance *)ctx;
    const ModelVariables *v = &inst->s.v;
    const ModelInternal *m = &inst->s.x;
    Terms o;
    (void)t;
    terms(inst, x, &o);
    if (m->crank_mode != MOTION_HELD) {
        int dir = (int)m->crank_mode;
        g[EV_CRANK_A] = dir * x[X_W_R]; /* comes to rest */
        if (!pushes(inst, dir))          /* takes up the play and touches the crank */
            g[EV_CRANK_B] = 0.5 * v->adjGear_backlash - dir * x[X_GAP];
        else                             /* drives the crank into its end stop */
            g[EV_CRANK_B] = dir > 0 ? v->crank_theta_R_max - x[X_THETA_R] : x[X_THETA_R] - v->crank_theta_R_min;
    } else { /* breaks away once the drive exceeds the static friction */
        g[EV_CRANK_A] =
            blocked(inst, SIDE_POS) ? 1.0 : friction(inst, &o, SIDE_POS) - (o.drive + reaction(inst, &o, SIDE_POS));
        g[EV_CRANK_B] =
            blocked(inst, SIDE_NEG) ? 1.0 : friction(inst, &o, SIDE_NEG) + (o.drive + reaction(inst, &o, SIDE_NEG));
    }
    g[EV_PSI_POS] = m->psi_contact == SIDE_NEG ? 1.0
                                               : (m->psi_contact == SIDE_POS ? 1.0 : -1.0) * (x[X_PSI] - v->stop_psi_max);
    g[EV_PSI_NEG] = m->psi_contact == SIDE_POS ? 1.0
                                               : (m->psi_contact == SIDE_NEG ? 1.0 : -1.0) * (-x[X_PSI] - v->stop_psi_max);
    g[EV_DRIVE] = v->adjMotor_drive != AdjDrive_rated
                      ? 1.0
                      : branch_margin(inst, m->drive_branch, o.command, v->adjGear_ratio * x[X_W_R]) + DRIVE_HYSTERESIS;
}

static void classify(ModelInstance *inst)
{
    const ModelVariables *v = &inst->s.v;
    inst->s.x.drive_branch = classify_drive(inst, v->tau_R + v->tau_R_dist, v->adjGear_ratio * inst->s.x.x[X_W_R]);
}

/* The motor starts to move in direction dir: it takes the crank off a stop if it drives it, or
 * leaves the crank (held by the clamp friction) when it turns away from the side it touched. */
static void start_motion(ModelInstance *inst, int dir)
{
    ModelInternal *m = &inst->s.x;
    m->crank_mode = dir > 0 ? MOTION_FORWARD : MOTION_BACKWARD;
    if (pushes(inst, dir))
        m->crank_stop = SIDE_NONE;
    else
        m->gear = SIDE_NONE;
}

/* A held motor starts to slide when the drive and the bar's reaction beat the friction (and do not push into a stop). */
static void settle_crank(ModelInstance *inst)
{
    ModelInternal *m = &inst->s.x;
    Terms o;
    classify(inst);
    if (m->crank_mode != MOTION_HELD) return;
    terms(inst, m->x, &o);
    if (o.drive + reaction(inst, &o, SIDE_POS) > friction(inst, &o, SIDE_POS) && !blocked(inst, SIDE_POS))
        start_motion(inst, SIDE_POS);
    else if (o.drive + reaction(inst, &o, SIDE_NEG) < -friction(inst, &o, SIDE_NEG) && !blocked(inst, SIDE_NEG))
        start_motion(inst, SIDE_NEG);
    classify(inst);
}

/* The motor is stopped dead (the crank has no inertia to share the blow): its kinetic energy is lost. */
static void impact(ModelInstance *inst)
{
    ModelInternal *m = &inst->s.x;
    double w_mR = inst->s.v.adjGear_ratio * m->x[X_W_R];
    m->x[X_DISS] += 0.5 * inst->s.v.adjMotor_J * w_mR * w_mR;
    m->x[X_W_R] = 0.0;
    m->crank_mode = MOTION_HELD;
}

static void handle_event(ModelInstance *inst, int which, double t)
{
    const ModelVariables *v = &inst->s.v;
    ModelInternal *m = &inst->s.x;
    double *x = m->x;
    int dir = (int)m->crank_mode;
    Terms o;
    m->n_events++;
    if (which == EV_CRANK_A && dir != MOTION_HELD) {
        x[X_W_R] = 0.0;
        m->crank_mode = MOTION_HELD;
        settle_crank(inst);
        fmu_log(inst, MODEL_OK, LOG_EVENTS, "t = %.9f s: crank %s at theta_R = %.6f deg", t,
                m->crank_mode == MOTION_HELD ? "sticks" : "reverses", x[X_THETA_R] * RAD2DEG);
    } else if (which == EV_CRANK_B && dir != MOTION_HELD && !pushes(inst, dir)) {
        /* Located just past the contact, the overshoot time (up to the event resolution) late: the
         * motor has already pushed the crank by the gap's overshoot, and done so without the clamp
         * friction (and the bar's reaction) it meets from the contact on. Hand the overshoot to the crank
         * (the motor angle is unchanged) and take their first-order effect on the speed over that time
         * (the friction and the gearbox's loss on the reaction booked as dissipated), so that the located time's resolution does not become an error in w_R. */
        double over = x[X_GAP] - 0.5 * v->adjGear_backlash * dir;
        m->gear = dir > 0 ? SIDE_POS : SIDE_NEG;
        x[X_GAP] = 0.5 * v->adjGear_backlash * dir;
        if ((int)m->crank_stop != dir) x[X_THETA_R] += over;
        if ((int)m->crank_stop != dir && dir * x[X_W_R] > 0.0 && dir * over > 0.0) {
            double late = over / x[X_W_R], w_mR = v->adjGear_ratio * x[X_W_R], dw, re;
            terms(inst, x, &o);
            re = reaction(inst, &o, dir); /* the gear now pushes the crank: the bar's reaction acts too */
            dw = (dir * o.fric_clamp - re) / (v->adjMotor_J * v->adjGear_ratio) * late;
            if (dir * dw < dir * x[X_W_R]) {
                x[X_W_R] -= dw;
                x[X_DISS] += (o.fric_clamp * fabs(w_mR) + o.react * x[X_W_R] - re * w_mR) * late;
            }
        }
        if ((int)m->crank_stop == dir) { /* the crank sits at that stop: nothing gives way */
            impact(inst);
            settle_crank(inst);
        } else if ((int)m->crank_stop == -dir) {
            m->crank_stop = SIDE_NONE;
        }
        fmu_log(inst, MODEL_OK, LOG_EVENTS, "t = %.9f s: gear takes up the backlash on the %s side at theta_R = %.6f deg",
                t, dir > 0 ? "forward" : "backward", x[X_THETA_R] * RAD2DEG);
    } else if (which == EV_CRANK_B && dir != MOTION_HELD) {
        int upper = dir > 0;
        impact(inst); /* inelastic impact on the stop */
        x[X_THETA_R] = upper ? v->crank_theta_R_max : v->crank_theta_R_min;
        m->crank_stop = upper ? SIDE_POS : SIDE_NEG;
        settle_crank(inst);
        fmu_log(inst, MODEL_OK, LOG_EVENTS, "t = %.9f s: crank hits the %s stop at %.3f deg", t,
                upper ? "upper" : "lower", x[X_THETA_R] * RAD2DEG);
    } else if (which == EV_CRANK_A || which == EV_CRANK_B) {
        start_motion(inst, which == EV_CRANK_A ? SIDE_POS : SIDE_NEG);
        terms(inst, x, &o);
        fmu_log(inst, MODEL_OK, LOG_EVENTS, "t = %.9f s: crank breaks away (drive %.6g N.m, friction %.6g N.m)", t,
                o.drive, friction(inst, &o, (int)m->crank_mode));
    } else if (which == EV_DRIVE) {
        DriveBranch before = m->drive_branch;
        classify(inst);
        fmu_log(inst, MODEL_OK, LOG_EVENTS, "t = %.9f s: drive limit changes (branch %d -> %d) at w_Rm = %.6g rad/s", t,
                (int)before, (int)m->drive_branch, v->adjGear_ratio * x[X_W_R]);
    } else {
        Side side = which == EV_PSI_POS ? SIDE_POS : SIDE_NEG;
        m->psi_contact = m->psi_contact == side ? SIDE_NONE : side;
        fmu_log(inst, MODEL_OK, LOG_EVENTS, "t = %.9f s: deflection stop %s at psi = %.6f deg", t,
                m->psi_contact != SIDE_NONE ? "contact" : "released", x[X_PSI] * RAD2DEG);
    }
    classify(inst);
}

/* The Model Exchange interface's variables: the states without an output of their own, the derivatives
 * (the integrator's right-hand side) and the event indicators (its event functions) at the current state.
 * Read-only evaluations: the state and the modes are not touched. */
void model_derived_variables(ModelInstance *inst)
{
    ModelVariables *v = &inst->s.v;
    const double *x = inst->s.x.x;
    double dx[NX], g[N_EVENTS];
    rhs(inst, inst->s.time, x, dx);
    events(inst, inst->s.time, x, g);
    v->state_w_R = x[X_W_R];
    v->state_gap = x[X_GAP];
    v->state_i = x[X_I];
    v->state_z = x[X_Z];
    v->der_psi = dx[X_PSI];
    v->der_w_1 = dx[X_W1];
    v->der_phi_2 = dx[X_PHI2];
    v->der_w_2 = dx[X_W2];
    v->der_theta_R = dx[X_THETA_R];
    v->der_state_w_R = dx[X_W_R];
    v->der_W_M = dx[X_WORK_M];
    v->der_W_R = dx[X_WORK_R];
    v->der_W_L = dx[X_WORK_L];
    v->der_E_diss = dx[X_DISS];
    v->der_W_param = dx[X_PARAM];
    v->der_state_gap = dx[X_GAP];
    v->der_state_i = dx[X_I];
    v->der_state_z = dx[X_Z];
    v->der_W_el = dx[X_WORK_EL];
    v->der_E_cu = dx[X_E_CU];
    v->event_crankA = g[EV_CRANK_A] + ME_EVENT_MARGIN;
    v->event_crankB = g[EV_CRANK_B] + ME_EVENT_MARGIN;
    v->event_psiPos = g[EV_PSI_POS] + ME_EVENT_MARGIN;
    v->event_psiNeg = g[EV_PSI_NEG] + ME_EVENT_MARGIN;
    v->event_drive = g[EV_DRIVE] + ME_EVENT_MARGIN;
}

/* A count for an Integer output: saturated at INT_MAX (a cast of a larger long would wrap, to INT_MIN at 2^31). */
static int reported_count(long count)
{
    return count > INT_MAX ? INT_MAX : (int)count;
}

static void update_outputs(ModelInstance *inst)
{
    ModelVariables *v = &inst->s.v;
    ModelInternal *m = &inst->s.x;
    const double *x = m->x;
    double w_M = v->reducer_ratio * x[X_W1], w_mR = v->adjGear_ratio * x[X_W_R];
    int moving = m->crank_mode != MOTION_HELD;
    Terms o;
    terms(inst, x, &o);
    v->psi = x[X_PSI];
    v->phi_2 = x[X_PHI2];
    v->phi_1 = x[X_PHI2] + x[X_PSI];
    v->w_1 = x[X_W1];
    v->w_2 = x[X_W2];
    v->w_M = w_M;
    v->theta_R = x[X_THETA_R];
    v->w_R = moving && !pushes(inst, (int)m->crank_mode) ? 0.0 : x[X_W_R];
    v->theta_Rm = x[X_THETA_R] + x[X_GAP];
    v->theta_R_meas = v->adjGear_sensorAt == ThetaSensor_motor ? v->theta_Rm : x[X_THETA_R];
    v->w_Rm = w_mR;
    v->tau_Rm = o.drive;
    v->tau_Rm_max = o.drive_hi;
    v->tau_Rm_min = o.drive_lo;
    v->drive_saturated = o.saturated;
    v->i_M = v->adjMotor_drive == AdjDrive_electrical ? x[X_I] : o.drive / m->k;
    v->v_M = o.v;
    v->W_el = x[X_WORK_EL];
    v->E_cu = x[X_E_CU];
    v->gear_free = v->adjGear_backlash > 0.0 && m->gear == SIDE_NONE;
    v->l = o.l;
    v->K = o.K;
    v->tau_spring = o.T_spring;
    v->tau_stop = o.tau_stop;
    v->tau_J = o.T_1;
    v->F_B = o.F_B;
    v->tau_f = o.tau_f;
    v->crank_stuck = !moving || !pushes(inst, (int)m->crank_mode);
    v->theta_R_stop = (int)m->crank_stop;
    v->psi_stop = (int)m->psi_contact;
    v->E_kin = 0.5 * (v->motor_J * w_M * w_M + v->load_J * x[X_W2] * x[X_W2] + v->adjMotor_J * w_mR * w_mR);
    v->E_spring = (v->springLaw == SpringLaw_linear ? 0.5 * vsj_stiffness(&m->geo, o.l, 0.0, NULL) * x[X_PSI] * x[X_PSI]
                                     : vsj_spring_energy(&m->geo, o.l, x[X_PSI], NULL)) +
                  (o.pen > 0.0 ? 0.5 * v->stop_c * o.pen * o.pen : 0.0);
    v->W_M = x[X_WORK_M];
    v->W_R = x[X_WORK_R];
    v->W_L = x[X_WORK_L];
    v->E_diss = x[X_DISS];
    v->W_param = x[X_PARAM];
    v->solver_nSteps = reported_count(m->ode.n_steps);
    v->solver_nRejected = reported_count(m->ode.n_rejected);
    v->solver_nEvents = reported_count(m->n_events);
}

/* The joint torque sensor's noise: a standard normal sample that is a pure function of (seed, sample
 * number), so that a run is reproducible and a restored FMU state continues the same sequence.
 * Two splitmix64 outputs of a counter-based stream make two uniforms in (0, 1), Box-Muller one normal. */
static uint64_t mix64(uint64_t z)
{
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

static double sensor_normal(int seed, long n)
{
    uint64_t base = ((uint64_t)(int64_t)seed << 32) ^ (uint64_t)n, a = mix64(2 * base + 1), b = mix64(2 * base + 2);
    double u1 = ((double)(a >> 11) + 0.5) * 0x1p-53, u2 = ((double)(b >> 11) + 0.5) * 0x1p-53;
    return sqrt(-2.0 * log(u1)) * cos(2.0 * 3.14159265358979323846 * u2);
}

/* One sample of the joint torque sensor at the end of a communication step of length h (h = 0 at
 * initialization, where the lag starts settled on tau_J): first-order lag of bandwidth f_b (exact for a
 * torque constant over the step), then offset, white noise of the given rms, then the resolution. */
static void sensor_sample(ModelInstance *inst, double h)
{
    ModelVariables *v = &inst->s.v;
    ModelInternal *m = &inst->s.x;
    double a = v->tauSensor_bandwidth > 0.0 ? 1.0 - exp(-2.0 * 3.14159265358979323846 * v->tauSensor_bandwidth * h) : 1.0;
    double y;
    if (h <= 0.0) a = 1.0;
    m->tau_filt += a * (v->tau_J - m->tau_filt);
    y = m->tau_filt + v->tauSensor_offset + v->tauSensor_noise * sensor_normal(v->tauSensor_seed, m->sensor_n);
    if (v->tauSensor_resolution > 0.0) y = v->tauSensor_resolution * floor(y / v->tauSensor_resolution + 0.5);
    v->tau_J_meas = y;
    m->sensor_n++;
}

/* NULL if |psi| lies within the deflection stop range (plus STOP_PENETRATION_MAX) and below pi/2. */
static const char *psi_out_of_range(const ModelVariables *v, double psi)
{
    if (!(fabs(psi) < HALF_PI)) return "|psi| must stay below pi/2, where the spring law (periodic in psi) holds";
    if (!(fabs(psi) <= v->stop_psi_max + STOP_PENETRATION_MAX))
        return "|psi| is beyond the deflection stop range (stop.psi_max + 0.1 rad of stop penetration): the torque "
               "exceeds what the elastic stop (stop.c) can hold";
    return NULL;
}

ModelStatus model_check_parameters(ModelInstance *inst)
{
    const ModelVariables *v = &inst->s.v;
    const char *bad;
    double a = v->crank_theta_R_min, b = v->crank_theta_R_max;
    VSJ_GEOMETRY_FROM_PARAMETERS(&inst->s.x.geo, v);
    bad = vsj_check_crank_range(&inst->s.x.geo, a, b);
    if (!bad && v->K_start <= 0.0 && (v->theta_R_start < a || v->theta_R_start > b))
        bad = "theta_R_start must lie within the crank end stops";
    if (bad) {
        fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR, "parameters: %s (theta_R in [%g, %g] rad, start %g rad)", bad, a, b,
                v->theta_R_start);
        return MODEL_ERROR;
    }
    if (!(v->adjMotor_w_noLoad > v->adjMotor_w_rated)) { /* also for the ideal drive: tau_stall is an output */
        fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR,
                "parameters: adjMotor.w_noLoad (%g rad/s) must exceed adjMotor.w_rated (%g rad/s): the rated point "
                "lies on the back-EMF line below the no-load speed", v->adjMotor_w_noLoad, v->adjMotor_w_rated);
        return MODEL_ERROR;
    }
    bad = psi_out_of_range(v, v->phi_1_start - v->phi_2_start);
    if (bad) {
        fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR, "parameters: phi_1_start - phi_2_start = %g rad: %s",
                v->phi_1_start - v->phi_2_start, bad);
        return MODEL_ERROR;
    }
    if (v->K_start > 0.0) {
        double psi0 = v->phi_1_start - v->phi_2_start, K_lo, K_hi;
        K_lo = vsj_stiffness_at_angle(&inst->s.x.geo, b, psi0, NULL);
        K_hi = vsj_stiffness_at_angle(&inst->s.x.geo, a, psi0, NULL);
        if (!(v->K_start >= K_lo && v->K_start <= K_hi)) {
            fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR,
                    "parameters: K_start = %g N.m/rad is outside the stiffness the crank end stops allow at the initial "
                    "psi = %g rad: [%.6g, %.6g] N.m/rad (crank.theta_R_max .. crank.theta_R_min)", v->K_start, psi0,
                    K_lo, K_hi);
            return MODEL_ERROR;
        }
    }
    return MODEL_OK;
}

/* The crank angle the state starts from: theta_R_start, or with K_start > 0 the angle of that stiffness at the
 * initial psi (Eq. 22 inverted for l, then Eq. 27 between the end stops; model_check_parameters has checked
 * that the stops allow it). */
static double initial_crank_angle(const ModelInstance *inst)
{
    const ModelVariables *v = &inst->s.v;
    double l;
    if (!(v->K_start > 0.0)) return v->theta_R_start;
    l = vsj_length_for_stiffness(&inst->s.x.geo, v->K_start, v->phi_1_start - v->phi_2_start);
    return vsj_angle_for_length(&inst->s.x.geo, l, v->crank_theta_R_min, v->crank_theta_R_max);
}

/* The drive at the motor shaft: the rating (torque and speeds) read at the shaft or at the gearbox
 * output, the current limit as a multiple of it, the stall torque of the line through the rated point;
 * for the electrical drive the motor constants (given, or derived from that line and the supply: a
 * PM DC motor at full voltage V has no-load speed V / k and stall torque k V / R) and the PI gains
 * that cancel the armature pole R / L. */
static void init_drive(ModelInstance *inst)
{
    ModelVariables *v = &inst->s.v;
    ModelInternal *m = &inst->s.x;
    double tau = v->adjMotor_tau_rated, speed = 1.0, wc = 2.0 * 3.14159265358979323846 * v->adjMotor_currentLoopBandwidth;
    if (v->adjMotor_ratingAt == RatingAt_gearboxOutput) {
        tau /= v->adjGear_ratio * v->adjGear_eta;
        speed = v->adjGear_ratio;
    }
    m->w_noLoad = speed * v->adjMotor_w_noLoad;
    m->tau_max = v->adjMotor_currentLimit * tau;
    m->tau_stall = tau * v->adjMotor_w_noLoad / (v->adjMotor_w_noLoad - v->adjMotor_w_rated);
    m->k = v->adjMotor_k > 0.0 ? v->adjMotor_k : v->adjMotor_V / m->w_noLoad;
    m->R = v->adjMotor_R > 0.0 ? v->adjMotor_R : m->k * v->adjMotor_V / m->tau_stall;
    m->i_max = v->adjMotor_i_max > 0.0 ? v->adjMotor_i_max : m->tau_max / m->k;
    m->Kp = wc * v->adjMotor_L;
    m->Ki = wc * m->R;
    v->adjMotor_tau_max = m->tau_max;
    v->adjMotor_tau_stall = m->tau_stall;
    v->adjMotor_w_noLoad_shaft = m->w_noLoad;
    v->adjMotor_k_eff = m->k;
    v->adjMotor_R_eff = m->R;
    v->adjMotor_i_max_eff = m->i_max;
}

/* States the integrator advances: the electrical drive's (and then also the play's), else the play's
 * only with backlash (see model.h). */
static int integrated_states(const ModelVariables *v)
{
    if (v->adjMotor_drive == AdjDrive_electrical) return NX;
    return v->adjGear_backlash > 0.0 ? X_GAP + 1 : X_GAP;
}

ModelStatus model_initialize(ModelInstance *inst)
{
    ModelVariables *v = &inst->s.v;
    ModelInternal *m = &inst->s.x;
    int i;
    double psi0 = v->phi_1_start - v->phi_2_start;
    double theta0;
    memset(m, 0, sizeof *m);
    VSJ_GEOMETRY_FROM_PARAMETERS(&inst->s.x.geo, &inst->s.v);
    init_drive(inst);
    theta0 = initial_crank_angle(inst);
    m->x[X_PSI] = psi0;
    m->x[X_W1] = v->w_1_start;
    m->x[X_PHI2] = v->phi_2_start;
    m->x[X_W2] = v->w_2_start;
    m->x[X_THETA_R] = theta0;
    m->x[X_W_R] = v->w_R_start;
    m->gear = SIDE_NONE; /* the motor starts centred in the backlash (X_GAP = 0) */
    m->crank_mode = v->w_R_start > 0.0 ? MOTION_FORWARD : (v->w_R_start < 0.0 ? MOTION_BACKWARD : MOTION_HELD);
    m->crank_stop = theta0 >= v->crank_theta_R_max ? SIDE_POS : (theta0 <= v->crank_theta_R_min ? SIDE_NEG : SIDE_NONE);
    if (m->crank_stop != SIDE_NONE && (int)m->crank_mode == (int)m->crank_stop &&
        pushes(inst, (int)m->crank_mode)) { /* starting into a stop: it holds */
        m->crank_mode = MOTION_HELD;
        m->x[X_W_R] = 0.0;
    }
    m->psi_contact = psi0 > v->stop_psi_max ? SIDE_POS : (psi0 < -v->stop_psi_max ? SIDE_NEG : SIDE_NONE);
    if (v->adjMotor_drive == AdjDrive_electrical) { /* the driver has settled on the initial command */
        m->x[X_I] = fmax(-m->i_max, fmin(m->i_max, v->tau_R / m->k));
        m->x[X_Z] = m->R * m->x[X_I] + m->k * v->adjGear_ratio * m->x[X_W_R];
    }
    m->ode.n = integrated_states(v);
    m->ode.n_events = N_EVENTS;
    m->ode.rtol = v->solver_tolerance;
    for (i = 0; i < NX; i++) m->ode.atol[i] = v->solver_tolerance * NOMINAL[i];
    settle_crank(inst);
    v->K_min = vsj_stiffness(&m->geo, vsj_length(&m->geo, v->crank_theta_R_max, NULL), 0.0, NULL);
    v->K_max = vsj_stiffness(&m->geo, vsj_length(&m->geo, v->crank_theta_R_min, NULL), 0.0, NULL);
    update_outputs(inst);
    sensor_sample(inst, 0.0);
    if (inst->model_exchange && (v->tauSensor_bandwidth > 0.0 || v->tauSensor_noise > 0.0 ||
                                 v->tauSensor_resolution > 0.0))
        fmu_log(inst, MODEL_WARNING, LOG_STATUS_WARNING, "Model Exchange: tauSensor.bandwidth, tauSensor.noise and "
                "tauSensor.resolution act at co-simulation communication points only; tau_J_meas is tau_J + "
                "tauSensor.offset here");
    return MODEL_OK;
}

ModelStatus model_do_step(ModelInstance *inst, double h)
{
    ModelInternal *m = &inst->s.x;
    double t = inst->s.time, t_end = t + h;
    long steps0 = m->ode.n_steps, rej0 = m->ode.n_rejected;
    int count = 0;
    const char *bad;
    m->ode.t_resolution = 1e-12 * fmax(1.0, fabs(t));
    settle_crank(inst);
    for (;;) {
        int which = -1;
        OdeResult r = ode_advance(&m->ode, rhs, events, inst, &t, m->x, t_end, &which);
        if (r == ODE_FAIL_STEPS || m->ode.n_steps - steps0 + m->ode.n_rejected - rej0 > MAX_STEPS_PER_STEP) {
            fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR,
                    "doStep: more than %ld integrator steps in one communication step (the cap of work per doStep) "
                    "at t = %.17g s of the step to %.17g s: use shorter communication steps (the steps so far "
                    "averaged %g s) or a looser solver.tolerance", (long)MAX_STEPS_PER_STEP, t, t_end,
                    (t - inst->s.time) / (double)(m->ode.n_steps - steps0 + m->ode.n_rejected - rej0 + 1));
            return MODEL_ERROR;
        }
        if (r == ODE_DONE) break;
        if (r != ODE_EVENT) {
            static const char *why[] = {"", "step size underflow", "non-finite derivative", "too many steps"};
            fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR, "doStep: integrator failed at t = %.17g s (%s)", t, why[-r]);
            return MODEL_ERROR;
        }
        handle_event(inst, which, t);
        if (++count > MAX_EVENTS_PER_STEP) {
            fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR,
                    "doStep: more than %d events in one step at t = %.17g s (chattering)", MAX_EVENTS_PER_STEP, t);
            return MODEL_ERROR;
        }
    }
    bad = psi_out_of_range(&inst->s.v, m->x[X_PSI]);
    if (bad) {
        fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR, "doStep: psi = %g rad (%g deg) at t = %.17g s: %s", m->x[X_PSI],
                m->x[X_PSI] * RAD2DEG, t_end, bad);
        return MODEL_ERROR;
    }
    update_outputs(inst);
    sensor_sample(inst, h);
    fmu_log(inst, MODEL_OK, LOG_SOLVER, "t = %.9f s: %ld steps, %ld rejected, %d events", t_end,
            m->ode.n_steps - steps0, m->ode.n_rejected - rej0, count);
    return MODEL_OK;
}

/* A restored counter: >= 0 and far enough below LONG_MAX that counting on from it never overflows
 * (a doStep adds at most MAX_EVENTS_PER_STEP events and a bounded number of steps). */
static int counter_valid(long value)
{
    return value >= 0 && value <= LONG_MAX / 2;
}

/* A Motion or Side value: -1, 0 or +1. */
static int side_valid(int value)
{
    return value >= -1 && value <= 1;
}

/* A restored state: the integrator's sizes and tolerances those of the parameters (ode.c sizes its
 * stack buffers by ODE_MAX_STATES / ODE_MAX_EVENTS), finite states, the hybrid modes within their
 * enumerations, psi and theta_R within range, the geometry that of the parameters. */
ModelStatus model_check_state(const Snapshot *s, char *why, size_t n)
{
    const ModelVariables *v = &s->v;
    const ModelInternal *m = &s->x;
    VsjGeometry geo;
    const char *bad;
    int i;
    if (m->ode.n != integrated_states(v) || m->ode.n_events != N_EVENTS) {
        snprintf(why, n, "integrator size %d states, %d events (expected %d, %d)", m->ode.n, m->ode.n_events,
                 integrated_states(v), N_EVENTS);
        return MODEL_ERROR;
    }
    if (m->ode.rtol != v->solver_tolerance || !(m->ode.h_next >= 0.0) ||
        !(m->ode.t_resolution >= 0.0 && isfinite(m->ode.t_resolution)) ||
        !counter_valid(m->ode.n_steps) || !counter_valid(m->ode.n_rejected) || !counter_valid(m->ode.n_rhs) ||
        !counter_valid(m->sensor_n) || !counter_valid(m->n_events) || !isfinite(m->tau_filt)) {
        snprintf(why, n, "integrator tolerance, step proposal or counters out of range");
        return MODEL_ERROR;
    }
    for (i = 0; i < NX; i++) {
        if (!isfinite(m->x[i]) || !(m->ode.atol[i] > 0.0 && m->ode.atol[i] < 1.0)) {
            snprintf(why, n, "state %d (%g) or its absolute tolerance (%g) out of range", i, m->x[i], m->ode.atol[i]);
            return MODEL_ERROR;
        }
    }
    /* by range, never by abs(): abs(INT_MIN) is undefined and stays negative on two's complement */
    if (!side_valid((int)m->crank_mode) || !side_valid((int)m->crank_stop) || !side_valid((int)m->gear) ||
        !side_valid((int)m->psi_contact) || (int)m->drive_branch < 0 || (int)m->drive_branch > (int)DRIVE_VOLTAGE_LO) {
        snprintf(why, n, "hybrid mode out of its enumeration (crank_mode %d, crank_stop %d, gear %d, psi_contact %d, "
                 "drive_branch %d)", (int)m->crank_mode, (int)m->crank_stop, (int)m->gear, (int)m->psi_contact,
                 (int)m->drive_branch);
        return MODEL_ERROR;
    }
    bad = psi_out_of_range(v, m->x[X_PSI]);
    if (!bad && !(m->x[X_THETA_R] >= v->crank_theta_R_min - 1e-6 && m->x[X_THETA_R] <= v->crank_theta_R_max + 1e-6))
        bad = "theta_R is outside the crank end stops";
    if (!bad && !(fabs(m->x[X_GAP]) <= 0.5 * v->adjGear_backlash + 1e-6)) bad = "the gear play exceeds the backlash";
    if (bad) {
        snprintf(why, n, "%s (psi %g rad, theta_R %g rad)", bad, m->x[X_PSI], m->x[X_THETA_R]);
        return MODEL_ERROR;
    }
    VSJ_GEOMETRY_FROM_PARAMETERS(&geo, v);
    if (memcmp(&geo, &m->geo, sizeof geo) != 0 || !isfinite(m->tau_max) || !isfinite(m->tau_stall) ||
        !(m->w_noLoad > 0.0 && isfinite(m->w_noLoad)) || !(m->k > 0.0 && isfinite(m->k)) ||
        !(m->R > 0.0 && isfinite(m->R)) || !(m->i_max > 0.0 && isfinite(m->i_max)) ||
        !(m->Kp > 0.0 && isfinite(m->Kp)) || !(m->Ki > 0.0 && isfinite(m->Ki))) {
        snprintf(why, n, "geometry or drive does not match the parameters");
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

/* ---------------------------------------------------------------- Model Exchange
 * The host integrates the same 16 states with the same right-hand side (rhs) and locates the sign changes
 * of the same event functions (events); the event update is the co-simulation's handle_event, applied to
 * every event function that is negative, after the breakaway check doStep makes at the start of each
 * step (settle_crank). What doStep samples at the end of a communication step (the torque sensor's lag,
 * noise and resolution) has no sample instant here: tau_J_meas is tau_J + tauSensor.offset. */

/* The torque sensor without a sample instant. */
static void me_sensor(ModelInstance *inst)
{
    inst->s.v.tau_J_meas = inst->s.v.tau_J + inst->s.v.tauSensor_offset;
}

double *model_me_states(ModelInstance *inst)
{
    return inst->s.x.x;
}

void model_me_nominals(const ModelInstance *inst, double nominal[])
{
    (void)inst;
    memcpy(nominal, NOMINAL, sizeof NOMINAL);
}

void model_me_derivatives(ModelInstance *inst, double dx[])
{
    rhs(inst, inst->s.time, inst->s.x.x, dx);
}

void model_me_event_indicators(ModelInstance *inst, double z[])
{
    int i;
    events(inst, inst->s.time, inst->s.x.x, z);
    for (i = 0; i < N_EVENTS; i++) z[i] += ME_EVENT_MARGIN;
}

ModelStatus model_me_outputs(ModelInstance *inst)
{
    update_outputs(inst);
    me_sensor(inst);
    return MODEL_OK;
}

/* The state the host accepted, or an event left: psi within the range doStep checks. */
static ModelStatus me_check_psi(ModelInstance *inst, const char *fn)
{
    const char *bad = psi_out_of_range(&inst->s.v, inst->s.x.x[X_PSI]);
    if (!bad) return MODEL_OK;
    fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR, "%s: psi = %g rad (%g deg) at t = %.17g s: %s", fn, inst->s.x.x[X_PSI],
            inst->s.x.x[X_PSI] * RAD2DEG, inst->s.time, bad);
    return MODEL_ERROR;
}

ModelStatus model_me_step_completed(ModelInstance *inst)
{
    return me_check_psi(inst, "completedIntegratorStep");
}

ModelStatus model_me_event(ModelInstance *inst, int *next_defined, double *next_time)
{
    ModelInternal *m = &inst->s.x;
    double t = inst->s.time, g[N_EVENTS];
    int count = 0;
    *next_defined = 0; /* no time events: the inputs' discontinuities are the host's */
    (void)next_time;
    settle_crank(inst); /* as doStep at the start of a step: a changed input may start the motor or change the branch */
    for (;;) {
        int i;
        events(inst, t, m->x, g);
        for (i = 0; i < N_EVENTS && !(g[i] < 0.0); i++) continue;
        if (i == N_EVENTS) break;
        handle_event(inst, i, t);
        if (++count > MAX_EVENTS_PER_STEP) {
            fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR, "event update: more than %d events at t = %.17g s (chattering)",
                    MAX_EVENTS_PER_STEP, t);
            return MODEL_ERROR;
        }
    }
    if (me_check_psi(inst, "event update") != MODEL_OK) return MODEL_ERROR;
    update_outputs(inst);
    me_sensor(inst);
    return MODEL_OK;
}
