/* The kinematic level over many scenarios: the FMU's C core (tfl_core.c: law (20), the
 * supervisor, the exact unicycle step) in the run loop of harness/sim/runner.py:simulate, the
 * per-step reductions of harness/core/metrics.py:reduce_run, and a pool of threads that runs
 * chunks of scenarios while the caller judges others (harness/sim/batch.py).
 *
 * Per control step k of a scenario: the controller sees the true pose, the pose and the
 * command are recorded at row k, the goal ends the run, else (k < n_steps) the unicycle
 * advances one period. No law here: only the loop, so the batch engine and the FMU share
 * one source of the law, and the Python core agrees with it bit for bit (-ffp-contract=off).
 *
 * `typedef struct { ... } Name;` declares what Python mirrors (harness/sim/batch.py, checked
 * by tests/test_core_structs.py); `struct name` what stays here.
 */
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "tfl_core.h"
/* The core in this translation unit, its functions hidden (-fvisibility=hidden): the compiler
 * inlines them into the loop (measured, with -O3: 18 % fewer instructions a step than calls
 * through the shared library's PLT), and the library exports only the engine's functions. */
#include "tfl_core.c"

#define TFL_BATCH_API __attribute__((visibility("default")))

/* A chunk of scenarios to run. Scenario i has n_wp[i] waypoints at wp_x/wp_y[i *
 * TFL_MAX_WAYPOINTS + j], the law's parameters params[i], pose[3 i ..] = x, y, theta at
 * t = 0, the period (the step h) period[i] and n_steps[i] steps after the first. Its rows go
 * to x..active[i * stride + k] (stride >= n_steps[i] + 1); length[i] = rows written,
 * goal_step[i] = the row where the goal was reached or -1, status[i] = TFL_OK or the tfl_core
 * error code of the scenario. */
typedef struct {
    int n;
    const int *n_wp;
    const double *wp_x, *wp_y;
    const TflParams *params;
    const double *pose, *period;
    const long *n_steps;
    long stride;
    double *x, *y, *theta, *v, *omega;
    long *active, *length, *goal_step;
    int *status;
} TflBatchRun;

/* The reductions of the runs: what reduce_run computes of a run (its RunSteps), in the same
 * arithmetic, so the numbers are the same bits (tests/test_campaign_batch.py holds them equal).
 * Scenario i, its segment s at index i * max_seg + s. */
typedef struct {
    /* in: rows [i * stride, i * stride + length[i]) of the C loop's x, y, theta, omega, active */
    long stride;
    const long *length;
    const double *x, *y, *theta, *omega;
    const long *active;
    /* the period, switch radius and advancing window (samples) of each scenario; its path:
     * n_seg[i] segments through the waypoints wp_x/wp_y[i * TFL_MAX_WAYPOINTS + j], of
     * lengths seg_length[i * max_seg + s] (geometry.build_segments': from them the rest of a
     * segment's numbers is its arithmetic) */
    const double *period, *radius;
    const long *window;
    int max_seg;
    const int *n_seg;
    const double *wp_x, *wp_y, *seg_length;
    /* out, per segment: first (-1: never active), count, after (the first step a later segment
     * was active at, length if none), max |xi1|, the closest step to the end waypoint and its
     * distance (np.hypot) */
    long *first, *count, *after;
    double *max_dev;
    long *closest_step;
    double *closest;
    /* out, per scenario: eta[4 i ..] = max, first, last and `window` samples before the last
     * of the segment active at the last step; the largest distance to the path; the distance
     * travelled (numpy's sum of the np.hypot of the steps); the first step where eta on the
     * active segment exceeds its length + r - 1e-9 (-1: none; where the unreachable stop may
     * fire); bounds[4 i ..] = min/max of omega * h over steps [0, length - 1) and of
     * x + y + theta over [1, length) (the kinematic plant's refusal bounds); ok[i] = 0 where
     * these cannot stand for numpy's: active not non-decreasing or out of range, or a number
     * NaN (the caller then reduces that run in Python) */
    double *eta, *path_max, *distance;
    long *first_past;
    double *bounds;
    int *ok;
} TflBatchReduction;

