"""The fish's summary plug-in for the orchestrator: swimming metrics per window, and the animation.

:class:`SwimSummary` is found by ``orchestrate`` through the entry-point group
``nacpg_cosim.summaries`` (see ``nacpg_cosim.orchestration.summaries``). It applies to every
component whose model is :data:`MODEL_NAME` and asks for the outputs the metrics and the
animation read (:data:`RECORDED`), and for the ``omega`` of the component connected to the fish's
inputs, which sets the gait period, whatever the scenario records.

The run is cut at its event times into windows of constant commands; each window skips its first
:data:`SETTLE` seconds (the transition) and is measured over whole gait periods, the period being
2 pi / omega at the window's end. ``fish.metrics`` defines each metric once;
``fish.simulation.summarize_arrays`` computes them all from a window's arrays (the RL env), and
:class:`fish.streaming.RunningWindow` the same figures as the rows come (here: memory bounded
by a gait period, whatever the run's length). The Strouhal number places the fin's trailing
edge from the head pose and joint angles. The animation shows the run's last
:data:`ANIMATION_SECONDS`, so only those (and a few seconds before) are kept for it.

Where other plug-ins mark places on the fish (``RunInfo.markers``: the heading controller's
waypoints), the head's path of the whole run is kept too, decimated to a bounded number of points
(:class:`fish.streaming.DecimatedTrack`): the animation draws it with the markers in a course map
in a corner, and :data:`COURSE_FIGURE`.png shows it from above.

This module needs numpy and scipy only; the animation (PIL) and the course figure (matplotlib)
are imported when written.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import parameters, streaming
from .streaming import DecimatedTrack, RunningWindow

MODEL_NAME = "RoboticFish"
"""The model name of the fish FMUs, whatever their flavour."""
RECORDED = ("x", "y", "psi", "vx", "vy", "r", "energy", "theta_1", "theta_2", "theta_3", "theta_4")
"""The fish outputs the metrics and the animation read."""
FREQUENCY = "omega"
"""The gait angular frequency of the component driving the fish [rad/s]; also its role here."""
SETTLE = 5.0
"""Seconds skipped at the start of each window, at most half the window [s]."""
WINDOW_METRICS = ("period", "mean_speed", "lateral_velocity_swing", "yaw_peak_to_peak", "strouhal_number",
                  "body_lengths_per_second", "cost_of_transport", "yaw_rate", "path_curvature", "turning_radius",
                  "path_speed")
"""What each window gives besides its bounds ``from`` and ``to``."""
ANIMATION = "swim"
"""The animation's file stem: swim.gif and swim.mp4 (``swim-<component>`` beside other fish)."""
ANIMATION_SECONDS = 60.0
"""A run's animation shows its last minute, in real time (a shorter run whole; ``orchestrate run
--animation-seconds``): its file and the time to write it stay bounded, whatever the run's length."""
COURSE_FIGURE = "course"
"""The course figure's file stem: course.png (``course-<component>.png`` beside other fish)."""
ANIMATION_HISTORY = 5.0
"""Seconds kept before the animation's first frame besides a gait period: what its first frames
read before their time (the trail, :func:`fish.animation.history`)."""


def fish_parameters(start_values: Mapping[str, float | str]) -> parameters.FishParameters:
    """The fish's parameters: the defaults with the scenario's real start values; raises
    AttributeError or ValueError naming a value the model refuses."""
    params = parameters.FishParameters()
    for name, value in start_values.items():
        if isinstance(value, float):
            params = parameters.with_scalar(params, name, value)
    return params


