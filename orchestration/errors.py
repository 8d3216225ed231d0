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

    def __init__(self, problems: Iterable[Problem], source: str | None = None) -> None:
        self.problems: tuple[Problem, ...] = tuple(problems)
        self.source = source
        super().__init__("\n".join(p.describe(source) for p in self.problems))


class FmuCallError(CosimError):
    """An FMI function returned Error, Fatal or Discard (FMPy's ``FMICallException``).

    ``component``, ``time`` and ``log`` are filled in by the master, which knows them.
    """

    code = ErrorCode.MODEL_ERROR
    STATUS_NAMES: Sequence[str] = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

    def __init__(
        self,
        function: str,
        status: int,
        component: str | None = None,
        time: float | None = None,
        log: Sequence[str] = (),
    ) -> None:
        self.function = function
        self.status = status
        self.component = component
        self.time = time
        self.log = tuple(log)
        super().__init__(self._message())

    @property
    def status_name(self) -> str:
        """``fmi2Error``, ``fmi3Discard``, ...: the version is the function's."""
        names = self.STATUS_NAMES
        prefix = "fmi3" if self.function.startswith("fmi3") else "fmi2"
        return f"{prefix}{names[self.status]}" if 0 <= self.status < len(names) else str(self.status)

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