/* The runs of a chunk that start alike share their steps up to the first switch: before it the
 * loop reads nothing but the start pose, the period, the parameters and the first segment
 * (and that there is a second), so those steps are the same bits in every such run (a corner
 * map's scenarios differ after the corner). A run that switched leaves its start (the key),
 * where its rows are, the step of the switch and the supervisor before it; a later run with
 * the same key copies those rows and goes on from there. */
#define PREFIX_KEY 18
#define PREFIXES 16

struct prefix {
    double key[PREFIX_KEY];
    long row, at;
    TflSupervisor sup;
};

struct prefixes {
    int n;
    struct prefix item[PREFIXES];
};

static void prefix_key(const TflBatchRun *run, int i, double *key) {
    const TflParams *p = run->params + i;
    const double *wx = run->wp_x + (long)i * TFL_MAX_WAYPOINTS, *wy = run->wp_y + (long)i * TFL_MAX_WAYPOINTS;
    double values[PREFIX_KEY] = {run->pose[3 * i], run->pose[3 * i + 1], run->pose[3 * i + 2], run->period[i],
                                 wx[0], wy[0], wx[1], wy[1], p->k1, p->k2, p->speed, p->switch_radius, p->omega_max,
                                 (double)p->corner, p->rotate_above_deg, p->rotate_speed, p->rotate_accel,
                                 p->rotate_until_deg};
    memcpy(key, values, sizeof values);
}

static const struct prefix *find_prefix(const struct prefixes *shared, const double *key) {
    for (int j = 0; j < shared->n; j++) {
        if (memcmp(shared->item[j].key, key, sizeof shared->item[j].key) == 0)
            return &shared->item[j];
    }
    return NULL;
}

/* Run scenario i of *run (`shared`: the starts its chunk's runs left so far, or NULL). */
static void run_one(const TflBatchRun *run, int i, struct prefixes *shared) {
    TflPath path;
    const TflParams *p = run->params + i;
    TflSupervisor sup, before;
    TflOutput out;
    int bad, first = 1; /* before the first switch */
    long row = (long)i * run->stride, n = run->n_steps[i], k = 0;
    double x = run->pose[3 * i], y = run->pose[3 * i + 1], theta = run->pose[3 * i + 2];
    double h = run->period[i], key[PREFIX_KEY];
    double *xo = run->x + row, *yo = run->y + row, *tho = run->theta + row, *vo = run->v + row;
    double *wo = run->omega + row;
    long *ao = run->active + row;
    const struct prefix *start = NULL;

    run->length[i] = 0;
    run->goal_step[i] = -1;
    run->status[i] = tfl_path_build(&path, run->wp_x + (long)i * TFL_MAX_WAYPOINTS,
                                    run->wp_y + (long)i * TFL_MAX_WAYPOINTS, run->n_wp[i], &bad);
    if (run->status[i] != TFL_OK)
        return;
    tfl_supervisor_reset(&sup);
    run->status[i] = tfl_params_check(p);
    if (run->status[i] != TFL_OK)
        return;
    if (shared && path.n_segments > 1) {
        prefix_key(run, i, key);
        start = find_prefix(shared, key);
    }
    if (start) {
        long shared_rows = start->at < n + 1 ? start->at : n + 1, from = start->row;
        memcpy(xo, run->x + from, shared_rows * sizeof *xo);
        memcpy(yo, run->y + from, shared_rows * sizeof *yo);
        memcpy(tho, run->theta + from, shared_rows * sizeof *tho);
        memcpy(vo, run->v + from, shared_rows * sizeof *vo);
        memcpy(wo, run->omega + from, shared_rows * sizeof *wo);
        memcpy(ao, run->active + from, shared_rows * sizeof *ao);
        if (shared_rows == n + 1) { /* this run ends before that switch */
            run->length[i] = n + 1;
            return;
        }
        k = start->at;
        x = run->x[from + k];
        y = run->y[from + k];
        theta = run->theta[from + k];
        sup = start->sup;
        first = 0;
    }
    for (; k <= n; k++) {
        if (first)
            before = sup;
        tfl_control_step(&path, p, &sup, x, y, theta, h, &out);
        xo[k] = x;
        yo[k] = y;
        tho[k] = theta;
        vo[k] = out.v;
        wo[k] = out.omega;
        ao[k] = out.active;
        if (first && out.active > 0) { /* the first switch: the steps before it are this start's */
            first = 0;
            if (shared && path.n_segments > 1 && shared->n < PREFIXES) {
                struct prefix *left = &shared->item[shared->n++];
                memcpy(left->key, key, sizeof key);
                left->row = row;
                left->at = k;
                left->sup = before;
            }
        }
        if (out.goal_reached) {
            run->goal_step[i] = k;
            k++;
            break;
        }
        if (k < n)
            tfl_unicycle_step(&x, &y, &theta, out.v, out.omega, h);
    }
    run->length[i] = k;
}

