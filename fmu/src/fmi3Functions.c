/* Generic FMI 3.0 co-simulation wrapper around a model of model.h (see config.h/model.c).
 *
 * Every function of fmi3Functions.h is exported. Calls are checked against the instance's
 * state (FMI 3.0, Sec. 4.2 state machine, without event mode: hasEventMode is false);
 * an illegal call logs the expected and actual states and moves the instance to the error
 * state. Model exchange, scheduled execution, clocks, event mode, configuration mode and
 * derivatives are not supported: those functions log and return fmi3Error.
 */
#include <stdlib.h>
#include "fmi3Functions.h"
#include "model.h"

#define ANY_STATE (StartAndEnd | Instantiated | InitializationMode | StepMode | Terminated | ModelError)
#define MASK_Get (InitializationMode | StepMode | Terminated | ModelError)
#define MASK_Set (Instantiated | InitializationMode | StepMode)
#define MASK_FMUState (Instantiated | InitializationMode | StepMode | Terminated | ModelError)

#define BEGIN(function, mask)                                   \
    ModelInstance *comp = instance_of(instance);             \
    if (!comp) return fmi3Error;                                \
    if (!check_state(comp, function, mask)) return fmi3Error;

/* BEGIN for a typed getter or setter (arguments valueReferences, nValueReferences, values):
 * also its loop's locals and the check of the arrays. */
#define BEGIN_VALUES(function, mask, sized)                                           \
    size_t i, index = 0;                                                              \
    Status status = OK;                                                               \
    BEGIN(function, mask)                                                             \
    if (!check_arrays(comp, function, nValueReferences, valueReferences, values)) return finish(comp, Error); \
    if (!counts_match(comp, function, valueReferences, nValueReferences, nValues, sized)) return finish(comp, Error);

/* BEGIN_VALUES for a setter: also the variables as they were, when it sets more than one. */
#ifdef MODEL_OWNS_RESOURCES
typedef ModelSettable SetBackup;
#define SAVE_SETTABLE(comp, backup) model_settable_save(comp, backup)
#define RESTORE_SETTABLE(comp, backup) model_settable_restore(comp, backup)
#else
typedef InstanceState SetBackup;
#define SAVE_SETTABLE(comp, backup) (*(backup) = (comp)->s)
#define RESTORE_SETTABLE(comp, backup) ((comp)->s = *(backup))
#endif
#define BEGIN_SET(function, sized)                                                    \
    SetBackup saved_state;                                                            \
    const SetBackup *before = NULL;                                                   \
    BEGIN_VALUES(function, MASK_Set, sized)                                           \
    if (nValueReferences > 1) {                                                       \
        SAVE_SETTABLE(comp, &saved_state);                                            \
        before = &saved_state;                                                        \
    }

static fmi3Status finish(ModelInstance *comp, Status status) {
    if (status >= Error) comp->s.state = ModelError;
    return (fmi3Status)status;
}

static fmi3Status unsupported(fmi3Instance instance, const char *function, const char *why) {
    ModelInstance *comp = instance_of(instance);
    if (!comp) return fmi3Error;
    log_error(comp, "%s is not supported: %s", function, why);
    comp->s.state = ModelError;
    return fmi3Error;
}

static void fmi3_log(ModelInstance *comp, Status status, const char *category, const char *message) {
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)comp->log_callback;
    if (logger) logger(comp->environment, (fmi3Status)status, category, message);
}

/* The count of values `n_values` against the sizes of the variables, checked before anything is
 * read or written: 1, or 0 having logged both counts. `sized`: the type has arrays (Float64: the
 * sizes are model_n_values', one for a scalar, the dimension for an array); else one value each. */
static int counts_match(ModelInstance *comp, const char *function, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, size_t n_values, int sized) {
    size_t i, used = 0;
    for (i = 0; i < nValueReferences; i++) {
        size_t size = sized ? model_n_values(comp, valueReferences[i]) : 1;
        if (used + size < used) break; /* cannot overflow with the model's sizes; a guard all the same */
        used += size;
    }
    if (i == nValueReferences && used == n_values) return 1;
    log_error(comp, "%s: expected nValues = %zu for these %zu value references but got %zu; nothing was %s", function,
             used, nValueReferences, n_values, function[4] == 'S' ? "set" : "read");
    return 0;
}

