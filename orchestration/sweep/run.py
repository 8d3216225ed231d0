"""The sweep: defined and checked (:func:`define_sweep`), run on the engine into its folder
(:func:`run_sweep`), and its figures and Pareto front (:func:`write_figures`)."""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import itertools
import json
import math
import time as clock
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Protocol

import numpy as np

from nacpg_cosim.orchestration.engine import Engine
from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.summaries import SummaryPlugin, plan_summaries
from nacpg_cosim.orchestration.sweep.options import NOTHING_VARIED, Constraint, Vary
from nacpg_cosim.orchestration.sweep.space import MAX_POINTS, Axis, check_axis, check_constraint, sample
from nacpg_cosim.orchestration.sweep.table import (
    DEFINITION,
    FIXED_COLUMNS,
    TABLE,
    WALL_COLUMN,
    SweepTable,
    cell,
    csv_line,
    metric_columns,
    metric_units,
    objectives,
    read_rows,
)
from nacpg_cosim.orchestration.sweep.workers import PointJob, PointResult, run_batch
from nacpg_cosim.orchestration.system import Locator, System

MAX_BATCH = 64
"""Points per task at the most: a task costs its worker a round trip to the scheduler (about 4.5 ms
here, half a point), so the fewer the better, short of leaving a worker idle at the end."""
MIN_BATCH = 4
"""Points per task at the least, but for the sweep's last points and for long points (below)."""
TASK_STEPS = 64_000
"""Master steps a task holds at the most (64 points of 10 s at 10 ms), however long the points:
what a lost worker or a Ctrl-C throws away of the points under way is bounded too."""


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
    point_steps: int = 0
    """Master steps a point runs: what bounds a task's points (:data:`TASK_STEPS`)."""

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
    axes = [check_axis(vary, system, method, problems) for vary in varies]
    size = math.prod(len(axis.grid) for axis in axes if axis) if method == "grid" else count or 0
    if size > MAX_POINTS:
        what = " x ".join(f"{len(axis.grid):,}" for axis in axes if axis) if method == "grid" else f"--{method}"
        problems.append(Problem(f"{size:,} points ({what}); a sweep has at most {MAX_POINTS:,} points: "
                                "split it into several sweeps"))
    checked = [check_constraint(c, varies, axes, system, problems) for c in constraints]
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
                 tuple((column, unit) for column, unit in units.items() if unit), system.steps)


def batches(todo: Sequence[int], workers: int, point_steps: int = 0) -> list[list[int]]:
    """``todo`` cut into tasks in order, each of a share of the points left (one in twice as many
    as there are workers), from MAX_BATCH down to MIN_BATCH: few tasks, and short ones at the end,
    so that the workers finish together (guided self-scheduling). Points of ``point_steps``
    master steps each fill a task up to :data:`TASK_STEPS` steps at the most (one point at least)."""
    largest = min(MAX_BATCH, max(1, TASK_STEPS // point_steps)) if point_steps > 0 else MAX_BATCH
    smallest = min(MIN_BATCH, largest)
    tasks, start, share = [], 0, 2 * max(workers, 1)
    while start < len(todo):
        size = min(largest, max(smallest, -(-(len(todo) - start) // share)))
        tasks.append(list(todo[start:start + size]))
        start += size
    return tasks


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
    tasks = [[(i, tuple(sweep.points[i].tolist())) for i in task]
             for task in batches(todo, engine.workers, sweep.point_steps)]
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
        while tasks:
            for _, results in engine.map(partial(run_batch, sweep.job), tasks, lost=given_up):
                table.append([_row(sweep, r) for r in results])
                report.ran += len(results)
                if progress is not None:
                    progress.update(len(results))
            tasks = [[point] for batch in lost for point in batch]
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
    return [cell(cells.get(column)) for column in sweep.columns]


def read_table(path: Path) -> list[dict[str, str]]:
    """The rows of a ``sweep.csv``, by column."""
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
        table.write("".join(csv_line(row) for row in [sweep.columns, *([r[c] for c in sweep.columns]
                                                                          for r in written.front)]))
    written.files.append(folder / "pareto.csv")
    return written
