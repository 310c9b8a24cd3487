/* The interface between the generic FMI wrappers (fmi2Functions.c, fmi3Functions.c)
 * and one model (its config.h and model.c), in the manner of the Reference FMUs.
 *
 * The wrapper owns the instance, checks every call against the instance's state and
 * logs; the model only reads and writes its variables and does its steps.
 *
 * Names: the project's functions, variables and fields are snake_case, its types CamelCase;
 * the FMI API (fmi2DoStep, its parameters such as instanceName, fmi2Status) is spelled as the
 * standard spells it, and the states (Instantiated, StepMode, ...) are named as the standard's
 * state machine names them.
 */
#ifndef MODEL_H
#define MODEL_H

#include <stddef.h>
#include "config.h"  /* MODEL_IDENTIFIER, INSTANTIATION_TOKEN, ValueReference (variables.h), ModelData */

/* What instance.c defines is shared by the translation units of one FMU, not exported
 * from its shared library (only the fmi2/fmi3 functions are). */
#if (defined(__GNUC__) || defined(__clang__)) && !defined(_WIN32) && !defined(__CYGWIN__)
#define FMU_INTERNAL __attribute__((visibility("hidden")))
#else
#define FMU_INTERNAL
#endif

typedef enum { OK = 0, Warning = 1, Discard = 2, Error = 3, Fatal = 4 } Status;

typedef enum {
    StartAndEnd        = 1 << 0,
    Instantiated       = 1 << 1,
    InitializationMode = 1 << 2,
    StepMode           = 1 << 3,
    Terminated         = 1 << 4,
    ModelError         = 1 << 5
} ModelState;

struct ModelInstance;
typedef void (*LogFunction)(struct ModelInstance *comp, Status status, const char *category,
                            const char *message);

/* What an FMU state holds: plain old data, copied with one assignment. */
typedef struct {
    ModelState state;
    double start_time;
    double time;
    /* time = step_start + steps * step_size, counted in steps as the Reference FMUs do (never
     * accumulated: 5000 steps of 1 ms end at 5.0 s); a step of another size restarts the count. */
    double step_start;
    double step_size;
    unsigned long long steps;
    ModelData data;
} InstanceState;

typedef struct ModelInstance {
    char *instance_name;
    int fmi_version;            /* 2 or 3 */
    int logging_on;
    LogFunction log;           /* set by the wrapper */
    void (*log_callback)(void); /* the importer's logger, called by `log` */
    void *environment;         /* the importer's component environment */
    InstanceState s;
    unsigned magic;            /* INSTANCE_MAGIC while the instance lives; cleared on free */
    void *resources;           /* what a model that owns resources holds outside its state (MODEL_OWNS_RESOURCES) */
} ModelInstance;

/* Cheap guards against caller misuse the FMU can see: an instance's and a saved state's
 * magic numbers are cleared when they are freed, so that a second free or a call after
 * free of the same pointer is refused (while the memory is not reused: see the README). */
#define INSTANCE_MAGIC 0x544C4649u
/* `c` as an instance of this FMU, or NULL when it is NULL or not a live instance. */
FMU_INTERNAL ModelInstance *instance_of(void *c);
/* FreeInstance: clears the magic number, frees the instance (a dead one is left alone). */
FMU_INTERNAL void instance_free(void *c);

/* Logging (instance.c): errors always, events only when logging is on. The message
 * must not contain a percent sign (an FMI 2.0 logger formats it). */
FMU_INTERNAL void log_error(ModelInstance *comp, const char *format, ...);
FMU_INTERNAL void log_event(ModelInstance *comp, const char *format, ...);
FMU_INTERNAL const char *state_name(ModelState state);
/* "A or B" for a mask of states. */
FMU_INTERNAL const char *describe_mask(int mask, char *buffer, size_t size);
/* 1 if the instance is in one of the states of `mask`; else logs "illegal call sequence"
 * with the expected and actual states, moves the instance to the error state and returns 0. */
FMU_INTERNAL int check_state(ModelInstance *comp, const char *function, int mask);
/* 1 unless n > 0 and an array is NULL (then logs, 0): the arrays of a typed get or set. */
FMU_INTERNAL int check_arrays(ModelInstance *comp, const char *function, size_t n, const void *vr, const void *value);

