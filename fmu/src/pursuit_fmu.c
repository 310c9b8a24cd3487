/* The pursuit path followers' variables and step: a thin adapter around pursuit_core, shared by
 * the PurePursuit and RegulatedPurePursuit FMUs (each compiles it with its own config.h, its
 * generated variables.h and parameters.h, and its model.c naming the law). */
#include <math.h>
#include <string.h>
#include "model.h"
#include "parameters.h" /* params_*: the LawParams fields, generated from the variable table */
#include "pursuit_fmu.h"

void model_defaults(ModelData *m) {
    int i;
    memset(m, 0, sizeof *m); /* the path's unused tail too: a saved state's path is compared whole */
    m->x = 0.0;
    m->y = 0.0;
    m->theta = 0.0;
    params_defaults(&m->params);
    m->n_waypoints = 2;
    for (i = 0; i < WP_MAX; i++) {
        m->wp_x[i] = 0.0;
        m->wp_y[i] = 0.0;
    }
    m->wp_x[1] = 10.0; /* default path: (0, 0) to (10, 0) */
    pursuit_state_reset(&m->state);
}

size_t model_n_values(ModelInstance *comp, unsigned vr) {
    return comp->fmi_version == 3 && (vr == vr_wp_x || vr == vr_wp_y) ? (size_t)WP_MAX : 1;
}

static Status unknown(ModelInstance *comp, const char *type, unsigned vr) {
    log_error(comp, "no %s variable has value reference %u", type, vr);
    return Error;
}

/* Validate the parameters and build the path into *path (zeroed first); logs what is wrong. */
static Status prepare(ModelInstance *comp, PursuitPath *path) {
    ModelData *m = &comp->s.data;
    int bad = -1;
    int code = law_check(&m->params);
    memset(path, 0, sizeof *path);
    if (code != PURSUIT_OK) {
        /* pursuit_error_string names the parameter first: "lookahead_dist must be ..." */
        const char *text = pursuit_error_string(code);
        double value;
        if (params_value(&m->params, text, strcspn(text, " "), &value))
            log_error(comp, "invalid parameter: %s, got %g", text, value);
        else
            log_error(comp, "invalid parameter: %s", text);
        return Error;
    }
    if (m->n_waypoints < 2 || m->n_waypoints > WP_MAX) {
        log_error(comp, "n_waypoints: expected 2 to %d but got %d", WP_MAX, m->n_waypoints);
        return Error;
    }
    code = pursuit_path_build(path, m->wp_x, m->wp_y, m->n_waypoints, &bad);
    if (code != PURSUIT_OK) {
        if (bad >= 0)
            log_error(comp, "invalid path: %s at waypoint %d (wp_x[%d] = %g, wp_y[%d] = %g)", pursuit_error_string(code),
                      bad + 1, bad + 1, m->wp_x[bad], bad + 1, m->wp_y[bad]);
        else
            log_error(comp, "invalid path: %s", pursuit_error_string(code));
        return Error;
    }
    return OK;
}

static int finite_output(const PursuitOutput *o) { return o->v - o->v == 0.0 && o->omega - o->omega == 0.0; }

/* One control step from the current inputs, h seconds after the previous one; commits the state
 * and outputs only when they are finite (huge inputs can overflow the geometry). */
static Status control(ModelInstance *comp, const PursuitPath *path, PursuitState *state, double h) {
    ModelData *m = &comp->s.data;
    PursuitState next = *state;
    PursuitOutput out;
    law_step(path, &m->params, &next, m->x, m->y, m->theta, h, &out);
    if (!finite_output(&out)) {
        log_error(comp, "the command for the pose (%g, %g, %g) is not finite (v = %g, omega = %g): expected inputs of a "
                  "sensible size", m->x, m->y, m->theta, out.v, out.omega);
        return Error;
    }
    *state = next;
    m->out = out;
    return OK;
}

/* The first step's h for the outputs before any doStep: the default experiment's step. */
#define INITIAL_STEP 0.01

