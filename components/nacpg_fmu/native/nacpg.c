/* NACPG.fmu's model: nacpg.model.NACPG (schemes "precise" and "paper") as the FMU adapter
 * nacpg_slave.NACPG drives it, bit for bit. Each function names the Python one it mirrors.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cpg_common.h"
#include "model.h"

enum { PRECISE, PAPER };        /* nacpg.model.INTEGRATION_SCHEMES */
enum { CHAIN, FULLY_CONNECTED }; /* nacpg_slave.TOPOLOGIES */
static const char *const INTEGRATION_SCHEMES[] = {"precise", "paper"};
static const char *const TOPOLOGIES[] = {"chain", "fully_connected"};

#define MIN_DURATION 0.05 /* shaping.MIN_DURATION */
#define PAPER_RESCALE_MIN 1e-3 /* the paper scheme rescales on an amplitude change within these */
#define PAPER_RESCALE_MAX 1e3

/* Values beyond the shared ones (CpgSlave.values of nacpg_slave.NACPG). */
enum {
    V_B = CPG_SHARED_VALUES, /* b_1..b_4 */
    V_HA = V_B + CPG_JOINTS, /* h_a_1..h_a_4 */
    V_CF_GAIN = V_HA + CPG_JOINTS,
    V_AMPLITUDE_RATE,
    V_OFFSET_RATE,
    V_PHASE_RATE,
    VALUE_COUNT
};

/* shaping.Transition */
typedef struct {
    double value, speed, target, start, start_speed, duration, elapsed;
} transition;

enum { AMP, OFF, PHA, SHAPED }; /* NACPG._amp, _off, _pha */

struct model {
    double value[VALUE_COUNT];
    int scheme, topology, start_from_rest;
    cpg_oscillators osc;
    double omega[CPG_JOINTS], asymmetry[CPG_JOINTS];
    transition shaped[SHAPED][CPG_JOINTS];
    int moving[SHAPED][CPG_JOINTS]; /* NACPG._moving, as a flag per transition */
    double decay;
    double cf[CPG_JOINTS];
    double in_weight[CPG_JOINTS]; /* NACPG._pull: sum_j h_ij */
    double rate_x[CPG_JOINTS], rate_y[CPG_JOINTS], zeta[CPG_JOINTS], radius[CPG_JOINTS], psi[CPG_JOINTS];
};

/* -- shaping.Transition ------------------------------------------------------------------------- */
/* Transition.jump (and Transition.__init__, which leaves the same state) */
static void jump(transition *t, double value) {
    t->value = t->target = t->start = value;
    t->speed = t->start_speed = 0.0;
    t->duration = t->elapsed = 0.0;
}

/* Transition.retarget */
static void retarget(transition *t, double target, double rate) {
    const double change = target - t->value;
    double speed = t->speed * change > 0.0 ? t->speed : 0.0;
    double duration = rate > 0 ? cpg_max(MIN_DURATION, 1.5 * fabs(change) / rate) : MIN_DURATION;
    if (speed != 0.0) {
        duration = cpg_max(cpg_min(duration, 3.0 * fabs(change) / fabs(speed)), MIN_DURATION);
        speed = copysign(cpg_min(fabs(speed), 3.0 * fabs(change) / duration), speed);
    }
    t->target = target;
    t->start = t->value;
    t->start_speed = speed;
    t->duration = duration;
    t->elapsed = 0.0;
}

/* Transition.advance; returns Transition.active after it */
static int advance(transition *t, double dt) {
    t->elapsed += dt;
    const double duration = t->duration;
    if (t->elapsed >= duration) {
        t->value = t->target;
        t->speed = 0.0;
        t->duration = t->elapsed = 0.0;
        return 0;
    }
    const double s = t->elapsed / duration;
    const double s2 = s * s;
    const double s3 = s2 * s;
    const double start = t->start, scaled_speed = t->start_speed * duration, target = t->target;
    t->value = (2 * s3 - 3 * s2 + 1) * start + (s3 - 2 * s2 + s) * scaled_speed + (3 * s2 - 2 * s3) * target;
    t->speed = ((6 * s2 - 6 * s) * start + (3 * s2 - 4 * s + 1) * scaled_speed + (6 * s - 6 * s2) * target) / duration;
    return t->elapsed < t->duration;
}

