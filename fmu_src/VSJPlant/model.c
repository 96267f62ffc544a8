/* VSJPlant: Eq. 30 of the paper as interpreted in docs/model.md (MODEL_NOTES):
 *   J_M N w_1'        = tau_M - B_M N w_1 - T_0,            T_0 = T_1 / (N eta)
 *   J_2 w_2'          = T_1 - B_2 w_2 - tau_L,              T_1 = T(l, psi) + B psi' + tau_stop
 *   J_R N_R w_R'      = tau_R + tau_R_dist - B_R N_R w_R - 2 T_f / (N_R eta_R)   (Coulomb, opposing w_R)
 * with l = l(theta_R) (Eq. 27), T from Eq. 20 and T_f = f F_B(|T(l, psi) + B psi'|, l) L3 (Eqs. 28-29).
 * The crank is a hybrid system: sliding forward, sliding backward, or held (stiction or end stop);
 * its mode changes are located as events inside the step. */
#include <math.h>
#include <string.h>

#include "model_api.h"

#define MAX_EVENTS_PER_STEP 10000

typedef struct {
    double l, dl, K, T_spring, tau_stop, T_1, F_B, tau_f, T_0, friction_motor, drive;
    double pen, w_pen, dU_dl;
} Terms;

static void terms(const ModelInstance *inst, const double *x, Terms *o)
{
    const ModelVariables *v = &inst->s.v;
    const ModelInternal *m = &inst->s.x;
    double psi = x[X_PSI], w_psi = x[X_W1] - x[X_W2], T_bar;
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
    if (m->psi_contact != 0 && o->pen > 0.0) {
        double push = fmax(0.0, v->stop_c * o->pen + v->stop_d * o->w_pen);
        o->tau_stop = (psi >= 0.0 ? push : -push);
    } else {
        o->pen = fmin(o->pen, 0.0);
    }
    T_bar = o->T_spring + v->module_d * w_psi;
    o->T_1 = T_bar + o->tau_stop;
    o->F_B = vsj_clamp_force(&m->geo, o->l, T_bar);
    o->tau_f = v->clamp_f * o->F_B * v->crank_L3;
    o->friction_motor = 2.0 * o->tau_f / (v->adjGear_ratio * v->adjGear_eta);
    o->drive = v->tau_R + v->tau_R_dist;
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
    double w_psi = x[X_W1] - x[X_W2], fric_power = 0.0, stop_loss = 0.0;
    Terms o;
    (void)t;
    terms(inst, x, &o);
    dx[X_PSI] = w_psi;
    dx[X_W1] = (v->tau_M - v->motor_d * w_M - o.T_0) / (v->motor_J * N);
    dx[X_PHI2] = x[X_W2];
    dx[X_W2] = (o.T_1 - v->load_d * x[X_W2] - v->tau_L) / v->load_J;
    if (m->crank_mode == 0) {
        dx[X_THETA_R] = 0.0;
        dx[X_W_R] = 0.0;
    } else {
        double friction = m->crank_mode > 0 ? -o.friction_motor : o.friction_motor;
        dx[X_THETA_R] = x[X_W_R];
        dx[X_W_R] = (o.drive - v->adjMotor_d * w_mR + friction) / (v->adjMotor_J * NR);
        fric_power = o.friction_motor * fabs(w_mR);
    }
    if (o.pen > 0.0) stop_loss = fabs(o.tau_stop) * o.w_pen - v->stop_c * o.pen * o.w_pen;
    dx[X_WORK_M] = v->tau_M * w_M;
    dx[X_WORK_R] = o.drive * w_mR;
    dx[X_WORK_L] = v->tau_L * x[X_W2];
    dx[X_DISS] = v->motor_d * w_M * w_M + v->module_d * w_psi * w_psi + v->load_d * x[X_W2] * x[X_W2] +
                 v->adjMotor_d * w_mR * w_mR + (o.T_0 * N - o.T_1) * x[X_W1] + fric_power + stop_loss;
    dx[X_PARAM] = o.dU_dl * o.dl * x[X_W_R];
}