/* The version-neutral part of FMI functions (instance.c), the wrappers mapping the result
 * to their fmi2Status / fmi3Status; messages name `function`, the calling FMI function. */
/* SetDebugLogging: 1 having set the logging flag when every category is logEvents or
 * logStatusError; else logs the first other one (or NULL) and returns 0, the flag unchanged. */
FMU_INTERNAL int instance_set_debug_logging(ModelInstance *comp, const char *function, int logging_on,
                                            size_t n_categories, const char *const categories[]);
/* Reset: back to state Instantiated at time 0 with the model's defaults. */
FMU_INTERNAL void instance_reset(ModelInstance *comp);
/* DoStep from t by h: Error (logged) unless h is finite and > 0 and t is the instance's
 * time (within 1e-9 relative); else the model's step, the time advanced by one step of h
 * (step_start + steps * h; the count restarts at the instance's time where that would overflow)
 * when that returns OK or Warning. The wrapper moves the instance to the error state on Error. */
FMU_INTERNAL Status instance_do_step(ModelInstance *comp, const char *function, double t, double h);
/* Instantiate: `logger` (on the caller's stack) carries the importer's logger for the
 * messages logged before the instance exists. instance_prepare fills it in and returns 1
 * when instance_name is non-empty, else logs and returns 0; instance_check_token returns 1
 * when token is this model's INSTANTIATION_TOKEN, else logs "expected <what> ..." and 0;
 * instance_new allocates the instance (name copied, logger's callbacks, state Instantiated
 * as after instance_reset), logs the instantiation as an event, and returns it, or NULL
 * (logged) when out of memory. */
FMU_INTERNAL int instance_prepare(ModelInstance *logger, const char *function, const char *instance_name,
                                  LogFunction log, void (*log_callback)(void), void *environment);
FMU_INTERNAL int instance_check_token(ModelInstance *logger, const char *function, const char *what,
                                      const char *token);
FMU_INTERNAL ModelInstance *instance_new(ModelInstance *logger, const char *function, const char *instance_name,
                                         int fmi_version, int logging_on);
/* The resources of a model whose config.h defines MODEL_OWNS_RESOURCES (the Kobuki's MuJoCo
 * model and data, which are not plain old data and live outside InstanceState), opened after
 * instance_new: `location` is FMI 2.0's fmuResourceLocation (a file URI, is_uri 1) or FMI 3.0's
 * resourcePath (a native path, is_uri 0). Returns comp, or NULL having logged why and freed it.
 * For every other model it returns comp at once. */
FMU_INTERNAL ModelInstance *instance_open(ModelInstance *comp, const char *function, const char *location, int is_uri);
/* The native path of the folder a file URI names (RFC 8089: file:/p, file:///p, file://localhost/p,
 * the four-slash file:////p some importers produce; percent-encoded octets decoded), without a
 * trailing separator, into path[size]: 1, or 0 with the reason in path. */
FMU_INTERNAL int resource_path_from_uri(const char *uri, char *path, size_t size);

/* A serialized FMU state (fmi2SerializeFMUstate, fmi3SerializeFMUState) is a header of
 * FMU_STATE_HEADER bytes, then the InstanceState's bytes:
 *   0..3   "TFLS"
 *   4      FMU_STATE_FORMAT, the version of this layout (a state of another version is refused)
 *   5      the FMI version of the FMU that wrote it (2 or 3)
 *   6..7   zero
 *   8..15  the model's tag: FNV-1a (64 bits, little-endian) of "<model identifier>\n<instantiation token>"
 * Deserializing checks every field of the header (a state of another model, of the FMU of the
 * other FMI version, of another format, or of another size is an error that changes nothing),
 * then the instance state field by field. */
#define FMU_STATE_HEADER 16
#define FMU_STATE_FORMAT 2
#define FMU_STATE_SERIALIZED_SIZE (FMU_STATE_HEADER + sizeof(InstanceState))
/* Magic number of a saved FMU state. */
#define FMU_STATE_MAGIC 0x54464C53u
typedef struct {
    unsigned magic;
    size_t size;
    InstanceState s;
} SavedState;

