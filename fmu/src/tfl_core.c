/* Pure C99 core of the TFL controller; see tfl_core.h. */
#include <math.h>
#include "tfl_core.h"

static int is_finite(double v) { return v - v == 0.0; } /* false for NaN and +-inf */

const char *tfl_error_string(int error) {
    switch (error) {
    case TFL_OK: return "ok";
    case TFL_TOO_FEW_WAYPOINTS: return "a path needs at least 2 waypoints";
    case TFL_TOO_MANY_WAYPOINTS: return "a path holds at most 64 waypoints";
    case TFL_NONFINITE_WAYPOINT: return "a waypoint coordinate is not a finite number";
    case TFL_DUPLICATE_WAYPOINT: return "consecutive waypoints coincide";
    case TFL_DEGENERATE_SEGMENT: return "a segment's length or direction is not finite";
    case TFL_BAD_K1: return "k1 must be a finite number > 0";
    case TFL_BAD_K2: return "k2 must be a finite number > 0";
    case TFL_BAD_SPEED: return "speed must be a finite number > 0";
    case TFL_BAD_SWITCH_RADIUS: return "switch_radius must be a finite number > 0";
    case TFL_BAD_OMEGA_MAX: return "omega_max must be a finite number >= 0 (0: unsaturated)";
    case TFL_BAD_CORNER: return "corner must be 0 (none), 1 (rotate) or 2 (arc)";
    case TFL_BAD_ROTATE_ABOVE: return "rotate_above_deg must be in (0, 180)";
    case TFL_BAD_ROTATE_SPEED: return "rotate_speed must be a finite number > 0";
    case TFL_BAD_ROTATE_ACCEL: return "rotate_accel must be a finite number > 0";
    case TFL_BAD_ROTATE_UNTIL: return "rotate_until_deg must be in (0, 90) and at most rotate_above_deg";
    default: return "unknown error";
    }
}

int tfl_path_build(TflPath *path, const double *xs, const double *ys, int n, int *bad_index) {
    int i;
    *bad_index = -1;
    path->n_segments = 0;
    if (n < 2) return TFL_TOO_FEW_WAYPOINTS;
    if (n > TFL_MAX_WAYPOINTS) return TFL_TOO_MANY_WAYPOINTS;
    for (i = 0; i < n; i++) {
        if (!is_finite(xs[i]) || !is_finite(ys[i])) {
            *bad_index = i;
            return TFL_NONFINITE_WAYPOINT;
        }
    }
    for (i = 0; i < n - 1; i++) {
        TflSegment *s = &path->seg[i];
        double x0 = xs[i], y0 = ys[i], x1 = xs[i + 1], y1 = ys[i + 1];
        double length = hypot(x1 - x0, y1 - y0);
        if (length == 0.0) {
            *bad_index = i + 1;
            return TFL_DUPLICATE_WAYPOINT;
        }
        s->ex = x1;
        s->ey = y1;
        s->length = length;
        s->mx = (x1 - x0) / length;
        s->my = (y1 - y0) / length;
        s->vx = -s->my;
        s->vy = s->mx;
        s->d = -(s->vx * x0 + s->vy * y0);
        s->n = -(s->mx * x0 + s->my * y0);
        if (!is_finite(length) || !is_finite(s->mx) || !is_finite(s->my) || !is_finite(s->d) || !is_finite(s->n)) {
            *bad_index = i + 1;
            return TFL_DEGENERATE_SEGMENT;
        }
    }
    path->n_segments = n - 1;
    return TFL_OK;
}

static int positive_finite(double v) { return is_finite(v) && v > 0.0; }

int tfl_params_check(const TflParams *p) {
    if (!positive_finite(p->k1)) return TFL_BAD_K1;
    if (!positive_finite(p->k2)) return TFL_BAD_K2;
    if (!positive_finite(p->speed)) return TFL_BAD_SPEED;
    if (!positive_finite(p->switch_radius)) return TFL_BAD_SWITCH_RADIUS;
    if (!(is_finite(p->omega_max) && p->omega_max >= 0.0)) return TFL_BAD_OMEGA_MAX;
    if (p->corner < 0 || p->corner >= TFL_CORNER_COUNT) return TFL_BAD_CORNER;
    if (!(p->rotate_above_deg > 0.0 && p->rotate_above_deg < 180.0)) return TFL_BAD_ROTATE_ABOVE;
    if (!positive_finite(p->rotate_speed)) return TFL_BAD_ROTATE_SPEED;
    if (!positive_finite(p->rotate_accel)) return TFL_BAD_ROTATE_ACCEL;
    if (!(p->rotate_until_deg > 0.0 && p->rotate_until_deg < 90.0 && p->rotate_until_deg <= p->rotate_above_deg))
        return TFL_BAD_ROTATE_UNTIL;
    return TFL_OK;
}

double tfl_omega(const TflSegment *seg, double x, double y, double theta,
                 double k1, double k2, double omega_max) {
    double c = cos(theta);
    double s = sin(theta);
    double xi1 = seg->vx * x + seg->vy * y + seg->d;
    double xi2 = seg->vx * c + seg->vy * s;
    double den = seg->vy * c - seg->vx * s; /* V^T R_{pi/2} tau */
    double omega;
    if (-TFL_DENOMINATOR_FLOOR < den && den < TFL_DENOMINATOR_FLOOR)
        den = TFL_DENOMINATOR_FLOOR; /* the U+ side, as harness/core/controller.py: forward at the singularity */
    omega = -(k1 * xi1 + k2 * xi2) / den;
    if (omega_max > 0.0) {
        if (omega > omega_max) return omega_max;
        if (omega < -omega_max) return -omega_max;
    }
    return omega;
}

