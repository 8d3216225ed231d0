"""A scenario resolved against its FMUs: every file, name, causality, unit, range and step checked.

:func:`resolve` reads each FMU's model description (without extracting it) and collects every
problem before raising one :class:`~nacpg_cosim.orchestration.errors.ConfigError`, each with the line of the
scenario file it comes from.
"""

from __future__ import annotations

import dataclasses
import difflib
import logging
import math
import re
import weakref
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nacpg_cosim.orchestration.config import (
    ArrayValue,
    Scenario,
    Setting,
    VariableRef,
    parse_variable_ref,
    span_problem,
)
from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.fmu import (
    FLOAT32_MAX,
    HEX_PREFIX,
    INTEGER_RANGES,
    FmuModel,
    Variable,
    bundled_conflict,
    hex_text,
)
from nacpg_cosim.orchestration.units import Quantity, UnitError, dimensions_match, parse_quantity, shown

logger = logging.getLogger(__name__)

Locator = Callable[[str], "Path | None"]
"""The hook that finds the FMU of a component named rather than given by path (``fmu: NACPG``):
``locate(spec)`` returns the FMU's path for a name it knows (building it first if it must), None
for any other ``spec``, and raises LookupError saying why a name it knows has no FMU. A locator
may list the names it knows in a ``names`` attribute, for the message about an unknown one. The
master has none of its own: the project's CLI passes
:class:`nacpg_cosim.components.build.BuiltinLocator`."""

STEP_TOLERANCE = 1e-9
"""Relative tolerance when checking that times fall on the step grid."""
NEAR_MATCHES = 5
"""How many similar names an unknown variable's error suggests."""
FALLBACKS = {"start_time": 0.0}
"""The start time where neither the scenario nor any FMU gives one [s] (FMI's own default); a
step size and a stop time must come from one or the other."""
STAND_IN_STEP = 0.01
"""The step size the rest of the checks use while a missing one is reported [s]."""


_ELEMENT = re.compile(r"^(?P<array>.+)\[(?P<index>\s*\d+\s*(?:,\s*\d+\s*)*)\]$")
"""``name[i]`` or ``name[i,j,...]``: one element of an array, 0-based."""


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


@dataclass(frozen=True)
class ComponentSpec:
    name: str
    model: FmuModel
    decimation: int
    start: tuple[Assignment, ...]


@dataclass(frozen=True)
class Connection:
    """An output driving an input: a whole array one of the same shape, or with
    ``source_element`` one element of an output array a scalar input."""

    source: str
    source_variable: Variable
    target: str
    target_variable: Variable
    source_element: int | None = None
    """The element of the source array, row-major (0-based), if one element drives the input."""

    @property
    def source_name(self) -> str:
        """``component.variable``, or ``component.variable[i,j]`` for one element."""
        if self.source_element is None:
            return f"{self.source}.{self.source_variable.name}"
        return self.source_variable.element_names(self.source)[self.source_element]

    def source_positions(self) -> range:
        """The source's values (of its own) that drive the target's, in order."""
        if self.source_element is None:
            return range(self.source_variable.size)
        return range(self.source_element, self.source_element + 1)

    def __str__(self) -> str:
        return f"{self.source_name} -> {self.target}.{self.target_variable.name}"


@dataclass(frozen=True)
class TimedAssignments:
    """Values to set before the step numbered ``step`` (time = start + step * step_size)."""

    step: int
    assignments: tuple[Assignment, ...]


class LoadedModels:
    """The FMUs one check loaded, each extracted into a temporary folder on first use, and who
    holds them: a :class:`System` and every copy made of it with ``dataclasses.replace`` share
    one, each copy holding it once. The folders are deleted when the last holder closes (or is
    collected without closing), never while another copy may still instantiate them."""

    def __init__(self, models: Iterable[FmuModel] = ()) -> None:
        self._models = tuple(models)
        self.holders = 0
        """Systems holding these models and not closed."""

    def __iter__(self):
        return iter(self._models)

    def hold(self) -> Callable[[], None]:
        """Count one more holder; returns the release it calls once, when it closes."""
        self.holders += 1
        return self._release

    def _release(self) -> None:
        self.holders -= 1
        if self.holders == 0:
            for model in self._models:
                model.close()


