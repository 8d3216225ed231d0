"""What ``orchestrate run`` writes: timeseries.csv as the run goes, then the plots and summary.json.

:func:`prepare_folder` makes the folder ready before the run and locks it for the run (a second
run into it is refused), removing an earlier run's files and writing a summary.json whose status
is ``running``. :class:`Recording` streams timeseries.csv in whole rows while the run goes (so
memory does not grow with the run; only what the swimming metrics read is kept in memory). The
final summary.json replaces the first one, atomically, once everything else is written: a folder
whose summary says ``running`` is a run that was killed (SIGKILL, a power cut) or is still
going, and its CSV ends on a whole row.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.metrics import FISH_MODEL, METRIC_INPUTS, swimming_metrics
from nacpg_cosim.orchestration.observers import CsvStream, TimeSeriesRecorder, read_csv_columns, replacing
from nacpg_cosim.orchestration.plots import FILES as PLOT_FILES
from nacpg_cosim.orchestration.plots import write_plots
from nacpg_cosim.orchestration.system import System

RUN_FILES = ("timeseries.csv", "summary.json", *PLOT_FILES)
"""Every file a run may write, removed from its folder before it starts."""
LOCK_FILE = ".orchestrate-run.lock"
"""In a results folder: locked (flock) by the run writing there, and naming it."""
RUNNING = "running"
"""summary.json's status from the start of a run until its end."""
PLOTTED_ROWS = 4_000
"""Rows of timeseries.csv the plots read at most (evenly spaced)."""

logger = logging.getLogger(__name__)


@dataclass
class RunOutcome:
    """How a run ended, for summary.json."""

    status: str = "completed"
    """completed, failed or interrupted."""
    failure: dict | None = None
    """The failing FMU call: component, time, function, status, log lines, message."""
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class FishPlan:
    """What the swimming metrics of one fish component need."""

    component: str
    omega: str | None
    """The recorded ``driver.omega`` of the component that drives the fish, if any."""
    parameters: dict[str, float]
    """The fish's real parameter start values."""


def plan_metrics(system: System) -> tuple[System, list[FishPlan]]:
    """The system recording, besides its outputs, what each fish's metrics read."""
    outputs = list(system.outputs)
    plans = []
    for name, spec in system.components.items():
        if spec.model.model_name != FISH_MODEL:
            continue
        variables = spec.model.variables
        outputs += [(name, variables[v]) for v in METRIC_INPUTS if v in variables]
        omega = None
        for connection in system.connections:
            driver = system.components[connection.source].model.variables
            if connection.target == name and "omega" in driver:
                outputs.append((connection.source, driver["omega"]))
                omega = f"{connection.source}.omega"
                break
        parameters = {a.variable.name: a.value for a in spec.start
                      if a.variable.causality == "parameter" and isinstance(a.value, float)}
        plans.append(FishPlan(name, omega, parameters))
    return dataclasses.replace(system, outputs=tuple(dict.fromkeys(outputs))), plans


def run_metrics(execution, plans: list[FishPlan], arrays: dict, notes: list[str]) -> dict:
    """The swimming metrics of every fish, ``{component: [window, ...]}``, from the recorded
    ``arrays``; what is missing is added to ``notes``."""
    system = execution.system
    event_times = [system.start_time + e.step * system.step_size for e in system.events]
    metrics = {}
    for plan in plans:
        metrics[plan.component], found = swimming_metrics(
            arrays, plan.component, plan.omega, event_times, plan.parameters)
        notes.extend(f"{plan.component}: {note}" for note in found)
    return metrics


class Recording:
    """What ``orchestrate run`` records of an execution (before it is initialized):
    ``columns`` streamed into ``folder``/timeseries.csv, and in memory what the metrics of
    ``plans`` read. :meth:`finish` writes the last rows and closes the file."""

    def __init__(self, execution, folder: Path, columns: list[str], plans: list[FishPlan]) -> None:
        outputs = {f"{c}.{v.name}": (c, v) for c, v in execution.system.outputs}
        self.path = folder / "timeseries.csv"
        self._file = open(self.path, "wb", buffering=0)  # noqa: SIM115 (closed by finish)
        try:
            stream = CsvStream(self._file, columns)
        except BaseException:
            self._file.close()
            raise
        self.timeseries = execution.add_recorder([outputs[name] for name in columns], sink=stream)
        read = dict.fromkeys([*(f"{plan.component}.{name}" for plan in plans for name in METRIC_INPUTS),
                              *(plan.omega for plan in plans if plan.omega)])
        self.metric_inputs: TimeSeriesRecorder | None = execution.add_recorder(
            [outputs[name] for name in read if name in outputs]) if plans else None

    def finish(self) -> None:
        """Write the rows still held and close timeseries.csv (also after a failed write);
        once."""
        if self._file.closed:
            return
        try:
            self.timeseries.flush()
        finally:
            self._file.close()


