/* Pure C99 core of the pursuit path followers; see pursuit_core.h and harness/core/pursuit.py. */
#include <math.h>
#include "pursuit_core.h"

static int is_finite(double v) { return v - v == 0.0; } /* false for NaN and +-inf */
static int positive_finite(double v) { return is_finite(v) && v > 0.0; }
static int flag(int v) { return v == 0 || v == 1; }

const char *pursuit_error_string(int error) {
    switch (error) {
    case PURSUIT_OK: return "ok";
    case PURSUIT_TOO_FEW_WAYPOINTS: return "a path needs at least 2 waypoints";
    case PURSUIT_TOO_MANY_WAYPOINTS: return "a path holds at most 64 waypoints";
    case PURSUIT_NONFINITE_WAYPOINT: return "a waypoint coordinate is not a finite number";
    case PURSUIT_DEGENERATE_SEGMENT: return "consecutive waypoints coincide or are too far apart";
    case PURSUIT_BAD_SPEED: return "speed must be a finite number > 0";
    case PURSUIT_BAD_SWITCH_RADIUS: return "switch_radius must be a finite number > 0";
    case PURSUIT_BAD_LOOKAHEAD_DIST: return "lookahead_dist must be a finite number > 0";
    case PURSUIT_BAD_MIN_LOOKAHEAD_DIST: return "min_lookahead_dist must be a finite number > 0 and at most max_lookahead_dist";
    case PURSUIT_BAD_MAX_LOOKAHEAD_DIST: return "max_lookahead_dist must be a finite number > 0";
    case PURSUIT_BAD_LOOKAHEAD_TIME: return "lookahead_time must be a finite number > 0";
    case PURSUIT_BAD_USE_VELOCITY_SCALED_LOOKAHEAD_DIST: return "use_velocity_scaled_lookahead_dist must be 0 or 1";
    case PURSUIT_BAD_USE_REGULATED_LINEAR_VELOCITY_SCALING: return "use_regulated_linear_velocity_scaling must be 0 or 1";
    case PURSUIT_BAD_MIN_RADIUS: return "regulated_linear_scaling_min_radius must be a finite number > 0";
    case PURSUIT_BAD_MIN_SPEED: return "regulated_linear_scaling_min_speed must be a finite number >= 0";
    case PURSUIT_BAD_MIN_APPROACH_LINEAR_VELOCITY: return "min_approach_linear_velocity must be a finite number > 0";
    case PURSUIT_BAD_APPROACH_VELOCITY_SCALING_DIST: return "approach_velocity_scaling_dist must be a finite number > 0";
    case PURSUIT_BAD_USE_ROTATE_TO_HEADING: return "use_rotate_to_heading must be 0 or 1";
    case PURSUIT_BAD_ROTATE_TO_HEADING_MIN_ANGLE: return "rotate_to_heading_min_angle must be in (0, pi)";
    case PURSUIT_BAD_ROTATE_TO_HEADING_ANGULAR_VEL: return "rotate_to_heading_angular_vel must be a finite number > 0";
    case PURSUIT_BAD_MAX_ANGULAR_ACCEL: return "max_angular_accel must be a finite number > 0";
    default: return "unknown error";
    }
}

int pursuit_path_build(PursuitPath *path, const double *xs, const double *ys, int n, int *bad_index) {
    int i;
    *bad_index = -1;
    path->n_segments = 0;
    if (n < 2) return PURSUIT_TOO_FEW_WAYPOINTS;
    if (n > PURSUIT_MAX_WAYPOINTS) return PURSUIT_TOO_MANY_WAYPOINTS;
    for (i = 0; i < n; i++) {
        if (!is_finite(xs[i]) || !is_finite(ys[i])) {
            *bad_index = i;
            return PURSUIT_NONFINITE_WAYPOINT;
        }
        path->xs[i] = xs[i];
        path->ys[i] = ys[i];
    }
    for (i = 0; i < n - 1; i++) {
        double dx = xs[i + 1] - xs[i];
        double dy = ys[i + 1] - ys[i];
        double length = sqrt(dx * dx + dy * dy);
        if (!(length > 0.0 && is_finite(length))) {
            *bad_index = i + 1;
            return PURSUIT_DEGENERATE_SEGMENT;
        }
        path->lengths[i] = length;
        path->ux[i] = dx / length;
        path->uy[i] = dy / length;
    }
    path->n_segments = n - 1;
    return PURSUIT_OK;
}

