/* The MuJoCo Kobuki's field model (see kobuki_field.h): the smoother, the base's
 * kinematics, the latency queue, the physics sub-steps, the divergence checks and
 * mujoco-field's odometry and gyro, in the operation order of the Python reference
 * (harness/plants/kobuki_model.py), with numpy's SeedSequence and PCG64 for the noise.
 */
#include "kobuki_field.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "numpy/random/bitgen.h"

#if KOBUKI_FIELD_QUEUE_CAPACITY < KOBUKI_FIELD_MAX_LATENCY_STEPS + 1
#error "the latency queue must hold a command per step of the largest latency, and one more"
#endif

/* numpy's own normal variate (libnpyrandom.a, numpy/random/distributions.h, which this file
 * does not include because it needs Python.h). */
extern double random_normal(bitgen_t *bitgen_state, double loc, double scale);

#define KF_PI 3.141592653589793
#define KF_TAU 6.283185307179586
/* math.radians(x) is x * (pi / 180.0). */
#define KF_DEG (KF_PI / 180.0)
#define KF_WHEEL_RADIUS 0.035
#define KF_WHEEL_SEPARATION 0.230
#define KF_MAX_SPEED 0.70
#define KF_MAX_OMEGA KF_PI
#define KF_HALF_BIAS (KF_WHEEL_SEPARATION / 2.0)
#define KF_HALF_BIAS_MM (1000.0 * KF_WHEEL_SEPARATION / 2.0)
#define KF_SHRT_MAX 32767.0
#define KF_SHRT_MIN -32768.0
/* 52 ticks per motor revolution, a 6545/132 gearbox. */
#define KF_TICKS_PER_WHEEL_REV (52.0 * 6545.0 / 132.0)
#define KF_TICK_TO_RAD (2.0 * KF_PI / KF_TICKS_PER_WHEEL_REV)
#define KF_GYRO_HEADING_STEP (0.01 * KF_DEG)
/* The schema's bounds (harness/cases/levels.py, harness/plants/mujoco.py). */
#define KF_MAX_LATENCY 10.0
#define KF_MAX_SMOOTHER_LIMIT 1000.0
#define KF_MAX_SMOOTHER_SPEED 100.0
#define KF_MAX_GYRO_SIGMA 1.0
#define KF_MAX_GYRO_SCALE_ERROR 10.0

/* The model file's names (kobuki_model.py's BASE_JOINT, WHEEL_JOINTS, WHEEL_MOTORS). */
static const char *const BASE_JOINT = "base_free";
static const char *const WHEEL_JOINTS[2] = {"wheel_left_joint", "wheel_right_joint"};
static const char *const WHEEL_MOTORS[2] = {"wheel_left_motor", "wheel_right_motor"};

/* kobuki_model.GYRO_ERROR_PER_REV: (rate deg/s, heading error deg per revolution). */
#define KF_GYRO_POINTS 60
static const double GYRO_ERROR_PER_REV[KF_GYRO_POINTS][2] = {
    {-150, -0.24}, {-145, -0.09}, {-140, -0.02}, {-135, 0.02}, {-130, 0.13}, {-125, 0.21},
    {-120, 0.19},  {-115, 0.18},  {-110, 0.14},  {-105, 0.22}, {-100, 0.02}, {-95, -0.04},
    {-90, 0.01},   {-85, 0.21},   {-80, 0.38},   {-75, 0.47},  {-70, 0.61},  {-65, 0.66},
    {-60, 0.82},   {-55, 0.92},   {-50, 1.00},   {-45, 0.89},  {-40, 0.91},  {-35, 1.05},
    {-30, 1.47},   {-25, 1.65},   {-20, 1.79},   {-15, 1.59},  {-10, 0.98},  {-5, -0.95},
    {5, -1.47},    {10, -1.32},   {15, -1.72},   {20, -2.29},  {25, -1.99},  {30, -1.96},
    {35, -1.87},   {40, -1.66},   {45, -1.29},   {50, -1.13},  {55, -0.99},  {60, -0.82},
    {65, -0.65},   {70, -0.60},   {75, -0.56},   {80, -0.34},  {85, -0.21},  {90, -0.02},
    {95, -0.01},   {100, 0.02},   {105, 0.05},   {110, 0.02},  {115, 0.03},  {120, 0.02},
    {125, 0.05},   {130, 0.08},   {135, 0.04},   {140, 0.11},  {145, 0.03},  {150, 0.07},
};

