/* The floor of the native fish's doStep: its kernel's arithmetic, timed without Python.
 *
 *     kernel_floor LIBRARY GUID RESOURCE_URI VR_CMD_1..4 VR_X PACKED_FILE CALLS
 *
 * (a) dlopens LIBRARY (the native RoboticFish.fmu's binaries/<platform>/RoboticFish.so), goes
 * through fmi2Instantiate, fmi2SetupExperiment, fmi2EnterInitializationMode and
 * fmi2ExitInitializationMode, then makes CALLS fmi2SetReal(theta_cmd_1..4) + fmi2DoStep(t, 0.01);
 * (b) calls fish_advance(p, state, cmd, 0.0025, 1, 4, out) CALLS times, the kernel as the FMU
 * calls it for one 10 ms step, from the state at rest and with p the packed layout in PACKED_FILE
 * (one number a line, fish.bodies.build_layout(FishParameters()).packed()). Both see the same
 * command sequence and run in interleaved blocks. Prints the median ns of one fmi2DoStep and of
 * one fish_advance (each call timed alone), and both final x [m] (the same arithmetic gives the
 * same bits). benchmarks/bench_fish.py compiles it with components/fish_fmu/fish/kernel.c.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmi2FunctionTypes.h"
#include "kernel.h"

#define BLOCKS 10
#define WARM_UP 200
#define MAX_PACKED 512

static void logger(fmi2ComponentEnvironment environment, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)environment, (void)category;
    if (status != fmi2OK) fprintf(stderr, "%s: %s\n", name, message); /* the format is the escaped text */
}

static void *symbol(void *library, const char *name) {
    void *found = dlsym(library, name);
    if (!found) {
        fprintf(stderr, "%s: %s\n", name, dlerror());
        exit(1);
    }
    return found;
}

static long long nanoseconds(void) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return now.tv_sec * 1000000000LL + now.tv_nsec;
}

static int by_value(const void *a, const void *b) {
    long long x = *(const long long *)a, y = *(const long long *)b;
    return (x > y) - (x < y);
}

static double median(long long *samples, int count) {
    qsort(samples, count, sizeof *samples, by_value);
    return count % 2 ? samples[count / 2] : 0.5 * (samples[count / 2 - 1] + samples[count / 2]);
}

/* bench_fish.py's Timed.run commands: +-0.17 rad square waves of 1 s period, alternating joints. */
static void command_at(long step, double *cmd) {
    for (int k = 0; k < FISH_JOINTS; ++k) cmd[k] = 0.17 * (1 - 2 * ((step / 50 + k) % 2));
}

int main(int argc, char **argv) {
    if (argc != 11) {
        fprintf(stderr, "usage: %s LIBRARY GUID RESOURCE_URI VR_CMD_1..4 VR_X PACKED_FILE CALLS\n", argv[0]);
        return 2;
    }
    fmi2ValueReference inputs[FISH_JOINTS], x_reference = (fmi2ValueReference)atol(argv[8]);
    for (int k = 0; k < FISH_JOINTS; ++k) inputs[k] = (fmi2ValueReference)atol(argv[4 + k]);
    const int calls = atoi(argv[10]), block = calls / BLOCKS;
    double p[MAX_PACKED];
    int packed = 0;
    FILE *file = fopen(argv[9], "r");
    if (!file) {
        perror(argv[9]);
        return 1;
    }
    while (packed < MAX_PACKED && fscanf(file, "%lf", &p[packed]) == 1) ++packed;
    fclose(file);

    void *library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        fprintf(stderr, "%s\n", dlerror());
        return 1;
    }
    fmi2InstantiateTYPE *instantiate = symbol(library, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = symbol(library, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = symbol(library, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_initialization = symbol(library, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set_real = symbol(library, "fmi2SetReal");
    fmi2GetRealTYPE *get_real = symbol(library, "fmi2GetReal");
    fmi2DoStepTYPE *do_step = symbol(library, "fmi2DoStep");
    fmi2TerminateTYPE *terminate = symbol(library, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = symbol(library, "fmi2FreeInstance");
    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component fish = instantiate("floor", fmi2CoSimulation, argv[2], argv[3], &callbacks, fmi2False, fmi2False);
    if (!fish || setup(fish, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning || enter(fish) > fmi2Warning ||
        exit_initialization(fish) > fmi2Warning) {
        fprintf(stderr, "the FMU did not initialize\n");
        return 1;
    }

    double state[FISH_STATE_SIZE] = {0.0}; /* bodies.initial_state of the default parameters */
    double cmd[FISH_JOINTS], out[FISH_OUTPUT_SIZE];
    long long *fmu_ns = malloc(sizeof(long long) * calls), *kernel_ns = malloc(sizeof(long long) * calls);
    long fmu_step = 0, kernel_step = 0;
    int status = 0;
    for (int b = -1; b < BLOCKS; ++b) { /* block -1 warms up and is not kept */
        const int count = b < 0 ? WARM_UP : block;
        for (int i = 0; i < count; ++i, ++fmu_step) {
            command_at(fmu_step, cmd);
            status |= set_real(fish, inputs, FISH_JOINTS, cmd) > fmi2Warning;
            const long long start = nanoseconds();
            status |= do_step(fish, fmu_step * 0.01, 0.01, fmi2True) > fmi2Warning;
            if (b >= 0) fmu_ns[b * block + i] = nanoseconds() - start;
        }
        for (int i = 0; i < count; ++i, ++kernel_step) {
            command_at(kernel_step, cmd);
            const long long start = nanoseconds();
            status |= fish_advance(p, state, cmd, 0.01 / 4, 1, 4, out) != 0;
            if (b >= 0) kernel_ns[b * block + i] = nanoseconds() - start;
        }
    }
    double fmu_x;
    status |= get_real(fish, &x_reference, 1, &fmu_x) > fmi2Warning;
    terminate(fish);
    free_instance(fish);
    if (status) {
        fprintf(stderr, "a call failed\n");
        return 1;
    }
    printf("fmi2DoStep %.1f\nfish_advance %.1f\nfinal_x %.17g %.17g\n", median(fmu_ns, BLOCKS * block),
           median(kernel_ns, BLOCKS * block), fmu_x, state[0]);
    free(fmu_ns);
    free(kernel_ns);
    dlclose(library);
    return 0;
}