/* -- nacpg.model helpers --------------------------------------------------------------------------- */
/* constraint */
static double constraint(double omega, double asymmetry, double dt, double gain, double pull) {
    const double fastest = (omega + pull) / (1.0 - fabs(asymmetry));
    return gain * fastest * (1.0 + fastest * dt);
}

/* angle_from_phase */
static double angle_from_phase(double phase, double asymmetry) {
    phase = cpg_mod(phase, CPG_TWO_PI);
    const double upper = CPG_PI * (1.0 + asymmetry);
    if (phase < upper) {
        return phase / (1.0 + asymmetry);
    }
    return CPG_PI + (phase - upper) / (1.0 - asymmetry);
}

/* phase_from_angle */
static double phase_from_angle(double angle, double asymmetry) {
    angle = cpg_mod(angle, CPG_TWO_PI);
    if (angle < CPG_PI) {
        return angle * (1.0 + asymmetry);
    }
    return CPG_PI * (1.0 + asymmetry) + (angle - CPG_PI) * (1.0 - asymmetry);
}

/* -- NACPG ---------------------------------------------------------------------------------------- */
/* NACPG._centre[i], _gain[i], _set_phase[i]: what _sync copies, always equal to the transitions */
static double centre(const model *m, int i) { return m->shaped[OFF][i].value; }

/* NACPG._turn_rate */
static double turn_rate(const model *m, int i) {
    if (m->scheme == PAPER) {
        return m->omega[i] / m->zeta[i];
    }
    const int upper = m->osc.y[i] - centre(m, i) >= 0.0;
    return m->omega[i] / (upper ? 1.0 + m->asymmetry[i] : 1.0 - m->asymmetry[i]);
}

/* NACPG._update_constraint */
static void update_constraint(model *m, int i, double phase_speed, double offset_speed) {
    const double phase = cpg_max(phase_speed, fabs(m->shaped[PHA][i].speed));
    const double offset = cpg_max(offset_speed, fabs(m->shaped[OFF][i].speed));
    m->cf[i] = constraint(m->omega[i], m->asymmetry[i], MODEL_BASE_STEP, m->value[V_CF_GAIN], m->in_weight[i] + phase) +
               offset;
}

/* NACPG._rebase */
static void rebase(model *m, int i, double rate_before) {
    const double dt = MODEL_BASE_STEP;
    const cpg_complex u = cpg_complex_of(m->osc.x[i], m->osc.y[i] - centre(m, i));
    const double rate = turn_rate(m, i);
    if (m->scheme == PAPER) {
        m->rate_x[i] -= (rate - rate_before) * u.im;
        m->rate_y[i] += (rate - rate_before) * u.re;
    } else {
        const cpg_complex turned = cpg_exp(cpg_mul(cpg_j_times(rate), cpg_real(dt)));
        const cpg_complex chord = cpg_div(cpg_sub(turned, cpg_real(1.0)), cpg_real(dt));
        const cpg_complex turn = cpg_mul(chord, u);
        m->rate_x[i] = turn.re;
        m->rate_y[i] = turn.im + m->shaped[OFF][i].speed;
    }
    update_constraint(m, i, 0.0, 0.0);
}

/* NACPG._retarget */
static void retarget_input(model *m, int kind, int i, double value, double rate) {
    transition *t = &m->shaped[kind][i];
    if (value != t->target) {
        retarget(t, value, rate);
        m->moving[kind][i] = 1;
    }
}

/* NACPG.set_omega (every oscillator) */
static void set_omega(model *m, double value) {
    for (int k = 0; k < CPG_JOINTS; k++) {
        const double before = turn_rate(m, k);
        m->omega[k] = value;
        rebase(m, k, before);
    }
}

/* NACPG.set_amplitude */
static void set_amplitude(model *m, int i, double value) {
    transition *t = &m->shaped[AMP][i];
    if (m->scheme == PAPER) {
        const double ratio = value > 0.0 ? t->value / value : 0.0;
        if (PAPER_RESCALE_MIN <= ratio && ratio <= PAPER_RESCALE_MAX) {
            m->rate_x[i] *= ratio;
            m->rate_y[i] *= ratio;
            m->osc.x[i] *= ratio;
            m->osc.y[i] *= ratio;
        }
        jump(t, value);
    } else {
        const double rate = m->value[V_AMPLITUDE_RATE] * m->omega[i] * cpg_max(t->value, value);
        retarget_input(m, AMP, i, value, rate);
    }
}

