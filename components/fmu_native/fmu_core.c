/* The version-independent half of every native FMU (fmu_core.h): instance, call order, checks,
 * values, time grid, stepping and FMU state. */
#include "fmu_core.h"

#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const TYPE_NAMES[TYPE_COUNT] = {
    [TYPE_FLOAT64] = "Float64", [TYPE_FLOAT32] = "Float32", [TYPE_INT8] = "Int8",       [TYPE_UINT8] = "UInt8",
    [TYPE_INT16] = "Int16",     [TYPE_UINT16] = "UInt16",   [TYPE_INT32] = "Int32",     [TYPE_UINT32] = "UInt32",
    [TYPE_INT64] = "Int64",     [TYPE_UINT64] = "UInt64",   [TYPE_BOOLEAN] = "Boolean", [TYPE_STRING] = "String",
    [TYPE_BINARY] = "Binary",   [TYPE_CLOCK] = "Clock"};
static const char *const LOG_CATEGORIES[] = {"logAll", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                             "logStatusFatal"};
/* The model description's log categories; a message goes under that of its status (FMU_OK's
 * under logAll). */
#define LOG_CATEGORY_COUNT (sizeof LOG_CATEGORIES / sizeof LOG_CATEGORIES[0])
#define MESSAGE_SIZE 1024 /* a model writes its reason into a buffer of this size (not zeroed: hot path) */
#define STATE_MAGIC 0x4e434653u /* "NCFS" */
#define INSTANCE_MAGIC 0x4e434649u /* "NCFI": fmu_instance.magic of a live instance */
#define MAX_STEPS (1LL << 53) /* a state's step count: exact as a double, far beyond any run */
#define TIME_TOLERANCE (1e-3 * MODEL_BASE_STEP)
/* How far a host's communication point may stray from the instance's time (float sums of the
 * step): far below a step, far above rounding. */
#define SNAP_TOLERANCE(tick) fmin(1e-12 * fmax(1.0, fabs(tick)), 1e-3 * TIME_TOLERANCE)
/* How close a step's end must be to a tick to land on it: a few roundings of a float sum, far
 * below TIME_TOLERANCE, so that the instance's time never strays from a host's by more than its
 * own rounding (with TIME_TOLERANCE here, a 1e-5 s step left the instance 1e-5 s behind its host,
 * and the next step's communication point a hair beyond the tolerance). */

/* What fmu_get_state saves; the model's bytes follow. */
typedef struct {
    unsigned int magic;
    unsigned int model_bytes;
    char guid[64];
    fmu_phase phase;
    double start_time;
    long long steps;
    double time;
} state_header;

/* -- log ---------------------------------------------------------------------------------------- */

static void emit(const fmu_api *api, const void *host, const char *name, fmu_status status, const char *text) {
    api->log(host, name ? name : "", status, LOG_CATEGORIES[status < (fmu_status)LOG_CATEGORY_COUNT ? status : 0],
             text);
}

void fmu_log(const fmu_instance *self, fmu_status status, const char *format, ...) {
    char text[MESSAGE_SIZE];
    va_list arguments;
    if (status == FMU_OK && !self->logging_on) return;
    va_start(arguments, format);
    vsnprintf(text, sizeof text, format, arguments);
    va_end(arguments);
    emit(self->api, self->host, self->name, status, text);
}

fmu_status fmu_refuse(const fmu_instance *self, const char *function, const char *format, ...) {
    char text[MESSAGE_SIZE];
    va_list arguments;
    va_start(arguments, format);
    vsnprintf(text, sizeof text, format, arguments);
    va_end(arguments);
    fmu_log(self, FMU_ERROR, "%s: %s", function, text);
    return FMU_ERROR;
}

/* Whether `self` is an instance that fmu_free has not released. */
static int is_instance(const fmu_instance *self) { return self && self->magic == INSTANCE_MAGIC; }

