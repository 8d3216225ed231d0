"""Smooth set-point transitions: how an abrupt input becomes a C1 ramp of bounded speed.

With theta = A * y, a step in the amplitude A is a step in theta unless the gain itself moves
smoothly. :class:`Transition` moves a value from where it is, with the speed it
has, to a new target along a cubic Hermite curve that ends at rest. Its duration is chosen so
that the peak speed of a transition from rest is ``rate``: for a cubic from rest to rest the peak
speed is 1.5 * |change| / duration. The value stays continuous, and so does its speed when a new target
arrives mid-way in the same direction; the transition ends exactly at the target and never
overshoots it.
"""

from __future__ import annotations

import math

MIN_DURATION = 0.05
"""Shortest transition [s], so that even a tiny step is spread over a few control periods."""


class Transition:
    """A scalar that follows its target along bounded-speed cubic segments."""

    __slots__ = ("value", "speed", "target", "_start", "_start_speed", "_duration", "_elapsed")

    def __init__(self, value: float) -> None:
        self.value = value
        """Current value."""
        self.speed = 0.0
        """Current rate of change [unit/s]."""
        self.target = value
        """Where the value is heading."""
        self._start = value
        self._start_speed = 0.0
        self._duration = 0.0
        self._elapsed = 0.0

    @property
    def active(self) -> bool:
        """True while the value is still moving towards its target."""
        return self._elapsed < self._duration

    def jump(self, value: float) -> None:
        """Set value and target at once, at rest (used before a run starts)."""
        self.value = self.target = self._start = value
        self.speed = self._start_speed = 0.0
        self._duration = self._elapsed = 0.0

    def retarget(self, target: float, rate: float) -> None:
        """Head for ``target`` from the current value; peak speed about ``rate`` from rest.

        The segment never leaves the interval between its start and ``target``: it keeps the
        current speed when that already points at the target (shortening the segment if needed
        so that it cannot overshoot; a cubic ending at rest is monotone while v0 T <= 3 |change|),
        and starts from rest when the new target reverses the motion, trading a kink in the
        rate for no overshoot.
        """
        change = target - self.value
        speed = self.speed if self.speed * change > 0.0 else 0.0
        duration = max(MIN_DURATION, 1.5 * abs(change) / rate) if rate > 0 else MIN_DURATION
        if speed:
            duration = max(min(duration, 3.0 * abs(change) / abs(speed)), MIN_DURATION)
            speed = math.copysign(min(abs(speed), 3.0 * abs(change) / duration), speed)
        self.target = target
        self._start = self.value
        self._start_speed = speed
        self._duration = duration
        self._elapsed = 0.0

    def displace(self, offset: float, rate: float) -> None:
        """Move the value by ``offset`` at once, then head back for the same target."""
        self.value += offset
        self.retarget(self.target, rate)

    def advance(self, dt: float) -> None:
        """Move on by ``dt`` seconds."""
        self._elapsed += dt
        duration = self._duration
        if self._elapsed >= duration:
            self.value, self.speed = self.target, 0.0
            self._duration = self._elapsed = 0.0
            return
        s = self._elapsed / duration
        s2 = s * s
        s3 = s2 * s
        start, scaled_speed, target = self._start, self._start_speed * duration, self.target
        self.value = (
            (2 * s3 - 3 * s2 + 1) * start + (s3 - 2 * s2 + s) * scaled_speed + (3 * s2 - 2 * s3) * target
        )
        self.speed = (
            (6 * s2 - 6 * s) * start + (3 * s2 - 4 * s + 1) * scaled_speed + (6 * s - 6 * s2) * target
        ) / duration
