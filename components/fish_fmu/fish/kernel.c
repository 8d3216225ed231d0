/* Compiled dynamics of the robotic fish: the same equations as fish/model.py, for the hot loop.
 *
 * fish/model.py is the reference; tests check this file against it to about 1e-12. One call of
 * fish_advance runs every RK4 sub-step of a communication step, so the FMU crosses from Python
 * into C once per step. The parameter array is the one fish.bodies.Layout.packed() writes:
 *   [strip count, 6 bodies x BODY_FIELDS, SCALAR_FIELDS, strips x STRIP_FIELDS].
 * State: x, y, psi, x_dot, y_dot, r, theta_1..4, theta_dot_1..4, shaft energy, dissipated energy.
 * Outputs (fish.model.OUTPUT_NAMES): x, y, psi, vx, vy, r, u, v, theta_1..4, tau_1..4, power,
 *   dissipation, kinetic_energy, shaft_energy, dissipated_energy.
 */
#include <math.h>
#include <stddef.h>

#include "kernel.h"

/* No fused multiply-add, whatever the compiler's default (GCC on aarch64 fuses by default, and
 * ignores the standard pragma, hence its own): every platform computes the same IEEE operations. */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

#define BODIES FISH_BODIES
#define JOINTS FISH_JOINTS
#define STATE_SIZE FISH_STATE_SIZE
#define EXTRA_SIZE FISH_EXTRA_SIZE
#define MAX_POINTS FISH_MAX_POINTS

enum { JOINT_DISTANCE, CENTROID_OFFSET, MASS, INERTIA, M11, M22, M66, BODY_STRIDE };
enum {
    SURGE_DRAG,
    FIN_PRESSURE,
    FIN_LIFT_SLOPE,
    FIN_DRAG_MINIMUM,
    FIN_DRAG_CROSSFLOW,
    FIN_FORCE_OFFSET,
    FIN_FLOW_OFFSET,
    SERVO_NATURAL_FREQUENCY,
    SERVO_RATE_LIMIT,
    SCALARS
};
enum { STRIP_BODY, STRIP_OFFSET, STRIP_NORMAL, STRIP_FRICTION, STRIP_DAMPING, STRIP_STRIDE };

#define BODY(p, b, field) ((p)[1 + BODY_STRIDE * (b) + (field)])
#define SCALAR(p, field) ((p)[1 + BODY_STRIDE * BODIES + (field)])
#define STRIP(p, i, field) ((p)[1 + BODY_STRIDE * BODIES + SCALARS + STRIP_STRIDE * (i) + (field)])

typedef struct {
    double x, y;
} vec;

static vec add(vec a, vec b) { return (vec){a.x + b.x, a.y + b.y}; }
static vec scale(double k, vec a) { return (vec){k * a.x, k * a.y}; }
static vec perp(vec a) { return (vec){-a.y, a.x}; }
static double dot(vec a, vec b) { return a.x * b.x + a.y * b.y; }
static double cross(vec a, vec b) { return a.x * b.y - a.y * b.x; }

typedef struct {
    vec centroid, velocity, bias, gamma;
    double mxx, mxy, myy; /* rigid plus added mass matrix in the world frame */
    double munk, rotary, omega, alpha_bias;
} body_state;

typedef struct {
    vec at, velocity, force;
} point_force;

/* d(acceleration of a point at arm r from the head)/d(q_ddot) applied to q_ddot. */
static vec jacobian_times(vec arm, const double *qdd) {
    return (vec){qdd[0] - arm.y * qdd[2], qdd[1] + arm.x * qdd[2]};
}

static vec matrix_times(const body_state *b, vec a) {
    return (vec){b->mxx * a.x + b->mxy * a.y, b->mxy * a.x + b->myy * a.y};
}

static void servo_acceleration(const double *p, const double *s, const double *cmd, double *thdd) {
    double wn = SCALAR(p, SERVO_NATURAL_FREQUENCY), rate = SCALAR(p, SERVO_RATE_LIMIT);
    for (int k = 0; k < JOINTS; ++k) {
        double target = 0.5 * wn * (cmd[k] - s[6 + k]);
        target = target > rate ? rate : (target < -rate ? -rate : target);
        thdd[k] = 2.0 * wn * (target - s[6 + JOINTS + k]);
    }
}

