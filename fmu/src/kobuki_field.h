/* The MuJoCo Kobuki's field model, one control period at a time: the one implementation
 * that the harness's Python MuJoCo loop (through ctypes) and the Kobuki FMU both call.
 *
 * Per control period (kobuki_field_period): the acceleration limiter on (v, omega) (the
 * smoother, forms kobuki_core and turtlebot), the base's inverse kinematics (saturated:
 * kobuki_core's (speed, radius) command scaled at constant radius to the wheel and turn-rate
 * limits; unsaturated at mujoco-ideal), the command latency in whole physics steps (a
 * fixed-capacity queue), mj_step sub-steps, the divergence checks (a MuJoCo warning, a flip,
 * a pose not finite), the unwrapped heading, and at mujoco-field the odometry: the wheel
 * encoders (floor of the angle in ticks), the gyro (its rate-dependent scale error, a bias
 * drawn once, noise per sample, the heading in 0.01 deg steps), the pose estimate.
 *
 * The noise is numpy's, bit for bit: `np.random.default_rng(seed).normal(0, sigma)` is
 * SeedSequence(seed) -> PCG64 -> numpy's own random_normal (libnpyrandom), drawn in the
 * order the Python code drew it: the bias at reset, then one noise sample per period.
 *
 * The whole per-instance state is one flat struct without pointers (KobukiFieldState), so an
 * FMU saves and restores it with memcpy. No globals, no static mutable data, no mjcb_*
 * callbacks: MuJoCo's model and data are the caller's and are passed to every call.
 * Arithmetic in the Python reference's operation order: compile with -ffp-contract=off and
 * without fast-math (harness/fmu/build.py's C_FLAGS).
 */
#ifndef KOBUKI_FIELD_H
#define KOBUKI_FIELD_H

#include <stdint.h>

#include <mujoco/mujoco.h>

/* Bumped when KobukiFieldState's layout or meaning changes (a saved state of another
 * version is refused by kobuki_field_check_state). */
#define KOBUKI_FIELD_VERSION 1
/* The most physics steps of latency: the schema's largest plant.latency (10 s) over the
 * 1 ms step of mjcf/kobuki.xml. */
#define KOBUKI_FIELD_MAX_LATENCY_STEPS 10000
/* Commands in flight at most: one per period within the latency, plus the one given
 * (KOBUKI_FIELD_MAX_LATENCY_STEPS + 1; kobuki_field.c checks it). */
#define KOBUKI_FIELD_QUEUE_CAPACITY 10001
/* Room for kobuki_field_init's message, terminating NUL included. */
#define KOBUKI_FIELD_MESSAGE_SIZE 200
/* Settling time, s, at the first reset: the robot comes to rest on its wheels from the origin. */
#define KOBUKI_FIELD_SETTLE_TIME 0.5
/* The flip: the up axis more than 60 deg from the vertical. */
#define KOBUKI_FIELD_FLIP_TILT_DEG 60.0

/* Levels: the `fidelity` of the MuJoCo levels. */
typedef enum {
    KOBUKI_LEVEL_IDEAL = 0,   /* mujoco-ideal: unsaturated wheel speeds, true pose */
    KOBUKI_LEVEL_MUJOCO = 1,  /* mujoco: the base's saturation, true pose */
    KOBUKI_LEVEL_FIELD = 2    /* mujoco-field: saturation, latency, odometry and gyro */
} KobukiLevel;

/* Smoother forms (harness/plants/kobuki_model.py's Smoother.form). */
typedef enum {
    KOBUKI_SMOOTHER_NONE = 0,
    KOBUKI_SMOOTHER_KOBUKI_CORE = 1,
    KOBUKI_SMOOTHER_TURTLEBOT = 2
} KobukiSmootherForm;

/* Return codes. kobuki_field_init: OK or BAD_PARAMS/BAD_MODEL (with a message);
 * kobuki_field_reset: OK, NOT_SETTLED; kobuki_field_period: OK, NOT_RESET, or the
 * divergence (WARNING, FLIPPED, NOT_FINITE, BEYOND), after which the instance wants a reset. */
