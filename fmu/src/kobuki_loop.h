/* The run loop of harness/sim/runner.py:simulate for the built-in TFL controller on the MuJoCo
 * levels, in C: per control step the supervised law (tfl_core.c) on the pose the controller
 * sees, the row recorded, then one control period of the field model (kobuki_field.c).
 *
 * The same steps in the same order as the Python loop, so the same bits: row k holds the true
 * pose, the command and the active segment (and the pose seen, at mujoco-field); the goal ends
 * the run at its row; otherwise, for k < n_steps, the plant advances one period. The stop
 * predicate stays Python's (harness.core.metrics.unreachable_stop): the loop returns at every
 * row that passes its first test (eta beyond the active segment's length + switch radius, or
 * NaN), the caller asks the predicate there and calls again to go on. What a Python loop step
 * costs beyond the physics (about 3 us: the controller, the recording, the foreign call) is
 * what this saves, a few per cent of a MuJoCo run.
 *
 * `typedef struct { ... } Name;` declares what Python mirrors (harness/plants/kobuki_loop.py).
 */
#ifndef KOBUKI_LOOP_H
#define KOBUKI_LOOP_H

#include "kobuki_field.h"
#include "tfl_core.h"

/* Why kobuki_tfl_loop returned. */
typedef enum {
    KOBUKI_LOOP_END = 0,       /* every row recorded (the last one at n_steps), no goal */
    KOBUKI_LOOP_GOAL = 1,      /* the goal was reached at row k - 1 (the run's last) */
    KOBUKI_LOOP_CANDIDATE = 2, /* row k - 1 passes the stop's first test: ask the predicate there */
    KOBUKI_LOOP_PLANT = 3,     /* the field model's period after row k - 1 failed: `status` */
    KOBUKI_LOOP_BAD = 4,       /* an argument out of range (a caller's error) */
    KOBUKI_LOOP_PAUSE = 5      /* row k is `until`: nothing after it is run yet (call again) */
} KobukiLoopEvent;

typedef struct {
    /* in: the rows 0 .. size - 1 (size = n_steps + 1), the controller's period h, whether the
     * controller sees the field model's estimate (mujoco-field) rather than the true pose, the
     * stop's first test per segment (4 numbers each: mx, my, n, length + switch radius; n_beyond
     * 0: no stop), the row arrays (size each) */
    long size;
    double h;
    int estimates;
    int n_beyond;
    const double *beyond;
    double *x, *y, *theta, *v, *omega;
    long *active;
    double *seen_x, *seen_y, *seen_theta;
    /* in: the row to pause at (its caller's chance to see a signal: Ctrl-C waits for a foreign
     * call to return); in/out: the next row; 1 when the row before it is recorded and asked
     * about but the plant has not advanced after it yet; the true pose at the next row and the
     * pose seen there */
    long until;
    long k;
    int advance;
    double px, py, pth;
    double mx, my, mth;
    /* out: a KobukiLoopEvent; the field model's status (KOBUKI_LOOP_PLANT) */
    int event;
    int status;
} KobukiTflLoop;

/* Run rows loop->k .. size - 1 of the closed loop (see the header's comment), from the
 * supervisor's state `sup`; `out` gets the field model's output of every period. Returns
 * loop->event. */
int kobuki_tfl_loop(KobukiTflLoop *loop, const TflPath *path, const TflParams *params, TflSupervisor *sup,
                    KobukiFieldState *state, const mjModel *model, mjData *data, KobukiFieldOutput *out);

#endif /* KOBUKI_LOOP_H */
