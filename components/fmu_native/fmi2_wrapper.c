/* FMI 2.0 co-simulation for any model behind model.h: written once, compiled into every native FMU.
 *
 * The wrapper owns what the standard asks of every FMU, so a model holds only its equations:
 *   - the instance (no global state: instances are independent, also across threads);
 *   - the call order of FMI 2.0's state machine (instantiated, initialization mode, step
 *     complete, terminated), each misplaced call answered with fmi2Error and a log line;
 *   - value references, types, causality and variability from the generated variable table,
 *     and NaN, infinities and the declared min/max of every Real, all checked before a model
 *     setter runs; a refused value returns fmi2Error from the set call itself, is logged with
 *     the variable's name and the value, and leaves the instance as it was, still usable;
 *   - the time grid: start + n * MODEL_BASE_STEP with an integer n; a communication step that
 *     is not a whole multiple of the base step, or a communication point that is not the
 *     instance's time, is refused with fmi2Error;
 *   - FMU state: struct model is plain data, so a saved state is a byte copy (get/set, and
 *     serialization, which is the same bytes behind a header).
 * Errors and warnings are always logged (a host that switched logging off still hears why a
 * call failed); informational messages only with logging on.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

typedef enum { PHASE_INSTANTIATED, PHASE_INITIALIZATION, PHASE_STEP_COMPLETE, PHASE_TERMINATED } phase;

static const char *const PHASE_NAMES[] = {"instantiated", "initialization mode", "step complete", "terminated"};
static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean", "String"};
static const char *const LOG_CATEGORIES[] = {"logAll", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                             "logStatusFatal"};
/* The model description's log categories; a message goes under that of its status (fmi2OK's and
 * fmi2Pending's under logAll). */
#define LOG_CATEGORY_COUNT (sizeof LOG_CATEGORIES / sizeof LOG_CATEGORIES[0])
#define MESSAGE_SIZE 1024 /* a model writes its reason into a buffer of this size (not zeroed: hot path) */
#define STATE_MAGIC 0x4e434653u /* "NCFS" */
#define TIME_TOLERANCE (1e-3 * MODEL_BASE_STEP)
/* How far a host's communication point may stray from the instance's time (float sums of the
 * step): far below a step, far above rounding. */

typedef struct {
    fmi2CallbackFunctions callbacks;
    char *name;
    int logging_on;
    phase phase;
    double start_time;
    long long steps; /* base steps since start_time */
    model *model;
    model *backup; /* the model before a multi-value set, restored when one value is refused */
} instance;

/* What fmi2GetFMUstate saves; the model's bytes follow. */
typedef struct {
    unsigned int magic;
    unsigned int model_bytes;
    char guid[64];
    phase phase;
    double start_time;
    long long steps;
} state_header;

/* -- memory and log ------------------------------------------------------------------------ */

static void *allocate(const fmi2CallbackFunctions *callbacks, size_t size) {
    return callbacks->allocateMemory ? callbacks->allocateMemory(1, size) : calloc(1, size);
}

static void release(const fmi2CallbackFunctions *callbacks, void *memory) {
    if (!memory) return;
    if (callbacks->freeMemory) callbacks->freeMemory(memory);
    else free(memory);
}

/* Hand a message to the host's logger; '%' doubled, since hosts treat it as a format string. */
static void emit(const fmi2CallbackFunctions *callbacks, const char *name, fmi2Status status, const char *text) {
    char escaped[2 * MESSAGE_SIZE];
    size_t out = 0;
    if (!callbacks || !callbacks->logger) return;
    for (const char *c = text; *c && out + 2 < sizeof escaped; ++c) {
        if (*c == '%') escaped[out++] = '%';
        escaped[out++] = *c;
    }
    escaped[out] = '\0';
    callbacks->logger(callbacks->componentEnvironment, name ? name : "", status,
                      LOG_CATEGORIES[status < (fmi2Status)LOG_CATEGORY_COUNT ? status : 0], escaped);
}

static void log_message(const instance *self, fmi2Status status, const char *format, ...) {
    char text[MESSAGE_SIZE];
    va_list arguments;
    if (status == fmi2OK && !self->logging_on) return;
    va_start(arguments, format);
    vsnprintf(text, sizeof text, format, arguments);
    va_end(arguments);
    emit(&self->callbacks, self->name, status, text);
}

