/* The master's fixed-step loop in C: orchestration/stepper.py builds the plan, this runs it.
 *
 * A plan holds, per FMU (a slot), its library's doStep and get/set Real (FMI 2) or Float64 (FMI 3)
 * functions, its instance, the value references and value pointers of its connected inputs and of
 * its slice of the master's signals, and where each input's source is in the signals. Each phase of
 * the decimation cycle is a list of operations (feed a slot's inputs, step it, read its outputs) in
 * the order the Python loop makes them, Jacobi or Gauss-Seidel. After each step every recorder due
 * copies the signals it records into its next row.
 *
 * stepper_run runs up to `count` steps from master step `first` and stops early, returning why, at
 * a recorder with no room left for the coming step's row, at an FMU's failure, a discarded step or
 * an FMI 3 FMU's request to end the simulation, and once `budget` seconds have passed (the clock is
 * read every CLOCK_EVERY steps), so that Python can answer a Ctrl-C between calls.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <time.h>

#define STATUS_WARNING 1
#define STATUS_DISCARD 2
#define CLOCK_EVERY 64

enum operation_kind { FEED, STEP, READ };
enum outcome { DONE, BUDGET_SPENT, RECORDER_FULL, FAILED, DISCARDED, END_REQUESTED };

typedef int (*fmi2_do_step)(void *, double, double, int);
typedef int (*fmi2_values)(void *, const uint32_t *, size_t, double *);
typedef int (*fmi3_do_step)(void *, double, double, bool, bool *, bool *, bool *, double *);
typedef int (*fmi3_values)(void *, const uint32_t *, size_t, double *, size_t);
typedef union {
    fmi2_do_step fmi2;
    fmi3_do_step fmi3;
} step_function;
typedef union {
    fmi2_values fmi2;
    fmi3_values fmi3;
} values_function;

typedef struct {
    const uint32_t *references;
    size_t reference_count;
    double *values;
    size_t value_count;
} port;

typedef struct {
    int32_t version; /* 2 or 3: which signatures the functions have */
    int32_t ended;   /* set when an FMI 3 FMU asked to end the simulation in the last step */
    void *instance;
    step_function do_step;
    values_function get, set;
    double step_size;
    port inputs, outputs;  /* outputs.values: the slot's slice of the signals */
    const intptr_t *sources; /* inputs.value_count indices into the signals */
} slot;

typedef struct {
    int32_t kind, slot;
} operation;

typedef struct {
    double *rows;      /* capacity rows of column_count values */
    int64_t *steps;    /* the step number of each row */
    int64_t capacity, held, column_count, every;
    const intptr_t *columns; /* column_count indices into the signals */
} recorder;

typedef struct {
    const double *signals;
    double start_time, step_size, budget;
    slot *slots;
    const operation *operations;
    const int64_t *phase_starts; /* phase p's operations: phase_starts[p] up to phase_starts[p + 1] */
    int64_t phase_count;
    recorder *recorders;
    int64_t recorder_count;
} plan;

typedef struct {
    int64_t done;       /* steps completed */
    int32_t operation;  /* FAILED, DISCARDED: the operation of step first + done, within its phase */
    int32_t status;     /* FAILED, DISCARDED: what the function returned */
} result;

static double seconds(void) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

static int call_values(const slot *s, values_function function, const port *p) {
    if (s->version == 2) return function.fmi2(s->instance, p->references, p->reference_count, p->values);
    return function.fmi3(s->instance, p->references, p->reference_count, p->values, p->value_count);
}

static int do_step(slot *s, double time) {
    if (s->version == 2) return s->do_step.fmi2(s->instance, time, s->step_size, 1);
    bool event = false, terminate = false, early = false;
    double last_successful = 0.0;
    int status = s->do_step.fmi3(s->instance, time, s->step_size, true, &event, &terminate, &early, &last_successful);
    if (status <= STATUS_WARNING && terminate) s->ended = 1;
    return status;
}

static int run_operation(const plan *p, const operation *o, double time) {
    slot *s = &p->slots[o->slot];
    switch (o->kind) {
    case FEED:
        for (size_t k = 0; k < s->inputs.value_count; ++k) s->inputs.values[k] = p->signals[s->sources[k]];
        return call_values(s, s->set, &s->inputs);
    case STEP: return do_step(s, time);
    default: return call_values(s, s->get, &s->outputs);
    }
}

static bool due(const recorder *r, int64_t step) { return step % r->every == 0; }

static bool recorder_full(const plan *p, int64_t step) {
    for (int64_t k = 0; k < p->recorder_count; ++k) {
        const recorder *r = &p->recorders[k];
        if (due(r, step) && r->held == r->capacity) return true;
    }
    return false;
}

static void record(const plan *p, int64_t step) {
    for (int64_t k = 0; k < p->recorder_count; ++k) {
        recorder *r = &p->recorders[k];
        if (!due(r, step)) continue;
        double *row = r->rows + r->held * r->column_count;
        for (int64_t c = 0; c < r->column_count; ++c) row[c] = p->signals[r->columns[c]];
        r->steps[r->held++] = step;
    }
}

int stepper_run(plan *p, int64_t first, int64_t count, result *out) {
    const double started = seconds();
    for (int64_t done = 0; done < count; ++done) {
        const int64_t step = first + done;
        out->done = done;
        if (done % CLOCK_EVERY == 0 && done > 0 && seconds() - started > p->budget) return BUDGET_SPENT;
        if (recorder_full(p, step + 1)) return RECORDER_FULL;
        const int64_t phase = step % p->phase_count;
        const double time = p->start_time + (double)step * p->step_size;
        bool ended = false;
        for (int64_t k = p->phase_starts[phase]; k < p->phase_starts[phase + 1]; ++k) {
            const operation *o = &p->operations[k];
            const int status = run_operation(p, o, time);
            if (status > STATUS_WARNING) {
                out->operation = (int32_t)(k - p->phase_starts[phase]);
                out->status = status;
                return o->kind == STEP && status == STATUS_DISCARD ? DISCARDED : FAILED;
            }
            ended = ended || p->slots[o->slot].ended;
        }
        if (ended) return END_REQUESTED;
        record(p, step + 1);
    }
    out->done = count;
    return DONE;
}