typedef enum {
    KOBUKI_FIELD_OK = 0,
    KOBUKI_FIELD_BAD_PARAMS = 1,   /* a parameter out of range: the message names it */
    KOBUKI_FIELD_BAD_MODEL = 2,    /* a joint or actuator missing, or the step not usable */
    KOBUKI_FIELD_NOT_SETTLED = 3,  /* the robot does not come to rest on its wheels */
    KOBUKI_FIELD_WARNING = 4,      /* MuJoCo raised a warning: data->warning[i].number */
    KOBUKI_FIELD_FLIPPED = 5,      /* tilt above KOBUKI_FIELD_FLIP_TILT_DEG */
    KOBUKI_FIELD_NOT_FINITE = 6,   /* x, y or the heading is NaN or infinite */
    KOBUKI_FIELD_BEYOND = 7,       /* |x + y + heading| >= 1e9 */
    KOBUKI_FIELD_NOT_RESET = 8     /* a period before kobuki_field_reset, or after a divergence */
} KobukiFieldStatus;

typedef struct {
    int level;                  /* a KobukiLevel */
    int smoother;               /* a KobukiSmootherForm */
    double accel, decel;        /* m/s^2, > 0 (smoother only) */
    double angular_accel, angular_decel;     /* rad/s^2, > 0 (smoother only) */
    double speed_limit, angular_speed_limit; /* turtlebot: the target clipped to +-these; 0 or inf: none */
    double control_period;      /* s: a whole number of model steps */
    double latency;             /* s, >= 0, a whole number of model steps; used at mujoco-field only */
    double gyro_scale_error;    /* the published scale error times this, in [-10, 10] */
    double gyro_bias;           /* rad/s, sigma of the bias drawn once per run, in [0, 1] */
    double gyro_noise;          /* rad/s, sigma of each sample's noise, in [0, 1] */
    uint64_t seed;              /* the noise seed: np.random.default_rng(seed) */
} KobukiFieldParams;

/* PCG64's state as numpy holds it: the 128-bit LCG state and increment, in 64-bit halves. */
typedef struct {
    uint64_t state_hi, state_lo;
    uint64_t inc_hi, inc_lo;
} KobukiPcg64;

/* A command in flight: the wheel speeds (rad/s) that act from physics step `due` on. */
typedef struct {
    long due;
    double left, right;
} KobukiFieldCommand;

typedef struct {
    int version;                /* KOBUKI_FIELD_VERSION */
    int size;                   /* sizeof(KobukiFieldState) */
    KobukiFieldParams params;
    /* the model, as kobuki_field_init found it */
    int nq, nv, nu;
    int base_qpos_adr, base_dof_adr;
    int wheel_qpos_adr[2];      /* left, right */
    int ctrl_left, ctrl_right;
    double timestep;            /* s */
    long nstep;                 /* physics steps per control period */
    long latency_steps;         /* 0 off mujoco-field */
    /* the rest pose, found at the first reset */
    int settled;
    double rest[7];             /* the base's qpos (x, y, z, quaternion) at rest from the origin */
    /* the run */
    int ready;                  /* 1 after a reset, 0 after a divergence */
    long steps;                 /* physics steps since the reset */
    double x0, y0, th0;         /* the initial pose */
    double x, y, heading;       /* the true pose after the last period; heading unwrapped */
    double last_v, last_omega;  /* the smoother's last output: 0 at rest */
    double left, right;         /* the wheel speeds (rad/s) of the last command given */
    /* mujoco-field's odometry */
    KobukiPcg64 rng;
    double gyro_bias_value;     /* rad/s, drawn at reset */
    double gyro_angle;          /* the gyro's integral since the start, rad, unquantised */
    long ticks[2];              /* the encoders' last counts, left and right */
    double x_est, y_est, theta_est;
    /* the latency queue: queue_count commands from queue[queue_head], a ring */
    int queue_head, queue_count;
    KobukiFieldCommand queue[KOBUKI_FIELD_QUEUE_CAPACITY];
} KobukiFieldState;

