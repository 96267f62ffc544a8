#ifndef MODEL_H
#define MODEL_H

#include <stdint.h>

/* Random-mode state: generator, filter coefficients and the two samples that bracket the current
 * time. Plain data (no pointers), so getting, setting and serializing the FMU state is a copy. */
typedef struct {
    uint64_t rng;     /* splitmix64 state */
    double a, b, s1;  /* filter: x2' = a x2 + b x1, x1' = a x1 + s1 g */
    double x1_next;   /* first-stage state at sample k + 1 */
    double X_k;       /* normalized signal (unit variance) at sample k */
    double X_next;    /* ... at sample k + 1 */
    long long k;      /* index of the sample at or before the current time */
} ModelInternal;

#endif
