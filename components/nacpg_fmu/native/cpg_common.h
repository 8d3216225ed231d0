/* What NACPG.fmu and HopfCPG.fmu share: CPython 3.11's complex and float arithmetic, the open
 * ends of nacpg.limits' ranges, the graphs of nacpg.graph, the coupled oscillators' common state
 * and the values CpgSlave (cpg_slave.py) stores. Every function mirrors the Python one it names,
 * in the same operation order, so that both models reproduce their Python references bit for bit.
 * The start values and declared ranges are the variable table's (variables.c, generated from the
 * model description), not copies.
 */
#ifndef NACPG_COSIM_CPG_COMMON_H
#define NACPG_COSIM_CPG_COMMON_H

#include <stddef.h>

#define CPG_JOINTS 4 /* cpg_slave.JOINTS */
#define CPG_LAGS (CPG_JOINTS - 1)
#define CPG_PI 3.141592653589793
#define CPG_TWO_PI (2.0 * CPG_PI) /* nacpg.model.TWO_PI */

/* -- CPython 3.11 complex arithmetic (Objects/complexobject.c, Modules/cmathmodule.c) -------- */
typedef struct {
    double re, im;
} cpg_complex;

cpg_complex cpg_complex_of(double re, double im); /* complex(re, im) */
cpg_complex cpg_real(double x);                    /* a float operand of complex arithmetic: complex(x, 0.0) */
cpg_complex cpg_add(cpg_complex a, cpg_complex b); /* _Py_c_sum */
cpg_complex cpg_sub(cpg_complex a, cpg_complex b); /* _Py_c_diff */
cpg_complex cpg_mul(cpg_complex a, cpg_complex b); /* _Py_c_prod */
cpg_complex cpg_div(cpg_complex a, cpg_complex b); /* _Py_c_quot (Smith's algorithm) */
cpg_complex cpg_j_times(double x);                 /* 1j * x */
cpg_complex cpg_minus_j_times(double x);           /* -1j * x, -1j being complex(-0.0, -1.0) */
cpg_complex cpg_exp(cpg_complex z);                /* cmath.exp, finite z of small real part */
double cpg_abs(cpg_complex z);                     /* abs(z): hypot */
double cpg_phase(cpg_complex z);                   /* cmath.phase, finite z: atan2 */

/* -- CPython float semantics --------------------------------------------------------------------- */
double cpg_mod(double a, double b); /* a % b (float_rem) */
double cpg_max(double a, double b); /* max(a, b): b only if b > a */
double cpg_min(double a, double b); /* min(a, b): b only if b < a */

/* -- the open ends of nacpg.limits.RANGES and cpg_slave's POSITIVE ------------------------------ */
/* A model description's min and max are inclusive, and the wrapper checks them (and finiteness)
 * before a setter runs; what it cannot state is which ends are open. */
typedef enum {
    CPG_CLOSED,     /* amplitude, offset, lag; cpg_slave.NON_NEGATIVE */
    CPG_OPEN_BELOW, /* omega > 0; cpg_slave.POSITIVE */
    CPG_OPEN        /* asymmetry, in (-1, 1) */
} cpg_ends;

/* -- nacpg.graph and the graph-derived lists of CoupledOscillators and NACPG --------------------- */
typedef struct {
    int count;
    int j[CPG_JOINTS - 1];
    double weight[CPG_JOINTS - 1];
} cpg_neighbours;

typedef struct {
    int i, j;
    double w_ij, w_ji;
} cpg_pair;

#define CPG_MAX_PAIRS (CPG_JOINTS * (CPG_JOINTS - 1) / 2)

typedef struct {
    cpg_neighbours neighbours[CPG_JOINTS]; /* CoupledOscillators._neighbours, in edge order */
    int pair_count;
    cpg_pair pairs[CPG_MAX_PAIRS]; /* nacpg.model._pairs: sorted by (i, j) */
} cpg_graph;

/* chain(4, weight) or fully_connected(4, weight), then its neighbours and pairs. */
void cpg_graph_build(cpg_graph *graph, int fully_connected, double weight);

/* graph.phases_from_lags */
void cpg_phases_from_lags(const double lags[CPG_LAGS], double phases[CPG_JOINTS]);

