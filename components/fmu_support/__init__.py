"""What every slave of this project shares: checked inputs and a fixed base step.

pythonfmu maps any Python exception to fmi2Fatal and forwards log messages only when the
instance was created with logging on. A slave built on :class:`CheckedSlave` therefore

* refuses a bad value in its setter *before* touching any state, logs the reason at
  ``fmi2Error`` and raises, so the host sees a non-OK status (fmi2Fatal through pythonfmu)
  and the instance keeps its previous, consistent state;
* refuses a communication step that is not a whole multiple of :attr:`base_step` by returning
  ``False`` from ``do_step`` (fmi2Discard), again with a logged message and no state change.

This package is shipped inside each FMU as a project file; the model packages stay free of FMI.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

Check = Callable[[float], "str | None"]
"""A check returns ``None`` for a valid value, else the reason it is refused."""


def finite(value: float) -> str | None:
    """Refuse NaN and infinities."""
    return None if math.isfinite(value) else "is not finite"


def within(low: float, high: float, *, low_open: bool = False, high_open: bool = False) -> Check:
    """A finite value in [low, high]; either end may be open."""

    def check(value: float) -> str | None:
        if not math.isfinite(value):
            return "is not finite"
        if value < low or (low_open and value == low):
            return f"is below the minimum {low:g}" + (" (exclusive)" if low_open else "")
        if value > high or (high_open and value == high):
            return f"is above the maximum {high:g}" + (" (exclusive)" if high_open else "")
        return None

    return check


def steps_in(step_size: float, base_step: float) -> int | None:
    """How many base steps make ``step_size``; ``None`` unless it is a whole, positive multiple."""
    if not (math.isfinite(step_size) and step_size > 0.0):
        return None
    count = round(step_size / base_step)
    if count < 1 or abs(count * base_step - step_size) > 1e-9 * max(1.0, step_size):
        return None
    return count


class CheckedSlave(Fmi2Slave):
    """An Fmi2Slave whose real inputs and parameters are validated and whose step is fixed.

    Subclasses register variables with :meth:`register_real`, giving a getter, an optional
    setter and a check, and implement :meth:`advance`, which runs a whole number of base steps.
    """

    base_step: float = 0.01
    """The model's own update period [s]; every communication step must be a multiple of it."""

    def register_real(
        self,
        name: str,
        causality: Fmi2Causality,
        getter: Callable[[], float],
        setter: Callable[[float], Any] | None = None,
        check: Check = finite,
        variability: Fmi2Variability | None = None,
        **attributes: Any,
    ) -> None:
        """Register a Real whose setter runs ``check`` first and refuses a bad value."""
        if variability is None:
            variability = (
                Fmi2Variability.tunable
                if causality == Fmi2Causality.parameter
                else Fmi2Variability.continuous
            )
        checked_setter = None
        if setter is not None:

            def checked_setter(value: float, _name=name, _setter=setter, _check=check) -> None:
                value = float(value)
                problem = _check(value)
                if problem is not None:
                    self.refuse(f"{_name} = {value!r} {problem}; the value is refused and nothing changed")
                _setter(value)

        self.register_variable(
            Real(name, causality=causality, variability=variability, getter=getter,
                 setter=checked_setter, **attributes)
        )

    def refuse(self, message: str) -> None:
        """Log ``message`` at fmi2Error and raise, which pythonfmu turns into a non-OK status."""
        self.log(message, status=Fmi2Status.error)
        raise ValueError(message)

    def do_step(self, current_time: float, step_size: float) -> bool:
        count = steps_in(step_size, self.base_step)
        if count is None:
            self.log(
                f"communication step {step_size!r} s at t = {current_time!r} s is not a whole "
                f"multiple of the {self.base_step:g} s base step; the step is refused",
                status=Fmi2Status.error,
            )
            return False
        return self.advance(count)

    def advance(self, count: int) -> bool:
        """Run ``count`` base steps; return False (fmi2Discard) to refuse."""
        raise NotImplementedError
