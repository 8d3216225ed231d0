"""Heading and course metrics of a recorded run: arrays in, floats out, SI units (rad, s, m).

Every heading metric takes the time samples (increasing), the fish's heading ``psi`` and the
commanded heading ``command`` at each sample. The heading error is ``command - psi`` wrapped to
(-pi, pi], so a heading that has turned whole circles, or a command written as 270 deg instead of
-90 deg, measures the same. The step metrics look at the run after ``since``, by default the last
time the command changed (the start of the run when it never does).
"""

from __future__ import annotations

import math

import numpy as np

from .angles import wrap

WITHIN = math.radians(5.0)
"""The default band of the step metrics [rad]: 5 deg."""


def heading_error(psi, command) -> np.ndarray:
    """``command - psi`` wrapped to (-pi, pi] at each sample [rad]."""
    return np.asarray(wrap(np.asarray(command, dtype=float) - np.asarray(psi, dtype=float)))


def last_command_change(time, command) -> float:
    """The time [s] of the first sample of the last command, ``time[0]`` if it never changes."""
    time, command = np.asarray(time, dtype=float), np.asarray(command, dtype=float)
    changes = np.flatnonzero(wrap(np.diff(command)) != 0.0)
    return float(time[changes[-1] + 1]) if len(changes) else float(time[0])


def _after(time, since: float | None, command) -> tuple[np.ndarray, float]:
    """The mask of the samples at or after ``since`` (default: the last command change)."""
    time = np.asarray(time, dtype=float)
    start = last_command_change(time, command) if since is None else float(since)
    mask = time >= start
    if not mask.any():
        raise ValueError(f"no samples at or after since = {start!r} s (the run ends at {time[-1]!r} s)")
    return mask, start


def rms_heading_error(time, psi, command, since: float | None = None, until: float | None = None) -> float:
    """Root mean square of the wrapped heading error [rad] over the samples in [since, until]
    (default: the whole run)."""
    time = np.asarray(time, dtype=float)
    low = time[0] if since is None else since
    high = time[-1] if until is None else until
    window = (time >= low) & (time <= high)
    if not window.any():
        raise ValueError(f"no samples between {low!r} s and {high!r} s")
    error = heading_error(psi, command)[window]
    return float(np.sqrt(np.mean(error * error)))


def time_to_within(time, psi, command, band: float = WITHIN, since: float | None = None) -> float:
    """Seconds from ``since`` to the first sample whose wrapped error is within ``band`` [rad];
    ``inf`` if none is."""
    if not band > 0.0:
        raise ValueError(f"band = {band!r} rad must be > 0")
    mask, start = _after(time, since, command)
    inside = np.flatnonzero(np.abs(heading_error(psi, command)[mask]) <= band)
    return float(np.asarray(time, dtype=float)[mask][inside[0]] - start) if len(inside) else math.inf


def settling_time(time, psi, command, band: float = WITHIN, since: float | None = None) -> float:
    """Seconds from ``since`` to the sample from which the wrapped error stays within ``band``
    [rad] to the end of the run; ``inf`` if the last sample is outside it."""
    if not band > 0.0:
        raise ValueError(f"band = {band!r} rad must be > 0")
    mask, start = _after(time, since, command)
    outside = np.flatnonzero(np.abs(heading_error(psi, command)[mask]) > band)
    times = np.asarray(time, dtype=float)[mask]
    if not len(outside):
        return 0.0
    if outside[-1] == len(times) - 1:
        return math.inf
    return float(times[outside[-1] + 1] - start)


def overshoot(time, psi, command, since: float | None = None) -> float:
    """How far [rad, >= 0] the heading goes past the command after ``since``, in the direction it
    turned to reach it: the direction of the wrapped error at ``since`` (a turn of exactly 180 deg
    counts as one to the left, as the wrap sends pi to +pi)."""
    mask, _ = _after(time, since, command)
    error = heading_error(psi, command)[mask]
    direction = 1.0 if error[0] >= 0.0 else -1.0
    return float(max(0.0, np.max(-direction * error)))


def course_distance(x, y, waypoints) -> np.ndarray:
    """Distance [m] of each head position (``x``, ``y``) from the nearest leg of the course, the
    segments from each waypoint to the next (``waypoints``: an (n, 2) sequence, n >= 2; repeat the
    first at the end for a closed course)."""
    points = np.asarray(waypoints, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
        raise ValueError(f"waypoints must be two or more (x, y) pairs, not an array of shape {points.shape}")
    position = np.column_stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)])
    start, leg = points[:-1], np.diff(points, axis=0)
    length2 = np.einsum("ij,ij->i", leg, leg)
    relative = position[:, None, :] - start[None, :, :]
    along = np.einsum("pij,ij->pi", relative, leg) / np.where(length2 > 0.0, length2, 1.0)
    nearest = start[None] + np.clip(along, 0.0, 1.0)[..., None] * leg[None]
    return np.min(np.hypot(*np.moveaxis(position[:, None, :] - nearest, -1, 0)), axis=1)


def course_error(x, y, waypoints) -> float:
    """Root mean square of :func:`course_distance` over the samples [m]."""
    distance = course_distance(x, y, waypoints)
    return float(np.sqrt(np.mean(distance * distance)))