static vec fin_force(const double *p, vec flow, vec e, vec n) {
    double speed = sqrt(dot(flow, flow));
    if (speed < 1e-12) return (vec){0.0, 0.0};
    double along = -dot(flow, e), across = dot(flow, n);
    /* C_L |U|^2 = 2 C_Lmax across along; lift is along -perp(U_hat). */
    double lift = SCALAR(p, FIN_LIFT_SLOPE) * 2.0 * across * along / speed;
    double drag = SCALAR(p, FIN_DRAG_MINIMUM) * speed + SCALAR(p, FIN_DRAG_CROSSFLOW) * across * across / speed;
    vec force = add(scale(lift, (vec){flow.y, -flow.x}), scale(drag, flow));
    return scale(SCALAR(p, FIN_PRESSURE), force);
}

/* The frame of the walk from the head to the fin, at the front of one body: the joint there (for
 * the head, its centre of mass), that joint's velocity and acceleration bias (its acceleration
 * without the head's q_ddot terms), and the body's heading phi, direction e, turn rate omega and
 * angular acceleration alpha (the head's plus the joints' up to this body). */
typedef struct {
    vec origin, velocity, bias, e;
    double phi, omega, alpha;
} joint_frame;

/* What the walk leaves: each body's state and front joint, and the point forces (the strips',
 * the head's surge drag, the fin's) listed body by body. */
typedef struct {
    body_state bodies[BODIES];
    vec origins[BODIES];
    point_force points[MAX_POINTS];
    int count, first_point[BODIES]; /* body b's points start at first_point[b] */
} body_chain;

/* The frame turned to body b: joint b's angle, speed and servo acceleration added. */
static void enter_body(joint_frame *at, const double *s, const double *thdd, int b) {
    if (b >= 1 && b <= JOINTS) {
        at->phi += s[5 + b];
        at->omega += s[5 + JOINTS + b];
        at->alpha += thdd[b - 1];
    }
    if (b <= JOINTS) at->e = (vec){cos(at->phi), sin(at->phi)}; /* the fin turns with link 4: same direction */
}

/* Body b's centroid, its velocity and acceleration bias, its rigid plus added mass matrix in the
 * world frame and its added-mass (Munk) terms, from the frame at its front. */
static void body_motion(const double *p, int b, const joint_frame *at, body_state *body) {
    const vec e = at->e, n = perp(e);
    const double omega = at->omega, alpha = at->alpha;
    vec arm = scale(-BODY(p, b, CENTROID_OFFSET), e);
    body->centroid = add(at->origin, arm);
    body->velocity = add(at->velocity, scale(omega, perp(arm)));
    body->bias = add(at->bias, add(scale(alpha, perp(arm)), scale(-omega * omega, arm)));
    double u = dot(body->velocity, e), v = dot(body->velocity, n);
    double m = BODY(p, b, MASS), m11 = BODY(p, b, M11), m22 = BODY(p, b, M22);
    body->mxx = m + m11 * e.x * e.x + m22 * n.x * n.x;
    body->mxy = m11 * e.x * e.y + m22 * n.x * n.y;
    body->myy = m + m11 * e.y * e.y + m22 * n.y * n.y;
    body->gamma = scale((m22 - m11) * omega, add(scale(v, e), scale(u, n)));
    body->munk = (m22 - m11) * u * v;
    body->rotary = BODY(p, b, INERTIA) + BODY(p, b, M66);
    body->omega = omega;
    body->alpha_bias = alpha;
}

/* The resistive forces of body b's strips, from `strip` on (build_layout lists the strips body by
 * body), appended to the chain's points; returns the first strip of the next body. */
static int strip_forces(const double *p, int b, int strip, const joint_frame *at, body_chain *chain) {
    const vec e = at->e, n = perp(e);
    for (; strip < (int)p[0] && (int)STRIP(p, strip, STRIP_BODY) == b; ++strip) {
        vec r = scale(-STRIP(p, strip, STRIP_OFFSET), e);
        vec vp = add(at->velocity, scale(at->omega, perp(r)));
        double vn = dot(vp, n), vt = dot(vp, e);
        vec force = add(scale(-STRIP(p, strip, STRIP_NORMAL) * fabs(vn) * vn, n),
                        scale(-STRIP(p, strip, STRIP_FRICTION) * fabs(vt) * vt, e));
        force = add(force, scale(-STRIP(p, strip, STRIP_DAMPING), vp));
        chain->points[chain->count++] = (point_force){add(at->origin, r), vp, force};
    }
    return strip;
}