@dataclass
class System:
    """Everything the master needs, checked."""

    scenario: Scenario
    components: dict[str, ComponentSpec]
    connections: tuple[Connection, ...]
    events: tuple[TimedAssignments, ...]
    outputs: tuple[tuple[str, Variable], ...]
    """(component, variable) pairs to record."""
    steps: int
    """Master steps from start_time to stop_time."""
    record_every: int
    """Master steps between recorded rows."""
    order: tuple[str, ...]
    """Components in stepping order (Gauss-Seidel; Jacobi ignores it)."""
    models: LoadedModels = field(default_factory=LoadedModels, repr=False, compare=False)
    """The FMUs loaded, shared with every copy of this system."""

    def __post_init__(self) -> None:
        self._release = weakref.finalize(self, self.models.hold())
        """Gives up this system's hold on :attr:`models` once: at :meth:`close`, or when it is
        collected without closing (a copy replaced it)."""

    @property
    def step_size(self) -> float:
        return self.scenario.step_size

    @property
    def start_time(self) -> float:
        return self.scenario.start_time

    @property
    def stop_time(self) -> float:
        """The time of the last master step's end: :meth:`time` of :attr:`steps`."""
        return self.time(self.steps)

    def time(self, step):
        """The time of master step ``step`` (a step number, or an array of them): integer steps
        from the start, so it never drifts; the one place a step's time is computed."""
        return self.scenario.start_time + step * self.scenario.step_size

    def variable(self, ref: VariableRef | str) -> tuple[str, Variable]:
        """Look up ``component.variable``; raises ConfigError if it does not exist."""
        checker = _Checker(self.scenario)
        checker.components = self.components
        found = checker.lookup(ref if isinstance(ref, VariableRef) else _ref(ref))
        if found is None:
            raise ConfigError(checker.problems)
        return found

    def assignments(self, settings: Iterable[Setting], during_run: bool = True) -> list[Assignment]:
        """Check values to set during a run (inputs and tunable parameters), or at the start
        (inputs and parameters)."""
        checker = self._checker()
        found = [a for s in settings if (a := checker.assignment(s, during_run))]
        if checker.problems:
            raise ConfigError(checker.problems)
        return found

    def checked_values(self, values: Iterable[tuple[str, Variable, Setting]],
                       during_run: bool = True) -> list[Assignment]:
        """:meth:`assignments` for variables already looked up: (component, variable, setting)
        triples, as handles hold them; ConfigError lists every value that is wrong."""
        checker = self._checker()
        found = [a for c, v, s in values if (a := checker.value(c, v, s, during_run))]
        if checker.problems:
            raise ConfigError(checker.problems)
        return found

    def _checker(self) -> _Checker:
        checker = _Checker(self.scenario)
        checker.components = self.components
        checker.connected = {(c.target, c.target_variable.name) for c in self.connections}
        return checker

    def close(self) -> None:
        """Give up this system's hold on its FMUs: the last system holding them (this one and
        its copies) deletes their extracted folders. Closing twice does nothing more."""
        self._release()


def _ref(text: str) -> VariableRef:
    try:
        return parse_variable_ref(text)
    except ValueError as error:
        raise ConfigError([Problem(str(error))]) from error


def _fits_float32(value: float) -> bool:
    """Whether ``value`` rounds to a finite Float32 (up to half a unit in the last place above
    its largest)."""
    with np.errstate(over="ignore"):
        return bool(np.isfinite(np.float32(value)))


def shape_text(shape: tuple[int, ...]) -> str:
    """An array's shape as the messages and ``validate`` give it: ``3``, ``3x2``."""
    return "x".join(map(str, shape))


def _shaped(name: object, shape: tuple[int, ...]) -> str:
    return f"{name} is an array of shape {shape_text(shape)}" if shape else f"{name} is a scalar"


def _list_of(shape: tuple[int, ...]) -> str:
    """What a value of an array of ``shape`` is written as."""
    if len(shape) == 1:
        return f"a list of {shape[0]} values"
    return f"nested lists of shape {shape_text(shape)} (rows first)"


