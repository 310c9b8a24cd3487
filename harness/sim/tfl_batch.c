/* The kinematic level over many scenarios: the FMU's C core (tfl_core.c: law (20), the
 * supervisor, the exact unicycle step) in the run loop of harness/sim/runner.py:simulate.
 *
 * Per control step k of a scenario: the controller sees the true pose, the pose and the
 * command are recorded at row k, the goal ends the run, else (k < n_steps) the unicycle
 * advances one period. No law here: only the loop, so the batch engine and the FMU share
 * one source of the law, and the Python core agrees with it bit for bit (-ffp-contract=off).
 */
#include <math.h>

#include "tfl_core.h"

/* Run n scenarios. Scenario i has n_wp[i] waypoints at wp_x/wp_y[i * TFL_MAX_WAYPOINTS + j],
 * the law's parameters params[i]; pose[3 i ..] = x, y, theta at t = 0, its period and n_steps.
 * Rows go to x..active[i * stride + k] (stride >= n_steps[i] + 1); length[i] = rows written,
 * goal_step[i] = the row where the goal was reached or -1. status[i] = TFL_OK or the
 * tfl_core error code of the scenario. */
void tfl_batch_run(int n, const int *n_wp, const double *wp_x, const double *wp_y,
                   const TflParams *params, const double *pose, const double *period,
                   const long *n_steps, long stride,
                   double *x_out, double *y_out, double *theta_out, double *v_out,
                   double *omega_out, long *active_out, long *length, long *goal_step,
                   int *status) {
    for (int i = 0; i < n; i++) {
        TflPath path;
        const TflParams *p = params + i;
        TflSupervisor sup;
        TflOutput out;
        int bad;
        long row = (long)i * stride;
        double x = pose[3 * i], y = pose[3 * i + 1], theta = pose[3 * i + 2];
        double h = period[i];
        long k;

        length[i] = 0;
        goal_step[i] = -1;
        status[i] = tfl_path_build(&path, wp_x + (long)i * TFL_MAX_WAYPOINTS,
                                   wp_y + (long)i * TFL_MAX_WAYPOINTS, n_wp[i], &bad);
        if (status[i] != TFL_OK)
            continue;
        tfl_supervisor_reset(&sup);
        status[i] = tfl_params_check(p);
        if (status[i] != TFL_OK)
            continue;
        for (k = 0; k <= n_steps[i]; k++) {
            tfl_control_step(&path, p, &sup, x, y, theta, h, &out);
            x_out[row + k] = x;
            y_out[row + k] = y;
            theta_out[row + k] = theta;
            v_out[row + k] = out.v;
            omega_out[row + k] = out.omega;
            active_out[row + k] = out.active;
            if (out.goal_reached) {
                goal_step[i] = k;
                k++;
                break;
            }
            if (k < n_steps[i])
                tfl_unicycle_step(&x, &y, &theta, out.v, out.omega, h);
        }
        length[i] = k;
    }
}

/* The per-step reductions that harness/core/metrics.py:reduce_run computes of a run (its
 * RunSteps), in the same arithmetic, so the numbers are the same bits (the batch-equals-scalar
 * test holds them equal through the metrics). Its arrays, in and out; scenario i, its segment s
 * at index i * max_seg + s. */
typedef struct {
    /* in: rows [i * stride, i * stride + length[i]) of the C loop's x, y, theta, omega, active */
    long stride;
    const long *length;
    const double *x, *y, *theta, *omega;
    const long *active;
    /* the period, switch radius and advancing window (samples) of each scenario, its n_seg
     * segments' numbers at seg[(i * max_seg + s) * TFL_BATCH_SEG ..] = vx, vy, d, mx, my, n,
     * length, start x, start y, end x, end y (those of harness.core.geometry.Segment) */
    const double *period, *radius;
    const long *window;
    int max_seg;
    const int *n_seg;
    const double *seg;
    /* out, per segment: first (-1: never active), count, after (the first step a later segment
     * was active at, length if none), max |xi1|, the closest step to the end waypoint and its
     * distance (np.hypot) */
    long *first, *count, *after;
    double *max_dev;
    long *closest_step;
    double *closest;
    /* out, per scenario: eta[4 i ..] = max, first, last and `window` samples before the last
     * of the segment active at the last step; the largest distance to the path; the step
     * lengths (np.hypot of the differences) in step_len rows [i * stride, ... + length - 1)
     * for numpy to sum; the first step where eta on the active segment exceeds its
     * length + r - 1e-9 (-1: none; where the unreachable stop may fire); bounds[4 i ..] =
     * min/max of omega * h over steps [0, length - 1) and of x + y + theta over [1, length)
     * (the kinematic plant's refusal bounds); ok[i] = 0 where these cannot stand for numpy's:
     * active not non-decreasing or out of range, or a number not finite (the caller then
     * reduces that run in Python) */
    double *eta, *path_max, *step_len;
    long *first_past;
    double *bounds;
    int *ok;
    /* work: two rows (2 stride doubles) */
    double *scratch;
} TflBatchReduction;

