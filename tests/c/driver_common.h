/* What the C test drivers of the FMUs share (tests/c/fmu2_driver.c, unicycle_driver.c, run under valgrind by
 * tests/test_fmu_valgrind.py): the checks' counter, a logger counting messages, a
 * deterministic random source with hostile values, and corrupted serialized states. */
#ifndef DRIVER_COMMON_H
#define DRIVER_COMMON_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

static int failures = 0;
static int messages = 0;
#define CHECK(cond) do { if (!(cond)) { fprintf(stderr, "line %d: check failed: %s\n", __LINE__, #cond); failures++; } } while (0)

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)name; (void)status; (void)category;
    if (message && *message) messages++;
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static unsigned long long rng = 88172645463325252ULL;
static double uniform(void) { rng ^= rng << 13; rng ^= rng >> 7; rng ^= rng << 17; return (double)(rng >> 11) / 9007199254740992.0; }

static double random_value(void) {
    double u = uniform();
    if (u < 0.02) return NAN;
    if (u < 0.04) return u < 0.03 ? INFINITY : -INFINITY;
    if (u < 0.06) return (uniform() - 0.5) * 1e308;
    return (uniform() - 0.5) * 20.0;
}

/* After a refused step: `a` back to the last good step's state `saved`, *t its time. */
static void roll_back(fmi2Component a, fmi2FMUstate saved, double *t) {
    CHECK(fmi2SetFMUstate(a, saved) == fmi2OK);
    CHECK(fmi2GetRealStatus(a, fmi2LastSuccessfulTime, t) == fmi2OK);
}

/* `n` corruptions of the serialized state `bytes` (a double or an int written at random, half the
 * time into its first or last 64 bytes: the instance state, the model's last fields), each
 * deserialized into `a`; one accepted is set and `finite_outputs(a)` must hold. Returns how many
 * were refused. */
static int corrupted_states(fmi2Component a, const char *bytes, size_t size, int n, int (*finite_outputs)(fmi2Component)) {
    char *bad = (char *)malloc(size);
    size_t at;
    int k, refused = 0;
    for (k = 0; k < n; k++) {
        fmi2FMUstate other = NULL;
        memcpy(bad, bytes, size);
        at = (size_t)(uniform() * (double)(size - 8));
        if (uniform() < 0.5) at = uniform() < 0.5 ? at % 64 : size - 8 - at % 64;
        if (uniform() < 0.5) { double v = random_value(); memcpy(bad + at, &v, sizeof v); }
        else { int v = (int)((uniform() - 0.5) * 4e6); memcpy(bad + at, &v, sizeof v); }
        if (fmi2DeSerializeFMUstate(a, bad, size, &other) != fmi2OK) { refused++; continue; }
        if (fmi2SetFMUstate(a, other) == fmi2OK) CHECK(finite_outputs(a));
        CHECK(fmi2FreeFMUstate(a, &other) == fmi2OK);
    }
    free(bad);
    return refused;
}

/* The saved state `*saved` of `a` (freed here): its size, serialized, deserialized and set back,
a buffer one byte short refused, then 2000 corrupted copies (corrupted_states), some refused. */
static void state_round_trips(fmi2Component a, fmi2FMUstate *saved, int (*finite_outputs)(fmi2Component)) {
    fmi2FMUstate copy = NULL;
    size_t size = 0;
    char *bytes;
    CHECK(fmi2SerializedFMUstateSize(a, *saved, &size) == fmi2OK && size > 0);
    bytes = (char *)malloc(size);
    CHECK(fmi2SerializeFMUstate(a, *saved, bytes, size) == fmi2OK);
    CHECK(fmi2DeSerializeFMUstate(a, bytes, size, &copy) == fmi2OK);
    CHECK(fmi2SetFMUstate(a, copy) == fmi2OK);
    CHECK(fmi2DeSerializeFMUstate(a, bytes, size - 1, &copy) == fmi2Error);
    /* corrupted states, field by field and at random: refused (or harmless), never read out of bounds */
    CHECK(corrupted_states(a, bytes, size, 2000, finite_outputs) > 0);
    CHECK(fmi2SetFMUstate(a, copy) == fmi2OK);
    free(bytes);
    CHECK(fmi2FreeFMUstate(a, &copy) == fmi2OK && copy == NULL);
    CHECK(fmi2FreeFMUstate(a, saved) == fmi2OK && *saved == NULL);
}

#endif /* DRIVER_COMMON_H */
