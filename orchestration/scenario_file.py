"""Scenario files: YAML in, frozen dataclasses out, every problem reported with its line.

This is the CLI boundary: nothing past it sees YAML. The format::

    name: paper-initial-gait
    stop_time: 20.0          # s (default: the FMUs' DefaultExperiment stopTime)
    step_size: 0.01          # s, the master step (default: the FMUs' DefaultExperiment stepSize)
    start_time: 0.0          # s (default: the FMUs' DefaultExperiment startTime, else 0)
    algorithm: jacobi        # or gauss-seidel
    order: [cpg, fish]       # Gauss-Seidel order (default: the order of `components`)
    components:
      cpg:
        fmu: NACPG           # a built-in component, or a path to any .fmu (relative to this file)
        start: {omega: 1 Hz, A_1: 10 deg}   # an FMI 3.0 array: a list, [1, 2 deg, 3]
        decimation: 1        # steps this FMU every `decimation` master steps
    connections:
      - cpg.theta_1 -> fish.theta_cmd_1
    events:
      - {at: 10.0, set: {cpg.A_4: 30 deg}}
    outputs: [cpg.theta_1, fish.x]   # leave out to record every output
    output_interval: 0.01    # s, a multiple of step_size (default: every step)
    results: results/paper-initial-gait   # relative to the working directory

or, on an SSP system (an .ssp or .ssd, relative to this file), events, outputs, start values and
times on top of its own::

    system: plant.ssp
    components:
      cpg: {start: {A_4: 20 deg}}   # start values only: the system gives the FMUs
"""

from __future__ import annotations

import dataclasses
import errno
import math
import os
import re
import stat
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.units import Quantity, UnitError, parse_quantity, starts_like_number

ALGORITHMS = ("jacobi", "gauss-seidel")
"""The values of a scenario's ``algorithm``: how the master couples its FMUs at each step (see
:mod:`nacpg_cosim.orchestration.algorithm`). "Algorithm" is this choice throughout the master;
"scheme" is only the NA-CPG's integration scheme (its ``scheme`` parameter, precise or paper)."""
MAX_STEPS = 10**9
"""Master steps a scenario may ask for: beyond, its step counts would not fit in memory."""
MAX_CYCLE = 10**5
"""The largest decimation cycle (the lcm of the decimations): the master plans every phase."""
MAX_ALIASED_NODES = 100
"""YAML nodes a scenario may reach again through aliases (a "billion laughs" file reaches 10^9)."""
MAX_DIMENSIONS = 32
"""The deepest nesting of a list value (an array of this many dimensions)."""
TIME_RESOLUTION_ULPS = 10**6
"""A step spans at least this many doubles of the run's times (a part in a million of a step at
the latest time): further from 0, the times would round, repeat and skip."""
MAX_SET_LIST = 100_000
"""Characters of a ``--set`` list value at most (a command line's, read before anything runs)."""
MAX_SCENARIO_BYTES = 16 * 2**20
"""A scenario file is read up to this size (16 MiB), and refused beyond."""
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_HEX = re.compile(r"^\s*0[xX][0-9a-fA-F]*\s*$")
"""Hex text, ``0x1f2e``: a Binary value (never a number: YAML reads unquoted 0x1f itself)."""
_CONNECTION = re.compile(r"^\s*(?P<source>\S+)\s*->\s*(?P<target>\S+)\s*$")


@dataclass(frozen=True)
class VariableRef:
    """``component.variable`` as written in the scenario."""

    component: str
    variable: str
    """The FMU variable's name; it may itself contain dots."""
    line: int | None = None

    def __str__(self) -> str:
        return f"{self.component}.{self.variable}"


@dataclass(frozen=True)
class ArrayValue:
    """A value for a whole FMI 3.0 array, as a YAML list (nested lists for several dimensions):
    each item read as a scalar value is, with its own optional unit (``[10 deg, 0.2 rad]``)."""

    shape: tuple[int, ...]
    items: tuple[Quantity | str, ...]
    """The items, row-major."""
    texts: tuple[str | None, ...]
    """Each item as written when it was text (see :attr:`Setting.text`)."""

    def __str__(self) -> str:
        def nested(items: list[str], shape: tuple[int, ...]) -> str:
            if len(shape) <= 1:
                return f"[{', '.join(items)}]"
            row = len(items) // shape[0] if shape[0] else 0
            return "[" + ", ".join(nested(items[i * row:(i + 1) * row], shape[1:])
                                   for i in range(shape[0])) + "]"
        return nested([str(item) for item in self.items], self.shape)


