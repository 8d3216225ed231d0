"""The swimming metrics of one window, computed as the rows come: memory bounded by a gait period.

:func:`fish.simulation.summarize_arrays` reads a window's whole arrays. A run of hours cannot keep
them, and none of its metrics needs them: over the window of whole periods (:func:`fish.metrics.whole_periods`)
they read the first and the last row (the speed, the mean path, the cost of transport), the
range of the heading (the yaw), the sums the circle fit of the head's path reads
(:func:`fish.metrics.circle_moments`, relative to the first row), and the extents, across the
mean path, of two point sets: the head's velocity (V_range) and the fin's trailing edge (the
Strouhal number's excursion). The heading is unwrapped as the rows come. The
mean path is known only at the end, so :class:`RunningWindow` keeps each point set's convex
hull, on which every direction's extent lies. It folds a row into these once no end of the
window can come before it, and holds the rows after that: the last gait period (the longest
period seen, omega being read at every row) and the first :data:`SETTLE_CAP` x 2 seconds,
until the settle time is known. The figures are :func:`summarize_arrays`'s, to the last bits
of a float (the extents are maxima over a hull's vertices instead of every row).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from . import metrics
from .bodies import build_layout
from .model import trailing_edge
from .parameters import FishParameters

COLUMNS = ("x", "y", "psi", "vx", "vy", "r", "energy", "omega")
"""The scalar columns a window reads, besides ``time`` and ``theta`` (n x 4)."""


def hull_points(points: np.ndarray) -> np.ndarray:
    """The vertices of the convex hull of ``points`` (n, 2): every direction's extreme points
    among them. Points on a line (a straight swim) keep their two ends."""
    if len(points) <= 3:
        return points
    try:
        return points[ConvexHull(points).vertices]
    except QhullError:  # all on a line (or one point): its ends along either axis
        ends = {int(np.argmin(points[:, 0])), int(np.argmax(points[:, 0])),
                int(np.argmin(points[:, 1])), int(np.argmax(points[:, 1]))}
        return points[sorted(ends)]


class RunningWindow:
    """One window's metrics from rows added in time order (:meth:`add`), as
    :func:`fish.simulation.summarize_arrays` gives them at :meth:`metrics`.

    The window starts at ``start`` and skips min(``settle_cap``, half its length) seconds.
    """

    def __init__(self, params: FishParameters, start: float, settle_cap: float) -> None:
        self.params = params
        self.start = start
        self.settle_cap = settle_cap
        self._layout = build_layout(params)
        self._rows: dict[str, np.ndarray] = {}
        """The rows held, by column."""
        self._first: dict[str, float] | None = None
        """The window's first row (at the settle time), once it is known and folded past."""
        self._settle: float | None = None
        self._longest_period = 0.0
        self._folded_until = -math.inf
        """The time of the last row folded."""
        self._psi_range = (math.inf, -math.inf)
        self._last_psi: float | None = None
        """The last row's heading, unwrapped: the next rows continue from it."""
        self._moments = np.zeros((4, 4))
        self._velocity_hull = np.empty((0, 2))
        self._tip_hull = np.empty((0, 2))

    @property
    def held_rows(self) -> int:
        """Rows held, not yet folded."""
        return len(self._rows["time"]) if self._rows else 0

    def add(self, time: np.ndarray, columns: Mapping[str, np.ndarray]) -> None:
        """The next rows: ``time`` and :data:`COLUMNS` and ``theta``, after those added before."""
        if not len(time):
            return
        batch = {"time": np.array(time, dtype=float), "theta": np.array(columns["theta"], dtype=float),
                 **{name: np.array(columns[name], dtype=float) for name in COLUMNS}}  # copies: the caller's to reuse
        before = [] if self._last_psi is None else [self._last_psi]
        batch["psi"] = np.unwrap(np.concatenate([before, batch["psi"]]))[len(before):]
        self._last_psi = float(batch["psi"][-1])
        self._rows = batch if not self._rows else {
            name: np.concatenate([self._rows[name], values]) for name, values in batch.items()}
        omega = batch["omega"][batch["omega"] > 0.0]
        if len(omega):
            self._longest_period = max(self._longest_period, 2 * math.pi / float(omega.min()))
        latest = float(batch["time"][-1])
        if self._settle is None and latest - self.start >= 2 * self.settle_cap:
            self._settle = self.start + self.settle_cap  # a window this long skips all of it
        if self._settle is not None:
            self._fold(latest)

    def _fold(self, latest: float) -> None:
        """Fold the rows that every possible end of the window comes after: those more than the
        longest period seen before the latest row (the window ends less than a period before
        its last row, on a period read at that row)."""
        time = self._rows["time"]
        if self._first is None:
            begin = int(np.searchsorted(time, self._settle - 1e-9 * max(1.0, abs(self._settle))))
            if begin == len(time):
                return
            self._first = {name: float(values[begin]) for name, values in self._rows.items() if name != "theta"}
            self._take(begin)
        margin = 1.01 * self._longest_period + 1e-6 * max(1.0, abs(latest))
        count = int(np.searchsorted(self._rows["time"], latest - margin))
        if count and math.isfinite(margin):
            self._include(self._take(count))

    def _take(self, count: int) -> dict[str, np.ndarray]:
        """Remove the first ``count`` rows held, and return them."""
        taken = {name: values[:count] for name, values in self._rows.items()}
        self._rows = {name: values[count:].copy() for name, values in self._rows.items()}
        return taken

    def _include(self, rows: Mapping[str, np.ndarray]) -> None:
        """Fold ``rows`` into the heading's range, the circle fit's sums and the point sets' hulls."""
        velocity, tip = self._point_sets(rows)
        self._moments += metrics.circle_moments(rows["x"] - self._first["x"], rows["y"] - self._first["y"])
        self._psi_range = (min(self._psi_range[0], float(rows["psi"].min())),
                           max(self._psi_range[1], float(rows["psi"].max())))
        self._velocity_hull = hull_points(np.concatenate([self._velocity_hull, velocity]))
        self._tip_hull = hull_points(np.concatenate([self._tip_hull, tip]))
        self._folded_until = float(rows["time"][-1])

    def _point_sets(self, rows: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """(n, 2) each: the head point's velocity and the trailing edge's position."""
        offset = metrics.head_point_offset("centre_of_mass", self.params.head_length, self.params.head_joint_offset)
        velocity = metrics.head_point_velocity(rows["vx"], rows["vy"], rows["psi"], rows["r"], offset)
        tip = trailing_edge(self._layout, rows["x"], rows["y"], rows["psi"], rows["theta"])
        return np.column_stack(velocity), np.column_stack(tip)

    def metrics(self, end: float | None = None) -> dict[str, float]:
        """The window's entry: ``from`` (its settle time), ``to`` (``end``, default its last row),
        ``period`` and the metrics, from the rows added; raises ValueError as
        :func:`summarize_arrays` does (too short, no movement)."""
        if not self.held_rows:
            raise ValueError("no samples in the window")
        last = {name: float(values[-1]) for name, values in self._rows.items() if name != "theta"}
        end = last["time"] if end is None else end
        settle = self._settle if self._settle is not None else self.start + min(self.settle_cap, (end - self.start) / 2)
        omega = np.float64(last["omega"])
        with np.errstate(divide="ignore", invalid="ignore"):
            recorded_period = float(2 * math.pi / omega)
            frequency = 1.0 / recorded_period
        period = 1.0 / frequency  # as summarize_arrays takes it: from the frequency
        rows, first = self._rows, self._first
        if first is None:  # the settle row is among those held
            metrics.whole_periods(rows["time"], period, settle)  # its errors, if any
            begin = int(np.searchsorted(rows["time"], settle - 1e-9 * max(1.0, abs(settle))))
            first = {name: float(values[begin]) for name, values in rows.items() if name != "theta"}
            rows = {name: values[begin:] for name, values in rows.items()}
        elif not period > 0.0:
            raise ValueError(f"period = {period!r} must be > 0")
        periods = math.floor((last["time"] - first["time"]) / period + 1e-9)
        if periods < 1:
            raise ValueError(f"less than one period of {period!r} s recorded after {settle!r} s")
        end_time = first["time"] + periods * period
        before_end = end_time - 1e-9 * max(1.0, end_time)
        if self._first is not None and self._folded_until >= before_end:
            raise ValueError("the gait period grew within the window past the rows held: no whole periods to measure")
        stop = int(np.searchsorted(rows["time"], before_end))
        window = {name: values[:stop + 1] for name, values in rows.items()}
        return {"from": settle, "to": end, "period": recorded_period, **self._from_ends(first, window, frequency)}

    def _from_ends(self, first: Mapping[str, float], window: Mapping[str, np.ndarray],
                   frequency: float) -> dict[str, float]:
        """The metrics from the window's first row, the rows held up to its end, and what was folded."""
        final = {name: float(values[-1]) for name, values in window.items() if name != "theta"}
        dx, dy, elapsed = final["x"] - first["x"], final["y"] - first["y"], final["time"] - first["time"]
        speed = float(np.hypot(dx, dy) / elapsed)
        length = float(np.hypot(dx, dy))
        if length == 0.0:
            raise ValueError("the head did not move over the window: no mean path")
        normal = (np.array([dx, dy]) / length) @ np.array([[0.0, 1.0], [-1.0, 0.0]])
        velocity, tip = self._point_sets(window)
        velocity, tip = np.concatenate([self._velocity_hull, velocity]), np.concatenate([self._tip_hull, tip])
        psi = window["psi"]
        yaw = max(self._psi_range[1], float(psi.max())) - min(self._psi_range[0], float(psi.min()))
        excursion = float(np.ptp(tip[:, 0] * normal[0] + tip[:, 1] * normal[1]))
        distance = speed * elapsed
        if not distance > 0.0:
            raise ValueError("no distance travelled: cost of transport undefined")
        turned = final["psi"] - first["psi"]
        curvature = metrics.signed_curvature(
            self._moments + metrics.circle_moments(window["x"] - first["x"], window["y"] - first["y"]), turned)
        return {"mean_speed": speed,
                "lateral_velocity_swing": float(np.ptp(velocity[:, 0] * normal[0] + velocity[:, 1] * normal[1])),
                "yaw_peak_to_peak": yaw,
                "strouhal_number": metrics.strouhal_number(frequency, excursion, speed),
                "body_lengths_per_second": metrics.body_lengths_per_second(speed, self.params.body_length),
                "cost_of_transport": float((final["energy"] - first["energy"])
                                           / (self.params.total_mass * metrics.GRAVITY * distance)),
                "yaw_rate": turned / elapsed,
                "path_curvature": curvature,
                "turning_radius": metrics.turning_radius(curvature),
                "path_speed": metrics.arc_length(length, turned, curvature) / elapsed}


class DecimatedTrack:
    """The head's path of a run of any length in bounded memory: every :attr:`stride`-th row
    from the first, at most ``capacity`` of them (when full, every other one is dropped and the
    stride doubles), and the last row."""

    def __init__(self, capacity: int = 2048) -> None:
        self.capacity = capacity
        self.stride = 1
        self._rows = 0
        """Rows added."""
        self._kept = np.empty((0, 3))
        self._last = np.empty((0, 3))

    def add(self, time: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
        """The next rows' times [s] and positions [m]."""
        if not len(time):
            return
        rows = np.column_stack([time, x, y]).astype(float)
        self._kept = np.concatenate([self._kept, rows[(-self._rows) % self.stride::self.stride]])
        self._rows += len(rows)
        self._last = rows[-1:]
        while len(self._kept) > self.capacity:
            self._kept = self._kept[::2].copy()
            self.stride *= 2

    def points(self) -> np.ndarray:
        """(n, 3): time [s], x, y [m] of the rows kept, the last row included."""
        if len(self._kept) and len(self._last) and self._kept[-1, 0] == self._last[0, 0]:
            return self._kept.copy()
        return np.concatenate([self._kept, self._last])
