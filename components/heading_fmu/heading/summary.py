"""The heading controller's summary plug-in for the orchestrator: heading and course errors.

:class:`HeadingSummary` is found by ``orchestrate`` through the entry-point group
``nacpg_cosim.summaries`` (see ``nacpg_cosim.orchestration.summaries``). It applies to every
component whose model is :data:`MODEL_NAME` and records the controller's own outputs (the heading
it controls, averaged over a gait period, and its command) and the x, y of the component whose
psi drives it, the fish's head.

In heading mode the run is cut at its event times into windows, each a step of the command
measured from the command's change in it, one tick after the event (:mod:`heading.metrics`):
the RMS heading error, the time to within 5 deg, the settling time (``inf`` when the last sample
is outside the band), the overshoot, and the course error, the head's distance from the line it
was sent along (from its position at the window's start, in the direction commanded at its end).
In waypoint mode the run is one window, measured from its start, its course the legs from the
start position through the waypoints, until the last is reached. Each window also counts the
time the law's output spends at its limit and how often it reaches it (chatter at the limits).
Each window's rows are kept until it closes: 7 floats a sample, 20 MB an hour of one window.

In waypoint mode it also writes ``course.png``: the head's path, the waypoints with their
acceptance circles and the course's legs, seen from above (matplotlib, imported when written).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import metrics
from .controller import PERIOD, Course, Gains

MODEL_NAME = "HeadingController"
"""The model name of the controller FMUs, whatever their flavour."""
RECORDED = ("psi_mean", "heading_cmd", "u", "reached")
"""The controller outputs the summary reads."""
POSITION = ("x", "y")
"""The head position of the component connected to the controller's psi input."""
ENTRY_NAMES = ("rms_heading_error", "time_to_within", "settling_time", "overshoot", "course_error",
               "saturated_time", "limit_hits")
LEG = 1000.0
"""The length [m] of the line a heading step's course error is measured from: the run's whole path."""
COURSE_FIGURE = "course"
"""The waypoint figure's file stem: course.png (``course-<component>.png`` beside other controllers)."""


@dataclass(frozen=True)
class HeadingSummary:
    """The heading and course errors of each heading controller of a system, per window."""

    entry_names: tuple[str, ...] = ENTRY_NAMES
    objectives: tuple[str, str] | None = None
    entry_units: tuple[tuple[str, str], ...] = (("rms_heading_error", "rad"), ("time_to_within", "s"),
                                                ("settling_time", "s"), ("overshoot", "rad"),
                                                ("course_error", "m"), ("saturated_time", "s"))
    file_patterns: tuple[str, ...] = (f"{COURSE_FIGURE}*.png",)

    def requests(self, system) -> dict[str, dict[str, tuple[str, str]]]:
        """For each component whose model is :data:`MODEL_NAME`: its outputs of :data:`RECORDED`,
        and the x, y of the component connected to its psi input."""
        found = {}
        for name, spec in system.components.items():
            if spec.model.model_name != MODEL_NAME:
                continue
            variables = {output: (name, output) for output in RECORDED if output in spec.model.variables}
            source = next((c.source for c in system.connections
                           if c.target == name and c.target_variable.name == "psi"), None)
            if source is not None:
                variables.update({axis: (source, axis) for axis in POSITION
                                  if axis in system.components[source].model.variables})
            found[name] = variables
        return found

    def start(self, request, run) -> HeadingRun:
        return HeadingRun(request.component, run)

    def describe(self, entry: dict) -> str:
        """``10-30 s: heading error RMS 24.6 deg, within 5 deg after 4.45 s, settled after 4.45 s, ...``."""
        return (f"{entry['from']:g}-{entry['to']:g} s: heading error RMS "
                f"{math.degrees(entry['rms_heading_error']):.1f} deg, "
                f"within 5 deg after {entry['time_to_within']:.2f} s, "
                f"settled after {entry['settling_time']:.2f} s, "
                f"overshoot {math.degrees(entry['overshoot']):.1f} deg, "
                f"course error {entry['course_error']:.3f} m")