@dataclass(frozen=True)
class Setting:
    """A value for one variable: a start value, an event's action or a ``--set``."""

    target: VariableRef
    value: Quantity | str | ArrayValue
    """A number with an optional unit, text that does not read as one (String variables), or
    the items of an array."""
    line: int | None = None
    text: str | None = None
    """The value as written, when it was text: a String variable takes it as it is (a quoted
    ``'12'`` or an empty ``''`` in a scenario, any ``--set`` value)."""


@dataclass(frozen=True)
class ComponentConfig:
    name: str
    """The instance name that connections and outputs use."""
    fmu: str
    """A built-in component name or a path to an .fmu file."""
    start: tuple[Setting, ...] = ()
    """Start values, applied before initialization."""
    decimation: int = 1
    """The FMU steps every ``decimation`` master steps, with ``decimation * step_size``."""
    line: int | None = None


@dataclass(frozen=True)
class ConnectionConfig:
    source: VariableRef
    """An output."""
    target: VariableRef
    """An input."""
    line: int | None = None


@dataclass(frozen=True)
class EventConfig:
    time: float
    """When the values are set: before the step that starts at this time [s]."""
    settings: tuple[Setting, ...]
    line: int | None = None


@dataclass(frozen=True)
class Scenario:
    """One co-simulation experiment."""

    name: str
    stop_time: float | None
    """[s]; None: the FMUs' DefaultExperiment stopTime (:func:`nacpg_cosim.orchestration.system.resolve`
    fills it in, as it does ``step_size`` and ``start_time``)."""
    components: tuple[ComponentConfig, ...]
    step_size: float | None = None
    """The master step [s]."""
    start_time: float | None = None
    connections: tuple[ConnectionConfig, ...] = ()
    events: tuple[EventConfig, ...] = ()
    outputs: tuple[VariableRef, ...] | None = None
    """What to record; None records every output of every component."""
    output_interval: float | None = None
    """Record every this many seconds (a multiple of step_size); None records every step."""
    results: Path | None = None
    """Where ``orchestrate run`` writes, unless --results says otherwise."""
    algorithm: str = "jacobi"
    order: tuple[str, ...] | None = None
    """Gauss-Seidel order of the components; None keeps the order of ``components``."""
    source: Path | None = None
    """The scenario file, if it came from one; FMU paths are relative to its folder."""

    def with_overrides(self, stop_time: float | None = None, results: Path | None = None,
                       settings: Iterable[Setting] = ()) -> Scenario:
        """A copy with a new stop time, results folder and extra start values (``--set``)."""
        extra: dict[str, list[Setting]] = {}
        for setting in settings:
            extra.setdefault(setting.target.component, []).append(setting)
        components = tuple(
            dataclasses.replace(c, start=c.start + tuple(extra.get(c.name, ())))
            for c in self.components
        )
        return dataclasses.replace(
            self,
            stop_time=self.stop_time if stop_time is None else stop_time,
            results=self.results if results is None else results,
            components=components,
        )


@dataclass
class Located:
    """A YAML value and the 1-based line it starts on."""

    value: Any
    line: int


