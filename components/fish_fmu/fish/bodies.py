"""Derived per-body quantities of the fish and their packed form for the compiled kernel.

The head is the ellipsoid that its default numbers describe (mass = rho pi/6 L W H, inertia
m (L^2 + W^2)/20), so its strips carry the ellipsoid's local height; their skin friction is left
out because the head's surge drag coefficient C_Dx already holds it (with it counted twice the
fish swims 4 % slower than the specification's prototype on all three of its gaits; without, within
1 %). Links are elliptic cylinders (mass rho pi/4 l w h, inertia m (l^2/12 + w^2/16)) with
cross-flow drag and skin friction; the fin is a thin plate.

Bodies b = 0..5 are the head, tail links 1-4 and the caudal fin. Body b hangs from its joint
origin O_b (the head's is its centre of mass) and extends backwards along -e_b; every point
of a body is given by its distance ``s`` behind O_b. :class:`Layout` holds what the dynamics need,
computed once from :class:`~fish.parameters.FishParameters`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .parameters import FishParameters

BODY_COUNT = 6
JOINT_COUNT = 4
STATE_SIZE = 6 + 2 * JOINT_COUNT + 2
"""x, y, psi, x_dot, y_dot, r, theta_1..4, theta_dot_1..4, shaft energy, dissipated energy."""
HEAD_STRIP_POINTS = 4
"""Gauss points of the resistive strips on the head."""
LINK_STRIP_POINTS = 3
"""Gauss points of the resistive strips on each tail link."""

BODY_FIELDS = ("joint_distance", "centroid_offset", "mass", "inertia", "m11", "m22", "m66")
SCALAR_FIELDS = ("surge_drag", "fin_pressure", "fin_lift_slope", "fin_drag_minimum",
                 "fin_drag_crossflow", "fin_force_offset", "fin_flow_offset",
                 "servo_natural_frequency", "servo_rate_limit")
STRIP_FIELDS = ("body", "offset", "normal_drag", "friction_drag", "linear_damping")
"""The packed array is [strip count, BODY_COUNT x BODY_FIELDS, SCALAR_FIELDS, strips x STRIP_FIELDS];
kernel.c reads it in this order."""


@dataclass(frozen=True)
class Layout:
    """Per-body arrays (length BODY_COUNT), resistive strip points and scalar coefficients."""

    joint_distance: np.ndarray
    """l_b: O_{b+1} = O_b - l_b e_b [m] (the fin's is its chord)."""
    centroid_offset: np.ndarray
    """Distance of body b's centroid behind O_b [m]."""
    mass: np.ndarray
    """Rigid mass [kg]."""
    inertia: np.ndarray
    """Rigid yaw inertia about the centroid [kg m2]."""
    m11: np.ndarray
    """Added mass along e_b [kg]."""
    m22: np.ndarray
    """Added mass along n_b [kg]."""
    m66: np.ndarray
    """Added yaw inertia [kg m2]."""
    strips: np.ndarray
    """One row per Gauss point, columns STRIP_FIELDS; the drag factors hold rho/2, the coefficient,
    h or P and the Gauss weight dxi."""
    surge_drag: float
    """rho/2 C_Dx A_front of the head [kg/m]."""
    fin_pressure: float
    """rho/2 S of the fin [kg/m]."""
    fin_lift_slope: float
    fin_drag_minimum: float
    fin_drag_crossflow: float
    fin_force_offset: float
    """Quarter chord, behind the fin's leading edge O_5 [m]."""
    fin_flow_offset: float
    """Three-quarter chord, where the relative flow is sampled [m]."""
    servo_natural_frequency: float
    servo_rate_limit: float

    def packed(self) -> np.ndarray:
        """The flat float64 array that kernel.c reads."""
        bodies = np.column_stack([getattr(self, name) for name in BODY_FIELDS]).ravel()
        scalars = [getattr(self, name) for name in SCALAR_FIELDS]
        return np.concatenate([[len(self.strips)], bodies, scalars, self.strips.ravel()])


def _ellipse_perimeter(width: float, height: float) -> float:
    """Ramanujan's approximation for the perimeter of an ellipse with these axes."""
    a, b = width / 2, height / 2
    return math.pi * (3 * (a + b) - math.sqrt((3 * a + b) * (a + 3 * b)))


def gauss_legendre(points: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Gauss-Legendre nodes on [-1, 1] (ascending, as numpy's leggauss) and weights, in closed form.

    numpy's leggauss refines its nodes iteratively, which C cannot repeat bit for bit; these
    expressions are written the same way in the native model (components/fish_fmu/native/fish.c,
    gauss_legendre), so both build the same strips to the last bit.
    """
    if points == 3:
        outer = math.sqrt(3.0 / 5.0)
        return (-outer, 0.0, outer), (5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0)
    if points == 4:
        inner = math.sqrt(3.0 / 7.0 - 2.0 / 7.0 * math.sqrt(6.0 / 5.0))
        outer = math.sqrt(3.0 / 7.0 + 2.0 / 7.0 * math.sqrt(6.0 / 5.0))
        inner_weight = (18.0 + math.sqrt(30.0)) / 36.0
        outer_weight = (18.0 - math.sqrt(30.0)) / 36.0
        return (-outer, -inner, inner, outer), (outer_weight, inner_weight, inner_weight, outer_weight)
    raise ValueError(f"points = {points!r}: only 3 and 4 Gauss points are available")


def _strip_rows(params: FishParameters, body: int, start: float, end: float, points: int,
                height: float, width: float, ellipsoid: bool = False,
                skin_friction: bool = True) -> list[list[float]]:
    """Gauss-Legendre points on [start, end] (distances behind O_body) with their drag factors.

    With ``ellipsoid`` the section shrinks towards both ends as that of an ellipsoid spanning
    [start, end]; otherwise it is constant (an elliptic cylinder).
    """
    nodes, weights = gauss_legendre(points)
    half = (end - start) / 2
    rho = params.fluid_density
    normal = 0.5 * rho * params.drag_normal_coefficient * height
    friction = 0.0 if not skin_friction else (
        0.5 * rho * params.drag_friction_coefficient * _ellipse_perimeter(width, height))
    rows = []
    for node, weight in zip(nodes, weights):
        section = math.sqrt(1.0 - node * node) if ellipsoid else 1.0
        rows.append([body, start + half * (node + 1), normal * section * half * weight,
                     friction * section * half * weight,
                     params.drag_linear_damping * half * weight])
    return rows


def build_layout(params: FishParameters) -> Layout:
    """Masses, inertias, added masses, strip points and coefficients of the model (docs/fish-model.md).

    The native FMU (components/fish_fmu/native/fish.c, build_layout) repeats every expression
    here in the same order, so the packed arrays are equal bit for bit: keep the two in step.
    Powers are written as products, which C computes the same way (no libm pow).
    """
    rho = params.fluid_density
    L, W, H = params.head_length, params.head_width, params.head_height
    m_head = params.head_mass
    chord, span = params.fin_chord, params.fin_span
    link_l = np.array(params.link_length)
    link_h = np.array(params.link_height)
    link_w = np.array(params.link_width)
    link_mass = rho * math.pi / 4 * link_l * link_w * link_h
    link_m22 = rho * math.pi * ((link_h / 2) * (link_h / 2)) * link_l
    fin_m22 = params.fin_added_mass_coefficient * rho * math.pi * (chord * chord) / 4 * span
    head_section = rho * math.pi * (H * H) / 4

    strips = _strip_rows(params, 0, params.head_joint_offset - L, params.head_joint_offset,
                         HEAD_STRIP_POINTS, H, W, ellipsoid=True, skin_friction=False)
    for k in range(JOINT_COUNT):
        strips += _strip_rows(params, k + 1, 0.0, link_l[k], LINK_STRIP_POINTS, link_h[k], link_w[k])

    return Layout(
        joint_distance=np.array([params.head_joint_offset, *link_l, chord]),
        centroid_offset=np.array([0.0, *(link_l / 2), chord / 2]),
        mass=np.array([m_head, *link_mass, params.fin_mass]),
        inertia=np.array([m_head * (L * L + W * W) / 20,
                          *(link_mass * (link_l * link_l / 12 + link_w * link_w / 16)),
                          params.fin_mass * (chord * chord) / 12]),
        m11=np.array([params.head_surge_added_mass_ratio * m_head, 0, 0, 0, 0, 0]),
        m22=np.array([params.head_sway_added_mass_coefficient * head_section * 2 * L / 3,
                      *link_m22, fin_m22]),
        m66=np.array([params.head_yaw_added_mass_coefficient * head_section * (L * L * L) / 30,
                      *(link_m22 * (link_l * link_l) / 12), fin_m22 * (chord * chord) / 32]),
        strips=np.array(strips, dtype=float),
        surge_drag=0.5 * rho * params.drag_surge_coefficient * math.pi / 4 * W * H,
        fin_pressure=0.5 * rho * params.fin_area,
        fin_lift_slope=params.fin_lift_slope,
        fin_drag_minimum=params.fin_drag_minimum,
        fin_drag_crossflow=params.fin_drag_crossflow,
        fin_force_offset=chord / 4,
        fin_flow_offset=3 * chord / 4,
        servo_natural_frequency=params.servo_natural_frequency,
        servo_rate_limit=params.servo_rate_limit,
    )


def initial_state(params: FishParameters) -> np.ndarray:
    """Straight fish at the initial pose, moving forward at the initial surge speed."""
    state = np.zeros(STATE_SIZE)
    psi = params.initial_psi
    state[:3] = params.initial_x, params.initial_y, psi
    state[3:5] = params.initial_surge_speed * math.cos(psi), params.initial_surge_speed * math.sin(psi)
    return state
