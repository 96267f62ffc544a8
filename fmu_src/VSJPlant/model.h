#ifndef MODEL_H
#define MODEL_H

#include "ode.h"
#include "vsj_physics.h"

/* Continuous states. psi is a state of its own (not phi_1 - phi_2) so that the error control
 * sees the small deflection directly instead of the difference of two growing angles. X_W_R is the
 * adjustment motor's speed divided by adjGear.ratio (the crank speed while the gear drives the
 * crank). X_GAP, the motor's position inside the gearbox backlash (motor angle / N_R - theta_R), is
 * last: it is integrated only when adjGear.backlash > 0, so that without backlash the integrator
 * (whose error norm averages over its states) computes exactly what it did before backlash existed.
 * The electrical drive's states follow it (armature current, the current loop's integrator, the
 * electrical energy in and the copper loss): integrated, with X_GAP, only for adjMotor.drive =
 * electrical, so that the other drives keep their integrator bit for bit. */
enum {
    X_PSI, X_W1, X_PHI2, X_W2, X_THETA_R, X_W_R, X_WORK_M, X_WORK_R, X_WORK_L, X_DISS, X_PARAM, X_GAP,
    X_I, X_Z, X_WORK_EL, X_E_CU, NX
};

enum { EV_CRANK_A, EV_CRANK_B, EV_PSI_POS, EV_PSI_NEG, EV_DRIVE, N_EVENTS };

/* Motion of the adjustment motor; while the gear engages on that side it moves the crank too. */
typedef enum { MOTION_BACKWARD = -1, MOTION_HELD = 0, MOTION_FORWARD = 1 } Motion;
/* A side of a stop or of the gear play: the crank end stops, the deflection stops, gear contact. */
typedef enum { SIDE_NEG = -1, SIDE_NONE = 0, SIDE_POS = 1 } Side;
/* Which limit of the rated drive's envelope acts (ideal drive: always DRIVE_COMMAND). */
typedef enum {
    DRIVE_COMMAND,    /* the command lies inside the envelope */
    DRIVE_CURRENT_HI, /* clipped to +tau_max (current limit) */
    DRIVE_VOLTAGE_HI, /* clipped to tau_stall (1 - w / w_noLoad) (back-EMF line) */
    DRIVE_CURRENT_LO, /* clipped to -tau_max */
    DRIVE_VOLTAGE_LO  /* clipped to -tau_stall (1 + w / w_noLoad) */
} DriveBranch;

typedef struct {
    OdeSolver ode;
    VsjGeometry geo;
    double x[NX];
    double tau_max, tau_stall; /* rated drive at the motor shaft (model_initialize) */
    double w_noLoad;           /* no-load speed at the motor shaft, for the reading in force */
    double k, R, i_max;        /* electrical drive: torque constant, resistance, current limit in use */
    double Kp, Ki;             /* electrical drive: PI current loop gains (V/A, V/(A.s)) */
    double tau_filt;           /* joint torque sensor: its first-order lag's output (N.m) */
    long sensor_n;             /* joint torque sensor: samples taken (the noise's counter) */
    Motion crank_mode;         /* motion of the adjustment motor (and of the crank while engaged) */
    Side crank_stop;           /* the crank rests against its lower / upper end stop */
    Side gear;                 /* with backlash: the side the motor touches the crank on, NONE inside the play */
    Side psi_contact;          /* touching the negative / positive deflection stop */
    DriveBranch drive_branch;  /* for the event function only; the torque itself is clipped directly */
    long n_events;
} ModelInternal;

#endif