static void events(void *ctx, double t, const double *x, double *g)
{
    const ModelInstance *inst = (const ModelInstance *)ctx;
    const ModelVariables *v = &inst->s.v;
    const ModelInternal *m = &inst->s.x;
    Terms o;
    (void)t;
    terms(inst, x, &o);
    if (m->crank_mode > 0) {
        g[EV_CRANK_A] = x[X_W_R];                          /* comes to rest */
        g[EV_CRANK_B] = v->crank_theta_R_max - x[X_THETA_R]; /* reaches the upper stop */
    } else if (m->crank_mode < 0) {
        g[EV_CRANK_A] = -x[X_W_R];
        g[EV_CRANK_B] = x[X_THETA_R] - v->crank_theta_R_min;
    } else { /* breaks away once the drive exceeds the static friction */
        g[EV_CRANK_A] = m->crank_stop > 0 ? 1.0 : o.friction_motor - o.drive;
        g[EV_CRANK_B] = m->crank_stop < 0 ? 1.0 : o.friction_motor + o.drive;
    }
    g[EV_PSI_POS] = m->psi_contact < 0 ? 1.0 : (m->psi_contact > 0 ? 1.0 : -1.0) * (x[X_PSI] - v->stop_psi_max);
    g[EV_PSI_NEG] = m->psi_contact > 0 ? 1.0 : (m->psi_contact < 0 ? 1.0 : -1.0) * (-x[X_PSI] - v->stop_psi_max);
}

/* A held crank starts to slide when the drive beats the friction (and does not push into a stop). */
static void settle_crank(ModelInstance *inst)
{
    ModelInternal *m = &inst->s.x;
    Terms o;
    if (m->crank_mode != 0) return;
    terms(inst, m->x, &o);
    if (o.drive > o.friction_motor && m->crank_stop <= 0) {
        m->crank_mode = 1;
        m->crank_stop = 0;
    } else if (o.drive < -o.friction_motor && m->crank_stop >= 0) {
        m->crank_mode = -1;
        m->crank_stop = 0;
    }
}

static void handle_event(ModelInstance *inst, int which, double t)
{
    const ModelVariables *v = &inst->s.v;
    ModelInternal *m = &inst->s.x;
    double *x = m->x;
    Terms o;
    m->n_events++;
    if (which == EV_CRANK_A && m->crank_mode != 0) {
        x[X_W_R] = 0.0;
        m->crank_mode = 0;
        settle_crank(inst);
        fmu_log(inst, MODEL_OK, LOG_EVENTS, "t = %.9f s: crank %s at theta_R = %.6f deg", t,
                m->crank_mode == 0 ? "sticks" : "reverses", x[X_THETA_R] * 57.29577951308232);
    } else if (which == EV_CRANK_B && m->crank_mode != 0) {
        double w_mR = v->adjGear_ratio * x[X_W_R];
        int upper = m->crank_mode > 0;
        x[X_DISS] += 0.5 * v->adjMotor_J * w_mR * w_mR; /* inelastic impact on the stop */
        x[X_THETA_R] = upper ? v->crank_theta_R_max : v->crank_theta_R_min;
        x[X_W_R] = 0.0;
        m->crank_mode = 0;
        m->crank_stop = upper ? 1 : -1;
        settle_crank(inst);
        fmu_log(inst, MODEL_OK, LOG_EVENTS, "t = %.9f s: crank hits the %s stop at %.3f deg", t,
                upper ? "upper" : "lower", x[X_THETA_R] * 57.29577951308232);
    } else if (which == EV_CRANK_A || which == EV_CRANK_B) {
        m->crank_mode = which == EV_CRANK_A ? 1 : -1;
        m->crank_stop = 0;
        terms(inst, x, &o);
        fmu_log(inst, MODEL_OK, LOG_EVENTS, "t = %.9f s: crank breaks away (drive %.6g N.m, friction %.6g N.m)", t,
                o.drive, o.friction_motor);
    } else {
        int side = which == EV_PSI_POS ? 1 : -1;
        m->psi_contact = m->psi_contact == side ? 0 : side;
        fmu_log(inst, MODEL_OK, LOG_EVENTS, "t = %.9f s: deflection stop %s at psi = %.6f deg", t,
                m->psi_contact ? "contact" : "released", x[X_PSI] * 57.29577951308232);
    }
}

static void update_outputs(ModelInstance *inst)
{
    ModelVariables *v = &inst->s.v;
    ModelInternal *m = &inst->s.x;
    const double *x = m->x;
    double w_M = v->reducer_ratio * x[X_W1], w_mR = v->adjGear_ratio * x[X_W_R];
    Terms o;
    terms(inst, x, &o);
    v->psi = x[X_PSI];
    v->phi_2 = x[X_PHI2];
    v->phi_1 = x[X_PHI2] + x[X_PSI];
    v->w_1 = x[X_W1];
    v->w_2 = x[X_W2];
    v->w_M = w_M;
    v->theta_R = x[X_THETA_R];
    v->w_R = x[X_W_R];
    v->l = o.l;
    v->K = o.K;
    v->tau_spring = o.T_spring;
    v->tau_stop = o.tau_stop;
    v->tau_J = o.T_1;
    v->F_B = o.F_B;
    v->tau_f = o.tau_f;
    v->crank_stuck = m->crank_mode == 0;
    v->theta_R_stop = m->crank_stop;
    v->psi_stop = m->psi_contact;
    v->E_kin = 0.5 * (v->motor_J * w_M * w_M + v->load_J * x[X_W2] * x[X_W2] + v->adjMotor_J * w_mR * w_mR);
    v->E_spring = (v->springLaw == SpringLaw_linear ? 0.5 * vsj_stiffness(&m->geo, o.l, 0.0, NULL) * x[X_PSI] * x[X_PSI]
                                     : vsj_spring_energy(&m->geo, o.l, x[X_PSI], NULL)) +
                  (o.pen > 0.0 ? 0.5 * v->stop_c * o.pen * o.pen : 0.0);
    v->W_M = x[X_WORK_M];
    v->W_R = x[X_WORK_R];
    v->W_L = x[X_WORK_L];
    v->E_diss = x[X_DISS];
    v->W_param = x[X_PARAM];
    v->solver_nSteps = (int)m->ode.n_steps;
    v->solver_nRejected = (int)m->ode.n_rejected;
    v->solver_nEvents = (int)m->n_events;
}