/* The head's surge drag, at its centroid. */
static point_force surge_drag(const double *p, const body_state *head, vec e) {
    double u = dot(head->velocity, e);
    return (point_force){head->centroid, head->velocity, scale(-SCALAR(p, SURGE_DRAG) * fabs(u) * u, e)};
}

/* The fin's lift and drag, at its force offset behind its joint, from the flow at its flow offset. */
static point_force fin_point(const double *p, const joint_frame *at) {
    vec flow_arm = scale(-SCALAR(p, FIN_FLOW_OFFSET), at->e);
    vec flow = scale(-1.0, add(at->velocity, scale(at->omega, perp(flow_arm))));
    vec force_arm = scale(-SCALAR(p, FIN_FORCE_OFFSET), at->e);
    vec vp = add(at->velocity, scale(at->omega, perp(force_arm)));
    return (point_force){add(at->origin, force_arm), vp, fin_force(p, flow, at->e, perp(at->e))};
}

/* The frame moved back along body b to the joint behind it. */
static void to_next_joint(const double *p, int b, joint_frame *at) {
    vec step = scale(-BODY(p, b, JOINT_DISTANCE), at->e);
    at->bias = add(at->bias, add(scale(at->alpha, perp(step)), scale(-at->omega * at->omega, step)));
    at->velocity = add(at->velocity, scale(at->omega, perp(step)));
    at->origin = add(at->origin, step);
}

/* The walk from the head to the fin, every body and point force of state s with the servos'
 * joint accelerations thdd; -1 if the strips are not listed body by body. */
static int walk_bodies(const double *p, const double *s, const double *thdd, body_chain *chain) {
    joint_frame at = {{s[0], s[1]}, {s[3], s[4]}, {0.0, 0.0}, {0.0, 0.0}, s[2], s[5], 0.0};
    int strip = 0;
    chain->count = 0;
    for (int b = 0; b < BODIES; ++b) {
        enter_body(&at, s, thdd, b);
        chain->origins[b] = at.origin;
        body_motion(p, b, &at, &chain->bodies[b]);
        chain->first_point[b] = chain->count;
        strip = strip_forces(p, b, strip, &at, chain);
        if (b == 0) chain->points[chain->count++] = surge_drag(p, &chain->bodies[0], at.e);
        if (b == BODIES - 1) chain->points[chain->count++] = fin_point(p, &at);
        to_next_joint(p, b, &at);
    }
    return strip == (int)p[0] ? 0 : -1;
}

/* The symmetric 3x3 mass matrix A of the head's equation of motion A q_ddot = f. */
typedef struct {
    double a00, a01, a02, a11, a12, a22;
} symmetric3;

/* A and f from every body and point force of the chain, about the head's centre of mass. */
static void head_equation(const body_chain *chain, vec head, symmetric3 *a, double f[3]) {
    *a = (symmetric3){0, 0, 0, 0, 0, 0};
    f[0] = f[1] = f[2] = 0;
    for (int b = 0; b < BODIES; ++b) {
        const body_state *body = &chain->bodies[b];
        vec r = add(body->centroid, scale(-1.0, head));
        vec mj2 = matrix_times(body, perp(r)); /* M times the psi column of J */
        a->a00 += body->mxx;
        a->a01 += body->mxy;
        a->a11 += body->myy;
        a->a02 += mj2.x;
        a->a12 += mj2.y;
        a->a22 += dot(perp(r), mj2) + body->rotary;
        vec load = add(body->gamma, scale(-1.0, matrix_times(body, body->bias)));
        f[0] += load.x;
        f[1] += load.y;
        f[2] += dot(perp(r), load) - body->rotary * body->alpha_bias - body->munk;
    }
    for (int i = 0; i < chain->count; ++i) {
        const point_force *point = &chain->points[i];
        f[0] += point->force.x;
        f[1] += point->force.y;
        f[2] += cross(add(point->at, scale(-1.0, head)), point->force);
    }
}