/* NACPG.set_offset */
static void set_offset(model *m, int i, double value) {
    if (m->scheme == PAPER) {
        jump(&m->shaped[OFF][i], value);
    } else {
        retarget_input(m, OFF, i, value, m->value[V_OFFSET_RATE] * m->omega[i]);
    }
}

/* NACPG.set_asymmetry */
static void set_asymmetry(model *m, int i, double value) {
    const double before = turn_rate(m, i);
    if (m->scheme == PRECISE) {
        const double angle = angle_from_phase(m->psi[i], m->asymmetry[i]);
        const double moved = remainder(phase_from_angle(angle, value) - m->psi[i], CPG_TWO_PI);
        m->psi[i] += moved;
        transition *t = &m->shaped[PHA][i];
        t->value += moved; /* Transition.displace */
        retarget(t, t->target, m->value[V_PHASE_RATE] * m->omega[i]);
        m->moving[PHA][i] = 1;
    }
    m->asymmetry[i] = value;
    m->zeta[i] = 1.0 - value * copysign(1.0, m->rate_x[i]);
    rebase(m, i, before);
}

/* NACPG.set_phase */
static void set_phase(model *m, int i, double value) {
    transition *t = &m->shaped[PHA][i];
    if (m->scheme == PAPER) {
        jump(t, value);
    } else {
        value = t->value + remainder(value - t->value, CPG_TWO_PI);
        retarget_input(m, PHA, i, value, m->value[V_PHASE_RATE] * m->omega[i]);
    }
}

/* CoupledOscillators.set_lags, from the stored lags */
static void set_lags(model *m) {
    double phases[CPG_JOINTS];
    cpg_lag_phases(m->value, phases);
    for (int i = 0; i < CPG_JOINTS; i++) {
        set_phase(m, i, phases[i]);
    }
}

/* NACPG.reset(start_radius=1.0, from_rest) */
static void reset(model *m, int from_rest) {
    for (int kind = 0; kind < SHAPED; kind++) {
        for (int i = 0; i < CPG_JOINTS; i++) {
            jump(&m->shaped[kind][i], m->shaped[kind][i].target);
            m->moving[kind][i] = 0;
        }
    }
    m->osc.steps = 0;
    m->osc.time = 0.0;
    for (int i = 0; i < CPG_JOINTS; i++) {
        const double h = m->asymmetry[i];
        const double phase = cpg_mod(m->shaped[PHA][i].value, CPG_TWO_PI);
        m->psi[i] = phase;
        m->radius[i] = 1.0;
        const cpg_complex u = cpg_mul(cpg_real(1.0), cpg_exp(cpg_j_times(angle_from_phase(phase, h))));
        m->osc.x[i] = u.re;
        m->osc.y[i] = u.im + centre(m, i);
        const double rate = m->omega[i] / (u.im >= 0.0 ? 1.0 + h : 1.0 - h);
        m->rate_x[i] = -rate * u.im;
        m->rate_y[i] = rate * u.re;
        m->zeta[i] = 1.0 - h * copysign(1.0, m->rate_x[i]);
        rebase(m, i, rate);
    }
    if (from_rest) {
        for (int i = 0; i < CPG_JOINTS; i++) {
            transition *t = &m->shaped[AMP][i];
            const double amplitude = t->target;
            jump(t, 0.0);
            retarget_input(m, AMP, i, amplitude, m->value[V_AMPLITUDE_RATE] * m->omega[i] * amplitude);
        }
    }
}

/* NACPG.theta, as CpgSlave keeps it */
static void read_theta(model *m) {
    for (int i = 0; i < CPG_JOINTS; i++) {
        m->osc.theta[i] = m->shaped[AMP][i].value * m->osc.y[i];
    }
}

/* CpgSlave.rebuild with nacpg_slave.NACPG.make_model: NACPG.__init__ from the stored values, then
 * the start from rest. __init__'s own reset() leaves nothing that reset(from_rest=True) does not
 * set again from the same inputs, so one reset gives the same state. */