def _items(variable: Variable) -> str:
    """An Enumeration's items as the scenario may give them: ``'Option 1' (1), ...``."""
    return ", ".join(f"'{name}' ({value})" for name, value in variable.items)


def _a(noun: str) -> str:
    return f"{'an' if noun[0].lower() in 'aeiou' else 'a'} {noun}"


def connection_problem(source: Variable, target: Variable) -> str | None:
    """Why an output of ``source``'s type cannot drive an input of ``target``'s, if it cannot:
    only without loss, between the same kinds (an Enumeration to an Enumeration, an integer
    to an integer type that holds its range, Float32 to Float32 or Float64, a Binary to a
    Binary that holds as many bytes)."""
    refusal = (f"{_a(source.type)} output cannot drive {_a(target.type)} input without loss "
               "(the master converts no values); connect ports of the same type")
    if source.kind != target.kind or (source.type == "Enumeration") != (target.type == "Enumeration"):
        return refusal
    if target.max_size is not None and (source.max_size is None or source.max_size > target.max_size):
        most = "any number of" if source.max_size is None else f"up to {source.max_size}"
        return (f"{source.name} may hold {most} bytes, more than {target.name}'s maxSize "
                f"{target.max_size}")
    if target.type == "Float32" and source.type != "Float32":
        return refusal
    if source.kind == "Integer" and source.type != "Enumeration":
        (low, high), (target_low, target_high) = INTEGER_RANGES[source.type], INTEGER_RANGES[target.type]
        if low < target_low or high > target_high:
            return refusal
    return None


def on_grid(time: float, start: float, step: float) -> int | None:
    """The step number of ``time``, or None if it is not a whole number of steps."""
    count = (time - start) / step
    nearest = round(count)
    return nearest if abs(count - nearest) <= STEP_TOLERANCE * max(1.0, abs(count)) else None


def _boolean(value: Quantity | str) -> bool | None:
    """A Boolean from true/false (YAML's or as text), or 1/0; else None."""
    if isinstance(value, str):
        return {"true": True, "false": False}.get(value.strip().lower())
    if value.unit is None and value.magnitude in (0.0, 1.0):
        return value.magnitude == 1.0
    return None


def fmu_path(spec: str, scenario: Scenario, locate: Locator | None = None) -> Path:
    """Where a component's FMU is: what ``locate`` finds for ``spec``, else a path relative to the
    scenario file.

    Raises ConfigError (one problem, without a line) if it cannot be found.
    """
    if locate is not None:
        try:
            found = locate(spec)
        except LookupError as error:
            raise ConfigError([Problem(str(error.args[0] if error.args else error))]) from error
        if found is not None:
            return Path(found)
    path = Path(spec).expanduser()
    if not path.is_absolute() and scenario.source is not None:
        path = scenario.source.parent / path
    if not path.is_file():
        raise ConfigError([Problem(f"FMU file not found: {path}{_name_hint(spec, locate)}")])
    return path


def _name_hint(spec: str, locate: Locator | None) -> str:
    """Why ``spec``, which is not a file, is not a component name either."""
    if spec.endswith(".fmu"):
        return ""
    if locate is None:
        return f"; '{spec}' is not a path to an FMU, and no locator of named components was given"
    names = getattr(locate, "names", ())
    return f"; not a built-in component either (known: {', '.join(names)})" if names else \
        "; not a component name the locator knows either"


