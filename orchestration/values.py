"""The value checks: a setting against the variable it sets (when it may be set, its shape, type,
unit and range), giving the value in the FMU's own unit as an :class:`Assignment`.

:class:`ValueChecker` reports what is wrong into a list of problems it shares with the structure
checks of :mod:`nacpg_cosim.orchestration.system`, so that a scenario's every problem is reported
at once.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass

import numpy as np

from nacpg_cosim.orchestration.errors import Problem
from nacpg_cosim.orchestration.fmi import FLOAT32_MAX, HEX_PREFIX, FmuModel, Variable, hex_text
from nacpg_cosim.orchestration.scenario_file import ArrayValue, Setting
from nacpg_cosim.orchestration.units import Quantity, UnitError, parse_quantity, shown

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Assignment:
    """A checked value for one variable, in the FMU's own unit; an array's values as a tuple,
    row-major."""

    component: str
    variable: Variable
    value: float | int | bool | str | tuple
    line: int | None = None
    """Where the scenario file sets it, if it does."""

    def __str__(self) -> str:
        values = self.value if isinstance(self.value, tuple) else (self.value,)
        shown_values = [f"{v:g}" if isinstance(v, float) else hex_text(v) if isinstance(v, bytes)
                        else repr(v) for v in values]
        value = f"[{', '.join(shown_values)}]" if isinstance(self.value, tuple) else shown_values[0]
        return f"{self.component}.{self.variable.name} = {value}"


class ValueChecker:
    """Checks settings against variables already looked up, appending what is wrong to
    ``problems``."""

    def __init__(self, problems: list[Problem], models: Mapping[str, FmuModel],
                 connected: Collection[tuple[str, str]] = ()) -> None:
        """
        :param problems: where each problem found goes (shared with the structure checks).
        :param models: each component's FMU (its unit definitions), read when a value is checked.
        :param connected: the (component, variable) inputs that connections drive, read when a
            value is checked.
        """
        self.problems = problems
        self.models = models
        self.connected = connected

    def problem(self, message: str, line: int | None) -> None:
        self.problems.append(Problem(message, line))

    def value(self, component: str, variable: Variable, setting: Setting,
              during_run: bool) -> Assignment | None:
        """``setting`` checked against ``component``'s ``variable`` (looked up already)."""
        line = setting.line or setting.target.line
        allowed = variable.settable_during_run if during_run else variable.settable_at_start
        if variable.causality == "structuralParameter":
            self.problem(f"{setting.target} is a structural parameter: arrays take their shapes "
                         "from it, which the master fixes at the model description's start "
                         "values (it does not use FMI 3.0's configuration mode)", line)
            return None
        if not allowed:
            when = "during the run (only inputs and tunable parameters are)" if during_run \
                else "(only inputs and parameters are)"
            noun = variable.causality + (" variable" if variable.causality in ("independent", "local") else "")
            self.problem(f"{setting.target} is {with_article(variable.variability)} {noun} and "
                         f"cannot be set {when}", line)
            return None
        if (component, variable.name) in self.connected:
            if during_run:
                self.problem(f"{setting.target} is driven by a connection; setting it has no effect",
                             line)
                return None
            logger.warning("%s is driven by a connection, which replaces its start value at "
                           "initialization", setting.target)
        given = setting.value
        if variable.shape:
            empty = isinstance(given, ArrayValue) and not given.items and not variable.size
            if not isinstance(given, ArrayValue) or (given.shape != variable.shape and not empty):
                what = f"a list of shape {shape_text(given.shape)}" if isinstance(given, ArrayValue) \
                    else "not a list"
                self.problem(f"{setting.target} is an array of shape {shape_text(variable.shape)}; "
                             f"{given} is {what}: give {list_of(variable.shape)}", line)
                return None
            values = [self.scalar(name, component, variable, item, text, line) for name, item, text
                      in zip(variable.element_names(component), given.items, given.texts)]
            return None if None in values else Assignment(component, variable, tuple(values), line)
        if isinstance(given, ArrayValue):
            self.problem(f"{setting.target} is a scalar; {given} is a list", line)
            return None
        value = self.scalar(str(setting.target), component, variable, given, setting.text, line)
        return None if value is None else Assignment(component, variable, value, line)

    def scalar(self, target: str, component: str, variable: Variable, given: Quantity | str,
               text: str | None, line: int | None) -> float | int | bool | str | None:
        """One value (a scalar's, an array element's) checked against ``variable``'s type,
        unit and range, in the FMU's unit; None after reporting what is wrong."""
        if variable.kind == "Boolean":
            value = _boolean(given)
            if value is None:
                self.problem(f"{target} is a Boolean; {given} is not true, false, 1 or 0", line)
            return value
        if variable.kind == "String":
            if text is None:
                self.problem(f"{target} is a String; {given} is a number (quote it "
                             "to give it as text)", line)
            return text
        if variable.kind == "Binary":
            return self.binary(target, variable, given, text, line)
        items, item = dict(variable.items), (text or "").strip()
        try:
            value = items[item] if item in items else parse_quantity(given).to(
                variable.unit, self.models[component].unit_definitions)
        except UnitError as error:
            legal = f" (nor one of its items: {_items(variable)})" if items else ""
            self.problem(f"{target} = {given}: {error}{legal}", line)
            return None
        if variable.kind == "Real":
            value = float(value)
        if isinstance(value, float) and not math.isfinite(value):
            self.problem(f"{target} = {given} is not finite", line)
            return None
        if variable.type == "Float32" and not _fits_float32(value):
            self.problem(f"{target} = {shown(value)} is outside Float32's range "
                         f"(-{FLOAT32_MAX:g} to {FLOAT32_MAX:g}): the FMU would hold an infinity",
                         line)
            return None
        if variable.kind != "Real" and value != int(value):
            self.problem(f"{target} is {with_article(variable.type)}; {given} is not whole", line)
            return None
        if variable.kind != "Real":
            value = int(value)  # exactly: 64-bit integers do not fit a float
        if items and value not in items.values():
            self.problem(f"{target} = {value} is not an item of its enumeration type; "
                         f"its items: {_items(variable)}", line)
            return None
        unit = f" {variable.unit}" if variable.unit not in (None, "", "1") else ""  # "5 1" reads as two numbers
        if variable.minimum is not None and value < variable.minimum:
            self.problem(f"{target} = {shown(value)}{unit} is below its declared minimum "
                         f"{shown(variable.minimum)}{unit}", line)
            return None
        if variable.maximum is not None and value > variable.maximum:
            self.problem(f"{target} = {shown(value)}{unit} is above its declared maximum "
                         f"{shown(variable.maximum)}{unit}", line)
            return None
        return value

    def binary(self, target: str, variable: Variable, given: Quantity | str, text: str | None,
               line: int | None) -> bytes | None:
        """A Binary's bytes from hex text, ``0x`` then two digits a byte; None after reporting
        what is wrong (YAML reads an unquoted 0x1f as a number)."""
        digits = (text or "").strip()
        if not digits.lower().startswith(HEX_PREFIX):
            quoted = " (quote it: YAML reads an unquoted 0x... as a number)" if text is None else ""
            self.problem(f"{target} is a Binary; {given} is not hex text "
                         f"{HEX_PREFIX}0102ab...{quoted}", line)
            return None
        try:
            data = bytes.fromhex(digits[len(HEX_PREFIX):])
        except ValueError:
            self.problem(f"{target} is a Binary; {text!r} is not {HEX_PREFIX} followed by two hex "
                         "digits a byte", line)
            return None
        if variable.max_size is not None and len(data) > variable.max_size:
            self.problem(f"{target} = {text} is {len(data)} bytes, more than its declared "
                         f"maxSize {variable.max_size}", line)
            return None
        return data