fmu_status fmu_unsupported(const fmu_instance *self, const char *function, const char *capability) {
    if (!is_instance(self)) return FMU_ERROR;
    return fmu_refuse(self, function, "not supported (the model description declares %s)", capability);
}

int fmu_checked_call(const fmu_instance *self, const char *function, const void *array, size_t count) {
    if (!is_instance(self)) return 0;
    if (count > 0 && !array) {
        fmu_refuse(self, function, "%zu values but a null array", count);
        return 0;
    }
    return 1;
}

double fmu_time(const fmu_instance *self) { return self->time; }

/* model.h: Python's repr of `value`, the fewest digits that read back to it ("60.0", "0.015",
 * "1e-05", "1.2345678901234568e+16", "nan", "-inf"). */
void format_real(double value, char *text, size_t size) {
    if (!isfinite(value)) {
        snprintf(text, size, "%s", isnan(value) ? "nan" : value > 0 ? "inf" : "-inf");
        return;
    }
    char digits[40];
    int precision = 1;
    for (; precision < 17; ++precision) {
        snprintf(digits, sizeof digits, "%.*e", precision - 1, value);
        if (strtod(digits, NULL) == value) break;
    }
    snprintf(digits, sizeof digits, "%.*e", precision - 1, value);
    const int exponent = atoi(strchr(digits, 'e') + 1);
    if (exponent < -4 || exponent >= 16) { /* repr's exponent form: the digits as %e writes them */
        snprintf(text, size, "%s", digits);
        return;
    }
    const int decimals = precision - 1 - exponent;
    snprintf(text, size, "%.*f%s", decimals > 0 ? decimals : 0, value, decimals > 0 ? "" : ".0");
}

/* -- instance and call order ---------------------------------------------------------------------- */

void fmu_refuse_instance(const fmu_api *api, const void *host, const char *function, const char *name,
                         const char *problem) {
    char text[MESSAGE_SIZE];
    snprintf(text, sizeof text, "%s: %s", function, problem);
    emit(api, host, name, FMU_ERROR, text);
}

static void start_over(fmu_instance *self) {
    memset(self->model, 0, model_size());
    model_defaults(self->model);
    self->phase = PHASE_INSTANTIATED;
    self->start_time = 0.0;
    self->steps = 0;
    self->time = 0.0;
}

fmu_instance *fmu_instantiate(const fmu_api *api, const void *host, const char *function, const char *name,
                              const char *token, int logging_on) {
    const char *problem = NULL;
    if (!name || !*name) problem = "the instance name is empty";
    else if (!token || strcmp(token, MODEL_GUID) != 0)
        problem = "the GUID is not this FMU's (" MODEL_GUID "): is the model description from another build?";
    if (problem) {
        fmu_refuse_instance(api, host, function, name, problem);
        return NULL;
    }
    fmu_instance *self = api->allocate(host, sizeof *self);
    if (!self) return NULL;
    self->api = api;
    self->host = api->allocate(host, api->host_size);
    self->name = api->allocate(host, strlen(name) + 1);
    self->model = api->allocate(host, model_size());
    self->backup = api->allocate(host, model_size());
    if (!self->host || !self->name || !self->model || !self->backup) {
        api->release(host, self->host);
        api->release(host, self->name);
        api->release(host, self->model);
        api->release(host, self->backup);
        api->release(host, self);
        return NULL;
    }
    self->magic = INSTANCE_MAGIC;
    memcpy(self->host, host, api->host_size);
    strcpy(self->name, name);
    self->logging_on = logging_on;
    start_over(self);
    fmu_log(self, FMU_OK, "instantiated %s (native, %s)", MODEL_IDENTIFIER, MODEL_GUID);
    return self;
}

void fmu_free(fmu_instance *self) {
    if (!is_instance(self)) return;
    self->magic = 0; /* a second free, or a call after this one, finds no instance */
    const fmu_api *api = self->api;
    void *host = self->host;
    api->release(host, self->model);
    api->release(host, self->backup);
    api->release(host, self->name);
    api->release(host, self);
    api->release(host, host); /* the release function reads what it needs before it frees */
}

