/* A C test driver of the Unicycle plant FMU through the FMI 2.0 wrapper, run under valgrind by
 * tests/test_fmu_valgrind.py: random steps with hostile commands and step sizes (an error rolls
 * back), the time at the ends of the range, corrupted serialized states, instantiate/free
 * cycles, without a leak or an invalid access. Exit code 0 when every check holds. */
#include "driver_common.h"
#include "config.h"

static fmi2Component make(const char *name, double start) {
    fmi2Component c = fmi2Instantiate(name, fmi2CoSimulation, INSTANTIATION_TOKEN, "", &callbacks, fmi2False, fmi2False);
    const fmi2ValueReference vr[] = {vr_x0, vr_y0, vr_theta0};
    const fmi2Real val[] = {1.0, -2.0, 0.5};
    if (!c) return NULL;
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, start, fmi2False, 0.0) == fmi2OK);
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
    CHECK(fmi2SetReal(c, vr, 3, val) == fmi2OK);
    CHECK(fmi2ExitInitializationMode(c) == fmi2OK);
    return c;
}

static int finite_all(const double *v, int n) {
    int i;
    for (i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static const fmi2ValueReference all_vr[] = {vr_time, vr_v, vr_omega, vr_x, vr_y, vr_theta, vr_x0, vr_y0, vr_theta0};

/* Every variable read with status OK is finite (a failed read is no finding). */
static int finite_variables(fmi2Component a) {
    fmi2Real all[9];
    return fmi2GetReal(a, all_vr, 9, all) != fmi2OK || finite_all(all, 9);
}

int main(void) {
    const fmi2ValueReference in_vr[] = {vr_v, vr_omega};
    fmi2Real in[2], all[9], last;
    fmi2Component a, b;
    fmi2FMUstate saved = NULL, initial = NULL;
    int i, errors = 0;
    double t = 0.0;

    /* illegal call sequences and bad values are refused with a message */
    a = fmi2Instantiate("a", fmi2CoSimulation, INSTANTIATION_TOKEN, "", &callbacks, fmi2False, fmi2False);
    CHECK(a != NULL);
    messages = 0;
    CHECK(fmi2DoStep(a, 0.0, 0.01, fmi2True) == fmi2Error && messages == 1);
    CHECK(fmi2Reset(a) == fmi2OK);
    in[0] = NAN;
    CHECK(fmi2SetReal(a, in_vr, 1, in) == fmi2Error && messages == 2);
    fmi2FreeInstance(a);
    CHECK(fmi2Instantiate("x", fmi2CoSimulation, "{wrong}", "", &callbacks, fmi2False, fmi2False) == NULL);

    /* the time at the end of the range: the step count's arithmetic never makes it infinite */
    a = make("a", -1e308);
    CHECK(fmi2DoStep(a, -1e308, 1e308, fmi2True) == fmi2OK);
    CHECK(fmi2DoStep(a, 0.0, 1e308, fmi2True) == fmi2OK);
    CHECK(fmi2GetRealStatus(a, fmi2LastSuccessfulTime, &last) == fmi2OK && last == 1e308);
    CHECK(fmi2DoStep(a, 1e308, 1e308, fmi2True) == fmi2Error);
    fmi2FreeInstance(a);

    /* random stepping, NaN and huge commands and step sizes; an error rolls back */
    a = make("a", 0.0);
    CHECK(a != NULL);
    CHECK(fmi2GetFMUstate(a, &initial) == fmi2OK);
    CHECK(fmi2GetFMUstate(a, &saved) == fmi2OK);
    for (i = 0; i < 20000; i++) {
        fmi2Status s;
        double h = uniform() < 0.05 ? random_value() : 0.01;
        in[0] = random_value(); in[1] = random_value();
        s = fmi2SetReal(a, in_vr, 2, in);
        if (s == fmi2OK) s = fmi2DoStep(a, t, h, fmi2False);
        if (s == fmi2OK) {
            CHECK(fmi2GetReal(a, all_vr, 9, all) == fmi2OK);
            CHECK(finite_all(all, 9));
            t = all[0];
            if (t > 1e6) { /* a huge step: steps of 0.01 no longer move the time, start again */
                CHECK(fmi2SetFMUstate(a, initial) == fmi2OK);
                t = 0.0;
            }
            CHECK(fmi2GetFMUstate(a, &saved) == fmi2OK);
        } else {
            errors++;
            roll_back(a, saved, &t);
        }
    }
    CHECK(errors > 0);
    state_round_trips(a, &saved, finite_variables);
    CHECK(fmi2FreeFMUstate(a, &initial) == fmi2OK);

    /* two instances do not share state */
    {
        fmi2Real before[9], after[9];
        CHECK(fmi2GetReal(a, all_vr, 9, before) == fmi2OK);
        b = make("b", 0.0);
        in[0] = 1.0; in[1] = 0.0;
        CHECK(fmi2SetReal(b, in_vr, 2, in) == fmi2OK);
        CHECK(fmi2DoStep(b, 0.0, 0.5, fmi2False) == fmi2OK);
        CHECK(fmi2GetReal(b, all_vr, 9, all) == fmi2OK && all[3] == 1.0 + 0.5 * cos(0.5));
        CHECK(fmi2GetReal(a, all_vr, 9, after) == fmi2OK && memcmp(before, after, sizeof before) == 0);
    }
    CHECK(fmi2Terminate(b) == fmi2OK);
    fmi2FreeInstance(b);
    fmi2FreeInstance(a);

    for (i = 0; i < 10000; i++) {
        a = make("cycle", 0.0);
        fmi2FreeInstance(a);
    }
    if (failures) fprintf(stderr, "%d checks failed\n", failures);
    else printf("all checks passed (%d errors rolled back)\n", errors);
    return failures ? 1 : 0;
}
