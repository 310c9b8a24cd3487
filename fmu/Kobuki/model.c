/* Kobuki's variables and step: a thin adapter around the field model (kobuki_field.c), which
 * the harness's Python MuJoCo loop calls too, over a MuJoCo model compiled from the FMU's
 * resources with the level's and the case's edits (kobuki_spec.c).
 *
 * Each instance owns its mjModel and mjData (its resources) and its field state; nothing is
 * global, no mjcb_* callback is set. The model is compiled at exitInitializationMode, when the
 * parameters are known (again only when they change the model). Each doStep is one control
 * period of the field model: whole 1 ms physics steps, the command read at its start. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "model.h"
#include "kobuki_spec.h"

#define STATE_SIG mjSTATE_INTEGRATION

typedef struct {
    char mjcf[4200];            /* the MJCF file in the resources folder */
    mjModel *model;             /* compiled for `options`; NULL before the first exitInitializationMode */
    mjData *data;
    KobukiModelOptions options;
} KobukiResources;

static KobukiResources *resources(ModelInstance *comp) { return (KobukiResources *)comp->resources; }

static const char *const level_names[] = {"mujoco-ideal", "mujoco", "mujoco-field"};
static const char *const smoother_names[] = {"none", "kobuki_core", "turtlebot", "kobuki_core_numbers",
                                             "turtlebot_numbers"};
#define N_LEVELS 3
#define N_SMOOTHERS 5

/* ---------------------------------------------------------------- parameters */

static void parameter_defaults(KobukiParameters *p) {
    p->fidelity = 1;
    p->x0 = 0.0;
    p->y0 = 0.0;
    p->theta0 = 0.0;
    p->latency = 0.2;
    p->wheel_lag = 0.0;
    p->wheel_radius_left = KOBUKI_WHEEL_RADIUS;
    p->wheel_radius_right = KOBUKI_WHEEL_RADIUS;
    p->gyro_scale_error = 1.0;
    p->gyro_bias = 0.0003;
    p->gyro_noise = 0.0026;
    p->seed = 0;
    p->friction = 0.0;
    p->payload = 0.0;
    p->smoother = 0;
    p->smoother_accel = 0.0;
    p->smoother_decel = 0.0;
    p->smoother_angular_accel = 0.0;
    p->smoother_angular_decel = 0.0;
    p->smoother_speed_limit = 0.0;
    p->smoother_angular_speed_limit = 0.0;
}

/* A Real parameter: its value reference, name, place, and the range exitInitializationMode
 * checks (the table's; low excluded when low_open). */
typedef struct {
    unsigned vr;
    const char *name;
    size_t offset;
    double low, high;
    int low_open;
    const char *unit;
} RealParameter;

#define REAL(name, low, high, open, unit) {vr_##name, #name, offsetof(KobukiParameters, name), low, high, open, unit}
static const RealParameter reals[] = {
    REAL(x0, -HUGE_VAL, HUGE_VAL, 0, "m"),
    REAL(y0, -HUGE_VAL, HUGE_VAL, 0, "m"),
    REAL(theta0, -HUGE_VAL, HUGE_VAL, 0, "rad"),
    REAL(latency, 0.0, 10.0, 0, "s"),
    REAL(wheel_lag, 0.0, 1.0, 0, "s"),
    REAL(wheel_radius_left, 0.02, 0.05, 0, "m"),
    REAL(wheel_radius_right, 0.02, 0.05, 0, "m"),
    REAL(gyro_scale_error, -10.0, 10.0, 0, ""),
    REAL(gyro_bias, 0.0, 1.0, 0, "rad/s"),
    REAL(gyro_noise, 0.0, 1.0, 0, "rad/s"),
    REAL(friction, 0.0, HUGE_VAL, 0, ""),
    REAL(payload, 0.0, HUGE_VAL, 0, "kg"),
    REAL(smoother_accel, 0.0, 1000.0, 0, "m/s2"),
    REAL(smoother_decel, 0.0, 1000.0, 0, "m/s2"),
    REAL(smoother_angular_accel, 0.0, 1000.0, 0, "rad/s2"),
    REAL(smoother_angular_decel, 0.0, 1000.0, 0, "rad/s2"),
    REAL(smoother_speed_limit, 0.0, 100.0, 0, "m/s"),
    REAL(smoother_angular_speed_limit, 0.0, 100.0, 0, "rad/s"),
};
#define N_REALS (sizeof reals / sizeof reals[0])