/* FMU states (instance.c), the logic of the FMI 2.0 and 3.0 functions of the same names:
 * each returns 1 on success and 0 on failure, having logged why where that function logs,
 * its messages naming `function`. `state` is the importer's fmi2FMUstate / fmi3FMUState. */
/* `state` if it is a state of this FMU (its magic number and size); else logs, NULL. */
FMU_INTERNAL SavedState *fmu_state_valid(ModelInstance *comp, const char *function, const void *state);
/* Saves the instance into *state, allocating a state when *state is NULL. Which non-NULL
 * *state may be overwritten is the wrapper's check, made before this call. */
FMU_INTERNAL int fmu_state_get(ModelInstance *comp, const char *function, void **state);
FMU_INTERNAL int fmu_state_set(ModelInstance *comp, const char *function, const void *state);
FMU_INTERNAL int fmu_state_free(ModelInstance *comp, const char *function, void **state);
FMU_INTERNAL int fmu_state_size(ModelInstance *comp, const char *function, const void *state, size_t *size);
FMU_INTERNAL int fmu_state_serialize(ModelInstance *comp, const char *function, const void *state, void *buffer,
                                     size_t size);
FMU_INTERNAL int fmu_state_deserialize(ModelInstance *comp, const char *function, const void *buffer, size_t size,
                                       void **state);

/* Per model (model.c). Variables with a dimension (FMI 3.0) take n_values values from
 * values[*index], advancing *index; scalars take one. */
void model_defaults(ModelData *m);
/* How many Float64 values value reference `vr` takes in a get or set of the instance's FMI
 * version: its dimension for an array (FMI 3.0), 1 for a scalar and for a value reference the
 * model does not know (the get or set then refuses it). */
size_t model_n_values(ModelInstance *comp, unsigned vr);
Status model_get_float64(ModelInstance *comp, unsigned vr, double values[], size_t n_values, size_t *index);
Status model_set_float64(ModelInstance *comp, unsigned vr, const double values[], size_t n_values, size_t *index);
Status model_get_int32(ModelInstance *comp, unsigned vr, int values[], size_t n_values, size_t *index);
Status model_set_int32(ModelInstance *comp, unsigned vr, const int values[], size_t n_values, size_t *index);
Status model_get_boolean(ModelInstance *comp, unsigned vr, int values[], size_t n_values, size_t *index);
Status model_set_boolean(ModelInstance *comp, unsigned vr, const int values[], size_t n_values, size_t *index);
/* Check the parameters and compute the initial outputs; Error leaves the instance unusable. */
Status model_exit_initialization(ModelInstance *comp);
/* Advance from s.time by h (> 0) seconds. */
Status model_do_step(ModelInstance *comp, double h);

/* A saved state's model data, checked field by field as the setters and the steps would
 * have left it (model.c): 1, or 0 having logged the first field that is wrong. */
int model_state_valid(ModelInstance *comp, const char *function, const InstanceState *s);

#ifdef MODEL_OWNS_RESOURCES
/* Per model that owns resources (model.c): open them from the resource folder `resource_dir`
 * (1, or 0 having logged why), close them (at free), and make them those of saved state `s`
 * before the instance takes it (at a set FMU state: 1, or 0 having logged why, the instance
 * unchanged). The model keeps what its resources hold that a state needs in ModelData. */
int model_open(ModelInstance *comp, const char *function, const char *resource_dir);
void model_close(ModelInstance *comp);
int model_state_load(ModelInstance *comp, const char *function, const InstanceState *s);
/* What a setter may change (config.h's ModelSettable), read and put back by the FMI 3.0 setters
 * that set several variables: a model with resources has a large state, not copied per set. */
void model_settable_save(const ModelInstance *comp, ModelSettable *saved);
void model_settable_restore(ModelInstance *comp, const ModelSettable *saved);
#endif

/* Helpers for model.c: the state a setter runs in, with a message naming the variable. */
FMU_INTERNAL int settable_parameter(ModelInstance *comp, const char *name);
FMU_INTERNAL int settable_input(ModelInstance *comp, const char *name);
FMU_INTERNAL int finite_value(ModelInstance *comp, const char *name, double value);

#endif /* MODEL_H */