static fmi2Status refuse(const instance *self, const char *function, const char *format, ...) {
    char text[MESSAGE_SIZE];
    va_list arguments;
    va_start(arguments, format);
    vsnprintf(text, sizeof text, format, arguments);
    va_end(arguments);
    log_message(self, fmi2Error, "%s: %s", function, text);
    return fmi2Error;
}

static double now(const instance *self) { return self->start_time + (double)self->steps * MODEL_BASE_STEP; }

/* `value` as Python's repr writes it: the fewest digits that read back to it, positional for
 * exponents -4..15 ("60.0", "0.015"), else in exponent form ("1e-05"). */
static void format_real(double value, char *text, size_t size) {
    int digits = 1;
    while (digits < 17) {
        snprintf(text, size, "%.*e", digits - 1, value);
        if (!isfinite(value) || strtod(text, NULL) == value) break;
        ++digits;
    }
    if (!isfinite(value)) {
        snprintf(text, size, "%s", isnan(value) ? "nan" : value > 0 ? "inf" : "-inf");
        return;
    }
    const int exponent = atoi(strchr(text, 'e') + 1);
    if (exponent < -4 || exponent >= 16) {
        snprintf(text, size, "%.*g", digits, value);
        return;
    }
    snprintf(text, size, "%.*f", digits - 1 - exponent > 0 ? digits - 1 - exponent : 0, value);
    if (!strchr(text, '.')) strncat(text, ".0", size - strlen(text) - 1);
}

/* -- checks shared by the get and set functions --------------------------------------------- */

static const variable_info *find_variable(unsigned int vr) {
    if (vr < VARIABLE_COUNT && MODEL_VARIABLES[vr].vr == vr) return &MODEL_VARIABLES[vr];
    for (unsigned int i = 0; i < VARIABLE_COUNT; ++i)
        if (MODEL_VARIABLES[i].vr == vr) return &MODEL_VARIABLES[i];
    return NULL;
}

/* The variable of `vr` if it has `type`, else NULL after logging why. */
static const variable_info *typed_variable(const instance *self, const char *function, unsigned int vr,
                                           variable_type type) {
    const variable_info *variable = find_variable(vr);
    if (!variable) {
        refuse(self, function, "unknown value reference %u", vr);
        return NULL;
    }
    if (variable->type != type) {
        refuse(self, function, "value reference %u is %s, of type %s, not %s", vr, variable->name,
               TYPE_NAMES[variable->type], TYPE_NAMES[type]);
        return NULL;
    }
    return variable;
}

/* Whether FMI 2.0 lets the host set `variable` now; logs why not. */
static int settable(const instance *self, const char *function, const variable_info *variable) {
    const char *why = NULL;
    if (variable->causality == CAUSALITY_OUTPUT || variable->causality == CAUSALITY_CALCULATED_PARAMETER ||
        variable->causality == CAUSALITY_LOCAL || variable->causality == CAUSALITY_INDEPENDENT ||
        variable->variability == VARIABILITY_CONSTANT)
        why = "it is not an input or a parameter";
    else if (self->phase == PHASE_TERMINATED)
        why = "the instance is terminated";
    else if (self->phase == PHASE_STEP_COMPLETE && variable->causality == CAUSALITY_PARAMETER &&
             variable->variability != VARIABILITY_TUNABLE)
        why = "it is fixed after initialization";
    if (!why) return 1;
    refuse(self, function, "%s cannot be set: %s", variable->name, why);
    return 0;
}

static int checked_call(const instance *self, const char *function, const void *array, size_t count) {
    if (!self) return 0;
    if (count > 0 && !array) {
        refuse(self, function, "%zu values but a null array", count);
        return 0;
    }
    return 1;
}

