"""Values with units in scenario files: ``10 deg``, ``1 Hz``, ``0.3 m/s``; bare numbers pass unchanged.

Each unit maps to a factor and a dimension. ``Hz`` is read as an *angular* frequency
(1 Hz = 2 pi rad/s), because the project's FMUs take angular frequencies in rad/s. A value is
converted into the unit its FMU variable declares, and refused if the dimensions differ or if the
variable declares no unit (a dimensionless variable may declare ``1`` or ``-``). A bare number is
taken to be in the variable's own unit already (SI for every FMU of this project).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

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

    def to(self, declared_unit: str | None) -> float:
        """The value in ``declared_unit`` (the FMU variable's unit; None if it declares none)."""
        if self.unit is None:
            return self.magnitude
        factor, dimension = UNITS[self.unit]
        if declared_unit is None:
            raise UnitError(f"unit '{self.unit}' on a variable that declares no unit; give a bare "
                            "number in the variable's own unit")
        target_factor, target_dimension = UNITS.get(declared_unit, (1.0, declared_unit))
        if dimension != target_dimension:
            raise UnitError(f"unit '{self.unit}' does not fit the variable's unit '{declared_unit}'")
        return self.magnitude * factor / target_factor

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
    if unit is not None and unit not in UNITS:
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
