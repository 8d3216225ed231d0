/* What NACPG.fmu and HopfCPG.fmu share; see cpg_common.h. */
#include "cpg_common.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model.h"

const double MODEL_BASE_STEP = 0.01; /* CheckedSlave.base_step */

/* -- complex ------------------------------------------------------------------------------------- */
cpg_complex cpg_complex_of(double re, double im) {
    cpg_complex z;
    z.re = re;
    z.im = im;
    return z;
}

cpg_complex cpg_real(double x) { return cpg_complex_of(x, 0.0); }

cpg_complex cpg_add(cpg_complex a, cpg_complex b) { return cpg_complex_of(a.re + b.re, a.im + b.im); }

cpg_complex cpg_sub(cpg_complex a, cpg_complex b) { return cpg_complex_of(a.re - b.re, a.im - b.im); }

cpg_complex cpg_mul(cpg_complex a, cpg_complex b) {
    return cpg_complex_of(a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re);
}

cpg_complex cpg_div(cpg_complex a, cpg_complex b) {
    const double abs_re = b.re < 0 ? -b.re : b.re;
    const double abs_im = b.im < 0 ? -b.im : b.im;
    if (abs_re >= abs_im) {
        if (abs_re == 0.0) { /* Python raises ZeroDivisionError; only ever called with dt > 0 */
            return cpg_complex_of(0.0, 0.0);
        }
        const double ratio = b.im / b.re;
        const double denom = b.re + b.im * ratio;
        return cpg_complex_of((a.re + a.im * ratio) / denom, (a.im - a.re * ratio) / denom);
    }
    if (abs_im >= abs_re) {
        const double ratio = b.re / b.im;
        const double denom = b.re * ratio + b.im;
        return cpg_complex_of((a.re * ratio + a.im) / denom, (a.im * ratio - a.re) / denom);
    }
    return cpg_complex_of(NAN, NAN); /* b has a NaN part */
}

cpg_complex cpg_j_times(double x) { return cpg_mul(cpg_complex_of(0.0, 1.0), cpg_real(x)); }

cpg_complex cpg_minus_j_times(double x) { return cpg_mul(cpg_complex_of(-0.0, -1.0), cpg_real(x)); }

cpg_complex cpg_exp(cpg_complex z) {
    const double l = exp(z.re);
    return cpg_complex_of(l * cos(z.im), l * sin(z.im));
}

double cpg_abs(cpg_complex z) { return hypot(z.re, z.im); }

double cpg_phase(cpg_complex z) { return atan2(z.im, z.re); }

/* -- float --------------------------------------------------------------------------------------- */
double cpg_mod(double a, double b) {
    double mod = fmod(a, b);
    if (mod != 0.0) {
        if ((b < 0) != (mod < 0)) {
            mod += b;
        }
    } else {
        mod = copysign(0.0, b);
    }
    return mod;
}

double cpg_max(double a, double b) { return b > a ? b : a; }

double cpg_min(double a, double b) { return b < a ? b : a; }

/* -- open ends ----------------------------------------------------------------------------------- */
int cpg_problem(unsigned int vr, const cpg_slot *s, double value, char *why, size_t size) {
    const variable_info *variable = &MODEL_VARIABLES[vr];
    /* Range._unit_suffix: an input's range has its variable's unit ("1", a ratio's, is none), a
     * parameter's (POSITIVE) none */
    const char *unit = s->input == CPG_PARAMETER || strcmp(variable->unit, "1") == 0 ? "" : variable->unit;
    const char *space = *unit ? " " : "";
    if (s->ends != CPG_CLOSED && variable->has_min && value == variable->min) {
        snprintf(why, size, "must be > %g%s%s", variable->min, space, unit);
    } else if (s->ends == CPG_OPEN && variable->has_max && value == variable->max) {
        snprintf(why, size, "must be < %g%s%s", variable->max, space, unit);
    } else {
        return 0;
    }
    return 1;
}

/* -- graphs -------------------------------------------------------------------------------------- */
void cpg_graph_build(cpg_graph *graph, int fully_connected, double weight) {
    double w[CPG_JOINTS][CPG_JOINTS] = {{0.0}}; /* h_ij; 0: no edge */
    for (int i = 0; i < CPG_JOINTS; i++) {
        graph->neighbours[i].count = 0;
        for (int j = 0; j < CPG_JOINTS; j++) {
            /* graph.chain: each neighbour; graph.fully_connected: every other; none when h = 0 */
            const int edge = weight != 0.0 && j != i && (fully_connected || j == i - 1 || j == i + 1);
            if (edge) {
                cpg_neighbours *n = &graph->neighbours[i];
                n->j[n->count] = j;
                n->weight[n->count] = weight;
                n->count++;
                w[i][j] = weight;
            }
        }
    }
    graph->pair_count = 0; /* model._pairs: each coupled pair once, sorted */
    for (int i = 0; i < CPG_JOINTS; i++) {
        for (int j = i + 1; j < CPG_JOINTS; j++) {
            if (w[i][j] > 0.0 || w[j][i] > 0.0) {
                cpg_pair *p = &graph->pairs[graph->pair_count++];
                p->i = i;
                p->j = j;
                p->w_ij = w[i][j];
                p->w_ji = w[j][i];
            }
        }
    }
}