/* Run every scenario of *run. */
TFL_BATCH_API void tfl_batch_run(const TflBatchRun *run) {
    struct prefixes shared = {0};
    for (int i = 0; i < run->n; i++)
        run_one(run, i, &shared);
}

#define SQUARE_SLACK 1e-9
#define SQUARE_FLOOR 1e-200

/* A segment's numbers, those of harness.core.geometry.Segment. */
struct segment {
    double vx, vy, d, mx, my, n, length, sx, sy, ex, ey;
};

/* The offset of (x, y) from the point of segment g nearest to it, and its square (dx dx + dy dy):
 * metrics.max_distance_to_polyline's, in its operation order (eta clipped to [0, length]). */
static inline double offset_from_segment(const struct segment *g, double x, double y, double *dx, double *dy) {
    double along = g->mx * x + g->my * y + g->n, here;
    along = along < 0.0 ? 0.0 : along;
    along = along > g->length ? g->length : along;
    *dx = x - (g->sx + along * g->mx);
    *dy = y - (g->sy + along * g->my);
    here = *dx * *dx;
    here += *dy * *dy;
    return here;
}

/* numpy's sum of n doubles (np.add.reduce of a contiguous array: pairwise, 8 accumulators in
 * blocks of up to 128), so that the distance is the bits of reduce_run's. */
static double pairwise_sum(const double *a, long n) {
    if (n < 8) {
        double res = 0.0;
        for (long i = 0; i < n; i++)
            res += a[i];
        return res;
    }
    if (n <= 128) {
        double r[8], res;
        long i;
        for (int j = 0; j < 8; j++)
            r[j] = a[j];
        for (i = 8; i < n - (n % 8); i += 8)
            for (int j = 0; j < 8; j++)
                r[j] += a[i + j];
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++)
            res += a[i];
        return res;
    }
    long half = n / 2;
    half -= half % 8;
    return pairwise_sum(a, half) + pairwise_sum(a + half, n - half);
}

/* numpy's sum, as np.sum returns it (the reduction starts from 0.0); exported for the tests. */
TFL_BATCH_API double tfl_batch_sum(const double *a, long n) { return 0.0 + pairwise_sum(a, n); }

/* Steps per block of the largest distance to the path's search (reduce_one). */
#define BLOCK 64

