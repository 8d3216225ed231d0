"""The documented input ranges of the rhythm generators, and the check that enforces them.

Each model setter checks its value here before it changes anything, so a refused value leaves
the state as it was; the FMU adapters report the same messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Range:
    """A closed or half-open interval of valid values for one kind of input."""

    low: float
    high: float
    low_open: bool = False
    high_open: bool = False
    unit: str = ""
    """SI unit of the values, empty for a ratio."""

    def problem(self, value: float) -> str | None:
        """Why ``value`` is refused, or None when it is valid."""
        if not math.isfinite(value):
            return "is not finite"
        if value < self.low or (self.low_open and value == self.low):
            return f"must be {'>' if self.low_open else '>='} {self.low:g}{self._unit_suffix}"
        if value > self.high or (self.high_open and value == self.high):
            return f"must be {'<' if self.high_open else '<='} {self.high:g}{self._unit_suffix}"
        return None

    @property
    def _unit_suffix(self) -> str:
        return f" {self.unit}" if self.unit else ""


OMEGA_MAX = 50.0
"""Largest angular frequency [rad/s] (about 8 Hz: 12 samples a period at 10 ms)."""

AMPLITUDE_MAX = math.pi
"""Largest joint amplitude A [rad]."""

RANGES: dict[str, Range] = {
    "omega": Range(0.0, OMEGA_MAX, low_open=True, unit="rad/s"),
    "amplitude": Range(0.0, AMPLITUDE_MAX, unit="rad"),
    "offset": Range(-1.0, 1.0),
    "asymmetry": Range(-1.0, 1.0, low_open=True, high_open=True),
    "phase": Range(-math.inf, math.inf, unit="rad"),
    "lag": Range(-2 * math.pi, 2 * math.pi, unit="rad"),
}
"""Valid values by input kind: omega, amplitude A, offset b, asymmetry h_a, set phase, lag."""


def check(kind: str, value: float, name: str | None = None) -> float:
    """Return ``value`` as a float, or raise ValueError naming the input and the value."""
    value = float(value)
    problem = RANGES[kind].problem(value)
    if problem is not None:
        raise ValueError(f"{name or kind} = {value!r} {problem}")
    return value
