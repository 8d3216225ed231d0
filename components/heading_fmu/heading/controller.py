"""The heading controller: a PI law on the wrapped heading error, sampled every 10 ms.

Each tick reads the inputs held since the last one (the fish's heading psi, the commanded heading,
the head's x, y) and sets the outputs held until the next: the offsets b_k of the NA-CPG's
joints. In waypoint mode the commanded heading is the direction from the head to the current
waypoint, and the next waypoint is taken once the head is within the acceptance radius.

The head yaws with every tail beat (about 30 deg peak to peak at the paper's initial gait), so
the law acts on the heading averaged over a trailing window of one gait period, which removes
that ripple and its harmonics: psi_mean = psi + mean_j wrap(psi_j - psi) over the last samples
psi_j (at most ``window`` seconds of them), which turns whole circles as the fish does.

The law, with e = wrap(command - psi_mean) in (-pi, pi] and I the integral term::

    v = k_p e + I,   u = clamp(v, -b_max, b_max),   b_k = TURN w_k u

and I += k_i e dt on every tick but those where v is beyond a limit and e pushes it further
(conditional integration: the integral does not wind up while the output is saturated). Every
operation is odd in (e, I), so a mirrored error gives the mirrored output bit for bit; the
outputs stay within b_max <= 1, the NA-CPG's range of b, when every |w_k| <= 1.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from .angles import wrap

JOINTS = 4
MAX_WINDOW_TICKS = 200
"""The longest averaging window, in ticks (2 s)."""
MAX_WAYPOINTS = 8
"""How many waypoints the parameters hold (FMI 2.0 has no arrays: wp_x_1 .. wp_x_8)."""
PERIOD = 0.01
"""The controller's sampling period [s], the NA-CPG's."""
TURN = -1.0
"""The sign that makes a positive u turn the fish left (psi increasing): an offset b > 0 on every
joint of the NA-CPG turns it right (psi decreasing; measured in docs/heading.md)."""


@dataclass(frozen=True)
class Gains:
    """The parameters of the law."""

    k_p: float = 1.0
    """Proportional gain [1/rad]: offset ratio per radian of heading error."""
    k_i: float = 0.1
    """Integral gain [1/(rad s)]."""
    b_max: float = 0.3
    """Limit of |u| [1], in (0, 1]: the NA-CPG's offsets stay within their range [-1, 1]."""
    weights: tuple[float, ...] = (1.0,) * JOINTS
    """w_k: the share of u each joint's offset takes [1], each in [-1, 1]."""
    window: float = 1.0
    """The heading's averaging window [s], the gait period, rounded to whole ticks: 0.01 .. 2 s."""

    @property
    def window_ticks(self) -> int:
        """The window in ticks."""
        return math.floor(self.window / PERIOD + 0.5)

    def __post_init__(self) -> None:
        for name in ("k_p", "k_i"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} = {value!r} must be finite and >= 0")
        if not (0.0 < self.b_max <= 1.0):
            raise ValueError(f"b_max = {self.b_max!r} must be > 0 and <= 1")
        if not (PERIOD <= self.window <= MAX_WINDOW_TICKS * PERIOD):
            raise ValueError(f"window = {self.window!r} s must be within {PERIOD:g} .. {MAX_WINDOW_TICKS * PERIOD:g} s")
        if len(self.weights) != JOINTS or not all(-1.0 <= w <= 1.0 for w in self.weights):
            raise ValueError(f"weights = {self.weights!r} must be {JOINTS} values in [-1, 1]")


@dataclass(frozen=True)
class Course:
    """Waypoint mode: the waypoints in order and the radius within which one counts as reached."""

    waypoints: tuple[tuple[float, float], ...] = ()
    """(x, y) [m] of each waypoint, at most :data:`MAX_WAYPOINTS`; none: heading mode."""
    acceptance_radius: float = 0.3
    """[m], > 0."""

    def __post_init__(self) -> None:
        if len(self.waypoints) > MAX_WAYPOINTS:
            raise ValueError(f"{len(self.waypoints)} waypoints given; at most {MAX_WAYPOINTS}")
        if not all(len(p) == 2 and all(math.isfinite(c) for c in p) for p in self.waypoints):
            raise ValueError(f"waypoints = {self.waypoints!r} must be finite (x, y) pairs")
        if not (math.isfinite(self.acceptance_radius) and self.acceptance_radius > 0.0):
            raise ValueError(f"acceptance_radius = {self.acceptance_radius!r} m must be finite and > 0")


@dataclass
class HeadingLaw:
    """The law's state and outputs; :meth:`tick` advances it by one sampling period."""

    gains: Gains = field(default_factory=Gains)
    course: Course = field(default_factory=Course)
    integral: float = 0.0
    """I [1]."""
    psi_mean: float = 0.0
    """The heading averaged over the window at the last tick [rad]."""
    error: float = 0.0
    """The wrapped heading error e of the last tick [rad]."""
    heading_cmd: float = 0.0
    """The commanded heading of the last tick [rad]: the input's, or towards the waypoint."""
    u: float = 0.0
    """The limited law output of the last tick [1]."""
    reached: int = 0
    """Waypoints reached so far; the one steered to is ``course.waypoints[reached]``."""
    samples: deque = field(default_factory=deque)
    """The last headings psi, oldest first, at most the window's ticks."""

    @property
    def offsets(self) -> list[float]:
        """b_1 .. b_4 [1], the NA-CPG's offsets."""
        return [TURN * w * self.u for w in self.gains.weights]

    def heading_to_course(self, command: float, x: float, y: float) -> float:
        """The commanded heading [rad]: ``command`` in heading mode; else towards the current
        waypoint, after taking the next while the head is within the acceptance radius of it; the
        last target once every waypoint is reached."""
        points = self.course.waypoints
        if not points:
            return command
        radius2 = self.course.acceptance_radius * self.course.acceptance_radius
        while self.reached < len(points):
            dx, dy = points[self.reached][0] - x, points[self.reached][1] - y
            if dx * dx + dy * dy > radius2:
                return math.atan2(dy, dx)
            self.reached += 1
        return self.heading_cmd

    def tick(self, psi: float, psi_cmd: float, x: float = 0.0, y: float = 0.0) -> None:
        """One sampling period with the inputs held during it."""
        g = self.gains
        self.samples.append(psi)
        if len(self.samples) > g.window_ticks:
            self.samples.popleft()
        total = 0.0
        for sample in self.samples:  # in order, as the C model adds them
            total += wrap(sample - psi)
        self.psi_mean = psi + total / len(self.samples)
        self.heading_cmd = self.heading_to_course(psi_cmd, x, y)
        self.error = wrap(self.heading_cmd - self.psi_mean)
        v = g.k_p * self.error + self.integral
        self.u = min(max(v, -g.b_max), g.b_max)
        winding = (v > g.b_max and self.error > 0.0) or (v < -g.b_max and self.error < 0.0)
        if not winding:
            self.integral += g.k_i * self.error * PERIOD

