/* RoboticFish without Python: the model behind fmu_native/model.h, under the FMI 2.0 and FMI 3.0
 * wrappers (fmu_core.c).
 *
 * It reproduces components/fish_fmu/fish_slave.py (the pythonfmu slave) bit for bit: the same
 * parameters, validation rules and messages (fish/parameters.py), the same packed layout
 * (fish/bodies.py, every expression in the same order), the same command limits (fish/servo.py)
 * and the same kernel (fish/kernel.c, its own translation unit, called as fish/swimmer.py's
 * CompiledSwimmer calls it: 4 RK4 sub-steps of 2.5 ms per 10 ms base step, and fish_integrate
 * for a step that is not a whole multiple of it).
 *
 * struct model is plain data: a byte copy of it is a complete, independent FMU state.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "kernel.h"
#include "model.h"

#define PI 3.14159265358979323846 /* math.pi; C99's math.h need not define M_PI */
#define SUBSTEPS 4                /* fish_slave.SUBSTEPS */
#define HEAD_STRIP_POINTS 4       /* bodies.HEAD_STRIP_POINTS */
#define LINK_STRIP_POINTS 3       /* bodies.LINK_STRIP_POINTS */
#define STRIP_COUNT (HEAD_STRIP_POINTS + FISH_JOINTS * LINK_STRIP_POINTS)
#define BODY_FIELDS 7   /* bodies.BODY_FIELDS */
#define SCALAR_FIELDS 9 /* bodies.SCALAR_FIELDS */
#define STRIP_FIELDS 5  /* bodies.STRIP_FIELDS */
#define PACKED_SIZE (1 + FISH_BODIES * BODY_FIELDS + SCALAR_FIELDS + STRIP_COUNT * STRIP_FIELDS)

const double MODEL_BASE_STEP = 0.01;

/* -- parameters (fish.parameters.FishParameters) ---------------------------------------------- */

/* Indices into struct model's parameter array, in FishParameters' field order. */
enum {
    FLUID_DENSITY,
    HEAD_LENGTH,
    HEAD_WIDTH,
    HEAD_HEIGHT,
    HEAD_MASS,
    HEAD_JOINT_OFFSET,
    HEAD_SURGE_ADDED_MASS_RATIO,
    HEAD_SWAY_ADDED_MASS_COEFFICIENT,
    HEAD_YAW_ADDED_MASS_COEFFICIENT,
    LINK_LENGTH,
    LINK_HEIGHT = LINK_LENGTH + FISH_JOINTS,
    LINK_WIDTH = LINK_HEIGHT + FISH_JOINTS,
    FIN_SPAN = LINK_WIDTH + FISH_JOINTS,
    FIN_AREA,
    FIN_MASS,
    FIN_ADDED_MASS_COEFFICIENT,
    FIN_LIFT_SLOPE,
    FIN_DRAG_MINIMUM,
    FIN_DRAG_CROSSFLOW,
    DRAG_SURGE_COEFFICIENT,
    DRAG_NORMAL_COEFFICIENT,
    DRAG_FRICTION_COEFFICIENT,
    DRAG_LINEAR_DAMPING,
    SERVO_NATURAL_FREQUENCY,
    SERVO_RATE_LIMIT,
    SERVO_ANGLE_LIMIT,
    SERVO_SUMMED_ANGLE_LIMIT,
    INITIAL_X,
    INITIAL_Y,
    INITIAL_PSI,
    INITIAL_SURGE_SPEED,
    PARAMETER_COUNT
};

/* parameters._positive, _non_negative, _finite, _angle. */
typedef enum { POSITIVE, NON_NEGATIVE, FINITE, ANGLE } rule;

/* A parameter's start value is the variable table's (FishParameters' default, through the model
 * description); its rule is what the description cannot state. */
typedef struct {
    unsigned int vr;
    rule rule; /* parameters._RULES for this name */
} parameter_info;

