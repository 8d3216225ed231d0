/* The interface between one C model and the FMI wrappers that export it (fmu_core.c under
 * fmi2_wrapper.c and fmi3_wrapper.c).
 *
 * Each component's C model defines `struct model`: plain data, no pointers, so that a byte copy
 * of it is a complete FMU state (get, set, serialize). The wrapper (the core) owns the
 * instance, the call order, the time grid and the log; it checks value references, types,
 * causality, variability, NaN/inf and the declared min/max of every value against the
 * generated variable table (variables.h) before it calls a setter here. A model setter adds the
 * checks only the model knows (open intervals, rules between parameters) and must change nothing
 * when it refuses.
 *
 * Every function that can refuse writes a sentence into `why` (at most `size` bytes, including
 * the terminating 0), naming no variable: the wrapper prefixes the name and the value (model_check,
 * which has no single variable, names its own).
 */
#ifndef NACPG_COSIM_MODEL_H
#define NACPG_COSIM_MODEL_H

#include <stddef.h>

#include "variables.h" /* generated per FMU: VR_<name>, the variable table, MODEL_GUID */

/* The models reproduce their Python references bit for bit: no fused multiply-add, whatever the
 * compiler's default (GCC ignores the standard pragma, hence its own). */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

typedef struct model model;

typedef enum { MODEL_OK = 0, MODEL_WARNING = 1, MODEL_DISCARD = 2, MODEL_ERROR = 3 } model_status;

/* The model's fixed update period [s]: its ticks are start + n * MODEL_BASE_STEP. */
extern const double MODEL_BASE_STEP;

/* sizeof(struct model). */
size_t model_size(void);

/* Fill `m` (zeroed memory) with every start value, its outputs valid for those values. */
void model_defaults(model *m);

/* Set one variable. `running` is 0 before initialization mode is left, 1 after it (only inputs
 * and tunable parameters reach a setter then). MODEL_OK, or MODEL_ERROR with `why` and `m`
 * unchanged. */
model_status model_set_real(model *m, unsigned int vr, double value, int running, char *why, size_t size);
model_status model_set_boolean(model *m, unsigned int vr, int value, int running, char *why, size_t size);
model_status model_set_string(model *m, unsigned int vr, const char *value, int running, char *why, size_t size);

/* Read one variable. Strings point to storage that lives as long as the model or longer. */
double model_get_real(const model *m, unsigned int vr);
int model_get_boolean(const model *m, unsigned int vr);
const char *model_get_string(const model *m, unsigned int vr);

/* Whether `m`, a model restored from an FMU state (fmi2SetFMUstate, fmi2DeSerializeFMUstate and
 * FMI 3.0's), is one the setters and steps could have made: MODEL_OK, or MODEL_ERROR with `why`
 * naming the field and its value. The wrapper has already found every Float64 variable finite
 * and within its declared min/max (through model_get_real); this adds what only the model knows:
 * enumerations, booleans 0/1, open intervals, rules between parameters, and the internal fields a
 * step reads (indices, divisors, values derived from the parameters), so that no state it accepts
 * can crash a getter or a step. It must not change `m`. */
model_status model_check(const model *m, char *why, size_t size);

/* Leave initialization: build the running model from the values set so far. MODEL_WARNING
 * (with `why`) is logged at warning level and the call returns OK: it tells the user something
 * (the fish clamped a command), and hosts such as fmusim stop at a Warning status. MODEL_ERROR
 * refuses and leaves `m` as it was. */
model_status model_initialize(model *m, char *why, size_t size);

/* Advance `count` base steps. MODEL_WARNING is logged at warning level and the step is OK, as
 * above; MODEL_DISCARD refuses the step (nothing advanced, `why` says why). */
model_status model_step(model *m, int count, char *why, size_t size);

/* A communication step that is not a whole multiple of the base step: `duration` seconds (> 0,
 * finite) in which `ticks` (0 or more) of the model's base ticks fall. A sampled-data model runs
 * its `ticks` updates and holds its outputs in between; a continuous one integrates `duration`
 * with its inputs held. Statuses as model_step's. */
model_status model_step_partial(model *m, int ticks, double duration, char *why, size_t size);

/* Offered to the model by the core (fmu_core.c): `value` as Python's repr writes it, so that the
 * messages quote numbers as the Python models' do. At most `size` bytes, the terminating 0 included. */
void format_real(double value, char *text, size_t size);

#endif
