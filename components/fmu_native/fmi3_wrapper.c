/* FMI 3.0 co-simulation for any model behind model.h: the FMI 3.0 API over fmu_core.h, which owns
 * the instance, call order, checks, time grid and FMU state (the same behaviour and messages as
 * the FMI 2.0 wrapper). What is FMI 3.0's alone:
 *   - the host's callbacks: a logger that reads no format, no memory functions (malloc/free);
 *   - fmi3InstantiateCoSimulation, which refuses event mode (hasEventMode false) and required
 *     intermediate variables (providesIntermediateUpdate false); early return it may allow, since
 *     this FMU never returns early; Model Exchange and Scheduled Execution are not provided;
 *   - fmi3EnterInitializationMode, which takes the experiment (FMI 2.0's fmi2SetupExperiment);
 *   - fmi3DoStep's results: no event, no termination, no early return, and the time reached;
 *   - array arguments: every variable is a scalar, so nValues must equal nValueReferences;
 *   - the variable types: Float64, Boolean and String have variables; every other type's getter
 *     and setter refuses each reference through the table's type check;
 *   - the independent variable `time` (read-only: the instance's time);
 *   - fmi3Error with "not supported" from every function of a capability the model description
 *     does not declare. */
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_core.h"

static const char *const PHASE_NAMES[] = {"instantiated", "initialization mode", "step mode", "terminated"};

/* -- the host's callbacks --------------------------------------------------------------------- */

typedef struct {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message; /* may be NULL: then nothing is logged */
} host_callbacks;

static void *allocate(const void *host, size_t size) {
    (void)host;
    return calloc(1, size);
}

static void release(const void *host, void *memory) {
    (void)host;
    free(memory);
}

static void emit(const void *host, const char *name, fmu_status status, const char *category, const char *text) {
    const host_callbacks *callbacks = host;
    (void)name; /* FMI 3.0's logger knows its instance by the environment */
    if (callbacks->log_message) callbacks->log_message(callbacks->environment, (fmi3Status)status, category, text);
}

static const fmu_api API = {emit, allocate, release, sizeof(host_callbacks), NULL, PHASE_NAMES};

static int flag_at(const void *values, size_t i) { return ((const fmi3Boolean *)values)[i]; }

/* Whether a call's nValues fits its nValueReferences: every variable is a scalar. */
static int scalars(const fmu_instance *self, const char *function, size_t nValueReferences, size_t nValues) {
    if (!fmu_checked_call(self, function, NULL, 0)) return 0;
    if (nValues == nValueReferences) return 1;
    fmu_refuse(self, function, "nValues = %zu for %zu value references; every variable of %s is a scalar", nValues,
               nValueReferences, MODEL_IDENTIFIER);
    return 0;
}

/* The answer of a getter or setter of a type without variables: fmi3Error for any reference. */
static fmi3Status no_variables(fmi3Instance instance, const char *function, variable_type type,
                               const fmi3ValueReference vr[], size_t nvr, const void *values, size_t nValues) {
    return scalars(instance, function, nvr, nValues) && fmu_check_values(instance, function, type, vr, nvr, values)
               ? fmi3OK
               : fmi3Error;
}

