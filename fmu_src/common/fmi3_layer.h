/* The FMI 3.0 co-simulation layer over fmu_core.h / model_api.h. */
#ifndef FMI3_LAYER_H
#define FMI3_LAYER_H

#include "fmi3Functions.h"
#include "model_api.h"

/* An FMI 3.0 instance: the model's instance first (so the two pointers coincide), then the host's
 * environment and logger, which only this layer knows (logMessage may be NULL: no logging). */
typedef struct {
    ModelInstance m;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log_message;
} Fmi3Instance;

#endif