int pp_params_check(const PpParams *p) {
    if (!positive_finite(p->speed)) return PURSUIT_BAD_SPEED;
    if (!positive_finite(p->switch_radius)) return PURSUIT_BAD_SWITCH_RADIUS;
    if (!positive_finite(p->lookahead_dist)) return PURSUIT_BAD_LOOKAHEAD_DIST;
    return PURSUIT_OK;
}

int rpp_params_check(const RppParams *p) {
    if (!positive_finite(p->speed)) return PURSUIT_BAD_SPEED;
    if (!positive_finite(p->switch_radius)) return PURSUIT_BAD_SWITCH_RADIUS;
    if (!positive_finite(p->lookahead_dist)) return PURSUIT_BAD_LOOKAHEAD_DIST;
    if (!positive_finite(p->max_lookahead_dist)) return PURSUIT_BAD_MAX_LOOKAHEAD_DIST;
    if (!positive_finite(p->min_lookahead_dist) || p->min_lookahead_dist > p->max_lookahead_dist)
        return PURSUIT_BAD_MIN_LOOKAHEAD_DIST;
    if (!positive_finite(p->lookahead_time)) return PURSUIT_BAD_LOOKAHEAD_TIME;
    if (!flag(p->use_velocity_scaled_lookahead_dist)) return PURSUIT_BAD_USE_VELOCITY_SCALED_LOOKAHEAD_DIST;
    if (!flag(p->use_regulated_linear_velocity_scaling)) return PURSUIT_BAD_USE_REGULATED_LINEAR_VELOCITY_SCALING;
    if (!positive_finite(p->regulated_linear_scaling_min_radius)) return PURSUIT_BAD_MIN_RADIUS;
    if (!(is_finite(p->regulated_linear_scaling_min_speed) && p->regulated_linear_scaling_min_speed >= 0.0))
        return PURSUIT_BAD_MIN_SPEED;
    if (!positive_finite(p->min_approach_linear_velocity)) return PURSUIT_BAD_MIN_APPROACH_LINEAR_VELOCITY;
    if (!positive_finite(p->approach_velocity_scaling_dist)) return PURSUIT_BAD_APPROACH_VELOCITY_SCALING_DIST;
    if (!flag(p->use_rotate_to_heading)) return PURSUIT_BAD_USE_ROTATE_TO_HEADING;
    if (!(p->rotate_to_heading_min_angle > 0.0 && p->rotate_to_heading_min_angle < 3.141592653589793))
        return PURSUIT_BAD_ROTATE_TO_HEADING_MIN_ANGLE;
    if (!positive_finite(p->rotate_to_heading_angular_vel)) return PURSUIT_BAD_ROTATE_TO_HEADING_ANGULAR_VEL;
    if (!positive_finite(p->max_angular_accel)) return PURSUIT_BAD_MAX_ANGULAR_ACCEL;
    return PURSUIT_OK;
}

void pursuit_state_reset(PursuitState *state) {
    state->segment = 0;
    state->along = 0.0;
    state->goal_reached = 0;
    state->v = 0.0;
    state->omega = 0.0;
}