@dataclass(frozen=True)
class SwimSummary:
    """The swimming metrics of each fish of a system, per window, and its animation."""

    entry_names: tuple[str, ...] = WINDOW_METRICS
    objectives: tuple[str, str] | None = ("mean_speed", "lateral_velocity_swing")
    """A sweep trades the mean speed (up) against V_range (down)."""
    entry_units: tuple[tuple[str, str], ...] = (("period", "s"), ("mean_speed", "m/s"),
                                                ("lateral_velocity_swing", "m/s"), ("yaw_peak_to_peak", "rad"),
                                                ("body_lengths_per_second", "1/s"), ("yaw_rate", "rad/s"),
                                                ("path_curvature", "1/m"), ("turning_radius", "m"),
                                                ("path_speed", "m/s"))
    """The SI unit of each entry that has one; the Strouhal number and the cost of transport are
    dimensionless and print bare."""
    file_patterns: tuple[str, ...] = (f"{ANIMATION}*.gif", f"{ANIMATION}*.mp4", f"{COURSE_FIGURE}*.png")

    def requests(self, system) -> dict[str, dict[str, tuple[str, str]]]:
        """For each component whose model is :data:`MODEL_NAME`: its outputs of :data:`RECORDED`,
        and the ``omega`` of the first component connected to its inputs that has one."""
        found = {}
        for name, spec in system.components.items():
            if spec.model.model_name != MODEL_NAME:
                continue
            variables = {output: (name, output) for output in RECORDED if output in spec.model.variables}
            driver = next((c.source for c in system.connections if c.target == name
                           and FREQUENCY in system.components[c.source].model.variables), None)
            if driver is not None:
                variables[FREQUENCY] = (driver, FREQUENCY)
            found[name] = variables
        return found

    def start(self, request, run) -> SwimRun:
        """The fish's :class:`SwimRun`: the metrics per window and the animation's rows."""
        return SwimRun(request.component, run)

    def describe(self, entry: dict) -> str:
        """``5-10 s: 0.297 m/s, V_range 0.125 m/s``."""
        return (f"{entry['from']:g}-{entry['to']:g} s: {entry['mean_speed']:.3f} m/s, "
                f"V_range {entry['lateral_velocity_swing']:.3f} m/s")


class SwimRun:
    """One fish's run as it goes (``orchestration.summaries.Summarizer``): a
    :class:`~fish.streaming.RunningWindow` per window between events, each closed at its event,
    the rows of the last :data:`ANIMATION_SECONDS` (and :data:`ANIMATION_HISTORY` and a
    period) for the animation, and the decimated path where places are marked."""

    def __init__(self, component: str, run) -> None:
        self.component = component
        self._run = run
        self._animation_seconds = ANIMATION_SECONDS if run.animation_seconds is None else run.animation_seconds
        self._problem: str | None = None
        """Why there are no metrics, once known."""
        try:
            self._params: parameters.FishParameters | None = fish_parameters(run.start_values)
        except (AttributeError, ValueError) as error:
            self._params, self._parameters_problem = None, error
        self._cuts: list[float] = []
        """The events after the first row, not yet reached."""
        self._window: RunningWindow | None = None
        self._entries: list[dict] = []
        self._notes: list[str] = []
        self._tail: dict[str, np.ndarray] = {}
        self._longest_period = 0.0
        self._checked = False
        self._start: float | None = None
        """The run's first time: the animation's frames keep the run's times."""
        self._previous: dict[str, np.ndarray] | None = None
        """The last row added, as one-row columns."""
        self._markers = np.array(run.markers, dtype=float).reshape(-1, 3)
        self._track = DecimatedTrack() if len(self._markers) else None

    def add(self, time: np.ndarray, arrays: Mapping[str, np.ndarray]) -> None:
        """The next rows: metrics and the animation's tail."""
        if not len(time):
            return
        if not self._checked:
            self._check(float(time[0]), arrays)
        self._keep_tail(time, arrays)
        if self._track is not None and "x" in arrays and "y" in arrays:
            self._track.add(time, arrays["x"], arrays["y"])
        if self._problem is not None:
            return
        columns = {"time": np.asarray(time, dtype=float), **{name: arrays[name] for name in streaming.COLUMNS},
                   "theta": np.column_stack([arrays[f"theta_{k}"] for k in range(1, 5)])}
        if self._previous is not None:  # the last row before: an event's row starts the next window too
            columns = {name: np.concatenate([self._previous[name], values]) for name, values in columns.items()}
        time = columns["time"]
        begin = 0 if self._previous is None else 1
        while self._cuts and time[-1] > self._cuts[0] + 1e-9:  # the window ends at the event
            cut = self._cuts.pop(0)
            inside = int(np.searchsorted(time, cut + 1e-9, side="right"))
            self._window.add(*_rows(columns, begin, inside))
            self._close(cut)
            begin = int(np.searchsorted(time, cut - 1e-9))
            self._window = RunningWindow(self._params, cut, SETTLE)
        self._window.add(*_rows(columns, begin, len(time)))
        self._previous = {name: values[-1:].copy() for name, values in columns.items()}

    def _check(self, first: float, arrays: Mapping[str, np.ndarray]) -> None:
        self._checked = True
        self._start = first
        missing = [name for name in RECORDED if name not in arrays]
        if FREQUENCY not in arrays:
            self._problem = "no driving component with an omega: the gait period is unknown"
        elif missing:
            self._problem = f"not recorded: {', '.join(missing)}; swimming metrics skipped"
        elif self._params is None:
            self._problem = f"fish parameters unavailable ({self._parameters_problem}); swimming metrics skipped"
        self._cuts = sorted(t for t in self._run.event_times if t > first)
        if self._problem is None:
            self._window = RunningWindow(self._params, first, SETTLE)

    def _close(self, end: float) -> None:
        try:
            entry = self._window.metrics(end)
        except ValueError as error:
            self._notes.append(f"window {self._window.start:g}-{end:g} s: {error}")
            return
        self._entries.append({name: float(value) for name, value in entry.items()})

    def _keep_tail(self, time: np.ndarray, arrays: Mapping[str, np.ndarray]) -> None:
        """Keep the rows the animation reads: the last :data:`ANIMATION_SECONDS`, and
        :data:`ANIMATION_HISTORY` and the longest gait period seen before them."""
        batch = {"time": np.array(time, dtype=float), **{name: np.array(values) for name, values in arrays.items()}}
        omega = batch.get(FREQUENCY)
        if omega is not None and (omega > 0).any():
            self._longest_period = max(self._longest_period, 2 * math.pi / float(omega[omega > 0].min()))
        self._tail = batch if not self._tail else {
            name: np.concatenate([self._tail[name], batch[name]]) for name in batch}
        keep = self._animation_seconds + ANIMATION_HISTORY + self._longest_period
        first = int(np.searchsorted(self._tail["time"], self._tail["time"][-1] - keep))
        if first:
            self._tail = {name: values[first:].copy() for name, values in self._tail.items()}

    def entries(self) -> tuple[list[dict], list[str]]:
        """The metrics of each window of the run, and notes on what is missing."""
        if self._problem is not None:
            return [], [self._problem]
        if self._window is not None:  # the last window ends with the run
            self._close(float(self._tail["time"][-1]))
            self._window = None
        return self._entries, self._notes

    def write_files(self, folder: Path, alone: bool) -> list[Path]:
        """swim.gif (and swim.mp4 where ffmpeg is found) of the fish, its last
        :data:`ANIMATION_SECONDS` in real time, with a course map where places are marked, and
        course.png then too (first); nothing if the pose or the joint angles were not recorded or the run is a
        single row."""
        from .animation import RECORDED_OUTPUTS, Course, write_swim_animation

        tail = self._tail
        if len(tail.get("time", ())) < 2 or any(name not in tail for name in RECORDED_OUTPUTS) \
                or self._params is None:
            return []
        frequency = tail.get(FREQUENCY)
        period = 2 * math.pi / frequency[-1] if frequency is not None and frequency[-1] > 0 else 1.0
        suffix = "" if alone else f"-{self.component}"
        written, course = [], None
        if self._track is not None:
            course = Course(self._markers, self._track.points())
            written.append(write_course_figure(Path(folder) / f"{COURSE_FIGURE}{suffix}.png", course.path[:, 1],
                                               course.path[:, 2], course.markers))
        return written + write_swim_animation(folder, tail["time"], tail, self._params, speed_window=period,
                                              name=ANIMATION + suffix, last_seconds=self._animation_seconds,
                                              start=self._start, course=course)