def _compose(text: str) -> Located:
    loader = None
    try:
        loader = yaml.SafeLoader(text)
        node = loader.get_single_node()
        problems: list[Problem] = []
        seen: set[int] = set()
        """The nodes converted so far; reaching one again is following an alias."""
        within: set[int] = set()
        """The nodes being converted: the path from the root."""
        again = 0

        def convert(node: yaml.Node, line: int | None = None) -> Located:
            """A mapping's values carry the line of their key; aliases may reach
            MAX_ALIASED_NODES nodes again in all, and never a node that contains them."""
            nonlocal again
            line = line or node.start_mark.line + 1
            if id(node) in within:
                raise ConfigError([Problem("a YAML alias refers to a node that contains it", line)])
            if id(node) in seen:
                again += 1
                if again > MAX_ALIASED_NODES:
                    raise ConfigError([Problem(f"YAML aliases reach more than {MAX_ALIASED_NODES} "
                                               "nodes again (the last one starts here); write "
                                               "the values out", line)])
            seen.add(id(node))
            within.add(id(node))
            try:
                return located(node, line)
            finally:
                within.discard(id(node))

        def located(node: yaml.Node, line: int) -> Located:
            if isinstance(node, yaml.MappingNode):
                mapping: dict[Any, Located] = {}
                for key_node, value_node in node.value:
                    key = construct(key_node)
                    if isinstance(key, list | dict | set):
                        problems.append(Problem(f"a key must be a name or a number, got a "
                                                f"YAML {key_node.id}",
                                                key_node.start_mark.line + 1))
                        continue
                    if key in mapping:
                        problems.append(Problem(f"duplicate key '{key}'",
                                                key_node.start_mark.line + 1))
                    mapping[key] = convert(value_node, key_node.start_mark.line + 1)
                return Located(mapping, line)
            if isinstance(node, yaml.SequenceNode):
                return Located([convert(item) for item in node.value], line)
            return Located(construct(node), line)

        def construct(node: yaml.Node) -> Any:
            try:
                return loader.construct_object(node, deep=True)
            except ValueError as error:  # an integer beyond Python's 4300 digits
                raise ConfigError([Problem(f"cannot read {node.value[:20]!r}...: {error}",
                                           node.start_mark.line + 1)]) from None

        document = convert(node) if node is not None else Located(None, 1)
    except RecursionError:
        raise ConfigError([Problem("the YAML is nested too deeply")]) from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        reason = " ".join(str(part) for part in (getattr(error, "context", None),
                                                 getattr(error, "problem", None)) if part)
        raise ConfigError([Problem(f"malformed YAML: {reason or error}",
                                   mark.line + 1 if mark else None)]) from error
    finally:
        if loader is not None:
            loader.dispose()
    if problems:
        raise ConfigError(problems)
    return document


def parse_variable_ref(text: Any, line: int | None = None) -> VariableRef:
    """``"component.variable"`` -> :class:`VariableRef`; raises ValueError."""
    if not isinstance(text, str) or "." not in text:
        raise ValueError(f"expected 'component.variable', got {text!r}")
    component, variable = text.strip().split(".", 1)
    if not _NAME.match(component) or not variable:
        raise ValueError(f"expected 'component.variable', got {text!r}")
    return VariableRef(component, variable, line)


def parse_assignment(text: str) -> Setting:
    """A ``--set`` argument, ``component.variable=VALUE`` with an optional unit; an array's
    VALUE is a YAML flow list, ``[1, 2 deg, 3]``."""
    name, sep, value = text.partition("=")
    if not sep or not value.strip():
        raise ValueError(f"expected component.variable=VALUE, got {text!r}")
    value = value.strip()
    if value.startswith("["):
        if len(value) > MAX_SET_LIST:
            raise ValueError(f"a list of {len(value):,} characters; at most {MAX_SET_LIST:,} (a scenario "
                             "file takes longer ones)")
        try:  # as a scenario's values are read: aliases and nesting bounded
            items = _plain(_compose(value).value)
        except ConfigError as error:
            reason = "; ".join(problem.message.removeprefix("malformed YAML: ") for problem in error.problems)
            raise ValueError(f"cannot read {value[:40]!r}{'...' if len(value) > 40 else ''} as a list: "
                             f"{reason}") from None
        return Setting(parse_variable_ref(name.strip()), parse_value(items))
    return Setting(parse_variable_ref(name.strip()), parse_value(value), text=value)


