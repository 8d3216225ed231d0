"""What ``orchestrate run`` writes: timeseries.csv as the run goes, then the plots and summary.json.

:func:`prepare_folder` makes the folder ready before the run and locks it for the run (a second
run into it is refused), removing an earlier run's files and writing a summary.json whose status
is ``running``. :class:`Recording` streams timeseries.csv in whole rows while the run goes (so
memory does not grow with the run; only what the summary plug-ins read is kept in memory). The
final summary.json replaces the first one, atomically, once everything else is written: a folder
whose summary says ``running`` is a run that was killed (SIGKILL, a power cut) or is still
going, and its CSV ends on a whole row.
"""

from __future__ import annotations

import fcntl
import json
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.locks import open_lock
from nacpg_cosim.orchestration.observers import CsvStream, TimeSeriesRecorder, read_csv_columns, replacing
from nacpg_cosim.orchestration.plots import FILES as PLOT_FILES
from nacpg_cosim.orchestration.plots import write_plots
from nacpg_cosim.orchestration.summaries import Plan, Summaries, file_patterns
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


class Recording:
    """What ``orchestrate run`` records of an execution (before it is initialized):
    ``columns`` streamed into ``folder``/timeseries.csv, and what the summary ``plans`` read
    streamed to their summarizers (:class:`~nacpg_cosim.orchestration.summaries.Summaries`,
    told ``animation_seconds``), so that memory does not grow with the run. :meth:`finish`
    writes the last rows and closes the file."""

    def __init__(self, execution, folder: Path, columns: list[str], plans: list[Plan],
                 animation_seconds: float | None = None) -> None:
        outputs = {f"{c}.{v.name}": (c, v) for c, v in execution.system.outputs}
        self.path = folder / "timeseries.csv"
        self._file = open(self.path, "wb", buffering=0)  # noqa: SIM115 (closed by finish)
        try:
            stream = CsvStream(self._file, [name for column in columns
                                            for name in outputs[column][1].element_names(outputs[column][0])])
        except BaseException:
            self._file.close()
            raise
        self.timeseries = execution.add_recorder([outputs[name] for name in columns], sink=stream)
        read = dict.fromkeys(name for plan in plans for name in plan.columns)
        self.summaries = Summaries(execution.system, plans, animation_seconds) if plans else None
        self.summary_inputs: TimeSeriesRecorder | None = execution.add_recorder(
            [outputs[name] for name in read if name in outputs], sink=self._summarize) if plans else None

    def _summarize(self, recorder: TimeSeriesRecorder) -> None:
        """Hand the summarizers the rows ``recorder`` holds, whole: a Ctrl-C meanwhile is raised after."""
        from nacpg_cosim.orchestration.execution import DeferredInterrupt

        with DeferredInterrupt() as deferred:
            self.summaries.add(recorder.arrays())
        if deferred.pending:
            raise KeyboardInterrupt

    def finish(self) -> None:
        """Write the rows still held and close timeseries.csv (also after a failed write);
        once."""
        if self._file.closed:
            return
        try:
            self.timeseries.flush()
        finally:
            self._file.close()
        if self.summary_inputs is not None:
            self.summary_inputs.flush()


def write_results(execution, folder: Path, recording: Recording, plans: list[Plan],
                  outcome: RunOutcome, total_wall: float, plugin_files: bool = True) -> dict:
    """Write the metrics, the plots, the plug-ins' files (``plugin_files``: the animations) and
    the summary, from the finished ``recording``, and return the summary; called once, after
    the run ended however it ended.

    After an interrupt, during the run or here, the summary is written at once (status
    ``interrupted``, with the metrics if they were done, and a note on what was left): a phase
    stops where it is, and keeps what is whole (each plot is whole or absent, an animation's GIF
    holds the frames drawn, its MP4 is removed)."""
    system = execution.system
    columns = recording.timeseries.names
    rows = recording.timeseries.rows_recorded
    metrics: dict = {}
    files: list[Path] = []
    phase = "metrics"
    try:
        metrics = recording.summaries.entries(outcome.notes) if recording.summaries else {}
        if outcome.status == "interrupted":
            outcome.notes.append("interrupted: the plots and animations were not written")
        else:
            phase = "plots"
            files += write_plots(read_csv_columns(recording.path, rows, PLOTTED_ROWS), folder) if rows > 1 else []
            if plugin_files and recording.summaries:
                phase = "animations"
                files += recording.summaries.write_files(folder, outcome.notes)
    except KeyboardInterrupt:
        outcome.status = "interrupted"
        outcome.notes.append(f"interrupted while writing the {phase}: the files listed are whole "
                             "(an animation's GIF ends where it was interrupted; its MP4 is not written)")
        patterns = PLOT_FILES + file_patterns([plan.plugin for plan in plans])
        files = sorted({path for pattern in patterns for path in folder.glob(pattern)})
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
        "files": ["timeseries.csv", *(p.name for p in files)],
    }
    from nacpg_cosim.orchestration.execution import DeferredInterrupt

    with DeferredInterrupt():  # a last Ctrl-C cannot leave the summary saying running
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


def lock_folder(folder: Path, run: str, option: str) -> IO[str]:
    """Create ``folder`` if missing and lock it for ``run`` (what runs, named to a second run,
    which is refused: ``option`` is how to give it another folder). Returns the lock, held until
    it is closed; raises ConfigError saying why the folder cannot be used (also when its lock
    file is a link or not a regular file: see :func:`open_lock`)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        lock = open_lock(folder / LOCK_FILE)
    except FileExistsError:
        raise ConfigError([Problem(f"the results folder {folder} is a file")]) from None
    except OSError as error:
        raise _unwritable(folder, error) from None
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        lock.truncate(0)
        lock.write(f"{run} (pid {os.getpid()}, started {_now()})\n")
        lock.flush()
    except BlockingIOError:
        running = lock.read().strip() or "another run"
        lock.close()
        raise ConfigError([Problem(f"the results folder {folder} is in use by {running}; wait for "
                                   f"it to end or give another folder ({option})")]) from None
    except OSError as error:
        lock.close()
        raise _unwritable(folder, error) from None
    return lock


def prepare_folder(folder: Path, run: str, patterns: tuple[str, ...] = ()) -> IO[str]:
    """Make ``folder`` ready for ``run`` (what runs, for a second run's message), before it
    starts: a folder, created if missing, in which a file can be written, locked for this run
    (:func:`lock_folder`), without the files of an earlier run (:data:`RUN_FILES` and those
    matching the summary plug-ins' ``patterns``; a warning names an earlier run that was killed),
    with a summary.json saying ``running``. Returns the lock, held until it is closed; raises
    ConfigError saying why the folder cannot be used."""
    lock = lock_folder(folder, run, "--results")
    try:
        unfinished = _unfinished(folder)
        if unfinished:
            logger.warning("the results folder %s holds a run that never finished, %s: it was "
                           "killed; its files are replaced", folder, unfinished)
        for name in RUN_FILES:
            (folder / name).unlink(missing_ok=True)
        for pattern in patterns:
            for path in folder.glob(pattern):
                path.unlink(missing_ok=True)
        _write_summary(folder, {"status": RUNNING, "run": run, "pid": os.getpid(),
                                "started": _now()})
    except OSError as error:
        lock.close()
        raise _unwritable(folder, error) from None
    return lock


def _now() -> str:
    return time.strftime("%Y-%m-%d %H:%M:%S")


def _unwritable(folder: Path, error: OSError) -> ConfigError:
    return ConfigError([Problem(f"the results folder {folder} cannot be written: "
                                f"{error.strerror or error}")])