static double *real_field(KobukiParameters *p, const RealParameter *r) { return (double *)((char *)p + r->offset); }

static const RealParameter *real_parameter(unsigned vr) {
    size_t i;
    for (i = 0; i < N_REALS; i++)
        if (reals[i].vr == vr) return &reals[i];
    return NULL;
}

/* 1 when every parameter is in its range; else logs the first that is not (its name, its value)
 * and returns 0. `function` prefixes the message when not NULL. */
static int parameters_valid(ModelInstance *comp, const char *function, const KobukiParameters *p) {
    const char *pre = function ? function : "", *sep = function ? ": " : "";
    size_t i;
    if (p->fidelity < 0 || p->fidelity >= N_LEVELS) {
        log_error(comp, "%s%sfidelity: expected 0 (mujoco-ideal), 1 (mujoco) or 2 (mujoco-field) but got %d", pre, sep,
                 p->fidelity);
        return 0;
    }
    if (p->smoother < 0 || p->smoother >= N_SMOOTHERS) {
        log_error(comp, "%s%ssmoother: expected 0 (none), 1 (kobuki_core), 2 (turtlebot), 3 (kobuki_core_numbers) or "
                 "4 (turtlebot_numbers) but got %d", pre, sep, p->smoother);
        return 0;
    }
    if (p->seed < 0) {
        log_error(comp, "%s%sseed: expected an integer >= 0 but got %d", pre, sep, p->seed);
        return 0;
    }
    for (i = 0; i < N_REALS; i++) {
        const RealParameter *r = &reals[i];
        double value = *real_field((KobukiParameters *)p, r);
        if (!(value - value == 0.0) || value < r->low || value > r->high || (r->low_open && value == r->low)) {
            if (r->low == -HUGE_VAL)
                log_error(comp, "%s%s%s: expected a finite number but got %g", pre, sep, r->name, value);
            else if (r->high == HUGE_VAL)
                log_error(comp, "%s%s%s: expected a number >= %g %s but got %g", pre, sep, r->name, r->low, r->unit, value);
            else
                log_error(comp, "%s%s%s: expected a number >= %g and <= %g %s but got %g", pre, sep, r->name, r->low,
                         r->high, r->unit, value);
            return 0;
        }
    }
    if (p->smoother >= 3) { /* the user's numbers: each limit given, > 0 */
        static const char *const limits[] = {"smoother_accel", "smoother_decel", "smoother_angular_accel",
                                             "smoother_angular_decel"};
        const double values[] = {p->smoother_accel, p->smoother_decel, p->smoother_angular_accel,
                                 p->smoother_angular_decel};
        for (i = 0; i < 4; i++) {
            if (!(values[i] > 0.0)) {
                log_error(comp, "%s%s%s: expected a number > 0 with smoother %s but got %g", pre, sep, limits[i],
                         smoother_names[p->smoother], values[i]);
                return 0;
            }
        }
    }
    return 1;
}

static KobukiModelOptions model_options(const KobukiParameters *p) {
    KobukiModelOptions o;
    memset(&o, 0, sizeof o);
    o.ideal = p->fidelity == KOBUKI_LEVEL_IDEAL;
    o.friction = p->friction;
    o.payload = p->payload;
    o.wheel_radius_left = p->wheel_radius_left;
    o.wheel_radius_right = p->wheel_radius_right;
    o.wheel_lag = p->wheel_lag;
    return o;
}

static int same_options(const KobukiModelOptions *a, const KobukiModelOptions *b) {
    return a->ideal == b->ideal && a->friction == b->friction && a->payload == b->payload &&
           a->wheel_radius_left == b->wheel_radius_left && a->wheel_radius_right == b->wheel_radius_right &&
           a->wheel_lag == b->wheel_lag;
}

