/* Generic FMI 2.0 co-simulation wrapper around a model of model.h (see config.h/model.c).
 *
 * Every function of fmi2Functions.h is exported. Each call is checked against the
 * instance's state (the masks below follow the state machine of the FMI 2.0 standard,
 * Sec. 4.2.4); an illegal call logs the expected and actual states and moves the
 * instance to the error state, from which only fmi2Reset, fmi2SetFMUstate, the getters
 * and fmi2FreeInstance lead on. What the FMU does not support logs and returns fmi2Error.
 */
#include <stdlib.h>
#include "fmi2Functions.h"
#include "model.h"

#define ANY_STATE (StartAndEnd | Instantiated | InitializationMode | StepMode | Terminated | ModelError)
#define MASK_fmi2SetDebugLogging ANY_STATE
#define MASK_fmi2SetupExperiment Instantiated
#define MASK_fmi2EnterInitializationMode Instantiated
#define MASK_fmi2ExitInitializationMode InitializationMode
#define MASK_fmi2Terminate StepMode
#define MASK_fmi2Reset (Instantiated | InitializationMode | StepMode | Terminated | ModelError)
#define MASK_fmi2Get (InitializationMode | StepMode | Terminated | ModelError)
#define MASK_fmi2Set (Instantiated | InitializationMode | StepMode)
#define MASK_fmi2FMUstate (Instantiated | InitializationMode | StepMode | Terminated | ModelError)
#define MASK_fmi2DoStep StepMode
#define MASK_fmi2Status (StepMode | Terminated | ModelError)

#define BEGIN(function, mask)                                   \
    ModelInstance *comp = instance_of(c);                   \
    if (!comp) return fmi2Error;                                \
    if (!check_state(comp, function, mask)) return fmi2Error;

/* BEGIN for a typed getter or setter (arguments vr, nvr, value): also its loop's locals
 * and the check of the arrays. */
#define BEGIN_VALUES(function, mask)                                                  \
    size_t i, index = 0;                                                              \
    Status status = OK;                                                               \
    BEGIN(function, mask)                                                             \
    if (!check_arrays(comp, function, nvr, vr, value)) return finish(comp, Error);

/* An error status moves the instance to the error state (FMI 2.0, Sec. 2.1.3). */
static fmi2Status finish(ModelInstance *comp, Status status) {
    if (status >= Error) comp->s.state = ModelError;
    return (fmi2Status)status;
}

static fmi2Status unsupported(fmi2Component c, const char *function, const char *why) {
    ModelInstance *comp = instance_of(c);
    if (!comp) return fmi2Error;
    log_error(comp, "%s is not supported: %s", function, why);
    comp->s.state = ModelError;
    return fmi2Error;
}

static void fmi2_log(ModelInstance *comp, Status status, const char *category, const char *message) {
    fmi2CallbackLogger logger = (fmi2CallbackLogger)comp->log_callback;
    if (logger) logger(comp->environment, comp->instance_name, (fmi2Status)status, category, message);
}

/* ---------------------------------------------------------------- common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    BEGIN("fmi2SetDebugLogging", MASK_fmi2SetDebugLogging)
    /* An unknown category is an error that leaves the instance's state as it was. */
    if (!instance_set_debug_logging(comp, "fmi2SetDebugLogging", loggingOn, nCategories, categories)) return fmi2Error;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    ModelInstance logger;
    (void)visible;
    /* FMI 2.0 requires the logger: without one, NULL and nothing logged. */
    if (!functions || !functions->logger) return NULL;
    if (!instance_prepare(&logger, "fmi2Instantiate", instanceName, fmi2_log, (void (*)(void))functions->logger,
                          functions->componentEnvironment))
        return NULL;
    if (fmuType != fmi2CoSimulation) {
        log_error(&logger, "fmi2Instantiate: expected fmuType fmi2CoSimulation (1) but got %d: this FMU does not "
                 "implement model exchange", (int)fmuType);
        return NULL;
    }
    if (!instance_check_token(&logger, "fmi2Instantiate", "GUID", fmuGUID)) return NULL;
    return instance_open(instance_new(&logger, "fmi2Instantiate", instanceName, 2, loggingOn), "fmi2Instantiate",
                         fmuResourceLocation, 1);
}

void fmi2FreeInstance(fmi2Component c) {
    instance_free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN("fmi2SetupExperiment", MASK_fmi2SetupExperiment)
    (void)toleranceDefined;
    (void)tolerance;
    if (!(startTime - startTime == 0.0)) {
        log_error(comp, "fmi2SetupExperiment: expected a finite startTime but got %g", startTime);
        return finish(comp, Error);
    }
    if (stopTimeDefined && !(stopTime >= startTime)) {
        log_error(comp, "fmi2SetupExperiment: expected stopTime >= startTime = %g but got %g", startTime, stopTime);
        return finish(comp, Error);
    }
    comp->s.start_time = startTime;
    comp->s.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    BEGIN("fmi2EnterInitializationMode", MASK_fmi2EnterInitializationMode)
    comp->s.state = InitializationMode;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Status status;
    BEGIN("fmi2ExitInitializationMode", MASK_fmi2ExitInitializationMode)
    status = model_exit_initialization(comp);
    if (status <= Warning) comp->s.state = StepMode;
    return finish(comp, status);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    BEGIN("fmi2Terminate", MASK_fmi2Terminate)
    comp->s.state = Terminated;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    BEGIN("fmi2Reset", MASK_fmi2Reset)
    instance_reset(comp);
    return fmi2OK;
}

