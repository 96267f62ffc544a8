/* The bouncing ball of the ME test FMUs BallME (FMI 2.0) and Ball3ME (FMI 3.0), not a model of the joint:
 * h' = v, v' = -g; the event indicator is h; at an impact (h <= 0 with v < 0) v := -e v, h := 0 and
 * bounces += 1. An impact slower than v_min leaves the ball at rest (no Zeno chatter); the impact that
 * brings bounces to max_bounces asks the importer to end the run (terminateSimulation). All state lives
 * in the instance. Value references: the enum below, in both modelDescription.xml files. */
#ifndef BALL_MODEL_H
#define BALL_MODEL_H

enum { VR_H = 1, VR_DER_H, VR_V, VR_DER_V, VR_G, VR_E, VR_V_MIN, VR_BOUNCES, VR_MAX_BOUNCES, N_BALL_VR };

typedef struct {
    double time, h, v, g, e, v_min;
    int bounces, max_bounces, resting, terminate;
} BallState;

static void ball_defaults(BallState *b)
{
    b->time = 0.0;
    b->h = 1.0;
    b->v = 0.0;
    b->g = 9.81;
    b->e = 0.7;
    b->v_min = 1e-3;
    b->bounces = 0;
    b->max_bounces = 1000000;
    b->resting = 0;
    b->terminate = 0;
}

static void ball_derivatives(const BallState *b, double dx[2])
{
    dx[0] = b->resting ? 0.0 : b->v;
    dx[1] = b->resting ? 0.0 : -b->g;
}

/* the event indicator: the height while the ball moves (constant once it rests) */
static double ball_indicator(const BallState *b) { return b->resting ? 1.0 : b->h; }

/* event mode: returns 1 if the continuous states changed */
static int ball_event(BallState *b)
{
    if (b->resting || b->h > 0.0 || b->v >= 0.0) return 0;
    b->h = 0.0;
    b->v = -b->e * b->v;
    b->bounces += 1;
    if (b->v < b->v_min) {
        b->v = 0.0;
        b->resting = 1;
    }
    if (b->bounces >= b->max_bounces) b->terminate = 1;
    return 1;
}

/* a Real value reference's slot, NULL if it is not one */
static double *ball_real(BallState *b, unsigned vr, double dx[2])
{
    switch (vr) {
    case VR_H: return &b->h;
    case VR_V: return &b->v;
    case VR_DER_H: ball_derivatives(b, dx); return &dx[0];
    case VR_DER_V: ball_derivatives(b, dx); return &dx[1];
    case VR_G: return &b->g;
    case VR_E: return &b->e;
    case VR_V_MIN: return &b->v_min;
    default: return 0;
    }
}

static int *ball_int(BallState *b, unsigned vr)
{
    return vr == VR_BOUNCES ? &b->bounces : vr == VR_MAX_BOUNCES ? &b->max_bounces : 0;
}

#endif
