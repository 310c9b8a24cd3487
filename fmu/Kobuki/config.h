/* Kobuki: the MuJoCo Kobuki at one of three fidelity levels as a co-simulation FMU, the plant
 * a controller FMU closes its loop around (harness/fmu/model.py's variable table, docs/reference/kobuki-fmu.md).
 *
 * MuJoCo's model and data are not plain old data: they live outside the instance's state, in
 * the resources the instance opens (MODEL_OWNS_RESOURCES, model.h); the state holds what a
 * continuation needs (the field model's state, MuJoCo's integration state), so that an FMU
 * state is still one assignment. The value references are in variables.h, generated from the
 * variable table into the FMU's sources/ by harness/fmu/build.py. */
#ifndef CONFIG_H
#define CONFIG_H

#include "kobuki_field.h"
#include "variables.h"

#define MODEL_IDENTIFIER Kobuki
#define MODEL_IDENTIFIER_STRING "Kobuki"
#define INSTANTIATION_TOKEN "{4f0c7b52-9d5e-4e7a-a0a1-6b3c2d8e5f17}"
#define MODEL_OWNS_RESOURCES 1

/* The MJCF file in the FMU's resources folder. */
#define KOBUKI_MJCF "kobuki.xml"
/* Room for MuJoCo's integration state (mj_stateSize(mjSTATE_INTEGRATION): 68 numbers for the Kobuki). */
#define KOBUKI_MJ_STATE_MAX 512

/* The parameters, as the table names them. */
typedef struct {
    int fidelity;               /* 0 mujoco-ideal, 1 mujoco, 2 mujoco-field */
    double x0, y0, theta0;
    double latency, wheel_lag, wheel_radius_left, wheel_radius_right;
    double gyro_scale_error, gyro_bias, gyro_noise;
    int seed;
    double friction, payload;
    int smoother;               /* 0 none, 1 kobuki_core, 2 turtlebot, 3 kobuki_core_numbers, 4 turtlebot_numbers */
    double smoother_accel, smoother_decel, smoother_angular_accel, smoother_angular_decel;
    double smoother_speed_limit, smoother_angular_speed_limit;
} KobukiParameters;

/* What a setter may change: saved before a set of several variables and put back when one is
 * refused (model.h's ModelSettable), a small copy where the whole state is large. */
typedef struct {
    double v, omega;            /* the inputs, held over a doStep */
    KobukiParameters p;
} ModelSettable;

typedef struct {
    ModelSettable set;
    int physics;                /* 1 from exitInitializationMode: the state below is live */
    int mujoco_version;         /* mj_version() of the library that wrote the state */
    int mj_state_size;          /* mj_stateSize(model, mjSTATE_INTEGRATION) */
    double mj_state[KOBUKI_MJ_STATE_MAX]; /* MuJoCo's integration state after the last step */
    KobukiFieldOutput out;
    KobukiFieldState field;
} ModelData;

#endif /* CONFIG_H */