class _Checker:
    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.problems: list[Problem] = []
        self.components: dict[str, ComponentSpec] = {}
        self.connected: set[tuple[str, str]] = set()
        self.stand_in = False
        """Whether a time stands in for one that could not be had (a problem already)."""

    def problem(self, message: str, line: int | None) -> None:
        self.problems.append(Problem(message, line))

    def lookup(self, ref: VariableRef) -> tuple[str, Variable] | None:
        component = self.components.get(ref.component)
        if component is None:
            known = ", ".join(self.components) or "none loaded"
            self.problem(f"unknown component '{ref.component}' in '{ref}' (components: {known})",
                         ref.line)
            return None
        variable = component.model.variables.get(ref.variable)
        if variable is None:
            near = difflib.get_close_matches(ref.variable, component.model.variables, n=NEAR_MATCHES)
            hint = f"; did you mean {', '.join(near)}?" if near else ""
            self.problem(f"{component.model.model_name} ({ref.component}) has no variable "
                         f"'{ref.variable}'{hint}", ref.line)
            return None
        return ref.component, variable

    def element(self, ref: VariableRef) -> tuple[str, Variable, int | None] | None:
        """:meth:`lookup`, also of one element of an array (``c.y[2]``, ``c.A[1,0]``, 0-based):
        the component, the variable and the element's position row-major (None: all of it)."""
        component = self.components.get(ref.component)
        match = _ELEMENT.match(ref.variable)
        array = component.model.variables.get(match["array"]) if component and match else None
        if array is None or ref.variable in component.model.variables:
            found = self.lookup(ref)
            return None if found is None else (*found, None)
        index = tuple(int(i) for i in match["index"].split(","))
        if not array.shape:
            self.problem(f"{ref}: {ref.component}.{array.name} is a scalar, not an array", ref.line)
            return None
        if len(index) != len(array.shape) or any(i >= n for i, n in zip(index, array.shape)):
            self.problem(f"{ref}: no such element; {ref.component}.{array.name} has shape "
                         f"{shape_text(array.shape)} (indices count from 0)", ref.line)
            return None
        return ref.component, array, int(np.ravel_multi_index(index, array.shape))

    def assignment(self, setting: Setting, during_run: bool) -> Assignment | None:
        found = self.element(setting.target)
        if found is not None and found[2] is not None:
            self.problem(f"{setting.target}: FMI sets an array whole, by its value reference; "
                         f"give all of {found[0]}.{found[1].name}, "
                         f"{_list_of(found[1].shape)}", setting.line or setting.target.line)
            return None
        return None if found is None else self.value(*found[:2], setting, during_run)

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
            self.problem(f"{setting.target} is {_a(variable.variability)} {noun} and "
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
                             f"{given} is {what}: give {_list_of(variable.shape)}", line)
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
                variable.unit, self.components[component].model.unit_definitions)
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
            self.problem(f"{target} is {_a(variable.type)}; {given} is not whole", line)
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

    def load_components(self, locate: Locator | None) -> list[FmuModel]:
        """Each component's FMU, read and extracted once for all the components that use it,
        but once per component for an FMU that can be instantiated only once per process (its
        own copy of the library has its own global state)."""
        shared: dict[Path, FmuModel] = {}
        loaded: list[FmuModel] = []
        for config in self.scenario.components:
            try:
                path = fmu_path(config.fmu, self.scenario, locate).resolve()
                model = shared.get(path)
                if model is None or model.once_per_process:
                    model = FmuModel(path)
                    shared.setdefault(path, model)
                    loaded.append(model)
            except ConfigError as error:
                for problem in error.problems:
                    self.problem(f"component '{config.name}': {problem.message}", config.line)
                continue
            missing = model.platform_problem()
            if missing:
                self.problem(f"component '{config.name}': {missing}", config.line)
            conflict = bundled_conflict(model, [spec.model for spec in self.components.values()])
            if conflict is not None:  # left out: it cannot be instantiated in this process
                self.problem(f"component '{config.name}': {conflict}", config.line)
                continue
            self.components[config.name] = ComponentSpec(config.name, model, config.decimation,
                                                         ())
        return loaded

    def default_experiment(self) -> None:
        """Fill in the start time, stop time and step size the scenario leaves out from the
        FMUs' DefaultExperiment, where those that give one agree (the start time 0 where none
        does); say which is missing otherwise."""
        scenario, found = self.scenario, {}
        for key, attribute in (("start_time", "startTime"), ("stop_time", "stopTime"),
                               ("step_size", "stepSize")):
            if getattr(scenario, key) is not None:
                continue
            declared = {name: spec.model.default_experiment[key]
                        for name, spec in self.components.items()
                        if key in spec.model.default_experiment}
            values = sorted(set(declared.values()))
            if len(values) == 1:
                found[key] = values[0]
                logger.info("%s %g s: the FMUs' DefaultExperiment %s", key, values[0], attribute)
            elif key in FALLBACKS and not declared:
                found[key] = FALLBACKS[key]
            else:
                given = (f"the FMUs' DefaultExperiment {attribute}s differ (" + ", ".join(
                    f"{name}: {value:g} s" for name, value in declared.items()) + ")") if declared \
                    else f"no component's FMU declares a DefaultExperiment {attribute}"
                if declared or len(self.components) == len(scenario.components):  # else: one unread
                    self.problem(f"no {key} is given: the scenario has none and {given}; give {key}",
                                 None)
                found[key] = {"stop_time": None, "step_size": STAND_IN_STEP}[key]
                self.stand_in = True
        if not found:
            return
        start = found.get("start_time", scenario.start_time)
        step = found.get("step_size", scenario.step_size)
        stop = found.get("stop_time", scenario.stop_time)
        span = span_problem(start, stop, step) if stop is not None else None
        if span:
            self.problem(f"{span} (with the FMUs' DefaultExperiment)", None)
        if stop is None or span:
            stop = start + step  # stand-ins, so that the rest can be checked
        self.scenario = dataclasses.replace(scenario, start_time=start, step_size=step, stop_time=stop)

    def steps_fit(self) -> None:
        """Each FMU's declared step divides its communication step."""
        if self.stand_in:
            return
        for config in self.scenario.components:
            spec = self.components.get(config.name)
            if spec is None or spec.model.default_step is None:
                continue
            model, step = spec.model, config.decimation * self.scenario.step_size
            if on_grid(step, 0.0, model.default_step) is None:
                self.problem(
                    f"component '{config.name}': {model.model_name} declares a "
                    f"{model.default_step:g} s step, which does not divide its communication "
                    f"step {step:g} s (step_size {self.scenario.step_size:g} s x decimation "
                    f"{config.decimation})", config.line)

    def connections(self) -> list[Connection]:
        found = []
        driven: dict[tuple[str, str], int | None] = {}
        for config in self.scenario.connections:
            source = self.element(config.source)
            target = self.element(config.target)
            if source is None or target is None:
                continue
            (s_comp, s_var, element), (t_comp, t_var, t_element) = source, target
            ok = self.shapes_fit(config, s_var, element, t_var, t_element)
            if s_var.causality != "output":
                self.problem(f"connection from {config.source}, which is {_a(s_var.causality)}, "
                             "not an output", config.line)
                ok = False
            if t_var.causality != "input":
                self.problem(f"connection to {config.target}, which is {_a(t_var.causality)}, "
                             "not an input", config.line)
                ok = False
            refused = connection_problem(s_var, t_var)
            if refused:
                self.problem(f"{config.source} -> {config.target}: {refused}", config.line)
                ok = False
            if not dimensions_match(s_var.unit, t_var.unit):
                self.problem(f"unit mismatch: {config.source} is in {s_var.unit} but "
                             f"{config.target} is in {t_var.unit}", config.line)
                ok = False
            key = (t_comp, t_var.name)
            if key in driven:
                where = f" (line {driven[key]})" if driven[key] else ""
                self.problem(f"{config.target} is already driven by another connection{where}",
                             config.line)
                ok = False
            driven[key] = config.line
            if ok:
                found.append(Connection(s_comp, s_var, t_comp, t_var, element))
        self.connected = set(driven)
        return found

    def shapes_fit(self, config, source: Variable, element: int | None, target: Variable,
                   target_element: int | None) -> bool:
        """Whether a connection's ends fit: an array drives a whole array of its shape, one
        element of it a scalar; reports why not."""
        if target_element is not None:
            self.problem(f"{config.source} -> {config.target}: an input array is set whole, by "
                         f"its value reference; connect an array of shape "
                         f"{shape_text(target.shape)} to all of {config.target.component}."
                         f"{target.name}", config.line)
            return False
        shape = () if element is not None else source.shape
        if shape == target.shape:
            return True
        hint = f"; connect one element, {config.source}[0] ..." if shape and not target.shape else ""
        self.problem(f"{config.source} -> {config.target}: {_shaped(config.source, shape)} but "
                     f"{_shaped(config.target, target.shape)}{hint}", config.line)
        return False

    def events(self, steps: int) -> list[TimedAssignments]:
        found = []
        scenario = self.scenario
        for event in scenario.events:
            step = on_grid(event.time, scenario.start_time, scenario.step_size)
            assignments = [a for s in event.settings if (a := self.assignment(s, True))]
            if step is None:
                self.problem(f"event at {event.time:g} s is not on the {scenario.step_size:g} s "
                             "step grid", event.line)
            elif step < 0:
                self.problem(f"event at {event.time:g} s is before start_time", event.line)
            elif step >= steps:
                logger.warning("event at %g s is at or after the stop time and never applies",
                               event.time)
            else:
                found.append(TimedAssignments(step, tuple(assignments)))
        return sorted(found, key=lambda e: e.step)

    def outputs(self) -> list[tuple[str, Variable]]:
        if self.scenario.outputs is None:  # every output
            return [(name, v) for name, spec in self.components.items() for v in spec.model.outputs()]
        found: list[tuple[str, Variable]] = []
        for ref in self.scenario.outputs:
            element = self.element(ref)
            if element is None:
                continue
            item = element[:2]
            if element[2] is not None:
                self.problem(f"{ref}: record the whole array {item[0]}.{item[1].name}: each of "
                             f"its elements is a column ({', '.join(item[1].element_names(item[0])[:2])} ...)",
                             ref.line)
            elif item not in found:
                found.append(item)
        return found

    def order(self) -> tuple[str, ...]:
        names = tuple(c.name for c in self.scenario.components)
        order = self.scenario.order
        if order is None:
            return names
        if sorted(order) != sorted(names):  # then the system steps them as listed, to be closed
            self.problem(f"order {list(order)} must name every component exactly once: "
                         f"{list(names)}", None)
            return names
        return order