#define TFL_BATCH_SEG 11
#define SQUARE_SLACK 1e-9
#define SQUARE_FLOOR 1e-200

/* (dx, dy) from the point of segment g nearest to (x, y): metrics.max_distance_to_polyline's
 * offsets, in its operation order (eta clipped to [0, length], as np.clip) */
static void offset_from_segment(const double *g, double x, double y, double *dx, double *dy) {
    double along = g[3] * x + g[4] * y + g[5];
    along = along < 0.0 ? 0.0 : along;
    along = along > g[6] ? g[6] : along;
    *dx = x - (g[7] + along * g[3]);
    *dy = y - (g[8] + along * g[4]);
}

/* Reduce the runs i = which[0 .. n_which) of *red. */
void tfl_batch_reduce(const TflBatchReduction *red, int n_which, const long *which) {
    const long stride = red->stride, *length = red->length, *window = red->window;
    const double *x = red->x, *y = red->y, *theta = red->theta, *omega = red->omega, *h = red->period;
    const double *r = red->radius, *seg = red->seg;
    const long *active = red->active;
    const int max_seg = red->max_seg, *n_seg = red->n_seg;
    long *first = red->first, *count = red->count, *after = red->after, *closest_step = red->closest_step;
    long *first_past = red->first_past;
    double *max_dev = red->max_dev, *closest = red->closest, *eta_out = red->eta, *path_max = red->path_max;
    double *step_len = red->step_len, *bounds = red->bounds, *scratch = red->scratch;
    int *ok = red->ok;

    for (int w = 0; w < n_which; w++) {
        long i = which[w];
        long row = i * stride, m = length[i], k;
        int ns = n_seg[i], s, last;
        const double *q = seg + (long)i * max_seg * TFL_BATCH_SEG;
        long *fst = first + i * max_seg, *cnt = count + i * max_seg, *aft = after + i * max_seg;
        double *dev = max_dev + i * max_seg, *gap = closest + i * max_seg;
        long *cst = closest_step + i * max_seg;
        const double *X = x + row, *Y = y + row, *TH = theta + row, *W = omega + row;
        const long *A = active + row;
        double *to_path = scratch, *to_end = scratch + stride; /* squared distances, per step */
        double *e = eta_out + 4 * i, *len = step_len + row;
        double top = -INFINITY, best = -INFINITY, threshold, low[TFL_MAX_WAYPOINTS];
        double tmin = INFINITY, tmax = -INFINITY, pmin = INFINITY, pmax = -INFINITY, hi = h[i];
        int finite = 1;

        ok[i] = 0;
        first_past[i] = -1;
        if (m < 1 || ns < 1 || ns > max_seg) continue;
        for (k = 0; k < m; k++) {
            if (A[k] < 0 || A[k] >= ns || (k > 0 && A[k] < A[k - 1])) break;
        }
        if (k < m) continue;
        last = (int)A[m - 1];
        for (s = 0; s < ns; s++) {
            fst[s] = -1;
            cnt[s] = 0;
            dev[s] = -INFINITY;
            low[s] = INFINITY;
        }
        e[0] = -INFINITY;
        /* one pass over the steps, a segment's steps at a time (active never decreases), in
         * locals: everything but the np.hypot of the candidates */
        for (long a = 0, b; a < m; a = b) {
            const double *g;
            double dmax = -INFINITY, lo = INFINITY, emax = -INFINITY, past;
            long fp = -1;
            s = (int)A[a];
            for (b = a + 1; b < m && A[b] == s; b++) {}
            g = q + s * TFL_BATCH_SEG;
            past = g[6] + r[i] - 1e-9;
            fst[s] = a;
            cnt[s] = b - a;
            for (k = a; k < b; k++) {
                double xk = X[k], yk = Y[k];
                double xi1 = fabs(g[0] * xk + g[1] * yk + g[2]);
                double dx = xk - g[9], dy = yk - g[10];
                double sq = dx * dx + dy * dy;
                double eta = g[3] * xk + g[4] * yk + g[5];
                double to = INFINITY;
                if (xi1 > dmax) dmax = xi1;
                to_end[k] = sq;
                if (sq < lo) lo = sq;
                if (fp < 0 && eta > past) fp = k;
                if (eta > emax) emax = eta;
                for (int t = 0; t < ns; t++) {
                    const double *u = q + t * TFL_BATCH_SEG;
                    double here;
                    offset_from_segment(u, xk, yk, &dx, &dy);
                    here = dx * dx;
                    here += dy * dy;
                    if (here < to || t == 0) to = here;
                }
                to_path[k] = to;
                if (to > top) top = to;
                if (!(xi1 == xi1) || !(sq == sq) || !(to == to) || !(eta == eta)) finite = 0;
            }
            dev[s] = dmax;
            low[s] = lo;
            if (fp >= 0 && first_past[i] < 0) first_past[i] = fp;
            if (s == last) e[0] = emax;
        }
        for (k = 0; k + 1 < m; k++) {
            double turn = W[k] * hi;
            len[k] = hypot(X[k + 1] - X[k], Y[k + 1] - Y[k]);
            if (turn < tmin) tmin = turn;
            if (turn > tmax) tmax = turn;
            if (!(turn == turn)) finite = 0;
        }
        for (k = 1; k < m; k++) {
            double p = X[k] + Y[k] + TH[k];
            if (p < pmin) pmin = p;
            if (p > pmax) pmax = p;
            if (!(p == p)) finite = 0;
        }
        if (!finite) continue;
        for (s = ns - 1; s >= 0; s--) /* the first step of any later segment (active never decreases) */
            aft[s] = s + 1 == ns ? m : (fst[s + 1] >= 0 ? fst[s + 1] : aft[s + 1]);
        /* the closest approach: np.hypot where the squared distance can be the smallest (metrics._closest) */
        for (s = 0; s < ns; s++) {
            const double *g = q + s * TFL_BATCH_SEG;
            long a = fst[s], b = fst[s] + cnt[s];
            if (a < 0) continue;
            threshold = (isfinite(low[s]) && low[s] > SQUARE_FLOOR) ? low[s] * (1.0 + SQUARE_SLACK) : INFINITY;
            gap[s] = INFINITY;
            cst[s] = a;
            for (k = a; k < b; k++) {
                if (to_end[k] <= threshold) {
                    double d = hypot(X[k] - g[9], Y[k] - g[10]);
                    if (d < gap[s]) {
                        gap[s] = d;
                        cst[s] = k;
                    }
                }
            }
            if (s == last) {
                long back = cnt[s] > window[i] ? b - window[i] : a;
                e[1] = g[3] * X[a] + g[4] * Y[a] + g[5];
                e[2] = g[3] * X[b - 1] + g[4] * Y[b - 1] + g[5];
                e[3] = g[3] * X[back] + g[4] * Y[back] + g[5];
            }
        }
        /* the largest distance to the polyline: np.hypot where the squared one can be the
         * largest (metrics.max_distance_to_polyline) */
        threshold = (isfinite(top) && top > SQUARE_FLOOR) ? top * (1.0 - SQUARE_SLACK) : -INFINITY;
        for (k = 0; k < m; k++) {
            double d = INFINITY;
            if (!(to_path[k] >= threshold)) continue;
            for (s = 0; s < ns; s++) {
                const double *g = q + s * TFL_BATCH_SEG;
                double dx, dy, here;
                offset_from_segment(g, X[k], Y[k], &dx, &dy);
                here = hypot(dx, dy);
                if (here < d || s == 0) d = here;
            }
            if (d > best) best = d;
        }
        path_max[i] = best;
        bounds[4 * i] = tmin;
        bounds[4 * i + 1] = tmax;
        bounds[4 * i + 2] = pmin;
        bounds[4 * i + 3] = pmax;
        ok[i] = isfinite(best);
    }
}