/* In initialization mode the outputs are those the current inputs and parameters give. */
static Status refresh_initial(ModelInstance *comp) {
    PursuitPath path;
    PursuitState state;
    Status status;
    if (comp->s.state != InitializationMode) return OK;
    status = prepare(comp, &path);
    if (status != OK) return status;
    pursuit_state_reset(&state);
    return control(comp, &path, &state, INITIAL_STEP);
}

Status model_exit_initialization(ModelInstance *comp) {
    ModelData *m = &comp->s.data;
    PursuitState first;
    Status status = prepare(comp, &m->path);
    if (status != OK) return status;
    pursuit_state_reset(&m->state);
    /* The initial outputs from a copy: the first doStep is the first control step. */
    first = m->state;
    status = control(comp, &m->path, &first, INITIAL_STEP);
    if (status == OK) {
        char described[1024];
        params_describe(&m->params, described, sizeof described);
        log_event(comp, "initialized: %d waypoints, %s", m->n_waypoints, described);
    }
    return status;
}

Status model_do_step(ModelInstance *comp, double h) {
    /* a sampled controller: one control step per communication step, whatever its size */
    return control(comp, &comp->s.data.path, &comp->s.data.state, h);
}

static int waypoint_element(ModelInstance *comp, unsigned vr, unsigned base) {
    if (comp->fmi_version == 2 && vr >= base && vr < base + WP_MAX) return (int)(vr - base);
    return -1;
}

Status model_get_float64(ModelInstance *comp, unsigned vr, double values[], size_t n_values, size_t *index) {
    ModelData *m = &comp->s.data;
    const char *name;
    double *param;
    int k;
    if (*index >= n_values) {
        log_error(comp, "value reference %u: expected room for a value but the array is full (%zu values)", vr, n_values);
        return Error;
    }
    switch (vr) {
    case vr_time: values[(*index)++] = comp->s.time; return OK;
    case vr_x: values[(*index)++] = m->x; return OK;
    case vr_y: values[(*index)++] = m->y; return OK;
    case vr_theta: values[(*index)++] = m->theta; return OK;
    case vr_v:
    case vr_omega: {
        Status status = refresh_initial(comp);
        if (status != OK) return status;
        values[(*index)++] = vr == vr_v ? m->out.v : m->out.omega;
        return OK;
    }
    default: break;
    }
    if ((param = params_float64(&m->params, vr, &name)) != NULL) {
        values[(*index)++] = *param;
        return OK;
    }
    if (comp->fmi_version == 3 && (vr == vr_wp_x || vr == vr_wp_y)) {
        const double *src = vr == vr_wp_x ? m->wp_x : m->wp_y;
        if (n_values - *index < WP_MAX) {
            log_error(comp, "%s: expected room for %d values but got %zu", vr == vr_wp_x ? "wp_x" : "wp_y", WP_MAX,
                      n_values - *index);
            return Error;
        }
        for (k = 0; k < WP_MAX; k++) values[(*index)++] = src[k];
        return OK;
    }
    if ((k = waypoint_element(comp, vr, vr_wp_x)) >= 0) { values[(*index)++] = m->wp_x[k]; return OK; }
    if ((k = waypoint_element(comp, vr, vr_wp_y)) >= 0) { values[(*index)++] = m->wp_y[k]; return OK; }
    return unknown(comp, "Real/Float64", vr);
}

static Status set_param(ModelInstance *comp, const char *name, double *target, double value) {
    if (!settable_parameter(comp, name) || !finite_value(comp, name, value)) return Error;
    *target = value;
    return OK;
}

static Status set_input(ModelInstance *comp, const char *name, double *target, double value) {
    if (!settable_input(comp, name) || !finite_value(comp, name, value)) return Error;
    *target = value;
    return OK;
}