def resolve(scenario: Scenario, locate: Locator | None = None) -> System:
    """Check ``scenario`` against its FMUs; raises ConfigError listing every problem.

    :param locate: finds the FMUs of components named rather than given by path (see
        :data:`Locator`); without one, every component must name an FMU file.
    """
    system, problems = check(scenario, locate)
    if problems:
        system.close()
        raise ConfigError(problems, str(scenario.source) if scenario.source else None)
    return system


def check(scenario: Scenario, locate: Locator | None = None) -> tuple[System, list[Problem]]:
    """Every problem of ``scenario``, and the system made of its valid parts (close it);
    ``locate`` as for :func:`resolve`."""
    checker = _Checker(scenario)
    models = checker.load_components(locate)
    checker.default_experiment()
    checker.steps_fit()
    scenario = checker.scenario
    steps = on_grid(scenario.stop_time, scenario.start_time, scenario.step_size)
    if steps is None:
        checker.problem(f"stop_time {scenario.stop_time:g} s is not a whole number of "
                        f"{scenario.step_size:g} s steps after start_time", None)
        steps = math.ceil((scenario.stop_time - scenario.start_time) / scenario.step_size)
    connections = checker.connections()
    components = {}
    for config in scenario.components:
        if config.name in checker.components:
            start = tuple(a for s in config.start if (a := checker.assignment(s, False)))
            components[config.name] = ComponentSpec(
                config.name, checker.components[config.name].model, config.decimation, start)
    events = checker.events(steps)
    outputs = checker.outputs()
    order = checker.order()
    record_every = 1
    if scenario.output_interval is not None:
        record_every = on_grid(scenario.output_interval, 0.0, scenario.step_size) or 0
        if record_every < 1:
            checker.problem(f"output_interval {scenario.output_interval:g} s is not a whole "
                            f"number of {scenario.step_size:g} s steps", None)
            record_every = 1
    system = System(scenario, components, tuple(connections), tuple(events), tuple(outputs),
                    steps, record_every, tuple(name for name in order if name in components),
                    LoadedModels(models))
    return system, checker.problems