static const parameter_info PARAMETERS[PARAMETER_COUNT] = {
    [FLUID_DENSITY] = {VR_fluid_density, POSITIVE},
    [HEAD_LENGTH] = {VR_head_length, POSITIVE},
    [HEAD_WIDTH] = {VR_head_width, POSITIVE},
    [HEAD_HEIGHT] = {VR_head_height, POSITIVE},
    [HEAD_MASS] = {VR_head_mass, POSITIVE},
    [HEAD_JOINT_OFFSET] = {VR_head_joint_offset, POSITIVE},
    [HEAD_SURGE_ADDED_MASS_RATIO] = {VR_head_surge_added_mass_ratio, NON_NEGATIVE},
    [HEAD_SWAY_ADDED_MASS_COEFFICIENT] = {VR_head_sway_added_mass_coefficient, NON_NEGATIVE},
    [HEAD_YAW_ADDED_MASS_COEFFICIENT] = {VR_head_yaw_added_mass_coefficient, NON_NEGATIVE},
    [LINK_LENGTH + 0] = {VR_link_1_length, POSITIVE},
    [LINK_LENGTH + 1] = {VR_link_2_length, POSITIVE},
    [LINK_LENGTH + 2] = {VR_link_3_length, POSITIVE},
    [LINK_LENGTH + 3] = {VR_link_4_length, POSITIVE},
    [LINK_HEIGHT + 0] = {VR_link_1_height, POSITIVE},
    [LINK_HEIGHT + 1] = {VR_link_2_height, POSITIVE},
    [LINK_HEIGHT + 2] = {VR_link_3_height, POSITIVE},
    [LINK_HEIGHT + 3] = {VR_link_4_height, POSITIVE},
    [LINK_WIDTH + 0] = {VR_link_1_width, POSITIVE},
    [LINK_WIDTH + 1] = {VR_link_2_width, POSITIVE},
    [LINK_WIDTH + 2] = {VR_link_3_width, POSITIVE},
    [LINK_WIDTH + 3] = {VR_link_4_width, POSITIVE},
    [FIN_SPAN] = {VR_fin_span, POSITIVE},
    [FIN_AREA] = {VR_fin_area, POSITIVE},
    [FIN_MASS] = {VR_fin_mass, POSITIVE},
    [FIN_ADDED_MASS_COEFFICIENT] = {VR_fin_added_mass_coefficient, NON_NEGATIVE},
    [FIN_LIFT_SLOPE] = {VR_fin_lift_slope, NON_NEGATIVE},
    [FIN_DRAG_MINIMUM] = {VR_fin_drag_minimum, NON_NEGATIVE},
    [FIN_DRAG_CROSSFLOW] = {VR_fin_drag_crossflow, NON_NEGATIVE},
    [DRAG_SURGE_COEFFICIENT] = {VR_drag_surge_coefficient, NON_NEGATIVE},
    [DRAG_NORMAL_COEFFICIENT] = {VR_drag_normal_coefficient, NON_NEGATIVE},
    [DRAG_FRICTION_COEFFICIENT] = {VR_drag_friction_coefficient, NON_NEGATIVE},
    [DRAG_LINEAR_DAMPING] = {VR_drag_linear_damping, NON_NEGATIVE},
    [SERVO_NATURAL_FREQUENCY] = {VR_servo_natural_frequency, POSITIVE},
    [SERVO_RATE_LIMIT] = {VR_servo_rate_limit, POSITIVE},
    [SERVO_ANGLE_LIMIT] = {VR_servo_angle_limit, ANGLE},
    [SERVO_SUMMED_ANGLE_LIMIT] = {VR_servo_summed_angle_limit, ANGLE},
    [INITIAL_X] = {VR_initial_x, FINITE},
    [INITIAL_Y] = {VR_initial_y, FINITE},
    [INITIAL_PSI] = {VR_initial_psi, FINITE},
    [INITIAL_SURGE_SPEED] = {VR_initial_surge_speed, FINITE},
};

