/* One co-simulation step of the controller FMU in one call from Python (harness/backends/fmu.py).
 *
 * The five FMI calls of a step, made through the FMU's exported functions whose addresses the
 * caller fills in: set the pose (x, y, theta), doStep from t by h, get (v, omega,
 * cross_track_error), get active_segment, get goal_reached. The calls stop at the first status
 * above Warning, as the Python calls would; the return value is the worst status of the calls
 * made. Nothing of the FMU is reimplemented here: it is driven through its FMI API only, and
 * its log messages reach the importer's logger as they would from Python.
 *
 * The FMI types are spelled out (fmi2ValueReference and fmi3ValueReference are 32-bit unsigned,
 * fmi2Boolean an int, fmi3Boolean a C99 bool) so that this file needs no FMI headers.
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef int (*Fmi2SetReal)(void *, const uint32_t *, size_t, const double *);
typedef int (*Fmi2GetReal)(void *, const uint32_t *, size_t, double *);
typedef int (*Fmi2GetInteger)(void *, const uint32_t *, size_t, int *);
typedef int (*Fmi2GetBoolean)(void *, const uint32_t *, size_t, int *);
typedef int (*Fmi2DoStep)(void *, double, double, int);

typedef int (*Fmi3SetFloat64)(void *, const uint32_t *, size_t, const double *, size_t);
typedef int (*Fmi3GetFloat64)(void *, const uint32_t *, size_t, double *, size_t);
typedef int (*Fmi3GetInt32)(void *, const uint32_t *, size_t, int32_t *, size_t);
typedef int (*Fmi3GetBoolean)(void *, const uint32_t *, size_t, bool *, size_t);
typedef int (*Fmi3DoStep)(void *, double, double, bool, bool *, bool *, bool *, double *);

/* Mirrored by FmuStep in harness/backends/fmu.py: change both together. */
typedef struct {
    void *instance;
    /* the FMU's SetReal/SetFloat64, DoStep, GetReal/GetFloat64, GetInteger/GetInt32, GetBoolean */
    void *set_pose, *do_step, *get_command, *get_active, *get_goal;
    uint32_t pose_vr[3], command_vr[3], active_vr, goal_vr;
    double h;                    /* the communication step */
    double pose[3];              /* the inputs of the next step */
    double command[3];           /* v, omega, cross_track_error after the step */
    int32_t active;              /* active_segment (0-based) after the step */
    int32_t goal;                /* goal_reached (0 or 1) after the step */
    double last_successful_time; /* FMI 3.0's doStep output */
} FmuStep;

#define WARNING 1 /* fmi2Warning, fmi3Warning */

/* `status` folded into *worst; 1 when the step may go on (status at most Warning). */
static int go_on(int status, int *worst) {
    if (status > *worst) *worst = status;
    return status <= WARNING;
}

int fmu_step_fmi2(FmuStep *s, double t) {
    int worst = 0, goal = 0;
    if (go_on(((Fmi2SetReal)s->set_pose)(s->instance, s->pose_vr, 3, s->pose), &worst) &&
        go_on(((Fmi2DoStep)s->do_step)(s->instance, t, s->h, 0), &worst) &&
        go_on(((Fmi2GetReal)s->get_command)(s->instance, s->command_vr, 3, s->command), &worst) &&
        go_on(((Fmi2GetInteger)s->get_active)(s->instance, &s->active_vr, 1, &s->active), &worst) &&
        go_on(((Fmi2GetBoolean)s->get_goal)(s->instance, &s->goal_vr, 1, &goal), &worst))
        s->goal = goal != 0;
    return worst;
}

int fmu_step_fmi3(FmuStep *s, double t) {
    int worst = 0;
    bool event_handling_needed = false, terminate_simulation = false, early_return = false, goal = false;
    if (go_on(((Fmi3SetFloat64)s->set_pose)(s->instance, s->pose_vr, 3, s->pose, 3), &worst) &&
        go_on(((Fmi3DoStep)s->do_step)(s->instance, t, s->h, false, &event_handling_needed, &terminate_simulation,
                                       &early_return, &s->last_successful_time), &worst) &&
        go_on(((Fmi3GetFloat64)s->get_command)(s->instance, s->command_vr, 3, s->command, 3), &worst) &&
        go_on(((Fmi3GetInt32)s->get_active)(s->instance, &s->active_vr, 1, &s->active, 1), &worst) &&
        go_on(((Fmi3GetBoolean)s->get_goal)(s->instance, &s->goal_vr, 1, &goal, 1), &worst))
        s->goal = goal ? 1 : 0;
    return worst;
}

/* sizeof(FmuStep) and the offsets of pose, command, active and last_successful_time: the
 * importer checks its mirror of the struct against them. */
void fmu_step_layout(size_t out[5]) {
    out[0] = sizeof(FmuStep);
    out[1] = offsetof(FmuStep, pose);
    out[2] = offsetof(FmuStep, command);
    out[3] = offsetof(FmuStep, active);
    out[4] = offsetof(FmuStep, last_successful_time);
}