/* The field model's parameters; the control period is the first doStep's (set there). */
static KobukiFieldParams field_params(const KobukiParameters *p, double control_period) {
    KobukiFieldParams f;
    memset(&f, 0, sizeof f);
    f.level = p->fidelity;
    f.control_period = control_period;
    f.latency = p->fidelity == KOBUKI_LEVEL_FIELD ? p->latency : 0.0;
    f.gyro_scale_error = p->gyro_scale_error;
    f.gyro_bias = p->gyro_bias;
    f.gyro_noise = p->gyro_noise;
    f.seed = (uint64_t)p->seed;
    switch (p->smoother) {
    case 1: /* harness/plants/kobuki_model.py's SMOOTHERS["kobuki_core"], its numbers as written there */
        f.smoother = KOBUKI_SMOOTHER_KOBUKI_CORE;
        f.accel = 0.5;
        f.decel = 0.5 * 1.2;
        f.angular_accel = 3.5;
        f.angular_decel = 3.5 * 1.2;
        f.speed_limit = HUGE_VAL;
        f.angular_speed_limit = HUGE_VAL;
        break;
    case 2: /* SMOOTHERS["turtlebot"] */
        f.smoother = KOBUKI_SMOOTHER_TURTLEBOT;
        f.accel = 1.0;
        f.decel = 1.0 * 1.5;
        f.angular_accel = 2.0;
        f.angular_decel = 2.0 * 1.5;
        f.speed_limit = 0.8;
        f.angular_speed_limit = 5.4;
        break;
    case 3:
    case 4:
        f.smoother = p->smoother == 3 ? KOBUKI_SMOOTHER_KOBUKI_CORE : KOBUKI_SMOOTHER_TURTLEBOT;
        f.accel = p->smoother_accel;
        f.decel = p->smoother_decel;
        f.angular_accel = p->smoother_angular_accel;
        f.angular_decel = p->smoother_angular_decel;
        f.speed_limit = p->smoother_speed_limit > 0.0 ? p->smoother_speed_limit : HUGE_VAL;
        f.angular_speed_limit = p->smoother_angular_speed_limit > 0.0 ? p->smoother_angular_speed_limit : HUGE_VAL;
        break;
    default:
        f.smoother = KOBUKI_SMOOTHER_NONE;
        f.speed_limit = HUGE_VAL;
        f.angular_speed_limit = HUGE_VAL;
    }
    return f;
}

/* ---------------------------------------------------------------- resources */

int model_open(ModelInstance *comp, const char *function, const char *resource_dir) {
    KobukiResources *r = (KobukiResources *)calloc(1, sizeof(KobukiResources));
    FILE *file;
    int n;
    if (!r) {
        log_error(comp, "%s: out of memory", function);
        return 0;
    }
    n = snprintf(r->mjcf, sizeof r->mjcf, "%s/%s", resource_dir, KOBUKI_MJCF);
    if (n < 0 || (size_t)n >= sizeof r->mjcf) {
        log_error(comp, "%s: the resource folder's path is too long", function);
        free(r);
        return 0;
    }
    file = fopen(r->mjcf, "rb");
    if (!file) {
        log_error(comp, "%s: cannot read the MJCF model %s: %s (is the resource location the FMU's resources folder?)",
                 function, r->mjcf, strerror(errno));
        free(r);
        return 0;
    }
    fclose(file);
    comp->resources = r;
    log_event(comp, "%s: the MJCF model is %s; MuJoCo %s", function, r->mjcf, mj_versionString());
    return 1;
}

static void release_physics(KobukiResources *r) {
    if (r->data) mj_deleteData(r->data);
    if (r->model) mj_deleteModel(r->model);
    r->data = NULL;
    r->model = NULL;
}

void model_close(ModelInstance *comp) {
    KobukiResources *r = resources(comp);
    if (!r) return;
    release_physics(r);
    free(r);
    comp->resources = NULL;
}

/* The model and data for `options`, compiled unless they are the ones held: 1, or 0 logged. */
static int physics_for(ModelInstance *comp, const char *function, const KobukiModelOptions *options) {
    KobukiResources *r = resources(comp);
    char error[1200] = "";
    mjModel *model;
    mjData *data;
    if (r->model && same_options(&r->options, options)) return 1;
    model = kobuki_build_model(r->mjcf, options, error, sizeof error);
    if (!model) {
        log_error(comp, "%s: %s", function, error);
        return 0;
    }
    data = mj_makeData(model);
    if (!data) {
        mj_deleteModel(model);
        log_error(comp, "%s: out of memory for MuJoCo's data", function);
        return 0;
    }
    if (mj_stateSize(model, STATE_SIG) > KOBUKI_MJ_STATE_MAX) {
        log_error(comp, "%s: the model's state has %d numbers, more than the %d this FMU holds", function,
                 mj_stateSize(model, STATE_SIG), KOBUKI_MJ_STATE_MAX);
        mj_deleteData(data);
        mj_deleteModel(model);
        return 0;
    }
    release_physics(r);
    r->model = model;
    r->data = data;
    r->options = *options;
    return 1;
}

void model_settable_save(const ModelInstance *comp, ModelSettable *saved) { *saved = comp->s.data.set; }

