"""Values with units in scenario files: ``10 deg``, ``1 Hz``, ``0.3 m/s``; bare numbers pass unchanged.

Each unit of :data:`UNITS` maps to a factor and a dimension. ``Hz`` is read as an *angular*
frequency (1 Hz = 2 pi rad/s), because the project's FMUs take angular frequencies in rad/s. A
value is converted into the unit its FMU variable declares, and refused if the dimensions differ
or if the variable declares no unit (a dimensionless variable may declare ``1`` or ``-``). A bare
number is taken to be in the variable's own unit already (SI for every FMU of this project).

An FMU's own units (its UnitDefinitions, :class:`UnitDefinitions`) are accepted too, as fmpy's
``apply_start_values`` takes them: a DisplayUnit of the variable's unit (``value = factor * x +
offset`` in the display unit), or any unit whose BaseUnit has the same SI exponents (``1/s``,
``kg/m3``), converted through SI.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field

UNITS: dict[str, tuple[float, str]] = {
    "rad": (1.0, "angle"),
    "deg": (math.pi / 180.0, "angle"),
    "rad/s": (1.0, "angular_velocity"),
    "deg/s": (math.pi / 180.0, "angular_velocity"),
    "Hz": (2.0 * math.pi, "angular_velocity"),
    "rpm": (2.0 * math.pi / 60.0, "angular_velocity"),
    "s": (1.0, "time"),
    "ms": (1e-3, "time"),
    "m": (1.0, "length"),
    "cm": (1e-2, "length"),
    "mm": (1e-3, "length"),
    "m/s": (1.0, "velocity"),
    "kg": (1.0, "mass"),
    "g": (1e-3, "mass"),
    "N": (1.0, "force"),
    "N.m": (1.0, "torque"),
    "N m": (1.0, "torque"),
    "W": (1.0, "power"),
    "1": (1.0, "dimensionless"),
    "-": (1.0, "dimensionless"),
}
"""Known units: factor to the dimension's base unit, and the dimension."""
SI_EXPONENTS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
"""The order of a BaseUnit's exponents."""
DIMENSIONS: dict[str, tuple[int, ...]] = {
    "angle": (0, 0, 0, 0, 0, 0, 0, 1), "angular_velocity": (0, 0, -1, 0, 0, 0, 0, 1),
    "time": (0, 0, 1, 0, 0, 0, 0, 0), "length": (0, 1, 0, 0, 0, 0, 0, 0),
    "velocity": (0, 1, -1, 0, 0, 0, 0, 0), "mass": (1, 0, 0, 0, 0, 0, 0, 0),
    "force": (1, 1, -2, 0, 0, 0, 0, 0), "torque": (1, 2, -2, 0, 0, 0, 0, 0),
    "power": (1, 2, -3, 0, 0, 0, 0, 0), "dimensionless": (0,) * 8,
}
"""The SI exponents of each dimension of :data:`UNITS` (an angle in rad, as FMI's BaseUnit)."""
_UNIT_NAME = re.compile(r"^(?:[A-Za-z%]|1/)[A-Za-z0-9%/.*^_-]*$")
"""What can be an FMU's own unit name (``1/s``, ``kg/m3``), checked against the FMU later."""


@dataclass(frozen=True)
class UnitDefinitions:
    """An FMU's UnitDefinitions: what converts a value between its units."""

    base: Mapping[str, tuple[float, float, tuple[int, ...]] | None] = field(default_factory=dict)
    """Per unit, its BaseUnit: (factor, offset, SI exponents), ``SI = factor * value + offset``;
    None where the unit has no BaseUnit."""
    display: Mapping[str, Mapping[str, tuple[float, float]]] = field(default_factory=dict)
    """Per unit, its DisplayUnits: ``{name: (factor, offset)}``, ``shown = factor * value + offset``."""

    def names(self) -> list[str]:
        return sorted({*self.base, *(d for units in self.display.values() for d in units)})

    def to_si(self, unit: str) -> tuple[float, float, tuple[int, ...]] | None:
        """(factor, offset, exponents) of ``unit``: a project unit or one with a BaseUnit."""
        if unit in UNITS:
            factor, dimension = UNITS[unit]
            return factor, 0.0, DIMENSIONS[dimension]
        return self.base.get(unit)