static const unsigned int INPUTS[FISH_JOINTS] = {VR_theta_cmd_1, VR_theta_cmd_2, VR_theta_cmd_3, VR_theta_cmd_4};

/* fish_slave.OUTPUTS: each FMU output and its index in fish.model.OUTPUT_NAMES. */
static const struct {
    unsigned int vr;
    int index;
} OUTPUTS[] = {
    {VR_x, 0},       {VR_y, 1},        {VR_psi, 2},
    {VR_vx, 3},      {VR_vy, 4},       {VR_r, 5},
    {VR_u, 6},       {VR_v, 7},        {VR_theta_1, 8},
    {VR_theta_2, 9}, {VR_theta_3, 10}, {VR_theta_4, 11},
    {VR_tau_1, 12},  {VR_tau_2, 13},   {VR_tau_3, 14},
    {VR_tau_4, 15},  {VR_power, 16},   {VR_energy, 19} /* shaft_energy */,
};
#define OUTPUT_COUNT (sizeof OUTPUTS / sizeof OUTPUTS[0])

struct model {
    double parameter[PARAMETER_COUNT]; /* FishParameters, by the enum above */
    double packed[PACKED_SIZE];        /* build_layout(parameters).packed() */
    double state[FISH_STATE_SIZE];     /* the swimmer's state */
    double held[FISH_JOINTS];          /* the limited command held over a step (swimmer.command) */
    double command[FISH_JOINTS];       /* theta_cmd_1..4 as set (the slave's _commands) */
    double output[FISH_OUTPUT_SIZE];   /* swimmer.output: OUTPUT_NAMES at the last point */
    int clamping_logged;               /* the first clamping was logged */
};

size_t model_size(void) { return sizeof(struct model); }

/* -- messages ----------------------------------------------------------------------------------- */

/* repr() of a list of four floats, appended to `out`. */
static void append_list(char *out, size_t size, const double *values) {
    size_t used = strlen(out);
    for (int k = 0; k < FISH_JOINTS && used + 1 < size; ++k) {
        char number[40];
        format_real(values[k], number, sizeof number);
        snprintf(out + used, size - used, "%s%s%s", k == 0 ? "[" : ", ", number, k == FISH_JOINTS - 1 ? "]" : "");
        used = strlen(out);
    }
}

/* The slave's warning on the first clamping (RoboticFish._apply_commands). */
static void clamping_message(const double *command, const double *held, char *why, size_t size) {
    if (size == 0) return;
    snprintf(why, size, "theta_cmd = ");
    append_list(why, size, command);
    size_t used = strlen(why);
    snprintf(why + used, size - used, " rad exceeds the servo limits; clamped to ");
    append_list(why, size, held);
    used = strlen(why);
    snprintf(why + used, size - used, " (logged once)");
}

/* -- layout (fish.bodies) ---------------------------------------------------------------------- */

/* bodies.gauss_legendre: closed-form nodes (ascending) and weights. */
static void gauss_legendre(int points, double *nodes, double *weights) {
    if (points == 3) {
        double outer = sqrt(3.0 / 5.0);
        nodes[0] = -outer, nodes[1] = 0.0, nodes[2] = outer;
        weights[0] = 5.0 / 9.0, weights[1] = 8.0 / 9.0, weights[2] = 5.0 / 9.0;
    } else { /* 4 */
        double inner = sqrt(3.0 / 7.0 - 2.0 / 7.0 * sqrt(6.0 / 5.0));
        double outer = sqrt(3.0 / 7.0 + 2.0 / 7.0 * sqrt(6.0 / 5.0));
        double inner_weight = (18.0 + sqrt(30.0)) / 36.0;
        double outer_weight = (18.0 - sqrt(30.0)) / 36.0;
        nodes[0] = -outer, nodes[1] = -inner, nodes[2] = inner, nodes[3] = outer;
        weights[0] = outer_weight, weights[1] = inner_weight, weights[2] = inner_weight, weights[3] = outer_weight;
    }
}

