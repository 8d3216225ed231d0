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

import math
from dataclasses import dataclass
from typing import NamedTuple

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
    head = state[:2]
    theta_dot = state[6 + JOINT_COUNT:6 + 2 * JOINT_COUNT]
    bodies = _bodies(layout, state, theta_ddot)
    forces = _point_forces(layout, bodies)
    head_acceleration = _head_acceleration(bodies, forces, head)
    torques = _servo_torques(bodies, forces, head, head_acceleration)
    kinetic = sum(0.5 * b.velocity @ b.mass_matrix @ b.velocity + 0.5 * b.rotary * b.omega**2
                  for b in bodies)
    momentum = np.zeros(3)
    for b in bodies:
        impulse = b.mass_matrix @ b.velocity
        momentum += [*impulse, _cross(b.centroid, impulse) + b.rotary * b.omega]
    power = float(torques @ theta_dot)
    dissipation = -sum(float(f.force @ f.velocity) for f in forces)
    derivative = np.concatenate([state[3:6], head_acceleration, theta_dot, theta_ddot,
                                 [power, dissipation]])
    return Evaluation(derivative, torques, power, dissipation, float(kinetic), momentum)


class _Body(NamedTuple):
    """Kinematics of one body, with its head acceleration taken as zero (the "bias")."""

    origin: np.ndarray
    """O_b, its joint (the head's centre of mass for b = 0)."""
    origin_velocity: np.ndarray
    e: np.ndarray
    """Unit vector forward along the body."""
    n: np.ndarray
    omega: float
    alpha_bias: float
    """sum of theta_ddot_k for k <= b."""
    centroid: np.ndarray
    velocity: np.ndarray
    """Of the centroid."""
    bias: np.ndarray
    """Acceleration of the centroid at zero head acceleration."""
    mass_matrix: np.ndarray
    """M_b^w = m I + m11 e e^T + m22 n n^T."""
    gamma: np.ndarray
    """Kirchhoff force (m22 - m11) omega (v e + u n)."""
    munk: float
    """(m22 - m11) u v; the Munk moment on the body is its negative."""
    rotary: float
    """I + m66."""

    def point(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity of the point ``s`` behind O_b."""
        arm = -s * self.e
        return self.origin + arm, self.origin_velocity + self.omega * _perp(arm)


class _PointForce(NamedTuple):
    body: int
    at: np.ndarray
    velocity: np.ndarray
    """Of the point where the force acts."""
    force: np.ndarray


def _bodies(layout: Layout, state: np.ndarray, theta_ddot: np.ndarray) -> list[_Body]:
    """Positions, velocities and bias accelerations, recursing from the head to the fin."""
    theta = state[6:6 + JOINT_COUNT]
    phi = state[2] + np.cumsum([0.0, *theta, 0.0])
    omega = state[5] + np.cumsum([0.0, *state[6 + JOINT_COUNT:6 + 2 * JOINT_COUNT], 0.0])
    alpha_bias = np.cumsum([0.0, *theta_ddot, 0.0])
    origin, origin_velocity, origin_bias = state[:2].copy(), state[3:5].copy(), np.zeros(2)
    bodies = []
    for b in range(BODY_COUNT):
        e = np.array([np.cos(phi[b]), np.sin(phi[b])])
        n = _perp(e)
        arm = -layout.centroid_offset[b] * e
        velocity = origin_velocity + omega[b] * _perp(arm)
        u, v = velocity @ e, velocity @ n
        difference = layout.m22[b] - layout.m11[b]
        bodies.append(_Body(
            origin=origin, origin_velocity=origin_velocity, e=e, n=n, omega=omega[b],
            alpha_bias=alpha_bias[b], centroid=origin + arm, velocity=velocity,
            bias=origin_bias + alpha_bias[b] * _perp(arm) - omega[b] ** 2 * arm,
            mass_matrix=(layout.mass[b] * np.eye(2) + layout.m11[b] * np.outer(e, e)
                         + layout.m22[b] * np.outer(n, n)),
            gamma=difference * omega[b] * (v * e + u * n), munk=difference * u * v,
            rotary=layout.inertia[b] + layout.m66[b]))
        step = -layout.joint_distance[b] * e
        origin_bias = origin_bias + alpha_bias[b] * _perp(step) - omega[b] ** 2 * step
        origin_velocity = origin_velocity + omega[b] * _perp(step)
        origin = origin + step
    return bodies


def _point_forces(layout: Layout, bodies: list[_Body]) -> list[_PointForce]:
    """Resistive strips, the head's surge drag and the fin's lift and drag."""
    forces = []
    for body_index, offset, normal, friction, damping in layout.strips:
        b = int(body_index)
        body = bodies[b]
        at, velocity = body.point(offset)
        vn, vt = velocity @ body.n, velocity @ body.e
        force = -(normal * abs(vn) * vn * body.n + friction * abs(vt) * vt * body.e) - damping * velocity
        forces.append(_PointForce(b, at, velocity, force))
    head = bodies[0]
    surge = head.velocity @ head.e
    forces.append(_PointForce(0, head.centroid, head.velocity,
                              -layout.surge_drag * abs(surge) * surge * head.e))
    fin = bodies[-1]
    forces.append(_PointForce(BODY_COUNT - 1, *fin.point(layout.fin_force_offset),
                              _fin_force(layout, fin)))
    return forces


def _jacobian(p: np.ndarray, head: np.ndarray) -> np.ndarray:
    """d(acceleration of the point p)/d(q_ddot), q = (x, y, psi) of the head."""
    return np.column_stack([np.eye(2), _perp(p - head)])


def _head_acceleration(bodies: list[_Body], forces: list[_PointForce], head: np.ndarray) -> np.ndarray:
    """q_ddot from [sum J^T M^w J + e3 e3^T sum (I + m66)] q_ddot = forcing (eq. 16)."""
    system, forcing = np.zeros((3, 3)), np.zeros(3)
    for b in bodies:
        J = _jacobian(b.centroid, head)
        system += J.T @ b.mass_matrix @ J
        system[2, 2] += b.rotary
        forcing += J.T @ (b.gamma - b.mass_matrix @ b.bias)
        forcing[2] -= b.rotary * b.alpha_bias + b.munk
    for f in forces:
        forcing += np.array([*f.force, _cross(f.at - head, f.force)])
    return np.linalg.solve(system, forcing)


def _servo_torques(bodies: list[_Body], forces: list[_PointForce], head: np.ndarray,
                   head_acceleration: np.ndarray) -> np.ndarray:
    """Torque of each servo on the bodies behind it: their moment balance about its joint."""
    torques = np.zeros(JOINT_COUNT)
    for k in range(1, JOINT_COUNT + 1):
        joint = bodies[k].origin
        for b in bodies[k:]:
            acceleration = b.bias + _jacobian(b.centroid, head) @ head_acceleration
            inertial = b.mass_matrix @ acceleration - b.gamma
            torques[k - 1] += (_cross(b.centroid - joint, inertial)
                               + b.rotary * (head_acceleration[2] + b.alpha_bias) + b.munk)
        for f in forces:
            if f.body >= k:
                torques[k - 1] -= _cross(f.at - joint, f.force)
    return torques


def _fin_force(layout: Layout, fin: _Body) -> np.ndarray:
    """Quasi-steady lift and drag of the caudal fin from the flow at its three-quarter chord."""
    flow = -fin.point(layout.fin_flow_offset)[1]
    speed = float(np.hypot(*flow))
    if speed < 1e-12:
        return np.zeros(2)
    along, across = -(flow @ fin.e), flow @ fin.n
    # C_L |U|^2 = C_Lmax sin(2 alpha) |U|^2 = 2 C_Lmax across along; lift is along -perp(U_hat).
    lift = layout.fin_lift_slope * 2 * across * along / speed * np.array([flow[1], -flow[0]])
    drag = (layout.fin_drag_minimum * speed + layout.fin_drag_crossflow * across**2 / speed) * flow
    return layout.fin_pressure * (lift + drag)


def rhs(layout: Layout, state: np.ndarray, command: np.ndarray) -> np.ndarray:
    """d(state)/dt with the command held."""
    return evaluate(layout, state, command).derivative


WHOLE_TOLERANCE = 1e-9
"""A duration within this many sub-steps of a whole number of them is that number (kernel.h's
FISH_WHOLE_TOLERANCE): 15 ms in 2.5 ms sub-steps is 6, not 5 and a remainder of rounding."""


def rk4(layout: Layout, state: np.ndarray, command: np.ndarray, h: float) -> np.ndarray:
    """One classical RK4 step of ``h`` seconds, command held."""
    k1 = rhs(layout, state, command)
    k2 = rhs(layout, state + h / 2 * k1, command)
    k3 = rhs(layout, state + h / 2 * k2, command)
    k4 = rhs(layout, state + h * k3, command)
    return state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def rk4_step(layout: Layout, state: np.ndarray, command: np.ndarray, step: float,
             substeps: int) -> np.ndarray:
    """Advance ``state`` by ``step`` seconds in ``substeps`` classical RK4 steps, command held."""
    h = step / substeps
    for _ in range(substeps):
        state = rk4(layout, state, command, h)
    return state


def substeps(duration: float, h: float) -> list[float]:
    """The RK4 sub-steps that make ``duration``: whole sub-steps of ``h`` first, then the rest in
    one shortened sub-step; a duration under ``h`` is a single step of it (kernel.c's
    fish_integrate)."""
    whole = math.floor(duration / h + WHOLE_TOLERANCE)
    rest = duration - whole * h
    if whole == 0:
        return [duration]
    return [h] * whole + ([rest] if rest > WHOLE_TOLERANCE * h else [])


def integrate(layout: Layout, state: np.ndarray, command: np.ndarray, duration: float,
              h: float) -> np.ndarray:
    """Advance ``state`` by ``duration`` seconds in the sub-steps of :func:`substeps`, command held."""
    for size in substeps(duration, h):
        state = rk4(layout, state, command, size)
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
