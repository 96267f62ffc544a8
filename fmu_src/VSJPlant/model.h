#ifndef MODEL_H
#define MODEL_H

#include "ode.h"
#include "vsj_physics.h"

/* Continuous states. psi is a state of its own (not phi_1 - phi_2) so that the error control
 * sees the small deflection directly instead of the difference of two growing angles. */
enum { X_PSI, X_W1, X_PHI2, X_W2, X_THETA_R, X_W_R, X_WORK_M, X_WORK_R, X_WORK_L, X_DISS, X_PARAM, NX };

enum { EV_CRANK_A, EV_CRANK_B, EV_PSI_POS, EV_PSI_NEG, N_EVENTS };

typedef struct {
    OdeSolver ode;
    VsjGeometry geo;
    double x[NX];
    int crank_mode;  /* +1 or -1: sliding in that direction; 0: held by friction or an end stop */
    int crank_stop;  /* -1 / +1: resting against the lower / upper crank stop */
    int psi_contact; /* -1 / +1: touching the negative / positive deflection stop */
    long n_events;
} ModelInternal;

#endif