fmu_status fmu_set_debug_logging(fmu_instance *self, const char *function, int logging_on, size_t count,
                                 const char *const categories[]) {
    if (!fmu_checked_call(self, function, categories, count)) return FMU_ERROR;
    for (size_t i = 0; i < count; ++i) {
        int known = 0;
        for (size_t k = 0; k < LOG_CATEGORY_COUNT && categories[i]; ++k)
            known |= strcmp(categories[i], LOG_CATEGORIES[k]) == 0;
        if (!known)
            return fmu_refuse(self, function, "unknown log category \"%s\"", categories[i] ? categories[i] : "(null)");
    }
    self->logging_on = logging_on;
    return FMU_OK;
}

static int in_phase(const fmu_instance *self, const char *function, fmu_phase expected) {
    if (!is_instance(self)) return 0;
    if (self->phase == expected) return 1;
    fmu_refuse(self, function, "called in %s; it belongs in %s", self->api->phase_names[self->phase],
               self->api->phase_names[expected]);
    return 0;
}

fmu_status fmu_setup_experiment(fmu_instance *self, const char *function, double start_time, int stop_time_defined,
                                double stop_time) {
    if (!in_phase(self, function, PHASE_INSTANTIATED)) return FMU_ERROR;
    if (!isfinite(start_time)) return fmu_refuse(self, function, "startTime = %g is not finite", start_time);
    if (stop_time_defined && !(stop_time >= start_time))
        return fmu_refuse(self, function, "stopTime = %g is before startTime = %g", stop_time, start_time);
    self->start_time = start_time;
    self->time = start_time;
    return FMU_OK;
}

fmu_status fmu_enter_initialization(fmu_instance *self, const char *function) {
    if (!in_phase(self, function, PHASE_INSTANTIATED)) return FMU_ERROR;
    self->phase = PHASE_INITIALIZATION;
    return FMU_OK;
}

fmu_status fmu_exit_initialization(fmu_instance *self, const char *function) {
    char why[MESSAGE_SIZE];
    why[0] = '\0';
    if (!in_phase(self, function, PHASE_INITIALIZATION)) return FMU_ERROR;
    model_status status = model_initialize(self->model, why, sizeof why);
    if (status == MODEL_ERROR || status == MODEL_DISCARD) return fmu_refuse(self, function, "%s", why);
    if (status == MODEL_WARNING) fmu_log(self, FMU_WARNING, "%s", why); /* see model.h: the call is OK */
    self->phase = PHASE_STEP_COMPLETE;
    return FMU_OK;
}

fmu_status fmu_terminate(fmu_instance *self, const char *function) {
    if (!is_instance(self)) return FMU_ERROR;
    if (self->phase != PHASE_STEP_COMPLETE && self->phase != PHASE_INITIALIZATION)
        return fmu_refuse(self, function, "called in %s", self->api->phase_names[self->phase]);
    self->phase = PHASE_TERMINATED;
    return FMU_OK;
}

fmu_status fmu_reset(fmu_instance *self) {
    if (!is_instance(self)) return FMU_ERROR;
    start_over(self);
    return FMU_OK;
}

/* -- checks shared by the get and set functions ------------------------------------------------- */

static const variable_info *find_variable(unsigned int vr) {
    if (vr < VARIABLE_COUNT && MODEL_VARIABLES[vr].vr == vr) return &MODEL_VARIABLES[vr];
    for (unsigned int i = 0; i < VARIABLE_COUNT; ++i)
        if (MODEL_VARIABLES[i].vr == vr) return &MODEL_VARIABLES[i];
    return NULL;
}

static const char *type_name(const fmu_instance *self, variable_type type) {
    const char *const *names = self->api->type_names;
    return names && names[type] ? names[type] : TYPE_NAMES[type];
}

