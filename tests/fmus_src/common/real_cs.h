/* The FMI 2.0 co-simulation layer of the small test FMUs whose variables are all Real (Gain, Mass, Spring):
 * instantiation, reset, Real get and set, the step, the status queries and FMU states as copies of the values.
 * A model supplies its number of variables and the four functions below; Integer, Boolean and String calls are
 * refused with a logged message, the rest (serialization, derivatives) fmi2Error. Not a model of the joint. */
#ifndef REAL_CS_H
#define REAL_CS_H

#define REAL_CS_MAX_VR 16

typedef struct {
    double real[REAL_CS_MAX_VR];
    double time;
} RealState;

/* The model's variables: value references 0 .. n - 1 (at most REAL_CS_MAX_VR). */
int model_n_vr(void);
/* The start values, into a zeroed state (at instantiation and reset). */
void model_start(RealState *s);
/* Set variable vr to v (the state's other values may follow); NULL, or why it is refused. */
const char *model_set(RealState *s, unsigned vr, double v);
/* The outputs from the values and the time (after setup, initialization, a set and a step). */
void model_outputs(RealState *s);
/* Advance the values from time t by h (the layer then sets the time and computes the outputs). */
void model_step(RealState *s, double t, double h);

#endif
