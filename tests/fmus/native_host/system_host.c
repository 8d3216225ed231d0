/* A plain C99 co-simulation host for one platform's native binaries, FMI 2.0 or FMI 3.0, with no
 * Python and nothing but the C library: it loads any set of FMUs (dlopen, or LoadLibrary on
 * Windows) and runs TWO copies of the system they make for STEPS steps of 10 ms, each copy wired the
 * same way. Before every step it applies the events of the step's start time, then takes every
 * wire's output and sets it into its input (Jacobi: every FMU sees the outputs from before the
 * step), then steps every FMU. After initialization and after every step it prints the outputs of
 * every instance as IEEE-754 bit patterns (16 hex digits each, written by hand), so runs on
 * different platforms compare bit for bit whatever their C library's printf and strtod do with
 * doubles.
 *
 * Usage: system_host VERSION STEPS WIRES EVENTS LIBRARY TOKEN STARTS OUTPUTS [LIBRARY TOKEN STARTS OUTPUTS ...]
 *   VERSION 2 or 3; then per FMU (numbered from 0 in this order): LIBRARY the shared library, TOKEN
 *   the GUID / instantiation token, STARTS "vr:bits,..." (bits: 16 hex digits), OUTPUTS "vr,...".
 *   WIRES "fmu.vr:fmu.vr,..." (output, then input); EVENTS "step:fmu.vr:bits,...", applied before
 *   step number `step` (counted from 0). Any list may be "-", for none. Output: one line per
 *   communication point, "step,bits,bits,...".
 */
#include <ctype.h>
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

#define MAX_ITEMS 64
#define MAX_FIELDS 4
#define MAX_FMUS 8
#define COPIES 2
#define STEP_SIZE 0.01

/* A list's items, each its numbers in the order its format names them. */
typedef struct {
    size_t count;
    uint64_t items[MAX_ITEMS][MAX_FIELDS];
} list;

typedef struct {
    int version;
    void *library;
    void *instance;
} fmu;

static void fail(const char *what, const char *detail) {
    fprintf(stderr, "system_host: %s %s\n", what, detail);
    exit(1);
}

static void *symbol(void *library, const char *prefix, const char *name) {
    char full[64];
    snprintf(full, sizeof full, "%s%s", prefix, name);
    void *found = library_symbol(library, full);
    if (!found) fail(full, "is missing");
    return found;
}