def parse_array(items: list) -> ArrayValue:
    """A nested list -> :class:`ArrayValue`: its shape (every row of a dimension as long as the
    others) and its items row-major; raises ValueError (or UnitError) naming what does not read."""
    def shape_of(node: Any, depth: int) -> tuple[int, ...]:
        if not isinstance(node, list):
            return ()
        if depth > MAX_DIMENSIONS:
            raise ValueError(f"a list nested more than {MAX_DIMENSIONS} deep")
        shapes = {shape_of(item, depth + 1) for item in node}
        if len(shapes) > 1:
            raise ValueError(f"a ragged list: its items {node!r} are not all lists of one shape")
        return (len(node), *(shapes.pop() if shapes else ()))

    def flat(node: Any) -> Iterable[Any]:
        if isinstance(node, list):
            for item in node:
                yield from flat(item)
        else:
            yield node

    shape = shape_of(items, 1)
    raw = list(flat(items))
    return ArrayValue(shape, tuple(parse_value(item) for item in raw),
                      tuple(item if isinstance(item, str) else None for item in raw))


def parse_value(raw: Any) -> Quantity | str | ArrayValue:
    """A number with an optional unit, ``true`` or ``false`` (YAML's, for a Boolean variable),
    hex text (``0x1f2e``, for a Binary variable), text that does not start like a number, or a
    (nested) list of those for an array.

    ``10 parsecs`` is an error (an unknown unit), ``paper`` and ``''`` are text for a String
    variable.
    """
    if isinstance(raw, list | tuple):
        return parse_array(list(raw))
    if isinstance(raw, bool):  # YAML's true and false, for a Boolean variable
        return str(raw).lower()
    if isinstance(raw, str) and _HEX.match(raw):  # a Binary variable's bytes
        return raw
    try:
        return parse_quantity(raw)
    except UnitError:
        if isinstance(raw, str) and not (raw.strip() and starts_like_number(raw)):
            return raw
        raise


class _Reader:
    """Collects problems while reading the YAML tree."""

    def __init__(self) -> None:
        self.problems: list[Problem] = []

    def problem(self, message: str, line: int | None) -> None:
        self.problems.append(Problem(message, line))

    def get(self, mapping: dict[str, Located], key: str, kind: Callable[[Any], Any],
            what: str, line: int, default: Any = None, required: bool = False) -> Any:
        if key not in mapping:
            if required:
                self.problem(f"missing required key '{key}' ({what})", line)
            return default
        item = mapping[key]
        try:
            return kind(item.value)
        except (TypeError, ValueError) as error:
            self.problem(f"'{key}': {error}", item.line)
            return default

    def mapping(self, item: Located | None, what: str) -> dict[str, Located]:
        if item is None:
            return {}
        if not isinstance(item.value, dict):
            self.problem(f"{what} must be a mapping", item.line)
            return {}
        return item.value

    def sequence(self, item: Located | None, what: str) -> list[Located]:
        if item is None:
            return []
        if not isinstance(item.value, list):
            self.problem(f"{what} must be a list", item.line)
            return []
        return item.value

    def unknown_keys(self, mapping: dict[str, Located], known: Iterable[str], what: str) -> None:
        for key, item in mapping.items():
            if key not in known:
                self.problem(f"unknown key '{key}' in {what}; known: {', '.join(known)}",
                             item.line)

    def settings(self, item: Located | None, what: str,
                 component: str | None = None) -> tuple[Setting, ...]:
        """``{name: value}``: variable names of ``component``, or ``component.variable``."""
        found = []
        for key, value in self.mapping(item, what).items():
            try:
                target = (VariableRef(component, str(key), value.line) if component
                          else parse_variable_ref(key, value.line))
                raw = _plain(value.value)
                found.append(Setting(target, parse_value(raw), value.line,
                                     raw if isinstance(raw, str) else None))
            except (ValueError, UnitError) as error:
                self.problem(f"{what}: {key}: {error}", value.line)
        return tuple(found)


def _plain(value: Any) -> Any:
    """A YAML value without the lines of its items (a list's)."""
    if isinstance(value, list):
        return [_plain(item.value if isinstance(item, Located) else item) for item in value]
    return value


def _positive_seconds(value: Any) -> float:
    """A duration above zero [s]: :func:`_seconds` of ``value``."""
    number = _seconds(value)
    if not number > 0.0:
        raise ValueError(f"must be positive, got {value!r}")
    return number