def _fits_float32(value: float) -> bool:
    """Whether ``value`` rounds to a finite Float32 (up to half a unit in the last place above
    its largest)."""
    with np.errstate(over="ignore"):
        return bool(np.isfinite(np.float32(value)))


def shape_text(shape: tuple[int, ...]) -> str:
    """An array's shape as the messages and ``validate`` give it: ``3``, ``3x2``."""
    return "x".join(map(str, shape))


def list_of(shape: tuple[int, ...]) -> str:
    """What a value of an array of ``shape`` is written as."""
    if len(shape) == 1:
        return f"a list of {shape[0]} values"
    return f"nested lists of shape {shape_text(shape)} (rows first)"


def _items(variable: Variable) -> str:
    """An Enumeration's items as the scenario may give them: ``'Option 1' (1), ...``."""
    return ", ".join(f"'{name}' ({value})" for name, value in variable.items)


def with_article(noun: str) -> str:
    """``noun`` after "a" or "an"."""
    return f"{'an' if noun[0].lower() in 'aeiou' else 'a'} {noun}"


def _boolean(value: Quantity | str) -> bool | None:
    """A Boolean from true/false (YAML's or as text), or 1/0; else None."""
    if isinstance(value, str):
        return {"true": True, "false": False}.get(value.strip().lower())
    if value.unit is None and value.magnitude in (0.0, 1.0):
        return value.magnitude == 1.0
    return None