static void rebuild(model *m) {
    double phases[CPG_JOINTS];
    cpg_graph_build(&m->osc.graph, m->topology == FULLY_CONNECTED, m->value[CPG_V_H]);
    cpg_lag_phases(m->value, phases);
    for (int i = 0; i < CPG_JOINTS; i++) {
        m->omega[i] = m->value[CPG_V_OMEGA];
        m->asymmetry[i] = m->value[V_HA + i];
        jump(&m->shaped[AMP][i], m->value[CPG_V_A + i]);
        jump(&m->shaped[OFF][i], m->value[V_B + i]);
        jump(&m->shaped[PHA][i], phases[i]);
        const cpg_neighbours *n = &m->osc.graph.neighbours[i];
        double pull = 0.0; /* sum() of floats from int 0 */
        for (int k = 0; k < n->count; k++) {
            pull += n->weight[k];
        }
        m->in_weight[i] = pull;
    }
    m->decay = exp(-2.0 * m->value[CPG_V_ALPHA] * MODEL_BASE_STEP);
    reset(m, m->start_from_rest && m->scheme == PRECISE);
    read_theta(m);
}

/* NACPG._clamped: eq. (4) */
static void clamped(const model *m, int i, double *rate_x, double *rate_y) {
    const double old_x = m->rate_x[i], old_y = m->rate_y[i], bound = m->cf[i];
    *rate_x = cpg_min(cpg_max(*rate_x, old_x - bound), old_x + bound);
    *rate_y = cpg_min(cpg_max(*rate_y, old_y - bound), old_y + bound);
}

/* NACPG._advance_transitions */
static void advance_transitions(model *m) {
    double phase_speed[CPG_JOINTS], offset_speed[CPG_JOINTS];
    for (int i = 0; i < CPG_JOINTS; i++) {
        phase_speed[i] = fabs(m->shaped[PHA][i].speed);
        offset_speed[i] = fabs(m->shaped[OFF][i].speed);
    }
    for (int kind = 0; kind < SHAPED; kind++) {
        for (int i = 0; i < CPG_JOINTS; i++) {
            if (m->moving[kind][i]) {
                m->moving[kind][i] = advance(&m->shaped[kind][i], MODEL_BASE_STEP);
            }
        }
    }
    for (int i = 0; i < CPG_JOINTS; i++) {
        update_constraint(m, i, phase_speed[i], offset_speed[i]);
    }
}

static int any_moving(const model *m) {
    for (int kind = 0; kind < SHAPED; kind++) {
        for (int i = 0; i < CPG_JOINTS; i++) {
            if (m->moving[kind][i]) {
                return 1;
            }
        }
    }
    return 0;
}

/* PreciseNACPG._step */
static void step_precise(model *m) {
    if (any_moving(m)) {
        advance_transitions(m);
    }
    const double dt = MODEL_BASE_STEP;
    double *x = m->osc.x, *y = m->osc.y, *psi = m->psi;
    double pull[CPG_JOINTS] = {0.0, 0.0, 0.0, 0.0};
    for (int k = 0; k < m->osc.graph.pair_count; k++) {
        const cpg_pair *p = &m->osc.graph.pairs[k];
        const double set_j = m->shaped[PHA][p->j].value, set_i = m->shaped[PHA][p->i].value;
        const double pulled = sin((psi[p->j] - set_j) - (psi[p->i] - set_i));
        pull[p->i] += p->w_ij * pulled;
        pull[p->j] -= p->w_ji * pulled;
    }
    for (int i = 0; i < CPG_JOINTS; i++) {
        double phase = psi[i] + dt * (m->omega[i] + m->shaped[PHA][i].speed + pull[i]);
        if (phase >= CPG_TWO_PI || phase < 0.0) {
            phase = cpg_mod(phase, CPG_TWO_PI);
        }
        double r = m->radius[i];
        if (r != 1.0) {
            r /= sqrt(r * r + (1.0 - r * r) * m->decay);
        }
        const double h = m->asymmetry[i];
        const double angle = h == 0.0 ? phase : angle_from_phase(phase, h);
        const double b = centre(m, i);
        double new_x = r * cos(angle);
        double new_y = r * sin(angle) + b;
        double rate_x = (new_x - x[i]) / dt;
        double rate_y = (new_y - y[i]) / dt;
        const double bound = m->cf[i];
        if (fabs(rate_x - m->rate_x[i]) > bound || fabs(rate_y - m->rate_y[i]) > bound) {
            clamped(m, i, &rate_x, &rate_y); /* CF binds: the state is where the clamp put it */
            new_x = x[i] + rate_x * dt;
            new_y = y[i] + rate_y * dt;
            const cpg_complex u = cpg_complex_of(new_x, new_y - b);
            r = cpg_abs(u);
            phase = phase_from_angle(cpg_phase(u), h);
        }
        m->rate_x[i] = rate_x;
        m->rate_y[i] = rate_y;
        x[i] = new_x;
        y[i] = new_y;
        m->radius[i] = r;
        psi[i] = phase;
    }
}