static fmi3Status count_values(ModelInstance *comp, const char *function, size_t used, size_t n_values, Status status) {
    if (status <= Warning && used != n_values) {
        log_error(comp, "%s: expected nValues = %zu for these value references but got %zu", function, used, n_values);
        status = Error;
    }
    return finish(comp, status);
}

/* A setter's end: on an error, the instance's variables are put back as they were before the
 * call (`before`, taken when the call sets more than one variable: one alone is checked before
 * it is written), so that a refused call changes nothing but the state, which becomes Error. */
static fmi3Status finish_set(ModelInstance *comp, const char *function, size_t used, size_t n_values, Status status,
                             const SetBackup *before) {
    fmi3Status result = count_values(comp, function, used, n_values, status);
    if (result >= fmi3Error && before) {
        RESTORE_SETTABLE(comp, before);
        comp->s.state = ModelError;
    }
    return result;
}

/* For the getters and setters that pass one scalar at a time: 1 if values[index] exists,
 * else logs and returns 0. */
static int room_for_one(ModelInstance *comp, const char *function, size_t index, size_t n_values) {
    if (index < n_values) return 1;
    log_error(comp, "%s: expected nValues >= %zu", function, index + 1);
    return 0;
}

/* ---------------------------------------------------------------- common functions */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    BEGIN("fmi3SetDebugLogging", ANY_STATE)
    /* An unknown category is an error that leaves the instance's state as it was. */
    if (!instance_set_debug_logging(comp, "fmi3SetDebugLogging", loggingOn, nCategories, categories)) return fmi3Error;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange is not supported: this FMU implements co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    ModelInstance logger;
    (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    /* FMI 3.0 allows a NULL logMessage: the checks below then fail silently. */
    if (!instance_prepare(&logger, "fmi3InstantiateCoSimulation", instanceName, fmi3_log,
                          (void (*)(void))logMessage, instanceEnvironment))
        return NULL;
    if (!instance_check_token(&logger, "fmi3InstantiateCoSimulation", "instantiationToken", instantiationToken))
        return NULL;
    if (eventModeUsed) {
        log_error(&logger, "fmi3InstantiateCoSimulation: expected eventModeUsed = false (hasEventMode is false)");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        log_error(&logger, "fmi3InstantiateCoSimulation: expected no required intermediate variables but got %zu",
                 nRequiredIntermediateVariables);
        return NULL;
    }
    return instance_open(instance_new(&logger, "fmi3InstantiateCoSimulation", instanceName, 3, loggingOn),
                         "fmi3InstantiateCoSimulation", resourcePath, 0);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution is not supported: this FMU implements co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    instance_free(instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    BEGIN("fmi3EnterInitializationMode", Instantiated)
    (void)toleranceDefined; (void)tolerance;
    if (!(startTime - startTime == 0.0)) {
        log_error(comp, "fmi3EnterInitializationMode: expected a finite startTime but got %g", startTime);
        return finish(comp, Error);
    }
    if (stopTimeDefined && !(stopTime >= startTime)) {
        log_error(comp, "fmi3EnterInitializationMode: expected stopTime >= startTime = %g but got %g", startTime, stopTime);
        return finish(comp, Error);
    }
    comp->s.start_time = startTime;
    comp->s.time = startTime;
    comp->s.state = InitializationMode;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Status status;
    BEGIN("fmi3ExitInitializationMode", InitializationMode)
    status = model_exit_initialization(comp);
    if (status <= Warning) comp->s.state = StepMode;
    return finish(comp, status);
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterEventMode", "hasEventMode is false");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    BEGIN("fmi3Terminate", StepMode)
    comp->s.state = Terminated;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    BEGIN("fmi3Reset", Instantiated | InitializationMode | StepMode | Terminated | ModelError)
    instance_reset(comp);
    return fmi3OK;
}

/* ---------------------------------------------------------------- getters and setters */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    BEGIN_VALUES("fmi3GetFloat64", MASK_Get, 1)
    for (i = 0; i < nValueReferences && status <= Warning; i++)
        status = model_get_float64(comp, valueReferences[i], values, nValues, &index);
    return count_values(comp, "fmi3GetFloat64", index, nValues, status);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    BEGIN_SET("fmi3SetFloat64", 1)
    for (i = 0; i < nValueReferences && status <= Warning; i++)
        status = model_set_float64(comp, valueReferences[i], values, nValues, &index);
    return finish_set(comp, "fmi3SetFloat64", index, nValues, status, before);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
    BEGIN_VALUES("fmi3GetInt32", MASK_Get, 0)
    for (i = 0; i < nValueReferences && status <= Warning; i++) {
        int value = 0;
        size_t one = 0;
        if (!room_for_one(comp, "fmi3GetInt32", index, nValues)) { status = Error; break; }
        status = model_get_int32(comp, valueReferences[i], &value, 1, &one);
        values[index++] = (fmi3Int32)value;
    }
    return count_values(comp, "fmi3GetInt32", index, nValues, status);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    BEGIN_SET("fmi3SetInt32", 0)
    for (i = 0; i < nValueReferences && status <= Warning; i++) {
        int value;
        size_t one = 0;
        if (!room_for_one(comp, "fmi3SetInt32", index, nValues)) { status = Error; break; }
        value = (int)values[index++];
        status = model_set_int32(comp, valueReferences[i], &value, 1, &one);
    }
    return finish_set(comp, "fmi3SetInt32", index, nValues, status, before);
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues) {
    BEGIN_VALUES("fmi3GetBoolean", MASK_Get, 0)
    for (i = 0; i < nValueReferences && status <= Warning; i++) {
        int value = 0;
        size_t one = 0;
        if (!room_for_one(comp, "fmi3GetBoolean", index, nValues)) { status = Error; break; }
        status = model_get_boolean(comp, valueReferences[i], &value, 1, &one);
        values[index++] = value ? fmi3True : fmi3False;
    }
    return count_values(comp, "fmi3GetBoolean", index, nValues, status);
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues) {
    BEGIN_SET("fmi3SetBoolean", 0)
    for (i = 0; i < nValueReferences && status <= Warning; i++) {
        int value;
        size_t one = 0;
        if (!room_for_one(comp, "fmi3SetBoolean", index, nValues)) { status = Error; break; }
        value = values[index++] ? 1 : 0;
        status = model_set_boolean(comp, valueReferences[i], &value, 1, &one);
    }
    return finish_set(comp, "fmi3SetBoolean", index, nValues, status, before);
}