Status model_set_float64(ModelInstance *comp, unsigned vr, const double values[], size_t n_values, size_t *index) {
    ModelData *m = &comp->s.data;
    const char *name;
    double *param;
    int k;
    double value;
    if (*index >= n_values) {
        log_error(comp, "value reference %u: expected a value but the array is exhausted (%zu values)", vr, n_values);
        return Error;
    }
    if (comp->fmi_version == 3 && (vr == vr_wp_x || vr == vr_wp_y)) {
        double *dst = vr == vr_wp_x ? m->wp_x : m->wp_y;
        name = vr == vr_wp_x ? "wp_x" : "wp_y";
        if (n_values - *index < WP_MAX) {
            log_error(comp, "%s: expected %d values but got %zu", name, WP_MAX, n_values - *index);
            return Error;
        }
        if (!settable_parameter(comp, name)) return Error;
        for (k = 0; k < WP_MAX; k++)
            if (!finite_value(comp, name, values[*index + k])) return Error;
        for (k = 0; k < WP_MAX; k++) dst[k] = values[(*index)++];
        return OK;
    }
    value = values[(*index)++];
    switch (vr) {
    case vr_x: return set_input(comp, "x", &m->x, value);
    case vr_y: return set_input(comp, "y", &m->y, value);
    case vr_theta: return set_input(comp, "theta", &m->theta, value);
    case vr_time: case vr_v: case vr_omega:
        log_error(comp, "value reference %u is not settable: it is the independent variable or an output", vr);
        return Error;
    default: break;
    }
    if ((param = params_float64(&m->params, vr, &name)) != NULL) return set_param(comp, name, param, value);
    if ((k = waypoint_element(comp, vr, vr_wp_x)) >= 0) return set_param(comp, "wp_x[i]", &m->wp_x[k], value);
    if ((k = waypoint_element(comp, vr, vr_wp_y)) >= 0) return set_param(comp, "wp_y[i]", &m->wp_y[k], value);
    return unknown(comp, "Real/Float64", vr);
}

Status model_get_int32(ModelInstance *comp, unsigned vr, int values[], size_t n_values, size_t *index) {
    ModelData *m = &comp->s.data;
    const char *name;
    int min, max, *param;
    if (*index >= n_values) return unknown(comp, "Integer/Int32 (array full)", vr);
    if ((param = params_int32(&m->params, vr, &name, &min, &max)) != NULL) {
        values[(*index)++] = *param;
        return OK;
    }
    switch (vr) {
    case vr_n_waypoints: values[(*index)++] = m->n_waypoints; return OK;
    case vr_active_segment:
    case vr_reason: {
        Status status = refresh_initial(comp);
        if (status != OK) return status;
        values[(*index)++] = vr == vr_active_segment ? m->out.active_segment : m->out.reason; /* from 0, as the contract */
        return OK;
    }
    default: return unknown(comp, "Integer/Int32", vr);
    }
}

Status model_set_int32(ModelInstance *comp, unsigned vr, const int values[], size_t n_values, size_t *index) {
    ModelData *m = &comp->s.data;
    const char *name;
    int value, min, max, *param;
    if (*index >= n_values) return unknown(comp, "Integer/Int32 (array exhausted)", vr);
    value = values[(*index)++];
    if ((param = params_int32(&m->params, vr, &name, &min, &max)) != NULL) {
        if (!settable_parameter(comp, name)) return Error;
        if (value < min || value > max) {
            log_error(comp, "%s: expected %d to %d but got %d", name, min, max, value);
            return Error;
        }
        *param = value;
        return OK;
    }
    switch (vr) {
    case vr_n_waypoints:
        if (!settable_parameter(comp, "n_waypoints")) return Error;
        if (value < 2 || value > WP_MAX) {
            log_error(comp, "n_waypoints: expected 2 to %d but got %d", WP_MAX, value);
            return Error;
        }
        m->n_waypoints = value;
        return OK;
    case vr_active_segment:
    case vr_reason:
        log_error(comp, "%s is an output: it cannot be set", vr == vr_reason ? "reason" : "active_segment");
        return Error;
    default: return unknown(comp, "Integer/Int32", vr);
    }
}

Status model_get_boolean(ModelInstance *comp, unsigned vr, int values[], size_t n_values, size_t *index) {
    const char *name;
    int *param;
    if (*index >= n_values) return unknown(comp, "Boolean (array full)", vr);
    if ((param = params_boolean(&comp->s.data.params, vr, &name)) != NULL) {
        values[(*index)++] = *param;
        return OK;
    }
    return unknown(comp, "Boolean", vr);
}

