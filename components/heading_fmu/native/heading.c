/* HeadingController without Python: the model behind fmu_native/model.h, under the FMI 2.0 and
 * FMI 3.0 wrappers (fmu_core.c).
 *
 * It reproduces components/heading_fmu/heading_slave.py (the pythonfmu slave) over
 * heading/controller.py bit for bit: the same checks and messages, the same wrap (heading/angles.py)
 * and every expression in the same order. Each function names the Python one it mirrors.
 *
 * struct model is plain data: a byte copy of it is a complete, independent FMU state.
 */
#include <math.h>
#include <stdio.h>

#include "model.h"

#define PI 3.14159265358979323846 /* math.pi; C99's math.h need not define M_PI */
#define JOINTS 4                  /* controller.JOINTS */
#define MAX_WAYPOINTS 8           /* controller.MAX_WAYPOINTS */
#define MAX_WINDOW_TICKS 200      /* controller.MAX_WINDOW_TICKS */
#define TURN (-1.0)               /* controller.TURN */
#define SETTABLE (VR_wp_y_8 + 1)  /* the inputs and parameters come first, then the outputs */

const double MODEL_BASE_STEP = 0.01; /* controller.PERIOD */

static const unsigned int WEIGHTS[JOINTS] = {VR_w_1, VR_w_2, VR_w_3, VR_w_4};
static const unsigned int OFFSETS[JOINTS] = {VR_b_1, VR_b_2, VR_b_3, VR_b_4};

struct model {
    double value[SETTABLE]; /* heading_slave.HeadingController.inputs and .values, by value reference */
    double integral, error, heading_cmd, u, psi_mean; /* controller.HeadingLaw's state */
    int reached;
    double sample[MAX_WINDOW_TICKS]; /* HeadingLaw.samples: a ring, sample[first] the oldest */
    int first, samples;
};

/* angles.wrap */
static double wrap(double angle) {
    const double turns = angle / (2 * PI);
    const double nearest = copysign(floor(fabs(turns) + 0.5), turns);
    double wrapped = fabs(angle) <= PI ? angle : angle - nearest * (2 * PI);
    if (wrapped <= -PI) wrapped = wrapped + 2 * PI;
    return wrapped;
}

/* HeadingLaw.heading_to_course */
static double heading_to_course(model *m, double command, double x, double y) {
    const int count = (int)m->value[VR_waypoints];
    if (count == 0) return command;
    const double radius = m->value[VR_acceptance_radius], radius2 = radius * radius;
    while (m->reached < count) {
        const double dx = m->value[VR_wp_x_1 + 2 * m->reached] - x, dy = m->value[VR_wp_y_1 + 2 * m->reached] - y;
        if (dx * dx + dy * dy > radius2) return atan2(dy, dx);
        m->reached += 1;
    }
    return m->heading_cmd;
}

/* Gains.window_ticks */
static int window_ticks(const model *m) { return (int)floor(m->value[VR_window] / MODEL_BASE_STEP + 0.5); }

/* HeadingLaw.tick's average: append psi, drop the oldest beyond the window, add in order */
static double mean_heading(model *m, double psi) {
    const int window = window_ticks(m);
    if (m->samples < window) {
        m->sample[(m->first + m->samples) % window] = psi;
        m->samples += 1;
    } else {
        m->sample[m->first] = psi;
        m->first = (m->first + 1) % window;
    }
    double total = 0.0;
    for (int j = 0; j < m->samples; ++j) total += wrap(m->sample[(m->first + j) % window] - psi);
    return psi + total / m->samples;
}

/* HeadingLaw.tick */
static void tick(model *m) {
    const double k_p = m->value[VR_k_p], k_i = m->value[VR_k_i], b_max = m->value[VR_b_max];
    m->psi_mean = mean_heading(m, m->value[VR_psi]);
    m->heading_cmd = heading_to_course(m, m->value[VR_psi_cmd], m->value[VR_x], m->value[VR_y]);
    m->error = wrap(m->heading_cmd - m->psi_mean);
    const double v = k_p * m->error + m->integral;
    m->u = fmin(fmax(v, -b_max), b_max);
    const int winding = (v > b_max && m->error > 0.0) || (v < -b_max && m->error < 0.0);
    if (!winding) m->integral += k_i * m->error * MODEL_BASE_STEP;
}