/* The variable of `vr` if it has `type`, else NULL after logging why. */
static const variable_info *typed_variable(const fmu_instance *self, const char *function, unsigned int vr,
                                           variable_type type) {
    const variable_info *variable = find_variable(vr);
    if (!variable) {
        fmu_refuse(self, function, "unknown value reference %u", vr);
        return NULL;
    }
    if (variable->type != type) {
        fmu_refuse(self, function, "value reference %u is %s, of type %s, not %s", vr, variable->name,
                   type_name(self, variable->type), type_name(self, type));
        return NULL;
    }
    return variable;
}

/* Whether the host may set `variable` now; logs why not. */
static int settable(const fmu_instance *self, const char *function, const variable_info *variable) {
    const char *why = NULL;
    if (variable->causality == CAUSALITY_OUTPUT || variable->causality == CAUSALITY_CALCULATED_PARAMETER ||
        variable->causality == CAUSALITY_LOCAL || variable->causality == CAUSALITY_INDEPENDENT ||
        variable->variability == VARIABILITY_CONSTANT)
        why = "it is not an input or a parameter";
    else if (self->phase == PHASE_TERMINATED) why = "the instance is terminated";
    else if (self->phase == PHASE_STEP_COMPLETE && variable->causality == CAUSALITY_PARAMETER &&
             variable->variability != VARIABILITY_TUNABLE)
        why = "it is fixed after initialization";
    if (!why) return 1;
    fmu_refuse(self, function, "%s cannot be set: %s", variable->name, why);
    return 0;
}

int fmu_check_values(const fmu_instance *self, const char *function, variable_type type, const unsigned int vr[],
                     size_t nvr, const void *values) {
    if (!fmu_checked_call(self, function, vr, nvr) || !fmu_checked_call(self, function, values, nvr)) return 0;
    for (size_t i = 0; i < nvr; ++i)
        if (!typed_variable(self, function, vr[i], type)) return 0;
    return 1;
}

/* -- values ----------------------------------------------------------------------------------------- */

fmu_status fmu_get_float64(const fmu_instance *self, const char *function, const unsigned int vr[], size_t nvr,
                           double values[]) {
    if (!fmu_check_values(self, function, TYPE_FLOAT64, vr, nvr, values)) return FMU_ERROR;
    for (size_t i = 0; i < nvr; ++i) /* the independent variable (FMI 3.0's time) is the instance's */
        values[i] = find_variable(vr[i])->causality == CAUSALITY_INDEPENDENT ? fmu_time(self)
                                                                             : model_get_real(self->model, vr[i]);
    return FMU_OK;
}

fmu_status fmu_get_string(const fmu_instance *self, const char *function, const unsigned int vr[], size_t nvr,
                          const char *values[]) {
    if (!fmu_check_values(self, function, TYPE_STRING, vr, nvr, values)) return FMU_ERROR;
    for (size_t i = 0; i < nvr; ++i) values[i] = model_get_string(self->model, vr[i]);
    return FMU_OK;
}

/* Log a model's refusal of one value and say FMU_ERROR. */
static fmu_status refused_value(const fmu_instance *self, const char *function, const variable_info *variable,
                                const char *value, const char *why) {
    return fmu_refuse(self, function, "%s = %s refused, nothing changed: %s", variable->name, value, why);
}

/* Set element i of `values` (of the setter's type) to the variable `vr`; `flag_at` reads a Boolean. */
typedef fmu_status (*value_setter)(fmu_instance *self, const char *function, unsigned int vr, const void *values,
                                   size_t i, int (*flag_at)(const void *values, size_t i));

/* Set every value, or none: a refused value puts back what the earlier ones of the call changed. */
static fmu_status set_all(fmu_instance *self, const char *function, const unsigned int vr[], size_t nvr,
                          const void *values, value_setter set, int (*flag_at)(const void *values, size_t i)) {
    if (!fmu_checked_call(self, function, vr, nvr) || !fmu_checked_call(self, function, values, nvr)) return FMU_ERROR;
    if (nvr > 1) memcpy(self->backup, self->model, model_size());
    for (size_t i = 0; i < nvr; ++i) {
        if (set(self, function, vr[i], values, i, flag_at) == FMU_OK) continue;
        if (i > 0) memcpy(self->model, self->backup, model_size());
        return FMU_ERROR;
    }
    return FMU_OK;
}

