/* A plain FMI 3.0 host that hands serialized FMU states to one instance, for valgrind: each FILE is
 * deserialized; one the FMU accepts is set, stepped once from TIME and OUTPUT_VR read. One line
 * per file: "deserialize set step value" (the statuses, -1 for a call not made, and the value).
 *
 * Usage: state_host LIBRARY TOKEN RESOURCES TIME OUTPUT_VR FILE...
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi3_host_common.h"

#define MAX_STATE_BYTES (1 << 20)

int main(int argc, char **argv) {
    static fmi3Byte bytes[MAX_STATE_BYTES];
    if (argc < 7) {
        fprintf(stderr, "usage: state_host LIBRARY TOKEN RESOURCES TIME OUTPUT_VR FILE...\n");
        return 2;
    }
    void *library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        fprintf(stderr, "state_host: %s\n", dlerror());
        return 1;
    }
    fmi3InstantiateCoSimulationTYPE *instantiate = symbol(library, "state_host", "fmi3InstantiateCoSimulation");
    fmi3EnterInitializationModeTYPE *enter = symbol(library, "state_host", "fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *leave = symbol(library, "state_host", "fmi3ExitInitializationMode");
    fmi3DeserializeFMUStateTYPE *deserialize = symbol(library, "state_host", "fmi3DeserializeFMUState");
    fmi3SetFMUStateTYPE *restore = symbol(library, "state_host", "fmi3SetFMUState");
    fmi3FreeFMUStateTYPE *free_state = symbol(library, "state_host", "fmi3FreeFMUState");
    fmi3DoStepTYPE *step = symbol(library, "state_host", "fmi3DoStep");
    fmi3GetFloat64TYPE *get = symbol(library, "state_host", "fmi3GetFloat64");
    fmi3FreeInstanceTYPE *release = symbol(library, "state_host", "fmi3FreeInstance");
    const fmi3Float64 time = strtod(argv[4], NULL);
    const fmi3ValueReference output = (fmi3ValueReference)strtoul(argv[5], NULL, 10);
    fmi3Instance instance = instantiate("states", argv[2], argv[3], fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0,
                                        NULL, on_log, NULL);
    if (!instance || enter(instance, fmi3False, 0.0, 0.0, fmi3False, 0.0) != fmi3OK || leave(instance) != fmi3OK) {
        fprintf(stderr, "state_host: initializing the instance failed\n");
        return 1;
    }
    for (int k = 6; k < argc; ++k) {
        FILE *file = fopen(argv[k], "rb");
        if (!file) {
            fprintf(stderr, "state_host: cannot read %s\n", argv[k]);
            return 1;
        }
        const size_t size = fread(bytes, 1, sizeof bytes, file);
        fclose(file);
        fmi3FMUState state = NULL;
        int set_status = -1, step_status = -1;
        fmi3Float64 value = 0.0;
        const fmi3Status read_status = deserialize(instance, bytes, size, &state);
        if (read_status == fmi3OK) {
            fmi3Boolean event, terminate, early;
            fmi3Float64 reached;
            set_status = restore(instance, state);
            step_status = step(instance, time, 0.01, fmi3True, &event, &terminate, &early, &reached);
            get(instance, &output, 1, &value, 1);
            free_state(instance, &state);
        }
        printf("%d %d %d %.17g\n", (int)read_status, set_status, step_status, value);
    }
    release(instance);
    dlclose(library);
    return 0;
}