/* Reduce run i of *red; `work` holds work_rows(stride) doubles. */
static void reduce_one(const TflBatchReduction *red, long i, double *work) {
    const long stride = red->stride, row = i * stride, m = red->length[i], window = red->window[i];
    const int ns = red->n_seg[i], max_seg = red->max_seg;
    const double *X = red->x + row, *Y = red->y + row, *TH = red->theta + row, *W = red->omega + row;
    const double *wx = red->wp_x + i * TFL_MAX_WAYPOINTS, *wy = red->wp_y + i * TFL_MAX_WAYPOINTS;
    const double r = red->radius[i], h = red->period[i];
    const long *A = red->active + row;
    long *fst = red->first + i * max_seg, *cnt = red->count + i * max_seg, *aft = red->after + i * max_seg;
    long *cst = red->closest_step + i * max_seg;
    double *dev = red->max_dev + i * max_seg, *gap = red->closest + i * max_seg, *e = red->eta + 4 * i;
    double *to_path = work, *to_end = work + stride, *step_len = work + 2 * stride; /* per step */
    double *bound = work + 3 * stride, *searched = bound + stride / BLOCK + 1;  /* per block */
    long blocks = (m + BLOCK - 1) / BLOCK;
    double top = -INFINITY, best = -INFINITY, threshold, low[TFL_MAX_WAYPOINTS - 1];
    double tmin = INFINITY, tmax = -INFINITY, pmin = INFINITY, pmax = -INFINITY;
    int finite = 1;
    struct segment g[TFL_MAX_WAYPOINTS - 1];
    long k, first_past = -1;
    int s, last;

    red->ok[i] = 0;
    red->first_past[i] = -1;
    if (m < 1 || ns < 1 || ns > max_seg || ns > TFL_MAX_WAYPOINTS - 1)
        return;
    last = (int)A[m - 1];
    for (s = 0; s < ns; s++) { /* geometry.build_segments' arithmetic, from its length */
        struct segment *q = &g[s];
        double x0 = wx[s], y0 = wy[s], x1 = wx[s + 1], y1 = wy[s + 1];
        q->length = red->seg_length[i * max_seg + s];
        q->mx = (x1 - x0) / q->length;
        q->my = (y1 - y0) / q->length;
        q->vx = -q->my;
        q->vy = q->mx;
        q->d = -(q->vx * x0 + q->vy * y0);
        q->n = -(q->mx * x0 + q->my * y0);
        q->sx = x0;
        q->sy = y0;
        q->ex = x1;
        q->ey = y1;
        fst[s] = -1;
        cnt[s] = 0;
        dev[s] = -INFINITY;
        low[s] = INFINITY;
    }
    for (long j = 0; j < blocks; j++) {
        bound[j] = -INFINITY;
        searched[j] = 0.0;
    }
    e[0] = -INFINITY;
    /* one pass over the steps, a segment's steps at a time: all but the np.hypot of the candidates */
    for (long a = 0, b; a < m; a = b) {
        const struct segment *q;
        double dmax = -INFINITY, lo = INFINITY, emax = -INFINITY, past;
        long fp = -1;
        s = (int)A[a];
        if (s < 0 || s >= ns || (a > 0 && s < A[a - 1]))
            return; /* not a supervisor's: out of range, or decreasing */
        for (b = a + 1; b < m && A[b] == s; b++) {}
        q = &g[s];
        past = q->length + r - 1e-9;
        fst[s] = a;
        cnt[s] = b - a;
        for (k = a; k < b; k++) {
            double xk = X[k], yk = Y[k], dx, dy;
            double xi1 = fabs(q->vx * xk + q->vy * yk + q->d);
            double ex = xk - q->ex, ey = yk - q->ey;
            double sq = ex * ex + ey * ey;
            double eta = q->mx * xk + q->my * yk + q->n;
            /* to the active segment: not less than to the path (the nearest of all of them) */
            double to = offset_from_segment(q, xk, yk, &dx, &dy);
            dmax = xi1 > dmax ? xi1 : dmax;
            lo = sq < lo ? sq : lo;
            emax = eta > emax ? eta : emax;
            bound[k / BLOCK] = to > bound[k / BLOCK] ? to : bound[k / BLOCK];
            if (fp < 0 && eta > past)
                fp = k;
            to_end[k] = sq;
            to_path[k] = to;
            if (xi1 != xi1 || sq != sq || to != to || eta != eta)
                finite = 0;
        }
        dev[s] = dmax;
        low[s] = lo;
        if (fp >= 0 && first_past < 0)
            first_past = fp;
        if (s == last)
            e[0] = emax;
    }
    red->first_past[i] = first_past;
    /* the steps: their lengths, the turns omega * h before them and the poses after them */
    for (k = 0; k + 1 < m; k++) {
        double turn = W[k] * h, pose = X[k + 1] + Y[k + 1] + TH[k + 1];
        step_len[k] = hypot(X[k + 1] - X[k], Y[k + 1] - Y[k]);
        tmin = turn < tmin ? turn : tmin;
        tmax = turn > tmax ? turn : tmax;
        pmin = pose < pmin ? pose : pmin;
        pmax = pose > pmax ? pose : pmax;
        if (turn != turn || pose != pose)
            finite = 0;
    }
    if (!finite)
        return;
    for (s = ns - 1; s >= 0; s--) /* the first step of any later segment (active never decreases) */
        aft[s] = s + 1 == ns ? m : (fst[s + 1] >= 0 ? fst[s + 1] : aft[s + 1]);
    /* the closest approach: np.hypot where the squared distance can be the smallest (metrics._closest) */
    for (s = 0; s < ns; s++) {
        const struct segment *q = &g[s];
        long a = fst[s], b = fst[s] + cnt[s];
        if (a < 0)
            continue;
        threshold = (isfinite(low[s]) && low[s] > SQUARE_FLOOR) ? low[s] * (1.0 + SQUARE_SLACK) : INFINITY;
        gap[s] = INFINITY;
        cst[s] = a;
        for (k = a; k < b; k++) {
            if (to_end[k] <= threshold) {
                double d = hypot(X[k] - q->ex, Y[k] - q->ey);
                if (d < gap[s]) {
                    gap[s] = d;
                    cst[s] = k;
                }
            }
        }
        if (s == last) {
            long back = cnt[s] > window ? b - window : a;
            e[1] = q->mx * X[a] + q->my * Y[a] + q->n;
            e[2] = q->mx * X[b - 1] + q->my * Y[b - 1] + q->n;
            e[3] = q->mx * X[back] + q->my * Y[back] + q->n;
        }
    }
    /* the largest distance to the polyline (metrics.max_distance_to_polyline): the squared
     * distance to it (the smallest to each segment) at the steps of the blocks where it can be
     * the largest, the block of the largest bound first (a block whose bound, the distance to
     * the active segment, is below the largest so far by the slack, holds neither the largest
     * nor any step within the slack of it), then np.hypot where the squared one can be the largest */
    for (;;) {
        long next = -1;
        for (long j = 0; j < blocks; j++) {
            if (!searched[j] && (next < 0 || bound[j] > bound[next]))
                next = j;
        }
        if (next < 0 || (isfinite(top) && top > SQUARE_FLOOR && bound[next] < top * (1.0 - SQUARE_SLACK)))
            break; /* the rest is below: none left, or all of them (else every block is searched) */
        searched[next] = 1.0;
        for (k = next * BLOCK; k < m && k < (next + 1) * BLOCK; k++) {
            double dx, dy, to = offset_from_segment(&g[0], X[k], Y[k], &dx, &dy);
            for (int t = 1; t < ns; t++) {
                double here = offset_from_segment(&g[t], X[k], Y[k], &dx, &dy);
                to = here < to ? here : to;
            }
            to_path[k] = to;
            top = to > top ? to : top;
        }
    }
    threshold = (isfinite(top) && top > SQUARE_FLOOR) ? top * (1.0 - SQUARE_SLACK) : -INFINITY;
    for (k = 0; k < m; k++) {
        double d = INFINITY;
        if (!searched[k / BLOCK]) {
            k += BLOCK - 1 - k % BLOCK; /* on to the next block */
            continue;
        }
        if (!(to_path[k] >= threshold))
            continue;
        for (s = 0; s < ns; s++) {
            double dx, dy, here;
            offset_from_segment(&g[s], X[k], Y[k], &dx, &dy);
            here = hypot(dx, dy);
            if (here < d || s == 0)
                d = here;
        }
        if (d > best)
            best = d;
    }
    red->path_max[i] = best;
    red->distance[i] = tfl_batch_sum(step_len, m - 1);
    red->bounds[4 * i] = tmin;
    red->bounds[4 * i + 1] = tmax;
    red->bounds[4 * i + 2] = pmin;
    red->bounds[4 * i + 3] = pmax;
    red->ok[i] = isfinite(best);
}

