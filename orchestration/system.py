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
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.fmi import INTEGER_RANGES, FmuModel, Variable, bundled_conflict
from nacpg_cosim.orchestration.scenario_file import (
    Scenario,
    Setting,
    VariableRef,
    parse_variable_ref,
    span_problem,
)
from nacpg_cosim.orchestration.units import dimensions_match
from nacpg_cosim.orchestration.values import Assignment, ValueChecker, list_of, shape_text, with_article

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
        checker = _StructureChecker(self.scenario, self.components)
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
        found = [a for c, v, s in values if (a := checker.values.value(c, v, s, during_run))]
        if checker.problems:
            raise ConfigError(checker.problems)
        return found

    def _checker(self) -> _StructureChecker:
        return _StructureChecker(self.scenario, self.components,
                                 {(c.target, c.target_variable.name) for c in self.connections})

    def close(self) -> None:
        """Give up this system's hold on its FMUs: the last system holding them (this one and
        its copies) deletes their extracted folders. Closing twice does nothing more."""
        self._release()


def _ref(text: str) -> VariableRef:
    try:
        return parse_variable_ref(text)
    except ValueError as error:
        raise ConfigError([Problem(str(error))]) from error


def _shaped(name: object, shape: tuple[int, ...]) -> str:
    return f"{name} is an array of shape {shape_text(shape)}" if shape else f"{name} is a scalar"


def connection_problem(source: Variable, target: Variable) -> str | None:
    """Why an output of ``source``'s type cannot drive an input of ``target``'s, if it cannot:
    only without loss, between the same kinds (an Enumeration to an Enumeration, an integer
    to an integer type that holds its range, Float32 to Float32 or Float64, a Binary to a
    Binary that holds as many bytes)."""
    refusal = (f"{with_article(source.type)} output cannot drive {with_article(target.type)} input "
               "without loss (the master converts no values); connect ports of the same type")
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


class _StructureChecker:
    """The structure checks of a scenario against its FMUs (loading, DefaultExperiment, names,
    connections, events, outputs, order), collecting every problem; values go to its
    :attr:`values` checker, which reports into the same list."""

    def __init__(self, scenario: Scenario, components: Mapping[str, ComponentSpec] | None = None,
                 connected: Iterable[tuple[str, str]] = ()) -> None:
        """
        :param components: those loaded already (a resolved system's); else
            :meth:`load_components` loads them.
        :param connected: the (component, variable) inputs driven by connections, known already;
            else :meth:`connections` finds them.
        """
        self.scenario = scenario
        self.problems: list[Problem] = []
        self.components: dict[str, ComponentSpec] = dict(components or {})
        self.connected: set[tuple[str, str]] = set(connected)
        self.stand_in = False
        """Whether a time stands in for one that could not be had (a problem already)."""
        self.models = {name: spec.model for name, spec in self.components.items()}
        """Each component's FMU, as :attr:`values` reads them."""
        self.values = ValueChecker(self.problems, self.models, self.connected)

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
                         f"{list_of(found[1].shape)}", setting.line or setting.target.line)
            return None
        return None if found is None else self.values.value(*found[:2], setting, during_run)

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
            self.models[config.name] = model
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
                self.problem(f"connection from {config.source}, which is {with_article(s_var.causality)}, "
                             "not an output", config.line)
                ok = False
            if t_var.causality != "input":
                self.problem(f"connection to {config.target}, which is {with_article(t_var.causality)}, "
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
        self.connected.update(driven)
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
    checker = _StructureChecker(scenario)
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
