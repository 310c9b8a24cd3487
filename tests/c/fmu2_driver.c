/* A C test driver of the TFL core and the FMI 2.0 wrapper, run under valgrind by
 * tests/test_fmu_valgrind.py: every path a master can take (bad inputs, illegal calls,
 * FMU state round trips, reset, two instances, instantiate/free cycles) without a leak or
 * an invalid access. Exit code 0 when every check holds. */
#include "driver_common.h"
#include "tfl_core.h"
#include "config.h"

static fmi2Component make(const char *name) {
    fmi2Component c = fmi2Instantiate(name, fmi2CoSimulation, INSTANTIATION_TOKEN, "", &callbacks, fmi2False, fmi2False);
    const fmi2ValueReference vr[] = {vr_wp_x + 1, vr_wp_x + 2, vr_wp_y + 2, vr_switch_radius};
    const fmi2Real val[] = {5.0, 5.0, 5.0, 0.3};
    const fmi2ValueReference nvr[] = {vr_n_waypoints};
    const fmi2Integer n[] = {3};
    if (!c) return NULL;
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK);
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
    CHECK(fmi2SetReal(c, vr, 4, val) == fmi2OK);
    CHECK(fmi2SetInteger(c, nvr, 1, n) == fmi2OK);
    CHECK(fmi2ExitInitializationMode(c) == fmi2OK);
    return c;
}

/* The commands read with status OK are finite (a failed read is no finding). */
static int finite_commands(fmi2Component a) {
    const fmi2ValueReference out_vr[] = {vr_v, vr_omega, vr_cross_track_error};
    fmi2Real out[3];
    if (fmi2GetReal(a, out_vr, 3, out) != fmi2OK) return 1;
    return isfinite(out[0]) && isfinite(out[1]) && isfinite(out[2]);
}

static void core_checks(void) {
    TflPath path;
    TflParams p = {2.0, 2.84, 1.0, 0.5, 3.141592653589793, TFL_CORNER_NONE, 45.0, 1.8, 3.2, 22.5};
    TflSupervisor sup;
    TflOutput out;
    double xs[3] = {0.0, 10.0, 10.0}, ys[3] = {0.0, 0.0, 10.0};
    double dup[3] = {0.0, 0.0, 1.0};
    int bad, i;
    CHECK(tfl_path_build(&path, xs, ys, 3, &bad) == TFL_OK);
    CHECK(tfl_path_build(&path, dup, dup, 3, &bad) == TFL_DUPLICATE_WAYPOINT && bad == 1);
    CHECK(tfl_path_build(&path, xs, ys, 1, &bad) == TFL_TOO_FEW_WAYPOINTS);
    CHECK(tfl_path_build(&path, xs, ys, 65, &bad) == TFL_TOO_MANY_WAYPOINTS);
    CHECK(tfl_path_build(&path, xs, ys, 3, &bad) == TFL_OK);
    CHECK(tfl_params_check(&p) == TFL_OK);
    tfl_supervisor_reset(&sup);
    for (i = 0; i < 300000; i++) {
        double x = (uniform() - 0.5) * 40, y = (uniform() - 0.5) * 40, th = (uniform() - 0.5) * 20;
        p.corner = i % TFL_CORNER_COUNT; /* every strategy, from every state the others leave */
        tfl_control_step(&path, &p, &sup, x, y, th, 0.01, &out);
        CHECK(isfinite(out.omega) && fabs(out.omega) <= p.omega_max);
        CHECK(isfinite(out.v) && out.v >= 0.0 && out.v <= p.speed);
        CHECK(out.active >= 0 && out.active < path.n_segments);
    }
    p.corner = TFL_CORNER_COUNT;
    CHECK(tfl_params_check(&p) == TFL_BAD_CORNER);
    p.corner = TFL_CORNER_ROTATE;
    p.rotate_until_deg = 50.0; /* above rotate_above_deg */
    CHECK(tfl_params_check(&p) == TFL_BAD_ROTATE_UNTIL);
    p.rotate_until_deg = 22.5;
    p.k1 = -1.0;
    CHECK(tfl_params_check(&p) == TFL_BAD_K1);
}

