/* The floor of the master's step: a plain C loop over FMI 2.0 FMUs the master instantiated.
 *
 * benchmarks/bench_cosim.py compiles this into a shared library and hands floor_run the handles
 * and functions of an initialized execution's FMUs, their ports and the master's signals. Each
 * step is Jacobi's, as the master's default: every FMU's connected inputs gathered from the
 * signals and set, then every doStep, then every FMU's outputs read into the signals; then the
 * recorded signals copied into the next row. No plan, no decimation, no events, no clock: what
 * any master must do, and nothing else.
 */
#include <stddef.h>
#include <stdint.h>

typedef int (*do_step_function)(void *, double, double, int);
typedef int (*values_function)(void *, const uint32_t *, size_t, double *);

typedef struct {
    void *instance;
    do_step_function do_step;
    values_function get, set;
    const uint32_t *input_references, *output_references;
    size_t input_count, output_count;
    double *inputs, *outputs; /* outputs: the FMU's slice of the signals */
    const intptr_t *sources;  /* input_count indices into the signals */
} fmu;

/* `steps` steps of `step_size` from t = 0, each recorded into `rows` (`recorded_count` signals a
 * row); the steps completed, fewer than `steps` if a call returned more than fmi2Warning. */
int64_t floor_run(const fmu *fmus, int count, int64_t steps, double step_size, const double *signals,
                  const intptr_t *recorded, int recorded_count, double *rows) {
    for (int64_t n = 0; n < steps; ++n) {
        const double time = (double)n * step_size;
        for (int k = 0; k < count; ++k) {
            const fmu *f = &fmus[k];
            if (!f->input_count) continue;
            for (size_t i = 0; i < f->input_count; ++i) f->inputs[i] = signals[f->sources[i]];
            if (f->set(f->instance, f->input_references, f->input_count, f->inputs) > 1) return n;
        }
        for (int k = 0; k < count; ++k)
            if (fmus[k].do_step(fmus[k].instance, time, step_size, 1) > 1) return n;
        for (int k = 0; k < count; ++k) {
            const fmu *f = &fmus[k];
            if (f->get(f->instance, f->output_references, f->output_count, f->outputs) > 1) return n;
        }
        double *row = rows + n * recorded_count;
        for (int c = 0; c < recorded_count; ++c) row[c] = signals[recorded[c]];
    }
    return steps;
}
