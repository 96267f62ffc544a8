/* Dormand-Prince 5(4) integrator with error control and event location, for use inside
 * one communication step. The solver struct is plain data so it can live in a serializable snapshot. */
#ifndef ODE_H
#define ODE_H

#define ODE_MAX_STATES 16
#define ODE_MAX_EVENTS 8
/* Attempted steps (accepted or rejected) in one ode_advance call before ODE_FAIL_STEPS. */
#define ODE_MAX_STEPS_PER_CALL 1000000L

typedef void (*OdeRhs)(void *ctx, double t, const double *x, double *dxdt);
/* Event functions: an event fires when g_i goes from >= 0 to < 0 within a step. */
typedef void (*OdeEvents)(void *ctx, double t, const double *x, double *g);

typedef struct {
    int n;              /* number of states */
    int n_events;       /* number of event functions (0 for none) */
    double rtol;
    double atol[ODE_MAX_STATES];
    double h_next;      /* step size proposal, carried across calls */
    double t_resolution; /* events are located to within this time */
    long n_steps, n_rejected, n_rhs;
} OdeSolver;

typedef enum {
    ODE_DONE = 0,        /* reached t_end */
    ODE_EVENT = 1,       /* stopped just past an event; *event holds its index */
    ODE_FAIL_STEP = -1,  /* step size fell below the resolution of t */
    ODE_FAIL_NAN = -2,   /* the right-hand side returned a non-finite value */
    ODE_FAIL_STEPS = -3  /* too many steps for one call */
} OdeResult;

/* Integrate x from *t to t_end (exactly), stopping early just past the first event. An event
 * function that is already negative at *t is reported at once, without advancing. */
OdeResult ode_advance(OdeSolver *s, OdeRhs f, OdeEvents g, void *ctx, double *t, double *x, double t_end,
                      int *event);

#endif