int main(void) {
    const fmi2ValueReference in_vr[] = {vr_x, vr_y, vr_theta};
    const fmi2ValueReference out_vr[] = {vr_v, vr_omega, vr_cross_track_error};
    const fmi2ValueReference act_vr[] = {vr_active_segment}, goal_vr[] = {vr_goal_reached};
    fmi2Real in[3], out[3];
    fmi2Integer act;
    fmi2Boolean goal;
    fmi2Component a, b;
    fmi2FMUstate saved = NULL;
    int i, errors = 0;
    double t = 0.0;

    core_checks();

    /* illegal call sequences are refused with a message */
    a = fmi2Instantiate("a", fmi2CoSimulation, INSTANTIATION_TOKEN, "", &callbacks, fmi2False, fmi2False);
    CHECK(a != NULL);
    messages = 0;
    CHECK(fmi2DoStep(a, 0.0, 0.01, fmi2True) == fmi2Error && messages == 1);
    CHECK(fmi2Reset(a) == fmi2OK);
    fmi2FreeInstance(a);
    CHECK(fmi2Instantiate("x", fmi2CoSimulation, "{wrong}", "", &callbacks, fmi2False, fmi2False) == NULL);
    CHECK(fmi2Instantiate("x", fmi2ModelExchange, INSTANTIATION_TOKEN, "", &callbacks, fmi2False, fmi2False) == NULL);

    /* random stepping, NaN and huge values among the inputs; an error rolls back */
    a = make("a");
    CHECK(a != NULL);
    CHECK(fmi2GetFMUstate(a, &saved) == fmi2OK);
    for (i = 0; i < 20000; i++) {
        fmi2Status s;
        in[0] = random_value(); in[1] = random_value(); in[2] = random_value();
        s = fmi2SetReal(a, in_vr, 3, in);
        if (s == fmi2OK) s = fmi2DoStep(a, t, 0.01, fmi2False);
        if (s == fmi2OK) {
            t += 0.01;
            CHECK(fmi2GetReal(a, out_vr, 3, out) == fmi2OK);
            CHECK(isfinite(out[0]) && isfinite(out[1]) && isfinite(out[2]));
            CHECK(fmi2GetInteger(a, act_vr, 1, &act) == fmi2OK && act >= 0 && act <= 1); /* 0-based */
            CHECK(fmi2GetBoolean(a, goal_vr, 1, &goal) == fmi2OK);
            CHECK(fmi2GetFMUstate(a, &saved) == fmi2OK);
        } else {
            errors++;
            roll_back(a, saved, &t);
        }
    }
    CHECK(errors > 0);
    state_round_trips(a, &saved, finite_commands);

    /* two instances do not share state */
    b = make("b");
    in[0] = 4.9; in[1] = 0.0; in[2] = 0.0;
    CHECK(fmi2SetReal(b, in_vr, 3, in) == fmi2OK);
    CHECK(fmi2DoStep(b, 0.0, 0.01, fmi2False) == fmi2OK);
    CHECK(fmi2GetInteger(b, act_vr, 1, &act) == fmi2OK && act == 1);
    CHECK(fmi2Terminate(b) == fmi2OK);
    fmi2FreeInstance(b);
    fmi2FreeInstance(a);

    /* unsupported functions log and return an error */
    a = make("a");
    messages = 0;
    CHECK(fmi2GetDirectionalDerivative(a, NULL, 0, NULL, 0, NULL, NULL) == fmi2Error && messages == 1);
    CHECK(fmi2SetTime(a, 0.0) == fmi2Error);
    fmi2FreeInstance(a);

    for (i = 0; i < 10000; i++) {
        a = make("cycle");
        fmi2FreeInstance(a);
    }
    if (failures) fprintf(stderr, "%d checks failed\n", failures);
    else printf("all checks passed (%d errors rolled back)\n", errors);
    return failures ? 1 : 0;
}
