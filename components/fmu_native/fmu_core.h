/* What a native FMU's wrapper does whatever the FMI version: written once (fmu_core.c), under the
 * FMI 2.0 API (fmi2_wrapper.c) and the FMI 3.0 co-simulation API (fmi3_wrapper.c).
 *
 * The core owns, for any model behind model.h:
 *   - the instance (no global state: instances are independent, also across threads);
 *   - the call order (instantiated, initialization mode, step complete, terminated), each
 *     misplaced call answered with an error and a log line;
 *   - value references, types, causality and variability from the generated variable table,
 *     and NaN, infinities and the declared min/max of every Float64, all checked before a model
 *     setter runs; a refused value fails the set call itself, is logged with the variable's name
 *     and the value (Python-repr style), and leaves the instance as it was, still usable; the
 *     values of one set call are all set, or none;
 *   - time: the model's ticks at start + n * MODEL_BASE_STEP, n counted in an integer, and the
 *     instance's time as a double, on its tick whenever it is within rounding of one; a
 *     whole multiple of the base step runs model_step, any other positive step model_step_partial
 *     with the ticks that fall in it; a step <= 0, NaN or infinite, or a communication point that
 *     is not the instance's time, is refused;
 *   - FMU state: struct model is plain data, so a saved state is a byte copy (get/set, and
 *     serialization, which is the same bytes behind a header). A state handed back (set, or
 *     deserialize) is checked as a set call is before it is accepted: its header (this build,
 *     a phase, a finite start time, a step count on the grid), every Float64 variable's value
 *     (finite, declared min/max) and model_check; a refused state is an error naming the field
 *     and the value, and the instance stays as it was;
 *   - a freed instance: fmu_free clears the instance's magic before releasing it, so that a
 *     second free or a call on it is refused, as long as the host has not reused that memory.
 * Errors and warnings are always logged (a host that switched logging off still hears why a
 * call failed); informational messages only with logging on. A wrapper adds only what its
 * version's API differs in: signatures, the host's callbacks, and the names its messages use.
 * Every function taking a `function` names the API call in its log lines.
 */
#ifndef NACPG_COSIM_FMU_CORE_H
#define NACPG_COSIM_FMU_CORE_H

#include <stddef.h>

#include "model.h"

/* The statuses the core answers; FMI 2.0's and FMI 3.0's have the same values. */
typedef enum { FMU_OK = 0, FMU_WARNING = 1, FMU_DISCARD = 2, FMU_ERROR = 3 } fmu_status;

typedef enum { PHASE_INSTANTIATED, PHASE_INITIALIZATION, PHASE_STEP_COMPLETE, PHASE_TERMINATED } fmu_phase;

/* What a wrapper tells the core about its FMI version. `host` is always the wrapper's copy of the
 * host's callbacks (host_size bytes), which the instance keeps. */
typedef struct {
    /* Hand one finished message to the host (no format to expand). */
    void (*log)(const void *host, const char *instance_name, fmu_status status, const char *category,
                const char *message);
    void *(*allocate)(const void *host, size_t size); /* zeroed memory, or NULL */
    void (*release)(const void *host, void *memory);  /* NULL is ignored */
    size_t host_size;
    const char *const *type_names;  /* the version's name of a variable_type, where not FMI 3.0's (or NULL) */
    const char *const *phase_names; /* the version's name of each fmu_phase */
} fmu_api;

typedef struct {
    unsigned int magic; /* set while the instance lives; cleared by fmu_free */
    const fmu_api *api;
    void *host;
    char *name;
    int logging_on;
    fmu_phase phase;
    double start_time;
    long long steps; /* base ticks run since start_time */
    double time;     /* the instance's time: start_time + steps * MODEL_BASE_STEP on a tick, else between */
    model *model;
    model *backup; /* the model before a multi-value set, restored when one value is refused */
} fmu_instance;

/* -- instance, log, call order ---------------------------------------------------------------- */

/* A new instance with the model's start values, or NULL after logging why (an empty name, a
 * token that is not MODEL_GUID) or for want of memory. */
fmu_instance *fmu_instantiate(const fmu_api *api, const void *host, const char *function, const char *name,
                              const char *token, int logging_on);
/* Log why `function` made no instance. */
void fmu_refuse_instance(const fmu_api *api, const void *host, const char *function, const char *name,
                         const char *problem);
/* Release the instance; NULL, or an instance already freed (see the magic above), is ignored. */
void fmu_free(fmu_instance *self);

