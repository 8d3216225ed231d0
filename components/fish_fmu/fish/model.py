"""Reference dynamics of the fish in numpy: the ground truth the compiled kernel is tested against.

The head is free in the plane (q = x, y, psi of its centre of mass); the joint angles follow the
servo model. Velocities and bias accelerations recurse from head to tail; the head's equation
of motion (the paper's eq. 16 in world coordinates) carries the added mass of every body in its
mass matrix, with the Kirchhoff cross terms gamma_b and the Munk moment. Servo torques come from
the same inertial and fluid terms summed from the tail up to each joint.

This code favours clarity over speed (about a millisecond per right-hand side); the FMU and long
simulations use :mod:`fish.kernel`, which computes the same quantities in C.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bodies import BODY_COUNT, JOINT_COUNT, Layout
from .servo import servo_acceleration

OUTPUT_NAMES = ("x", "y", "psi", "vx", "vy", "r", "u", "v",
                *(f"theta_{k}" for k in range(1, 5)), *(f"tau_{k}" for k in range(1, 5)),
                "power", "dissipation", "kinetic_energy", "shaft_energy", "dissipated_energy")
"""What :func:`outputs` returns, in order. dissipation is the power lost to the water [W],
kinetic_energy that of body plus entrained fluid [J]; shaft_energy and dissipated_energy are
the time integrals of power and dissipation since the start [J], integrated with the state so
that no transient inside a communication step is missed."""


def _perp(a: np.ndarray) -> np.ndarray:
    return np.array([-a[1], a[0]])


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


@dataclass(frozen=True)
class Evaluation:
    """Everything one evaluation of the dynamics yields at a state and held command."""

    derivative: np.ndarray
    """d(state)/dt."""
    torques: np.ndarray
    """Servo torques on the distal part at joints 1-4 [N m]."""
    power: float
    """Shaft power sum tau_k theta_dot_k [W]."""
    dissipation: float
    """Power lost to the water, -sum F_p . v_p over strips, surge drag and fin [W]."""
    kinetic_energy: float
    """Kinetic energy of bodies plus added (fluid) mass [J]."""
    momentum: np.ndarray
    """Linear momentum (x, y) [kg m/s] and angular momentum about the world origin [kg m2/s]
    of bodies plus fluid (the Kirchhoff impulse)."""


def evaluate(layout: Layout, state: np.ndarray, command: np.ndarray) -> Evaluation:
    """Solve the head's equation of motion and the servo torques at ``state``."""
    theta, theta_dot = state[6:6 + JOINT_COUNT], state[6 + JOINT_COUNT:6 + 2 * JOINT_COUNT]
    return evaluate_joint_motion(layout, state, servo_acceleration(layout, theta, theta_dot, command))


def evaluate_joint_motion(layout: Layout, state: np.ndarray, theta_ddot: np.ndarray) -> Evaluation:
    """As :func:`evaluate`, with the joint accelerations given instead of a servo command."""
    x, y, psi, x_dot, y_dot, r = state[:6]
    theta, theta_dot = state[6:6 + JOINT_COUNT], state[6 + JOINT_COUNT:6 + 2 * JOINT_COUNT]
    phi = psi + np.cumsum([0.0, *theta, 0.0])
    omega = r + np.cumsum([0.0, *theta_dot, 0.0])
    alpha_bias = np.cumsum([0.0, *theta_ddot, 0.0])

    head = np.array([x, y])
    origin, origin_velocity, origin_bias = head.copy(), np.array([x_dot, y_dot]), np.zeros(2)
    origins, bodies, point_forces = [], [], []
    for b in range(BODY_COUNT):
        e = np.array([np.cos(phi[b]), np.sin(phi[b])])
        n = _perp(e)

        def point(s, e=e, origin=origin, origin_velocity=origin_velocity, b=b):
            """Position and velocity of the point s behind O_b."""
            p = origin - s * e
            return p, origin_velocity + omega[b] * _perp(p - origin)

        centroid, centroid_velocity = point(layout.centroid_offset[b])
        arm = centroid - origin
        centroid_bias = origin_bias + alpha_bias[b] * _perp(arm) - omega[b] ** 2 * arm
        u, v = centroid_velocity @ e, centroid_velocity @ n
        added = layout.m11[b] * np.outer(e, e) + layout.m22[b] * np.outer(n, n)
        mass_matrix = layout.mass[b] * np.eye(2) + added
        gamma = (layout.m22[b] - layout.m11[b]) * omega[b] * (v * e + u * n)
        munk = (layout.m22[b] - layout.m11[b]) * u * v
        bodies.append((centroid, centroid_velocity, centroid_bias, mass_matrix, gamma, munk,
                       layout.inertia[b] + layout.m66[b]))
        origins.append(origin)

        for _, offset, normal, friction, damping in layout.strips[layout.strips[:, 0] == b]:
            p, vp = point(offset)
            vn, vt = vp @ n, vp @ e
            force = -(normal * abs(vn) * vn * n + friction * abs(vt) * vt * e) - damping * vp
            point_forces.append((b, p, vp, force))
        if b == 0:
            force = -layout.surge_drag * abs(u) * u * e
            point_forces.append((b, centroid, centroid_velocity, force))
        if b == BODY_COUNT - 1:
            point_forces.append((b, *point(layout.fin_force_offset), _fin_force(layout, point, e, n)))

        step = -layout.joint_distance[b] * e
        origin_bias = origin_bias + alpha_bias[b] * _perp(step) - omega[b] ** 2 * step
        origin_velocity = origin_velocity + omega[b] * _perp(step)
        origin = origin + step

    def jacobian(p):
        """d(acceleration of p)/d(q_ddot)."""
        return np.column_stack([np.eye(2), _perp(p - head)])

    system, forcing = np.zeros((3, 3)), np.zeros(3)
    for (centroid, _, bias, mass_matrix, gamma, munk, rotary), alpha in zip(bodies, alpha_bias):
        J = jacobian(centroid)
        system += J.T @ mass_matrix @ J
        system[2, 2] += rotary
        forcing += J.T @ (gamma - mass_matrix @ bias)
        forcing[2] -= rotary * alpha + munk
    for _, p, _, force in point_forces:
        forcing += np.array([*force, _cross(p - head, force)])
    head_acceleration = np.linalg.solve(system, forcing)

    torques = np.zeros(JOINT_COUNT)
    for k in range(1, JOINT_COUNT + 1):
        joint = origins[k]
        for b in range(k, BODY_COUNT):
            centroid, _, bias, mass_matrix, gamma, munk, rotary = bodies[b]
            acceleration = bias + jacobian(centroid) @ head_acceleration
            inertial = mass_matrix @ acceleration - gamma
            torques[k - 1] += (_cross(centroid - joint, inertial)
                               + rotary * (head_acceleration[2] + alpha_bias[b]) + munk)
        for b, p, _, force in point_forces:
            if b >= k:
                torques[k - 1] -= _cross(p - joint, force)

    kinetic = sum(0.5 * vc @ M @ vc + 0.5 * rotary * w**2
                  for (_, vc, _, M, _, _, rotary), w in zip(bodies, omega))
    momentum = np.zeros(3)
    for (centroid, vc, _, M, _, _, rotary), w in zip(bodies, omega):
        impulse = M @ vc
        momentum += [*impulse, _cross(centroid, impulse) + rotary * w]
    power = float(torques @ theta_dot)
    dissipation = -sum(float(force @ vp) for _, _, vp, force in point_forces)
    derivative = np.concatenate([[x_dot, y_dot, r], head_acceleration, theta_dot, theta_ddot,
                                 [power, dissipation]])
    return Evaluation(derivative, torques, power, dissipation, float(kinetic), momentum)