def write_results(execution, folder: Path, recording: Recording, plans: list[FishPlan],
                  outcome: RunOutcome, total_wall: float) -> dict:
    """Write the plots and the summary, from the finished ``recording``, and return the
    summary; called once, after the run ended however it ended."""
    system = execution.system
    columns = recording.timeseries.names
    rows = recording.timeseries.rows_recorded
    arrays = recording.metric_inputs.arrays() if recording.metric_inputs else {}
    metrics = run_metrics(execution, plans, arrays, outcome.notes)
    plots = write_plots(read_csv_columns(recording.path, rows, PLOTTED_ROWS), folder) if rows > 1 else []
    summary = {
        "scenario": system.scenario.name,
        "source": str(system.scenario.source) if system.scenario.source else None,
        "status": outcome.status,
        "failure": outcome.failure,
        "start_time": system.start_time,
        "stop_time": execution.stop_time,
        "end_time": execution.time,
        "step_size": system.step_size,
        "steps": execution.step_count,
        "algorithm": system.scenario.algorithm,
        "components": {name: spec.model.model_name for name, spec in system.components.items()},
        "outputs": list(columns),
        "initialization_s": execution.initialization_time,
        "wall_time_s": execution.wall_time,
        "total_wall_time_s": total_wall,
        "real_time_factor": execution.real_time_factor if execution.step_count else None,
        "metrics": metrics,
        "notes": outcome.notes,
        "files": ["timeseries.csv", *(p.name for p in plots)],
    }
    _write_summary(folder, summary)
    return summary


def mark_ended(folder: Path, system: System, status: str, note: str) -> None:
    """After a run that never started or whose results could not be written whole: replace
    the ``running`` summary with one saying ``status`` and why, if it can still be written."""
    try:
        _write_summary(folder, {"scenario": system.scenario.name, "status": status, "notes": [note],
                                "files": ["timeseries.csv"]})
    except (OSError, KeyboardInterrupt):
        logger.warning("%s/summary.json could not be replaced: it still says running", folder)


def _write_summary(folder: Path, summary: dict) -> None:
    with replacing(folder / "summary.json") as handle:
        handle.write(json.dumps(summary, indent=2) + "\n")


def _unfinished(folder: Path) -> str | None:
    """What an earlier run left unfinished in ``folder``, if its summary says ``running``."""
    try:
        earlier = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(earlier, dict) or earlier.get("status") != RUNNING:
        return None
    return f"{earlier.get('run', 'a run')} (pid {earlier.get('pid')}, started {earlier.get('started')})"


def prepare_folder(folder: Path, run: str) -> IO[str]:
    """Make ``folder`` ready for ``run`` (what runs, for a second run's message), before it
    starts: a folder, created if missing, in which a file can be written, locked for this run,
    without the files of an earlier run (a warning names an earlier one that was killed), with
    a summary.json saying ``running``. Returns the lock, held until it is closed; raises
    ConfigError saying why the folder cannot be used."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        lock = open(folder / LOCK_FILE, "a+")
    except FileExistsError:
        raise ConfigError([Problem(f"the results folder {folder} is a file")]) from None
    except OSError as error:
        raise _unwritable(folder, error) from None
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        started = time.strftime('%Y-%m-%d %H:%M:%S')
        lock.truncate(0)
        lock.write(f"{run} (pid {os.getpid()}, started {started})\n")
        lock.flush()
        unfinished = _unfinished(folder)
        if unfinished:
            logger.warning("the results folder %s holds a run that never finished, %s: it was "
                           "killed; its files are replaced", folder, unfinished)
        for name in RUN_FILES:
            (folder / name).unlink(missing_ok=True)
        _write_summary(folder, {"status": RUNNING, "run": run, "pid": os.getpid(), "started": started})
    except BlockingIOError:
        lock.seek(0)
        running = lock.read().strip() or "another run"
        lock.close()
        raise ConfigError([Problem(f"the results folder {folder} is in use by {running}; wait for "
                                   "it to end or give another folder (--results)")]) from None
    except OSError as error:
        lock.close()
        raise _unwritable(folder, error) from None
    return lock


def _unwritable(folder: Path, error: OSError) -> ConfigError:
    return ConfigError([Problem(f"the results folder {folder} cannot be written: "
                                f"{error.strerror or error}")])


def metric_lines(summary: dict) -> list[str]:
    """One line per measured window: ``fish 5-10 s: 0.297 m/s, V_range 0.125 m/s``."""
    return [f"{component} {w['from']:g}-{w['to']:g} s: {w['mean_speed']:.3f} m/s, "
            f"V_range {w['lateral_velocity_swing']:.3f} m/s"
            for component, windows in summary["metrics"].items() for w in windows]
