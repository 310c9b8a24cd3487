/* Pure pursuit (Coulter 1992) and Nav2's Regulated Pure Pursuit with rotate-to-heading on a
 * piecewise-linear path, as pure C99 functions.
 *
 * The same definitions, in the same operation order, as the Python reference
 * (harness/core/pursuit.py, whose docstrings say what each step does and why), so that both
 * agree bit for bit when compiled without FMA contraction or fast-math (harness/fmu/build.py's
 * C_FLAGS). sqrt, never hypot. No FMI headers, no I/O, no globals.
 */
#ifndef PURSUIT_CORE_H
#define PURSUIT_CORE_H

#define PURSUIT_MAX_WAYPOINTS 64
/* The closest point is searched over the segments starting within this many lookahead
 * distances of the previous one (Python's SEARCH_WINDOW). */
#define PURSUIT_SEARCH_WINDOW 2.0
/* Nav2's calculateCurvature: a goal point closer than sqrt(this) m gives curvature 0. */
#define PURSUIT_MIN_CARROT_DIST2 0.001

/* Reason codes of the controller contract. */
#define PURSUIT_REASON_NONE 0
#define PURSUIT_REASON_GOAL 1
#define PURSUIT_REASON_ROTATING 2

typedef struct {
    int n_segments;
    double xs[PURSUIT_MAX_WAYPOINTS], ys[PURSUIT_MAX_WAYPOINTS];
    double lengths[PURSUIT_MAX_WAYPOINTS - 1];
    double ux[PURSUIT_MAX_WAYPOINTS - 1], uy[PURSUIT_MAX_WAYPOINTS - 1];
} PursuitPath;

/* Pure pursuit's parameters (Python's PurePursuitParams). */
typedef struct {
    double speed, switch_radius;
    double lookahead_dist;
} PpParams;

/* Regulated Pure Pursuit's parameters (Python's RppParams), Nav2's names; the flags 0 or 1. */
typedef struct {
    double speed, switch_radius;
    double lookahead_dist, min_lookahead_dist, max_lookahead_dist, lookahead_time;
    int use_velocity_scaled_lookahead_dist;
    int use_regulated_linear_velocity_scaling;
    double regulated_linear_scaling_min_radius, regulated_linear_scaling_min_speed;
    double min_approach_linear_velocity, approach_velocity_scaling_dist;
    int use_rotate_to_heading;
    double rotate_to_heading_min_angle, rotate_to_heading_angular_vel, max_angular_accel;
} RppParams;

/* What a step remembers (Python's PursuitState). */
typedef struct {
    int segment;       /* the closest point's segment, from 0 */
    double along;      /* its distance from the segment's start, m */
    int goal_reached;  /* latched */
    double v, omega;   /* the previous command */
} PursuitState;

typedef struct {
    double v, omega;
    int active_segment, reason;
} PursuitOutput;

typedef enum {
    PURSUIT_OK = 0,
    PURSUIT_TOO_FEW_WAYPOINTS,
    PURSUIT_TOO_MANY_WAYPOINTS,
    PURSUIT_NONFINITE_WAYPOINT,
    PURSUIT_DEGENERATE_SEGMENT,
    PURSUIT_BAD_SPEED,
    PURSUIT_BAD_SWITCH_RADIUS,
    PURSUIT_BAD_LOOKAHEAD_DIST,
    PURSUIT_BAD_MIN_LOOKAHEAD_DIST,
    PURSUIT_BAD_MAX_LOOKAHEAD_DIST,
    PURSUIT_BAD_LOOKAHEAD_TIME,
    PURSUIT_BAD_USE_VELOCITY_SCALED_LOOKAHEAD_DIST,
    PURSUIT_BAD_USE_REGULATED_LINEAR_VELOCITY_SCALING,
    PURSUIT_BAD_MIN_RADIUS,
    PURSUIT_BAD_MIN_SPEED,
    PURSUIT_BAD_MIN_APPROACH_LINEAR_VELOCITY,
    PURSUIT_BAD_APPROACH_VELOCITY_SCALING_DIST,
    PURSUIT_BAD_USE_ROTATE_TO_HEADING,
    PURSUIT_BAD_ROTATE_TO_HEADING_MIN_ANGLE,
    PURSUIT_BAD_ROTATE_TO_HEADING_ANGULAR_VEL,
    PURSUIT_BAD_MAX_ANGULAR_ACCEL
} PursuitError;

/* Human-readable text of an error code (a static string, the parameter's name first). */
const char *pursuit_error_string(int error);

/* Build the polyline through n waypoints; on error the code, *bad_index the waypoint (from 0). */
int pursuit_path_build(PursuitPath *path, const double *xs, const double *ys, int n, int *bad_index);

/* PURSUIT_OK or the code of the first invalid parameter. */
int pp_params_check(const PpParams *params);
int rpp_params_check(const RppParams *params);

/* The state before the first step. */
void pursuit_state_reset(PursuitState *state);

/* The closest point at or ahead of (*segment, *along), over the segments starting within
 * `window` m of it along the path; updates *segment, *along. */
void pursuit_closest_point(const PursuitPath *path, int *segment, double *along, double x, double y, double window);

/* The goal point at `lookahead` m from the robot beyond the closest point (segment, along). */
void pursuit_goal_point(const PursuitPath *path, int segment, double along, double x, double y, double lookahead,
                        double *gx, double *gy);

/* The curvature of the arc from the pose to (gx, gy), and the point in the robot's frame. */
double pursuit_curvature(double gx, double gy, double x, double y, double theta, double *forward, double *lateral);

/* One step of each law (h: the time since the previous step, s). */
void pp_step(const PursuitPath *path, const PpParams *params, PursuitState *state, double x, double y, double theta,
             PursuitOutput *out);
void rpp_step(const PursuitPath *path, const RppParams *params, PursuitState *state, double x, double y, double theta,
              double h, PursuitOutput *out);

#endif /* PURSUIT_CORE_H */
