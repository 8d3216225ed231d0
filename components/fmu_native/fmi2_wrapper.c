/* FMI 2.0 co-simulation for any model behind model.h: the FMI 2.0 API over fmu_core.h, which
 * owns the instance, call order, checks, time grid and FMU state. What is FMI 2.0's alone: the
 * host's callbacks (its logger, which reads a format, and its memory functions), fmi2Instantiate's
 * fmuType, fmi2SetupExperiment, fmi2Boolean (an int), the status inquiries and the names of
 * FMI 2.0's types in the messages. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_core.h"

static const char *const TYPE_NAMES[TYPE_COUNT] = {[TYPE_FLOAT64] = "Real", [TYPE_INT32] = "Integer"};
/* FMI 2.0's names where they are not FMI 3.0's */
static const char *const PHASE_NAMES[] = {"instantiated", "initialization mode", "step complete", "terminated"};

/* -- the host's callbacks --------------------------------------------------------------------- */

static void *allocate(const void *host, size_t size) {
    const fmi2CallbackFunctions *callbacks = host;
    return callbacks->allocateMemory ? callbacks->allocateMemory(1, size) : calloc(1, size);
}

static void release(const void *host, void *memory) {
    const fmi2CallbackFunctions *callbacks = host;
    fmi2CallbackFreeMemory free_memory = callbacks->freeMemory; /* before `memory`, which may be `host` */
    if (!memory) return;
    if (free_memory) free_memory(memory);
    else free(memory);
}

/* Hand a message to the host's logger; '%' doubled, since FMI 2.0's logger reads a format. */
static void emit(const void *host, const char *name, fmu_status status, const char *category, const char *text) {
    const fmi2CallbackFunctions *callbacks = host;
    char escaped[2048];
    size_t out = 0;
    if (!callbacks->logger) return;
    for (const char *c = text; *c && out + 2 < sizeof escaped; ++c) {
        if (*c == '%') escaped[out++] = '%';
        escaped[out++] = *c;
    }
    escaped[out] = '\0';
    callbacks->logger(callbacks->componentEnvironment, name, (fmi2Status)status, category, escaped);
}

static const fmu_api API = {emit, allocate, release, sizeof(fmi2CallbackFunctions), TYPE_NAMES, PHASE_NAMES};

static int flag_at(const void *values, size_t i) { return ((const fmi2Boolean *)values)[i] != fmi2False; }

/* -- inquiry, logging, lifecycle ------------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    return (fmi2Status)fmu_set_debug_logging(c, "fmi2SetDebugLogging", loggingOn != fmi2False, nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions) return NULL;
    if (fmuType != fmi2CoSimulation) {
        fmu_refuse_instance(&API, functions, "fmi2Instantiate", instanceName,
                            MODEL_IDENTIFIER " is a co-simulation FMU only");
        return NULL;
    }
    return fmu_instantiate(&API, functions, "fmi2Instantiate", instanceName, fmuGUID, loggingOn != fmi2False);
}

void fmi2FreeInstance(fmi2Component c) { fmu_free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    return (fmi2Status)fmu_setup_experiment(c, "fmi2SetupExperiment", startTime, stopTimeDefined != fmi2False,
                                            stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return (fmi2Status)fmu_enter_initialization(c, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return (fmi2Status)fmu_exit_initialization(c, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) { return (fmi2Status)fmu_terminate(c, "fmi2Terminate"); }

fmi2Status fmi2Reset(fmi2Component c) { return (fmi2Status)fmu_reset(c); }

/* -- values ----------------------------------------------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    return (fmi2Status)fmu_get_float64(c, "fmi2GetReal", vr, nvr, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    /* no Integer variables: every reference is refused */
    return fmu_check_values(c, "fmi2GetInteger", TYPE_INT32, vr, nvr, value) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    fmu_instance *self = c;
    if (!fmu_check_values(self, "fmi2GetBoolean", TYPE_BOOLEAN, vr, nvr, value)) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) value[i] = model_get_boolean(self->model, vr[i]) ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    return (fmi2Status)fmu_get_string(c, "fmi2GetString", vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    return (fmi2Status)fmu_set_float64(c, "fmi2SetReal", vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    return fmu_check_values(c, "fmi2SetInteger", TYPE_INT32, vr, nvr, value) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    return (fmi2Status)fmu_set_boolean(c, "fmi2SetBoolean", vr, nvr, value, flag_at);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    return (fmi2Status)fmu_set_string(c, "fmi2SetString", vr, nvr, value);
}

/* -- FMU state -------------------------------------------------------------------------------- */

FMU_STATE_FUNCTIONS(fmi2Status, fmi2Component, fmi2FMUstate, fmi2Byte, fmi2GetFMUstate, fmi2SetFMUstate,
                    fmi2FreeFMUstate, fmi2SerializedFMUstateSize, fmi2SerializeFMUstate, fmi2DeSerializeFMUstate)

/* -- what this FMU does not provide ------------------------------------------------------------ */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return (fmi2Status)fmu_unsupported(c, "fmi2GetDirectionalDerivative", "no providesDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return (fmi2Status)fmu_unsupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return (fmi2Status)fmu_unsupported(c, "fmi2GetRealOutputDerivatives", "no maxOutputDerivativeOrder");
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return (fmi2Status)fmu_unsupported(c, "fmi2CancelStep",
                                       "no asynchronous steps: fmi2DoStep never returns fmi2Pending");
}

/* -- stepping ---------------------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)fmu_do_step(c, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s, (void)value;
    return (fmi2Status)fmu_unsupported(c, "fmi2GetStatus", "no asynchronous steps, so there is no pending status");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    fmu_instance *self = c;
    if (!fmu_checked_call(self, "fmi2GetRealStatus", value, 1)) return fmi2Error;
    if (s != fmi2LastSuccessfulTime)
        return (fmi2Status)fmu_refuse(self, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime is a Real status");
    *value = fmu_time(self);
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s, (void)value;
    return (fmi2Status)fmu_unsupported(c, "fmi2GetIntegerStatus", "no Integer status in FMI 2.0");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    fmu_instance *self = c;
    if (!fmu_checked_call(self, "fmi2GetBooleanStatus", value, 1)) return fmi2Error;
    if (s != fmi2Terminated)
        return (fmi2Status)fmu_refuse(self, "fmi2GetBooleanStatus", "only fmi2Terminated is a Boolean status");
    *value = fmi2False; /* the models never end a simulation themselves */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s, (void)value;
    return (fmi2Status)fmu_unsupported(c, "fmi2GetStringStatus",
                                       "no asynchronous steps, so there is no pending status");
}
