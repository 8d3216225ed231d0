"""Sweeps: one scenario run at many points of a parameter space, each point its own co-simulation.

``orchestrate sweep`` varies start values and parameters over a grid, uniform random samples or a
Latin hypercube, keeps the points that satisfy the constraints, and runs them on the
:class:`~nacpg_cosim.orchestration.engine.Engine`. A task is a batch of points; each worker loads the FMUs
once (:func:`~nacpg_cosim.orchestration.engine.worker_cache`) and resets them between points
(:meth:`Execution.reset <orchestration.execution.Execution.reset>` with the point's values as
start values). Rows are appended to ``sweep.csv`` as batches complete and sorted by point index
at the end; ``sweep.json`` holds the sweep's definition, so that a rerun into the same folder
runs only the points not done yet.

The points depend only on the definition (ranges, method, count, seed, constraints) and each
point's row only on its values: the table is the same whatever the number of workers and
whichever worker ran which point, but for the wall-time column.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import io
import itertools
import json
import logging
import math
import os
import re
import time as clock
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Protocol

import numpy as np

from nacpg_cosim.orchestration.engine import Engine, worker_cache
from nacpg_cosim.orchestration.errors import ConfigError, CosimError, Problem
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.fmi import instance_logger
from nacpg_cosim.orchestration.scenario_file import Scenario, Setting, VariableRef, parse_variable_ref
from nacpg_cosim.orchestration.summaries import Plan, SummaryPlugin, plan_summaries, summarize
from nacpg_cosim.orchestration.system import Locator, System, resolve
from nacpg_cosim.orchestration.units import Quantity, UnitError, dimensions_match, parse_quantity, starts_like_number

NOTHING_VARIED = "nothing is varied: give --vary comp.var=LOW..HIGH[:COUNT] at least once"
MAX_POINTS = 1_000_000
"""Points a sweep may have (a grid's product of counts, --random or --lhs N), checked before any
is made: a million points of a few axes are tens of MB, and days of runs."""
MAX_DRAWS = 1000
"""Random and LHS samples: at most this many times the requested count are drawn to find the
points that satisfy the constraints."""
NO_POINT_DRAWS = 100_000
"""... and no more than this many when none of them does."""
MAX_BATCH = 32
"""Points per task at the most: enough to make the scheduling of a task negligible."""
TASKS_PER_WORKER = 8
"""At least this many tasks per worker when there are enough points, to balance the load."""
TABLE, DEFINITION = "sweep.csv", "sweep.json"
FIXED_COLUMNS = ("index", "status", "message", "end_time")
WALL_COLUMN = "wall_time_s"
_COUNT = re.compile(r"^(?P<body>.*?):\s*(?P<count>\d+)\s*$")
_COMPARISON = re.compile(r"(<=|>=|<|>)")
_OPERAND = re.compile(r"^[A-Za-z_]\w*\.[^\s<>=!]+$")
CONSTRAINT_RTOL = 1e-12
"""Constraints hold values this close (relative) for equal: a few roundings, far below a grid's spacing."""
_COMPARE = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal}


# --- what the command line says ----------------------------------------------------------------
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


# --- checked against the system -----------------------------------------------------------------
@dataclass(frozen=True)
class Axis:
    """One varied variable, checked, in the FMU variable's own unit (SI for this project)."""

    name: str
    """``comp.var``"""
    unit: str | None
    low: float
    high: float
    grid: tuple[float, ...] = ()
    """Its values on a grid: the range's COUNT values, or the listed ones."""


