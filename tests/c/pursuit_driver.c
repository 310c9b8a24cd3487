/* A C test driver of the pursuit path followers (PurePursuit, RegulatedPurePursuit: compiled with
 * either model's staged sources) through the FMI 2.0 wrapper, run under valgrind by
 * tests/test_fmu_valgrind.py: the core on random poses, random stepping with hostile inputs and
 * step sizes (an error rolls back), Boolean parameters, corrupted serialized states,
 * instantiate/free cycles, without a leak or an invalid access. Exit code 0 when every check holds. */
#include "driver_common.h"
#include "pursuit_core.h"
#include "config.h"

static fmi2Component make(const char *name) {
    fmi2Component c = fmi2Instantiate(name, fmi2CoSimulation, INSTANTIATION_TOKEN, "", &callbacks, fmi2False, fmi2False);
    const fmi2ValueReference vr[] = {vr_wp_x + 1, vr_wp_x + 2, vr_wp_y + 2, vr_wp_x + 3, vr_wp_y + 3, vr_switch_radius};
    const fmi2Real val[] = {5.0, 5.0, 5.0, 0.0, 5.0, 0.3};
    const fmi2ValueReference nvr[] = {vr_n_waypoints};
    const fmi2Integer n[] = {4};
    if (!c) return NULL;
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK);
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
    CHECK(fmi2SetReal(c, vr, 6, val) == fmi2OK);
    CHECK(fmi2SetInteger(c, nvr, 1, n) == fmi2OK);
    CHECK(fmi2ExitInitializationMode(c) == fmi2OK);
    return c;
}

/* The commands read with status OK are finite (a failed read is no finding). */
static int finite_commands(fmi2Component a) {
    const fmi2ValueReference out_vr[] = {vr_v, vr_omega};
    fmi2Real out[2];
    if (fmi2GetReal(a, out_vr, 2, out) != fmi2OK) return 1;
    return isfinite(out[0]) && isfinite(out[1]);
}

static void core_checks(void) {
    PursuitPath path;
    PpParams pp = {0.3, 0.2, 0.6};
    RppParams rpp = {0.3, 0.2, 0.6, 0.3, 0.9, 1.5, 0, 1, 0.9, 0.25, 0.05, 0.6, 1, 0.785, 1.8, 3.2};
    PursuitState s1, s2;
    PursuitOutput out;
    double xs[4] = {0.0, 5.0, 5.0, 0.0}, ys[4] = {0.0, 0.0, 5.0, 5.0};
    double dup[3] = {0.0, 0.0, 1.0};
    int bad, i;
    CHECK(pursuit_path_build(&path, dup, dup, 3, &bad) == PURSUIT_DEGENERATE_SEGMENT && bad == 1);
    CHECK(pursuit_path_build(&path, xs, ys, 1, &bad) == PURSUIT_TOO_FEW_WAYPOINTS);
    CHECK(pursuit_path_build(&path, xs, ys, 65, &bad) == PURSUIT_TOO_MANY_WAYPOINTS);
    CHECK(pursuit_path_build(&path, xs, ys, 4, &bad) == PURSUIT_OK);
    CHECK(pp_params_check(&pp) == PURSUIT_OK && rpp_params_check(&rpp) == PURSUIT_OK);
    pursuit_state_reset(&s1);
    pursuit_state_reset(&s2);
    for (i = 0; i < 200000; i++) {
        double x = (uniform() - 0.5) * 20, y = (uniform() - 0.5) * 20, th = (uniform() - 0.5) * 20;
        rpp.use_velocity_scaled_lookahead_dist = i % 2;
        pp_step(&path, &pp, &s1, x, y, th, &out);
        CHECK(isfinite(out.omega) && out.v >= 0.0 && out.v <= pp.speed);
        CHECK(out.active_segment >= 0 && out.active_segment < path.n_segments && out.reason <= 1);
        rpp_step(&path, &rpp, &s2, x, y, th, 0.01, &out);
        CHECK(isfinite(out.omega) && out.v >= 0.0 && out.v <= rpp.speed);
        CHECK(out.active_segment >= 0 && out.active_segment < path.n_segments && out.reason <= 2);
        CHECK(s2.along >= 0.0 && s2.along <= path.lengths[s2.segment]);
        if (s1.goal_reached) pursuit_state_reset(&s1);
        if (s2.goal_reached) pursuit_state_reset(&s2);
    }
    rpp.min_lookahead_dist = 2.0; /* above max_lookahead_dist */
    CHECK(rpp_params_check(&rpp) == PURSUIT_BAD_MIN_LOOKAHEAD_DIST);
    rpp.min_lookahead_dist = 0.3;
    rpp.use_rotate_to_heading = 2;
    CHECK(rpp_params_check(&rpp) == PURSUIT_BAD_USE_ROTATE_TO_HEADING);
    pp.lookahead_dist = NAN;
    CHECK(pp_params_check(&pp) == PURSUIT_BAD_LOOKAHEAD_DIST);
}