/* ------------------------------------------------------------------ numpy's random numbers */

#define SS_POOL_SIZE 4
#define SS_INIT_A 0x43b0d7e5u
#define SS_MULT_A 0x931e8875u
#define SS_INIT_B 0x8b51f9ddu
#define SS_MULT_B 0x58f38dedu
#define SS_MIX_MULT_L 0xca01f9ddu
#define SS_MIX_MULT_R 0x4973f715u
#define SS_XSHIFT 16

static uint32_t ss_hashmix(uint32_t value, uint32_t *hash_const) {
    value ^= *hash_const;
    *hash_const *= SS_MULT_A;
    value *= *hash_const;
    value ^= value >> SS_XSHIFT;
    return value;
}

static uint32_t ss_mix(uint32_t x, uint32_t y) {
    uint32_t result = SS_MIX_MULT_L * x - SS_MIX_MULT_R * y;
    result ^= result >> SS_XSHIFT;
    return result;
}

void kobuki_seed_sequence(const uint32_t *entropy, int n_entropy, uint32_t *out, int n_out) {
    uint32_t pool[SS_POOL_SIZE];
    uint32_t hash_const = SS_INIT_A;
    for (int i = 0; i < SS_POOL_SIZE; i++) {
        pool[i] = ss_hashmix(i < n_entropy ? entropy[i] : 0u, &hash_const);
    }
    for (int i_src = 0; i_src < SS_POOL_SIZE; i_src++) {
        for (int i_dst = 0; i_dst < SS_POOL_SIZE; i_dst++) {
            if (i_src != i_dst) {
                pool[i_dst] = ss_mix(pool[i_dst], ss_hashmix(pool[i_src], &hash_const));
            }
        }
    }
    for (int i_src = SS_POOL_SIZE; i_src < n_entropy; i_src++) {
        for (int i_dst = 0; i_dst < SS_POOL_SIZE; i_dst++) {
            pool[i_dst] = ss_mix(pool[i_dst], ss_hashmix(entropy[i_src], &hash_const));
        }
    }
    hash_const = SS_INIT_B;
    for (int i_dst = 0; i_dst < n_out; i_dst++) {
        uint32_t data_val = pool[i_dst % SS_POOL_SIZE];
        data_val ^= hash_const;
        hash_const *= SS_MULT_B;
        data_val *= hash_const;
        data_val ^= data_val >> SS_XSHIFT;
        out[i_dst] = data_val;
    }
}

typedef unsigned __int128 kf_u128;

#define PCG_MULT_HI 0x2360ED051FC65DA4ULL
#define PCG_MULT_LO 0x4385DF649FCCF645ULL

static kf_u128 pcg_join(uint64_t hi, uint64_t lo) { return ((kf_u128)hi << 64) | lo; }

static void pcg_store(KobukiPcg64 *rng, kf_u128 state) {
    rng->state_hi = (uint64_t)(state >> 64);
    rng->state_lo = (uint64_t)state;
}

static void pcg_step(KobukiPcg64 *rng) {
    kf_u128 state = pcg_join(rng->state_hi, rng->state_lo);
    state = state * pcg_join(PCG_MULT_HI, PCG_MULT_LO) + pcg_join(rng->inc_hi, rng->inc_lo);
    pcg_store(rng, state);
}

void kobuki_pcg64_seed(KobukiPcg64 *rng, uint64_t seed) {
    /* SeedSequence(seed): the integer as 32-bit words, least significant first (one word for 0). */
    uint32_t entropy[2] = {(uint32_t)seed, (uint32_t)(seed >> 32)};
    uint32_t words[8];
    kobuki_seed_sequence(entropy, seed >> 32 ? 2 : 1, words, 8);
    /* generate_state(4, uint64), little-endian: seed = (s0 << 64) | s1, inc = (s2 << 64) | s3. */
    uint64_t s[4];
    for (int i = 0; i < 4; i++) {
        s[i] = (uint64_t)words[2 * i] | ((uint64_t)words[2 * i + 1] << 32);
    }
    kf_u128 initstate = pcg_join(s[0], s[1]);
    kf_u128 inc = (pcg_join(s[2], s[3]) << 1) | 1u;
    rng->inc_hi = (uint64_t)(inc >> 64);
    rng->inc_lo = (uint64_t)inc;
    rng->state_hi = rng->state_lo = 0;
    pcg_step(rng);
    pcg_store(rng, pcg_join(rng->state_hi, rng->state_lo) + initstate);
    pcg_step(rng);
}

