/* The empty model behind fmu_native/model.h: the native FMI floor of the benchmarks.
 *
 * Every variable of benchmarks/empty_fmu.py's slave is a Real, stored by its value reference
 * (pythonfmu numbers them 0, 1, ...); a step changes nothing. There are no Booleans or Strings,
 * so those setters refuse.
 */
#include <stdio.h>

#include "model.h"

const double MODEL_BASE_STEP = 0.01;

struct model {
    double value[VARIABLE_COUNT]; /* by value reference */
};

size_t model_size(void) { return sizeof(struct model); }

void model_defaults(model *m) { (void)m; /* zeroed memory: every start value is 0 */ }

model_status model_set_real(model *m, unsigned int vr, double value, int running, char *why, size_t size) {
    (void)running;
    if (vr >= VARIABLE_COUNT) {
        snprintf(why, size, "has a value reference beyond the variable table");
        return MODEL_ERROR;
    }
    m->value[vr] = value;
    return MODEL_OK;
}

double model_get_real(const model *m, unsigned int vr) { return vr < VARIABLE_COUNT ? m->value[vr] : 0.0; }

/* Nothing beyond the Reals, which the wrapper checks. */
model_status model_check(const model *m, char *why, size_t size) {
    (void)m, (void)why, (void)size;
    return MODEL_OK;
}

model_status model_initialize(model *m, char *why, size_t size) {
    (void)m, (void)why, (void)size;
    return MODEL_OK;
}

model_status model_step(model *m, int count, char *why, size_t size) {
    (void)m, (void)count, (void)why, (void)size;
    return MODEL_OK;
}

model_status model_step_partial(model *m, int ticks, double duration, char *why, size_t size) {
    (void)m, (void)ticks, (void)duration, (void)why, (void)size;
    return MODEL_OK;
}
