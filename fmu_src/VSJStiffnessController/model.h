#ifndef MODEL_H
#define MODEL_H

#include "vsj_physics.h"

/* Longest computation delay (parameter delaySamples, max in model.toml) the torque pipeline holds. */
#define DELAY_MAX 16

/* Discrete controller state between sample instants: plain data, so getting and setting the FMU state is a copy. */
typedef struct {
    VsjGeometry geo;
    long long k_next;    /* index k of the next sample instant startTime + k Ts still to execute */
    double integ;        /* PID integral term (N.m), forward Euler */
    double deriv;        /* filtered PID derivative term (N.m) */
    double ed_prev;      /* c theta_R_set - theta_R at the previous sample */
    double set_prev;     /* theta_R_set of the previous sample, for the slew-rate limit */
    double dtheta;       /* integrating stiffness-error correction added to theta_R_ref (rad) */
    double tau_pipe[DELAY_MAX]; /* torques computed but not yet applied: slot k mod delaySamples holds sample k - d */
    double ffw_theta;    /* theta_R_ref of the previous sample (feed-forward modes) */
    double ffw_w;        /* filtered crank speed the reference demands (rad/s) */
    double ffw_a;        /* filtered crank acceleration the reference demands (rad/s^2) */
    double crank_est;    /* crank angle behind the modelled backlash (output theta_R_est; adjGear.backlash) */
    double drv_tau;      /* the controller's model of the torque the driver delivers at this sample instant (N.m),
                            for the current-loop compensation (ff.currentLoopBandwidth > 0) */
    /* mode stiffnessEst: forgotten sums over the accepted edge events of 1, T_model, T_model^2, tau_J and
     * T_model tau_J (the least-squares line tau_J = c T_model + o) */
    double est_S1, est_ST, est_STT, est_Sy, est_STy;
    double est_b;        /* backlash in use with est.backlash (rad; adjGear.backlash until data arrive) */
    double est_SX, est_SXX, est_STX, est_SXy; /* est.backlash: the sums of X, X^2, T_model X, X tau_J */
    double crank_ref;    /* est.backlash: crank angle behind adjGear.backlash, where the backlash is linearised */
    double th_last;      /* est.backlash: the previous measured crank angle */
    int last_dir;        /* est.backlash: sign of the last change of the measured angle (0 before any) */
    double est_c;        /* estimated stiffness scale K_real / K_model (1 until data arrive) */
    double est_o;        /* estimated torque sensor offset (N.m; 0 until data arrive) */
    double est_count;    /* psi encoder reading of the previous sample, in counts */
    double est_tau;      /* tau_J of the previous sample */
    double est_l;        /* effective length at the measured crank angle of the previous sample */
    double est_t;        /* time of the last accepted edge event */
    long long est_events; /* accepted edge events (output est_events) */
    int est_started;     /* a previous sample exists */
    int est_warned;      /* the implausible-torque warning is issued once per instance */
    double stuck_tau;    /* tau_J value repeated bit for bit since stuck_t0 */
    double stuck_t0;     /* time of the sample where tau_J took the value stuck_tau */
    double stuck_lo, stuck_hi; /* range of the measured psi since stuck_t0 */
    int stuck_started;   /* a previous tau_J exists */
    int stuck_warned;    /* the constant-torque warning is issued once per instance */
    int limit_logged;    /* the K_ref range warning is issued once per instance */
    int was_saturated;   /* for LOG_EVENTS messages on saturation changes */
} ModelInternal;

#endif