void tfl_supervise(const TflPath *path, int *active, int *goal_reached,
                   double x, double y, double switch_radius) {
    double r2 = switch_radius * switch_radius;
    int last = path->n_segments - 1;
    int a = *active;
    *goal_reached = 0;
    for (;;) {
        double dx = x - path->seg[a].ex;
        double dy = y - path->seg[a].ey;
        /* the same comparison as Python's supervise(), NaN included */
        if (dx * dx + dy * dy > r2) break;
        if (a == last) {
            *goal_reached = 1;
            break;
        }
        a++;
    }
    *active = a;
}

void tfl_supervisor_reset(TflSupervisor *sup) {
    sup->active = 0;
    sup->goal_reached = 0;
    sup->checked = -1;
    sup->turning = 0;
    sup->omega = 0.0;
}

/* wrap_angle of harness/core/geometry.py: the angle in (-pi, pi]. */
static double wrap_angle(double angle) {
    double wrapped = remainder(angle, 2.0 * TFL_PI);
    return wrapped == -TFL_PI ? TFL_PI : wrapped;
}

/* The corner strategies' step after the supervisor, in corner_control_step's operation order
 * (harness/core/controller.py, whose docstring says why each step is there). */
static void corner_step(const TflSegment *seg, const TflParams *p, TflSupervisor *sup,
                        double x, double y, double theta, double h, TflOutput *out) {
    double c = cos(theta), s = sin(theta);
    double sin_e = seg->vx * c + seg->vy * s;
    double cos_e = seg->vy * c - seg->vx * s;
    double e = atan2(sin_e, cos_e);
    double q = -(p->k1 * out->xi1) / p->k2;
    double limit = TFL_PI / 2.0 - p->rotate_until_deg * TFL_DEG;
    double rest = (-1.0 < q && q < 1.0) ? asin(q) : (q >= 1.0 ? TFL_PI / 2.0 : -TFL_PI / 2.0);
    double error, size, above, a, ah, stop, want, omega, v;
    if (rest > limit)
        rest = limit;
    else if (rest < -limit)
        rest = -limit;
    error = wrap_angle(rest - e);
    size = fabs(error);
    above = p->rotate_above_deg * TFL_DEG;
    if (sup->active != sup->checked) {
        sup->checked = sup->active;
        if (size > above) sup->turning = 1;
    } else if (!sup->turning && cos_e <= -TFL_DENOMINATOR_FLOOR && (p->k1 * out->xi1 + p->k2 * sin_e) * sin_e > 0.0 &&
               size > above) {
        sup->turning = 1;
    }
    if (sup->turning && size < p->rotate_until_deg * TFL_DEG) sup->turning = 0;
    if (!sup->turning) {
        out->omega = tfl_omega(seg, x, y, theta, p->k1, p->k2, p->omega_max);
        out->v = p->speed;
        sup->omega = out->omega;
        return;
    }
    a = p->rotate_accel;
    ah = a * h;
    stop = -ah + sqrt(ah * ah + 2.0 * a * size);
    want = p->rotate_speed;
    if (p->omega_max > 0.0 && p->omega_max < want) want = p->omega_max;
    if (stop < want) want = stop;
    if (error < 0.0) want = -want;
    omega = want;
    if (omega > sup->omega + ah)
        omega = sup->omega + ah;
    else if (omega < sup->omega - ah)
        omega = sup->omega - ah;
    if (error >= 0.0) {
        if (omega > stop) omega = stop;
    } else if (omega < -stop) {
        omega = -stop;
    }
    if (p->corner == TFL_CORNER_ROTATE) {
        v = 0.0;
    } else {
        v = fabs(omega) * (0.5 * p->switch_radius);
        if (v > p->speed) v = p->speed;
    }
    out->v = v;
    out->omega = omega;
    sup->omega = omega;
}

void tfl_control_step(const TflPath *path, const TflParams *params, TflSupervisor *sup,
                      double x, double y, double theta, double h, TflOutput *out) {
    const TflSegment *seg;
    if (!sup->goal_reached)
        tfl_supervise(path, &sup->active, &sup->goal_reached, x, y, params->switch_radius);
    seg = &path->seg[sup->active];
    out->xi1 = seg->vx * x + seg->vy * y + seg->d;
    out->active = sup->active;
    out->goal_reached = sup->goal_reached;
    if (sup->goal_reached) {
        out->v = 0.0;
        out->omega = 0.0;
        sup->turning = 0;
        sup->omega = 0.0;
        return;
    }
    if (params->corner != TFL_CORNER_NONE) {
        corner_step(seg, params, sup, x, y, theta, h, out);
        return;
    }
    out->omega = tfl_omega(seg, x, y, theta, params->k1, params->k2, params->omega_max);
    out->v = params->speed;
}

void tfl_unicycle_step(double *x, double *y, double *theta, double v, double omega, double h) {
    double half = 0.5 * omega * h;
    double chord, mid;
    if (-1e-4 < half && half < 1e-4)
        chord = v * h * (1.0 - half * half / 6.0);
    else
        chord = v * h * sin(half) / half;
    mid = *theta + half;
    *x = *x + chord * cos(mid);
    *y = *y + chord * sin(mid);
    *theta = *theta + omega * h;
}