uint64_t kobuki_pcg64_next(KobukiPcg64 *rng) {
    pcg_step(rng);
    kf_u128 state = pcg_join(rng->state_hi, rng->state_lo);
    uint64_t value = (uint64_t)(state >> 64) ^ (uint64_t)state;
    unsigned rot = (unsigned)(state >> 122);
    return (value >> rot) | (value << ((-rot) & 63u));
}

static uint64_t bitgen_next_uint64(void *st) { return kobuki_pcg64_next((KobukiPcg64 *)st); }

static uint32_t bitgen_next_uint32(void *st) {
    /* Not used by random_normal; numpy buffers the high half, which this generator never needs. */
    return (uint32_t)(kobuki_pcg64_next((KobukiPcg64 *)st) & 0xffffffffu);
}

static double bitgen_next_double(void *st) {
    return (double)(kobuki_pcg64_next((KobukiPcg64 *)st) >> 11) * (1.0 / 9007199254740992.0);
}

double kobuki_normal(KobukiPcg64 *rng, double loc, double scale) {
    bitgen_t bitgen = {rng, bitgen_next_uint64, bitgen_next_uint32, bitgen_next_double, bitgen_next_uint64};
    return random_normal(&bitgen, loc, scale);
}

/* ------------------------------------------------------------------ the base's arithmetic */

void kobuki_wheel_speeds(double v, double omega, double *left, double *right) {
    double half = KF_HALF_BIAS * omega;
    *left = (v - half) / KF_WHEEL_RADIUS;
    *right = (v + half) / KF_WHEEL_RADIUS;
}

/* DiffDrive::bound: clamped to a short, truncated toward zero (NaN stays NaN: the servo's
 * command then makes MuJoCo warn, as at mujoco-ideal). */
static double bound_short(double value) {
    if (value > KF_SHRT_MAX) return KF_SHRT_MAX;
    if (value < KF_SHRT_MIN) return KF_SHRT_MIN;
    return trunc(value);
}

void kobuki_saturated_wheel_speeds(double v, double omega, double *left, double *right) {
    double vl, vr;
    if (-0.0001 < omega && omega < 0.0001) {
        double speed = bound_short(1000.0 * v);
        vl = vr = speed * 0.001;
    } else {
        double radius = v * 1000.0 / omega;
        if ((-0.0001 < v && v < 0.0001) || (-1.0 <= radius && radius <= 1.0)) {
            double speed = bound_short(KF_HALF_BIAS_MM * omega) * 0.001;
            vl = -speed;
            vr = speed;
        } else {
            double r_mm = bound_short(radius);
            double speed = radius > 0.0 ? bound_short((radius + KF_HALF_BIAS_MM) * omega)
                                        : bound_short((radius - KF_HALF_BIAS_MM) * omega);
            double r = r_mm * 0.001;
            double w = r > 0.0 ? speed * 0.001 / (r + KF_HALF_BIAS) : speed * 0.001 / (r - KF_HALF_BIAS);
            vl = w * (r - KF_HALF_BIAS);
            vr = w * (r + KF_HALF_BIAS);
        }
    }
    double fastest = vl > -vl ? vl : -vl;
    if (vr > fastest || -vr > fastest) fastest = vr > -vr ? vr : -vr;
    double scale = fastest > KF_MAX_SPEED ? KF_MAX_SPEED / fastest : 1.0;
    double w = (vr - vl) * scale / KF_WHEEL_SEPARATION;
    if (w > KF_MAX_OMEGA || w < -KF_MAX_OMEGA) scale *= KF_MAX_OMEGA / (w > 0.0 ? w : -w);
    scale /= KF_WHEEL_RADIUS;
    *left = vl * scale;
    *right = vr * scale;
}

long kobuki_encoder_ticks(double angle) {
    double ticks = floor(angle / KF_TICK_TO_RAD);
    return isfinite(ticks) && fabs(ticks) < 9e18 ? (long)ticks : 0;  /* a NaN wheel diverges elsewhere */
}