/* Log at `status` (FMU_OK only with logging on). */
void fmu_log(const fmu_instance *self, fmu_status status, const char *format, ...);
/* Log "function: text" as an error and answer FMU_ERROR. */
fmu_status fmu_refuse(const fmu_instance *self, const char *function, const char *format, ...);
/* FMU_ERROR for a function the model description does not offer; `capability` says where. */
fmu_status fmu_unsupported(const fmu_instance *self, const char *function, const char *capability);
/* Whether `self` is a live instance and `array` holds `count` values (refused with a log line if not). */
int fmu_checked_call(const fmu_instance *self, const char *function, const void *array, size_t count);

fmu_status fmu_set_debug_logging(fmu_instance *self, const char *function, int logging_on, size_t count,
                                 const char *const categories[]);
fmu_status fmu_setup_experiment(fmu_instance *self, const char *function, double start_time, int stop_time_defined,
                                double stop_time);
fmu_status fmu_enter_initialization(fmu_instance *self, const char *function);
fmu_status fmu_exit_initialization(fmu_instance *self, const char *function);
fmu_status fmu_terminate(fmu_instance *self, const char *function);
fmu_status fmu_reset(fmu_instance *self);

/* -- values --------------------------------------------------------------------------------------- */

/* Whether every reference of `vr` is a variable of `type` (and the arrays are there). For a type
 * without variables this refuses any reference: the wrapper's getters and setters of such types. */
int fmu_check_values(const fmu_instance *self, const char *function, variable_type type, const unsigned int vr[],
                     size_t nvr, const void *values);
fmu_status fmu_get_float64(const fmu_instance *self, const char *function, const unsigned int vr[], size_t nvr,
                           double values[]);
fmu_status fmu_get_string(const fmu_instance *self, const char *function, const unsigned int vr[], size_t nvr,
                          const char *values[]);
fmu_status fmu_set_float64(fmu_instance *self, const char *function, const unsigned int vr[], size_t nvr,
                           const double values[]);
fmu_status fmu_set_string(fmu_instance *self, const char *function, const unsigned int vr[], size_t nvr,
                          const char *const values[]);
/* Booleans differ in type between the versions: `flag_at` reads element i of `values`. */
fmu_status fmu_set_boolean(fmu_instance *self, const char *function, const unsigned int vr[], size_t nvr,
                           const void *values, int (*flag_at)(const void *values, size_t i));

/* -- stepping ------------------------------------------------------------------------------------- */

/* The instance's time. */
double fmu_time(const fmu_instance *self);
/* Advance from `point` by `size` (> 0): FMU_OK; FMU_DISCARD when the model refuses (nothing
 * advanced); FMU_ERROR for a step <= 0, not finite, or from a point that is not the time. */
fmu_status fmu_do_step(fmu_instance *self, const char *function, double point, double size);

/* -- FMU state -------------------------------------------------------------------------------------- */

fmu_status fmu_get_state(fmu_instance *self, const char *function, void **state);
fmu_status fmu_set_state(fmu_instance *self, const char *function, const void *state);
fmu_status fmu_free_state(fmu_instance *self, const char *function, void **state);
fmu_status fmu_serialized_state_size(const fmu_instance *self, const char *function, const void *state, size_t *size);
fmu_status fmu_serialize_state(const fmu_instance *self, const char *function, const void *state, void *bytes,
                               size_t size);
fmu_status fmu_deserialize_state(fmu_instance *self, const char *function, const void *bytes, size_t size,
                                 void **state);

/* A wrapper's six FMU-state functions, with its version's types and function names: each hands
 * its call to the core under its own name. */
#define FMU_STATE_FUNCTIONS(Status, Instance, State, Byte, Get, Set, Free, Size, Serialize, Deserialize)    \
    Status Get(Instance instance, State *state) { return (Status)fmu_get_state(instance, #Get, state); }    \
    Status Set(Instance instance, State state) { return (Status)fmu_set_state(instance, #Set, state); }     \
    Status Free(Instance instance, State *state) { return (Status)fmu_free_state(instance, #Free, state); } \
    Status Size(Instance instance, State state, size_t *size) {                                             \
        return (Status)fmu_serialized_state_size(instance, #Size, state, size);                             \
    }                                                                                                       \
    Status Serialize(Instance instance, State state, Byte bytes[], size_t size) {                           \
        return (Status)fmu_serialize_state(instance, #Serialize, state, bytes, size);                       \
    }                                                                                                       \
    Status Deserialize(Instance instance, const Byte bytes[], size_t size, State *state) {                  \
        return (Status)fmu_deserialize_state(instance, #Deserialize, bytes, size, state);                   \
    }

#endif