static double *work_rows(long stride) {
    size_t rows = (size_t)(stride > 0 ? stride : 1);
    return malloc((3 * rows + 2 * (rows / BLOCK + 1)) * sizeof(double));
}

/* Reduce the runs i = which[0 .. n_which) of *red. 0, or -1 when out of memory. */
TFL_BATCH_API int tfl_batch_reduce(const TflBatchReduction *red, int n_which, const long *which) {
    double *work = work_rows(red->stride);
    if (!work)
        return -1;
    for (int w = 0; w < n_which; w++)
        reduce_one(red, which[w], work);
    free(work);
    return 0;
}

/* Run and reduce every scenario of *run (the scenarios of *red, its length run->length), one
 * after the other: a run's rows are still in the cache when they are reduced. 0, or -1 when
 * out of memory. */
TFL_BATCH_API int tfl_batch_chunk(const TflBatchRun *run, const TflBatchReduction *red) {
    double *work = work_rows(run->stride);
    struct prefixes shared = {0};
    if (!work)
        return -1;
    for (int i = 0; i < run->n; i++) {
        run_one(run, i, &shared);
        if (run->status[i] == TFL_OK)
            reduce_one(red, i, work);
    }
    free(work);
    return 0;
}

/* A pool of threads running chunks (tfl_batch_chunk) in the order submitted, without the
 * caller: Python's threads would each need the GIL back between chunks, and wait for it while
 * the caller judges. The caller may run chunks too (tfl_batch_pool_help) while it has nothing
 * to judge: with one thread fewer in the pool than cores, no thread takes a core from the
 * judging. Tickets count the chunks submitted from 0; at most TFL_POOL_SLOTS may be submitted
 * and not waited for. */