typedef struct {
    double time;                /* s: steps times the step */
    double x, y, theta;         /* the true pose, heading unwrapped (the FMU's x_true ...) */
    double v, omega;            /* the true forward speed (m/s) and yaw rate (rad/s) */
    double x_measured, y_measured, theta_measured;  /* what the controller reads */
    double left, right;         /* the wheel speeds (rad/s) this period's command asked for */
    int warning;                /* the first mjtWarning counted, -1: none */
    int warning_count;          /* its count */
} KobukiFieldOutput;

/* Check `params` against `model` and make `state` a fresh instance (not yet reset).
 * Returns KOBUKI_FIELD_OK, or BAD_PARAMS/BAD_MODEL with one line in `message` naming the
 * parameter (message may be NULL; message_size includes the NUL). */
int kobuki_field_init(KobukiFieldState *state, const KobukiFieldParams *params, const mjModel *model,
                      char *message, int message_size);

/* Settle the robot on its wheels (first call only: 0.5 s from mj_resetData at the origin),
 * then reset `data` with the base at (x0, y0) heading th0 at rest, the queue empty, the
 * smoother at rest, the gyro's bias drawn. OK or NOT_SETTLED. */
int kobuki_field_reset(KobukiFieldState *state, const mjModel *model, mjData *data, double x0, double y0,
                       double th0);

/* One control period with the command (v, omega); fills `out` (may be NULL). OK, NOT_RESET or
 * a divergence code (out->time, the pose read and out->warning say what). */
int kobuki_field_period(KobukiFieldState *state, const mjModel *model, mjData *data, double v, double omega,
                        KobukiFieldOutput *out);

/* `out` for the instance as it stands (after a reset or a period), without stepping. */
void kobuki_field_output(const KobukiFieldState *state, const mjModel *model, const mjData *data,
                         KobukiFieldOutput *out);

/* OK when `state` is a state of this version (and size) for `model`, BAD_MODEL otherwise:
 * what an FMU checks before it restores a saved state. */
int kobuki_field_check_state(const KobukiFieldState *state, const mjModel *model);

/* A static text for a status code. */
const char *kobuki_field_status_text(int status);

/* ---- the pure pieces (the same arithmetic as harness/plants/kobuki_model.py) ---- */

/* The command (*v, *omega) after the limiter of `params`, which sent (last_v, last_omega) h s ago. */
void kobuki_smooth(const KobukiFieldParams *params, double last_v, double last_omega, double *v, double *omega,
                   double h);
/* (left, right) wheel speeds, rad/s, that the Kobuki drives for (v, omega): kobuki_model.saturated_wheel_speeds. */
void kobuki_saturated_wheel_speeds(double v, double omega, double *left, double *right);
/* Differential-drive inverse kinematics without limits, rad/s. */
void kobuki_wheel_speeds(double v, double omega, double *left, double *right);
/* The gyro's relative scale error at the true rate `rate` (rad/s). */
double kobuki_gyro_scale_error(double rate);
/* The heading the base reports for the gyro's integrated angle: 0.01 deg steps, half to even. */
double kobuki_gyro_heading(double angle);
/* The encoder count of a wheel turned by `angle` rad: floor. */
long kobuki_encoder_ticks(double angle);

/* ---- numpy's random numbers ---- */

/* SeedSequence(entropy words).generate_state(n_out, uint32), pool size 4, no spawn key. */
void kobuki_seed_sequence(const uint32_t *entropy, int n_entropy, uint32_t *out, int n_out);
/* PCG64(SeedSequence(seed)): as np.random.default_rng(seed)'s bit generator. */
void kobuki_pcg64_seed(KobukiPcg64 *rng, uint64_t seed);
/* The next 64-bit output (PCG64.random_raw). */
uint64_t kobuki_pcg64_next(KobukiPcg64 *rng);
/* Generator.normal(loc, scale): numpy's random_normal on this generator. */
double kobuki_normal(KobukiPcg64 *rng, double loc, double scale);

#endif /* KOBUKI_FIELD_H */
