"""What runs on the workers: a task is a batch of points of one sweep, run on the worker's
cached execution of its scenario, reset between points."""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import time as clock
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from nacpg_cosim.orchestration.engine import worker_cache
from nacpg_cosim.orchestration.errors import CosimError
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.fmi import Variable, instance_logger
from nacpg_cosim.orchestration.scenario_file import Scenario
from nacpg_cosim.orchestration.summaries import Plan, SummaryPlugin, plan_summaries, summarize
from nacpg_cosim.orchestration.sweep.table import window_suffixes
from nacpg_cosim.orchestration.system import Locator, resolve
from nacpg_cosim.orchestration.values import Assignment


@dataclass(frozen=True)
class PointJob:
    """What a worker needs to run the points of one sweep; it keys the worker's cache."""

    scenario: Scenario
    """With the command line's --set and --stop-time, and an absolute ``source``."""
    locate: Locator | None
    """Finds named components' FMUs on the workers (picklable; absolute paths: workers may run elsewhere)."""
    names: tuple[str, ...]
    """The varied variables, in the order of a point's values (in the variables' units, inside
    their declared ranges: :func:`~nacpg_cosim.orchestration.sweep.define_sweep` checked them)."""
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
        self.varied: list[tuple[str, Variable]] = []
        """The varied variables, looked up: a point's values are checked already, in their units."""

    def _ready(self) -> Execution:
        if self.execution is None:
            system = resolve(self.job.scenario, self.job.locate)
            system, self.plans = plan_summaries(dataclasses.replace(system, outputs=()), self.job.plugins)
            self.suffixes = window_suffixes(system)
            self.varied = [system.variable(name) for name in self.job.names]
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
            execution.restart([Assignment(c, v, value) for (c, v), value in zip(self.varied, values)])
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
