/* Unicycle's variables and step: the exact arc of tfl_unicycle_step over each step. */
#include "model.h"

void model_defaults(ModelData *m) {
    m->v = 0.0;
    m->omega = 0.0;
    m->x0 = 0.0;
    m->y0 = 0.0;
    m->theta0 = 0.0;
    m->x = 0.0;
    m->y = 0.0;
    m->theta = 0.0;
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

Status model_exit_initialization(ModelInstance *comp) {
    ModelData *m = &comp->s.data;
    m->x = m->x0;
    m->y = m->y0;
    m->theta = m->theta0;
    return OK;
}

Status model_do_step(ModelInstance *comp, double h) {
    ModelData *m = &comp->s.data;
    double x = m->x, y = m->y, theta = m->theta;
    tfl_unicycle_step(&x, &y, &theta, m->v, m->omega, h);
    if (!(x - x == 0.0 && y - y == 0.0 && theta - theta == 0.0)) {
        log_error(comp, "the pose after the step is not finite (x = %g, y = %g, theta = %g)", x, y, theta);
        return Error;
    }
    m->x = x;
    m->y = y;
    m->theta = theta;
    return OK;
}

Status model_get_float64(ModelInstance *comp, unsigned vr, double values[], size_t n_values, size_t *index) {
    ModelData *m = &comp->s.data;
    double value;
    if (*index >= n_values) return unknown(comp, "Real/Float64 (array full)", vr);
    switch (vr) {
    case vr_time: value = comp->s.time; break;
    case vr_v: value = m->v; break;
    case vr_omega: value = m->omega; break;
    case vr_x: value = comp->s.state == InitializationMode ? m->x0 : m->x; break;
    case vr_y: value = comp->s.state == InitializationMode ? m->y0 : m->y; break;
    case vr_theta: value = comp->s.state == InitializationMode ? m->theta0 : m->theta; break;
    case vr_x0: value = m->x0; break;
    case vr_y0: value = m->y0; break;
    case vr_theta0: value = m->theta0; break;
    default: return unknown(comp, "Real/Float64", vr);
    }
    values[(*index)++] = value;
    return OK;
}

static Status set(ModelInstance *comp, const char *name, int parameter, double *target, double value) {
    if (!(parameter ? settable_parameter(comp, name) : settable_input(comp, name))) return Error;
    if (!finite_value(comp, name, value)) return Error;
    *target = value;
    return OK;
}

Status model_set_float64(ModelInstance *comp, unsigned vr, const double values[], size_t n_values, size_t *index) {
    ModelData *m = &comp->s.data;
    double value;
    if (*index >= n_values) return unknown(comp, "Real/Float64 (array exhausted)", vr);
    value = values[(*index)++];
    switch (vr) {
    case vr_v: return set(comp, "v", 0, &m->v, value);
    case vr_omega: return set(comp, "omega", 0, &m->omega, value);
    case vr_x0: return set(comp, "x0", 1, &m->x0, value);
    case vr_y0: return set(comp, "y0", 1, &m->y0, value);
    case vr_theta0: return set(comp, "theta0", 1, &m->theta0, value);
    case vr_time: case vr_x: case vr_y: case vr_theta:
        log_error(comp, "value reference %u is not settable: it is the independent variable or an output", vr);
        return Error;
    default: return unknown(comp, "Real/Float64", vr);
    }
}

Status model_get_int32(ModelInstance *comp, unsigned vr, int values[], size_t n_values, size_t *index) {
    (void)values; (void)n_values; (void)index;
    return unknown(comp, "Integer/Int32", vr);
}

Status model_set_int32(ModelInstance *comp, unsigned vr, const int values[], size_t n_values, size_t *index) {
    (void)values; (void)n_values; (void)index;
    return unknown(comp, "Integer/Int32", vr);
}

Status model_get_boolean(ModelInstance *comp, unsigned vr, int values[], size_t n_values, size_t *index) {
    (void)values; (void)n_values; (void)index;
    return unknown(comp, "Boolean", vr);
}

Status model_set_boolean(ModelInstance *comp, unsigned vr, const int values[], size_t n_values, size_t *index) {
    (void)values; (void)n_values; (void)index;
    return unknown(comp, "Boolean", vr);
}

int model_state_valid(ModelInstance *comp, const char *function, const InstanceState *s) {
    const ModelData *m = &s->data;
    const double all[] = {m->v, m->omega, m->x, m->y, m->theta, m->x0, m->y0, m->theta0};
    size_t i;
    for (i = 0; i < sizeof all / sizeof all[0]; i++) {
        if (!(all[i] - all[i] == 0.0)) {
            log_error(comp, "%s: the FMU state is not one this FMU can be in: a variable is not finite", function);
            return 0;
        }
    }
    return 1;
}