/* -- inquiry, logging, lifecycle ------------------------------------------------------------ */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    return (fmi3Status)fmu_set_debug_logging(instance, "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    const host_callbacks host = {instanceEnvironment, logMessage};
    const char *function = "fmi3InstantiateCoSimulation";
    (void)resourcePath, (void)visible, (void)requiredIntermediateVariables, (void)intermediateUpdate;
    (void)earlyReturnAllowed; /* a permission: this FMU never returns early */
    if (eventModeUsed) {
        fmu_refuse_instance(&API, &host, function, instanceName,
                            "eventModeUsed = true, but " MODEL_IDENTIFIER " has no event mode (hasEventMode false)");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        fmu_refuse_instance(&API, &host, function, instanceName,
                            "intermediate variables required, but " MODEL_IDENTIFIER
                            " provides no intermediate update (providesIntermediateUpdate false)");
        return NULL;
    }
    return fmu_instantiate(&API, &host, function, instanceName, instantiationToken, loggingOn);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    const host_callbacks host = {instanceEnvironment, logMessage};
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    fmu_refuse_instance(&API, &host, "fmi3InstantiateModelExchange", instanceName,
                        MODEL_IDENTIFIER " is a co-simulation FMU only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    const host_callbacks host = {instanceEnvironment, logMessage};
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    fmu_refuse_instance(&API, &host, "fmi3InstantiateScheduledExecution", instanceName,
                        MODEL_IDENTIFIER " is a co-simulation FMU only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { fmu_free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    const char *function = "fmi3EnterInitializationMode";
    (void)toleranceDefined, (void)tolerance;
    if (fmu_setup_experiment(instance, function, startTime, stopTimeDefined, stopTime) != FMU_OK) return fmi3Error;
    return (fmi3Status)fmu_enter_initialization(instance, function);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    return (fmi3Status)fmu_exit_initialization(instance, "fmi3ExitInitializationMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) { return (fmi3Status)fmu_terminate(instance, "fmi3Terminate"); }

fmi3Status fmi3Reset(fmi3Instance instance) { return (fmi3Status)fmu_reset(instance); }

/* -- values: Float64, Boolean and String ---------------------------------------------------------- */

/* A getter or setter whose values the core handles as they are: nValues checked here. */
#define SCALARS(Name, Values, core)                                                                                   \
    fmi3Status fmi3##Name(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                          Values values[], size_t nValues) {                                                          \
        if (!scalars(instance, "fmi3" #Name, nValueReferences, nValues)) return fmi3Error;                            \
        return (fmi3Status)core(instance, "fmi3" #Name, valueReferences, nValueReferences, values);                   \
    }

SCALARS(GetFloat64, fmi3Float64, fmu_get_float64)
SCALARS(GetString, fmi3String, fmu_get_string)
SCALARS(SetFloat64, const fmi3Float64, fmu_set_float64)
SCALARS(SetString, const fmi3String, fmu_set_string)

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues) {
    fmu_instance *self = instance;
    const char *function = "fmi3GetBoolean";
    if (!scalars(self, function, nValueReferences, nValues) ||
        !fmu_check_values(self, function, TYPE_BOOLEAN, valueReferences, nValueReferences, values))
        return fmi3Error;
    for (size_t i = 0; i < nValueReferences; ++i) values[i] = model_get_boolean(self->model, valueReferences[i]);
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues) {
    const char *function = "fmi3SetBoolean";
    if (!scalars(instance, function, nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)fmu_set_boolean(instance, function, valueReferences, nValueReferences, values, flag_at);
}

/* -- values of the types without variables ---------------------------------------------------------- */

/* The getter and setter of `Type` (variable_type `type`) with FMI 3.0's signatures. */
#define NO_VARIABLES_OF(Type, type)                                                                               \
    fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],                   \
                             size_t nValueReferences, fmi3##Type values[], size_t nValues) {                      \
        return no_variables(instance, "fmi3Get" #Type, type, valueReferences, nValueReferences, values, nValues); \
    }                                                                                                             \
    fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],                   \
                             size_t nValueReferences, const fmi3##Type values[], size_t nValues) {                \
        return no_variables(instance, "fmi3Set" #Type, type, valueReferences, nValueReferences, values, nValues); \
    }

NO_VARIABLES_OF(Float32, TYPE_FLOAT32)
NO_VARIABLES_OF(Int8, TYPE_INT8)
NO_VARIABLES_OF(UInt8, TYPE_UINT8)
NO_VARIABLES_OF(Int16, TYPE_INT16)
NO_VARIABLES_OF(UInt16, TYPE_UINT16)
NO_VARIABLES_OF(Int32, TYPE_INT32)
NO_VARIABLES_OF(UInt32, TYPE_UINT32)
NO_VARIABLES_OF(Int64, TYPE_INT64)
NO_VARIABLES_OF(UInt64, TYPE_UINT64)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    return no_variables(instance, "fmi3GetBinary", TYPE_BINARY, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    return no_variables(instance, "fmi3SetBinary", TYPE_BINARY, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    return no_variables(instance, "fmi3GetClock", TYPE_CLOCK, valueReferences, nValueReferences, values,
                        nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    return no_variables(instance, "fmi3SetClock", TYPE_CLOCK, valueReferences, nValueReferences, values,
                        nValueReferences);
}

/* -- FMU state -------------------------------------------------------------------------------------- */

FMU_STATE_FUNCTIONS(fmi3Status, fmi3Instance, fmi3FMUState, fmi3Byte, fmi3GetFMUState, fmi3SetFMUState,
                    fmi3FreeFMUState, fmi3SerializedFMUStateSize, fmi3SerializeFMUState, fmi3DeserializeFMUState)

/* -- stepping ------------------------------------------------------------------------------------------ */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmu_instance *self = instance;
    const char *function = "fmi3DoStep";
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!fmu_checked_call(self, function, eventHandlingNeeded, 1) ||
        !fmu_checked_call(self, function, terminateSimulation, 1) ||
        !fmu_checked_call(self, function, earlyReturn, 1) || !fmu_checked_call(self, function, lastSuccessfulTime, 1))
        return fmi3Error;
    const fmu_status status = fmu_do_step(self, function, currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = false; /* no event mode */
    *terminateSimulation = false; /* the models never end a simulation themselves */
    *earlyReturn = false;
    *lastSuccessfulTime = fmu_time(self); /* where a refused or discarded step left the instance */
    return (fmi3Status)status;
}

/* -- what this FMU does not provide ------------------------------------------------------------------------ */

static fmi3Status unsupported(fmi3Instance instance, const char *function, const char *capability) {
    return (fmi3Status)fmu_unsupported(instance, function, capability);
}

#define NO_EVENT_MODE "hasEventMode false"
#define CO_SIMULATION_ONLY "CoSimulation only"
#define NO_CLOCKS "no clocks"

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterEventMode", NO_EVENT_MODE);
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterStepMode", NO_EVENT_MODE);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return unsupported(instance, "fmi3EvaluateDiscreteStates", "no providesEvaluateDiscreteStates");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    return unsupported(instance, "fmi3UpdateDiscreteStates", NO_EVENT_MODE);
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterConfigurationMode", "no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3ExitConfigurationMode", "no structural parameters");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies", "no dependencies in its ModelStructure");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies", "no dependencies in its ModelStructure");
}

/* The directional and the adjoint derivatives share one signature. */
#define NO_DERIVATIVES(Name, capability)                                                                             \
    fmi3Status fmi3##Name(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,              \
                          const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, \
                          fmi3Float64 sensitivity[], size_t nSensitivity) {                                          \
        (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed;                       \
        (void)sensitivity, (void)nSensitivity;                                                                       \
        return unsupported(instance, "fmi3" #Name, capability);                                                      \
    }

NO_DERIVATIVES(GetDirectionalDerivative, "no providesDirectionalDerivatives")
NO_DERIVATIVES(GetAdjointDerivative, "no providesAdjointDerivatives")

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)valueReferences, (void)nValueReferences, (void)orders, (void)values, (void)nValues;
    return unsupported(instance, "fmi3GetOutputDerivatives", "no maxOutputDerivativeOrder");
}

/* The clock functions with one or two array parameters after the value references. */
#define NO_CLOCKS_1(Name, First)                                                                                      \
    fmi3Status fmi3##Name(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                          First first[]) {                                                                            \
        (void)valueReferences, (void)nValueReferences, (void)first;                                                   \
        return unsupported(instance, "fmi3" #Name, NO_CLOCKS);                                                        \
    }
#define NO_CLOCKS_2(Name, First, Second)                                                                              \
    fmi3Status fmi3##Name(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                          First first[], Second second[]) {                                                           \
        (void)valueReferences, (void)nValueReferences, (void)first, (void)second;                                     \
        return unsupported(instance, "fmi3" #Name, NO_CLOCKS);                                                        \
    }

NO_CLOCKS_2(GetIntervalDecimal, fmi3Float64, fmi3IntervalQualifier)
NO_CLOCKS_1(GetShiftDecimal, fmi3Float64)
NO_CLOCKS_2(GetShiftFraction, fmi3UInt64, fmi3UInt64)
NO_CLOCKS_1(SetIntervalDecimal, const fmi3Float64)
NO_CLOCKS_2(SetIntervalFraction, const fmi3UInt64, const fmi3UInt64)
NO_CLOCKS_1(SetShiftDecimal, const fmi3Float64)
NO_CLOCKS_2(SetShiftFraction, const fmi3UInt64, const fmi3UInt64)

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions, (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition", CO_SIMULATION_ONLY);
}

/* Model Exchange's functions: never reached, since fmi3InstantiateModelExchange makes no instance. */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterContinuousTimeMode", CO_SIMULATION_ONLY);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return unsupported(instance, "fmi3CompletedIntegratorStep", CO_SIMULATION_ONLY);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return unsupported(instance, "fmi3SetTime", CO_SIMULATION_ONLY);
}

/* The Model Exchange functions that take an array of `Element` (states, derivatives, indicators). */
#define NO_MODEL_EXCHANGE_ARRAY(Name, Element)                                       \
    fmi3Status fmi3##Name(fmi3Instance instance, Element values[], size_t nValues) { \
        (void)values, (void)nValues;                                                 \
        return unsupported(instance, "fmi3" #Name, CO_SIMULATION_ONLY);              \
    }

NO_MODEL_EXCHANGE_ARRAY(SetContinuousStates, const fmi3Float64)
NO_MODEL_EXCHANGE_ARRAY(GetContinuousStateDerivatives, fmi3Float64)
NO_MODEL_EXCHANGE_ARRAY(GetEventIndicators, fmi3Float64)
NO_MODEL_EXCHANGE_ARRAY(GetContinuousStates, fmi3Float64)
NO_MODEL_EXCHANGE_ARRAY(GetNominalsOfContinuousStates, fmi3Float64)

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return unsupported(instance, "fmi3GetNumberOfEventIndicators", CO_SIMULATION_ONLY);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNumberOfContinuousStates", CO_SIMULATION_ONLY);
}
