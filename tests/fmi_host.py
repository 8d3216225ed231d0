"""A minimal fmpy host for the FMU tests: one instance, its log captured, values by name."""

from __future__ import annotations

from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from orchestration.fmu import PYTHONFMU_MARKER, logging_callbacks

__all__ = ["FMICallException", "Instance"]


class Instance:
    """An initialised co-simulation instance; ``messages`` holds (status, text) of its log.

    A raw fmpy FMU2Slave (``slave``), so the tests see the FMU as any fmpy host does; only the
    log routing is the orchestrator's, which every fmpy host in one process must share.
    """

    def __init__(self, fmu: Path, start: dict[str, float | str] | None = None, logging_on: bool = True,
                 unzipped: str | None = None, initialize: bool = True) -> None:
        self.description = read_model_description(str(fmu))
        self.refs = {v.name: v.valueReference for v in self.description.modelVariables}
        self.unzipped = unzipped or extract(str(fmu))
        self.messages: list[tuple[int, str]] = []
        self._callbacks = logging_callbacks(self)
        self.slave = FMU2Slave(guid=self.description.guid, unzipDirectory=self.unzipped,
                               modelIdentifier=self.description.coSimulation.modelIdentifier,
                               instanceName="instance")
        self.slave.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.time = 0.0
        self.native = not (Path(self.unzipped) / PYTHONFMU_MARKER).exists()
        """A native FMU refuses a bad value in the set call (fmi2Error); pythonfmu's refuse the next
        doStep (fmi2Discard), since an exception in a pythonfmu setter would be fmi2Fatal."""
        self.initialized = False
        for name, value in (start or {}).items():
            self.set(name, value)
        if initialize:  # else the instance waits in initialization mode for initialize()
            self.initialize()

    def initialize(self) -> None:
        """Leave initialization mode."""
        self.slave.exitInitializationMode()
        self.initialized = True

    def log_message(self, status: int, _category: str, text: str) -> None:
        self.messages.append((status, text))

    def set(self, name: str, value: float | str | bool) -> None:
        if isinstance(value, str):
            self.slave.setString([self.refs[name]], [value])
        elif isinstance(value, bool):
            self.slave.setBoolean([self.refs[name]], [value])
        else:
            self.slave.setReal([self.refs[name]], [value])

    def get(self, *names: str) -> list[float]:
        return self.slave.getReal([self.refs[name] for name in names])

    def refuse(self, name: str, value: float | str | bool) -> str:
        """Set a value the FMU must refuse, check that it does as its flavour does, and return
        the logged error; the FMU's time is where it was. (A pythonfmu FMU still in initialization
        mode reports its refusals at the first step.)"""
        logged = len(self.messages)
        if self.native:
            with pytest.raises(FMICallException, match="status 3"):
                self.set(name, value)
        else:
            self.set(name, value)
            if self.initialized:
                with pytest.raises(FMICallException, match="discard"):
                    self.step()
                self.time -= 0.01  # that step did not happen
        errors = [text for status, text in self.messages[logged:] if status == 3]
        assert errors, f"{name} = {value!r} was not refused with a logged error"
        return errors[0]

    def step(self, size: float = 0.01) -> None:
        self.slave.doStep(self.time, size)
        self.time += size

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()