int main(void) {
    const fmi2ValueReference in_vr[] = {vr_x, vr_y, vr_theta};
    const fmi2ValueReference out_vr[] = {vr_v, vr_omega};
    const fmi2ValueReference int_vr[] = {vr_active_segment, vr_reason};
    fmi2Real in[3], out[2];
    fmi2Integer ints[2];
    fmi2Component a, b;
    fmi2FMUstate saved = NULL;
    int i, errors = 0;
    double t = 0.0;

    core_checks();

    /* illegal call sequences and outputs set are refused with a message */
    a = fmi2Instantiate("a", fmi2CoSimulation, INSTANTIATION_TOKEN, "", &callbacks, fmi2False, fmi2False);
    CHECK(a != NULL);
    messages = 0;
    CHECK(fmi2DoStep(a, 0.0, 0.01, fmi2True) == fmi2Error && messages == 1);
    CHECK(fmi2Reset(a) == fmi2OK);
    ints[0] = 1;
    CHECK(fmi2SetInteger(a, int_vr + 1, 1, ints) == fmi2Error && messages == 2);
    fmi2FreeInstance(a);
    CHECK(fmi2Instantiate("x", fmi2CoSimulation, "{wrong}", "", &callbacks, fmi2False, fmi2False) == NULL);

    /* random stepping, NaN and huge values among the inputs, odd step sizes; an error rolls back */
    a = make("a");
    CHECK(a != NULL);
    CHECK(fmi2GetFMUstate(a, &saved) == fmi2OK);
    for (i = 0; i < 20000; i++) {
        fmi2Status s;
        double h = uniform() < 0.02 ? fabs(random_value()) : 0.01;
        in[0] = uniform() < 0.5 ? random_value() : 2.5 + uniform() - 0.5;
        in[1] = uniform() < 0.5 ? random_value() : uniform() - 0.5;
        in[2] = random_value();
        s = fmi2SetReal(a, in_vr, 3, in);
        if (s == fmi2OK) s = fmi2DoStep(a, t, h, fmi2False);
        if (s == fmi2OK) {
            CHECK(fmi2GetRealStatus(a, fmi2LastSuccessfulTime, &t) == fmi2OK);
            CHECK(fmi2GetReal(a, out_vr, 2, out) == fmi2OK);
            CHECK(isfinite(out[0]) && isfinite(out[1]));
            CHECK(fmi2GetInteger(a, int_vr, 2, ints) == fmi2OK && ints[0] >= 0 && ints[0] <= 2 && ints[1] >= 0 && ints[1] <= 2);
            CHECK(fmi2GetFMUstate(a, &saved) == fmi2OK);
            if (t > 1e6 || ints[1] == 1) { /* far in time, or at the goal: from the start again */
                CHECK(fmi2Reset(a) == fmi2OK);
                fmi2FreeInstance(a);
                a = make("a");
                t = 0.0;
                CHECK(fmi2GetFMUstate(a, &saved) == fmi2OK);
            }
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
    CHECK(fmi2GetInteger(b, int_vr, 2, ints) == fmi2OK && ints[0] <= 1);
    CHECK(fmi2Terminate(b) == fmi2OK);
    fmi2FreeInstance(b);
    fmi2FreeInstance(a);

    for (i = 0; i < 10000; i++) {
        a = make("cycle");
        fmi2FreeInstance(a);
    }
    if (failures) fprintf(stderr, "%d checks failed\n", failures);
    else printf("all checks passed (%d errors rolled back)\n", errors);
    return failures ? 1 : 0;
}