ModelStatus model_check_parameters(ModelInstance *inst)
{
    const ModelVariables *v = &inst->s.v;
    const char *bad;
    double a = v->crank_theta_R_min, b = v->crank_theta_R_max;
    VSJ_GEOMETRY_FROM_PARAMETERS(&inst->s.x.geo, v);
    bad = vsj_check_crank_range(&inst->s.x.geo, a, b);
    if (!bad && (v->theta_R_start < a || v->theta_R_start > b)) bad = "theta_R_start must lie within the crank end stops";
    if (bad) {
        fmu_log(inst, MODEL_ERROR, LOG_STATUS_ERROR, "parameters: %s (theta_R in [%g, %g] rad, start %g rad)", bad, a, b,
                v->theta_R_start);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

ModelStatus model_initialize(ModelInstance *inst)
{
    ModelVariables *v = &inst->s.v;
    ModelInternal *m = &inst->s.x;
    double nominal[NX] = {1e-3, 1.0, 1.0, 1.0, 1e-1, 1.0, 1e-2, 1e-2, 1e-2, 1e-2, 1e-2};
    int i;
    double psi0 = v->phi_1_start - v->phi_2_start;
    memset(m, 0, sizeof *m);
    VSJ_GEOMETRY_FROM_PARAMETERS(&inst->s.x.geo, &inst->s.v);
    m->x[X_PSI] = psi0;
    m->x[X_W1] = v->w_1_start;
    m->x[X_PHI2] = v->phi_2_start;
    m->x[X_W2] = v->w_2_start;
    m->x[X_THETA_R] = v->theta_R_start;
    m->x[X_W_R] = v->w_R_start;
    m->crank_mode = v->w_R_start > 0.0 ? 1 : (v->w_R_start < 0.0 ? -1 : 0);
    m->crank_stop = v->theta_R_start >= v->crank_theta_R_max ? 1 : (v->theta_R_start <= v->crank_theta_R_min ? -1 : 0);
    if (m->crank_stop != 0 && m->crank_mode == m->crank_stop) { /* starting into a stop: it holds */
        m->crank_mode = 0;
        m->x[X_W_R] = 0.0;
    }
    m->psi_contact = psi0 > v->stop_psi_max ? 1 : (psi0 < -v->stop_psi_max ? -1 : 0);
    m->ode.n = NX;
    m->ode.n_events = N_EVENTS;
    m->ode.rtol = v->solver_tolerance;
    for (i = 0; i < NX; i++) m->ode.atol[i] = v->solver_tolerance * nominal[i];
    settle_crank(inst);
    v->K_min = vsj_stiffness(&m->geo, vsj_length(&m->geo, v->crank_theta_R_max, NULL), 0.0, NULL);
    v->K_max = vsj_stiffness(&m->geo, vsj_length(&m->geo, v->crank_theta_R_min, NULL), 0.0, NULL);
    update_outputs(inst);
    return MODEL_OK;
}

ModelStatus model_do_step(ModelInstance *inst, double h)
{
    ModelInternal *m = &inst->s.x;
    double t = inst->s.time, t_end = t + h;
    long steps0 = m->ode.n_steps, rej0 = m->ode.n_rejected;
    int count = 0;
    m->ode.t_resolution = 1e-12 * fmax(1.0, fabs(t));
    settle_crank(inst);
    for (;;) {
        int which = -1;
        OdeResult r = ode_advance(&m->ode, rhs, events, inst, &t, m->x, t_end, &which);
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
    update_outputs(inst);
    fmu_log(inst, MODEL_OK, LOG_SOLVER, "t = %.9f s: %ld steps, %ld rejected, %d events", t_end,
            m->ode.n_steps - steps0, m->ode.n_rejected - rej0, count);
    return MODEL_OK;
}
