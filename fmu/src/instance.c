/* Model-independent helpers shared by the FMI 2.0 and FMI 3.0 wrappers. */
#include <math.h>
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

void log_error(ModelInstance *comp, const char *format, ...) {
    va_list args;
    va_start(args, format);
    emit(comp, Error, "logStatusError", format, args);
    va_end(args);
}

void log_event(ModelInstance *comp, const char *format, ...) {
    va_list args;
    if (!comp || !comp->logging_on) return;
    va_start(args, format);
    emit(comp, OK, "logEvents", format, args);
    va_end(args);
}

const char *state_name(ModelState state) {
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
    log_error(comp, "%s is a fixed parameter: expected state Instantiated or InitializationMode but was %s",
             name, state_name(comp->s.state));
    return 0;
}

int settable_input(ModelInstance *comp, const char *name) {
    if (comp->s.state & (Instantiated | InitializationMode | StepMode)) return 1;
    log_error(comp, "%s is an input: expected state Instantiated, InitializationMode or StepMode but was %s",
             name, state_name(comp->s.state));
    return 0;
}

int finite_value(ModelInstance *comp, const char *name, double value) {
    if (value - value == 0.0) return 1;
    log_error(comp, "%s: expected a finite number but got %g", name, value);
    return 0;
}

const char *describe_mask(int mask, char *buffer, size_t size) {
    static const ModelState all[] = {StartAndEnd, Instantiated, InitializationMode, StepMode, Terminated, ModelError};
    size_t i, used = 0;
    buffer[0] = '\0';
    for (i = 0; i < sizeof all / sizeof all[0]; i++) {
        if (mask & all[i]) {
            int n = snprintf(buffer + used, size - used, "%s%s", used ? " or " : "", state_name(all[i]));
            if (n < 0 || (size_t)n >= size - used) break;
            used += (size_t)n;
        }
    }
    return buffer;
}

int check_state(ModelInstance *comp, const char *function, int mask) {
    char expected[128];
    if (comp->s.state & mask) return 1;
    log_error(comp, "%s: illegal call sequence: expected state %s but was %s", function,
             describe_mask(mask, expected, sizeof expected), state_name(comp->s.state));
    comp->s.state = ModelError;
    return 0;
}

int check_arrays(ModelInstance *comp, const char *function, size_t n, const void *vr, const void *value) {
    if (n > 0 && (!vr || !value)) {
        log_error(comp, "%s: expected value reference and value arrays but got NULL", function);
        return 0;
    }
    return 1;
}

/* ---------------------------------------------------------------- version-neutral FMI functions */

int instance_set_debug_logging(ModelInstance *comp, const char *function, int logging_on, size_t n_categories,
                               const char *const categories[]) {
    size_t i;
    for (i = 0; i < n_categories; i++) {
        if (!categories || !categories[i] ||
            (strcmp(categories[i], "logEvents") != 0 && strcmp(categories[i], "logStatusError") != 0)) {
            log_error(comp, "%s: expected category logEvents or logStatusError but got %s", function,
                     categories && categories[i] ? categories[i] : "NULL");
            return 0;
        }
    }
    comp->logging_on = logging_on ? 1 : 0;
    return 1;
}

void instance_reset(ModelInstance *comp) {
    comp->s.state = Instantiated;
    comp->s.start_time = 0.0;
    comp->s.time = 0.0;
    comp->s.step_start = 0.0;
    comp->s.step_size = 0.0;
    comp->s.steps = 0;
    model_defaults(&comp->s.data);
}

/* 1 when t + h is finite and later than t; else logs (the time would overflow, or not move). */
static int time_advances(ModelInstance *comp, const char *function, double t, double h) {
    double next = t + h;
    if (!(next - next == 0.0)) {
        log_error(comp, "%s: the time would overflow: %.17g + %.17g is not finite", function, t, h);
        return 0;
    }
    if (!(next > t)) {
        log_error(comp, "%s: communicationStepSize %.17g is below the resolution of the time %.17g", function, h, t);
        return 0;
    }
    return 1;
}

