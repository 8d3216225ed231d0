/* A co-simulation host with no Python inside: libcosim's C API (libcosimc, from the libcosimpy
 * wheel) runs the native FMUs, two instances of each, and prints every Real output of every
 * instance after every step as CSV, to compare with fmpy's run of the same system.
 *
 * Usage: cosim_host STEPS NACPG.fmu HopfCPG.fmu RoboticFish.fmu
 * The system (tests/fmus/test_native_hosts.py runs the same one through the orchestrator):
 *   cpg   NACPG, the paper's initial gait          -> fish  RoboticFish (theta_k -> theta_cmd_k)
 *   hopf  HopfCPG, 1.5 Hz                          -> fish2 RoboticFish
 *   cpg2  NACPG, paper scheme, fully connected, starting on its cycle, asymmetric
 *   hopf2 HopfCPG, alpha 5
 * libcosimc ships no header, so the few declarations it needs are written here.
 */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NAME_SIZE 1024
#define MAX_VARIABLES 256

typedef struct cosim_execution_s cosim_execution;
typedef struct cosim_slave_s cosim_slave;
typedef struct cosim_observer_s cosim_observer;
typedef struct {
    char name[NAME_SIZE];
    uint32_t reference;
    int type, causality, variability;
} cosim_variable_description;
enum { TYPE_REAL = 0, CAUSALITY_OUTPUT = 2 };

cosim_execution *cosim_execution_create(int64_t start_time, int64_t step_size);
int cosim_execution_destroy(cosim_execution *execution);
cosim_slave *cosim_local_slave_create(const char *fmu_path, const char *instance_name);
int cosim_local_slave_destroy(cosim_slave *slave);
int cosim_execution_add_slave(cosim_execution *execution, cosim_slave *slave);
int cosim_slave_get_num_variables(cosim_execution *execution, int slave);
int cosim_slave_get_variables(cosim_execution *execution, int slave, cosim_variable_description variables[],
                              size_t count);
int cosim_execution_connect_real_variables(cosim_execution *execution, int output_slave, uint32_t output,
                                           int input_slave, uint32_t input);
int cosim_execution_set_real_initial_value(cosim_execution *execution, int slave, uint32_t vr, double value);
int cosim_execution_set_boolean_initial_value(cosim_execution *execution, int slave, uint32_t vr, bool value);
int cosim_execution_set_string_initial_value(cosim_execution *execution, int slave, uint32_t vr, const char *value);
cosim_observer *cosim_last_value_observer_create(void);
int cosim_observer_destroy(cosim_observer *observer);
int cosim_execution_add_observer(cosim_execution *execution, cosim_observer *observer);
int cosim_observer_slave_get_real(cosim_observer *observer, int slave, const uint32_t variables[], size_t count,
                                  double values[]);
int cosim_execution_step(cosim_execution *execution, int64_t steps);
const char *cosim_last_error_message(void);
int cosim_log_setup_simple_console_logging(void);
void cosim_log_set_output_level(int level);
enum { LOG_WARNING = 3 };

typedef struct {
    const char *name;
    int index;
    int count;
    cosim_variable_description variables[MAX_VARIABLES];
    uint32_t outputs[MAX_VARIABLES];
    int output_count;
} slave;

static slave slaves[6];
static int slave_count;
static cosim_slave *created[6];

static void fail(const char *what) {
    fprintf(stderr, "cosim_host: %s failed: %s\n", what, cosim_last_error_message());
    exit(1);
}

static slave *add(cosim_execution *execution, const char *fmu, const char *name) {
    slave *s = &slaves[slave_count];
    created[slave_count++] = cosim_local_slave_create(fmu, name);
    if (!created[slave_count - 1]) fail("cosim_local_slave_create");
    s->name = name;
    s->index = cosim_execution_add_slave(execution, created[slave_count - 1]);
    if (s->index < 0) fail("cosim_execution_add_slave");
    s->count = cosim_slave_get_num_variables(execution, s->index);
    if (s->count < 0 || s->count > MAX_VARIABLES ||
        cosim_slave_get_variables(execution, s->index, s->variables, (size_t)s->count) < 0)
        fail("cosim_slave_get_variables");
    for (int i = 0; i < s->count; ++i)
        if (s->variables[i].type == TYPE_REAL && s->variables[i].causality == CAUSALITY_OUTPUT)
            s->outputs[s->output_count++] = s->variables[i].reference;
    return s;
}

static uint32_t reference(const slave *s, const char *variable) {
    for (int i = 0; i < s->count; ++i)
        if (strcmp(s->variables[i].name, variable) == 0) return s->variables[i].reference;
    fprintf(stderr, "cosim_host: %s has no variable %s\n", s->name, variable);
    exit(1);
}