/* "must be >= 0 rad" for the declared min (relation ">=") or max ("<="). */
static void bound_message(char *why, size_t size, const char *relation, const variable_info *variable) {
    char bound[40];
    format_real(relation[0] == '>' ? variable->min : variable->max, bound, sizeof bound);
    snprintf(why, size, "must be %s %s%s%s", relation, bound, *variable->unit ? " " : "", variable->unit);
}

/* Whether `value` is one no set call of `variable` accepts (not finite, outside the declared
 * min/max): 1 with `why`, or 0. What the model adds, it checks itself. */
static int declared_problem(const variable_info *variable, double value, char *why, size_t size) {
    if (!isfinite(value)) snprintf(why, size, "not finite");
    else if (variable->has_min && value < variable->min) bound_message(why, size, ">=", variable);
    else if (variable->has_max && value > variable->max) bound_message(why, size, "<=", variable);
    else return 0;
    return 1;
}

static fmu_status set_real(fmu_instance *self, const char *function, unsigned int vr, const void *values, size_t i,
                           int (*flag_at)(const void *values, size_t i)) {
    const variable_info *variable = typed_variable(self, function, vr, TYPE_FLOAT64);
    const double value = ((const double *)values)[i];
    char why[MESSAGE_SIZE], shown[40];
    why[0] = '\0';
    (void)flag_at;
    if (!variable || !settable(self, function, variable)) return FMU_ERROR;
    if (!declared_problem(variable, value, why, sizeof why)) {
        if (value == model_get_real(self->model, vr)) return FMU_OK; /* hosts re-send unchanged inputs */
        if (model_set_real(self->model, vr, value, self->phase == PHASE_STEP_COMPLETE, why, sizeof why) == MODEL_OK)
            return FMU_OK;
    }
    format_real(value, shown, sizeof shown);
    return refused_value(self, function, variable, shown, why);
}

static fmu_status set_boolean(fmu_instance *self, const char *function, unsigned int vr, const void *values, size_t i,
                              int (*flag_at)(const void *values, size_t i)) {
    const variable_info *variable = typed_variable(self, function, vr, TYPE_BOOLEAN);
    char why[MESSAGE_SIZE];
    why[0] = '\0';
    if (!variable || !settable(self, function, variable)) return FMU_ERROR;
    const int flag = flag_at(values, i) != 0;
    if (flag == model_get_boolean(self->model, vr) ||
        model_set_boolean(self->model, vr, flag, self->phase == PHASE_STEP_COMPLETE, why, sizeof why) == MODEL_OK)
        return FMU_OK;
    return refused_value(self, function, variable, flag ? "true" : "false", why);
}

static fmu_status set_string(fmu_instance *self, const char *function, unsigned int vr, const void *values, size_t i,
                             int (*flag_at)(const void *values, size_t i)) {
    const variable_info *variable = typed_variable(self, function, vr, TYPE_STRING);
    const char *text = ((const char *const *)values)[i];
    char why[MESSAGE_SIZE], shown[MESSAGE_SIZE / 2];
    why[0] = '\0';
    (void)flag_at;
    if (!variable || !settable(self, function, variable)) return FMU_ERROR;
    if (!text) return refused_value(self, function, variable, "(null)", "a String value cannot be null");
    if (strcmp(text, model_get_string(self->model, vr)) == 0 ||
        model_set_string(self->model, vr, text, self->phase == PHASE_STEP_COMPLETE, why, sizeof why) == MODEL_OK)
        return FMU_OK;
    snprintf(shown, sizeof shown, "'%s'", text);
    return refused_value(self, function, variable, shown, why);
}

fmu_status fmu_set_float64(fmu_instance *self, const char *function, const unsigned int vr[], size_t nvr,
                           const double values[]) {
    return set_all(self, function, vr, nvr, values, set_real, NULL);
}