/* bodies._ellipse_perimeter (Ramanujan). */
static double ellipse_perimeter(double width, double height) {
    double a = width / 2, b = height / 2;
    return PI * (3 * (a + b) - sqrt((3 * a + b) * (a + 3 * b)));
}

/* bodies._strip_rows: `points` rows of STRIP_FIELDS into `rows`; returns the row after them. */
static double *strip_rows(const double *q, int body, double start, double end, int points, double height, double width,
                          int ellipsoid, int skin_friction, double *rows) {
    double nodes[4], weights[4];
    gauss_legendre(points, nodes, weights);
    double half = (end - start) / 2;
    double rho = q[FLUID_DENSITY];
    double normal = 0.5 * rho * q[DRAG_NORMAL_COEFFICIENT] * height;
    double friction =
        !skin_friction ? 0.0 : 0.5 * rho * q[DRAG_FRICTION_COEFFICIENT] * ellipse_perimeter(width, height);
    for (int i = 0; i < points; ++i, rows += STRIP_FIELDS) {
        double node = nodes[i], weight = weights[i];
        double section = ellipsoid ? sqrt(1.0 - node * node) : 1.0;
        rows[0] = body;
        rows[1] = start + half * (node + 1);
        rows[2] = normal * section * half * weight;
        rows[3] = friction * section * half * weight;
        rows[4] = q[DRAG_LINEAR_DAMPING] * half * weight;
    }
    return rows;
}

/* bodies.build_layout(params).packed(): [strip count, bodies x BODY_FIELDS, SCALAR_FIELDS,
 * strips x STRIP_FIELDS], each value by the same expression in the same order as there. */
