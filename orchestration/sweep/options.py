"""What the command line says: ``--vary`` and ``--constraint``, read but not yet checked."""

from __future__ import annotations

import re
from dataclasses import dataclass

from nacpg_cosim.orchestration.scenario_file import VariableRef, parse_variable_ref
from nacpg_cosim.orchestration.units import Quantity, parse_quantity, starts_like_number

NOTHING_VARIED = "nothing is varied: give --vary comp.var=LOW..HIGH[:COUNT] at least once"
_COUNT = re.compile(r"^(?P<body>.*?):\s*(?P<count>\d+)\s*$")
_COMPARISON = re.compile(r"(<=|>=|<|>)")
_OPERAND = re.compile(r"^[A-Za-z_]\w*\.[^\s<>=!]+$")


@dataclass(frozen=True)
class Vary:
    """``--vary comp.var=LOW..HIGH[:COUNT]`` (a range) or ``comp.var=V1,V2,...`` (grid values)."""

    target: VariableRef
    values: tuple[Quantity, ...]
    """The range's two ends, or the listed values."""
    is_range: bool
    count: int | None = None
    """Grid values of a range, from LOW to HIGH inclusive."""
    text: str = ""


def parse_vary(text: str) -> Vary:
    """Read a ``--vary`` argument; a unit written once, after the last value, is every value's
    (``5..60 deg:12``, ``1,2,3 Hz``). Raises ValueError."""
    name, sep, spec = text.partition("=")
    if not sep or not spec.strip():
        raise ValueError(f"expected comp.var=LOW..HIGH[:COUNT] or comp.var=V1,V2,..., got {text!r}")
    target = parse_variable_ref(name.strip())
    count = None
    match = _COUNT.match(spec)
    if match is not None:
        spec, count = match["body"], int(match["count"])
    is_range = ".." in spec
    parts = spec.split("..") if is_range else spec.split(",")
    if is_range and len(parts) != 2:
        raise ValueError(f"a range is LOW..HIGH, got {spec!r}")
    values = [parse_quantity(part) for part in parts]
    unit = values[-1].unit
    values = tuple(v if v.unit is not None else Quantity(v.magnitude, unit) for v in values)
    if not is_range and count is not None:
        raise ValueError(f"a list of values takes no count: {text!r}")
    return Vary(target, values, is_range, count, text)


@dataclass(frozen=True)
class Constraint:
    """A chain of comparisons, ``cpg.A_1 <= cpg.A_2 <= 30 deg``: varied variables and numbers
    with units, compared with <, <=, > or >=. Nothing else is read, nothing is evaluated."""

    operands: tuple[VariableRef | Quantity, ...]
    operators: tuple[str, ...]
    text: str


def parse_constraint(text: str) -> Constraint:
    """Read a ``--constraint``; raises ValueError."""
    parts = _COMPARISON.split(text)
    if len(parts) < 3:
        raise ValueError("expected comparisons with <, <=, > or >=, such as 'cpg.A_1 <= cpg.A_2'")
    operands: list[VariableRef | Quantity] = []
    for raw in (part.strip() for part in parts[0::2]):
        if starts_like_number(raw):
            operands.append(parse_quantity(raw))
        elif _OPERAND.match(raw):
            operands.append(parse_variable_ref(raw))
        else:
            raise ValueError(f"cannot read {raw!r} as comp.var or a number with a unit")
    return Constraint(tuple(operands), tuple(parts[1::2]), text)