/* -- inquiry, logging, lifecycle ------------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    instance *self = c;
    if (!checked_call(self, "fmi2SetDebugLogging", categories, nCategories)) return fmi2Error;
    for (size_t i = 0; i < nCategories; ++i) {
        int known = 0;
        for (size_t k = 0; k < LOG_CATEGORY_COUNT && categories[i]; ++k)
            known |= strcmp(categories[i], LOG_CATEGORIES[k]) == 0;
        if (!known)
            return refuse(self, "fmi2SetDebugLogging", "unknown log category \"%s\"",
                          categories[i] ? categories[i] : "(null)");
    }
    self->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

static void start_over(instance *self) {
    memset(self->model, 0, model_size());
    model_defaults(self->model);
    self->phase = PHASE_INSTANTIATED;
    self->start_time = 0.0;
    self->steps = 0;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions) return NULL;
    const char *problem = NULL;
    if (!instanceName || !*instanceName) problem = "the instance name is empty";
    else if (fmuType != fmi2CoSimulation) problem = MODEL_IDENTIFIER " is a co-simulation FMU only";
    else if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0)
        problem = "the GUID is not this FMU's (" MODEL_GUID "): is the model description from another build?";
    if (problem) {
        char text[MESSAGE_SIZE];
        snprintf(text, sizeof text, "fmi2Instantiate: %s", problem);
        emit(functions, instanceName, fmi2Error, text);
        return NULL;
    }
    instance *self = allocate(functions, sizeof *self);
    if (!self) return NULL;
    self->callbacks = *functions;
    self->name = allocate(functions, strlen(instanceName) + 1);
    self->model = allocate(functions, model_size());
    self->backup = allocate(functions, model_size());
    if (!self->name || !self->model || !self->backup) {
        release(functions, self->name);
        release(functions, self->model);
        release(functions, self->backup);
        release(functions, self);
        return NULL;
    }
    strcpy(self->name, instanceName);
    self->logging_on = loggingOn != fmi2False;
    start_over(self);
    log_message(self, fmi2OK, "instantiated %s (native, %s)", MODEL_IDENTIFIER, MODEL_GUID);
    return self;
}

void fmi2FreeInstance(fmi2Component c) {
    instance *self = c;
    if (!self) return;
    fmi2CallbackFunctions callbacks = self->callbacks;
    release(&callbacks, self->model);
    release(&callbacks, self->backup);
    release(&callbacks, self->name);
    release(&callbacks, self);
}

static int in_phase(const instance *self, const char *function, phase expected) {
    if (!self) return 0;
    if (self->phase == expected) return 1;
    refuse(self, function, "called in %s; it belongs in %s", PHASE_NAMES[self->phase], PHASE_NAMES[expected]);
    return 0;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    instance *self = c;
    (void)toleranceDefined;
    (void)tolerance;
    if (!in_phase(self, "fmi2SetupExperiment", PHASE_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime))
        return refuse(self, "fmi2SetupExperiment", "startTime = %g is not finite", startTime);
    if (stopTimeDefined && !(stopTime >= startTime))
        return refuse(self, "fmi2SetupExperiment", "stopTime = %g is before startTime = %g", stopTime, startTime);
    self->start_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    instance *self = c;
    if (!in_phase(self, "fmi2EnterInitializationMode", PHASE_INSTANTIATED)) return fmi2Error;
    self->phase = PHASE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    instance *self = c;
    char why[MESSAGE_SIZE];
    why[0] = '\0';
    if (!in_phase(self, "fmi2ExitInitializationMode", PHASE_INITIALIZATION)) return fmi2Error;
    model_status status = model_initialize(self->model, why, sizeof why);
    if (status == MODEL_ERROR || status == MODEL_DISCARD)
        return refuse(self, "fmi2ExitInitializationMode", "%s", why);
    if (status == MODEL_WARNING) log_message(self, fmi2Warning, "%s", why);
    self->phase = PHASE_STEP_COMPLETE;
    return status == MODEL_WARNING ? fmi2Warning : fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    instance *self = c;
    if (!self) return fmi2Error;
    if (self->phase != PHASE_STEP_COMPLETE && self->phase != PHASE_INITIALIZATION)
        return refuse(self, "fmi2Terminate", "called in %s", PHASE_NAMES[self->phase]);
    self->phase = PHASE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    instance *self = c;
    if (!self) return fmi2Error;
    start_over(self);
    return fmi2OK;
}

/* -- values ----------------------------------------------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    instance *self = c;
    if (!checked_call(self, "fmi2GetReal", vr, nvr) || !checked_call(self, "fmi2GetReal", value, nvr))
        return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) {
        if (!typed_variable(self, "fmi2GetReal", vr[i], TYPE_REAL)) return fmi2Error;
        value[i] = model_get_real(self->model, vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    instance *self = c;
    if (!checked_call(self, "fmi2GetInteger", vr, nvr)) return fmi2Error;
    (void)value;
    for (size_t i = 0; i < nvr; ++i) /* no Integer variables: every reference is refused */
        if (!typed_variable(self, "fmi2GetInteger", vr[i], TYPE_INTEGER)) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    instance *self = c;
    if (!checked_call(self, "fmi2GetBoolean", vr, nvr) || !checked_call(self, "fmi2GetBoolean", value, nvr))
        return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) {
        if (!typed_variable(self, "fmi2GetBoolean", vr[i], TYPE_BOOLEAN)) return fmi2Error;
        value[i] = model_get_boolean(self->model, vr[i]) ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    instance *self = c;
    if (!checked_call(self, "fmi2GetString", vr, nvr) || !checked_call(self, "fmi2GetString", value, nvr))
        return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) {
        if (!typed_variable(self, "fmi2GetString", vr[i], TYPE_STRING)) return fmi2Error;
        value[i] = model_get_string(self->model, vr[i]);
    }
    return fmi2OK;
}