static void build_layout(const double *q, double *packed) {
    double rho = q[FLUID_DENSITY];
    double L = q[HEAD_LENGTH], W = q[HEAD_WIDTH], H = q[HEAD_HEIGHT];
    double m_head = q[HEAD_MASS];
    double chord = q[FIN_AREA] / q[FIN_SPAN], span = q[FIN_SPAN]; /* FishParameters.fin_chord */
    const double *link_l = q + LINK_LENGTH, *link_h = q + LINK_HEIGHT, *link_w = q + LINK_WIDTH;
    double link_mass[FISH_JOINTS], link_m22[FISH_JOINTS];
    for (int k = 0; k < FISH_JOINTS; ++k) {
        link_mass[k] = rho * PI / 4 * link_l[k] * link_w[k] * link_h[k];
        link_m22[k] = rho * PI * ((link_h[k] / 2) * (link_h[k] / 2)) * link_l[k];
    }
    double fin_m22 = q[FIN_ADDED_MASS_COEFFICIENT] * rho * PI * (chord * chord) / 4 * span;
    double head_section = rho * PI * (H * H) / 4;

    double joint_distance[FISH_BODIES], centroid_offset[FISH_BODIES], mass[FISH_BODIES], inertia[FISH_BODIES],
        m11[FISH_BODIES], m22[FISH_BODIES], m66[FISH_BODIES];
    joint_distance[0] = q[HEAD_JOINT_OFFSET];
    centroid_offset[0] = 0.0;
    mass[0] = m_head;
    inertia[0] = m_head * (L * L + W * W) / 20;
    m11[0] = q[HEAD_SURGE_ADDED_MASS_RATIO] * m_head;
    m22[0] = q[HEAD_SWAY_ADDED_MASS_COEFFICIENT] * head_section * 2 * L / 3;
    m66[0] = q[HEAD_YAW_ADDED_MASS_COEFFICIENT] * head_section * (L * L * L) / 30;
    for (int k = 0; k < FISH_JOINTS; ++k) {
        joint_distance[k + 1] = link_l[k];
        centroid_offset[k + 1] = link_l[k] / 2;
        mass[k + 1] = link_mass[k];
        inertia[k + 1] = link_mass[k] * (link_l[k] * link_l[k] / 12 + link_w[k] * link_w[k] / 16);
        m11[k + 1] = 0.0;
        m22[k + 1] = link_m22[k];
        m66[k + 1] = link_m22[k] * (link_l[k] * link_l[k]) / 12;
    }
    joint_distance[5] = chord;
    centroid_offset[5] = chord / 2;
    mass[5] = q[FIN_MASS];
    inertia[5] = q[FIN_MASS] * (chord * chord) / 12;
    m11[5] = 0.0;
    m22[5] = fin_m22;
    m66[5] = fin_m22 * (chord * chord) / 32;

    double *p = packed;
    *p++ = STRIP_COUNT;
    for (int b = 0; b < FISH_BODIES; ++b) { /* BODY_FIELDS order */
        *p++ = joint_distance[b], *p++ = centroid_offset[b], *p++ = mass[b], *p++ = inertia[b];
        *p++ = m11[b], *p++ = m22[b], *p++ = m66[b];
    }
    *p++ = 0.5 * rho * q[DRAG_SURGE_COEFFICIENT] * PI / 4 * W * H; /* SCALAR_FIELDS order */
    *p++ = 0.5 * rho * q[FIN_AREA];
    *p++ = q[FIN_LIFT_SLOPE];
    *p++ = q[FIN_DRAG_MINIMUM];
    *p++ = q[FIN_DRAG_CROSSFLOW];
    *p++ = chord / 4;
    *p++ = 3 * chord / 4;
    *p++ = q[SERVO_NATURAL_FREQUENCY];
    *p++ = q[SERVO_RATE_LIMIT];
    p = strip_rows(q, 0, q[HEAD_JOINT_OFFSET] - L, q[HEAD_JOINT_OFFSET], HEAD_STRIP_POINTS, H, W, 1, 0, p);
    for (int k = 0; k < FISH_JOINTS; ++k)
        p = strip_rows(q, k + 1, 0.0, link_l[k], LINK_STRIP_POINTS, link_h[k], link_w[k], 0, 1, p);
}

/* bodies.initial_state: straight fish at the initial pose, moving forward. */
static void initial_state(const double *q, double *state) {
    for (int i = 0; i < FISH_STATE_SIZE; ++i) state[i] = 0.0;
    double psi = q[INITIAL_PSI];
    state[0] = q[INITIAL_X], state[1] = q[INITIAL_Y], state[2] = psi;
    state[3] = q[INITIAL_SURGE_SPEED] * cos(psi), state[4] = q[INITIAL_SURGE_SPEED] * sin(psi);
}

/* -- servo limits (fish.servo) ----------------------------------------------------------------- */

/* servo._total: the plain sum 0 + a + b + c + d, left to right. */
static double sum4(const double *values) {
    double total = 0.0;
    for (int k = 0; k < FISH_JOINTS; ++k) total += values[k];
    return total;
}

/* servo.limit_command: clamp each angle to +-angle_limit, then scale all four so that
 * |sum| <= summed_angle_limit. Writes `limited`; returns 1 if it differs from `command`. */
static int limit_command(const double *command, double angle_limit, double summed_angle_limit, double *limited) {
    int inside = fabs(sum4(command)) <= summed_angle_limit;
    for (int k = 0; k < FISH_JOINTS; ++k) {
        inside &= -angle_limit <= command[k] && command[k] <= angle_limit;
        limited[k] = command[k];
    }
    if (inside) return 0;
    for (int k = 0; k < FISH_JOINTS; ++k) { /* min(max(angle, -angle_limit), angle_limit) */
        double angle = command[k];
        if (-angle_limit > angle) angle = -angle_limit;
        if (angle_limit < angle) angle = angle_limit;
        limited[k] = angle;
    }
    double total = fabs(sum4(limited));
    if (total > summed_angle_limit) {
        double scale = summed_angle_limit / total;
        for (int k = 0; k < FISH_JOINTS; ++k) limited[k] = limited[k] * scale;
    }
    int changed = 0;
    for (int k = 0; k < FISH_JOINTS; ++k) changed |= limited[k] != command[k];
    return changed;
}