class HeadingRun:
    """One controller's run as it goes (``orchestration.summaries.Summarizer``)."""

    def __init__(self, component: str, run) -> None:
        self.component = component
        values = run.start_values
        count = int(values.get("waypoints", 0.0))
        self._waypoints = [(values.get(f"wp_x_{k}", 0.0), values.get(f"wp_y_{k}", 0.0)) for k in range(1, count + 1)]
        self._b_max = values.get("b_max", Gains().b_max)
        self._radius = values.get("acceptance_radius", Course().acceptance_radius)
        self._cuts = [] if self._waypoints else sorted(run.event_times)
        self._rows: dict[str, list[np.ndarray]] = {}
        self._entries: list[dict] = []
        self._problem: str | None = None
        self._start: float | None = None
        """The start [s] of the window the kept rows belong to."""
        self._path: tuple[np.ndarray, np.ndarray] | None = None
        """The head's x, y of the last window closed (the whole course in waypoint mode)."""

    def add(self, time: np.ndarray, arrays: Mapping[str, np.ndarray]) -> None:
        missing = [name for name in (*RECORDED, *POSITION) if name not in arrays]
        if missing:
            self._problem = f"not recorded: {', '.join(missing)}; heading metrics skipped"
            return
        columns = {"time": np.asarray(time, dtype=float), **{name: np.asarray(arrays[name], dtype=float)
                                                              for name in (*RECORDED, *POSITION)}}
        if self._start is None:
            self._start = float(columns["time"][0])
        while self._cuts and columns["time"][-1] > self._cuts[0] + 1e-9:
            cut = self._cuts.pop(0)
            inside = int(np.searchsorted(columns["time"], cut - 1e-9))
            self._keep({name: values[:inside] for name, values in columns.items()})
            self._close(cut)
            self._start = cut
            columns = {name: values[inside:] for name, values in columns.items()}
        self._keep(columns)

    def _keep(self, columns: Mapping[str, np.ndarray]) -> None:
        for name, values in columns.items():
            self._rows.setdefault(name, []).append(values.copy())

    def _close(self, end: float | None = None) -> None:
        """The entry of the rows kept, a window from :attr:`_start` to ``end`` (None: its last sample)."""
        rows = {name: np.concatenate(parts) for name, parts in self._rows.items()}
        self._rows = {}
        if len(rows.get("time", ())) < 2:
            return
        self._path = rows["x"], rows["y"]
        entry = window_entry(rows, self._waypoints, self._b_max)
        self._entries.append({"from": self._start, **entry, "to": entry["to"] if end is None else end})

    def entries(self) -> tuple[list[dict], list[str]]:
        if self._problem is not None:
            return [], [self._problem]
        self._close()
        return self._entries, []

    def write_files(self, folder: Path, alone: bool) -> list[Path]:
        """course.png in waypoint mode, once the run's entries are made; nothing otherwise."""
        if not self._waypoints or self._path is None:
            return []
        name = COURSE_FIGURE if alone else f"{COURSE_FIGURE}-{self.component}"
        return [write_course_figure(Path(folder) / f"{name}.png", *self._path, self._waypoints, self._radius)]


def window_entry(rows: Mapping[str, np.ndarray], waypoints: list[tuple[float, float]], b_max: float) -> dict:
    """The summary's figures of one window's ``rows`` (time, psi_mean, heading_cmd, u, reached, x, y)
    but its start."""
    t, psi, command, u = rows["time"], rows["psi_mean"], rows["heading_cmd"], rows["u"]
    since = float(t[0]) if waypoints else metrics.last_command_change(t, command)
    x, y = rows["x"], rows["y"]
    if waypoints:
        done = rows["reached"] >= len(waypoints)
        end = int(np.argmax(done)) + 1 if done.any() else len(t)
        course = [(float(x[0]), float(y[0])), *waypoints]
        x, y = x[:end], y[:end]
    else:
        course = [(float(x[0]), float(y[0])),
                  (float(x[0]) + LEG * math.cos(command[-1]), float(y[0]) + LEG * math.sin(command[-1]))]
    at_limit = np.abs(u) >= b_max
    return {"to": float(t[-1]),
            "rms_heading_error": metrics.rms_heading_error(t, psi, command, since=since),
            "time_to_within": metrics.time_to_within(t, psi, command, since=since),
            "settling_time": metrics.settling_time(t, psi, command, since=since),
            "overshoot": metrics.overshoot(t, psi, command, since=since),
            "course_error": metrics.course_error(x, y, course),
            "saturated_time": float(np.count_nonzero(at_limit) * PERIOD),
            "limit_hits": float(np.count_nonzero(at_limit[1:] & ~at_limit[:-1]) + at_limit[0])}


def write_course_figure(path: Path, x: np.ndarray, y: np.ndarray, waypoints: list[tuple[float, float]],
                        radius: float) -> Path:
    """``path`` (a PNG): the head's path from (x[0], y[0]), the legs through the waypoints and each
    waypoint's acceptance circle, numbered; written beside and moved into place, whole or not at all."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    figure = Figure(figsize=(6, 6), layout="constrained")
    axes = figure.add_subplot()
    course = np.array([(x[0], y[0]), *waypoints])
    axes.plot(course[:, 0], course[:, 1], "--", color="grey", linewidth=1.0, label="course")
    axes.plot(x, y, color="tab:orange", linewidth=1.2, label="head")
    for number, (wx, wy) in enumerate(waypoints, start=1):
        axes.add_patch(Circle((wx, wy), radius, fill=False, color="tab:blue"))
        axes.annotate(str(number), (wx, wy), ha="center", va="center", color="tab:blue")
    axes.set_aspect("equal")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize="small")
    partial = path.with_name(f".{path.name}.partial")
    figure.savefig(partial, format="png", dpi=110)
    os.replace(partial, path)
    return path