def _seconds(value: Any) -> float:
    """A time or duration in seconds from a number (taken as seconds) or a quantity with a time
    unit (``500 ms``); raises ValueError (a UnitError for a unit that is not one of time) naming the value."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise ValueError(f"expected a number, got {value!r}")
    number = float(parse_quantity(value).to("s"))
    if not math.isfinite(number):
        raise ValueError(f"must be a finite number, got {value!r}")
    return number


def _decimation(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_CYCLE:
        raise ValueError(f"must be a whole number >= 1 and <= {MAX_CYCLE}, got {value!r}")
    return value


def _name(value: Any) -> str:
    name = str(value)
    if not name.strip() or name.strip() == "." or "/" in name or "\\" in name or ".." in name \
            or not name.isprintable():
        raise ValueError(f"must be a file name without '/', '\\' or '..', neither '.' nor with "
                         f"control characters (results/<name> is its default folder), got {name!r}")
    return name


def span_problem(start_time: float | None, stop_time: float, step_size: float | None,
                 what: str = "stop_time") -> str | None:
    """What is wrong with running from ``start_time`` (None: 0, until the FMUs say) to
    ``stop_time`` in ``step_size`` steps (None: not known yet), if anything: ``what`` names the
    stop time (``--stop-time``)."""
    start_time = 0.0 if start_time is None else start_time
    if not math.isfinite(stop_time):
        return f"{what} {stop_time:g} is not a finite number"
    if stop_time <= start_time:
        return f"{what} {stop_time:g} must be after start_time {start_time:g}"
    if step_size is None:
        return None
    steps = (stop_time - start_time) / step_size
    if steps > MAX_STEPS:
        return (f"{what} {stop_time:g} is {steps:.3g} steps of {step_size:g} s after start_time "
                f"{start_time:g}; at most {MAX_STEPS:.0e} steps are allowed")
    name, latest = max(("start_time", start_time), (what, stop_time), key=lambda item: abs(item[1]))
    if step_size < TIME_RESOLUTION_ULPS * math.ulp(latest):
        return (f"{name} {latest:g} s: a double resolves {math.ulp(latest):g} s there, too coarse "
                f"for steps of {step_size:g} s (timestamps would repeat); start nearer 0, so that a "
                f"step is at least {TIME_RESOLUTION_ULPS:.0e} times the resolution")
    return None


TOP_KEYS = ("name", "system", "stop_time", "step_size", "start_time", "algorithm", "order", "components",
            "connections", "events", "outputs", "output_interval", "results")
COMPONENT_KEYS = ("fmu", "start", "decimation")
EVENT_KEYS = ("at", "set")


def parse_scenario(text: str, source: Path | None = None) -> Scenario:
    """Read a scenario from YAML text; raises :class:`ConfigError` listing every problem."""
    label = str(source) if source else None
    try:
        document = _compose(text)
    except ConfigError as error:
        raise ConfigError(error.problems, label) from None
    reader = _Reader()
    top = reader.mapping(document, "the scenario")
    if not top and not reader.problems:
        reader.problem("the scenario is empty", 1)
    reader.unknown_keys(top, TOP_KEYS, "the scenario")
    name = reader.get(top, "name", _name, "the scenario's name", 1,
                      default=source.stem if source else "scenario")
    before_times = len(reader.problems)
    stop_time, step_size, start_time = _times(reader, top)
    times_read = len(reader.problems) == before_times
    algorithm = _algorithm(reader, top)
    system = reader.get(top, "system", str, "an .ssp or .ssd file", 1)
    components, listed = _components(reader, top, system is not None)
    connections = _connections(reader, top)
    events = _events(reader, top)
    outputs = _outputs(reader, top)
    order = None
    if "order" in top:
        order = tuple(str(item.value) for item in reader.sequence(top["order"], "order"))
    results = reader.get(top, "results", Path, "a folder", 1)
    output_interval = reader.get(top, "output_interval", _positive_seconds, "seconds", 1)
    scenario = Scenario(name=name, stop_time=stop_time, components=components,
                        step_size=step_size, start_time=start_time, connections=connections,
                        events=events, outputs=outputs, output_interval=output_interval,
                        results=results, algorithm=algorithm, order=order, source=source)
    if system is not None:
        on_system = _on_system(reader, scenario, system, top["system"].line)
        scenario = on_system or scenario
        components = on_system.components if on_system else ()  # without the system, nothing to check
        listed = len(components)
    if reader.problems:
        # Checked against its FMUs too when nothing they depend on is missing: the times, and
        # every component (a connection to one left out would be a problem of its own).
        whole = times_read and components and len(components) == listed
        raise ConfigError(reader.problems, label, partial=scenario if whole else None)
    return scenario


def _times(reader: _Reader, top: dict[str, Located]) -> tuple[float | None, float | None, float | None]:
    """The stop time, step size and start time, each None if not given (or not readable); a
    span that cannot be run is a problem."""
    stop_time = reader.get(top, "stop_time", _seconds, "seconds", 1)
    step_size = reader.get(top, "step_size", _positive_seconds, "seconds", 1)
    start_time = reader.get(top, "start_time", _seconds, "seconds", 1)
    span = span_problem(start_time, stop_time, step_size) if stop_time is not None else None
    if span:
        reader.problem(span, top["stop_time"].line)
    return stop_time, step_size, start_time


def _algorithm(reader: _Reader, top: dict[str, Located]) -> str:
    """The scenario's algorithm, one of :data:`ALGORITHMS` (jacobi where it is not)."""
    algorithm = reader.get(top, "algorithm", str, "jacobi or gauss-seidel", 1, default="jacobi")
    if algorithm not in ALGORITHMS:
        reader.problem(f"algorithm '{algorithm}' is not one of {', '.join(ALGORITHMS)}",
                       top["algorithm"].line)
        return "jacobi"
    return algorithm