/* Python's min(max(value, -limit), limit). */
static double clip(double value, double limit) {
    if (-limit > value) value = -limit;
    if (limit < value) value = limit;
    return value;
}

void kobuki_smooth(const KobukiFieldParams *s, double last_v, double last_omega, double *v, double *omega,
                   double h) {
    if (s->smoother == KOBUKI_SMOOTHER_KOBUKI_CORE) {
        double linear = (*v - last_v) / h;
        if (linear > s->accel) {
            *v = last_v + s->accel * h;
        } else if (linear < -s->decel) {
            *v = last_v - s->decel * h;
        }
        double angular = (*omega - last_omega) / h;
        if (angular > s->angular_accel) {
            *omega = last_omega + s->angular_accel * h;
        } else if (angular < -s->angular_decel) {
            *omega = last_omega - s->angular_decel * h;
        }
        return;
    }
    if (s->smoother != KOBUKI_SMOOTHER_TURTLEBOT) return;
    double speed_limit = s->speed_limit > 0.0 ? s->speed_limit : INFINITY;
    double angular_limit = s->angular_speed_limit > 0.0 ? s->angular_speed_limit : INFINITY;
    double tv = clip(*v, speed_limit);
    double tw = clip(*omega, angular_limit);
    double dv = tv - last_v;
    double dw = tw - last_omega;
    double max_dv = (dv * tv > 0.0 ? s->accel : s->decel) * h;
    double max_dw = (dw * tw > 0.0 ? s->angular_accel : s->angular_decel) * h;
    double scale = 1.0;
    if (fabs(dv) > max_dv) scale = max_dv / fabs(dv);
    if (fabs(dw) > max_dw) {
        double other = max_dw / fabs(dw);
        if (other < scale) scale = other;
    }
    if (scale == 1.0) {
        *v = tv;
        *omega = tw;
        return;
    }
    *v = last_v + dv * scale;
    *omega = last_omega + dw * scale;
}

/* ------------------------------------------------------------------ the gyro */

static double gyro_rate(int i) { return GYRO_ERROR_PER_REV[i][0] * KF_DEG; }

static double gyro_error(int i) {
    return GYRO_ERROR_PER_REV[i][1] / copysign(360.0, GYRO_ERROR_PER_REV[i][0]);
}

double kobuki_gyro_scale_error(double rate) {
    /* bisect_right: the first point above `rate` (all of them for NaN, as Python's). */
    int lo = 0, hi = KF_GYRO_POINTS;
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (rate < gyro_rate(mid)) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    if (lo == 0) return gyro_error(0);
    if (lo == KF_GYRO_POINTS) return gyro_error(KF_GYRO_POINTS - 1);
    double r0 = gyro_rate(lo - 1), r1 = gyro_rate(lo);
    double e0 = gyro_error(lo - 1), e1 = gyro_error(lo);
    return e0 + (e1 - e0) * (rate - r0) / (r1 - r0);
}

double kobuki_gyro_heading(double angle) {
    /* Python's round(): half to even, which rint is in the default rounding mode. */
    return rint(angle / KF_GYRO_HEADING_STEP) * KF_GYRO_HEADING_STEP;
}

/* ------------------------------------------------------------------ the instance */

const char *kobuki_field_status_text(int status) {
    switch (status) {
        case KOBUKI_FIELD_OK: return "ok";
        case KOBUKI_FIELD_BAD_PARAMS: return "a parameter is out of range";
        case KOBUKI_FIELD_BAD_MODEL: return "the model is not the Kobuki this state was made for";
        case KOBUKI_FIELD_NOT_SETTLED: return "the robot does not come to rest on its wheels";
        case KOBUKI_FIELD_WARNING: return "MuJoCo warning";
        case KOBUKI_FIELD_FLIPPED: return "the robot has flipped over";
        case KOBUKI_FIELD_NOT_FINITE: return "the pose is not finite";
        case KOBUKI_FIELD_BEYOND: return "the pose is beyond +-1e9";
        case KOBUKI_FIELD_NOT_RESET: return "the instance is not reset";
        default: return "unknown status";
    }
}

