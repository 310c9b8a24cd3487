/* The Kobuki FMU loaded the way an FMI tool loads it, with nothing of the harness: dlopen the
 * FMU's binary, look up the FMI 2.0 functions, instantiate with the resource location given,
 * hold the command (v, omega) for N doSteps of H seconds, print the outputs. Usage:
 *   kobuki_dlopen_driver BINARY.so RESOURCE_URI FIDELITY N H V OMEGA
 * Prints "x y theta x_true y_true theta_true v_true omega_true" (%.17g) and exits 0, or names the
 * failed call on stderr and exits 1 (the FMU's log messages go to stderr). Run by tests/test_kobuki_fmu.py. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, message);
}

#define LOOKUP(name) name##TYPE *name = (name##TYPE *)dlsym(lib, #name); if (!name) { fprintf(stderr, "no %s\n", #name); return 1; }
#define CALL(x) if ((x) != fmi2OK) { fprintf(stderr, "failed: %s\n", #x); return 1; }

int main(int argc, char **argv) {
    void *lib;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    /* the Kobuki's value references (its model description) */
    const fmi2ValueReference fidelity_vr[] = {20}, in_vr[] = {1, 2};
    const fmi2ValueReference out_vr[] = {10, 11, 12, 13, 14, 15, 16, 17};
    fmi2Real in[2], out[8];
    fmi2Integer fidelity;
    long i, n;
    double h;
    if (argc != 8) {
        fprintf(stderr, "usage: %s BINARY.so RESOURCE_URI FIDELITY N H V OMEGA\n", argv[0]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 1;
    }
    {
        LOOKUP(fmi2Instantiate) LOOKUP(fmi2SetupExperiment) LOOKUP(fmi2EnterInitializationMode)
        LOOKUP(fmi2ExitInitializationMode) LOOKUP(fmi2SetInteger) LOOKUP(fmi2SetReal) LOOKUP(fmi2GetReal)
        LOOKUP(fmi2DoStep) LOOKUP(fmi2Terminate) LOOKUP(fmi2FreeInstance)
        fidelity = atoi(argv[3]);
        n = atol(argv[4]);
        h = atof(argv[5]);
        in[0] = atof(argv[6]);
        in[1] = atof(argv[7]);
        c = fmi2Instantiate("driver", fmi2CoSimulation, "{4f0c7b52-9d5e-4e7a-a0a1-6b3c2d8e5f17}", argv[2], &callbacks,
                            fmi2False, fmi2False);
        if (!c) {
            fprintf(stderr, "failed: fmi2Instantiate\n");
            return 1;
        }
        CALL(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0))
        CALL(fmi2EnterInitializationMode(c))
        CALL(fmi2SetInteger(c, fidelity_vr, 1, &fidelity))
        CALL(fmi2ExitInitializationMode(c))
        for (i = 0; i < n; i++) {
            CALL(fmi2SetReal(c, in_vr, 2, in))
            CALL(fmi2DoStep(c, (double)i * h, h, fmi2True))
        }
        CALL(fmi2GetReal(c, out_vr, 8, out))
        for (i = 0; i < 8; i++) printf("%.17g%s", out[i], i < 7 ? " " : "\n");
        CALL(fmi2Terminate(c))
        fmi2FreeInstance(c);
    }
    dlclose(lib);
    return 0;
}
