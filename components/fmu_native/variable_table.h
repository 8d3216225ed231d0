/* The variable table each native FMU is generated with (variables.c): what the wrapper checks. */
#ifndef NACPG_COSIM_VARIABLE_TABLE_H
#define NACPG_COSIM_VARIABLE_TABLE_H

typedef enum { TYPE_REAL, TYPE_INTEGER, TYPE_BOOLEAN, TYPE_STRING } variable_type;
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
    double min, max; /* declared range of a Real, checked by the wrapper */
    const char *unit; /* of a Real, "" if none */
} variable_info;

#endif
