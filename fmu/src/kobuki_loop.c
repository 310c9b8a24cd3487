/* The closed loop of the built-in TFL controller on the MuJoCo levels: see kobuki_loop.h. */
#include "kobuki_loop.h"


/* Row k passes the stop's first test: not (eta <= far) on its active segment, NaN included,
 * in metrics.unreachable_stop's operation order ((x mx + y my) + n). */
static int stop_candidate(const KobukiTflLoop *loop, int active, double x, double y) {
    if (loop->n_beyond <= 0) return 0;
    const double *b = loop->beyond + 4 * active;
    double eta = x * b[0];
    eta += y * b[1];
    eta += b[2];
    return !(eta <= b[3]);
}

/* One period of the plant after the recorded row: the new true and seen poses. */
static int advance(KobukiTflLoop *loop, KobukiFieldState *state, const mjModel *model, mjData *data,
                   KobukiFieldOutput *out, double v, double omega) {
    int status = kobuki_field_period(state, model, data, v, omega, out);
    if (status != KOBUKI_FIELD_OK) {
        loop->status = status;
        loop->event = KOBUKI_LOOP_PLANT;
        return 0;
    }
    loop->px = out->x;
    loop->py = out->y;
    loop->pth = out->theta;
    if (loop->estimates) {
        loop->mx = out->x_measured;
        loop->my = out->y_measured;
        loop->mth = out->theta_measured;
    } else {
        loop->mx = out->x;
        loop->my = out->y;
        loop->mth = out->theta;
    }
    return 1;
}

int kobuki_tfl_loop(KobukiTflLoop *loop, const TflPath *path, const TflParams *params,
                    TflSupervisor *sup, KobukiFieldState *state, const mjModel *model, mjData *data,
                    KobukiFieldOutput *out) {
    long size = loop->size, n_steps = loop->size - 1;
    if (size < 1 || loop->k < 0 || loop->k > size || loop->n_beyond > path->n_segments ||
        (loop->n_beyond > 0 && !loop->beyond)) {
        loop->event = KOBUKI_LOOP_BAD;
        return loop->event;
    }
    loop->status = KOBUKI_FIELD_OK;
    if (loop->advance) {
        long last = loop->k - 1;
        loop->advance = 0;
        if (last < n_steps && !advance(loop, state, model, data, out, loop->v[last], loop->omega[last]))
            return loop->event;
    }
    TflOutput command;
    for (long k = loop->k; k < size; k++) {
        if (k >= loop->until) {
            loop->event = KOBUKI_LOOP_PAUSE;
            return loop->event;
        }
        double mx = loop->mx, my = loop->my, mth = loop->mth;
        tfl_control_step(path, params, sup, mx, my, mth, loop->h, &command);
        loop->x[k] = loop->px;
        loop->y[k] = loop->py;
        loop->theta[k] = loop->pth;
        loop->v[k] = command.v;
        loop->omega[k] = command.omega;
        loop->active[k] = command.active;
        if (loop->estimates) {
            loop->seen_x[k] = mx;
            loop->seen_y[k] = my;
            loop->seen_theta[k] = mth;
        }
        loop->k = k + 1;
        if (command.goal_reached) {
            loop->event = KOBUKI_LOOP_GOAL;
            return loop->event;
        }
        if (stop_candidate(loop, command.active, mx, my)) {
            loop->advance = 1;
            loop->event = KOBUKI_LOOP_CANDIDATE;
            return loop->event;
        }
        if (k < n_steps && !advance(loop, state, model, data, out, command.v, command.omega)) return loop->event;
    }
    loop->event = KOBUKI_LOOP_END;
    return loop->event;
}