/* Types this FMU has no variable of: an empty request is fine, anything else an error. */
#define NO_VARIABLES(NAME, MASK, VALUES_T)                                                              \
    fmi3Status fmi3##NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[],           \
                          size_t nValueReferences, VALUES_T values[], size_t nValues) {                \
        BEGIN("fmi3" #NAME, MASK)                                                                       \
        (void)values; (void)nValues;                                                                    \
        if (nValueReferences == 0) return fmi3OK;                                                       \
        log_error(comp, "fmi3" #NAME ": no variable of this type has value reference %u",                \
                 valueReferences ? valueReferences[0] : 0u);                                            \
        return finish(comp, Error);                                                                     \
    }

NO_VARIABLES(GetFloat32, MASK_Get, fmi3Float32)
NO_VARIABLES(GetInt8, MASK_Get, fmi3Int8)
NO_VARIABLES(GetUInt8, MASK_Get, fmi3UInt8)
NO_VARIABLES(GetInt16, MASK_Get, fmi3Int16)
NO_VARIABLES(GetUInt16, MASK_Get, fmi3UInt16)
NO_VARIABLES(GetUInt32, MASK_Get, fmi3UInt32)
NO_VARIABLES(GetInt64, MASK_Get, fmi3Int64)
NO_VARIABLES(GetUInt64, MASK_Get, fmi3UInt64)
NO_VARIABLES(GetString, MASK_Get, fmi3String)
NO_VARIABLES(SetFloat32, MASK_Set, const fmi3Float32)
NO_VARIABLES(SetInt8, MASK_Set, const fmi3Int8)
NO_VARIABLES(SetUInt8, MASK_Set, const fmi3UInt8)
NO_VARIABLES(SetInt16, MASK_Set, const fmi3Int16)
NO_VARIABLES(SetUInt16, MASK_Set, const fmi3UInt16)
NO_VARIABLES(SetUInt32, MASK_Set, const fmi3UInt32)
NO_VARIABLES(SetInt64, MASK_Set, const fmi3Int64)
NO_VARIABLES(SetUInt64, MASK_Set, const fmi3UInt64)
NO_VARIABLES(SetString, MASK_Set, const fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    BEGIN("fmi3GetBinary", MASK_Get)
    (void)valueSizes; (void)values; (void)nValues;
    if (nValueReferences == 0) return fmi3OK;
    log_error(comp, "fmi3GetBinary: no Binary variable has value reference %u", valueReferences ? valueReferences[0] : 0u);
    return finish(comp, Error);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    BEGIN("fmi3SetBinary", MASK_Set)
    (void)valueSizes; (void)values; (void)nValues;
    if (nValueReferences == 0) return fmi3OK;
    log_error(comp, "fmi3SetBinary: no Binary variable has value reference %u", valueReferences ? valueReferences[0] : 0u);
    return finish(comp, Error);
}

#define NO_CLOCKS "this FMU has no clocks"

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    (void)valueReferences; (void)nValueReferences; (void)values;
    return unsupported(instance, "fmi3GetClock", NO_CLOCKS);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    (void)valueReferences; (void)nValueReferences; (void)values;
    return unsupported(instance, "fmi3SetClock", NO_CLOCKS);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference; (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies", "the model description lists the dependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies", "the model description lists the dependencies");
}

/* ---------------------------------------------------------------- FMU state (instance.c) */

static fmi3Status ok_or_error(int ok) { return ok ? fmi3OK : fmi3Error; }

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    BEGIN("fmi3GetFMUState", MASK_FMUState)
    /* A non-NULL *FMUState is overwritten if it is a valid state of this FMU. */
    if (FMUState && *FMUState && !fmu_state_valid(comp, "fmi3GetFMUState", *FMUState)) return fmi3Error;
    return ok_or_error(fmu_state_get(comp, "fmi3GetFMUState", FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    BEGIN("fmi3SetFMUState", MASK_FMUState)
    return ok_or_error(fmu_state_set(comp, "fmi3SetFMUState", FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    BEGIN("fmi3FreeFMUState", MASK_FMUState)
    return ok_or_error(fmu_state_free(comp, "fmi3FreeFMUState", FMUState));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    BEGIN("fmi3SerializedFMUStateSize", MASK_FMUState)
    return ok_or_error(fmu_state_size(comp, "fmi3SerializedFMUStateSize", FMUState, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) {
    BEGIN("fmi3SerializeFMUState", MASK_FMUState)
    return ok_or_error(fmu_state_serialize(comp, "fmi3SerializeFMUState", FMUState, serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    BEGIN("fmi3DeserializeFMUState", MASK_FMUState)
    return ok_or_error(fmu_state_deserialize(comp, "fmi3DeserializeFMUState", serializedState, size, FMUState));
}

/* ---------------------------------------------------------------- derivatives, modes: not supported */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives is false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetAdjointDerivative", "providesAdjointDerivatives is false");
}

#define NO_STRUCTURAL "this FMU has no tunable structural parameters"

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterConfigurationMode", NO_STRUCTURAL);
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3ExitConfigurationMode", NO_STRUCTURAL);
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions; (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return unsupported(instance, "fmi3EvaluateDiscreteStates", "hasEventMode is false");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return unsupported(instance, "fmi3UpdateDiscreteStates", "hasEventMode is false");
}

#define NOT_ME "this FMU implements co-simulation only"

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterContinuousTimeMode", NOT_ME);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return unsupported(instance, "fmi3CompletedIntegratorStep", NOT_ME);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return unsupported(instance, "fmi3SetTime", NOT_ME);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    return unsupported(instance, "fmi3SetContinuousStates", NOT_ME);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates) {
    (void)derivatives; (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStateDerivatives", NOT_ME);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators; (void)nEventIndicators;
    return unsupported(instance, "fmi3GetEventIndicators", NOT_ME);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStates", NOT_ME);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates) {
    (void)nominals; (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNominalsOfContinuousStates", NOT_ME);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return unsupported(instance, "fmi3GetNumberOfEventIndicators", NOT_ME);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNumberOfContinuousStates", NOT_ME);
}

/* ---------------------------------------------------------------- co-simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterStepMode", "without event mode the FMU enters step mode at "
                       "fmi3ExitInitializationMode");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    return unsupported(instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Status status;
    BEGIN("fmi3DoStep", StepMode)
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime) {
        log_error(comp, "fmi3DoStep: expected non-NULL output arguments");
        return finish(comp, Error);
    }
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = comp->s.time;
    status = instance_do_step(comp, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    if (status <= Warning) *lastSuccessfulTime = comp->s.time;
    return finish(comp, status);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition", "this FMU implements co-simulation only");
}
