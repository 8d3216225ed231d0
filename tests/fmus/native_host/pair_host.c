/* A plain C99 co-simulation host for one platform's native binaries, FMI 2.0 or FMI 3.0, with no
 * Python and nothing but the C library: it loads a controller and a plant (dlopen, or LoadLibrary
 * on Windows), runs TWO pairs of instances of them for STEPS steps of 10 ms, each pair wired the
 * same way (controller output -> plant input before every step), and prints after initialization
 * and after every step the outputs of all four instances as IEEE-754 bit patterns (16 hex digits
 * each, written by hand), so runs on different platforms compare bit for bit whatever their C
 * library's printf and strtod do with doubles.
 *
 * Usage: pair_host VERSION STEPS CONTROLLER TOKEN PLANT TOKEN CONTROLLER_STARTS PLANT_STARTS WIRES
 *                  CONTROLLER_OUTPUTS PLANT_OUTPUTS
 *   VERSION 2 or 3; CONTROLLER and PLANT the shared libraries; TOKEN the GUID / instantiation token;
 *   STARTS "vr:bits,vr:bits" (bits: 16 hex digits) or "-"; WIRES "output_vr:input_vr,...";
 *   OUTPUTS "vr,vr,...". Output: one line per communication point, "step,bits,bits,...".
 */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"

#ifdef _WIN32
#include <windows.h>
static void *open_library(const char *path) { return (void *)LoadLibraryA(path); }
static void *library_symbol(void *library, const char *name) {
    return (void *)(uintptr_t)GetProcAddress((HMODULE)library, name);
}
#else
#include <dlfcn.h>
static void *open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *library_symbol(void *library, const char *name) { return dlsym(library, name); }
#endif

#define MAX_VALUES 64
#define STEP_SIZE 0.01

typedef struct {
    size_t count;
    unsigned int references[MAX_VALUES]; /* a start's or wire's first value reference, or an output's */
    double values[MAX_VALUES];           /* a start's value */
    unsigned int targets[MAX_VALUES];    /* a wire's input value reference */
} value_list;

typedef struct {
    int version;
    void *library;
    void *instance;
} fmu;

static void fail(const char *what, const char *detail) {
    fprintf(stderr, "pair_host: %s %s\n", what, detail);
    exit(1);
}

static void *symbol(void *library, const char *prefix, const char *name) {
    char full[64];
    snprintf(full, sizeof full, "%s%s", prefix, name);
    void *found = library_symbol(library, full);
    if (!found) fail(full, "is missing");
    return found;
}

static double from_bits(const char *text) {
    uint64_t bits = strtoull(text, NULL, 16);
    double value;
    memcpy(&value, &bits, sizeof value);
    return value;
}

static void print_bits(double value) {
    uint64_t bits;
    memcpy(&bits, &value, sizeof bits);
    char text[17];
    for (int i = 15; i >= 0; --i, bits >>= 4) text[i] = "0123456789abcdef"[bits & 15u];
    text[16] = '\0';
    printf(",%s", text);
}

/* "a:b,a:b" (with_value: b as bits into values, else as a reference into targets) or "a,a" */
static value_list parse(const char *text, int pairs, int with_value) {
    value_list list = {0};
    if (strcmp(text, "-") == 0) return list;
    char *copy = malloc(strlen(text) + 1);
    strcpy(copy, text);
    for (char *item = strtok(copy, ","); item; item = strtok(NULL, ",")) {
        if (list.count == MAX_VALUES) fail("too many values in", text);
        char *colon = strchr(item, ':');
        if (pairs != (colon != NULL)) fail("malformed list", text);
        list.references[list.count] = (unsigned int)strtoul(item, NULL, 10);
        if (colon && with_value) list.values[list.count] = from_bits(colon + 1);
        if (colon && !with_value) list.targets[list.count] = (unsigned int)strtoul(colon + 1, NULL, 10);
        list.count++;
    }
    free(copy);
    return list;
}

static void fmi2_log(fmi2ComponentEnvironment environment, fmi2String name, fmi2Status status, fmi2String category,
                     fmi2String message, ...) {
    (void)environment;
    va_list arguments;
    va_start(arguments, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category);
    vfprintf(stderr, message, arguments);
    fprintf(stderr, "\n");
    va_end(arguments);
}

static void fmi3_log(fmi3InstanceEnvironment environment, fmi3Status status, fmi3String category, fmi3String message) {
    (void)environment;
    fprintf(stderr, "[%d %s] %s\n", (int)status, category, message);
}

static const fmi2CallbackFunctions FMI2_CALLBACKS = {fmi2_log, calloc, free, NULL, NULL};

static void set_values(fmu *unit, const unsigned int *references, size_t count, const double *values) {
    int failed;
    if (unit->version == 2) {
        fmi2SetRealTYPE *set = symbol(unit->library, "fmi2", "SetReal");
        failed = set(unit->instance, references, count, values) != fmi2OK;
    } else {
        fmi3SetFloat64TYPE *set = symbol(unit->library, "fmi3", "SetFloat64");
        failed = set(unit->instance, references, count, values, count) != fmi3OK;
    }
    if (failed) fail("setting values", "failed");
}

static void get_values(fmu *unit, const unsigned int *references, size_t count, double *values) {
    int failed;
    if (unit->version == 2) {
        fmi2GetRealTYPE *get = symbol(unit->library, "fmi2", "GetReal");
        failed = get(unit->instance, references, count, values) != fmi2OK;
    } else {
        fmi3GetFloat64TYPE *get = symbol(unit->library, "fmi3", "GetFloat64");
        failed = get(unit->instance, references, count, values, count) != fmi3OK;
    }
    if (failed) fail("getting values", "failed");
}

