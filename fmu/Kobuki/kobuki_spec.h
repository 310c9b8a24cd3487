/* The Kobuki's MJCF model with a level's and a case's edits, over MuJoCo's mjSpec C API.
 *
 * The C form of harness/plants/kobuki_model.py's `edit_spec` (mujoco-ideal's stiff servos and
 * grip, the wheel-floor friction, a payload on the top plate, each wheel's rolling radius, a
 * first-order lag of the wheel servos), edit for edit, so that the compiled model is the one
 * Python's `build_model` compiles (tests/test_kobuki_fmu.py compares them). The numbers are
 * the Python module's (IDEAL_KV, IDEAL_WHEEL_FRICTION, WHEEL_AXLE_Z, the payload box). */
#ifndef KOBUKI_SPEC_H
#define KOBUKI_SPEC_H

#include <stddef.h>
#include <mujoco/mujoco.h>

/* What a level and a case change in the model file (kobuki_model.ModelOptions). */
typedef struct {
    int ideal;                 /* mujoco-ideal's stiff servos, grip and frictionless casters */
    double friction;           /* wheel-floor sliding friction; 0: the level's own */
    double payload;            /* kg on the top plate; 0: none */
    double wheel_radius_left;  /* rolling radius, m; the nominal KOBUKI_WHEEL_RADIUS leaves the wheel as it is */
    double wheel_radius_right;
    double wheel_lag;          /* time constant, s, of the servos' set speed; 0: none */
} KobukiModelOptions;

#define KOBUKI_WHEEL_RADIUS 0.035

/* The compiled model of the MJCF file `path` with `options` applied, or NULL with the reason in
 * error[error_size]. The caller frees it with mj_deleteModel. */
mjModel *kobuki_build_model(const char *path, const KobukiModelOptions *options, char *error, size_t error_size);

#endif /* KOBUKI_SPEC_H */