static const char *name_of(const slave *s, uint32_t vr) {
    for (int i = 0; i < s->count; ++i)
        if (s->variables[i].type == TYPE_REAL && s->variables[i].reference == vr) return s->variables[i].name;
    return "?";
}

static void real(cosim_execution *execution, const slave *s, const char *variable, double value) {
    if (cosim_execution_set_real_initial_value(execution, s->index, reference(s, variable), value) < 0)
        fail("cosim_execution_set_real_initial_value");
}

static void drive(cosim_execution *execution, const slave *cpg, const slave *fish) {
    char output[16], input[16];
    for (int k = 1; k <= 4; ++k) {
        snprintf(output, sizeof output, "theta_%d", k);
        snprintf(input, sizeof input, "theta_cmd_%d", k);
        if (cosim_execution_connect_real_variables(execution, cpg->index, reference(cpg, output), fish->index,
                                                   reference(fish, input)) < 0)
            fail("cosim_execution_connect_real_variables");
    }
}

int main(int argc, char **argv) {
    if (argc != 5) {
        fprintf(stderr, "usage: cosim_host STEPS NACPG.fmu HopfCPG.fmu RoboticFish.fmu\n");
        return 2;
    }
    const long steps = strtol(argv[1], NULL, 10);
    const double deg = 3.14159265358979323846 / 180.0;
    cosim_log_setup_simple_console_logging();
    cosim_log_set_output_level(LOG_WARNING); /* libcosim's debug lines would mix with the CSV */
    cosim_execution *execution = cosim_execution_create(0, 10000000); /* 10 ms */
    if (!execution) fail("cosim_execution_create");
    slave *cpg = add(execution, argv[2], "cpg"), *fish = add(execution, argv[4], "fish");
    slave *hopf = add(execution, argv[3], "hopf"), *fish2 = add(execution, argv[4], "fish2");
    slave *cpg2 = add(execution, argv[2], "cpg2"), *hopf2 = add(execution, argv[3], "hopf2");
    const double gait[] = {10, 15, 20, 25}, lags[] = {30, 15, 15};
    char name[16];
    for (int k = 0; k < 4; ++k) {
        snprintf(name, sizeof name, "A_%d", k + 1);
        real(execution, cpg, name, gait[k] * deg);
        real(execution, cpg2, name, gait[k] * deg);
    }
    for (int k = 0; k < 3; ++k) {
        snprintf(name, sizeof name, "dphi_%d", k + 1);
        real(execution, cpg, name, lags[k] * deg);
        real(execution, hopf, name, lags[k] * deg);
    }
    real(execution, hopf, "omega", 3.0 * 3.14159265358979323846);
    real(execution, cpg2, "h_a_2", 0.3);
    real(execution, hopf2, "alpha", 5.0);
    if (cosim_execution_set_string_initial_value(execution, cpg2->index, reference(cpg2, "scheme"), "paper") < 0 ||
        cosim_execution_set_string_initial_value(execution, cpg2->index, reference(cpg2, "topology"),
                                                 "fully_connected") < 0 ||
        cosim_execution_set_boolean_initial_value(execution, cpg2->index, reference(cpg2, "start_from_rest"), false) <
            0)
        fail("setting a String or Boolean initial value");
    drive(execution, cpg, fish);
    drive(execution, hopf, fish2);

    cosim_observer *observer = cosim_last_value_observer_create();
    if (!observer || cosim_execution_add_observer(execution, observer) < 0) fail("adding the observer");
    printf("step");
    for (int i = 0; i < slave_count; ++i)
        for (int j = 0; j < slaves[i].output_count; ++j)
            printf(",%s.%s", slaves[i].name, name_of(&slaves[i], slaves[i].outputs[j]));
    printf("\n");
    double values[MAX_VARIABLES];
    for (long n = 1; n <= steps; ++n) {
        if (cosim_execution_step(execution, 1) < 0) fail("cosim_execution_step");
        printf("%ld", n);
        for (int i = 0; i < slave_count; ++i) {
            if (cosim_observer_slave_get_real(observer, slaves[i].index, slaves[i].outputs,
                                              (size_t)slaves[i].output_count, values) < 0)
                fail("cosim_observer_slave_get_real");
            for (int j = 0; j < slaves[i].output_count; ++j) printf(",%.17g", values[j]);
        }
        printf("\n");
    }
    cosim_execution_destroy(execution);
    cosim_observer_destroy(observer);
    for (int i = 0; i < slave_count; ++i) cosim_local_slave_destroy(created[i]);
    return 0;
}
