"""Timed events, replayed by a manipulator before the step they are due (libcosim's scenario).

An event holds values for inputs and tunable parameters; :class:`ScenarioManager` applies each
one just before the master step whose start time equals the event's time, so the outputs
recorded at that time are still the old ones.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

from nacpg_cosim.orchestration.system import TimedAssignments
from nacpg_cosim.orchestration.values import Assignment

logger = logging.getLogger(__name__)


class ScenarioManager:
    """Replays :class:`~nacpg_cosim.orchestration.system.TimedAssignments` in step order."""

    def __init__(self, events: Sequence[TimedAssignments],
                 apply: Callable[[Sequence[Assignment]], None]) -> None:
        self._events = sorted(events, key=lambda event: event.step)
        self._apply = apply
        self._next = 0
        self._next_step = self._events[0].step if self._events else None

    def restart(self) -> None:
        """Arm every event again (after a reset)."""
        self._next = 0
        self._next_step = self._events[0].step if self._events else None

    @property
    def next_step(self) -> int | None:
        """The step of the next event due, None if none is."""
        return self._next_step

    def step_commencing(self, step: int) -> None:
        """Apply the events due at ``step`` (a cheap comparison when none is)."""
        while self._next_step is not None and self._next_step <= step:
            event = self._events[self._next]
            logger.info("step %d: %s", step, ", ".join(str(a) for a in event.assignments))
            self._apply(event.assignments)
            self._next += 1
            self._next_step = (self._events[self._next].step
                               if self._next < len(self._events) else None)