/* Log a model's refusal of one value and say fmi2Error. */
static fmi2Status refused_value(const instance *self, const char *function, const variable_info *variable,
                                const char *value, const char *why) {
    return refuse(self, function, "%s = %s refused, nothing changed: %s", variable->name, value, why);
}

/* Set element i of `values` (of the setter's type) to the variable `vr`. */
typedef fmi2Status (*value_setter)(instance *self, const char *function, fmi2ValueReference vr, const void *values,
                                   size_t i);

/* Set every value, or none: a refused value puts back what the earlier ones of the call changed. */
static fmi2Status set_all(instance *self, const char *function, const fmi2ValueReference vr[], size_t nvr,
                          const void *values, value_setter set) {
    if (!checked_call(self, function, vr, nvr) || !checked_call(self, function, values, nvr)) return fmi2Error;
    if (nvr > 1) memcpy(self->backup, self->model, model_size());
    for (size_t i = 0; i < nvr; ++i) {
        if (set(self, function, vr[i], values, i) == fmi2OK) continue;
        if (i > 0) memcpy(self->model, self->backup, model_size());
        return fmi2Error;
    }
    return fmi2OK;
}

/* "must be >= 0 rad" for the declared min (relation ">=") or max ("<="). */
static void bound_message(char *why, size_t size, const char *relation, const variable_info *variable) {
    char bound[40];
    format_real(relation[0] == '>' ? variable->min : variable->max, bound, sizeof bound);
    snprintf(why, size, "must be %s %s%s%s", relation, bound, *variable->unit ? " " : "", variable->unit);
}

static fmi2Status set_real(instance *self, const char *function, fmi2ValueReference vr, const void *values, size_t i) {
    const variable_info *variable = typed_variable(self, function, vr, TYPE_REAL);
    const double value = ((const fmi2Real *)values)[i];
    char why[MESSAGE_SIZE], shown[40];
    why[0] = '\0';
    if (!variable || !settable(self, function, variable)) return fmi2Error;
    if (!isfinite(value)) snprintf(why, sizeof why, "not finite");
    else if (variable->has_min && value < variable->min) bound_message(why, sizeof why, ">=", variable);
    else if (variable->has_max && value > variable->max) bound_message(why, sizeof why, "<=", variable);
    else if (value == model_get_real(self->model, vr)) return fmi2OK; /* hosts re-send unchanged inputs */
    else if (model_set_real(self->model, vr, value, self->phase == PHASE_STEP_COMPLETE, why, sizeof why) == MODEL_OK)
        return fmi2OK;
    format_real(value, shown, sizeof shown);
    return refused_value(self, function, variable, shown, why);
}

static fmi2Status set_boolean(instance *self, const char *function, fmi2ValueReference vr, const void *values,
                              size_t i) {
    const variable_info *variable = typed_variable(self, function, vr, TYPE_BOOLEAN);
    const int flag = ((const fmi2Boolean *)values)[i] != fmi2False;
    char why[MESSAGE_SIZE];
    why[0] = '\0';
    if (!variable || !settable(self, function, variable)) return fmi2Error;
    if (flag == model_get_boolean(self->model, vr) ||
        model_set_boolean(self->model, vr, flag, self->phase == PHASE_STEP_COMPLETE, why, sizeof why) == MODEL_OK)
        return fmi2OK;
    return refused_value(self, function, variable, flag ? "true" : "false", why);
}