def write_course_figure(path: Path, x: np.ndarray, y: np.ndarray, markers: Sequence[Sequence[float]]) -> Path:
    """``path`` (a PNG): the head's path from (x[0], y[0]), the legs through the marked places and
    each place's circle (x, y, radius), numbered; written beside and moved into place, whole or not at all."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    figure = Figure(figsize=(6, 6), layout="constrained")
    axes = figure.add_subplot()
    course = np.array([(x[0], y[0]), *((wx, wy) for wx, wy, _ in markers)])
    axes.plot(course[:, 0], course[:, 1], "--", color="grey", linewidth=1.0, label="course")
    axes.plot(x, y, color="tab:orange", linewidth=1.2, label="head")
    for number, (wx, wy, radius) in enumerate(markers, start=1):
        axes.add_patch(Circle((wx, wy), radius, fill=False, color="tab:blue"))
        axes.annotate(str(number), (wx, wy), ha="center", va="center", color="tab:blue")
    axes.set_aspect("equal")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize="small")
    partial = path.with_name(f".{path.name}.partial")
    try:
        figure.savefig(partial, format="png", dpi=110)
        os.replace(partial, path)
    except BaseException:  # an interrupt or a full disk leaves no partial file behind
        partial.unlink(missing_ok=True)
        raise
    return path


def _rows(columns: Mapping[str, np.ndarray], begin: int, end: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The times and the other columns of rows ``begin`` to ``end``."""
    return columns["time"][begin:end], {name: values[begin:end] for name, values in columns.items()}
