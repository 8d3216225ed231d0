"""The parameter space checked against the system: the axes, the constraints on them, and the
points drawn (a grid, uniform random samples or a Latin hypercube)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.scenario_file import Setting, VariableRef
from nacpg_cosim.orchestration.sweep.options import Constraint, Vary
from nacpg_cosim.orchestration.system import System
from nacpg_cosim.orchestration.units import Quantity, UnitError, dimensions_match

MAX_POINTS = 1_000_000
"""Points a sweep may have (a grid's product of counts, --random or --lhs N), checked before any
is made: a million points of a few axes are tens of MB, and days of runs."""
MAX_DRAWS = 1000
"""Random and LHS samples: at most this many times the requested count are drawn to find the
points that satisfy the constraints."""
NO_POINT_DRAWS = 100_000
"""... and no more than this many when none of them does."""
CONSTRAINT_RTOL = 1e-12
"""Constraints hold values this close (relative) for equal: a few roundings, far below a grid's spacing."""
_COMPARE = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal}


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


def check_axis(vary: Vary, system: System, method: str, problems: list[Problem]) -> Axis | None:
    """``vary`` checked against the system for ``method``, in the variable's unit; None, with its
    problems added to ``problems``, if it cannot be swept."""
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


def check_constraint(constraint: Constraint, varies: Sequence[Vary], axes: Sequence[Axis | None],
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