/* PaperNACPG._step */
static void step_paper(model *m) {
    const double dt = MODEL_BASE_STEP, alpha = m->value[CPG_V_ALPHA];
    cpg_complex u[CPG_JOINTS], rotated[CPG_JOINTS];
    double set_phase[CPG_JOINTS];
    for (int i = 0; i < CPG_JOINTS; i++) {
        u[i] = cpg_complex_of(m->osc.x[i], m->osc.y[i] - centre(m, i));
        set_phase[i] = m->shaped[PHA][i].value;
    }
    cpg_rotate(set_phase, u, rotated);
    for (int i = 0; i < CPG_JOINTS; i++) {
        const cpg_complex ui = u[i];
        const cpg_complex coupling = cpg_coupling(&m->osc.graph, i, set_phase[i], rotated);
        if (m->rate_x[i] != 0.0) {
            m->zeta[i] = 1.0 - m->asymmetry[i] * copysign(1.0, m->rate_x[i]);
        }
        const double r2 = ui.re * ui.re + ui.im * ui.im;
        const cpg_complex field = cpg_complex_of(alpha * (1.0 - r2), m->omega[i] / m->zeta[i]);
        const cpg_complex derivative = cpg_add(cpg_mul(field, ui), coupling);
        double rate_x = derivative.re, rate_y = derivative.im;
        clamped(m, i, &rate_x, &rate_y);
        m->rate_x[i] = rate_x;
        m->rate_y[i] = rate_y;
        m->osc.x[i] += rate_x * dt;
        m->osc.y[i] += rate_y * dt;
    }
}

/* -- model.h ------------------------------------------------------------------------------------- */
size_t model_size(void) { return sizeof(struct model); }

static const unsigned int B_VR[CPG_JOINTS] = {VR_b_1, VR_b_2, VR_b_3, VR_b_4};
static const unsigned int HA_VR[CPG_JOINTS] = {VR_h_a_1, VR_h_a_2, VR_h_a_3, VR_h_a_4};
static const unsigned int RATE_VR[] = {VR_cf_gain, VR_amplitude_rate, VR_offset_rate, VR_phase_rate};

/* The inputs and real parameters of nacpg_slave.NACPG: 1 and *s when vr is one of them. */
static int real_slot(unsigned int vr, cpg_slot *s) {
    int k;
    if (cpg_shared_slot(vr, s)) {
        return 1;
    }
    if ((k = cpg_find(B_VR, CPG_JOINTS, vr)) >= 0) {
        s->index = V_B + k;
        s->input = CPG_OFFSET;
        s->ends = CPG_CLOSED;
    } else if ((k = cpg_find(HA_VR, CPG_JOINTS, vr)) >= 0) {
        s->index = V_HA + k;
        s->input = CPG_ASYMMETRY;
        s->ends = CPG_OPEN;
    } else if ((k = cpg_find(RATE_VR, 4, vr)) >= 0) {
        s->index = V_CF_GAIN + k;
        s->input = CPG_PARAMETER;
        s->ends = CPG_OPEN_BELOW;
    } else {
        return 0;
    }
    s->joint = k;
    return 1;
}

/* The index of `value` in a String parameter's two `choices`, or -1. */
static int choice(const char *const choices[2], const char *value) {
    for (int k = 0; k < 2; k++) {
        if (value != NULL && strcmp(value, choices[k]) == 0) {
            return k;
        }
    }
    return -1;
}