void pursuit_closest_point(const PursuitPath *path, int *segment, double *along, double x, double y, double window) {
    int best_segment = *segment;
    double best_along = *along, best_d2 = INFINITY;
    double start = *along, travelled = 0.0;
    int j = *segment, last = path->n_segments;
    for (;;) {
        double ax = path->xs[j], ay = path->ys[j], ux = path->ux[j], uy = path->uy[j], length = path->lengths[j];
        double t = (x - ax) * ux + (y - ay) * uy;
        double dx, dy, d2;
        if (!(t > start)) /* NaN too: the start */
            t = start;
        else if (t > length)
            t = length;
        dx = x - (ax + t * ux);
        dy = y - (ay + t * uy);
        d2 = dx * dx + dy * dy;
        if (d2 < best_d2) {
            best_segment = j;
            best_along = t;
            best_d2 = d2;
        }
        travelled = travelled + (length - start);
        j++;
        if (j == last || travelled > window) break;
        start = 0.0;
    }
    *segment = best_segment;
    *along = best_along;
}

void pursuit_goal_point(const PursuitPath *path, int segment, double along, double x, double y, double lookahead,
                        double *gx, double *gy) {
    double l2 = lookahead * lookahead;
    double ax = path->xs[segment] + along * path->ux[segment];
    double ay = path->ys[segment] + along * path->uy[segment];
    double fx = ax - x, fy = ay - y;
    int j = segment, last = path->n_segments;
    if (!(fx * fx + fy * fy < l2)) { /* as far as L or farther from the path (NaN too): aim at it */
        *gx = ax;
        *gy = ay;
        return;
    }
    while (j < last) {
        double bx = path->xs[j + 1], by = path->ys[j + 1];
        double ex = bx - x, ey = by - y;
        if (ex * ex + ey * ey >= l2) {
            double hx, hy, a, b, c, t;
            fx = ax - x;
            fy = ay - y;
            hx = bx - ax;
            hy = by - ay;
            a = hx * hx + hy * hy;
            b = fx * hx + fy * hy;
            c = fx * fx + fy * fy - l2;
            t = (-b + sqrt(b * b - a * c)) / a;
            if (t > 1.0)
                t = 1.0;
            else if (!(t > 0.0))
                t = 0.0;
            *gx = ax + t * hx;
            *gy = ay + t * hy;
            return;
        }
        ax = bx;
        ay = by;
        j++;
    }
    *gx = path->xs[last];
    *gy = path->ys[last];
}

double pursuit_curvature(double gx, double gy, double x, double y, double theta, double *forward, double *lateral) {
    double c = cos(theta), s = sin(theta);
    double dx = gx - x, dy = gy - y;
    double d2;
    *forward = c * dx + s * dy;
    *lateral = c * dy - s * dx;
    d2 = *forward * *forward + *lateral * *lateral;
    if (d2 > PURSUIT_MIN_CARROT_DIST2) return 2.0 * *lateral / d2;
    return 0.0;
}

/* Python's _goal_reached: the closest point on the last segment, within the radius of its end. */
static int goal_reached(const PursuitPath *path, int segment, double x, double y, double switch_radius) {
    int last = path->n_segments;
    double dx, dy;
    if (segment != last - 1) return 0;
    dx = x - path->xs[last];
    dy = y - path->ys[last];
    return !(dx * dx + dy * dy > switch_radius * switch_radius); /* NaN too, as TFL's supervisor */
}

/* The goal reached: the robot stopped (Python's _stopped). */
static void stopped(PursuitState *state, PursuitOutput *out) {
    state->v = 0.0;
    state->omega = 0.0;
    out->v = 0.0;
    out->omega = 0.0;
    out->active_segment = state->segment;
    out->reason = PURSUIT_REASON_GOAL;
}