/* heading_slave._problem's checks beyond the declared min and max (the wrapper's): NULL if valid. */
static const char *problem(unsigned int vr, double value) {
    if ((vr == VR_b_max || vr == VR_acceptance_radius) && !(value > 0.0)) return "must be > 0";
    if (vr == VR_waypoints && value != floor(value)) return "must be a whole number";
    return NULL;
}

/* -- model.h ------------------------------------------------------------------------------------- */
size_t model_size(void) { return sizeof(struct model); }

/* heading_slave.HeadingController.__init__: every input and parameter at its start value (the variable table's). */
void model_defaults(model *m) {
    for (unsigned int vr = 0; vr < SETTABLE; ++vr) m->value[vr] = MODEL_VARIABLES[vr].start;
}

/* The inputs' and parameters' setters. The wrapper has checked the reference, type, causality,
 * fixed-after-initialization, finiteness and the declared range. */
model_status model_set_real(model *m, unsigned int vr, double value, int running, char *why, size_t size) {
    (void)running;
    const char *reason = vr < SETTABLE ? problem(vr, value) : "cannot be set";
    if (reason) {
        snprintf(why, size, "%s", reason);
        return MODEL_ERROR;
    }
    m->value[vr] = value;
    return MODEL_OK;
}

double model_get_real(const model *m, unsigned int vr) {
    for (int k = 0; k < JOINTS; ++k) /* HeadingLaw.offsets */
        if (vr == OFFSETS[k]) return TURN * m->value[WEIGHTS[k]] * m->u;
    if (vr == VR_u) return m->u;
    if (vr == VR_error) return m->error;
    if (vr == VR_heading_cmd) return m->heading_cmd;
    if (vr == VR_integral) return m->integral;
    if (vr == VR_psi_mean) return m->psi_mean;
    if (vr == VR_reached) return m->reached;
    return vr < SETTABLE ? m->value[vr] : 0.0;
}

/* The parameters' open ends and whole count, a count of waypoints reached within it, and a law
 * output within the limit (the wrapper has found every variable finite and within its declared
 * range). */
model_status model_check(const model *m, char *why, size_t size) {
    for (unsigned int vr = 0; vr < SETTABLE; ++vr) {
        const char *reason = problem(vr, m->value[vr]);
        if (reason) {
            char value[40];
            format_real(m->value[vr], value, sizeof value);
            snprintf(why, size, "%s = %s %s", MODEL_VARIABLES[vr].name, value, reason);
            return MODEL_ERROR;
        }
    }
    if (m->reached < 0 || m->reached > (int)m->value[VR_waypoints]) {
        snprintf(why, size, "reached = %d is not within 0 .. waypoints = %d", m->reached, (int)m->value[VR_waypoints]);
        return MODEL_ERROR;
    }
    const int window = window_ticks(m);
    if (m->samples < 0 || m->samples > window || m->first < 0 || m->first >= window ||
        (m->samples < window && m->first != 0)) {
        snprintf(why, size, "the heading samples (first %d, %d of them) do not fit the window of %d ticks", m->first,
                 m->samples, window);
        return MODEL_ERROR;
    }
    for (int j = 0; j < m->samples; ++j) {
        if (!isfinite(m->sample[j])) {
            snprintf(why, size, "heading sample %d = %g is not finite", j, m->sample[j]);
            return MODEL_ERROR;
        }
    }
    if (!(fabs(m->u) <= m->value[VR_b_max])) {
        snprintf(why, size, "u = %g is beyond b_max = %g", m->u, m->value[VR_b_max]);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

/* heading_slave.HeadingController.initialize: a new HeadingLaw, at rest. */
model_status model_initialize(model *m, char *why, size_t size) {
    (void)why, (void)size;
    m->integral = m->error = m->heading_cmd = m->u = m->psi_mean = 0.0;
    m->reached = m->first = m->samples = 0;
    return MODEL_OK;
}

/* heading_slave.HeadingController.advance: `count` ticks with the inputs held. */
model_status model_step(model *m, int count, char *why, size_t size) {
    (void)why, (void)size;
    for (int k = 0; k < count; ++k) tick(m);
    return MODEL_OK;
}

/* heading_slave.HeadingController.advance_partial: a sampled-data controller runs the ticks inside the step. */
model_status model_step_partial(model *m, int ticks, double duration, char *why, size_t size) {
    (void)duration;
    return model_step(m, ticks, why, size);
}