def _fin_force(layout: Layout, point, e: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Quasi-steady lift and drag of the caudal fin from the flow at its three-quarter chord."""
    flow = -point(layout.fin_flow_offset)[1]
    speed = float(np.hypot(*flow))
    if speed < 1e-12:
        return np.zeros(2)
    along, across = -(flow @ e), flow @ n
    # C_L |U|^2 = C_Lmax sin(2 alpha) |U|^2 = 2 C_Lmax across along; lift is along -perp(U_hat).
    lift = layout.fin_lift_slope * 2 * across * along / speed * np.array([flow[1], -flow[0]])
    drag = (layout.fin_drag_minimum * speed + layout.fin_drag_crossflow * across**2 / speed) * flow
    return layout.fin_pressure * (lift + drag)


def rhs(layout: Layout, state: np.ndarray, command: np.ndarray) -> np.ndarray:
    """d(state)/dt with the command held."""
    return evaluate(layout, state, command).derivative


def rk4_step(layout: Layout, state: np.ndarray, command: np.ndarray, step: float,
             substeps: int) -> np.ndarray:
    """Advance ``state`` by ``step`` seconds in ``substeps`` classical RK4 steps, command held."""
    h = step / substeps
    for _ in range(substeps):
        k1 = rhs(layout, state, command)
        k2 = rhs(layout, state + h / 2 * k1, command)
        k3 = rhs(layout, state + h / 2 * k2, command)
        k4 = rhs(layout, state + h * k3, command)
        state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return state


def outputs(layout: Layout, state: np.ndarray, command: np.ndarray) -> np.ndarray:
    """The values named by OUTPUT_NAMES at ``state`` under ``command``."""
    evaluation = evaluate(layout, state, command)
    psi, vx, vy = state[2], state[3], state[4]
    c, s = np.cos(psi), np.sin(psi)
    return np.array([*state[:3], vx, vy, state[5], c * vx + s * vy, -s * vx + c * vy,
                     *state[6:6 + JOINT_COUNT], *evaluation.torques, evaluation.power,
                     evaluation.dissipation, evaluation.kinetic_energy, *state[6 + 2 * JOINT_COUNT:]])


def trailing_edge(layout: Layout, x: np.ndarray, y: np.ndarray, psi: np.ndarray,
                  theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World position of the fin's trailing edge for samples of the head pose and joint angles.

    ``theta`` has shape (n, 4); returns the x and y arrays of shape (n,).
    """
    phi = np.asarray(psi)[:, None] + np.cumsum(np.column_stack([np.zeros(len(theta)), theta,
                                                                np.zeros(len(theta))]), axis=1)
    tip_x = np.asarray(x) - np.cos(phi) @ layout.joint_distance
    tip_y = np.asarray(y) - np.sin(phi) @ layout.joint_distance
    return tip_x, tip_y
