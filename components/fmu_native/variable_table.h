/* The variable table each native FMU is generated with (variables.c) from its model description:
 * what the wrapper checks every call against, and the start values and declared ranges the model
 * reads, so that no C file keeps a copy of them. MODEL_VARIABLES[vr] is the row of value
 * reference vr (the generator refuses a description whose references are not 0, 1, ... in order). */
#ifndef NACPG_COSIM_VARIABLE_TABLE_H
#define NACPG_COSIM_VARIABLE_TABLE_H

#include <stddef.h>

/* FMI 3.0's variable types; FMI 2.0's Real is TYPE_FLOAT64 and its Integer TYPE_INT32, so one
 * table (the same value references) serves both wrappers. */
typedef enum {
    TYPE_FLOAT64,
    TYPE_FLOAT32,
    TYPE_INT8,
    TYPE_UINT8,
    TYPE_INT16,
    TYPE_UINT16,
    TYPE_INT32,
    TYPE_UINT32,
    TYPE_INT64,
    TYPE_UINT64,
    TYPE_BOOLEAN,
    TYPE_STRING,
    TYPE_BINARY,
    TYPE_CLOCK,
    TYPE_COUNT
} variable_type;
typedef enum {
    CAUSALITY_PARAMETER,
    CAUSALITY_CALCULATED_PARAMETER,
    CAUSALITY_INPUT,
    CAUSALITY_OUTPUT,
    CAUSALITY_LOCAL,
    CAUSALITY_INDEPENDENT
} variable_causality;
typedef enum {
    VARIABILITY_CONSTANT,
    VARIABILITY_FIXED,
    VARIABILITY_TUNABLE,
    VARIABILITY_DISCRETE,
    VARIABILITY_CONTINUOUS
} variable_variability;

typedef struct {
    unsigned int vr;
    const char *name;
    variable_type type;
    variable_causality causality;
    variable_variability variability;
    int has_min, has_max;
    double min, max; /* declared range of a Float64, checked by the wrapper */
    const char *unit; /* of a Float64, "" if none */
    double start; /* of a Float64, or a Boolean's as 1.0 or 0.0; 0.0 if none */
    const char *start_string; /* of a String, NULL if none */
} variable_info;

#endif