/* Instantiate, apply the starts in initialization mode, leave it. */
static fmu start(int version, void *library, const char *name, const char *token, const value_list *starts) {
    fmu unit = {version, library, NULL};
    int failed;
    if (version == 2) {
        fmi2InstantiateTYPE *instantiate = symbol(library, "fmi2", "Instantiate");
        fmi2SetupExperimentTYPE *setup = symbol(library, "fmi2", "SetupExperiment");
        fmi2EnterInitializationModeTYPE *enter = symbol(library, "fmi2", "EnterInitializationMode");
        unit.instance = instantiate(name, fmi2CoSimulation, token, NULL, &FMI2_CALLBACKS, fmi2False, fmi2False);
        failed = !unit.instance || setup(unit.instance, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK ||
                 enter(unit.instance) != fmi2OK;
    } else {
        fmi3InstantiateCoSimulationTYPE *instantiate = symbol(library, "fmi3", "InstantiateCoSimulation");
        fmi3EnterInitializationModeTYPE *enter = symbol(library, "fmi3", "EnterInitializationMode");
        unit.instance =
            instantiate(name, token, NULL, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL, fmi3_log, NULL);
        failed = !unit.instance || enter(unit.instance, fmi3False, 0.0, 0.0, fmi3False, 0.0) != fmi3OK;
    }
    if (failed) fail("initializing", name);
    if (starts->count) set_values(&unit, starts->references, starts->count, starts->values);
    if (version == 2) {
        fmi2ExitInitializationModeTYPE *leave = symbol(library, "fmi2", "ExitInitializationMode");
        failed = leave(unit.instance) != fmi2OK;
    } else {
        fmi3ExitInitializationModeTYPE *leave = symbol(library, "fmi3", "ExitInitializationMode");
        failed = leave(unit.instance) != fmi3OK;
    }
    if (failed) fail("leaving initialization mode of", name);
    return unit;
}

static void step(fmu *unit, double time) {
    int failed;
    if (unit->version == 2) {
        fmi2DoStepTYPE *advance = symbol(unit->library, "fmi2", "DoStep");
        failed = advance(unit->instance, time, STEP_SIZE, fmi2True) != fmi2OK;
    } else {
        fmi3DoStepTYPE *advance = symbol(unit->library, "fmi3", "DoStep");
        fmi3Boolean event, end, early;
        fmi3Float64 reached;
        failed = advance(unit->instance, time, STEP_SIZE, fmi3True, &event, &end, &early, &reached) != fmi3OK;
    }
    if (failed) fail("a step", "failed");
}

static void finish(fmu *unit) {
    if (unit->version == 2) {
        ((fmi2TerminateTYPE *)symbol(unit->library, "fmi2", "Terminate"))(unit->instance);
        ((fmi2FreeInstanceTYPE *)symbol(unit->library, "fmi2", "FreeInstance"))(unit->instance);
    } else {
        ((fmi3TerminateTYPE *)symbol(unit->library, "fmi3", "Terminate"))(unit->instance);
        ((fmi3FreeInstanceTYPE *)symbol(unit->library, "fmi3", "FreeInstance"))(unit->instance);
    }
}

static void print_outputs(fmu *unit, const value_list *outputs) {
    double values[MAX_VALUES];
    get_values(unit, outputs->references, outputs->count, values);
    for (size_t i = 0; i < outputs->count; ++i) print_bits(values[i]);
}

int main(int argc, char **argv) {
    if (argc != 12) {
        fprintf(stderr, "usage: pair_host VERSION STEPS CONTROLLER TOKEN PLANT TOKEN CONTROLLER_STARTS "
                        "PLANT_STARTS WIRES CONTROLLER_OUTPUTS PLANT_OUTPUTS\n");
        return 2;
    }
    const int version = atoi(argv[1]);
    const long steps = strtol(argv[2], NULL, 10);
    void *controller = open_library(argv[3]), *plant = open_library(argv[5]);
    if (!controller || !plant) fail("cannot load", controller ? argv[5] : argv[3]);
    const value_list controller_starts = parse(argv[7], 1, 1), plant_starts = parse(argv[8], 1, 1);
    const value_list wires = parse(argv[9], 1, 0);
    const value_list controller_outputs = parse(argv[10], 0, 0), plant_outputs = parse(argv[11], 0, 0);
    fmu controllers[2], plants[2];
    for (int k = 0; k < 2; ++k) {
        controllers[k] = start(version, controller, k ? "controller2" : "controller1", argv[4], &controller_starts);
        plants[k] = start(version, plant, k ? "plant2" : "plant1", argv[6], &plant_starts);
    }
    for (long n = 0; n <= steps; ++n) {
        if (n > 0) {
            for (int k = 0; k < 2; ++k) {
                double values[MAX_VALUES];
                get_values(&controllers[k], wires.references, wires.count, values);
                set_values(&plants[k], wires.targets, wires.count, values);
                step(&controllers[k], (double)(n - 1) * STEP_SIZE);
                step(&plants[k], (double)(n - 1) * STEP_SIZE);
            }
        }
        printf("%ld", n);
        for (int k = 0; k < 2; ++k) {
            print_outputs(&controllers[k], &controller_outputs);
            print_outputs(&plants[k], &plant_outputs);
        }
        printf("\n");
    }
    for (int k = 0; k < 2; ++k) {
        finish(&controllers[k]);
        finish(&plants[k]);
    }
    return 0;
}
