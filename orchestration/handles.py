"""Variables of a running execution looked up once, by name, then read and set without a lookup.

``execution.variable("fish.x")`` gives a :class:`VariableHandle`; ``execution.handles([...])`` a
:class:`VariableGroup` that reads several Real variables into one float64 array (the hot path of
a caller that samples the system every step). A name is checked when the handle is made: an
unknown one raises ConfigError naming it, with the closest names the FMU has.

A variable the master reads every step (a recorded output, a connection's source) is read from
the master's signals, as published at the end of its FMU's last step; any other straight from
its FMU through a port of its own. Setting a value checks it as ``Execution.set_values`` does
(causality, unit, type, declared range) and refuses a wrong one without setting anything.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.fmi import Port, Variable
from nacpg_cosim.orchestration.scenario_file import Setting, VariableRef, parse_value, parse_variable_ref
from nacpg_cosim.orchestration.values import shape_text

if TYPE_CHECKING:
    from nacpg_cosim.orchestration.execution import Execution

PYTHON_TYPES = {"Real": float, "Integer": int, "Boolean": bool, "String": str}
"""The Python type a handle gives for each kind of variable."""


class VariableHandle:
    """One variable of an :class:`~nacpg_cosim.orchestration.execution.Execution`: make it with
    ``execution.variable("component.variable")``; valid as long as the execution is open."""

    def __init__(self, execution: Execution, component: str, variable: Variable) -> None:
        if variable.kind not in PYTHON_TYPES:
            raise ConfigError([Problem(f"{component}.{variable.name} is a {variable.type}; "
                                       "handles read and set every type but Binary")])
        self.component = component
        self.variable = variable
        self.name = f"{component}.{variable.name}"
        """``component.variable``."""
        self._execution = execution
        self._instance = execution.instances[component]
        self._convert = PYTHON_TYPES[variable.kind]
        self.index: int | None = execution.algorithm.index.get((component, variable.name))
        """Where the master keeps its value in its signals, if it reads it every step."""
        self._port: Port | None = None
        if self.index is None:
            self._port = self._instance.port([variable.value_reference], np.zeros(variable.size),
                                             variable.type, [variable.size])

    @property
    def type(self) -> str:
        """The FMI type: ``Real``, ``Float64``, ``Int32``, ``Boolean``, ``String``, ..."""
        return self.variable.type

    def get(self) -> float | int | bool | str | np.ndarray:
        """The current value, in the variable's Python type; an array's as a numpy array of
        its shape (a copy)."""
        self._execution.require_open()
        variable = self.variable
        if self._port is None:
            if variable.shape:
                signals = self._execution.algorithm.signals
                return signals[self.index:self.index + variable.size].reshape(variable.shape).copy()
            return float(self._execution.algorithm.signals[self.index])
        self._instance.read_port(self._port)
        if variable.shape:
            return np.array([self._convert(v) for v in self._port.values]).reshape(variable.shape)
        return self._convert(self._port.values[0])

    def set(self, value: float | str) -> None:
        """Set the input or tunable parameter now: a number in the variable's unit, or text
        (``"12 deg"``); an array's as a (nested) list or a numpy array of its shape; checked
        first (ConfigError: nothing set)."""
        self._execution.set_handle_values([self], [value])

    def __repr__(self) -> str:
        return f"<VariableHandle {self.name} ({self.variable.type} {self.variable.causality})>"


class VariableGroup:
    """Real variables read together into one float64 array, in the order given: make it with
    ``execution.handles(["fish.x", "fish.y"])``."""

    def __init__(self, execution: Execution, handles: Sequence[VariableHandle]) -> None:
        problems = [Problem(f"{h.name} is {_a(h)}: a group reads float64 values, one per "
                            "variable; use execution.variable() for it")
                    for h in handles if h.variable.kind != "Real" or h.variable.shape]
        if problems:
            raise ConfigError(problems)
        self.handles = tuple(handles)
        self.names = tuple(h.name for h in self.handles)
        """``component.variable`` of each, in the order of the values."""
        self._execution = execution
        indices = [h.index for h in self.handles]
        self._indices = (np.array(indices, dtype=np.intp)
                         if None not in indices else None)
        """Where every value is in the signals, when the master reads them all every step."""

    def get(self, out: np.ndarray | None = None) -> np.ndarray:
        """The current values, into ``out`` if given (a float64 array of one per variable)."""
        if self._indices is None:
            values = [h.get() for h in self.handles]
            if out is None:
                return np.array(values, dtype=np.float64)
            out[:] = values
            return out
        self._execution.require_open()
        return self._execution.algorithm.signals.take(self._indices, out=out)

    def set(self, values: Sequence[float | str]) -> None:
        """Set them all now; every value is checked first and none is set if one is wrong."""
        if len(values) != len(self.handles):
            raise ConfigError([Problem(f"{len(values)} values for {len(self.handles)} variables "
                                       f"({', '.join(self.names)})")])
        self._execution.set_handle_values(self.handles, values)

    def __len__(self) -> int:
        return len(self.handles)


def _a(handle: VariableHandle) -> str:
    """``Integer``, ``a Float64 array of shape 3``: what a group cannot read."""
    shape = handle.variable.shape
    return f"a {handle.type} array of shape {shape_text(shape)}" if shape else handle.type


def parse_settings(values: Iterable[tuple[VariableRef | str, float | str]]) -> list[Setting]:
    """``(component.variable, value)`` pairs as the system checks them, the value a number in
    the variable's unit or text (``"12 deg"``); ConfigError lists every one that does not read."""
    settings, problems = [], []
    for target, raw in values:
        raw = raw.tolist() if isinstance(raw, np.ndarray) else raw
        try:
            ref = target if isinstance(target, VariableRef) else parse_variable_ref(target)
            settings.append(Setting(ref, parse_value(raw), text=raw if isinstance(raw, str) else None))
        except ValueError as error:
            problems.append(Problem(f"{target}: {error}"))
    if problems:
        raise ConfigError(problems)
    return settings