Status instance_do_step(ModelInstance *comp, const char *function, double t, double h) {
    Status status;
    double start, next;
    unsigned long long n;
    if (!(h > 0.0) || !(h - h == 0.0)) {
        log_error(comp, "%s: expected a finite communicationStepSize > 0 but got %g", function, h);
        return Error;
    }
    if (!time_advances(comp, function, t, h)) return Error;
    if (!(fabs(t - comp->s.time) <= 1e-9 * (1.0 + fabs(comp->s.time)))) {
        log_error(comp, "%s: expected currentCommunicationPoint = %.17g (the instance's time) but got %.17g", function,
                 comp->s.time, t);
        return Error;
    }
    /* The time after the step, counted in steps: step_start + n * h. The count restarts at the
     * instance's time on the first step, on a new step size, and where the count's arithmetic
     * would overflow or not move though time + h does not (n * h beyond the range from a start
     * near -1e308: the count's time would be infinite with status OK). */
    start = comp->s.step_start;
    n = comp->s.steps + 1;
    if (comp->s.steps == 0 || h != comp->s.step_size) { /* the first step, or a new step size */
        start = comp->s.time;
        n = 1;
    }
    next = start + (double)n * h;
    if (!(next - next == 0.0) || !(next > comp->s.time)) {
        if (!time_advances(comp, function, comp->s.time, h)) return Error;
        start = comp->s.time;
        n = 1;
        next = start + h;
    }
    status = model_do_step(comp, h);
    if (status <= Warning) {
        comp->s.step_start = start;
        comp->s.step_size = h;
        comp->s.steps = n;
        comp->s.time = next;
    }
    return status;
}

int instance_prepare(ModelInstance *logger, const char *function, const char *instance_name, LogFunction log,
                     void (*log_callback)(void), void *environment) {
    memset(logger, 0, sizeof *logger);
    logger->instance_name = (char *)(instance_name ? instance_name : "?");
    logger->log = log;
    logger->log_callback = log_callback;
    logger->environment = environment;
    if (!instance_name || !*instance_name) {
        log_error(logger, "%s: expected a non-empty instance name", function);
        return 0;
    }
    return 1;
}

int instance_check_token(ModelInstance *logger, const char *function, const char *what, const char *token) {
    if (token && strcmp(token, INSTANTIATION_TOKEN) == 0) return 1;
    log_error(logger, "%s: expected %s %s but got %s", function, what, INSTANTIATION_TOKEN, token ? token : "NULL");
    return 0;
}

ModelInstance *instance_new(ModelInstance *logger, const char *function, const char *instance_name,
                            int fmi_version, int logging_on) {
    ModelInstance *comp = (ModelInstance *)calloc(1, sizeof(ModelInstance));
    if (comp) comp->instance_name = (char *)malloc(strlen(instance_name) + 1);
    if (!comp || !comp->instance_name) {
        free(comp);
        log_error(logger, "%s: out of memory", function);
        return NULL;
    }
    strcpy(comp->instance_name, instance_name);
    comp->fmi_version = fmi_version;
    comp->logging_on = logging_on ? 1 : 0;
    comp->log = logger->log;
    comp->log_callback = logger->log_callback;
    comp->environment = logger->environment;
    instance_reset(comp);
    comp->magic = INSTANCE_MAGIC;
    log_event(comp, "%s: instance %s of %s", function, instance_name, MODEL_IDENTIFIER_STRING);
    return comp;
}

ModelInstance *instance_of(void *c) {
    ModelInstance *comp = (ModelInstance *)c;
    return comp && comp->magic == INSTANCE_MAGIC ? comp : NULL;
}

void instance_free(void *c) {
    ModelInstance *comp = instance_of(c);
    if (!comp) return;
    *(volatile unsigned *)&comp->magic = 0; /* volatile: a store before free() is otherwise dropped */
#ifdef MODEL_OWNS_RESOURCES
    model_close(comp);
#endif
    free(comp->instance_name);
    comp->instance_name = NULL;
    free(comp);
}