fmu_status fmu_set_string(fmu_instance *self, const char *function, const unsigned int vr[], size_t nvr,
                          const char *const values[]) {
    return set_all(self, function, vr, nvr, values, set_string, NULL);
}

fmu_status fmu_set_boolean(fmu_instance *self, const char *function, const unsigned int vr[], size_t nvr,
                           const void *values, int (*flag_at)(const void *values, size_t i)) {
    return set_all(self, function, vr, nvr, values, set_boolean, flag_at);
}

/* -- stepping ----------------------------------------------------------------------------------------- */

/* How many base steps make `step`, or 0 unless it is a whole, positive multiple. */
static long long base_steps_in(double step) {
    double count = floor(step / MODEL_BASE_STEP + 0.5);
    if (count < 1.0 || count > 1e12 || fabs(count * MODEL_BASE_STEP - step) > 1e-9 * (step > 1.0 ? step : 1.0))
        return 0;
    return (long long)count;
}

/* The time of base tick `tick`. */
static double tick_time(const fmu_instance *self, long long tick) {
    return self->start_time + (double)tick * MODEL_BASE_STEP;
}

/* How many ticks not yet run fall in a step of `size` from the instance's time: those k with
 * tick_time(k) <= time + size + TIME_TOLERANCE, from the tick index, not summed (a double: a
 * huge step's count may not fit an integer). */
static double ticks_due(const fmu_instance *self, double size) {
    const double last = floor((self->time + size + TIME_TOLERANCE - self->start_time) / MODEL_BASE_STEP);
    return last > (double)self->steps ? last - (double)self->steps : 0.0;
}

/* Log a model's refusal (FMU_DISCARD) or warning (the call is OK, see model.h). */
static fmu_status model_answer(const fmu_instance *self, model_status status, const char *why) {
    if (status == MODEL_DISCARD || status == MODEL_ERROR) {
        fmu_log(self, FMU_DISCARD, "%s", why);
        return FMU_DISCARD;
    }
    if (status == MODEL_WARNING) fmu_log(self, FMU_WARNING, "%s", why);
    return FMU_OK;
}

/* `count` whole base steps (today's path, bit for bit): the model runs them in chunks that fit
 * its int. */
static fmu_status whole_steps(fmu_instance *self, long long count) {
    char why[MESSAGE_SIZE];
    why[0] = '\0';
    while (count > 0) {
        int chunk = count > 1000000 ? 1000000 : (int)count;
        if (model_answer(self, model_step(self->model, chunk, why, sizeof why), why) != FMU_OK) return FMU_DISCARD;
        self->steps += chunk;
        count -= chunk;
    }
    return FMU_OK;
}

/* A step that is not a whole multiple: the `due` ticks that fall in it, and `size` seconds for a
 * model that integrates in continuous time (model_step_partial). Nothing advances if it refuses. */
static fmu_status partial_step(fmu_instance *self, int due, double size) {
    char why[MESSAGE_SIZE];
    why[0] = '\0';
    if (model_answer(self, model_step_partial(self->model, due, size, why, sizeof why), why) != FMU_OK)
        return FMU_DISCARD;
    self->steps += due;
    return FMU_OK;
}