void model_settable_restore(ModelInstance *comp, const ModelSettable *saved) { comp->s.data.set = *saved; }

/* ---------------------------------------------------------------- the model */

void model_defaults(ModelData *m) {
    m->set.v = 0.0;
    m->set.omega = 0.0;
    parameter_defaults(&m->set.p);
    m->physics = 0;
    m->mujoco_version = 0;
    m->mj_state_size = 0;
    memset(m->mj_state, 0, sizeof m->mj_state);
    memset(&m->out, 0, sizeof m->out);
    memset(&m->field, 0, sizeof m->field);
}

size_t model_n_values(ModelInstance *comp, unsigned vr) {
    (void)comp;
    (void)vr;
    return 1; /* no arrays */
}

static Status unknown(ModelInstance *comp, const char *type, unsigned vr) {
    log_error(comp, "no %s variable has value reference %u", type, vr);
    return Error;
}

/* MuJoCo's state after a step or a reset, kept in the instance's state (what an FMU state saves). */
static void keep_mj_state(ModelInstance *comp) {
    KobukiResources *r = resources(comp);
    ModelData *m = &comp->s.data;
    m->mj_state_size = mj_stateSize(r->model, STATE_SIG);
    mj_getState(r->model, r->data, m->mj_state, STATE_SIG);
}

/* The first control period assumed until the first doStep says its own: the default experiment's step. */
#define INITIAL_PERIOD 0.01

Status model_exit_initialization(ModelInstance *comp) {
    ModelData *m = &comp->s.data;
    const KobukiParameters *p = &m->set.p;
    KobukiResources *r = resources(comp);
    KobukiModelOptions options = model_options(p);
    KobukiFieldParams fp = field_params(p, INITIAL_PERIOD);
    char message[KOBUKI_FIELD_MESSAGE_SIZE] = "";
    const char *function = comp->fmi_version == 2 ? "fmi2ExitInitializationMode" : "fmi3ExitInitializationMode";
    int status;
    if (!parameters_valid(comp, function, p)) return Error;
    if (!physics_for(comp, function, &options)) return Error;
    status = kobuki_field_init(&m->field, &fp, r->model, message, (int)sizeof message);
    if (status != KOBUKI_FIELD_OK) {
        log_error(comp, "%s: %s", function, message[0] ? message : kobuki_field_status_text(status));
        return Error;
    }
    status = kobuki_field_reset(&m->field, r->model, r->data, p->x0, p->y0, p->theta0);
    if (status != KOBUKI_FIELD_OK) {
        log_error(comp, "%s: %s", function, kobuki_field_status_text(status));
        return Error;
    }
    kobuki_field_output(&m->field, r->model, r->data, &m->out);
    m->mujoco_version = mj_version();
    keep_mj_state(comp);
    m->physics = 1;
    log_event(comp, "initialized: fidelity %s, smoother %s, latency %g s, wheel radii %g and %g m, wheel lag %g s, "
             "friction %g, payload %g kg, seed %d", level_names[p->fidelity], smoother_names[p->smoother],
             fp.latency, p->wheel_radius_left, p->wheel_radius_right, p->wheel_lag, p->friction, p->payload, p->seed);
    return OK;
}

Status model_do_step(ModelInstance *comp, double h) {
    ModelData *m = &comp->s.data;
    KobukiResources *r = resources(comp);
    double timestep = r->model->opt.timestep, n = nearbyint(h / timestep);
    int status;
    /* whole physics steps only (the field model's control period; kobuki_field_init's rule) */
    if (!(n >= 1.0) || fabs(n * timestep - h) > 1e-9 * (h > timestep ? h : timestep) || n > 1e9) {
        log_error(comp, "communicationStepSize: %.17g s is not a whole number of the %g s physics steps", h, timestep);
        return Error;
    }
    if (h != m->field.params.control_period) { /* a doStep of another size: that period from now on */
        m->field.params.control_period = h;
        m->field.nstep = (long)n;
    }
    status = kobuki_field_period(&m->field, r->model, r->data, m->set.v, m->set.omega, &m->out);
    if (status == KOBUKI_FIELD_WARNING && m->out.warning >= 0 && m->out.warning < mjNWARNING) {
        log_error(comp, "the simulation diverged at t = %g s: %s: %s", m->out.time, kobuki_field_status_text(status),
                 mju_warningText(m->out.warning, r->data->warning[m->out.warning].lastinfo));
        return Error;
    }
    if (status != KOBUKI_FIELD_OK) {
        log_error(comp, "the simulation diverged at t = %g s: %s", m->out.time, kobuki_field_status_text(status));
        return Error;
    }
    keep_mj_state(comp);
    return OK;
}