def _check_axis(vary: Vary, system: System, method: str, problems: list[Problem]) -> Axis | None:
    where = f"--vary {vary.text}"
    found: list[float] = []
    for value in vary.values:
        try:
            found += [a.value for a in system.assignments([Setting(vary.target, value)], during_run=False)]
        except ConfigError as error:  # the first value's problem is the others' too, often
            problems += [Problem(f"{where}: {p.message}") for p in error.problems]
            break
    if len(found) != len(vary.values):
        return None
    variable = system.variable(vary.target)[1]
    if variable.kind != "Real":
        problems.append(Problem(f"{where}: {vary.target} is {variable.type}; sweeps vary Real variables"))
        return None
    if vary.is_range and not found[0] < found[1]:
        problems.append(Problem(f"{where}: the range is empty: its low end must be below its high end"))
        return None
    if method == "grid" and vary.is_range and not vary.count:
        problems.append(Problem(f"{where}: a grid needs a count of values, LOW..HIGH:COUNT (COUNT >= 1)"))
        return None
    if method != "grid" and not vary.is_range:
        problems.append(Problem(f"{where}: --{method} samples ranges LOW..HIGH, not lists of values"))
        return None
    if method != "grid" and vary.count is not None:
        problems.append(Problem(f"{where}: a count is for --grid; --{method} N draws N points"))
        return None
    if vary.count is not None and vary.count > MAX_POINTS:
        problems.append(Problem(f"{where}: {vary.count:,} values; a sweep has at most {MAX_POINTS:,} points"))
        return None
    grid = tuple(np.linspace(found[0], found[1], vary.count).tolist()) if vary.is_range and vary.count \
        else tuple(found)
    return Axis(str(vary.target), variable.unit, min(found), max(found), grid if method == "grid" else ())


@dataclass(frozen=True)
class CheckedConstraint:
    """A constraint with each operand an axis index or a number in that axis' unit."""

    operands: tuple[int | float, ...]
    operators: tuple[str, ...]

    def satisfied(self, points: np.ndarray) -> np.ndarray:
        """Which rows of ``points`` (one column per axis) satisfy it."""
        values = [points[:, o] if isinstance(o, int) else np.full(len(points), o) for o in self.operands]
        keep = np.ones(len(points), dtype=bool)
        for operator, left, right in zip(self.operators, values[:-1], values[1:]):
            keep &= compare(operator, left, right)
        return keep