fmu_status fmu_do_step(fmu_instance *self, const char *function, double point, double size) {
    if (!in_phase(self, function, PHASE_STEP_COMPLETE)) return FMU_ERROR;
    const int positive = isfinite(size) && size > 0.0;
    if (!positive || !(fabs(point - self->time) <= TIME_TOLERANCE)) {
        char step[40], at[40], time[40]; /* formatted only when refusing: this is the hot path */
        format_real(size, step, sizeof step);
        format_real(point, at, sizeof at);
        format_real(self->time, time, sizeof time);
        if (!positive)
            return fmu_refuse(self, function,
                              "communication step %s s at t = %s s is not a positive, finite "
                              "duration; the step is refused",
                              step, at);
        return fmu_refuse(self, function,
                          "currentCommunicationPoint = %s s, but the instance is at t = %s s; the "
                          "step is refused",
                          at, time);
    }
    const long long count = base_steps_in(size), before = self->steps;
    const double due = ticks_due(self, size);
    const int whole = count > 0 && (double)count == due;
    if (!whole && due > INT_MAX) {
        char step[40];
        format_real(size, step, sizeof step);
        return fmu_refuse(self, function,
                          "communication step %s s holds more than %d base steps and is not a whole "
                          "multiple of the %g s base step; the step is refused",
                          step, INT_MAX, MODEL_BASE_STEP);
    }
    const fmu_status status = whole ? whole_steps(self, count) : partial_step(self, (int)due, size);
    const double end = self->time + size, tick = tick_time(self, self->steps);
    if (status == FMU_OK) /* on its tick, as a whole multiple lands, unless the step ends between ticks */
        self->time = fabs(end - tick) <= SNAP_TOLERANCE(tick) ? tick : end;
    else if (self->steps != before) /* a long step refused midway keeps the chunks it ran */ self->time = tick;
    return status;
}

/* -- FMU state ------------------------------------------------------------------------------------------ */

static size_t state_size(void) { return sizeof(state_header) + model_size(); }

static void save(const fmu_instance *self, state_header *state) {
    memset(state, 0, sizeof *state);
    state->magic = STATE_MAGIC;
    state->model_bytes = (unsigned int)model_size();
    strncpy(state->guid, MODEL_GUID, sizeof state->guid - 1);
    state->phase = self->phase;
    state->start_time = self->start_time;
    state->steps = self->steps;
    state->time = self->time;
    memcpy(state + 1, self->model, model_size());
}

/* Whether `state` was saved by this FMU (same build, same model layout). */
static int is_our_state(const state_header *state) {
    return state->magic == STATE_MAGIC && state->model_bytes == model_size() &&
           strncmp(state->guid, MODEL_GUID, sizeof state->guid) == 0;
}

/* Whether the header of a state of this FMU is not one fmu_get_state saves: 1 with `why`, or 0. */
static int header_problem(const state_header *state, char *why, size_t size) {
    char shown[40];
    if (!(state->phase >= PHASE_INSTANTIATED && state->phase <= PHASE_TERMINATED))
        snprintf(why, size, "phase = %d is not a phase", (int)state->phase);
    else if (!isfinite(state->start_time)) {
        format_real(state->start_time, shown, sizeof shown);
        snprintf(why, size, "startTime = %s is not a finite time", shown);
    } else if (state->steps < 0 || state->steps > MAX_STEPS)
        snprintf(why, size, "steps = %lld is not a step count in [0, 2**53]", state->steps);
    else if (state->steps > 0 && state->phase != PHASE_STEP_COMPLETE && state->phase != PHASE_TERMINATED)
        snprintf(why, size, "steps = %lld before initialization has ended", state->steps);
    else if (!(fabs(state->time - (state->start_time + (double)state->steps * MODEL_BASE_STEP)) <= MODEL_BASE_STEP)) {
        format_real(state->time, shown, sizeof shown);
        snprintf(why, size, "time = %s s is not within a base step of tick %lld", shown, state->steps);
    } else return 0;
    return 1;
}

/* Whether one of `candidate`'s Float64 variables is a value no set call accepts (not finite,
 * outside the declared min/max; the independent variable is the instance's): 1 with `why`, or 0. */
static int value_problem(const model *candidate, char *why, size_t size) {
    for (unsigned int i = 0; i < VARIABLE_COUNT; ++i) {
        const variable_info *variable = &MODEL_VARIABLES[i];
        if (variable->type != TYPE_FLOAT64 || variable->causality == CAUSALITY_INDEPENDENT) continue;
        const double value = model_get_real(candidate, variable->vr);
        char bound[MESSAGE_SIZE / 2], shown[40];
        if (!declared_problem(variable, value, bound, sizeof bound)) continue;
        format_real(value, shown, sizeof shown);
        snprintf(why, size, "%s = %s: %s", variable->name, shown, bound);
        return 1;
    }
    return 0;
}