Status model_get_float64(ModelInstance *comp, unsigned vr, double values[], size_t n_values, size_t *index) {
    ModelData *m = &comp->s.data;
    const KobukiParameters *p = &m->set.p;
    const RealParameter *real;
    int live = m->physics;
    double value;
    if (*index >= n_values) return unknown(comp, "Real/Float64 (array full)", vr);
    switch (vr) {
    case vr_time: value = comp->s.time; break;
    case vr_v: value = m->set.v; break;
    case vr_omega: value = m->set.omega; break;
    case vr_x: value = live ? m->out.x_measured : p->x0; break;
    case vr_y: value = live ? m->out.y_measured : p->y0; break;
    case vr_theta: value = live ? m->out.theta_measured : p->theta0; break;
    case vr_x_true: value = live ? m->out.x : p->x0; break;
    case vr_y_true: value = live ? m->out.y : p->y0; break;
    case vr_theta_true: value = live ? m->out.theta : p->theta0; break;
    case vr_v_true: value = live ? m->out.v : 0.0; break;
    case vr_omega_true: value = live ? m->out.omega : 0.0; break;
    default:
        real = real_parameter(vr);
        if (!real) return unknown(comp, "Real/Float64", vr);
        value = *real_field(&m->set.p, real);
    }
    values[(*index)++] = value;
    return OK;
}

Status model_set_float64(ModelInstance *comp, unsigned vr, const double values[], size_t n_values, size_t *index) {
    ModelData *m = &comp->s.data;
    const RealParameter *real;
    double value;
    if (*index >= n_values) return unknown(comp, "Real/Float64 (array exhausted)", vr);
    value = values[(*index)++];
    switch (vr) {
    case vr_v:
    case vr_omega: {
        const char *name = vr == vr_v ? "v" : "omega";
        if (!settable_input(comp, name) || !finite_value(comp, name, value)) return Error;
        *(vr == vr_v ? &m->set.v : &m->set.omega) = value;
        return OK;
    }
    case vr_time: case vr_x: case vr_y: case vr_theta: case vr_x_true: case vr_y_true: case vr_theta_true:
    case vr_v_true: case vr_omega_true:
        log_error(comp, "value reference %u is not settable: it is the independent variable or an output", vr);
        return Error;
    default:
        real = real_parameter(vr);
        if (!real) return unknown(comp, "Real/Float64", vr);
        /* any finite number here; exitInitializationMode checks the ranges, naming the variable */
        if (!settable_parameter(comp, real->name) || !finite_value(comp, real->name, value)) return Error;
        *real_field(&m->set.p, real) = value;
        return OK;
    }
}

static int *int_parameter(KobukiParameters *p, unsigned vr, const char **name, int *low, int *high) {
    switch (vr) {
    case vr_fidelity: *name = "fidelity"; *low = 0; *high = N_LEVELS - 1; return &p->fidelity;
    case vr_smoother: *name = "smoother"; *low = 0; *high = N_SMOOTHERS - 1; return &p->smoother;
    case vr_seed: *name = "seed"; *low = 0; *high = 2147483647; return &p->seed;
    default: return NULL;
    }
}

Status model_get_int32(ModelInstance *comp, unsigned vr, int values[], size_t n_values, size_t *index) {
    const char *name;
    int low, high, *field = int_parameter(&comp->s.data.set.p, vr, &name, &low, &high);
    if (*index >= n_values) return unknown(comp, "Integer/Int32 (array full)", vr);
    if (!field) return unknown(comp, "Integer/Int32", vr);
    values[(*index)++] = *field;
    return OK;
}

Status model_set_int32(ModelInstance *comp, unsigned vr, const int values[], size_t n_values, size_t *index) {
    const char *name;
    int low, high, value, *field = int_parameter(&comp->s.data.set.p, vr, &name, &low, &high);
    if (*index >= n_values) return unknown(comp, "Integer/Int32 (array exhausted)", vr);
    value = values[(*index)++];
    if (!field) return unknown(comp, "Integer/Int32", vr);
    if (!settable_parameter(comp, name)) return Error;
    if (value < low || value > high) {
        if (vr == vr_fidelity)
            log_error(comp, "fidelity: expected 0 (mujoco-ideal), 1 (mujoco) or 2 (mujoco-field) but got %d", value);
        else if (vr == vr_smoother)
            log_error(comp, "smoother: expected 0 (none), 1 (kobuki_core), 2 (turtlebot), 3 (kobuki_core_numbers) or "
                     "4 (turtlebot_numbers) but got %d", value);
        else
            log_error(comp, "%s: expected %d to %d but got %d", name, low, high, value);
        return Error;
    }
    *field = value;
    return OK;
}