def _components(reader: _Reader, top: dict[str, Located],
                on_system: bool = False) -> tuple[tuple[ComponentConfig, ...], int]:
    """The components that read, and how many the file lists; ``on_system``: start values for
    the components of the scenario's ``system``."""
    components: list[ComponentConfig] = []
    components_node = top.get("components")
    if components_node is None and not on_system:
        reader.problem("missing required key 'components'", 1)
    component_nodes = reader.mapping(components_node, "components")
    for comp_name, comp_node in component_nodes.items():
        if not _NAME.match(str(comp_name)):
            reader.problem(f"component name '{comp_name}' is not an identifier", comp_node.line)
            continue
        body = reader.mapping(comp_node, f"component '{comp_name}'")
        reader.unknown_keys(body, ("start",) if on_system else COMPONENT_KEYS,
                            f"component '{comp_name}' (of the system)" if on_system else f"component '{comp_name}'")
        fmu = reader.get(body, "fmu", str, "a built-in name or a path", comp_node.line,
                         required=not on_system, default="" if on_system else None)
        start = reader.settings(body.get("start"), f"start of '{comp_name}'", str(comp_name))
        decimation = reader.get(body, "decimation", _decimation, "steps", comp_node.line,
                                default=1)
        cycle = math.lcm(decimation, *(c.decimation for c in components))
        if cycle > MAX_CYCLE:
            reader.problem(f"decimation {decimation} makes the cycle of the decimations "
                           f"{cycle}, more than {MAX_CYCLE}", body["decimation"].line)
        elif fmu is not None:
            components.append(ComponentConfig(str(comp_name), fmu, start, decimation,
                                              comp_node.line))
    return tuple(components), len(component_nodes)


