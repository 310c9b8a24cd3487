/* The kinematic level over many scenarios: the FMU's C core (tfl_core.c: law (20), the
 * supervisor, the exact unicycle step) in the run loop of harness/sim/runner.py:simulate.
 *
 * Per control step k of a scenario: the controller sees the true pose, the pose and the
 * command are recorded at row k, the goal ends the run, else (k < n_steps) the unicycle
 * advances one period. No law here: only the loop, so the batch engine and the FMU share
 * one source of the law, and the Python core agrees with it bit for bit (-ffp-contract=off).
 */
#include "tfl_core.h"

#define TFL_BATCH_PARAMS 10

/* Run n scenarios. Scenario i has n_wp[i] waypoints at wp_x/wp_y[i * TFL_MAX_WAYPOINTS + j],
 * params[TFL_BATCH_PARAMS i ..] = k1, k2, speed, switch_radius, omega_max (0: unsaturated),
 * corner (a TflCorner, as a double), rotate_above_deg, rotate_speed, rotate_accel,
 * rotate_until_deg; pose[3 i ..] =
 * x, y, theta at t = 0, its period and n_steps. Rows go to x..active[i * stride + k]
 * (stride >= n_steps[i] + 1); length[i] = rows written, goal_step[i] = the row where the
 * goal was reached or -1. status[i] = TFL_OK or the tfl_core error code of the scenario. */
void tfl_batch_run(int n, const int *n_wp, const double *wp_x, const double *wp_y,
                   const double *params, const double *pose, const double *period,
                   const long *n_steps, long stride,
                   double *x_out, double *y_out, double *theta_out, double *v_out,
                   double *omega_out, long *active_out, long *length, long *goal_step,
                   int *status) {
    for (int i = 0; i < n; i++) {
        TflPath path;
        TflParams p;
        TflSupervisor sup;
        const double *q = params + (long)TFL_BATCH_PARAMS * i;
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
        p.k1 = q[0];
        p.k2 = q[1];
        p.speed = q[2];
        p.switch_radius = q[3];
        p.omega_max = q[4];
        p.corner = (int)q[5];
        p.rotate_above_deg = q[6];
        p.rotate_speed = q[7];
        p.rotate_accel = q[8];
        p.rotate_until_deg = q[9];
        tfl_supervisor_reset(&sup);
        status[i] = tfl_params_check(&p);
        if (status[i] != TFL_OK)
            continue;
        for (k = 0; k <= n_steps[i]; k++) {
            tfl_control_step(&path, &p, &sup, x, y, theta, h, &out);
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