/* Whether `state` (its header) with `model_bytes` (the model after it, which may be anywhere in
 * memory) is a state this FMU could have saved; refused with a log line if not. The candidate
 * model is checked in the instance's backup, which no call keeps anything in. */
static int acceptable_state(fmu_instance *self, const char *function, const state_header *state,
                            const void *model_bytes) {
    char why[MESSAGE_SIZE];
    why[0] = '\0';
    if (!is_our_state(state)) {
        fmu_refuse(self, function, "the state was not saved by this FMU");
        return 0;
    }
    memcpy(self->backup, model_bytes, model_size());
    if (!header_problem(state, why, sizeof why) && !value_problem(self->backup, why, sizeof why) &&
        model_check(self->backup, why, sizeof why) == MODEL_OK)
        return 1;
    fmu_refuse(self, function, "the state is refused, nothing changed: %s", why);
    return 0;
}

fmu_status fmu_get_state(fmu_instance *self, const char *function, void **state) {
    if (!fmu_checked_call(self, function, state, 1)) return FMU_ERROR;
    state_header *saved = *state ? *state : self->api->allocate(self->host, state_size());
    if (!saved) return fmu_refuse(self, function, "out of memory");
    save(self, saved);
    *state = saved;
    return FMU_OK;
}

fmu_status fmu_set_state(fmu_instance *self, const char *function, const void *state) {
    const state_header *saved = state;
    if (!fmu_checked_call(self, function, state, 1)) return FMU_ERROR;
    if (!acceptable_state(self, function, saved, saved + 1)) return FMU_ERROR;
    self->phase = saved->phase;
    self->start_time = saved->start_time;
    self->steps = saved->steps;
    self->time = saved->time;
    memcpy(self->model, saved + 1, model_size());
    return FMU_OK;
}

fmu_status fmu_free_state(fmu_instance *self, const char *function, void **state) {
    if (!fmu_checked_call(self, function, state, 1)) return FMU_ERROR;
    self->api->release(self->host, *state);
    *state = NULL;
    return FMU_OK;
}

fmu_status fmu_serialized_state_size(const fmu_instance *self, const char *function, const void *state, size_t *size) {
    if (!fmu_checked_call(self, function, state, 1) || !fmu_checked_call(self, function, size, 1)) return FMU_ERROR;
    *size = state_size();
    return FMU_OK;
}

fmu_status fmu_serialize_state(const fmu_instance *self, const char *function, const void *state, void *bytes,
                               size_t size) {
    if (!fmu_checked_call(self, function, state, 1) || !fmu_checked_call(self, function, bytes, 1)) return FMU_ERROR;
    if (size < state_size()) return fmu_refuse(self, function, "%zu bytes given, %zu needed", size, state_size());
    memcpy(bytes, state, state_size());
    return FMU_OK;
}

fmu_status fmu_deserialize_state(fmu_instance *self, const char *function, const void *bytes, size_t size,
                                 void **state) {
    state_header header;
    if (!fmu_checked_call(self, function, bytes, 1) || !fmu_checked_call(self, function, state, 1)) return FMU_ERROR;
    if (size != state_size())
        return fmu_refuse(self, function, "%zu bytes given; a state of this FMU has %zu", size, state_size());
    memcpy(&header, bytes, sizeof header);
    if (!is_our_state(&header)) return fmu_refuse(self, function, "the bytes are not a state saved by this FMU");
    if (!acceptable_state(self, function, &header, (const unsigned char *)bytes + sizeof header)) return FMU_ERROR;
    void *copy = *state ? *state : self->api->allocate(self->host, state_size());
    if (!copy) return fmu_refuse(self, function, "out of memory");
    memcpy(copy, bytes, size);
    *state = copy;
    return FMU_OK;
}
