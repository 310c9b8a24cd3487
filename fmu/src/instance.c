/* Model-independent helpers shared by the FMI 2.0 and FMI 3.0 wrappers. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "model.h"

static void emit(ModelInstance *comp, Status status, const char *category, const char *format, va_list args) {
    char buffer[512];
    char *p;
    if (!comp || !comp->log) return;
    vsnprintf(buffer, sizeof buffer, format, args);
    for (p = buffer; *p; p++)
        if (*p == '%') *p = ' '; /* never let an FMI 2.0 logger see a format directive */
    comp->log(comp, status, category, buffer);
}

void logError(ModelInstance *comp, const char *format, ...) {
    va_list args;
    va_start(args, format);
    emit(comp, Error, "logStatusError", format, args);
    va_end(args);
}

void logEvent(ModelInstance *comp, const char *format, ...) {
    va_list args;
    if (!comp || !comp->loggingOn) return;
    va_start(args, format);
    emit(comp, OK, "logEvents", format, args);
    va_end(args);
}

const char *stateName(ModelState state) {
    switch (state) {
    case StartAndEnd: return "StartAndEnd";
    case Instantiated: return "Instantiated";
    case InitializationMode: return "InitializationMode";
    case StepMode: return "StepMode";
    case Terminated: return "Terminated";
    case ModelError: return "Error";
    default: return "unknown";
    }
}

int settable_parameter(ModelInstance *comp, const char *name) {
    if (comp->s.state & (Instantiated | InitializationMode)) return 1;
    logError(comp, "%s is a fixed parameter: expected state Instantiated or InitializationMode but was %s",
             name, stateName(comp->s.state));
    return 0;
}

int settable_input(ModelInstance *comp, const char *name) {
    if (comp->s.state & (Instantiated | InitializationMode | StepMode)) return 1;
    logError(comp, "%s is an input: expected state Instantiated, InitializationMode or StepMode but was %s",
             name, stateName(comp->s.state));
    return 0;
}

int finite_value(ModelInstance *comp, const char *name, double value) {
    if (value - value == 0.0) return 1;
    logError(comp, "%s: expected a finite number but got %g", name, value);
    return 0;
}

const char *describeMask(int mask, char *buffer, size_t size) {
    static const ModelState all[] = {StartAndEnd, Instantiated, InitializationMode, StepMode, Terminated, ModelError};
    size_t i, used = 0;
    buffer[0] = '\0';
    for (i = 0; i < sizeof all / sizeof all[0]; i++) {
        if (mask & all[i]) {
            int n = snprintf(buffer + used, size - used, "%s%s", used ? " or " : "", stateName(all[i]));
            if (n < 0 || (size_t)n >= size - used) break;
            used += (size_t)n;
        }
    }
    return buffer;
}

int checkState(ModelInstance *comp, const char *function, int mask) {
    char expected[128];
    if (comp->s.state & mask) return 1;
    logError(comp, "%s: illegal call sequence: expected state %s but was %s", function,
             describeMask(mask, expected, sizeof expected), stateName(comp->s.state));
    comp->s.state = ModelError;
    return 0;
}

/* ---------------------------------------------------------------- FMU state */

SavedState *fmu_state_valid(ModelInstance *comp, const char *function, const void *state) {
    const SavedState *saved = (const SavedState *)state;
    if (!saved || saved->magic != FMU_STATE_MAGIC || saved->size != sizeof(SavedState)) {
        logError(comp, "%s: expected an FMU state of this FMU but got %s", function, saved ? "something else" : "NULL");
        return NULL;
    }
    return (SavedState *)saved;
}

int fmu_state_get(ModelInstance *comp, const char *function, void **state) {
    SavedState *saved;
    if (!state) {
        logError(comp, "%s: expected a pointer to an FMU state but got NULL", function);
        return 0;
    }
    saved = *state ? (SavedState *)*state : (SavedState *)calloc(1, sizeof(SavedState));
    if (!saved) {
        logError(comp, "%s: out of memory", function);
        return 0;
    }
    saved->magic = FMU_STATE_MAGIC;
    saved->size = sizeof(SavedState);
    saved->s = comp->s;
    *state = saved;
    return 1;
}

int fmu_state_set(ModelInstance *comp, const char *function, const void *state) {
    const SavedState *saved = fmu_state_valid(comp, function, state);
    if (!saved) return 0;
    comp->s = saved->s;
    return 1;
}

int fmu_state_free(ModelInstance *comp, const char *function, void **state) {
    if (!state) return 1;
    if (*state && !fmu_state_valid(comp, function, *state)) return 0;
    free(*state);
    *state = NULL;
    return 1;
}

int fmu_state_size(ModelInstance *comp, const char *function, const void *state, size_t *size) {
    if (!fmu_state_valid(comp, function, state) || !size) return 0;
    *size = sizeof(SavedState);
    return 1;
}

int fmu_state_serialize(ModelInstance *comp, const char *function, const void *state, void *buffer, size_t size) {
    if (!fmu_state_valid(comp, function, state) || !buffer) return 0;
    if (size != sizeof(SavedState)) {
        logError(comp, "%s: expected a buffer of %zu bytes but got %zu", function, sizeof(SavedState), size);
        return 0;
    }
    memcpy(buffer, state, sizeof(SavedState));
    return 1;
}

int fmu_state_deserialize(ModelInstance *comp, const char *function, const void *buffer, size_t size, void **state) {
    SavedState copy;
    if (!buffer || !state || size != sizeof(SavedState)) {
        logError(comp, "%s: expected %zu bytes of a serialized state but got %zu", function, sizeof(SavedState), size);
        return 0;
    }
    memcpy(&copy, buffer, sizeof copy);
    if (!fmu_state_valid(comp, function, &copy)) return 0;
    if (*state && !fmu_state_valid(comp, function, *state)) return 0;
    if (!*state) *state = calloc(1, sizeof(SavedState));
    if (!*state) {
        logError(comp, "%s: out of memory", function);
        return 0;
    }
    memcpy(*state, &copy, sizeof copy);
    return 1;
}
