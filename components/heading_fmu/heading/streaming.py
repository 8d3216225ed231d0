"""The heading summary's figures of one window, computed as the rows come: memory that does not grow.

:mod:`heading.metrics` measures whole arrays. A window of hours cannot keep them, and none of its
figures needs them. From the step's first sample (the command's last change, or the window's
start in waypoint mode) they read a few numbers, updated at every batch of rows:

- the sums of the squared heading error and of the squared course distance (the RMS figures);
- the first time within the band (the time to within);
- the time the error last came back into the band, and whether the last sample is outside it
  (the settling time);
- the direction of the first error and the furthest the heading went past the command (the
  overshoot);
- the ticks at the output's limit and the times it reached it (over the whole window).

A change of the command starts the step again, its course the line from the head's position
there along the command. The per-sample formulas are :mod:`heading.metrics`' own
(:func:`~heading.metrics.heading_error`, :func:`~heading.metrics.course_distance`), so the
figures are those of the whole arrays but for the rounding of a sum.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from . import metrics
from .angles import wrap
from .controller import PERIOD

LEG = 1000.0
"""The length [m] of the line a heading step's course error is measured from: the run's whole path."""


class RunningStep:
    """The step metrics of the samples from one start on: :meth:`add` them in time order."""

    def __init__(self, start: float, course: Sequence[tuple[float, float]], band: float = metrics.WITHIN) -> None:
        self.start = start
        """The time of the step's first sample [s]."""
        self.course = course
        """The points whose legs the course error is measured from."""
        self.band = band
        self._samples = 0
        self._error_squares = 0.0
        self._on_course = 0
        self._distance_squares = 0.0
        self._first_within: float | None = None
        self._back_within: float | None = None
        """The time of the first sample after the last one outside the band."""
        self._ever_outside = False
        self._ends_outside = False
        self._direction: float | None = None
        self._past_command = -math.inf

    def add(self, time: np.ndarray, psi: np.ndarray, command: np.ndarray) -> None:
        """The next samples' times [s], headings and commands [rad]."""
        error = metrics.heading_error(psi, command)
        magnitude = np.abs(error)
        self._samples += len(error)
        self._error_squares += float(np.sum(error * error))
        inside, outside = np.flatnonzero(magnitude <= self.band), np.flatnonzero(magnitude > self.band)
        if self._first_within is None and len(inside):
            self._first_within = float(time[inside[0]])
        if len(outside):
            self._ever_outside = True
            self._ends_outside = outside[-1] == len(time) - 1
            self._back_within = None if self._ends_outside else float(time[outside[-1] + 1])
        elif self._ends_outside:
            self._ends_outside, self._back_within = False, float(time[0])
        if self._direction is None:
            self._direction = 1.0 if error[0] >= 0.0 else -1.0
        self._past_command = max(self._past_command, float(np.max(-self._direction * error)))

    def add_course(self, x: np.ndarray, y: np.ndarray) -> None:
        """The head's next positions on the course [m]."""
        distance = metrics.course_distance(x, y, self.course)
        self._on_course += len(distance)
        self._distance_squares += float(np.sum(distance * distance))

    def figures(self) -> dict[str, float]:
        """The RMS heading error, the time to within the band, the settling time, the overshoot
        (as :mod:`heading.metrics` gives them from :attr:`start`) and the course error."""
        if not self._ever_outside:
            settling = 0.0
        else:
            settling = math.inf if self._ends_outside else self._back_within - self.start
        return {"rms_heading_error": math.sqrt(self._error_squares / self._samples),
                "time_to_within": math.inf if self._first_within is None else self._first_within - self.start,
                "settling_time": settling,
                "overshoot": max(0.0, self._past_command),
                "course_error": math.sqrt(self._distance_squares / self._on_course)}


class RunningWindow:
    """One window of the heading summary from rows added in time order (:meth:`add`): in heading
    mode (no ``waypoints``) a :class:`RunningStep` from the command's last change; in waypoint
    mode one from the window's start, its course the legs from the head's first position through
    the ``waypoints``, until the last is reached. Also the time the output ``u`` spends at its
    limit ``b_max`` and how often it reaches it."""

    def __init__(self, start: float, waypoints: Sequence[tuple[float, float]], b_max: float) -> None:
        self.start = start
        self.waypoints = list(waypoints)
        self.b_max = b_max
        self.rows = 0
        self.last_time = start
        self._step: RunningStep | None = None
        self._command: float | None = None
        """The last row's command: a change at the next batch's first row is seen."""
        self._on_course = True
        """Waypoint mode: the last waypoint is not reached yet."""
        self._at_limit = False
        self._limit_ticks = 0
        self._limit_hits = 0

    def add(self, time: np.ndarray, rows: Mapping[str, np.ndarray]) -> None:
        """The next rows: ``time`` and ``psi_mean``, ``heading_cmd``, ``u``, ``reached``, ``x``, ``y``."""
        if not len(time):
            return
        self.rows += len(time)
        self.last_time = float(time[-1])
        at_limit = np.abs(rows["u"]) >= self.b_max
        self._limit_ticks += int(np.count_nonzero(at_limit))
        self._limit_hits += int(np.count_nonzero(at_limit & ~np.concatenate([[self._at_limit], at_limit[:-1]])))
        self._at_limit = bool(at_limit[-1])
        command, x, y = rows["heading_cmd"], rows["x"], rows["y"]
        begin = 0
        if not self.waypoints:
            before = [] if self._command is None else [self._command]
            changes = np.flatnonzero(wrap(np.diff(np.concatenate([before, command]))) != 0.0)
            if len(changes):
                begin, self._step = int(changes[-1]) + 1 - len(before), None
            self._command = float(command[-1])
        if self._step is None:
            self._step = RunningStep(float(time[begin]), self._course(float(x[begin]), float(y[begin]),
                                                                      float(command[begin])))
        self._step.add(time[begin:], rows["psi_mean"][begin:], command[begin:])
        if not self.waypoints:
            self._step.add_course(x[begin:], y[begin:])
        elif self._on_course:
            done = np.flatnonzero(rows["reached"] >= len(self.waypoints))
            end = int(done[0]) + 1 if len(done) else len(time)
            self._on_course = not len(done)
            self._step.add_course(x[:end], y[:end])

    def _course(self, x: float, y: float, command: float) -> list[tuple[float, float]]:
        """The course of a step that starts at the head's ``x``, ``y`` with ``command``."""
        if self.waypoints:
            return [(x, y), *self.waypoints]
        return [(x, y), (x + LEG * math.cos(command), y + LEG * math.sin(command))]

    def entry(self, end: float | None = None) -> dict[str, float]:
        """The window's entry from :attr:`start` to ``end`` (None: its last row)."""
        return {"from": self.start, "to": self.last_time if end is None else end, **self._step.figures(),
                "saturated_time": self._limit_ticks * PERIOD, "limit_hits": float(self._limit_hits)}