void cpg_phases_from_lags(const double lags[CPG_LAGS], double phases[CPG_JOINTS]) {
    phases[0] = 0.0;
    for (int k = 0; k < CPG_LAGS; k++) {
        phases[k + 1] = phases[k] - lags[k];
    }
}

void cpg_rotate(const double phase[CPG_JOINTS], const cpg_complex state[CPG_JOINTS], cpg_complex rotated[CPG_JOINTS]) {
    for (int k = 0; k < CPG_JOINTS; k++) {
        rotated[k] = cpg_mul(cpg_exp(cpg_minus_j_times(phase[k])), state[k]);
    }
}

cpg_complex cpg_coupling(const cpg_graph *graph, int i, double phase_i, const cpg_complex rotated[CPG_JOINTS]) {
    const cpg_neighbours *n = &graph->neighbours[i];
    cpg_complex sum = cpg_real(0.0); /* sum() starts from int 0, taken as complex(0.0, 0.0) */
    for (int k = 0; k < n->count; k++) {
        sum = cpg_add(sum, cpg_mul(cpg_real(n->weight[k]), rotated[n->j[k]]));
    }
    return cpg_mul(cpg_exp(cpg_j_times(phase_i)), sum);
}

/* -- oscillators ----------------------------------------------------------------------------------- */
/* CpgSlave.advance_partial: a sampled-data controller runs the ticks that fall in the step and
 * holds its outputs in between, whatever the step's duration. */
model_status model_step_partial(model *m, int ticks, double duration, char *why, size_t size) {
    (void)duration;
    return ticks > 0 ? model_step(m, ticks, why, size) : MODEL_OK;
}

void cpg_clock(cpg_oscillators *osc, int count) {
    osc->steps += count;
    osc->time = (double)osc->steps * MODEL_BASE_STEP;
}

static const unsigned int THETA_VR[CPG_JOINTS] = {VR_theta_1, VR_theta_2, VR_theta_3, VR_theta_4};
static const unsigned int X_VR[CPG_JOINTS] = {VR_x_1, VR_x_2, VR_x_3, VR_x_4};
static const unsigned int Y_VR[CPG_JOINTS] = {VR_y_1, VR_y_2, VR_y_3, VR_y_4};
static const unsigned int A_VR[CPG_JOINTS] = {VR_A_1, VR_A_2, VR_A_3, VR_A_4};
static const unsigned int DPHI_VR[CPG_LAGS] = {VR_dphi_1, VR_dphi_2, VR_dphi_3};

int cpg_output(const cpg_oscillators *osc, unsigned int vr, double *value) {
    int k;
    if ((k = cpg_find(THETA_VR, CPG_JOINTS, vr)) >= 0) {
        *value = osc->theta[k];
    } else if ((k = cpg_find(X_VR, CPG_JOINTS, vr)) >= 0) {
        *value = osc->x[k];
    } else if ((k = cpg_find(Y_VR, CPG_JOINTS, vr)) >= 0) {
        *value = osc->y[k];
    } else {
        return 0;
    }
    return 1;
}

/* -- slave values ---------------------------------------------------------------------------------- */
int cpg_find(const unsigned int *vrs, int count, unsigned int vr) {
    for (int k = 0; k < count; k++) {
        if (vrs[k] == vr) {
            return k;
        }
    }
    return -1;
}

static int slot(cpg_slot *s, int index, cpg_input input, int joint, cpg_ends ends) {
    s->index = index;
    s->input = input;
    s->joint = joint;
    s->ends = ends;
    return 1;
}

int cpg_shared_slot(unsigned int vr, cpg_slot *s) {
    int k;
    if (vr == VR_omega) {
        return slot(s, CPG_V_OMEGA, CPG_OMEGA, 0, CPG_OPEN_BELOW);
    }
    if ((k = cpg_find(A_VR, CPG_JOINTS, vr)) >= 0) {
        return slot(s, CPG_V_A + k, CPG_AMPLITUDE, k, CPG_CLOSED);
    }
    if ((k = cpg_find(DPHI_VR, CPG_LAGS, vr)) >= 0) {
        return slot(s, CPG_V_DPHI + k, CPG_LAG, k, CPG_CLOSED);
    }
    if (vr == VR_alpha) {
        return slot(s, CPG_V_ALPHA, CPG_PARAMETER, 0, CPG_OPEN_BELOW);
    }
    if (vr == VR_h) {
        return slot(s, CPG_V_H, CPG_PARAMETER, 0, CPG_CLOSED);
    }
    return 0;
}