#define TFL_POOL_SLOTS 256
#define TFL_POOL_THREADS 128

struct tfl_batch_pool {
    pthread_mutex_t lock;
    pthread_cond_t queued, finished;
    pthread_t thread[TFL_POOL_THREADS];
    int threads, stopping;
    long submitted, started, waited;
    const TflBatchRun *run[TFL_POOL_SLOTS];
    const TflBatchReduction *red[TFL_POOL_SLOTS];
    long done[TFL_POOL_SLOTS]; /* the last ticket finished in each slot (-1: none) */
    int result[TFL_POOL_SLOTS];
};

/* Run the next chunk not started on this thread, the lock held before and after: 1, or 0 when
 * none waits. */
static int run_next(struct tfl_batch_pool *pool) {
    const TflBatchRun *run;
    const TflBatchReduction *red;
    long ticket;
    int slot, result;
    if (pool->started == pool->submitted)
        return 0;
    ticket = pool->started++;
    slot = (int)(ticket % TFL_POOL_SLOTS);
    run = pool->run[slot];
    red = pool->red[slot];
    pthread_mutex_unlock(&pool->lock);
    result = tfl_batch_chunk(run, red);
    pthread_mutex_lock(&pool->lock);
    pool->result[slot] = result;
    pool->done[slot] = ticket;
    pthread_cond_broadcast(&pool->finished);
    return 1;
}

static void *pool_worker(void *arg) {
    struct tfl_batch_pool *pool = arg;
    pthread_mutex_lock(&pool->lock);
    for (;;) {
        while (!pool->stopping && pool->started == pool->submitted)
            pthread_cond_wait(&pool->queued, &pool->lock);
        if (pool->stopping)
            break;
        run_next(pool);
    }
    pthread_mutex_unlock(&pool->lock);
    return NULL;
}