static fmi2Status set_string(instance *self, const char *function, fmi2ValueReference vr, const void *values,
                             size_t i) {
    const variable_info *variable = typed_variable(self, function, vr, TYPE_STRING);
    const char *text = ((const fmi2String *)values)[i];
    char why[MESSAGE_SIZE], shown[MESSAGE_SIZE / 2];
    why[0] = '\0';
    if (!variable || !settable(self, function, variable)) return fmi2Error;
    if (!text) return refused_value(self, function, variable, "(null)", "a String value cannot be null");
    if (strcmp(text, model_get_string(self->model, vr)) == 0 ||
        model_set_string(self->model, vr, text, self->phase == PHASE_STEP_COMPLETE, why, sizeof why) == MODEL_OK)
        return fmi2OK;
    snprintf(shown, sizeof shown, "'%s'", text);
    return refused_value(self, function, variable, shown, why);
}

static fmi2Status set_integer(instance *self, const char *function, fmi2ValueReference vr, const void *values,
                              size_t i) {
    (void)values, (void)i; /* no Integer variables: typed_variable refuses every reference */
    return typed_variable(self, function, vr, TYPE_INTEGER) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    return set_all(c, "fmi2SetReal", vr, nvr, value, set_real);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    return set_all(c, "fmi2SetInteger", vr, nvr, value, set_integer);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    return set_all(c, "fmi2SetBoolean", vr, nvr, value, set_boolean);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    return set_all(c, "fmi2SetString", vr, nvr, value, set_string);
}

/* -- FMU state -------------------------------------------------------------------------------- */

static size_t state_size(void) { return sizeof(state_header) + model_size(); }

static void save(const instance *self, state_header *state) {
    memset(state, 0, sizeof *state);
    state->magic = STATE_MAGIC;
    state->model_bytes = (unsigned int)model_size();
    strncpy(state->guid, MODEL_GUID, sizeof state->guid - 1);
    state->phase = self->phase;
    state->start_time = self->start_time;
    state->steps = self->steps;
    memcpy(state + 1, self->model, model_size());
}