/* q_ddot = A^-1 f by Cramer's rule; -1 if A is singular. */
static int solve_head(const symmetric3 *a, const double f[3], double qdd[3]) {
    double c00 = a->a11 * a->a22 - a->a12 * a->a12, c01 = a->a02 * a->a12 - a->a01 * a->a22,
           c02 = a->a01 * a->a12 - a->a02 * a->a11;
    double c11 = a->a00 * a->a22 - a->a02 * a->a02, c12 = a->a01 * a->a02 - a->a00 * a->a12,
           c22 = a->a00 * a->a11 - a->a01 * a->a01;
    double det = a->a00 * c00 + a->a01 * c01 + a->a02 * c02;
    if (!(fabs(det) > 0.0)) return -1;
    qdd[0] = (c00 * f[0] + c01 * f[1] + c02 * f[2]) / det;
    qdd[1] = (c01 * f[0] + c11 * f[1] + c12 * f[2]) / det;
    qdd[2] = (c02 * f[0] + c12 * f[1] + c22 * f[2]) / det;
    return 0;
}

/* The torque of each joint k on the bodies behind it (their inertial forces and moments less the
 * point forces on them), and the shaft power sum tau_k theta_dot_k. */
static double joint_torques(const body_chain *chain, vec head, const double qdd[3], const double *s,
                            double torques[JOINTS]) {
    vec inertial[BODIES]; /* each tail body's inertial force and yaw moment, once for every joint */
    double spin[BODIES], power = 0.0;
    for (int b = 1; b < BODIES; ++b) {
        const body_state *body = &chain->bodies[b];
        vec arm = add(body->centroid, scale(-1.0, head));
        vec acceleration = add(body->bias, jacobian_times(arm, qdd));
        inertial[b] = add(matrix_times(body, acceleration), scale(-1.0, body->gamma));
        spin[b] = body->rotary * (qdd[2] + body->alpha_bias);
    }
    for (int k = 1; k <= JOINTS; ++k) {
        const vec origin = chain->origins[k];
        double tau = 0.0;
        for (int b = k; b < BODIES; ++b)
            tau += cross(add(chain->bodies[b].centroid, scale(-1.0, origin)), inertial[b]) + spin[b] +
                   chain->bodies[b].munk;
        for (int i = chain->first_point[k]; i < chain->count; ++i) /* the points of bodies k and behind */
            tau -= cross(add(chain->points[i].at, scale(-1.0, origin)), chain->points[i].force);
        torques[k - 1] = tau;
        power += tau * s[5 + JOINTS + k];
    }
    return power;
}

/* The power the fluid takes from the fish: minus the point forces' power. */
static double dissipation(const body_chain *chain) {
    double dissipated = 0.0;
    for (int i = 0; i < chain->count; ++i) dissipated -= dot(chain->points[i].force, chain->points[i].velocity);
    return dissipated;
}

/* The kinetic energy (rigid plus added mass) and the momentum (x, y, and about the origin). */
static double kinetic_energy(const body_chain *chain, double momentum[3]) {
    double kinetic = 0.0;
    momentum[0] = momentum[1] = momentum[2] = 0;
    for (int b = 0; b < BODIES; ++b) {
        const body_state *body = &chain->bodies[b];
        vec impulse = matrix_times(body, body->velocity);
        kinetic += 0.5 * dot(body->velocity, impulse) + 0.5 * body->rotary * body->omega * body->omega;
        momentum[0] += impulse.x;
        momentum[1] += impulse.y;
        momentum[2] += cross(body->centroid, impulse) + body->rotary * body->omega;
    }
    return kinetic;
}

/* Derivative of the state, and in extra torques[4], power, dissipation and, unless extra is NULL
 * (the RK4 stages need none of them), kinetic energy and momentum[3]. Returns 0, or -1 for a
 * layout with too many strip points, strips not listed body by body (as fish.bodies.build_layout
 * lists them), or a singular matrix. */
static int dynamics(const double *p, const double *s, const double *cmd, double *deriv, double *extra) {
    if ((int)p[0] + 2 > MAX_POINTS) return -1; /* the strips, the head's surge drag and the fin */
    double thdd[JOINTS], qdd[3], f[3], torques[JOINTS];
    servo_acceleration(p, s, cmd, thdd);
    body_chain chain;
    if (walk_bodies(p, s, thdd, &chain) != 0) return -1;
    const vec head = {s[0], s[1]};
    symmetric3 a;
    head_equation(&chain, head, &a, f);
    if (solve_head(&a, f, qdd) != 0) return -1;

    deriv[0] = s[3];
    deriv[1] = s[4];
    deriv[2] = s[5];
    deriv[3] = qdd[0];
    deriv[4] = qdd[1];
    deriv[5] = qdd[2];
    for (int k = 0; k < JOINTS; ++k) {
        deriv[6 + k] = s[6 + JOINTS + k];
        deriv[6 + JOINTS + k] = thdd[k];
    }
    const double power = joint_torques(&chain, head, qdd, s, torques);
    deriv[6 + 2 * JOINTS] = power;
    deriv[7 + 2 * JOINTS] = dissipation(&chain);
    if (!extra) return 0;
    for (int k = 0; k < JOINTS; ++k) extra[k] = torques[k];
    extra[4] = power;
    extra[5] = deriv[7 + 2 * JOINTS];
    extra[6] = kinetic_energy(&chain, &extra[7]);
    return 0;
}