/* Stop the pool: the chunks under way finish, those not started never do; frees it. */
TFL_BATCH_API void tfl_batch_pool_stop(struct tfl_batch_pool *pool) {
    pthread_mutex_lock(&pool->lock);
    pool->stopping = 1;
    pthread_cond_broadcast(&pool->queued);
    pthread_mutex_unlock(&pool->lock);
    for (int t = 0; t < pool->threads; t++)
        pthread_join(pool->thread[t], NULL);
    pthread_cond_destroy(&pool->finished);
    pthread_cond_destroy(&pool->queued);
    pthread_mutex_destroy(&pool->lock);
    free(pool);
}

/* A pool of `threads` threads (1 .. TFL_POOL_THREADS), or NULL. */
TFL_BATCH_API struct tfl_batch_pool *tfl_batch_pool_start(int threads) {
    struct tfl_batch_pool *pool;
    if (threads < 1 || threads > TFL_POOL_THREADS || !(pool = calloc(1, sizeof *pool)))
        return NULL;
    for (int s = 0; s < TFL_POOL_SLOTS; s++)
        pool->done[s] = -1;
    pthread_mutex_init(&pool->lock, NULL);
    pthread_cond_init(&pool->queued, NULL);
    pthread_cond_init(&pool->finished, NULL);
    for (; pool->threads < threads; pool->threads++) {
        if (pthread_create(&pool->thread[pool->threads], NULL, pool_worker, pool) != 0) {
            tfl_batch_pool_stop(pool);
            return NULL;
        }
    }
    return pool;
}

/* Queue a chunk; its ticket, or -1 when TFL_POOL_SLOTS are waiting already. The structs and
 * their arrays must live until the ticket is waited for (or the pool stopped). */
TFL_BATCH_API long tfl_batch_pool_submit(struct tfl_batch_pool *pool, const TflBatchRun *run, const TflBatchReduction *red) {
    long ticket = -1;
    pthread_mutex_lock(&pool->lock);
    if (pool->submitted - pool->waited < TFL_POOL_SLOTS) {
        ticket = pool->submitted++;
        pool->run[ticket % TFL_POOL_SLOTS] = run;
        pool->red[ticket % TFL_POOL_SLOTS] = red;
        pthread_cond_signal(&pool->queued);
    }
    pthread_mutex_unlock(&pool->lock);
    return ticket;
}

/* Run the next chunk not started on the caller's thread: 1, or 0 when none waits. */
TFL_BATCH_API int tfl_batch_pool_help(struct tfl_batch_pool *pool) {
    int ran;
    pthread_mutex_lock(&pool->lock);
    ran = run_next(pool);
    pthread_mutex_unlock(&pool->lock);
    return ran;
}

/* 1 when chunk `ticket` is finished, else 0. */
TFL_BATCH_API int tfl_batch_pool_done(struct tfl_batch_pool *pool, long ticket) {
    int done;
    pthread_mutex_lock(&pool->lock);
    done = pool->done[ticket % TFL_POOL_SLOTS] >= ticket;
    pthread_mutex_unlock(&pool->lock);
    return done;
}

/* Wait for chunk `ticket` (tickets in the order submitted): tfl_batch_chunk's result. */
TFL_BATCH_API int tfl_batch_pool_wait(struct tfl_batch_pool *pool, long ticket) {
    int slot = (int)(ticket % TFL_POOL_SLOTS), result;
    pthread_mutex_lock(&pool->lock);
    while (pool->done[slot] < ticket)
        pthread_cond_wait(&pool->finished, &pool->lock);
    result = pool->result[slot];
    if (ticket + 1 > pool->waited)
        pool->waited = ticket + 1;
    pthread_mutex_unlock(&pool->lock);
    return result;
}
