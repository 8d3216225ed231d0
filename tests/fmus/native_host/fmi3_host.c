/* An FMI 3.0 co-simulation host with no Python inside, for the native FMI 3.0 FMUs: it loads one
 * binary, runs two instances of it for STEPS steps of 10 ms (the second with the input INPUT_VR
 * set to VALUE before the first step) and prints the Float64 values OUTPUT_VR... of both after
 * every step as CSV, to compare with fmpy's run.
 *
 * Usage: fmi3_host LIBRARY TOKEN RESOURCES STEPS INPUT_VR VALUE OUTPUT_VR...
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi3_host_common.h"

#define MAX_OUTPUTS 64

int main(int argc, char **argv) {
    if (argc < 8 || argc - 7 > MAX_OUTPUTS) {
        fprintf(stderr, "usage: fmi3_host LIBRARY TOKEN RESOURCES STEPS INPUT_VR VALUE OUTPUT_VR...\n");
        return 2;
    }
    void *library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        fprintf(stderr, "fmi3_host: %s\n", dlerror());
        return 1;
    }
    fmi3InstantiateCoSimulationTYPE *instantiate = symbol(library, "fmi3_host", "fmi3InstantiateCoSimulation");
    fmi3EnterInitializationModeTYPE *enter = symbol(library, "fmi3_host", "fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *leave = symbol(library, "fmi3_host", "fmi3ExitInitializationMode");
    fmi3SetFloat64TYPE *set = symbol(library, "fmi3_host", "fmi3SetFloat64");
    fmi3GetFloat64TYPE *get = symbol(library, "fmi3_host", "fmi3GetFloat64");
    fmi3DoStepTYPE *step = symbol(library, "fmi3_host", "fmi3DoStep");
    fmi3TerminateTYPE *terminate = symbol(library, "fmi3_host", "fmi3Terminate");
    fmi3FreeInstanceTYPE *release = symbol(library, "fmi3_host", "fmi3FreeInstance");
    const long steps = strtol(argv[4], NULL, 10);
    const fmi3ValueReference input = (fmi3ValueReference)strtoul(argv[5], NULL, 10);
    const fmi3Float64 value = strtod(argv[6], NULL);
    const size_t outputs = (size_t)(argc - 7);
    fmi3ValueReference references[MAX_OUTPUTS];
    for (size_t i = 0; i < outputs; ++i) references[i] = (fmi3ValueReference)strtoul(argv[7 + i], NULL, 10);
    fmi3Instance instances[2];
    for (int k = 0; k < 2; ++k) {
        instances[k] = instantiate(k ? "second" : "first", argv[2], argv[3], fmi3False, fmi3False, fmi3False, fmi3False,
                                   NULL, 0, NULL, on_log, NULL);
        if (!instances[k] || enter(instances[k], fmi3False, 0.0, 0.0, fmi3False, 0.0) != fmi3OK ||
            (k == 1 && set(instances[k], &input, 1, &value, 1) != fmi3OK) || leave(instances[k]) != fmi3OK) {
            fprintf(stderr, "fmi3_host: initializing instance %d failed\n", k);
            return 1;
        }
    }
    fmi3Float64 values[MAX_OUTPUTS];
    for (long n = 0; n < steps; ++n) {
        printf("%ld", n + 1);
        for (int k = 0; k < 2; ++k) {
            fmi3Boolean event, end, early;
            fmi3Float64 reached;
            if (step(instances[k], n * 0.01, 0.01, fmi3True, &event, &end, &early, &reached) != fmi3OK ||
                get(instances[k], references, outputs, values, outputs) != fmi3OK) {
                fprintf(stderr, "fmi3_host: step %ld of instance %d failed\n", n, k);
                return 1;
            }
            for (size_t i = 0; i < outputs; ++i) printf(",%.17g", values[i]);
        }
        printf("\n");
    }
    for (int k = 0; k < 2; ++k) {
        terminate(instances[k]);
        release(instances[k]);
    }
    dlclose(library);
    return 0;
}