static int hex_digit(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

int resource_path_from_uri(const char *uri, char *path, size_t size) {
    const char *p;
    size_t n = 0;
    if (!uri || strncmp(uri, "file:", 5) != 0) {
        snprintf(path, size, "expected a file URI (file:///...) but got %s", uri ? uri : "NULL");
        return 0;
    }
    p = uri + 5;
    if (strncmp(p, "//", 2) == 0 && p[2] != '/') { /* file://authority/path: only the local host */
        p += 2;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
        else {
            snprintf(path, size, "expected a file URI of this host (file:///... or file://localhost/...) but got %s", uri);
            return 0;
        }
    }
    while (p[0] == '/' && p[1] == '/') p++; /* file:///p and the four-slash file:////p: one leading slash */
    if (*p != '/') {
        snprintf(path, size, "expected an absolute path in the file URI but got %s", uri);
        return 0;
    }
#ifdef _WIN32
    if (p[1] && p[2] == ':') p++; /* file:///C:/... */
#endif
    for (; *p && *p != '?' && *p != '#'; p++) {
        char c = *p;
        if (c == '%') {
            int hi = hex_digit(p[1]), lo = hi < 0 ? -1 : hex_digit(p[2]);
            if (hi < 0 || lo < 0) {
                snprintf(path, size, "the file URI %s has a malformed percent-encoding", uri);
                return 0;
            }
            c = (char)(hi * 16 + lo);
            if (c == '\0') {
                snprintf(path, size, "the file URI %s encodes a NUL byte", uri);
                return 0;
            }
            p += 2;
        }
        if (n + 1 >= size) {
            snprintf(path, size, "the file URI is too long");
            return 0;
        }
        path[n++] = c;
    }
    while (n > 1 && path[n - 1] == '/') n--; /* no trailing separator */
    path[n] = '\0';
    return 1;
}

ModelInstance *instance_open(ModelInstance *comp, const char *function, const char *location, int is_uri) {
#ifdef MODEL_OWNS_RESOURCES
    char dir[4096];
    size_t n;
    if (!comp) return NULL;
    if (is_uri) {
        if (!resource_path_from_uri(location, dir, sizeof dir)) {
            log_error(comp, "%s: fmuResourceLocation: %s", function, dir);
            instance_free(comp);
            return NULL;
        }
    } else {
        if (!location || !*location) {
            log_error(comp, "%s: expected a resourcePath (the FMU's resources folder) but got %s", function,
                     location ? "an empty string" : "NULL");
            instance_free(comp);
            return NULL;
        }
        n = strlen(location);
        if (n >= sizeof dir) {
            log_error(comp, "%s: the resourcePath is too long", function);
            instance_free(comp);
            return NULL;
        }
        memcpy(dir, location, n + 1);
        while (n > 1 && (dir[n - 1] == '/' || dir[n - 1] == '\\')) dir[--n] = '\0';
    }
    if (!model_open(comp, function, dir)) {
        instance_free(comp);
        return NULL;
    }
#else
    (void)function; (void)location; (void)is_uri;
#endif
    return comp;
}

/* ---------------------------------------------------------------- FMU state */

static int finite_number(double value) { return value - value == 0.0; }

/* The instance-level fields of a saved state (its FMI state and times), then the model's. */
static int instance_state_valid(ModelInstance *comp, const char *function, const InstanceState *s) {
    switch (s->state) {
    case Instantiated: case InitializationMode: case StepMode: case Terminated: case ModelError: break;
    default:
        log_error(comp, "%s: the FMU state holds no valid instance state (%d)", function, (int)s->state);
        return 0;
    }
    if (!finite_number(s->time) || !finite_number(s->start_time) || s->time < s->start_time) {
        log_error(comp, "%s: the FMU state's time %g (start %g) is not a finite time after the start", function, s->time,
                 s->start_time);
        return 0;
    }
    /* The step count: time = step_start + steps * step_size, from a start within [start_time, time]. */
    if (s->steps > 0 && (!finite_number(s->step_start) || !(s->step_size > 0.0) || !finite_number(s->step_size) ||
                         s->step_start < s->start_time || s->step_start + (double)s->steps * s->step_size != s->time)) {
        log_error(comp, "%s: the FMU state's step count (%llu steps of %g from %g) does not give its time %g", function,
                 s->steps, s->step_size, s->step_start, s->time);
        return 0;
    }
    return model_state_valid(comp, function, s);
}

SavedState *fmu_state_valid(ModelInstance *comp, const char *function, const void *state) {
    const SavedState *saved = (const SavedState *)state;
    if (!saved || saved->magic != FMU_STATE_MAGIC || saved->size != sizeof(SavedState)) {
        log_error(comp, "%s: expected an FMU state of this FMU but got %s", function, saved ? "something else" : "NULL");
        return NULL;
    }
    return (SavedState *)saved;
}

int fmu_state_get(ModelInstance *comp, const char *function, void **state) {
    SavedState *saved;
    if (!state) {
        log_error(comp, "%s: expected a pointer to an FMU state but got NULL", function);
        return 0;
    }
    saved = *state ? (SavedState *)*state : (SavedState *)calloc(1, sizeof(SavedState));
    if (!saved) {
        log_error(comp, "%s: out of memory", function);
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
    if (!saved || !instance_state_valid(comp, function, &saved->s)) return 0;
#ifdef MODEL_OWNS_RESOURCES
    if (!model_state_load(comp, function, &saved->s)) return 0;
#endif
    comp->s = saved->s;
    return 1;
}

int fmu_state_free(ModelInstance *comp, const char *function, void **state) {
    if (!state) return 1;
    if (*state && !fmu_state_valid(comp, function, *state)) return 0;
    if (*state) *(volatile unsigned *)&((SavedState *)*state)->magic = 0; /* a second free of a copy is refused */
    free(*state);
    *state = NULL;
    return 1;
}

int fmu_state_size(ModelInstance *comp, const char *function, const void *state, size_t *size) {
    if (!fmu_state_valid(comp, function, state) || !size) return 0;
    *size = FMU_STATE_SERIALIZED_SIZE;
    return 1;
}

/* The model's tag in a serialized state: FNV-1a of its identifier and instantiation token. */
static unsigned long long model_tag(void) {
    static const char text[] = MODEL_IDENTIFIER_STRING "\n" INSTANTIATION_TOKEN;
    unsigned long long hash = 14695981039346656037ull;
    size_t i;
    for (i = 0; i + 1 < sizeof text; i++) {
        hash ^= (unsigned char)text[i];
        hash *= 1099511628211ull;
    }
    return hash;
}

static void write_header(ModelInstance *comp, unsigned char *header) {
    unsigned long long tag = model_tag();
    int i;
    memcpy(header, "TFLS", 4);
    header[4] = FMU_STATE_FORMAT;
    header[5] = (unsigned char)comp->fmi_version;
    header[6] = header[7] = 0;
    for (i = 0; i < 8; i++) header[8 + i] = (unsigned char)(tag >> (8 * i));
}

/* 1 when `header` is this FMU's (this model, this FMI version, this format); else logs what
 * it is instead and returns 0. */
static int header_valid(ModelInstance *comp, const char *function, const unsigned char *header) {
    unsigned char mine[FMU_STATE_HEADER];
    write_header(comp, mine);
    if (memcmp(header, mine, 4) != 0) {
        log_error(comp, "%s: expected a serialized state of this FMU (it starts with TFLS) but got other bytes", function);
        return 0;
    }
    if (header[4] != mine[4]) {
        log_error(comp, "%s: the serialized state is of format %d, this FMU reads format %d: it was written by another "
                 "version of this FMU", function, header[4], mine[4]);
        return 0;
    }
    if (memcmp(header + 8, mine + 8, 8) != 0) {
        log_error(comp, "%s: the serialized state is of another model (its tag is not that of %s %s)", function,
                 MODEL_IDENTIFIER_STRING, INSTANTIATION_TOKEN);
        return 0;
    }
    if (header[6] || header[7]) {
        log_error(comp, "%s: the serialized state's header is corrupt (bytes 7 and 8 are not zero)", function);
        return 0;
    }
    if (header[5] != mine[5]) {
        log_error(comp, "%s: the serialized state was written by the FMI %d.0 FMU of this model; this is the FMI %d.0 "
                 "FMU", function, header[5], comp->fmi_version);
        return 0;
    }
    return 1;
}

int fmu_state_serialize(ModelInstance *comp, const char *function, const void *state, void *buffer, size_t size) {
    const SavedState *saved = fmu_state_valid(comp, function, state);
    if (!saved) return 0;
    if (!buffer) {
        log_error(comp, "%s: expected a buffer but got NULL", function);
        return 0;
    }
    if (size != FMU_STATE_SERIALIZED_SIZE) {
        log_error(comp, "%s: expected a buffer of %zu bytes but got %zu", function, (size_t)FMU_STATE_SERIALIZED_SIZE,
                 size);
        return 0;
    }
    write_header(comp, (unsigned char *)buffer);
    memcpy((unsigned char *)buffer + FMU_STATE_HEADER, &saved->s, sizeof saved->s);
    return 1;
}

int fmu_state_deserialize(ModelInstance *comp, const char *function, const void *buffer, size_t size, void **state) {
    SavedState copy;
    if (!buffer || !state) {
        log_error(comp, "%s: expected a serialized state and a pointer to an FMU state but got NULL", function);
        return 0;
    }
    if (size >= FMU_STATE_HEADER && !header_valid(comp, function, (const unsigned char *)buffer)) return 0;
    if (size != FMU_STATE_SERIALIZED_SIZE) {
        log_error(comp, "%s: expected %zu bytes of a serialized state but got %zu", function,
                 (size_t)FMU_STATE_SERIALIZED_SIZE, size);
        return 0;
    }
    memset(&copy, 0, sizeof copy);
    copy.magic = FMU_STATE_MAGIC;
    copy.size = sizeof(SavedState);
    memcpy(&copy.s, (const unsigned char *)buffer + FMU_STATE_HEADER, sizeof copy.s);
    if (!instance_state_valid(comp, function, &copy.s)) return 0;
    if (*state && !fmu_state_valid(comp, function, *state)) return 0;
    if (!*state) *state = calloc(1, sizeof(SavedState));
    if (!*state) {
        log_error(comp, "%s: out of memory", function);
        return 0;
    }
    memcpy(*state, &copy, sizeof copy);
    return 1;
}
