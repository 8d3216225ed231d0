/* What the plain FMI 3.0 test hosts (fmi3_host.c, state_host.c) share: the log callback that
 * prints each message on stderr, and a dlsym that ends the host when a function is missing. */
#ifndef NACPG_COSIM_FMI3_HOST_COMMON_H
#define NACPG_COSIM_FMI3_HOST_COMMON_H

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi3FunctionTypes.h"

static void on_log(fmi3InstanceEnvironment environment, fmi3Status status, fmi3String category, fmi3String message) {
    (void)environment;
    fprintf(stderr, "[%d %s] %s\n", (int)status, category, message);
}

/* `name` from `library`, or the end of `program` (exit 1) naming what is missing. */
static void *symbol(void *library, const char *program, const char *name) {
    void *found = dlsym(library, name);
    if (!found) {
        fprintf(stderr, "%s: %s is missing\n", program, name);
        exit(1);
    }
    return found;
}

#endif