/* The coupling of eqs. (1)/(2): rotated[k] = cmath.exp(-1j * phase[k]) * state[k] ... */
void cpg_rotate(const double phase[CPG_JOINTS], const cpg_complex state[CPG_JOINTS], cpg_complex rotated[CPG_JOINTS]);
/* ... and cmath.exp(1j * phase_i) * sum(w * rotated[j] for j, w in neighbours[i]). */
cpg_complex cpg_coupling(const cpg_graph *graph, int i, double phase_i, const cpg_complex rotated[CPG_JOINTS]);

/* -- CoupledOscillators: graph, state, clock; and the theta the slave last read ------------------ */
typedef struct {
    cpg_graph graph;
    double x[CPG_JOINTS], y[CPG_JOINTS];
    long long steps;
    double time;
    double theta[CPG_JOINTS]; /* CpgSlave.theta: read at rebuild and after each step */
} cpg_oscillators;

/* The tail of CoupledOscillators.step, after `count` updates. */
void cpg_clock(cpg_oscillators *osc, int count);

/* theta_k, x_k or y_k: 1 and *value when vr is one of them. */
int cpg_output(const cpg_oscillators *osc, unsigned int vr, double *value);

/* -- CpgSlave.values: where each real input and parameter is stored ------------------------------ */
enum {
    CPG_V_OMEGA,
    CPG_V_A,                         /* A_1..A_4 */
    CPG_V_DPHI = CPG_V_A + CPG_JOINTS, /* dphi_1..dphi_3 */
    CPG_V_ALPHA = CPG_V_DPHI + CPG_LAGS,
    CPG_V_H,
    CPG_SHARED_VALUES /* a model's own values follow */
};

typedef enum { CPG_OMEGA, CPG_AMPLITUDE, CPG_OFFSET, CPG_ASYMMETRY, CPG_LAG, CPG_PARAMETER } cpg_input;

typedef struct {
    int index;       /* in the model's value array */
    cpg_input input; /* which model setter it reaches while running */
    int joint;       /* 0-based joint (or lag) of a per-joint input */
    cpg_ends ends;   /* of its declared range */
} cpg_slot;

/* Range.problem for a value within the declared range of variable vr (stored at `slot`): 0, or 1
 * with the reason in `why` if it is an open end. */
int cpg_problem(unsigned int vr, const cpg_slot *slot, double value, char *why, size_t size);

/* The index of vr in vrs[0..count-1], or -1. */
int cpg_find(const unsigned int *vrs, int count, unsigned int vr);

/* omega, A_k, dphi_k, alpha or h: 1 and *slot when vr is one of them. */
int cpg_shared_slot(unsigned int vr, cpg_slot *slot);

/* Every real input and parameter that `find` stores in value[] at its start value (the table's). */
void cpg_starts(double value[], int (*find)(unsigned int vr, cpg_slot *slot));

/* CheckedSlave.register_real's setter with CpgSlave's checks: find vr's slot with `find` (0 if
 * vr is not a real input or parameter), check v and store it. What the model does next: nothing
 * (unchanged), refuse (why written), rebuild from the stored values (before initialization), or
 * apply v to the running model through the slot's setter. */
typedef enum { CPG_UNCHANGED, CPG_REFUSED, CPG_REBUILD, CPG_APPLY } cpg_stored;
cpg_stored cpg_store(double value[], int (*find)(unsigned int vr, cpg_slot *slot), unsigned int vr, double v,
                     int running, cpg_slot *slot, char *why, size_t size);

/* The lags dphi_1..dphi_3 as set phases (CoupledOscillators.set_lags; the lags stored are valid). */
void cpg_lag_phases(const double value[], double phases[CPG_JOINTS]);

/* -- checks of a restored state (model.h's model_check) ------------------------------------------- */

/* Whether every value in values[0..count-1] is finite. */
int cpg_all_finite(const double *values, int count);

/* 0 if every value in values[0..count-1] is finite, else 1 with "name_k = value is not finite"
 * (k from 1) in `why`. */
int cpg_not_finite(const char *name, const double *values, int count, char *why, size_t size);

/* The setters' rule (cpg_problem) for every real input and parameter that `find` stores in
 * value[]: 0, or 1 with "name = value reason" in `why`. */
int cpg_check_values(const double value[], int (*find)(unsigned int vr, cpg_slot *slot), char *why, size_t size);

/* Whether `osc` is what the oscillators' own code leaves: its graph that of cpg_graph_build with
 * these arguments, a finite state and theta, a clock of a whole, non-negative step count. 0, or
 * 1 with the field in `why`. */
int cpg_check_oscillators(const cpg_oscillators *osc, int fully_connected, double weight, char *why, size_t size);

#endif
