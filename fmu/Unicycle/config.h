/* Unicycle: the kinematic unicycle of eq. (1) as a co-simulation FMU, the plant of the SSP.
 * Value references: the C side of the single source of truth (harness/fmu_model.py holds
 * the Python table; tests/test_fmu_build.py checks that they agree). */
#ifndef CONFIG_H
#define CONFIG_H

#include "tfl_core.h"

#define MODEL_IDENTIFIER Unicycle
#define MODEL_IDENTIFIER_STRING "Unicycle"
#define INSTANTIATION_TOKEN "{39cd2a90-6985-4fd1-8bd8-76ec5fb1f03b}"

typedef enum {
    vr_time = 0,
    vr_v = 1,
    vr_omega = 2,
    vr_x = 10,
    vr_y = 11,
    vr_theta = 12,
    vr_x0 = 20,
    vr_y0 = 21,
    vr_theta0 = 22
} ValueReference;

typedef struct {
    double v, omega;        /* inputs, held over a step */
    double x, y, theta;     /* the pose (outputs) */
    double x0, y0, theta0;  /* parameters */
} ModelData;

#endif /* CONFIG_H */