static int fail(char *message, int size, int code, const char *text, const char *name, double value) {
    if (message && size > 0) {
        /* the shortest of 15 and 17 digits that reads back as the value, as a person wrote it */
        char number[32];
        snprintf(number, sizeof number, "%.15g", value);
        if (strtod(number, NULL) != value) snprintf(number, sizeof number, "%.17g", value);
        snprintf(message, (size_t)size, "%s %s, got %s", name, text, number);
    }
    return code;
}

/* `duration` in whole steps of `timestep` (levels.steps_in's test); -1 when it is not. */
static long whole_steps(double duration, double timestep) {
    double n = rint(duration / timestep);
    if (!(n >= 1.0) || n > 1e12) return -1;
    double scale = duration > timestep ? duration : timestep;
    if (fabs(n * timestep - duration) > 1e-9 * scale) return -1;
    return (long)n;
}

static int in_range(double value, double low, double high) { return isfinite(value) && value >= low && value <= high; }

int kobuki_field_init(KobukiFieldState *state, const KobukiFieldParams *params, const mjModel *model, char *message,
                      int message_size) {
    const KobukiFieldParams *p = params;
    if (message && message_size > 0) message[0] = '\0';
    memset(state, 0, sizeof *state);
    if (p->level < KOBUKI_LEVEL_IDEAL || p->level > KOBUKI_LEVEL_FIELD) {
        return fail(message, message_size, KOBUKI_FIELD_BAD_PARAMS, "must be 0 (mujoco-ideal), 1 (mujoco) or 2 (mujoco-field)",
                    "level", p->level);
    }
    if (p->smoother < KOBUKI_SMOOTHER_NONE || p->smoother > KOBUKI_SMOOTHER_TURTLEBOT) {
        return fail(message, message_size, KOBUKI_FIELD_BAD_PARAMS, "must be 0 (none), 1 (kobuki_core) or 2 (turtlebot)",
                    "smoother", p->smoother);
    }
    if (p->smoother != KOBUKI_SMOOTHER_NONE) {
        const double limits[4] = {p->accel, p->decel, p->angular_accel, p->angular_decel};
        const char *names[4] = {"accel", "decel", "angular_accel", "angular_decel"};
        for (int i = 0; i < 4; i++) {
            if (!(in_range(limits[i], 0.0, KF_MAX_SMOOTHER_LIMIT) && limits[i] > 0.0)) {
                return fail(message, message_size, KOBUKI_FIELD_BAD_PARAMS, "must be a number > 0 and <= 1000", names[i],
                            limits[i]);
            }
        }
        const double speeds[2] = {p->speed_limit, p->angular_speed_limit};
        const char *speed_names[2] = {"speed_limit", "angular_speed_limit"};
        for (int i = 0; i < 2; i++) {
            if (!(speeds[i] == INFINITY || in_range(speeds[i], 0.0, KF_MAX_SMOOTHER_SPEED))) {
                return fail(message, message_size, KOBUKI_FIELD_BAD_PARAMS, "must be 0 (none) or a number > 0 and <= 100",
                            speed_names[i], speeds[i]);
            }
        }
    }
    if (!in_range(p->latency, 0.0, KF_MAX_LATENCY)) {
        return fail(message, message_size, KOBUKI_FIELD_BAD_PARAMS, "must be a number >= 0 and <= 10 (s)", "latency",
                    p->latency);
    }
    if (!in_range(p->gyro_scale_error, -KF_MAX_GYRO_SCALE_ERROR, KF_MAX_GYRO_SCALE_ERROR)) {
        return fail(message, message_size, KOBUKI_FIELD_BAD_PARAMS, "must be a number >= -10 and <= 10",
                    "gyro_scale_error", p->gyro_scale_error);
    }
    if (!in_range(p->gyro_bias, 0.0, KF_MAX_GYRO_SIGMA)) {
        return fail(message, message_size, KOBUKI_FIELD_BAD_PARAMS, "must be a number >= 0 and <= 1 (rad/s)", "gyro_bias",
                    p->gyro_bias);
    }
    if (!in_range(p->gyro_noise, 0.0, KF_MAX_GYRO_SIGMA)) {
        return fail(message, message_size, KOBUKI_FIELD_BAD_PARAMS, "must be a number >= 0 and <= 1 (rad/s)", "gyro_noise",
                    p->gyro_noise);
    }
    double timestep = model->opt.timestep;
    if (!(timestep > 0.0 && isfinite(timestep))) {
        return fail(message, message_size, KOBUKI_FIELD_BAD_MODEL, "must be a number > 0 (s)", "the model's timestep",
                    timestep);
    }
    long nstep = isfinite(p->control_period) ? whole_steps(p->control_period, timestep) : -1;
    if (nstep < 1) {
        return fail(message, message_size, KOBUKI_FIELD_BAD_PARAMS, "must be a whole multiple of the physics time step (s)",
                    "control_period", p->control_period);
    }
    long latency_steps = 0;
    if (p->level == KOBUKI_LEVEL_FIELD && p->latency > 0.0) {
        latency_steps = whole_steps(p->latency, timestep);
        if (latency_steps < 1 || latency_steps > KOBUKI_FIELD_MAX_LATENCY_STEPS) {
            return fail(message, message_size, KOBUKI_FIELD_BAD_PARAMS,
                        "must be a whole multiple of the physics time step, at most 10000 steps (s)", "latency", p->latency);
        }
    }
    int base = mj_name2id(model, mjOBJ_JOINT, BASE_JOINT);
    if (base < 0 || model->jnt_type[base] != mjJNT_FREE) {
        if (message && message_size > 0) snprintf(message, (size_t)message_size, "the model has no free joint %s", BASE_JOINT);
        return KOBUKI_FIELD_BAD_MODEL;
    }
    for (int side = 0; side < 2; side++) {
        int joint = mj_name2id(model, mjOBJ_JOINT, WHEEL_JOINTS[side]);
        int motor = mj_name2id(model, mjOBJ_ACTUATOR, WHEEL_MOTORS[side]);
        if (joint < 0 || motor < 0) {
            if (message && message_size > 0) {
                snprintf(message, (size_t)message_size, "the model has no %s", joint < 0 ? WHEEL_JOINTS[side] : WHEEL_MOTORS[side]);
            }
            return KOBUKI_FIELD_BAD_MODEL;
        }
        state->wheel_qpos_adr[side] = model->jnt_qposadr[joint];
        if (side == 0) {
            state->ctrl_left = motor;
        } else {
            state->ctrl_right = motor;
        }
    }
    state->version = KOBUKI_FIELD_VERSION;
    state->size = (int)sizeof *state;
    state->params = *p;
    state->nq = model->nq;
    state->nv = model->nv;
    state->nu = model->nu;
    state->base_qpos_adr = model->jnt_qposadr[base];
    state->base_dof_adr = model->jnt_dofadr[base];
    state->timestep = timestep;
    state->nstep = nstep;
    state->latency_steps = latency_steps;
    return KOBUKI_FIELD_OK;
}