/* ---------------------------------------------------------------- getters and setters */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    BEGIN_VALUES("fmi2GetReal", MASK_fmi2Get)
    for (i = 0; i < nvr && status <= Warning; i++) status = model_get_float64(comp, vr[i], value, nvr, &index);
    return finish(comp, status);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    BEGIN_VALUES("fmi2GetInteger", MASK_fmi2Get)
    for (i = 0; i < nvr && status <= Warning; i++) status = model_get_int32(comp, vr[i], value, nvr, &index);
    return finish(comp, status);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    BEGIN_VALUES("fmi2GetBoolean", MASK_fmi2Get)
    for (i = 0; i < nvr && status <= Warning; i++) status = model_get_boolean(comp, vr[i], value, nvr, &index);
    return finish(comp, status);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    BEGIN("fmi2GetString", MASK_fmi2Get)
    (void)value;
    if (nvr == 0) return fmi2OK;
    log_error(comp, "fmi2GetString: no String variable has value reference %u", vr ? vr[0] : 0u);
    return finish(comp, Error);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    BEGIN_VALUES("fmi2SetReal", MASK_fmi2Set)
    for (i = 0; i < nvr && status <= Warning; i++) status = model_set_float64(comp, vr[i], value, nvr, &index);
    return finish(comp, status);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    BEGIN_VALUES("fmi2SetInteger", MASK_fmi2Set)
    for (i = 0; i < nvr && status <= Warning; i++) status = model_set_int32(comp, vr[i], value, nvr, &index);
    return finish(comp, status);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    BEGIN_VALUES("fmi2SetBoolean", MASK_fmi2Set)
    for (i = 0; i < nvr && status <= Warning; i++) status = model_set_boolean(comp, vr[i], value, nvr, &index);
    return finish(comp, status);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    BEGIN("fmi2SetString", MASK_fmi2Set)
    (void)value;
    if (nvr == 0) return fmi2OK;
    log_error(comp, "fmi2SetString: no String variable has value reference %u", vr ? vr[0] : 0u);
    return finish(comp, Error);
}

/* ---------------------------------------------------------------- FMU state (instance.c) */

static fmi2Status ok_or_error(int ok) { return ok ? fmi2OK : fmi2Error; }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2GetFMUstate", MASK_fmi2FMUstate)
    /* A non-NULL *FMUstate is overwritten if it has this FMU's magic number. */
    if (FMUstate && *FMUstate && ((SavedState *)*FMUstate)->magic != FMU_STATE_MAGIC) {
        log_error(comp, "fmi2GetFMUstate: *FMUstate is neither NULL nor a state of this FMU");
        return fmi2Error;
    }
    return ok_or_error(fmu_state_get(comp, "fmi2GetFMUstate", FMUstate));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    BEGIN("fmi2SetFMUstate", MASK_fmi2FMUstate)
    return ok_or_error(fmu_state_set(comp, "fmi2SetFMUstate", FMUstate));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2FreeFMUstate", MASK_fmi2FMUstate)
    return ok_or_error(fmu_state_free(comp, "fmi2FreeFMUstate", FMUstate));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN("fmi2SerializedFMUstateSize", MASK_fmi2FMUstate)
    return ok_or_error(fmu_state_size(comp, "fmi2SerializedFMUstateSize", FMUstate, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    BEGIN("fmi2SerializeFMUstate", MASK_fmi2FMUstate)
    return ok_or_error(fmu_state_serialize(comp, "fmi2SerializeFMUstate", FMUstate, serializedState, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    BEGIN("fmi2DeSerializeFMUstate", MASK_fmi2FMUstate)
    return ok_or_error(fmu_state_deserialize(comp, "fmi2DeSerializeFMUstate", serializedState, size, FMUstate));
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false");
}

/* ---------------------------------------------------------------- model exchange: not implemented */

#define NOT_ME "this FMU implements co-simulation only"

fmi2Status fmi2EnterEventMode(fmi2Component c) { return unsupported(c, "fmi2EnterEventMode", NOT_ME); }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    (void)eventInfo;
    return unsupported(c, "fmi2NewDiscreteStates", NOT_ME);
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return unsupported(c, "fmi2EnterContinuousTimeMode", NOT_ME); }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return unsupported(c, "fmi2CompletedIntegratorStep", NOT_ME);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    (void)time;
    return unsupported(c, "fmi2SetTime", NOT_ME);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    return unsupported(c, "fmi2SetContinuousStates", NOT_ME);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    (void)derivatives; (void)nx;
    return unsupported(c, "fmi2GetDerivatives", NOT_ME);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators; (void)ni;
    return unsupported(c, "fmi2GetEventIndicators", NOT_ME);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    return unsupported(c, "fmi2GetContinuousStates", NOT_ME);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)x_nominal; (void)nx;
    return unsupported(c, "fmi2GetNominalsOfContinuousStates", NOT_ME);
}

/* ---------------------------------------------------------------- co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    BEGIN("fmi2DoStep", MASK_fmi2DoStep)
    (void)noSetFMUStatePriorToCurrentPoint;
    return finish(comp, instance_do_step(comp, "fmi2DoStep", currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep", "fmi2DoStep never returns fmi2Pending");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStatus", "fmi2DoStep never returns fmi2Pending");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN("fmi2GetRealStatus", MASK_fmi2Status)
    if (s != fmi2LastSuccessfulTime || !value) {
        log_error(comp, "fmi2GetRealStatus: expected kind fmi2LastSuccessfulTime (2) but got %d", (int)s);
        return fmi2Error;
    }
    *value = comp->s.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetIntegerStatus", "no Integer status is defined");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    BEGIN("fmi2GetBooleanStatus", MASK_fmi2Status)
    if (s != fmi2Terminated || !value) {
        log_error(comp, "fmi2GetBooleanStatus: expected kind fmi2Terminated (3) but got %d", (int)s);
        return fmi2Error;
    }
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStringStatus", "fmi2DoStep never returns fmi2Pending");
}