def _on_system(reader: _Reader, scenario: Scenario, system: str, line: int) -> Scenario | None:
    """``scenario`` (a file naming a ``system``) on that SSP system: its components with the
    file's start values after their own, its connections and then the file's, its times where
    the file gives none; None if the system cannot be read (its problems are the ``system``
    line's)."""
    from nacpg_cosim.orchestration.ssp_import import load_ssp

    path = Path(system).expanduser()
    if not path.is_absolute() and scenario.source is not None:
        path = scenario.source.parent / path
    if path.suffix.lower() not in SSP_SUFFIXES:
        reader.problem(f"'system': {system} is not an .ssp or .ssd file", line)
        return None
    try:
        base = load_ssp(path)
    except ConfigError as error:
        for problem in error.problems:
            where = f" (line {problem.line} of its SSD)" if problem.line else ""
            reader.problem(f"system {system}: {problem.message}{where}", line)
        return None
    extra = {config.name: config for config in scenario.components}
    names = [c.name for c in base.components]
    for name, config in extra.items():
        if name not in names:
            reader.problem(f"component '{name}' is not one of the system's ({', '.join(names)})", config.line)
    components = tuple(dataclasses.replace(c, start=c.start + (extra[c.name].start if c.name in extra else ()))
                       for c in base.components)
    return dataclasses.replace(
        scenario, components=components, connections=base.connections + scenario.connections,
        **{key: getattr(base, key) for key in ("stop_time", "step_size", "start_time")
           if getattr(scenario, key) is None})


def _connections(reader: _Reader, top: dict[str, Located]) -> tuple[ConnectionConfig, ...]:
    connections = []
    for item in reader.sequence(top.get("connections"), "connections"):
        match = _CONNECTION.match(item.value) if isinstance(item.value, str) else None
        if match is None:
            reader.problem(f"a connection must read 'comp.output -> comp.input', got "
                           f"{item.value!r}", item.line)
            continue
        try:
            connections.append(ConnectionConfig(parse_variable_ref(match["source"], item.line),
                                                parse_variable_ref(match["target"], item.line),
                                                item.line))
        except ValueError as error:
            reader.problem(f"connection: {error}", item.line)
    return tuple(connections)


def _events(reader: _Reader, top: dict[str, Located]) -> tuple[EventConfig, ...]:
    events = []
    for item in reader.sequence(top.get("events"), "events"):
        body = reader.mapping(item, "an event")
        reader.unknown_keys(body, EVENT_KEYS, "an event")
        time = reader.get(body, "at", _seconds, "seconds", item.line, required=True)
        settings = reader.settings(body.get("set"), "event")
        if "set" not in body:
            reader.problem("missing required key 'set' in an event", item.line)
        if time is not None:
            events.append(EventConfig(time, settings, item.line))
    return tuple(events)


def _outputs(reader: _Reader, top: dict[str, Located]) -> tuple[VariableRef, ...] | None:
    """The variables to record; None (every output) if the file lists none."""
    if "outputs" not in top:
        return None
    outputs = []
    for item in reader.sequence(top["outputs"], "outputs"):
        try:
            outputs.append(parse_variable_ref(item.value, item.line))
        except ValueError as error:
            reader.problem(f"outputs: {error}", item.line)
    return tuple(outputs)


SSP_SUFFIXES = (".ssp", ".ssd")
"""The files read as an SSP system rather than as YAML."""


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario file, or an SSP system (an ``.ssp`` package or an ``.ssd``); raises
    :class:`ConfigError` listing every problem."""
    path = Path(path)
    if path.suffix.lower() in SSP_SUFFIXES:
        from nacpg_cosim.orchestration.ssp_import import load_ssp

        return load_ssp(path)
    try:
        data = read_file(path, MAX_SCENARIO_BYTES)
    except OSError as error:
        raise ConfigError([Problem(f"cannot read the scenario: {error.strerror}")],
                          str(path)) from error
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ConfigError([Problem(f"not UTF-8 text: byte 0x{data[error.start]:02x} at offset "
                                   f"{error.start}", data.count(b"\n", 0, error.start) + 1)],
                          str(path)) from None
    return parse_scenario(text, path)


def read_file(path: Path, limit: int) -> bytes:
    """A regular file's bytes, at most ``limit``; raises OSError (with a ``strerror`` saying
    why) for anything else: a FIFO, a device such as /dev/zero, a folder, a larger file."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)  # a FIFO would block the open
    with os.fdopen(fd, "rb") as handle:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            what = "a folder" if stat.S_ISDIR(mode) else "not a regular file"
            raise OSError(errno.EINVAL, f"it is {what} (a scenario is a YAML file)")
        data = handle.read(limit + 1)
    if len(data) > limit:
        raise OSError(errno.EFBIG, f"it is larger than {limit // 2**20} MiB")
    return data
