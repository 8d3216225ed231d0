"""The orchestrator's errors: one base class with a code, as libcosim's ``cosim::error``."""

from __future__ import annotations

import enum
from collections.abc import Iterable, Sequence
from dataclasses import dataclass


class ErrorCode(enum.Enum):
    """What went wrong, for callers that branch on it (the CLI maps it to an exit status)."""

    INVALID_CONFIG = "invalid_config"
    """The scenario or system is wrong: nothing was run."""
    MODEL_ERROR = "model_error"
    """An FMU refused a call or failed."""
    SIMULATION_ERROR = "simulation_error"
    """The master was used out of order (e.g. stepping before initializing)."""


class FmiStatus(enum.IntEnum):
    """The status an FMI function returns, of either version: fmi2Status, and fmi3Status, which
    has the same values for the same meanings, without Pending. (pythonfmu's own ``Fmi2Status``,
    which the slaves log with, is another enum.)"""

    OK = 0
    Warning = 1
    Discard = 2
    """The call could not be done; the FMU is unchanged (a refused step or value)."""
    Error = 3
    """The instance is unusable until reset; fmi2Terminate may not be called."""
    Fatal = 4
    """Every instance of the FMU is unusable."""
    Pending = 5
    """An asynchronous doStep is still running (FMI 2 only; the master never asks for one)."""

    @classmethod
    def of(cls, status: int) -> FmiStatus | int:
        """``status`` as a member, or as it is if no FMI status has that value."""
        try:
            return cls(status)
        except ValueError:
            return status

    def label(self, function: str = "") -> str:
        """``fmi2Error``, ``fmi3Discard``, ...: the FMI version of ``function``'s name."""
        return f"{'fmi3' if function.startswith('fmi3') else 'fmi2'}{self.name}"


class CosimError(Exception):
    """Base class of every error the orchestrator raises."""

    code: ErrorCode = ErrorCode.SIMULATION_ERROR

    def __init__(self, message: str, code: ErrorCode | None = None) -> None:
        super().__init__(message)
        if code is not None:
            self.code = code


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a scenario, with the line of the file it comes from when known."""

    message: str
    """What is wrong, naming the offending key or value."""
    line: int | None = None
    """1-based line in the scenario file."""

    def describe(self, source: str | None = None) -> str:
        where = f"{source or '<scenario>'}:{self.line}" if self.line else (source or "<scenario>")
        return f"{where}: {self.message}"


class ConfigError(CosimError):
    """Every problem found in a scenario, reported at once (as FMPy's ``ValidationError``)."""

    code = ErrorCode.INVALID_CONFIG

    def __init__(self, problems: Iterable[Problem], source: str | None = None, partial: object = None) -> None:
        self.problems: tuple[Problem, ...] = tuple(problems)
        self.source = source
        self.partial = partial
        """A scenario file's readable part (a ``Scenario``: every component, the times, the
        connections, events and outputs that could be read), when that is enough to check it
        against its FMUs too, so that their problems are reported with the file's; else None."""
        super().__init__("\n".join(p.describe(source) for p in self.problems))


class FmuCallError(CosimError):
    """An FMI function returned Error, Fatal or Discard (FMPy's ``FMICallException``).

    ``component``, ``time`` and ``log`` are filled in by the master, which knows them.
    """

    code = ErrorCode.MODEL_ERROR

    def __init__(
        self,
        function: str,
        status: int,
        component: str | None = None,
        time: float | None = None,
        log: Sequence[str] = (),
    ) -> None:
        self.function = function
        self.status: FmiStatus | int = FmiStatus.of(status)
        """What it returned; an int only if that is no FMI status."""
        self.component = component
        self.time = time
        self.log = tuple(log)
        super().__init__(self._message())

    @property
    def status_name(self) -> str:
        """``fmi2Error``, ``fmi3Discard``, ...: the version is the function's."""
        status = self.status
        return status.label(self.function) if isinstance(status, FmiStatus) else str(status)

    def _message(self) -> str:
        who = f"component '{self.component}'" if self.component else "an FMU"
        when = f" at t = {self.time:.6g} s" if self.time is not None else ""
        text = f"{who}: {self.function} returned {self.status_name}{when}"
        if self.log:
            text += "; FMU log: " + " | ".join(self.log)
        return text

    def located(self, component: str, time: float | None, log: Sequence[str]) -> FmuCallError:
        """The same failure, naming the component, the time and the FMU's log lines."""
        return FmuCallError(self.function, self.status, component, time, log)
