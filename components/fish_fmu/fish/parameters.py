"""The robotic fish's parameters: one frozen dataclass with the defaults of the model
specification (docs/fish-model.md).

Every field carries an attribute docstring ending in its unit in brackets; :func:`scalar_parameters`
reads them back, so the docstring is the single source of each parameter's description and unit.
Tuple fields hold one value per tail link (1-4) and appear as ``link_1.length`` ... when flattened.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math
import re
import textwrap
from dataclasses import dataclass
from functools import cache

FourFloats = tuple[float, float, float, float]


class ParameterError(ValueError):
    """A parameter value that the model refuses; the message names the parameter and value."""

    def __init__(self, name: str, value: float, reason: str):
        super().__init__(f"{name} = {value!r} {reason}")
        self.name = name
        self.value = value
        self.reason = reason


@dataclass(frozen=True)
class FishParameters:
    """Geometry, masses, hydrodynamic coefficients, servo limits and initial state of the fish."""

    fluid_density: float = 1000.0
    """Density of the water [kg/m3]."""

    head_length: float = 0.25
    """Length of the rigid head shell, nose to joint 1 [m]."""
    head_width: float = 0.09
    """Width of the head (lateral axis of its elliptic cross-section) [m]."""
    head_height: float = 0.12
    """Height of the head (vertical axis of its elliptic cross-section) [m]."""
    head_mass: float = 1.41
    """Mass of the head; its yaw inertia is mass (length^2 + width^2) / 20 [kg]."""
    head_joint_offset: float = 0.125
    """Distance from the head's centre of mass back to joint 1 [m]."""
    head_surge_added_mass_ratio: float = 0.10
    """Surge added mass of the head as a fraction of its mass [1]."""
    head_sway_added_mass_coefficient: float = 0.75
    """c in m22 = c rho pi height^2/4 (2 length/3) for the head [1]."""
    head_yaw_added_mass_coefficient: float = 0.5
    """c in m66 = c rho pi height^2/4 length^3/30 for the head [1]."""

    link_length: FourFloats = (0.065, 0.065, 0.060, 0.050)
    """Length of each tail link, joint to joint [m]."""
    link_height: FourFloats = (0.100, 0.085, 0.065, 0.045)
    """Height of each tail link; mass = rho pi/4 length width height (neutrally buoyant) [m]."""
    link_width: FourFloats = (0.060, 0.050, 0.040, 0.025)
    """Width of each tail link [m]."""

    fin_span: float = 0.15
    """Span (height) of the caudal fin [m]."""
    fin_area: float = 0.0065
    """Planform area of the caudal fin; its mean chord is area / span [m2]."""
    fin_mass: float = 0.015
    """Mass of the caudal fin [kg]."""
    fin_added_mass_coefficient: float = 0.8
    """c in m22 = c rho pi chord^2/4 span for the fin [1]."""
    fin_lift_slope: float = 1.2
    """C_Lmax in C_L = C_Lmax sin(2 alpha) [1]."""
    fin_drag_minimum: float = 0.03
    """C_D0 in C_D = C_D0 + C_D90 sin^2(alpha) [1]."""
    fin_drag_crossflow: float = 1.3
    """C_D90 in C_D = C_D0 + C_D90 sin^2(alpha) [1]."""

    drag_surge_coefficient: float = 0.99
    """C_Dx of the head's surge drag on its frontal ellipse [1]."""
    drag_normal_coefficient: float = 1.0
    """C_Dn of the resistive strips' cross-flow drag on the local height [1]."""
    drag_friction_coefficient: float = 0.01
    """C_f of the tail links' skin friction on their wetted perimeter (the head's is in C_Dx) [1]."""
    drag_linear_damping: float = 0.02
    """b_lin, linear damping per unit body length of head and links [N s/m2]."""

    servo_natural_frequency: float = 60.0
    """Natural frequency of the critically damped joint servos [rad/s]."""
    servo_rate_limit: float = 10.5
    """Largest joint speed a servo drives (about 0.1 s per 60 deg) [rad/s]."""
    servo_angle_limit: float = math.radians(60.0)
    """Largest commanded angle of each joint; larger commands are clamped [rad]."""
    servo_summed_angle_limit: float = math.radians(90.0)
    """Largest commanded sum of the four joint angles, so the tail cannot fold through itself [rad]."""

    initial_x: float = 0.0
    """Initial x of the head's centre of mass [m]."""
    initial_y: float = 0.0
    """Initial y of the head's centre of mass [m]."""
    initial_psi: float = 0.0
    """Initial heading of the head [rad]."""
    initial_surge_speed: float = 0.0
    """Initial forward speed of the whole (straight) fish [m/s]."""

    def __post_init__(self) -> None:
        for name, value in _flatten(self).items():
            group, _, attribute = name.partition(".")
            reason = _RULES.get(attribute, _RULES[group.split("_")[0]])(value)
            if reason is not None:
                raise ParameterError(name, value, reason)
        if not self.head_joint_offset < self.head_length:
            raise ParameterError("head.joint_offset", self.head_joint_offset,
                                 f"must be shorter than head.length = {self.head_length!r}")
        if not self.servo_summed_angle_limit <= 4 * self.servo_angle_limit:
            raise ParameterError("servo.summed_angle_limit", self.servo_summed_angle_limit,
                                 "exceeds four times servo.angle_limit")

    @property
    def fin_chord(self) -> float:
        """Mean chord of the caudal fin [m]."""
        return self.fin_area / self.fin_span

    @property
    def body_length(self) -> float:
        """Nose to fin trailing edge [m]."""
        return self.head_length + sum(self.link_length) + self.fin_chord

    @property
    def total_mass(self) -> float:
        """Head, links and fin [kg]."""
        links = sum(self.fluid_density * math.pi / 4 * length * w * h
                    for length, w, h in zip(self.link_length, self.link_width, self.link_height))
        return self.head_mass + links + self.fin_mass