int kobuki_field_check_state(const KobukiFieldState *state, const mjModel *model) {
    if (state->version != KOBUKI_FIELD_VERSION || state->size != (int)sizeof *state) return KOBUKI_FIELD_BAD_MODEL;
    if (state->nq != model->nq || state->nv != model->nv || state->nu != model->nu) return KOBUKI_FIELD_BAD_MODEL;
    if (state->timestep != model->opt.timestep) return KOBUKI_FIELD_BAD_MODEL;
    if (state->queue_head < 0 || state->queue_head >= KOBUKI_FIELD_QUEUE_CAPACITY || state->queue_count < 0 ||
        state->queue_count > KOBUKI_FIELD_QUEUE_CAPACITY) {
        return KOBUKI_FIELD_BAD_MODEL;
    }
    return KOBUKI_FIELD_OK;
}

static int any_warning(const mjData *data, int *first, int *count) {
    for (int i = 0; i < mjNWARNING; i++) {
        if (data->warning[i].number) {
            if (first) *first = i;
            if (count) *count = data->warning[i].number;
            return 1;
        }
    }
    return 0;
}

static double heading_of(const double *quat) {
    double w = quat[0], x = quat[1], y = quat[2], z = quat[3];
    return atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
}

static void step_n(const mjModel *model, mjData *data, long n) {
    for (long i = 0; i < n; i++) mj_step(model, data);
}

