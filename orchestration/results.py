"""What ``orchestrate run`` writes: timeseries.csv, summary.json and the plots, all at the end.

:func:`prepare_folder` makes the folder ready before the run and locks it for the run (a second
run into it is refused), removing an earlier run's files;
summary.json is written last, and it and the CSV are written whole or not at all, so a folder
never holds a summary beside another run's CSV, nor a cut CSV.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.metrics import FISH_MODEL, METRIC_INPUTS, swimming_metrics
from nacpg_cosim.orchestration.observers import replacing, write_csv
from nacpg_cosim.orchestration.plots import FILES as PLOT_FILES
from nacpg_cosim.orchestration.plots import write_plots
from nacpg_cosim.orchestration.system import System

RUN_FILES = ("timeseries.csv", "summary.json", *PLOT_FILES)
"""Every file a run may write, removed from its folder before it starts."""
LOCK_FILE = ".orchestrate-run.lock"
"""In a results folder: locked (flock) by the run writing there, and naming it."""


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


def write_results(execution, folder: Path, columns: list[str], plans: list[FishPlan],
                  outcome: RunOutcome, total_wall: float) -> dict:
    """Write everything recorded so far and return the summary; called once, after the run
    ended however it ended."""
    system, recorder = execution.system, execution.recorder
    write_csv(recorder, folder / "timeseries.csv", columns)
    arrays = recorder.arrays()
    metrics = run_metrics(execution, plans, arrays, outcome.notes)
    plots = write_plots({k: arrays[k] for k in ["time", *columns]}, folder) \
        if len(recorder) > 1 else []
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
        "outputs": columns,
        "initialization_s": execution.initialization_time,
        "wall_time_s": execution.wall_time,
        "total_wall_time_s": total_wall,
        "real_time_factor": execution.real_time_factor if execution.step_count else None,
        "metrics": metrics,
        "notes": outcome.notes,
        "files": ["timeseries.csv", *(p.name for p in plots)],
    }
    with replacing(folder / "summary.json") as handle:
        handle.write(json.dumps(summary, indent=2) + "\n")
    return summary


def prepare_folder(folder: Path, run: str) -> IO[str]:
    """Make ``folder`` ready for ``run`` (what runs, for a second run's message), before it
    starts: a folder, created if missing, in which a file can be written, locked for this run,
    without the files of an earlier run. Returns the lock, held until it is closed; raises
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
        lock.truncate(0)
        lock.write(f"{run} (pid {os.getpid()}, started {time.strftime('%Y-%m-%d %H:%M:%S')})\n")
        lock.flush()
        for name in RUN_FILES:
            (folder / name).unlink(missing_ok=True)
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