void pp_step(const PursuitPath *path, const PpParams *p, PursuitState *state, double x, double y, double theta,
             PursuitOutput *out) {
    double lookahead, gx, gy, k, forward, lateral, v, omega;
    if (state->goal_reached) {
        stopped(state, out);
        return;
    }
    lookahead = p->lookahead_dist;
    pursuit_closest_point(path, &state->segment, &state->along, x, y, PURSUIT_SEARCH_WINDOW * lookahead);
    if (goal_reached(path, state->segment, x, y, p->switch_radius)) {
        state->goal_reached = 1;
        stopped(state, out);
        return;
    }
    pursuit_goal_point(path, state->segment, state->along, x, y, lookahead, &gx, &gy);
    k = pursuit_curvature(gx, gy, x, y, theta, &forward, &lateral);
    v = p->speed;
    omega = v * k;
    state->v = v;
    state->omega = omega;
    out->v = v;
    out->omega = omega;
    out->active_segment = state->segment;
    out->reason = PURSUIT_REASON_NONE;
}

void rpp_step(const PursuitPath *path, const RppParams *p, PursuitState *state, double x, double y, double theta,
              double h, PursuitOutput *out) {
    double lookahead, gx, gy, k, forward, lateral, angle, v, omega, remaining;
    int j;
    if (state->goal_reached) {
        stopped(state, out);
        return;
    }
    lookahead = p->lookahead_dist;
    if (p->use_velocity_scaled_lookahead_dist) {
        lookahead = fabs(state->v) * p->lookahead_time;
        if (lookahead < p->min_lookahead_dist)
            lookahead = p->min_lookahead_dist;
        else if (lookahead > p->max_lookahead_dist)
            lookahead = p->max_lookahead_dist;
    }
    pursuit_closest_point(path, &state->segment, &state->along, x, y, PURSUIT_SEARCH_WINDOW * lookahead);
    if (goal_reached(path, state->segment, x, y, p->switch_radius)) {
        state->goal_reached = 1;
        stopped(state, out);
        return;
    }
    pursuit_goal_point(path, state->segment, state->along, x, y, lookahead, &gx, &gy);
    k = pursuit_curvature(gx, gy, x, y, theta, &forward, &lateral);
    angle = atan2(lateral, forward);
    out->active_segment = state->segment;
    if (p->use_rotate_to_heading && fabs(angle) > p->rotate_to_heading_min_angle) {
        double sign = angle > 0.0 ? 1.0 : -1.0;
        double step = p->max_angular_accel * h;
        double low = state->omega - step, high = state->omega + step;
        double stop;
        omega = sign * p->rotate_to_heading_angular_vel;
        if (omega < low)
            omega = low;
        else if (omega > high)
            omega = high;
        stop = sqrt(2.0 * p->max_angular_accel * fabs(angle));
        if (fabs(omega) > stop) omega = sign * stop;
        state->v = 0.0;
        state->omega = omega;
        out->v = 0.0;
        out->omega = omega;
        out->reason = PURSUIT_REASON_ROTATING;
        return;
    }
    v = p->speed;
    if (p->use_regulated_linear_velocity_scaling) {
        double radius = fabs(1.0 / k); /* inf for k = 0, as Python's */
        double min_radius = p->regulated_linear_scaling_min_radius;
        if (radius < min_radius) v = v * (1.0 - fabs(radius - min_radius) / min_radius);
    }
    if (v < p->regulated_linear_scaling_min_speed) v = p->regulated_linear_scaling_min_speed;
    remaining = path->lengths[state->segment] - state->along;
    for (j = state->segment + 1; j < path->n_segments; j++) remaining = remaining + path->lengths[j];
    if (remaining < p->approach_velocity_scaling_dist) {
        int last = path->n_segments;
        double dx = path->xs[last] - x, dy = path->ys[last] - y;
        double approach = v * (sqrt(dx * dx + dy * dy) / p->approach_velocity_scaling_dist);
        if (approach < p->min_approach_linear_velocity) approach = p->min_approach_linear_velocity;
        if (approach < v) v = approach;
    }
    if (v > p->speed) v = p->speed;
    omega = v * k;
    state->v = v;
    state->omega = omega;
    out->v = v;
    out->omega = omega;
    out->reason = PURSUIT_REASON_NONE;
}