def compare(operator: str, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """``left operator right``, with values within :data:`CONSTRAINT_RTOL` of each other equal:
    ``20 deg`` on a grid and in a constraint are converted to radians by different roundings."""
    equal = np.isclose(left, right, rtol=CONSTRAINT_RTOL, atol=0.0)
    if operator in ("<=", ">="):
        return _COMPARE[operator](left, right) | equal
    return _COMPARE[operator](left, right) & ~equal


def _check_constraint(constraint: Constraint, varies: Sequence[Vary], axes: Sequence[Axis | None],
                      system: System, problems: list[Problem]) -> CheckedConstraint | None:
    """Check ``constraint`` against the axes of ``varies`` (None for a --vary with problems: the
    constraints on it are not checked further)."""
    where = f"--constraint {constraint.text!r}"
    index = {str(vary.target): i for i, vary in enumerate(varies)}
    varied = [o for o in constraint.operands if isinstance(o, VariableRef)]
    unknown = [str(ref) for ref in varied if str(ref) not in index]
    for name in unknown:
        try:
            system.variable(name)
            problems.append(Problem(f"{where}: {name} is not varied (varied: {', '.join(index) or 'none'})"))
        except ConfigError as error:
            problems += [Problem(f"{where}: {p.message}") for p in error.problems]
    if unknown or any(axes[index[str(ref)]] is None for ref in varied):
        return None
    if not varied:
        problems.append(Problem(f"{where}: it names no varied variable"))
        return None
    unit = axes[index[str(varied[0])]].unit
    operands: list[int | float] = []
    for operand in constraint.operands:
        try:
            if isinstance(operand, Quantity):
                operands.append(operand.to(unit))
                continue
            other = axes[index[str(operand)]].unit
            if not dimensions_match(unit, other):
                raise UnitError(f"{operand} is in '{other}', {varied[0]} in '{unit}'")
            operands.append(index[str(operand)])
        except UnitError as error:
            problems.append(Problem(f"{where}: {error}"))
            return None
    return CheckedConstraint(tuple(operands), constraint.operators)


def _satisfied(points: np.ndarray, constraints: Sequence[CheckedConstraint]) -> np.ndarray:
    keep = np.ones(len(points), dtype=bool)
    for constraint in constraints:
        keep &= constraint.satisfied(points)
    return keep


def latin_hypercube(rng: np.random.Generator, count: int, dimensions: int) -> np.ndarray:
    """``count`` points in [0, 1)^dimensions, one in each of the ``count`` strata of every axis."""
    strata = rng.permuted(np.tile(np.arange(count), (dimensions, 1)), axis=1).T
    return (strata + rng.random((count, dimensions))) / count


def sample(axes: Sequence[Axis], method: str, count: int | None, seed: int,
           constraints: Sequence[CheckedConstraint] = ()) -> np.ndarray:
    """The sweep's points, one row per point, one column per axis.

    - grid: every combination of the axes' grid values (the first axis varies slowest), without
      those that violate a constraint;
    - random: uniform draws, in blocks of ``count`` from numpy's PCG64 seeded with ``seed``,
      keeping those that satisfy the constraints, in order, until there are ``count``;
    - lhs: the same with successive Latin hypercubes of ``count`` points; without constraints
      the points are exactly one Latin hypercube.

    Raises ConfigError if the constraints leave no point (or too few after MAX_DRAWS * count draws).
    """
    if method == "grid":
        mesh = np.meshgrid(*(np.asarray(axis.grid) for axis in axes), indexing="ij")
        points = np.stack([m.ravel() for m in mesh], axis=1)
        points = points[_satisfied(points, constraints)]
        if not len(points):
            raise ConfigError([Problem("no grid point satisfies the constraints")])
        return points
    rng = np.random.default_rng(seed)
    low, high = np.array([a.low for a in axes]), np.array([a.high for a in axes])
    kept, found = [], 0
    for _ in range(MAX_DRAWS):
        unit = latin_hypercube(rng, count, len(axes)) if method == "lhs" else rng.random((count, len(axes)))
        points = low + unit * (high - low)
        kept.append(points[_satisfied(points, constraints)])
        found += len(kept[-1])
        if found >= count:
            return np.concatenate(kept)[:count]
        if not found and len(kept) * count >= NO_POINT_DRAWS:
            break
    which = "no point" if not found else f"only {found} of {len(kept) * count} points"
    raise ConfigError([Problem(f"{which} drawn in the ranges satisfies the constraints; {count} are needed")])


# --- the definition and the table ---------------------------------------------------------------
def metric_columns(system: System, plans: Sequence[Plan]) -> list[str]:
    """The table's metric columns, the summary plug-ins' entries: ``<component>.<entry name>``
    (``<component>.<entry name>@10s`` for the window ending at 10 s when events cut the run
    into several)."""
    return list(metric_units(system, plans))


def metric_units(system: System, plans: Sequence[Plan]) -> dict[str, str | None]:
    """Each metric column (:func:`metric_columns`, in order) and its unit, if its plug-in gives one."""
    return {f"{plan.request.component}.{name}{suffix}": dict(getattr(plan.plugin, "entry_units", ())).get(name)
            for plan in plans for suffix in _window_suffixes(system) for name in plan.plugin.entry_names}


def _window_suffixes(system: System) -> list[str]:
    start, stop = system.start_time, system.stop_time
    ends = sorted({system.time(e.step) for e in system.events} - {start, stop}) + [stop]
    return [""] if len(ends) == 1 else [f"@{end:g}s" for end in ends]


def objectives(plans: Sequence[Plan], columns: Sequence[str]) -> tuple[str, str] | None:
    """The columns a Pareto front trades off, (maximized, minimized): those of the first plan
    whose plug-in names objectives (its mean speed and V_range for a fish), of the last window;
    None if no plug-in names any."""
    for plan in plans:
        if plan.plugin.objectives:
            return tuple(next(c for c in reversed(columns) if c.split("@")[0] == f"{plan.request.component}.{name}")
                         for name in plan.plugin.objectives)
    return None


@dataclass
class SweepTable:
    """``sweep.csv``: a header, then one whole line per point, appended as batches complete;
    a point found twice (two sweeps that shared the folder) is kept once, by :meth:`sort`."""

    path: Path
    header: list[str]
    points: int
    """How many points the sweep has: a row's index is below."""
    done: set[int] = field(default_factory=set)
    """Points already in the table."""

    def __post_init__(self) -> None:
        if self.path.exists():
            text = self.path.read_text(encoding="utf-8")
            whole = text[:text.rfind("\n") + 1]
            if whole != text:  # the last row was cut by a kill: it is run again
                self.path.write_text(whole, encoding="utf-8")
            problems, self.done = read_rows(self.path, whole, self.header, self.points)
            if problems:
                raise ConfigError(problems)
        if not self.path.exists() or not self.path.stat().st_size:
            self.path.write_text(_csv_line(self.header), encoding="utf-8")

    def append(self, rows: Iterable[Sequence[str]]) -> None:
        """Write whole rows, at once, and flush them to the system; a write that fails (a full
        disk) is cut back, so the table still ends on a whole row."""
        data = memoryview("".join(_csv_line(row) for row in rows).encode("utf-8"))
        with self.path.open("ab", buffering=0) as table:
            whole = table.seek(0, os.SEEK_END)
            try:
                while data:
                    data = data[table.write(data):]
            except BaseException:
                table.truncate(whole)
                raise

    def sort(self) -> None:
        """Rewrite the table sorted by point index, each point once (its first row), atomically:
        a kill leaves the old one."""
        rows = list(csv.reader(io.StringIO(self.path.read_text(encoding="utf-8"))))
        body = sorted({int(row[0]): row for row in reversed(rows[1:])}.items())
        temporary = self.path.with_suffix(".csv.tmp")
        temporary.write_text("".join(_csv_line(row) for row in [rows[0], *(row for _, row in body)]),
                             encoding="utf-8")
        os.replace(temporary, self.path)


def read_rows(path: Path, text: str, header: Sequence[str], points: int) -> tuple[list[Problem], set[int]]:
    """The problems of a table ``text`` (whole lines) read from ``path`` for a sweep of ``points``
    points with columns ``header``, each line's, and the points its rows hold."""
    problems: list[Problem] = []
    try:
        rows = list(csv.reader(io.StringIO(text)))
    except csv.Error as error:
        return [Problem(f"{path}: damaged ({error}); delete it to run the sweep again")], set()
    if rows and rows[0] != list(header):
        return [Problem(f"{path}: its columns are not this sweep's")], set()
    done: set[int] = set()
    for line, row in enumerate(rows[1:], start=2):
        index = row[0] if row else ""
        if len(row) != len(header) or not index.isdigit() or int(index) >= points:
            problems.append(Problem(f"{path} line {line}: not a row of this sweep ({len(row)} of {len(header)} "
                                    f"cells, index {index[:20]!r} of 0..{points - 1}); delete the line "
                                    "to run its point again"))
        else:
            done.add(int(index))
    return problems, done


def _csv_line(row: Sequence[str]) -> str:
    line = io.StringIO()
    csv.writer(line, lineterminator="\n").writerow(row)
    return line.getvalue()


def _cell(value: float | str | None) -> str:
    if value is None:
        return ""
    return repr(float(value)) if isinstance(value, float | int) else value.replace("\n", " | ")


# --- what runs on the workers -------------------------------------------------------------------
@dataclass(frozen=True)
class PointJob:
    """What a worker needs to run the points of one sweep; it keys the worker's cache."""

    scenario: Scenario
    """With the command line's --set and --stop-time, and an absolute ``source``."""
    locate: Locator | None
    """Finds named components' FMUs on the workers (picklable; absolute paths: workers may run elsewhere)."""
    names: tuple[str, ...]
    """The varied variables, in the order of a point's values."""
    plugins: tuple[SummaryPlugin, ...] = ()
    """The summary plug-ins whose entries are the table's metric columns."""


@dataclass(frozen=True)
class PointResult:
    index: int
    status: str
    """completed or failed."""
    message: str
    """The failure, or notes on metrics that could not be computed."""
    end_time: float | None
    metrics: dict[str, float]
    wall_time: float | None
    """Seconds the point took on its worker: reset, run and metrics (None if its worker died)."""


class _PointName(logging.Filter):
    """Prefixes the FMUs' log messages with the sweep point they come from: a worker runs many,
    and its log reaches the terminal without them."""

    def __init__(self, point: str) -> None:
        super().__init__()
        self.prefix = point.replace("%", "%%") + ": "

    def filter(self, record: logging.LogRecord) -> bool:
        record.msg = self.prefix + str(record.msg)
        return True


@contextlib.contextmanager
def naming_point(point: str, loggers: Sequence[logging.Logger]) -> Iterator[None]:
    """Within the block, what ``loggers`` log names ``point``."""
    name = _PointName(point)
    for logger in loggers:
        logger.addFilter(name)
    try:
        yield
    finally:
        for logger in loggers:
            logger.removeFilter(name)


class PointRunner:
    """A worker's execution of one sweep's scenario: loaded once, reset for each point, made
    again after a point that failed (its FMUs may not reset)."""

    def __init__(self, job: PointJob) -> None:
        self.job = job
        self.execution: Execution | None = None
        self.plans: list[Plan] = []
        self.suffixes: list[str] = []

    def _ready(self) -> Execution:
        if self.execution is None:
            system = resolve(self.job.scenario, self.job.locate)
            system, self.plans = plan_summaries(dataclasses.replace(system, outputs=()), self.job.plugins)
            self.suffixes = _window_suffixes(system)
            self.execution = Execution(system, owns_system=True)
            self.execution.initialize()
        return self.execution

    def run(self, index: int, values: Sequence[float]) -> PointResult:
        point = f"point #{index} ({', '.join(f'{n} = {v:.4g}' for n, v in zip(self.job.names, values))})"
        loggers = [instance_logger(component.name) for component in self.job.scenario.components]
        with naming_point(point, loggers):
            return self._run(index, values)

    def _run(self, index: int, values: Sequence[float]) -> PointResult:
        started = clock.perf_counter()
        try:
            execution = self._ready()
            started = clock.perf_counter()  # a worker's first point does not count the loading
            execution.reset(dict(zip(self.job.names, values)))
            execution.run()
        except CosimError as error:
            end_time = self.execution.time if self.execution is not None else None
            self.close()
            return PointResult(index, "failed", str(error), end_time, {}, clock.perf_counter() - started)
        notes: list[str] = []
        if execution.ended_by is not None:
            notes.append("component '{}' ended the simulation at t = {:g} s".format(*execution.ended_by))
        metrics = summarize(execution.system, self.plans, execution.recorder.arrays(), notes)
        flat = {f"{plan.request.component}.{name}{self._suffix(window)}": window[name] for plan in self.plans
                for window in metrics.get(plan.request.component, ()) for name in plan.plugin.entry_names
                if name in window}
        return PointResult(index, "completed", "; ".join(notes), execution.time, flat,
                           clock.perf_counter() - started)

    def _suffix(self, window: dict) -> str:
        return "" if len(self.suffixes) == 1 else f"@{window['to']:g}s"

    def close(self) -> None:
        if self.execution is not None:
            self.execution.close()
        self.execution = None


def run_batch(job: PointJob, batch: Sequence[tuple[int, tuple[float, ...]]]) -> list[PointResult]:
    """A task: run points on this worker's runner for ``job``."""
    runner = worker_cache(("sweep", job), lambda: PointRunner(job))
    return [runner.run(index, values) for index, values in batch]


# --- the sweep ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Sweep:
    """A checked sweep: its points, what the workers run and the definition that names it."""

    job: PointJob
    axes: tuple[Axis, ...]
    points: np.ndarray
    columns: tuple[str, ...]
    """The table's columns."""
    definition: dict
    """What ``sweep.json`` holds; the points follow from it."""
    objectives: tuple[str, str] | None = None
    """The columns the Pareto front trades off (:func:`objectives`), of the last window."""
    units: tuple[tuple[str, str], ...] = ()
    """``(column, unit)`` of the varied variables and metrics that have a unit."""

    def labelled(self, column: str) -> str:
        """``column [unit]``, or the bare column without a unit: a figure's label."""
        unit = dict(self.units).get(column)
        return f"{column} [{unit}]" if unit else column

    def shown(self, column: str, value: str) -> str:
        """A table cell as printed: ``0.297 m/s``, ``0.349 rad``, ``0.5``."""
        unit = dict(self.units).get(column)
        return f"{float(value):.4g} {unit}" if unit else f"{float(value):.4g}"

    def check_folder(self, folder: Path) -> list[Problem]:
        """A folder holding another sweep is refused (its results would be mixed with these), and
        so is a table whose rows are not this sweep's (every such line is named)."""
        path = folder / DEFINITION
        if path.exists():
            try:
                held = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as error:
                return [Problem(f"{path}: cannot read it ({error}); choose another --out")]
            differ = [k for k in sorted(set(held) | set(self.definition))
                      if k != "scenario" and held.get(k) != self.definition.get(k)] \
                if isinstance(held, dict) else ["all"]
            if differ:
                return [Problem(f"{folder} holds another sweep ({DEFINITION}: {', '.join(differ)} differ); "
                                f"choose another --out or delete it")]
        table = folder / TABLE
        try:
            text = table.read_text(encoding="utf-8")
        except (FileNotFoundError, NotADirectoryError):
            return []
        except (OSError, UnicodeDecodeError) as error:
            return [Problem(f"{table}: cannot read it ({error}); delete it to run the sweep again")]
        return read_rows(table, text[:text.rfind("\n") + 1], self.columns, len(self.points))[0]


def define_sweep(system: System, locate: Locator | None, varies: Sequence[Vary], method: str, count: int | None,
                 seed: int, constraints: Sequence[Constraint], settings: Sequence[str] = (),
                 plugins: Sequence[SummaryPlugin] = ()) -> Sweep:
    """Check the sweep against the resolved ``system`` (the scenario with --set and --stop-time)
    and draw its points; raises ConfigError listing every problem. ``locate`` finds named
    components' FMUs on the workers; the summary ``plugins`` give the metric columns."""
    problems: list[Problem] = []
    if not varies:
        problems.append(Problem(NOTHING_VARIED))
    repeated = [name for name, n in itertools.groupby(sorted(str(v.target) for v in varies)) if len(list(n)) > 1]
    problems += [Problem(f"{name} is varied more than once") for name in repeated]
    axes = [_check_axis(vary, system, method, problems) for vary in varies]
    size = math.prod(len(axis.grid) for axis in axes if axis) if method == "grid" else count or 0
    if size > MAX_POINTS:
        what = " x ".join(f"{len(axis.grid):,}" for axis in axes if axis) if method == "grid" else f"--{method}"
        problems.append(Problem(f"{size:,} points ({what}); a sweep has at most {MAX_POINTS:,} points: "
                                "split it into several sweeps"))
    checked = [_check_constraint(c, varies, axes, system, problems) for c in constraints]
    if problems or None in axes or None in checked:
        raise ConfigError(list(dict.fromkeys(problems)))
    points = sample(axes, method, count, seed, checked)
    _, plans = plan_summaries(system, plugins)
    columns = (FIXED_COLUMNS[0], *(a.name for a in axes), *FIXED_COLUMNS[1:], *metric_columns(system, plans),
               WALL_COLUMN)
    scenario = system.scenario
    source = scenario.source.resolve() if scenario.source else None
    definition = {
        "scenario": str(scenario.source),
        "scenario_sha256": hashlib.sha256(source.read_bytes()).hexdigest() if source else None,
        "set": list(settings), "stop_time": system.stop_time,
        "vary": [v.text for v in varies], "method": method, "count": count if method != "grid" else None,
        "seed": seed if method != "grid" else None, "constraints": [c.text for c in constraints],
        "points": len(points), "columns": list(columns),
    }
    job = PointJob(dataclasses.replace(scenario, source=source), locate, tuple(a.name for a in axes),
                   tuple(plugins))
    units = {**{axis.name: axis.unit for axis in axes}, **metric_units(system, plans)}
    return Sweep(job, tuple(axes), points, columns, definition, objectives(plans, columns),
                 tuple((column, unit) for column, unit in units.items() if unit))


def batch_size(points: int, workers: int) -> int:
    """Points per task: up to MAX_BATCH, with at least TASKS_PER_WORKER tasks per worker."""
    return max(1, min(MAX_BATCH, points // (max(workers, 1) * TASKS_PER_WORKER)))


@dataclass
class SweepReport:
    points: int
    ran: int = 0
    """Points run now (the others were done before)."""
    failed: int = 0
    """Points failed in the whole table."""
    wall_time: float = 0.0


class Progress(Protocol):
    """What :func:`run_sweep` reports to: a tqdm bar, or a test's hook."""

    def reset(self, total: int) -> None:
        """``total`` points are to run."""

    def update(self, n: int) -> None:
        """``n`` more are done (and in the table)."""


def run_sweep(sweep: Sweep, folder: Path, engine: Engine, progress: Progress | None = None) -> SweepReport:
    """Run the points not yet in ``folder``'s table on ``engine``; append their rows as batches
    complete; sort the table at the end, also when interrupted (KeyboardInterrupt, also from
    ``progress``). A point whose worker process dies on every attempt Dask makes is a failed row,
    and the sweep goes on."""
    started = clock.perf_counter()
    folder.mkdir(parents=True, exist_ok=True)
    (folder / DEFINITION).write_text(json.dumps(sweep.definition, indent=2) + "\n", encoding="utf-8")
    table = SweepTable(folder / TABLE, list(sweep.columns), len(sweep.points))
    todo = [i for i in range(len(sweep.points)) if i not in table.done]
    size = batch_size(len(todo), engine.workers)
    batches = [[(i, tuple(sweep.points[i].tolist())) for i in todo[k:k + size]] for k in range(0, len(todo), size)]
    report = SweepReport(len(sweep.points))
    if progress is not None:
        progress.reset(total=len(todo))
    lost: list[list[tuple[int, tuple[float, ...]]]] = []

    def given_up(batch: list[tuple[int, tuple[float, ...]]], error: Exception) -> list[PointResult]:
        """A batch whose workers died on every attempt: a point alone is a failed row; the points
        of a larger batch run again one by one, to find the ones that take a worker down."""
        if len(batch) > 1:
            lost.append(batch)
            return []
        return [PointResult(batch[0][0], "failed", f"its worker process died on every attempt ({error})",
                            None, {}, None)]

    try:
        while batches:
            for _, results in engine.map(partial(run_batch, sweep.job), batches, lost=given_up):
                table.append([_row(sweep, r) for r in results])
                report.ran += len(results)
                if progress is not None:
                    progress.update(len(results))
            batches = [[point] for batch in lost for point in batch]
            lost.clear()
    finally:
        table.sort()
        report.wall_time = clock.perf_counter() - started
    report.failed = sum(row["status"] == "failed" for row in read_table(folder / TABLE))
    return report


def _row(sweep: Sweep, result: PointResult) -> list[str]:
    cells = {"index": str(result.index), "status": result.status, "message": result.message,
             "end_time": result.end_time, WALL_COLUMN: result.wall_time,
             **dict(zip(sweep.job.names, sweep.points[result.index].tolist())), **result.metrics}
    return [_cell(cells.get(column)) for column in sweep.columns]


def read_table(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as table:
        return list(csv.DictReader(table))


def pareto_front(speed: np.ndarray, swing: np.ndarray) -> np.ndarray:
    """Which points are non-dominated: no other is at least as fast with at most as much swing
    and better in one of the two. Points with a NaN are not on the front."""
    front = np.zeros(len(speed), dtype=bool)
    valid = np.flatnonzero(np.isfinite(speed) & np.isfinite(swing))
    best, last = -np.inf, None
    for i in valid[np.lexsort((-speed[valid], swing[valid]))]:  # least swing first, fastest first
        if speed[i] > best or (last is not None and (speed[i], swing[i]) == (speed[last], swing[last])):
            front[i], best, last = True, speed[i], i
    return front


@dataclass
class Figures:
    """What :func:`write_figures` wrote, and the Pareto front's rows (sorted by the minimized objective)."""

    files: list[Path] = field(default_factory=list)
    front: list[dict[str, str]] = field(default_factory=list)
    objectives: tuple[str, str] | None = None
    """The maximized and the minimized column (a fish's mean speed and V_range)."""


def write_figures(sweep: Sweep, folder: Path) -> Figures:
    """sweep.png (the objectives, :attr:`Sweep.objectives`: a fish's mean speed and V_range, over
    the varied variables), pareto.png and pareto.csv (the non-dominated points); nothing without
    objectives."""
    from nacpg_cosim.orchestration.plots import pareto_plot, sweep_plot

    chosen = sweep.objectives
    written = Figures(objectives=chosen)
    if chosen is None:
        return written
    rows = read_table(folder / TABLE)
    points = np.array([[float(row[name]) for name in sweep.job.names] for row in rows])
    speed, swing = (np.array([float(row[c]) if row[c] else np.nan for row in rows]) for c in chosen)
    labels = [sweep.labelled(axis.name) for axis in sweep.axes]
    written.files.append(sweep_plot(folder / "sweep.png", labels, points,
                                    dict(zip(map(sweep.labelled, chosen), (speed, swing))),
                                    sweep.definition["method"] == "grid"))
    front = pareto_front(speed, swing)
    written.files.append(pareto_plot(folder / "pareto.png", tuple(map(sweep.labelled, chosen)), speed, swing,
                                     front))
    written.front = sorted((rows[i] for i in np.flatnonzero(front)), key=lambda row: float(row[chosen[1]]))
    with (folder / "pareto.csv").open("w", encoding="utf-8", newline="") as table:
        table.write("".join(_csv_line(row) for row in [sweep.columns, *([r[c] for c in sweep.columns]
                                                                          for r in written.front)]))
    written.files.append(folder / "pareto.csv")
    return written
