/* The FMI 2.0 co-simulation layer over model_api.h. */
#ifndef FMI2_LAYER_H
#define FMI2_LAYER_H

#include "fmi2Functions.h"
#include "model_api.h"

/* An FMI 2.0 instance: the model's instance first (so the two pointers coincide), then the host's
 * callbacks, which only this layer knows. */
typedef struct {
    ModelInstance m;
    fmi2CallbackFunctions cb;
} Fmi2Instance;

#endif