/* nacpg_slave.NACPG.__init__: every variable at its start value (the variable table's). */
void model_defaults(model *m) {
    cpg_starts(m->value, real_slot);
    m->scheme = choice(INTEGRATION_SCHEMES, MODEL_VARIABLES[VR_scheme].start_string);
    m->topology = choice(TOPOLOGIES, MODEL_VARIABLES[VR_topology].start_string);
    m->start_from_rest = MODEL_VARIABLES[VR_start_from_rest].start != 0.0;
    rebuild(m);
}

model_status model_set_real(model *m, unsigned int vr, double value, int running, char *why, size_t size) {
    cpg_slot s;
    switch (cpg_store(m->value, real_slot, vr, value, running, &s, why, size)) {
    case CPG_REFUSED: return MODEL_ERROR;
    case CPG_REBUILD: rebuild(m); break;
    case CPG_APPLY: /* the model setters, which accept what the range did */
        if (s.input == CPG_OMEGA) set_omega(m, value);
        else if (s.input == CPG_AMPLITUDE) set_amplitude(m, s.joint, value);
        else if (s.input == CPG_OFFSET) set_offset(m, s.joint, value);
        else if (s.input == CPG_ASYMMETRY) set_asymmetry(m, s.joint, value);
        else if (s.input == CPG_LAG) set_lags(m);
        break; /* CPG_PARAMETER is fixed: the wrapper refuses it while running */
    case CPG_UNCHANGED: break;
    }
    return MODEL_OK;
}

model_status model_set_boolean(model *m, unsigned int vr, int value, int running, char *why, size_t size) {
    (void)running; /* fixed: the wrapper refuses it while running */
    if (vr != VR_start_from_rest) {
        snprintf(why, size, "is not a Boolean parameter");
        return MODEL_ERROR;
    }
    m->start_from_rest = value != 0;
    rebuild(m);
    return MODEL_OK;
}

model_status model_set_string(model *m, unsigned int vr, const char *value, int running, char *why, size_t size) {
    (void)running; /* fixed: the wrapper refuses it while running */
    const char *const *choices = vr == VR_scheme ? INTEGRATION_SCHEMES : TOPOLOGIES;
    int *chosen = vr == VR_scheme ? &m->scheme : &m->topology;
    if (vr != VR_scheme && vr != VR_topology) {
        snprintf(why, size, "is not a String parameter");
        return MODEL_ERROR;
    }
    const int k = choice(choices, value);
    if (k < 0) {
        snprintf(why, size, "choose one of ('%s', '%s')", choices[0], choices[1]); /* the tuple's repr */
        return MODEL_ERROR;
    }
    *chosen = k;
    rebuild(m);
    return MODEL_OK;
}

double model_get_real(const model *m, unsigned int vr) {
    double value = 0.0;
    cpg_slot s;
    if (!cpg_output(&m->osc, vr, &value) && real_slot(vr, &s)) {
        value = m->value[s.index];
    }
    return value;
}

int model_get_boolean(const model *m, unsigned int vr) { return vr == VR_start_from_rest && m->start_from_rest; }

const char *model_get_string(const model *m, unsigned int vr) {
    if (vr == VR_scheme) {
        return INTEGRATION_SCHEMES[m->scheme];
    }
    return vr == VR_topology ? TOPOLOGIES[m->topology] : "";
}

static const char *const SHAPED_NAMES[SHAPED] = {"amplitude", "offset", "phase"};

/* Whether a transition is not one shaping.Transition leaves: each field finite, the duration and
 * elapsed time not negative (advance divides by the duration), moving a flag. 1 with `why`. */
static int transition_problem(const model *m, char *why, size_t size) {
    static const char *const FIELDS[] = {"value", "speed", "target", "start", "start_speed", "duration", "elapsed"};
    for (int kind = 0; kind < SHAPED; kind++) {
        for (int i = 0; i < CPG_JOINTS; i++) {
            const transition *t = &m->shaped[kind][i];
            const double fields[] = {t->value, t->speed, t->target, t->start, t->start_speed, t->duration, t->elapsed};
            for (int f = 0; f < (int)(sizeof fields / sizeof fields[0]); f++) {
                if (!isfinite(fields[f]) || (f >= 5 && fields[f] < 0.0)) { /* 5, 6: duration, elapsed */
                    snprintf(why, size, "the %s transition of joint %d has %s = %g, %s", SHAPED_NAMES[kind], i + 1,
                             FIELDS[f], fields[f], isfinite(fields[f]) ? "negative" : "not finite");
                    return 1;
                }
            }
            if (m->moving[kind][i] != 0 && m->moving[kind][i] != 1) {
                snprintf(why, size, "the %s transition of joint %d has moving = %d, not 0 or 1", SHAPED_NAMES[kind],
                         i + 1, m->moving[kind][i]);
                return 1;
            }
        }
    }
    return 0;
}