int kobuki_field_reset(KobukiFieldState *s, const mjModel *model, mjData *data, double x0, double y0, double th0) {
    double *base = data->qpos + s->base_qpos_adr;
    s->ready = 0;
    if (!s->settled) {
        mj_resetData(model, data);
        step_n(model, data, (long)rint(KOBUKI_FIELD_SETTLE_TIME / s->timestep));
        int finite = 1;
        for (int i = 0; i < model->nq; i++) finite = finite && isfinite(data->qpos[i]);
        if (any_warning(data, NULL, NULL) || !finite) return KOBUKI_FIELD_NOT_SETTLED;
        memcpy(s->rest, base, sizeof s->rest);
        s->settled = 1;
    }
    mj_resetData(model, data);
    /* The settled attitude (pitched onto the front caster) turned to th0: rotated by th0
     * minus the yaw it has. */
    const double *tilt = s->rest + 3;
    double half = 0.5 * (th0 - heading_of(tilt));
    double turn[4] = {cos(half), 0.0, 0.0, sin(half)};
    double quat[4];
    mju_mulQuat(quat, turn, tilt);
    base[0] = x0;
    base[1] = y0;
    base[2] = s->rest[2];
    memcpy(base + 3, quat, sizeof quat);
    for (int side = 0; side < 2; side++) data->qpos[s->wheel_qpos_adr[side]] = 0.0;
    for (int i = 0; i < model->nv; i++) data->qvel[i] = 0.0;
    mj_forward(model, data);
    s->steps = 0;
    s->x0 = x0;
    s->y0 = y0;
    s->th0 = th0;
    s->x = x0;
    s->y = y0;
    s->heading = th0;
    s->last_v = s->last_omega = 0.0;
    s->left = s->right = 0.0;
    s->queue_head = s->queue_count = 0;
    s->gyro_bias_value = s->gyro_angle = 0.0;
    s->ticks[0] = s->ticks[1] = 0;
    s->x_est = x0;
    s->y_est = y0;
    s->theta_est = th0;
    memset(&s->rng, 0, sizeof s->rng);
    if (s->params.level == KOBUKI_LEVEL_FIELD) {
        kobuki_pcg64_seed(&s->rng, s->params.seed);
        s->gyro_bias_value = kobuki_normal(&s->rng, 0.0, s->params.gyro_bias);
        s->ticks[0] = kobuki_encoder_ticks(0.0);
        s->ticks[1] = kobuki_encoder_ticks(0.0);
    }
    s->ready = 1;
    return KOBUKI_FIELD_OK;
}

/* One control period with the queue: each command acts latency_steps after it was given. */
static void advance_with_latency(KobukiFieldState *s, const mjModel *model, mjData *data, double left, double right) {
    int tail = (s->queue_head + s->queue_count) % KOBUKI_FIELD_QUEUE_CAPACITY;
    s->queue[tail].due = s->steps + s->latency_steps;
    s->queue[tail].left = left;
    s->queue[tail].right = right;
    s->queue_count++;
    long end = s->steps + s->nstep;
    while (s->steps < end) {
        while (s->queue_count && s->queue[s->queue_head].due <= s->steps) {
            data->ctrl[s->ctrl_left] = s->queue[s->queue_head].left;
            data->ctrl[s->ctrl_right] = s->queue[s->queue_head].right;
            s->queue_head = (s->queue_head + 1) % KOBUKI_FIELD_QUEUE_CAPACITY;
            s->queue_count--;
        }
        long stop = end;
        if (s->queue_count && s->queue[s->queue_head].due < end) stop = s->queue[s->queue_head].due;
        step_n(model, data, stop - s->steps);
        s->steps = stop;
    }
}

/* One 50 Hz sample: the encoders' distances with the nominal radius, the gyro's rate
 * (scale error, bias, noise) integrated and quantised, the estimate advanced. */
static void odometry(KobukiFieldState *s, const mjData *data, double dtheta_true) {
    const KobukiFieldParams *p = &s->params;
    long left = kobuki_encoder_ticks(data->qpos[s->wheel_qpos_adr[0]]);
    long right = kobuki_encoder_ticks(data->qpos[s->wheel_qpos_adr[1]]);
    double dl = (double)(left - s->ticks[0]) * KF_TICK_TO_RAD * KF_WHEEL_RADIUS;
    double dr = (double)(right - s->ticks[1]) * KF_TICK_TO_RAD * KF_WHEEL_RADIUS;
    s->ticks[0] = left;
    s->ticks[1] = right;
    double period = p->control_period;
    double true_rate = dtheta_true / period;
    double rate = true_rate * (1.0 + p->gyro_scale_error * kobuki_gyro_scale_error(true_rate));
    rate += s->gyro_bias_value + kobuki_normal(&s->rng, 0.0, p->gyro_noise);
    double x = s->x_est, y = s->y_est, th = s->theta_est;
    s->gyro_angle += rate * period;
    double th_new = s->th0 + kobuki_gyro_heading(s->gyro_angle);
    double ds = 0.5 * (dl + dr);
    double mid = 0.5 * (th + th_new);
    s->x_est = x + ds * cos(mid);
    s->y_est = y + ds * sin(mid);
    s->theta_est = th_new;
}

