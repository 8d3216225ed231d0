/* The variable table each native FMU is generated with (variables.c): what the wrapper checks. */
#ifndef NACPG_COSIM_VARIABLE_TABLE_H
#define NACPG_COSIM_VARIABLE_TABLE_H

/* FMI 3.0's variable types; FMI 2.0's Real is TYPE_FLOAT64 and its Integer TYPE_INT32, so one
 * table (the same value references) serves both wrappers. */
typedef enum { TYPE_FLOAT64, TYPE_FLOAT32, TYPE_INT8, TYPE_UINT8, TYPE_INT16, TYPE_UINT16, TYPE_INT32,
               TYPE_UINT32, TYPE_INT64, TYPE_UINT64, TYPE_BOOLEAN, TYPE_STRING, TYPE_BINARY, TYPE_CLOCK,
               TYPE_COUNT } variable_type;
typedef enum { CAUSALITY_PARAMETER, CAUSALITY_CALCULATED_PARAMETER, CAUSALITY_INPUT, CAUSALITY_OUTPUT,
               CAUSALITY_LOCAL, CAUSALITY_INDEPENDENT } variable_causality;
typedef enum { VARIABILITY_CONSTANT, VARIABILITY_FIXED, VARIABILITY_TUNABLE, VARIABILITY_DISCRETE,
               VARIABILITY_CONTINUOUS } variable_variability;

typedef struct {
    unsigned int vr;
    const char *name;
    variable_type type;
    variable_causality causality;
    variable_variability variability;
    int has_min, has_max;
    double min, max; /* declared range of a Float64, checked by the wrapper */
    const char *unit; /* of a Float64, "" if none */
} variable_info;

#endif