NO_DEFINITIONS = UnitDefinitions()

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:inf|nan)"
_QUANTITY = re.compile(rf"^\s*(?P<number>{_NUMBER})\s*(?P<unit>\S.*?)?\s*$", re.IGNORECASE)


class UnitError(ValueError):
    """A value that cannot be read, or whose unit does not fit the variable's."""


@dataclass(frozen=True)
class Quantity:
    """A number as written in a scenario, with its unit if one was given."""

    magnitude: float | int
    """The number as written: an int when written as a whole number without exponent, so that
    64-bit integer variables get their values exactly."""
    unit: str | None = None
    """The unit as written, or None for a bare number."""

    def to(self, declared_unit: str | None, definitions: UnitDefinitions = NO_DEFINITIONS) -> float:
        """The value in ``declared_unit`` (the FMU variable's unit; None if it declares none),
        with the FMU's own ``definitions`` besides the project's units."""
        unit = self.unit
        if unit is None or unit == declared_unit:
            return self.magnitude
        if declared_unit is None:
            raise UnitError(f"unit '{unit}' on a variable that declares no unit; give a bare "
                            "number in the variable's own unit")
        display = definitions.display.get(declared_unit, {})
        if unit in display:
            factor, offset = display[unit]
            return (self.magnitude - offset) / factor
        if unit in UNITS and declared_unit in UNITS:
            (factor, dimension), (target_factor, target_dimension) = UNITS[unit], UNITS[declared_unit]
            if dimension != target_dimension:
                raise UnitError(f"unit '{unit}' does not fit the variable's unit '{declared_unit}'")
            return self.magnitude * factor / target_factor
        source, target = definitions.to_si(unit), definitions.to_si(declared_unit)
        if source is None and unit not in UNITS and unit not in definitions.names():
            known = ", ".join(dict.fromkeys([*UNITS, *definitions.names()]))
            raise UnitError(f"unknown unit '{unit}'; known units: {known}")
        if source is None or target is None or source[2] != target[2]:
            raise UnitError(f"unit '{unit}' does not fit the variable's unit '{declared_unit}'")
        return (source[0] * self.magnitude + source[1] - target[1]) / target[0]

    def __str__(self) -> str:
        return f"{shown(self.magnitude)} {self.unit}" if self.unit else shown(self.magnitude)


def parse_quantity(raw: object) -> Quantity:
    """Read a scenario value: a number, or a string ``"<number> [unit]"``."""
    if isinstance(raw, Quantity):
        return raw
    if isinstance(raw, bool):
        raise UnitError(f"expected a number with an optional unit, got {raw!r}")
    if isinstance(raw, int | float):
        return Quantity(_bounded(raw))
    if not isinstance(raw, str):
        raise UnitError(f"expected a number with an optional unit, got {raw!r}")
    match = _QUANTITY.match(raw)
    if match is None:
        raise UnitError(f"cannot read {raw!r} as a number with an optional unit")
    unit = match.group("unit")
    if unit is not None and unit not in UNITS and not _UNIT_NAME.match(unit):
        raise UnitError(f"unknown unit '{unit}' in {raw!r}; known units: {', '.join(UNITS)}")
    number = match.group("number")
    return Quantity(_bounded(int(number)) if re.fullmatch(r"[-+]?\d+", number) else float(number),
                    unit)


MAX_WHOLE = 2**64
"""The largest whole number a value may be: beyond any FMI integer, and a float overflows
soon after."""


def _bounded(number: float | int) -> float | int:
    if isinstance(number, int) and abs(number) > MAX_WHOLE:
        raise UnitError(f"the whole number {shown(number)[:20]}... ({len(shown(abs(number)))} "
                        f"digits) is beyond +-2**64")
    return number


def shown(value: float | int) -> str:
    """A value for a message: a whole number exactly, any other number in short form."""
    return str(value) if isinstance(value, int) else f"{value:g}"


def starts_like_number(text: str) -> bool:
    """Whether ``text`` begins with a number (so it was meant as a quantity)."""
    return re.match(rf"^\s*(?:{_NUMBER})", text, re.IGNORECASE) is not None


def dimensions_match(unit_a: str | None, unit_b: str | None) -> bool:
    """Whether two declared units may be connected: equal, or either undeclared."""
    if unit_a is None or unit_b is None:
        return True
    return UNITS.get(unit_a, (1.0, unit_a)) == UNITS.get(unit_b, (1.0, unit_b))