/* Whether the per-oscillator values are not those the setters leave: omega and the asymmetry as
 * stored, zeta = 1 -+ h (never 0: eq. (3) divides by it), a radius >= 0, the rest finite. 1 with
 * `why`. */
static int oscillator_problem(const model *m, char *why, size_t size) {
    if (cpg_not_finite("cf", m->cf, CPG_JOINTS, why, size) ||
        cpg_not_finite("in_weight", m->in_weight, CPG_JOINTS, why, size) ||
        cpg_not_finite("rate_x", m->rate_x, CPG_JOINTS, why, size) ||
        cpg_not_finite("rate_y", m->rate_y, CPG_JOINTS, why, size) ||
        cpg_not_finite("radius", m->radius, CPG_JOINTS, why, size) ||
        cpg_not_finite("psi", m->psi, CPG_JOINTS, why, size)) {
        return 1;
    }
    for (int i = 0; i < CPG_JOINTS; i++) {
        const double h = m->asymmetry[i];
        if (m->omega[i] != m->value[CPG_V_OMEGA]) {
            snprintf(why, size, "oscillator %d has omega = %g, not the input's %g", i + 1, m->omega[i],
                     m->value[CPG_V_OMEGA]);
        } else if (h != m->value[V_HA + i]) {
            snprintf(why, size, "oscillator %d has asymmetry %g, not h_a_%d = %g", i + 1, h, i + 1, m->value[V_HA + i]);
        } else if (m->zeta[i] != 1.0 - h && m->zeta[i] != 1.0 + h) {
            snprintf(why, size, "zeta_%d = %g is neither 1 - h_a_%d nor 1 + h_a_%d", i + 1, m->zeta[i], i + 1, i + 1);
        } else if (m->radius[i] < 0.0) {
            snprintf(why, size, "radius_%d = %g is negative", i + 1, m->radius[i]);
        } else {
            continue;
        }
        return 1;
    }
    return 0;
}

model_status model_check(const model *m, char *why, size_t size) {
    if (m->scheme != PRECISE && m->scheme != PAPER) {
        snprintf(why, size, "scheme = %d is not 0 ('precise') or 1 ('paper')", m->scheme);
    } else if (m->topology != CHAIN && m->topology != FULLY_CONNECTED) {
        snprintf(why, size, "topology = %d is not 0 ('chain') or 1 ('fully_connected')", m->topology);
    } else if (m->start_from_rest != 0 && m->start_from_rest != 1) {
        snprintf(why, size, "start_from_rest = %d is not a Boolean (0 or 1)", m->start_from_rest);
    } else if (cpg_check_values(m->value, real_slot, why, size) ||
               cpg_check_oscillators(&m->osc, m->topology == FULLY_CONNECTED, m->value[CPG_V_H], why, size)) {
        return MODEL_ERROR;
    } else if (m->decay != exp(-2.0 * m->value[CPG_V_ALPHA] * MODEL_BASE_STEP)) {
        snprintf(why, size, "decay = %.17g is not exp(-2 alpha dt) of alpha = %.17g", m->decay, m->value[CPG_V_ALPHA]);
    } else if (transition_problem(m, why, size) || oscillator_problem(m, why, size)) {
        return MODEL_ERROR;
    } else {
        return MODEL_OK;
    }
    return MODEL_ERROR;
}

/* CpgSlave.exit_initialization_mode */
model_status model_initialize(model *m, char *why, size_t size) {
    (void)why;
    (void)size;
    rebuild(m);
    return MODEL_OK;
}

/* CpgSlave.advance: CoupledOscillators.step, then theta */
model_status model_step(model *m, int count, char *why, size_t size) {
    (void)why;
    (void)size;
    for (int k = 0; k < count; k++) {
        if (m->scheme == PRECISE) {
            step_precise(m);
        } else {
            step_paper(m);
        }
    }
    cpg_clock(&m->osc, count);
    read_theta(m);
    return MODEL_OK;
}