/* -- the swimmer (fish.swimmer.CompiledSwimmer) ------------------------------------------------- */

static const char KERNEL_FAILED[] = "the fish kernel failed (too many strip points or a singular mass matrix)";

/* Swimmer.set_parameters + CompiledSwimmer.reset: layout and initial state of the parameters,
 * zero held command, outputs refreshed. Returns the kernel's status (0: fine). */
static int restart(model *m) {
    build_layout(m->parameter, m->packed);
    initial_state(m->parameter, m->state);
    for (int k = 0; k < FISH_JOINTS; ++k) m->held[k] = 0.0;
    return fish_outputs(m->packed, m->state, m->held, m->output);
}

/* RoboticFish.__init__: parameters and commands at their start values (the variable table's),
 * outputs at the initial state. */
void model_defaults(model *m) {
    for (int i = 0; i < PARAMETER_COUNT; ++i) m->parameter[i] = MODEL_VARIABLES[PARAMETERS[i].vr].start;
    for (int k = 0; k < FISH_JOINTS; ++k) m->command[k] = MODEL_VARIABLES[INPUTS[k]].start;
    m->clamping_logged = 0;
    (void)restart(m); /* the defaults are a valid fish */
}

/* Position of a value reference in PARAMETERS or INPUTS, or -1. */
static int parameter_index(unsigned int vr) {
    for (int i = 0; i < PARAMETER_COUNT; ++i)
        if (PARAMETERS[i].vr == vr) return i;
    return -1;
}

static int input_index(unsigned int vr) {
    for (int k = 0; k < FISH_JOINTS; ++k)
        if (INPUTS[k] == vr) return k;
    return -1;
}

/* FishParameters.__post_init__'s rule for one value (parameters._RULES): NULL if it is valid. */
static const char *rule_violation(rule which, double value) {
    switch (which) {
    case POSITIVE: return isfinite(value) && value > 0.0 ? NULL : "must be a finite number > 0";
    case NON_NEGATIVE: return isfinite(value) && value >= 0.0 ? NULL : "must be a finite number >= 0";
    case FINITE: return isfinite(value) ? NULL : "must be finite";
    case ANGLE: return isfinite(value) && 0.0 < value && value <= PI ? NULL : "must lie in (0, pi]";
    }
    return NULL;
}

/* FishParameters.__post_init__'s checks between parameters, with q[changed] the new value, as
 * RoboticFish._set_parameter reports them: the reason alone when the check names the changed
 * parameter, else "<name> = <value> <reason>". Returns 0 if they pass. */
static int cross_check(const double *q, int changed, char *why, size_t size) {
    char value[40], length[40], named[80] = "";
    if (!(q[HEAD_JOINT_OFFSET] < q[HEAD_LENGTH])) {
        format_real(q[HEAD_JOINT_OFFSET], value, sizeof value);
        format_real(q[HEAD_LENGTH], length, sizeof length);
        if (changed != HEAD_JOINT_OFFSET) snprintf(named, sizeof named, "head.joint_offset = %s ", value);
        snprintf(why, size, "%smust be shorter than head.length = %s", named, length);
        return 1;
    }
    if (!(q[SERVO_SUMMED_ANGLE_LIMIT] <= 4 * q[SERVO_ANGLE_LIMIT])) {
        format_real(q[SERVO_SUMMED_ANGLE_LIMIT], value, sizeof value);
        if (changed != SERVO_SUMMED_ANGLE_LIMIT) snprintf(named, sizeof named, "servo.summed_angle_limit = %s ", value);
        snprintf(why, size, "%sexceeds four times servo.angle_limit", named);
        return 1;
    }
    return 0;
}