def _positive(value: float) -> str | None:
    return None if math.isfinite(value) and value > 0.0 else "must be a finite number > 0"


def _non_negative(value: float) -> str | None:
    return None if math.isfinite(value) and value >= 0.0 else "must be a finite number >= 0"


def _finite(value: float) -> str | None:
    return None if math.isfinite(value) else "must be finite"


def _angle(value: float) -> str | None:
    return None if math.isfinite(value) and 0.0 < value <= math.pi else "must lie in (0, pi]"


_RULES = {
    "fluid": _positive, "head": _positive, "link": _positive, "fin": _positive,
    "drag": _non_negative, "servo": _positive, "initial": _finite,
    "surge_added_mass_ratio": _non_negative, "sway_added_mass_coefficient": _non_negative,
    "yaw_added_mass_coefficient": _non_negative, "added_mass_coefficient": _non_negative,
    "lift_slope": _non_negative, "drag_minimum": _non_negative, "drag_crossflow": _non_negative,
    "angle_limit": _angle, "summed_angle_limit": _angle,
}
"""Validation by the attribute part of the flat name, else by its group."""


@dataclass(frozen=True)
class ScalarParameter:
    """One scalar of :class:`FishParameters` under its flat, dotted name."""

    name: str
    """Flat name, e.g. ``head.length`` or ``link_2.width``."""
    field: str
    """The dataclass field holding it."""
    index: int | None
    """Position in a per-link tuple field, else None."""
    unit: str
    """SI unit, from the field's docstring."""
    description: str
    """The field's docstring without the unit."""


def _flat_name(field: str, index: int | None) -> str:
    group, _, rest = field.partition("_")
    return f"{group}.{rest}" if index is None else f"{group}_{index + 1}.{rest}"


def _flatten(params: FishParameters) -> dict[str, float]:
    flat = {}
    for field in dataclasses.fields(params):
        value = getattr(params, field.name)
        if isinstance(value, tuple):
            if len(value) != 4:
                raise ParameterError(field.name, value, "must hold one value per link (4)")
            flat.update({_flat_name(field.name, k): float(v) for k, v in enumerate(value)})
        else:
            flat[_flat_name(field.name, None)] = float(value)
    return flat


@cache
def field_docstrings(cls: type) -> dict[str, str]:
    """The docstring under each field of the dataclass ``cls``, by field name, read from its source."""
    body = ast.parse(textwrap.dedent(inspect.getsource(cls))).body[0].body
    return {node.target.id: following.value.value for node, following in zip(body, body[1:])
            if isinstance(node, ast.AnnAssign) and isinstance(following, ast.Expr)
            and isinstance(following.value, ast.Constant) and isinstance(following.value.value, str)}


@cache
def scalar_parameters() -> tuple[ScalarParameter, ...]:
    """Every scalar parameter with its flat name, unit and description, in field order."""
    table = []
    for field in dataclasses.fields(FishParameters):
        doc = field_docstrings(FishParameters)[field.name]
        match = re.fullmatch(r"(.*) \[([^\]]+)\]\.", doc)
        assert match, f"docstring of {field.name} lacks a [unit]"
        description, unit = match.groups()
        indices = range(4) if isinstance(field.default, tuple) else [None]
        for index in indices:
            table.append(ScalarParameter(_flat_name(field.name, index), field.name, index,
                                         unit, description))
    return tuple(table)


def get_scalar(params: FishParameters, name: str) -> float:
    """The value of the flat parameter ``name``."""
    spec = _spec(name)
    value = getattr(params, spec.field)
    return float(value if spec.index is None else value[spec.index])


def with_scalar(params: FishParameters, name: str, value: float) -> FishParameters:
    """A copy of ``params`` with the flat parameter ``name`` set; raises ParameterError if invalid."""
    spec = _spec(name)
    if spec.index is None:
        return dataclasses.replace(params, **{spec.field: float(value)})
    values = list(getattr(params, spec.field))
    values[spec.index] = float(value)
    return dataclasses.replace(params, **{spec.field: tuple(values)})


def _spec(name: str) -> ScalarParameter:
    for spec in scalar_parameters():
        if spec.name == name:
            return spec
    raise KeyError(f"unknown fish parameter {name!r}")