void cpg_starts(double value[], int (*find)(unsigned int vr, cpg_slot *slot)) {
    cpg_slot s;
    for (unsigned int i = 0; i < VARIABLE_COUNT; i++) {
        if (find(MODEL_VARIABLES[i].vr, &s)) {
            value[s.index] = MODEL_VARIABLES[i].start;
        }
    }
}

cpg_stored cpg_store(double value[], int (*find)(unsigned int vr, cpg_slot *slot), unsigned int vr, double v,
                     int running, cpg_slot *s, char *why, size_t size) {
    if (!find(vr, s)) {
        snprintf(why, size, "is not a real input or parameter");
        return CPG_REFUSED;
    }
    if (v == value[s->index]) { /* hosts re-send unchanged inputs every step */
        return CPG_UNCHANGED;
    }
    if (cpg_problem(vr, s, v, why, size)) {
        return CPG_REFUSED;
    }
    value[s->index] = v;
    return running ? CPG_APPLY : CPG_REBUILD;
}

void cpg_lag_phases(const double value[], double phases[CPG_JOINTS]) {
    cpg_phases_from_lags(&value[CPG_V_DPHI], phases);
}

/* -- checks of a restored state -------------------------------------------------------------------- */
int cpg_all_finite(const double *values, int count) {
    for (int k = 0; k < count; k++) {
        if (!isfinite(values[k])) {
            return 0;
        }
    }
    return 1;
}

int cpg_not_finite(const char *name, const double *values, int count, char *why, size_t size) {
    for (int k = 0; k < count; k++) {
        if (!isfinite(values[k])) {
            snprintf(why, size, "%s_%d = %g is not finite", name, k + 1, values[k]);
            return 1;
        }
    }
    return 0;
}

int cpg_check_values(const double value[], int (*find)(unsigned int vr, cpg_slot *slot), char *why, size_t size) {
    char reason[200];
    cpg_slot s;
    for (unsigned int i = 0; i < VARIABLE_COUNT; i++) {
        const variable_info *variable = &MODEL_VARIABLES[i];
        if (find(variable->vr, &s) && cpg_problem(variable->vr, &s, value[s.index], reason, sizeof reason)) {
            snprintf(why, size, "%s = %.17g %s", variable->name, value[s.index], reason);
            return 1;
        }
    }
    return 0;
}

/* Whether two graphs have the same edges and pairs (compared field by field: no padding). */
static int same_graph(const cpg_graph *a, const cpg_graph *b) {
    if (a->pair_count != b->pair_count) {
        return 0;
    }
    for (int i = 0; i < CPG_JOINTS; i++) {
        const cpg_neighbours *n = &a->neighbours[i], *m = &b->neighbours[i];
        if (n->count != m->count) {
            return 0;
        }
        for (int k = 0; k < n->count; k++) {
            if (n->j[k] != m->j[k] || n->weight[k] != m->weight[k]) {
                return 0;
            }
        }
    }
    for (int k = 0; k < a->pair_count; k++) {
        const cpg_pair *p = &a->pairs[k], *q = &b->pairs[k];
        if (p->i != q->i || p->j != q->j || p->w_ij != q->w_ij || p->w_ji != q->w_ji) {
            return 0;
        }
    }
    return 1;
}

int cpg_check_oscillators(const cpg_oscillators *osc, int fully_connected, double weight, char *why, size_t size) {
    cpg_graph expected;
    cpg_graph_build(&expected, fully_connected, weight);
    if (!same_graph(&osc->graph, &expected)) {
        snprintf(why, size, "the coupling graph is not the %s of h = %.17g",
                 fully_connected ? "fully_connected" : "chain", weight);
    } else if (cpg_not_finite("x", osc->x, CPG_JOINTS, why, size) ||
               cpg_not_finite("y", osc->y, CPG_JOINTS, why, size) ||
               cpg_not_finite("theta", osc->theta, CPG_JOINTS, why, size)) {
        return 1;
    } else if (osc->steps < 0 || osc->steps > (1LL << 53) || osc->time != (double)osc->steps * MODEL_BASE_STEP) {
        snprintf(why, size, "the oscillators' clock (steps = %lld, time = %.17g s) is not a step count", osc->steps,
                 osc->time);
    } else {
        return 0;
    }
    return 1;
}