/* RoboticFish._set_parameter (through CheckedSlave's setter): validate with every other value in
 * place, then restart the swimmer from the new parameters' initial state. */
static model_status set_parameter(model *m, int index, double value, int running, char *why, size_t size) {
    if (value == m->parameter[index]) return MODEL_OK; /* CheckedSlave: an unchanged value is ignored */
    if (running) {
        snprintf(why, size, "a fixed parameter cannot change after initialisation");
        return MODEL_ERROR;
    }
    const char *reason = rule_violation(PARAMETERS[index].rule, value);
    if (reason) {
        snprintf(why, size, "%s", reason);
        return MODEL_ERROR;
    }
    model next = *m; /* built aside, so that a refusal changes nothing */
    next.parameter[index] = value;
    if (cross_check(next.parameter, index, why, size)) return MODEL_ERROR;
    if (restart(&next) != 0) {
        snprintf(why, size, "%s", KERNEL_FAILED);
        return MODEL_ERROR;
    }
    *m = next;
    return MODEL_OK;
}

/* The setters that RoboticFish registers. The wrapper has checked the reference, type, causality,
 * fixed-after-initialisation and finiteness, and skips a value equal to the current one. */
model_status model_set_real(model *m, unsigned int vr, double value, int running, char *why, size_t size) {
    int k = input_index(vr);
    if (k >= 0) { /* a command is held from the next step on (RoboticFish._apply_commands) */
        m->command[k] = value;
        return MODEL_OK;
    }
    int index = parameter_index(vr);
    if (index >= 0) return set_parameter(m, index, value, running, why, size);
    snprintf(why, size, "cannot be set");
    return MODEL_ERROR;
}

/* The getters that RoboticFish registers: commands, swimmer outputs, get_scalar(params). */
double model_get_real(const model *m, unsigned int vr) {
    int k = input_index(vr);
    if (k >= 0) return m->command[k];
    for (size_t i = 0; i < OUTPUT_COUNT; ++i)
        if (OUTPUTS[i].vr == vr) return m->output[OUTPUTS[i].index];
    int index = parameter_index(vr);
    return index >= 0 ? m->parameter[index] : 0.0;
}

/* 0 if values[0..count-1] are all finite, else 1 with "name[k] = value is not finite" in `why`. */
static int not_finite(const char *name, const double *values, int count, char *why, size_t size) {
    for (int k = 0; k < count; ++k) {
        if (isfinite(values[k])) continue;
        snprintf(why, size, "%s[%d] = %g is not finite", name, k, values[k]);
        return 1;
    }
    return 0;
}

/* The parameters' rules (rule_violation, cross_check) as the setters apply them, the layout that
 * of the parameters (the kernel indexes arrays by it), a finite swimmer, a held command within
 * the servo's angle limit, a 0/1 flag. */