Status model_get_boolean(ModelInstance *comp, unsigned vr, int values[], size_t n_values, size_t *index) {
    (void)values; (void)n_values; (void)index;
    return unknown(comp, "Boolean", vr);
}

Status model_set_boolean(ModelInstance *comp, unsigned vr, const int values[], size_t n_values, size_t *index) {
    (void)values; (void)n_values; (void)index;
    return unknown(comp, "Boolean", vr);
}

/* ---------------------------------------------------------------- FMU state */

/* The saved state's physics against `model`: 1, or 0 logged. */
static int physics_state_valid(ModelInstance *comp, const char *function, const ModelData *m, const mjModel *model) {
    int i;
    if (kobuki_field_check_state(&m->field, model) != KOBUKI_FIELD_OK) {
        log_error(comp, "%s: the FMU state's field model is not one of this version for its parameters", function);
        return 0;
    }
    if (m->mj_state_size != mj_stateSize(model, STATE_SIG)) {
        log_error(comp, "%s: the FMU state holds %d numbers of MuJoCo's state, its model has %d", function,
                 m->mj_state_size, mj_stateSize(model, STATE_SIG));
        return 0;
    }
    for (i = 0; i < m->mj_state_size; i++) {
        if (!(m->mj_state[i] - m->mj_state[i] == 0.0)) {
            log_error(comp, "%s: the FMU state's MuJoCo state is not finite", function);
            return 0;
        }
    }
    return 1;
}

int model_state_valid(ModelInstance *comp, const char *function, const InstanceState *s) {
    const ModelData *m = &s->data;
    KobukiResources *r = resources(comp);
    KobukiModelOptions options;
    if (!(m->set.v - m->set.v == 0.0) || !(m->set.omega - m->set.omega == 0.0)) {
        log_error(comp, "%s: the FMU state is not one this FMU can be in: an input is not finite", function);
        return 0;
    }
    if (!parameters_valid(comp, function, &m->set.p)) return 0;
    if (m->physics != 0 && m->physics != 1) {
        log_error(comp, "%s: the FMU state is corrupt (physics flag %d)", function, m->physics);
        return 0;
    }
    if (!m->physics && (s->state & (StepMode | Terminated))) { /* doStep and the outputs need the physics */
        log_error(comp, "%s: the FMU state is corrupt (%s without the physics' state)", function, state_name(s->state));
        return 0;
    }
    if (!m->physics) return 1;
    if (m->mujoco_version != mj_version()) {
        log_error(comp, "%s: the FMU state was written with MuJoCo %d, this FMU runs MuJoCo %d", function,
                 m->mujoco_version, mj_version());
        return 0;
    }
    if (m->mj_state_size < 1 || m->mj_state_size > KOBUKI_MJ_STATE_MAX) {
        log_error(comp, "%s: the FMU state is corrupt (%d numbers of MuJoCo's state)", function, m->mj_state_size);
        return 0;
    }
    options = model_options(&m->set.p);
    if (r->model && same_options(&r->options, &options)) return physics_state_valid(comp, function, m, r->model);
    {   /* a state of other parameters than the instance's model: checked against its own model */
        char error[1200] = "";
        mjModel *model = kobuki_build_model(r->mjcf, &options, error, sizeof error);
        int ok;
        if (!model) {
            log_error(comp, "%s: %s", function, error);
            return 0;
        }
        ok = physics_state_valid(comp, function, m, model);
        mj_deleteModel(model);
        return ok;
    }
}

int model_state_load(ModelInstance *comp, const char *function, const InstanceState *s) {
    const ModelData *m = &s->data;
    KobukiResources *r = resources(comp);
    KobukiModelOptions options;
    if (!m->physics) return 1; /* before exitInitializationMode: the model is compiled there */
    options = model_options(&m->set.p);
    if (!physics_for(comp, function, &options) || !physics_state_valid(comp, function, m, r->model)) return 0;
    mj_resetData(r->model, r->data);
    mj_setState(r->model, r->data, m->mj_state, STATE_SIG);
    return 1;
}