/* Whether `state` was saved by this FMU (same build, same model layout). */
static int is_our_state(const state_header *state) {
    return state->magic == STATE_MAGIC && state->model_bytes == model_size() &&
           strncmp(state->guid, MODEL_GUID, sizeof state->guid) == 0 && state->phase >= PHASE_INSTANTIATED &&
           state->phase <= PHASE_TERMINATED;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    instance *self = c;
    if (!checked_call(self, "fmi2GetFMUstate", FMUstate, 1)) return fmi2Error;
    state_header *state = *FMUstate ? *FMUstate : allocate(&self->callbacks, state_size());
    if (!state) return refuse(self, "fmi2GetFMUstate", "out of memory");
    save(self, state);
    *FMUstate = state;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    instance *self = c;
    const state_header *state = FMUstate;
    if (!checked_call(self, "fmi2SetFMUstate", FMUstate, 1)) return fmi2Error;
    if (!is_our_state(state)) return refuse(self, "fmi2SetFMUstate", "the state was not saved by this FMU");
    self->phase = state->phase;
    self->start_time = state->start_time;
    self->steps = state->steps;
    memcpy(self->model, state + 1, model_size());
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    instance *self = c;
    if (!checked_call(self, "fmi2FreeFMUstate", FMUstate, 1)) return fmi2Error;
    release(&self->callbacks, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    instance *self = c;
    if (!checked_call(self, "fmi2SerializedFMUstateSize", FMUstate, 1) ||
        !checked_call(self, "fmi2SerializedFMUstateSize", size, 1))
        return fmi2Error;
    *size = state_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    instance *self = c;
    if (!checked_call(self, "fmi2SerializeFMUstate", FMUstate, 1) ||
        !checked_call(self, "fmi2SerializeFMUstate", serializedState, 1))
        return fmi2Error;
    if (size < state_size())
        return refuse(self, "fmi2SerializeFMUstate", "%zu bytes given, %zu needed", size, state_size());
    memcpy(serializedState, FMUstate, state_size());
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    instance *self = c;
    state_header header;
    if (!checked_call(self, "fmi2DeSerializeFMUstate", serializedState, 1) ||
        !checked_call(self, "fmi2DeSerializeFMUstate", FMUstate, 1))
        return fmi2Error;
    if (size != state_size())
        return refuse(self, "fmi2DeSerializeFMUstate", "%zu bytes given; a state of this FMU has %zu", size,
                      state_size());
    memcpy(&header, serializedState, sizeof header);
    if (!is_our_state(&header))
        return refuse(self, "fmi2DeSerializeFMUstate", "the bytes are not a state saved by this FMU");
    void *state = *FMUstate ? *FMUstate : allocate(&self->callbacks, state_size());
    if (!state) return refuse(self, "fmi2DeSerializeFMUstate", "out of memory");
    memcpy(state, serializedState, size);
    *FMUstate = state;
    return fmi2OK;
}

/* -- what this FMU does not provide ------------------------------------------------------------ */

static fmi2Status unsupported(fmi2Component c, const char *function, const char *capability) {
    instance *self = c;
    if (!self) return fmi2Error;
    return refuse(self, function, "not supported (the model description declares %s)", capability);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative", "no providesDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives", "no maxOutputDerivativeOrder");
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep", "no asynchronous steps: fmi2DoStep never returns fmi2Pending");
}

/* -- stepping ---------------------------------------------------------------------------------- */

/* How many base steps make `step`, or 0 unless it is a whole, positive multiple. */
static long long base_steps_in(double step) {
    if (!(isfinite(step) && step > 0.0)) return 0;
    double count = floor(step / MODEL_BASE_STEP + 0.5);
    if (count < 1.0 || count > 1e12 || fabs(count * MODEL_BASE_STEP - step) > 1e-9 * (step > 1.0 ? step : 1.0))
        return 0;
    return (long long)count;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    instance *self = c;
    const char *function = "fmi2DoStep";
    char why[MESSAGE_SIZE];
    why[0] = '\0';
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!in_phase(self, function, PHASE_STEP_COMPLETE)) return fmi2Error;
    long long count = base_steps_in(communicationStepSize);
    if (count == 0 || !(fabs(currentCommunicationPoint - now(self)) <= TIME_TOLERANCE)) {
        char step[40], point[40], time[40]; /* formatted only when refusing: this is the hot path */
        format_real(communicationStepSize, step, sizeof step);
        format_real(currentCommunicationPoint, point, sizeof point);
        format_real(now(self), time, sizeof time);
        if (count == 0)
            return refuse(self, function, "communication step %s s at t = %s s is not a whole multiple of the %g s "
                          "base step; the step is refused", step, point, MODEL_BASE_STEP);
        return refuse(self, function, "currentCommunicationPoint = %s s, but the instance is at t = %s s; the step "
                      "is refused", point, time);
    }
    fmi2Status result = fmi2OK;
    while (count > 0) { /* a model counts its steps in an int */
        int chunk = count > 1000000 ? 1000000 : (int)count;
        model_status status = model_step(self->model, chunk, why, sizeof why);
        if (status == MODEL_DISCARD || status == MODEL_ERROR) {
            log_message(self, fmi2Discard, "%s", why);
            return fmi2Discard;
        }
        if (status == MODEL_WARNING) {
            log_message(self, fmi2Warning, "%s", why);
            result = fmi2Warning;
        }
        self->steps += chunk;
        count -= chunk;
    }
    return result;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s, (void)value;
    return unsupported(c, "fmi2GetStatus", "no asynchronous steps, so there is no pending status");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    instance *self = c;
    if (!checked_call(self, "fmi2GetRealStatus", value, 1)) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return refuse(self, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime is a Real status");
    *value = now(self);
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s, (void)value;
    return unsupported(c, "fmi2GetIntegerStatus", "no Integer status in FMI 2.0");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    instance *self = c;
    if (!checked_call(self, "fmi2GetBooleanStatus", value, 1)) return fmi2Error;
    if (s != fmi2Terminated) return refuse(self, "fmi2GetBooleanStatus", "only fmi2Terminated is a Boolean status");
    *value = fmi2False; /* the models never end a simulation themselves */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s, (void)value;
    return unsupported(c, "fmi2GetStringStatus", "no asynchronous steps, so there is no pending status");
}