model_status model_check(const model *m, char *why, size_t size) {
    double packed[PACKED_SIZE];
    for (int i = 0; i < PARAMETER_COUNT; ++i) {
        const char *reason = rule_violation(PARAMETERS[i].rule, m->parameter[i]);
        if (reason) {
            char value[40];
            format_real(m->parameter[i], value, sizeof value);
            snprintf(why, size, "%s = %s %s", MODEL_VARIABLES[PARAMETERS[i].vr].name, value, reason);
            return MODEL_ERROR;
        }
    }
    if (cross_check(m->parameter, -1, why, size)) return MODEL_ERROR;
    build_layout(m->parameter, packed);
    for (int k = 0; k < PACKED_SIZE; ++k) {
        if (memcmp(&packed[k], &m->packed[k], sizeof packed[k]) != 0) { /* bit for bit: the kernel indexes by some */
            snprintf(why, size, "the body layout has packed[%d] = %g where the parameters give %g", k, m->packed[k],
                     packed[k]);
            return MODEL_ERROR;
        }
    }
    if (not_finite("state", m->state, FISH_STATE_SIZE, why, size) ||
        not_finite("output", m->output, FISH_OUTPUT_SIZE, why, size))
        return MODEL_ERROR;
    for (int k = 0; k < FISH_JOINTS; ++k) {
        if (!(fabs(m->held[k]) <= m->parameter[SERVO_ANGLE_LIMIT])) {
            snprintf(why, size, "the held command of joint %d = %g is beyond servo.angle_limit", k + 1, m->held[k]);
            return MODEL_ERROR;
        }
    }
    if (m->clamping_logged != 0 && m->clamping_logged != 1) {
        snprintf(why, size, "clamping_logged = %d is not a Boolean (0 or 1)", m->clamping_logged);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

/* RoboticFish._apply_commands' end: keep the held command and the new outputs; the first clamping
 * is a warning (logged once). */
static model_status hold(model *m, const double *held, const double *output, int clamped, char *why, size_t size) {
    memcpy(m->held, held, sizeof m->held);
    memcpy(m->output, output, sizeof m->output);
    if (clamped && !m->clamping_logged) {
        m->clamping_logged = 1;
        clamping_message(m->command, m->held, why, size);
        return MODEL_WARNING;
    }
    return MODEL_OK;
}

/* RoboticFish.exit_initialization_mode: hold the limited commands, refresh the outputs; the
 * first clamping is a warning. */
model_status model_initialize(model *m, char *why, size_t size) {
    double held[FISH_JOINTS], output[FISH_OUTPUT_SIZE];
    int clamped =
        limit_command(m->command, m->parameter[SERVO_ANGLE_LIMIT], m->parameter[SERVO_SUMMED_ANGLE_LIMIT], held);
    if (fish_outputs(m->packed, m->state, held, output) != 0) {
        snprintf(why, size, "%s", KERNEL_FAILED);
        return MODEL_ERROR;
    }
    return hold(m, held, output, clamped, why, size);
}

/* Hold the limited commands, run `integrate` on a copy of the state, and keep it unless the
 * kernel fails (then the step is refused and nothing changes; the Python swimmer puts its state
 * back the same way). */
static model_status advance_held(model *m, double duration, int count, char *why, size_t size) {
    double held[FISH_JOINTS], state[FISH_STATE_SIZE], output[FISH_OUTPUT_SIZE];
    int clamped =
        limit_command(m->command, m->parameter[SERVO_ANGLE_LIMIT], m->parameter[SERVO_SUMMED_ANGLE_LIMIT], held);
    const double h = MODEL_BASE_STEP / SUBSTEPS;
    memcpy(state, m->state, sizeof state);
    if ((count > 0 ? fish_advance(m->packed, state, held, h, count, SUBSTEPS, output)
                   : fish_integrate(m->packed, state, held, duration, h, output)) != 0) {
        snprintf(why, size, "%s; the step is refused", KERNEL_FAILED);
        return MODEL_DISCARD;
    }
    memcpy(m->state, state, sizeof state);
    return hold(m, held, output, clamped, why, size);
}

/* RoboticFish.advance: CompiledSwimmer.advance(count), i.e. one fish_advance of count x 4 RK4
 * sub-steps of 2.5 ms. */
model_status model_step(model *m, int count, char *why, size_t size) { return advance_held(m, 0.0, count, why, size); }

/* RoboticFish.advance_partial: CompiledSwimmer.integrate(duration), i.e. fish_integrate; the
 * fish is continuous, so the ticks inside the step do not matter. */
model_status model_step_partial(model *m, int ticks, double duration, char *why, size_t size) {
    (void)ticks;
    return advance_held(m, duration, 0, why, size);
}