Status model_set_boolean(ModelInstance *comp, unsigned vr, const int values[], size_t n_values, size_t *index) {
    const char *name;
    int *param;
    if (*index >= n_values) return unknown(comp, "Boolean (array exhausted)", vr);
    if ((param = params_boolean(&comp->s.data.params, vr, &name)) != NULL) {
        int value = values[(*index)++];
        if (!settable_parameter(comp, name)) return Error;
        *param = value ? 1 : 0; /* any non-zero fmi2Boolean is true */
        return OK;
    }
    return unknown(comp, "Boolean", vr);
}

/* ---------------------------------------------------------------- a saved state, field by field */

static int state_refused(ModelInstance *comp, const char *function, const char *what) {
    log_error(comp, "%s: the FMU state is not one this FMU can be in: %s", function, what);
    return 0;
}

static int is_finite_number(double v) { return v - v == 0.0; }

int model_state_valid(ModelInstance *comp, const char *function, const InstanceState *s) {
    const ModelData *m = &s->data;
    const PursuitState *st = &m->state;
    PursuitPath path;
    int i, bad = -1;
    int stepping = (s->state & (StepMode | Terminated)) != 0;
    if (!(is_finite_number(m->x) && is_finite_number(m->y) && is_finite_number(m->theta)))
        return state_refused(comp, function, "an input (x, y, theta) is not finite");
    if (law_check(&m->params) != PURSUIT_OK) return state_refused(comp, function, pursuit_error_string(law_check(&m->params)));
    if (m->n_waypoints < 2 || m->n_waypoints > WP_MAX) return state_refused(comp, function, "n_waypoints out of 2..64");
    for (i = 0; i < WP_MAX; i++)
        if (!(is_finite_number(m->wp_x[i]) && is_finite_number(m->wp_y[i]))) return state_refused(comp, function, "a waypoint is not finite");
    if (!finite_output(&m->out)) return state_refused(comp, function, "an output (v, omega) is not finite");
    if (m->out.reason < PURSUIT_REASON_NONE || m->out.reason > PURSUIT_REASON_ROTATING)
        return state_refused(comp, function, "reason is none of 0, 1, 2");
    if (m->out.reason == PURSUIT_REASON_ROTATING && !law_turns_in_place(&m->params))
        return state_refused(comp, function, "reason 2 (rotating) from a law that does not rotate in place");
    if (!(m->out.v >= 0.0 && m->out.v <= m->params.speed)) return state_refused(comp, function, "v is not in 0..speed");
    if (m->out.active_segment < 0 || m->out.active_segment > WP_MAX - 2 || st->segment < 0 || st->segment > WP_MAX - 2)
        return state_refused(comp, function, "the active segment is out of 0..62");
    if (st->goal_reached != 0 && st->goal_reached != 1) return state_refused(comp, function, "goal_reached is neither 0 nor 1");
    if (!(is_finite_number(st->along) && st->along >= 0.0) || !(is_finite_number(st->v) && is_finite_number(st->omega)))
        return state_refused(comp, function, "the closest point's position or the previous command is not finite");
    /* Before exitInitializationMode the path is not built yet and the outputs are recomputed by
     * every getter (the parameters may change in between); after it, everything must agree. */
    if (!stepping) return 1;
    memset(&path, 0, sizeof path);
    if (pursuit_path_build(&path, m->wp_x, m->wp_y, m->n_waypoints, &bad) != PURSUIT_OK)
        return state_refused(comp, function, "its waypoints make no path");
    if (memcmp(&m->path, &path, sizeof path) != 0) return state_refused(comp, function, "its path is not the one its waypoints give");
    if (st->segment > path.n_segments - 1) return state_refused(comp, function, "the active segment is past the last");
    if (!(st->along <= path.lengths[st->segment])) return state_refused(comp, function, "the closest point is past its segment's end");
    if (m->out.active_segment != st->segment) return state_refused(comp, function, "its outputs disagree with its state");
    if (st->goal_reached && (m->out.reason != PURSUIT_REASON_GOAL || m->out.v != 0.0 || m->out.omega != 0.0))
        return state_refused(comp, function, "the goal is reached but the robot is not stopped");
    return 1;
}
