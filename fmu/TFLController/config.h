/* TFLController: the supervised TFL path-following controller as an FMU.
 *
 * The value references below are the single C-side truth; harness/fmu_model.py holds the
 * Python table the model descriptions are generated from, and tests/test_fmu_build.py
 * checks that the two agree.
 */
#ifndef CONFIG_H
#define CONFIG_H

#include "tfl_core.h"

#define MODEL_IDENTIFIER TFLController
#define MODEL_IDENTIFIER_STRING "TFLController"
#define INSTANTIATION_TOKEN "{612942ad-2f8d-4162-8a7c-14f59cdd3bc9}"

#define WP_MAX TFL_MAX_WAYPOINTS

typedef enum {
    vr_time = 0,
    /* inputs: the measured pose */
    vr_x = 1,
    vr_y = 2,
    vr_theta = 3,
    /* outputs: the command and the supervisor's state */
    vr_v = 10,
    vr_omega = 11,
    vr_cross_track_error = 12,
    vr_active_segment = 13,
    vr_goal_reached = 14,
    /* parameters */
    vr_k1 = 20,
    vr_k2 = 21,
    vr_speed = 22,
    vr_switch_radius = 23,
    vr_omega_max = 24,
    vr_n_waypoints = 25,
    /* corner strategy (beyond the paper) */
    vr_corner = 26,
    vr_rotate_above_deg = 27,
    vr_rotate_speed = 28,
    vr_rotate_accel = 29,
    vr_rotate_until_deg = 30,
    /* FMI 2.0: wp_x[i] (i = 1..64) has vr_wp_x + i - 1; FMI 3.0: one array of 64 */
    vr_wp_x = 100,
    vr_wp_y = 200
} ValueReference;

typedef struct {
    double x, y, theta;                 /* inputs */
    TflParams params;
    int n_waypoints;
    double wp_x[WP_MAX], wp_y[WP_MAX];
    TflPath path;                       /* built at exitInitializationMode */
    TflSupervisor supervisor;
    TflOutput out;
} ModelData;

#endif /* CONFIG_H */
