/* The TFL path-following controller of Cardoso et al. (2021): the path-following
 * outputs, law (20) and the switching supervisor, as pure C99 functions.
 *
 * The same definitions, in the same operation order, as the Python reference
 * (harness/core/geometry.py, harness/core/controller.py), so that both agree bit for bit
 * when compiled without FMA contraction or fast-math:
 *   m = (p1 - p0) / l,  V = (-m_y, m_x),  d = -V.p0,  n = -m.p0,
 *   xi1 = V.(x, y) + d,  xi2 = V.tau(theta),  den = V.R(pi/2) tau(theta),
 *   omega = -(k1 xi1 + k2 xi2) / den, den floored at 1e-9 in magnitude.
 * No FMI headers, no I/O, no globals: every function works on caller-owned data.
 */
#ifndef TFL_CORE_H
#define TFL_CORE_H

#define TFL_MAX_WAYPOINTS 64
#define TFL_DENOMINATOR_FLOOR 1e-9
#define TFL_PI 3.141592653589793
/* Degrees to radians, as harness/core/controller.py's DEG. */
#define TFL_DEG (TFL_PI / 180.0)

/* Corner strategies: the FMU parameter `corner`; the index in Python's CORNER_STRATEGIES. */
typedef enum {
    TFL_CORNER_NONE = 0,    /* the paper's supervisor: the law alone */
    TFL_CORNER_ROTATE = 1,  /* stop and turn in place toward the law's rest heading */
    TFL_CORNER_ARC = 2,     /* the same turn on an arc of radius switch_radius / 2 */
    TFL_CORNER_COUNT = 3
} TflCorner;

typedef struct {
    double ex, ey;   /* end point p_{i+1} */
    double length;
    double mx, my;   /* unit direction m_i */
    double vx, vy;   /* unit left normal V_i */
    double d, n;     /* -V_i.p_i, -m_i.p_i */
} TflSegment;

typedef struct {
    int n_segments;
    TflSegment seg[TFL_MAX_WAYPOINTS - 1];
} TflPath;

typedef struct {
    double k1, k2, speed, switch_radius;
    double omega_max;          /* > 0: |omega| saturated at it; 0: unsaturated */
    int corner;                /* a TflCorner */
    double rotate_above_deg;   /* (0, 180): a turn starts above this heading error */
    double rotate_speed;       /* > 0, rad/s */
    double rotate_accel;       /* > 0, rad/s^2 */
    double rotate_until_deg;   /* (0, 90) and <= rotate_above_deg: the turn ends below it */
} TflParams;

typedef struct {
    int active;                /* active segment, from 0 */
    int goal_reached;          /* latched once the last waypoint is reached */
    /* corner strategies only (see tfl_control_step): */
    int checked;               /* the last segment whose activation was looked at; -1 at first */
    int turning;               /* 1 while a turn is under way */
    double omega;              /* the previous command's omega */
} TflSupervisor;

typedef struct {
    double v, omega, xi1;
    int active, goal_reached;
} TflOutput;

typedef enum {
    TFL_OK = 0,
    TFL_TOO_FEW_WAYPOINTS,
    TFL_TOO_MANY_WAYPOINTS,
    TFL_NONFINITE_WAYPOINT,
    TFL_DUPLICATE_WAYPOINT,
    TFL_DEGENERATE_SEGMENT,
    TFL_BAD_K1,
    TFL_BAD_K2,
    TFL_BAD_SPEED,
    TFL_BAD_SWITCH_RADIUS,
    TFL_BAD_OMEGA_MAX,
    TFL_BAD_CORNER,
    TFL_BAD_ROTATE_ABOVE,
    TFL_BAD_ROTATE_SPEED,
    TFL_BAD_ROTATE_ACCEL,
    TFL_BAD_ROTATE_UNTIL
} TflError;

/* Human-readable text of an error code (a static string). */
const char *tfl_error_string(int error);

/* Build the segments through n waypoints (xs[i], ys[i]). On error returns the code and
 * sets *bad_index to the offending waypoint index (from 0), when there is one. */
int tfl_path_build(TflPath *path, const double *xs, const double *ys, int n, int *bad_index);

/* TFL_OK or the code of the first invalid parameter. */
int tfl_params_check(const TflParams *params);

/* Angular velocity of law (20) for one segment; finite for finite inputs. */
double tfl_omega(const TflSegment *seg, double x, double y, double theta,
                 double k1, double k2, double omega_max);

/* The supervisor of Fig. 2: advances *active while the robot is within the switch radius
 * of the active segment's end; sets *goal_reached at the last waypoint. */
void tfl_supervise(const TflPath *path, int *active, int *goal_reached,
                   double x, double y, double switch_radius);

/* The supervisor's state before the first step. */
void tfl_supervisor_reset(TflSupervisor *sup);

/* One control step, h seconds after the previous one: updates the supervisor and writes the
 * command. With a corner strategy, the same steps as harness/core/controller.py's
 * corner_control_step (h is its `period`); without one, h is not used. */
void tfl_control_step(const TflPath *path, const TflParams *params, TflSupervisor *sup,
                      double x, double y, double theta, double h, TflOutput *out);

/* The exact solution of the kinematic unicycle, eq. (1), after h seconds with (v, omega)
 * held: the same formula as harness/plants/kinematic.py. */
void tfl_unicycle_step(double *x, double *y, double *theta, double v, double omega, double h);

#endif /* TFL_CORE_H */
