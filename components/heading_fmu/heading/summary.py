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
was sent along (from its position at the command's change, in the direction commanded). In
waypoint mode the run is one window, measured from its start, its course the legs from the
start position through the waypoints, until the last is reached. Each window also counts the
time the law's output spends at its limit and how often it reaches it (chatter at the limits).
The figures are computed as the rows come (:mod:`heading.streaming`): a few numbers a window,
whatever its length.

In waypoint mode it marks the waypoints, with their acceptance radius, on the head's component
(:meth:`HeadingSummary.markers`): the fish's plug-in draws them in ``swim.gif``'s course map and in
``course.png``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .controller import Course, Gains
from .streaming import RunningWindow

MODEL_NAME = "HeadingController"
"""The model name of the controller FMUs, whatever their flavour."""
RECORDED = ("psi_mean", "heading_cmd", "u", "reached")
"""The controller outputs the summary reads."""
POSITION = ("x", "y")
"""The head position of the component connected to the controller's psi input."""
ENTRY_NAMES = ("rms_heading_error", "time_to_within", "settling_time", "overshoot", "course_error",
               "saturated_time", "limit_hits")


@dataclass(frozen=True)
class HeadingSummary:
    """The heading and course errors of each heading controller of a system, per window."""

    entry_names: tuple[str, ...] = ENTRY_NAMES
    objectives: tuple[str, str] | None = None
    entry_units: tuple[tuple[str, str], ...] = (("rms_heading_error", "rad"), ("time_to_within", "s"),
                                                ("settling_time", "s"), ("overshoot", "rad"),
                                                ("course_error", "m"), ("saturated_time", "s"))
    file_patterns: tuple[str, ...] = ()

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

    def markers(self, request, run) -> dict[str, list[tuple[float, float, float]]]:
        """In waypoint mode, for the component whose x, y the controller reads: its waypoints in
        order, as (x, y, acceptance radius) [m]."""
        waypoints, radius = course_of(run.start_values)
        source = request.variables.get(POSITION[0], (None,))[0]
        return {source: [(x, y, radius) for x, y in waypoints]} if waypoints and source is not None else {}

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
    """One controller's run as it goes (``orchestration.summaries.Summarizer``): a
    :class:`~heading.streaming.RunningWindow` per window, each closed at its event."""

    def __init__(self, component: str, run) -> None:
        self.component = component
        self._waypoints, _ = course_of(run.start_values)
        self._b_max = run.start_values.get("b_max", Gains().b_max)
        self._cuts = [] if self._waypoints else sorted(run.event_times)
        self._window: RunningWindow | None = None
        self._entries: list[dict] = []
        self._problem: str | None = None

    def add(self, time: np.ndarray, arrays: Mapping[str, np.ndarray]) -> None:
        missing = [name for name in (*RECORDED, *POSITION) if name not in arrays]
        if missing:
            self._problem = f"not recorded: {', '.join(missing)}; heading metrics skipped"
            return
        time = np.asarray(time, dtype=float)
        columns = {name: np.asarray(arrays[name], dtype=float) for name in (*RECORDED, *POSITION)}
        if self._window is None:
            self._window = RunningWindow(float(time[0]), self._waypoints, self._b_max)
        while self._cuts and time[-1] >= self._cuts[0] - 1e-9:  # a row at the event starts the next window
            cut = self._cuts.pop(0)
            inside = int(np.searchsorted(time, cut - 1e-9))
            self._window.add(time[:inside], {name: values[:inside] for name, values in columns.items()})
            self._close(cut)
            self._window = RunningWindow(cut, self._waypoints, self._b_max)
            time, columns = time[inside:], {name: values[inside:] for name, values in columns.items()}
        self._window.add(time, columns)

    def _close(self, end: float | None = None) -> None:
        """The entry of the window, ending at ``end`` (None: its last row); none of one row."""
        if self._window.rows >= 2:
            self._entries.append(self._window.entry(end))

    def entries(self) -> tuple[list[dict], list[str]]:
        if self._problem is not None:
            return [], [self._problem]
        if self._window is not None:  # the last window ends with the run
            self._close()
            self._window = None
        return self._entries, []

    def write_files(self, folder: Path, alone: bool) -> list[Path]:
        """None: the course is drawn by the fish's plug-in, from :meth:`HeadingSummary.markers`."""
        return []


def course_of(start_values: Mapping[str, float | str]) -> tuple[list[tuple[float, float]], float]:
    """The waypoints (none: heading mode) and the acceptance radius [m] a controller's start values give."""
    count = int(start_values.get("waypoints", 0.0))
    waypoints = [(start_values.get(f"wp_x_{k}", 0.0), start_values.get(f"wp_y_{k}", 0.0)) for k in range(1, count + 1)]
    return waypoints, start_values.get("acceptance_radius", Course().acceptance_radius)