void kobuki_field_output(const KobukiFieldState *s, const mjModel *model, const mjData *data, KobukiFieldOutput *out) {
    (void)model;
    const double *base = data->qpos + s->base_qpos_adr;
    const double *vel = data->qvel + s->base_dof_adr;
    out->time = (double)s->steps * s->timestep;
    out->x = s->x;
    out->y = s->y;
    out->theta = s->heading;
    /* The free joint's linear velocity is in the world frame, its angular one in the body's. */
    out->v = vel[0] * cos(s->heading) + vel[1] * sin(s->heading);
    double world[3];
    mju_rotVecQuat(world, vel + 3, base + 3);
    out->omega = world[2];
    int field = s->params.level == KOBUKI_LEVEL_FIELD;
    out->x_measured = field ? s->x_est : s->x;
    out->y_measured = field ? s->y_est : s->y;
    out->theta_measured = field ? s->theta_est : s->heading;
    out->left = s->left;
    out->right = s->right;
    out->warning = -1;
    out->warning_count = 0;
    any_warning(data, &out->warning, &out->warning_count);
}

int kobuki_field_period(KobukiFieldState *s, const mjModel *model, mjData *data, double v, double omega,
                        KobukiFieldOutput *out) {
    if (!s->ready) return KOBUKI_FIELD_NOT_RESET;
    const KobukiFieldParams *p = &s->params;
    if (p->smoother != KOBUKI_SMOOTHER_NONE) {
        kobuki_smooth(p, s->last_v, s->last_omega, &v, &omega, p->control_period);
        s->last_v = v;
        s->last_omega = omega;
    }
    double left, right;
    if (p->level != KOBUKI_LEVEL_IDEAL) {
        kobuki_saturated_wheel_speeds(v, omega, &left, &right);
    } else {
        kobuki_wheel_speeds(v, omega, &left, &right);
    }
    s->left = left;
    s->right = right;
    if (!s->latency_steps) {
        data->ctrl[s->ctrl_left] = left;
        data->ctrl[s->ctrl_right] = right;
        step_n(model, data, s->nstep);
        s->steps += s->nstep;
    } else {
        advance_with_latency(s, model, data, left, right);
    }
    int status = KOBUKI_FIELD_OK;
    /* Divergence: MuJoCo counts a warning (and resets the state) on NaN, Inf or huge values. */
    if (any_warning(data, NULL, NULL)) {
        status = KOBUKI_FIELD_WARNING;
    } else {
        const double *base = data->qpos + s->base_qpos_adr;
        double x = base[0], y = base[1], qw = base[3], qx = base[4], qy = base[5], qz = base[6];
        if (1.0 - 2.0 * (qx * qx + qy * qy) < cos(KOBUKI_FIELD_FLIP_TILT_DEG * KF_DEG)) {
            status = KOBUKI_FIELD_FLIPPED;
        } else {
            double yaw = atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz));
            /* Unwrapped like the kinematic plant's heading: continued from the previous one. */
            double previous = s->heading;
            double heading = previous + remainder(yaw - previous, KF_TAU);
            s->heading = heading;
            double sum = x + y + heading;
            s->x = x;
            s->y = y;
            if (!(-1e9 < sum && sum < 1e9)) {
                status = isfinite(sum) ? KOBUKI_FIELD_BEYOND : KOBUKI_FIELD_NOT_FINITE;
            } else if (p->level == KOBUKI_LEVEL_FIELD) {
                odometry(s, data, heading - previous);
            }
        }
    }
    if (status != KOBUKI_FIELD_OK) s->ready = 0;
    if (out) kobuki_field_output(s, model, data, out);
    return status;
}
