/* Unicycle: the kinematic unicycle of eq. (1) as a co-simulation FMU, the plant of the SSP.
 * The value references (enum ValueReference) are in variables.h, generated from the variable
 * table of harness/fmu/model.py into the FMU's sources/ by harness/fmu/build.py. */
#ifndef CONFIG_H
#define CONFIG_H

#include "tfl_core.h"
#include "variables.h"

#define MODEL_IDENTIFIER Unicycle
#define MODEL_IDENTIFIER_STRING "Unicycle"
#define INSTANTIATION_TOKEN "{39cd2a90-6985-4fd1-8bd8-76ec5fb1f03b}"

typedef struct {
    double v, omega;        /* inputs, held over a step */
    double x, y, theta;     /* the pose (outputs) */
    double x0, y0, theta0;  /* parameters */
} ModelData;

#endif /* CONFIG_H */