/* d(state)/dt, as fish.model.rhs. */
int fish_rhs(const double *p, const double *state, const double *cmd, double *deriv) {
    return dynamics(p, state, cmd, deriv, NULL);
}

/* Derivative plus torques[4], power, dissipation, kinetic energy, momentum[3] (10 values). */
int fish_evaluate(const double *p, const double *state, const double *cmd, double *deriv, double *extra) {
    return dynamics(p, state, cmd, deriv, extra);
}

/* The outputs named by fish.model.OUTPUT_NAMES at state under cmd. */
int fish_outputs(const double *p, const double *state, const double *cmd, double *out) {
    double deriv[STATE_SIZE], extra[EXTRA_SIZE];
    int status = dynamics(p, state, cmd, deriv, extra);
    double c = cos(state[2]), s = sin(state[2]);
    for (int i = 0; i < 6; ++i) out[i] = state[i];
    out[6] = c * state[3] + s * state[4];
    out[7] = -s * state[3] + c * state[4];
    for (int k = 0; k < JOINTS; ++k) {
        out[8 + k] = state[6 + k];
        out[8 + JOINTS + k] = extra[k];
    }
    out[16] = extra[4];
    out[17] = extra[5];
    out[18] = extra[6];
    out[19] = state[6 + 2 * JOINTS];
    out[20] = state[7 + 2 * JOINTS];
    return status;
}

/* One classical RK4 step of size h with cmd held. */
static int rk4_step(const double *p, double *state, const double *cmd, double h) {
    double k1[STATE_SIZE], k2[STATE_SIZE], k3[STATE_SIZE], k4[STATE_SIZE], trial[STATE_SIZE];
    int status = dynamics(p, state, cmd, k1, NULL);
    for (int i = 0; i < STATE_SIZE; ++i) trial[i] = state[i] + 0.5 * h * k1[i];
    status |= dynamics(p, trial, cmd, k2, NULL);
    for (int i = 0; i < STATE_SIZE; ++i) trial[i] = state[i] + 0.5 * h * k2[i];
    status |= dynamics(p, trial, cmd, k3, NULL);
    for (int i = 0; i < STATE_SIZE; ++i) trial[i] = state[i] + h * k3[i];
    status |= dynamics(p, trial, cmd, k4, NULL);
    for (int i = 0; i < STATE_SIZE; ++i) state[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    return status;
}

/* steps x substeps classical RK4 steps of size h with cmd held, then the outputs at the end. */
int fish_advance(const double *p, double *state, const double *cmd, double h, int steps, int substeps, double *out) {
    int status = 0;
    for (int n = 0; n < steps * substeps; ++n) status |= rk4_step(p, state, cmd, h);
    return status | fish_outputs(p, state, cmd, out);
}

/* `duration` seconds with cmd held, as fish.model.integrate: whole RK4 sub-steps of h first, then
 * the rest in one shortened sub-step (a duration under h is a single step of it); a ratio within
 * FISH_WHOLE_TOLERANCE of a whole number of sub-steps is that number. Then the outputs at the end. */
int fish_integrate(const double *p, double *state, const double *cmd, double duration, double h, double *out) {
    const double whole = floor(duration / h + FISH_WHOLE_TOLERANCE), rest = duration - whole * h;
    int status = 0;
    for (double n = 0.0; n < whole; n += 1.0) status |= rk4_step(p, state, cmd, h);
    if (whole == 0.0) status |= rk4_step(p, state, cmd, duration);
    else if (rest > FISH_WHOLE_TOLERANCE * h) status |= rk4_step(p, state, cmd, rest);
    return status | fish_outputs(p, state, cmd, out);
}