static double from_bits(uint64_t bits) {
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

/* Items separated by ',', each as format says: 'd' a decimal number, 'x' a hex one, any other
 * character itself ("d.d:d.d" for a wire); "-" for none. */
static list parse(const char *text, const char *format) {
    list parsed = {0};
    if (strcmp(text, "-") == 0) return parsed;
    for (const char *at = text;; ++at) {
        if (parsed.count == MAX_ITEMS) fail("too many items in", text);
        size_t field = 0;
        for (const char *expected = format; *expected; ++expected) {
            if (*expected == 'd' || *expected == 'x') {
                char *end;
                const int digit = *expected == 'd' ? isdigit((unsigned char)*at) : isxdigit((unsigned char)*at);
                if (!digit) fail("malformed list", text);
                parsed.items[parsed.count][field++] = strtoull(at, &end, *expected == 'd' ? 10 : 16);
                at = end;
            } else if (*at++ != *expected) {
                fail("malformed list", text);
            }
        }
        parsed.count++;
        if (*at == '\0') return parsed;
        if (*at != ',') fail("malformed list", text);
    }
}

/* The FMU numbers of a wire's or event's items must name one of the `count` FMUs. */
static void check_fmus(const list *items, size_t field, size_t count, const char *text) {
    for (size_t i = 0; i < items->count; ++i)
        if (items->items[i][field] >= count) fail("no such FMU in", text);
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

static void set_value(fmu *unit, unsigned int reference, double value) {
    int failed;
    if (unit->version == 2) {
        fmi2SetRealTYPE *set = symbol(unit->library, "fmi2", "SetReal");
        failed = set(unit->instance, &reference, 1, &value) != fmi2OK;
    } else {
        fmi3SetFloat64TYPE *set = symbol(unit->library, "fmi3", "SetFloat64");
        failed = set(unit->instance, &reference, 1, &value, 1) != fmi3OK;
    }
    if (failed) fail("setting a value", "failed");
}

static double get_value(fmu *unit, unsigned int reference) {
    double value;
    int failed;
    if (unit->version == 2) {
        fmi2GetRealTYPE *get = symbol(unit->library, "fmi2", "GetReal");
        failed = get(unit->instance, &reference, 1, &value) != fmi2OK;
    } else {
        fmi3GetFloat64TYPE *get = symbol(unit->library, "fmi3", "GetFloat64");
        failed = get(unit->instance, &reference, 1, &value, 1) != fmi3OK;
    }
    if (failed) fail("getting a value", "failed");
    return value;
}

/* Instantiate, apply the starts in initialization mode, leave it. */
static fmu start(int version, void *library, const char *name, const char *token, const list *starts) {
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
    for (size_t i = 0; i < starts->count; ++i)
        set_value(&unit, (unsigned int)starts->items[i][0], from_bits(starts->items[i][1]));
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

/* One step of a copy of the system: its events at step n, its wires, every FMU's doStep. */
static void advance_system(fmu *units, size_t count, const list *events, const list *wires, long n) {
    double values[MAX_ITEMS];
    for (size_t i = 0; i < events->count; ++i)
        if (events->items[i][0] == (uint64_t)n)
            set_value(&units[events->items[i][1]], (unsigned int)events->items[i][2], from_bits(events->items[i][3]));
    for (size_t i = 0; i < wires->count; ++i)
        values[i] = get_value(&units[wires->items[i][0]], (unsigned int)wires->items[i][1]);
    for (size_t i = 0; i < wires->count; ++i)
        set_value(&units[wires->items[i][2]], (unsigned int)wires->items[i][3], values[i]);
    for (size_t k = 0; k < count; ++k) step(&units[k], (double)n * STEP_SIZE);
}

int main(int argc, char **argv) {
    if (argc < 9 || (argc - 5) % 4 != 0 || (argc - 5) / 4 > MAX_FMUS) {
        fprintf(stderr,
                "usage: system_host VERSION STEPS WIRES EVENTS LIBRARY TOKEN STARTS OUTPUTS "
                "[LIBRARY TOKEN STARTS OUTPUTS ...] (at most %d FMUs)\n",
                MAX_FMUS);
        return 2;
    }
    const int version = atoi(argv[1]);
    if (version != 2 && version != 3) fail("VERSION is 2 or 3, not", argv[1]);
    const long steps = strtol(argv[2], NULL, 10);
    const size_t count = (size_t)(argc - 5) / 4;
    const list wires = parse(argv[3], "d.d:d.d"), events = parse(argv[4], "d:d.d:x");
    check_fmus(&wires, 0, count, argv[3]);
    check_fmus(&wires, 2, count, argv[3]);
    check_fmus(&events, 1, count, argv[4]);
    list outputs[MAX_FMUS];
    fmu units[COPIES][MAX_FMUS];
    for (size_t k = 0; k < count; ++k) {
        char **arguments = argv + 5 + 4 * k;
        void *library = open_library(arguments[0]);
        if (!library) fail("cannot load", arguments[0]);
        const list starts = parse(arguments[2], "d:x");
        outputs[k] = parse(arguments[3], "d");
        for (int copy = 0; copy < COPIES; ++copy) {
            char name[32];
            snprintf(name, sizeof name, "fmu%u_copy%d", (unsigned int)k, copy + 1);
            units[copy][k] = start(version, library, name, arguments[1], &starts);
        }
    }
    for (long n = 0; n <= steps; ++n) {
        if (n > 0)
            for (int copy = 0; copy < COPIES; ++copy) advance_system(units[copy], count, &events, &wires, n - 1);
        printf("%ld", n);
        for (int copy = 0; copy < COPIES; ++copy)
            for (size_t k = 0; k < count; ++k)
                for (size_t i = 0; i < outputs[k].count; ++i)
                    print_bits(get_value(&units[copy][k], (unsigned int)outputs[k].items[i][0]));
        printf("\n");
    }
    for (int copy = 0; copy < COPIES; ++copy)
        for (size_t k = 0; k < count; ++k) finish(&units[copy][k]);
    return 0;
}
