"""A minimal fmpy host for the FMU tests: one instance, its log captured, values by name; over
FMI 2.0 (:class:`Instance`) or FMI 3.0 co-simulation (:class:`Instance3`)."""

from __future__ import annotations

import sys
from pathlib import Path
from types import ModuleType

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from nacpg_cosim.orchestration.errors import FmiStatus
from nacpg_cosim.orchestration.fmi import PYTHONFMU_MARKER, logging_callbacks

__all__ = ["FMICallException", "Instance", "Instance3", "assert_bundled_copy_ran"]


def assert_bundled_copy_ran(instance: Instance, host_module: ModuleType) -> None:
    """A pythonfmu FMU ran its own bundled copy of ``host_module`` (``nacpg_cosim.nacpg.model``
    -> ``nacpg.model`` in an FMU's resources), not the host's: a comparison of the FMU with the
    pure model compares two copies of the model. Nothing to check for a native FMU."""
    if not instance.native:
        bundled = sys.modules[host_module.__name__.removeprefix("nacpg_cosim.")]
        assert bundled is not host_module and Path(bundled.__file__).parts[-3] == "resources", bundled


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
        self.slave = self._open(logging_on)
        self.time = 0.0
        self.native = not (Path(self.unzipped) / PYTHONFMU_MARKER).exists()
        """A native FMU refuses a bad value in the set call (fmi2Error); pythonfmu's refuse the next
        doStep (fmi2Discard), since an exception in a pythonfmu setter would be fmi2Fatal."""
        self.initialized = False
        for name, value in (start or {}).items():
            self.set(name, value)
        if initialize:  # else the instance waits in initialization mode for initialize()
            self.initialize()

    def _open(self, logging_on: bool):
        """The instance, in initialization mode from t = 0."""
        self._callbacks = logging_callbacks(self)
        slave = FMU2Slave(guid=self.description.guid, unzipDirectory=self.unzipped,
                          modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName="instance")
        slave.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        return slave

    def initialize(self) -> None:
        """Leave initialization mode."""
        self.slave.exitInitializationMode()
        self.initialized = True

    def log_message(self, status: int, _category: str, text: str) -> None:
        self.messages.append((status, text))

    SETTERS = {str: "setString", bool: "setBoolean", float: "setReal"}
    GET_FLOAT = "getReal"
    STATE_CALLS = ("getFMUstate", "serializeFMUstate", "deSerializeFMUstate", "setFMUstate", "freeFMUstate")
    """The slave's functions by value type and for FMU states: FMI 2.0's here."""

    def set(self, name: str, value: float | str | bool) -> None:
        kind = type(value) if isinstance(value, (str, bool)) else float
        getattr(self.slave, self.SETTERS[kind])([self.refs[name]], [value])

    def get(self, *names: str) -> list[float]:
        return getattr(self.slave, self.GET_FLOAT)([self.refs[name] for name in names])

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
                    self.step()  # refused: the host's time stays where it was
        errors = [text for status, text in self.messages[logged:] if status == FmiStatus.Error]
        assert errors, f"{name} = {value!r} was not refused with a logged error"
        return errors[0]

    def step(self, size: float = 0.01) -> None:
        self.slave.doStep(self.time, size)
        self.time += size

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


class Instance3(Instance):
    """The same host over FMI 3.0 co-simulation: a raw fmpy FMU3Slave, whose logger (no format
    string, no instance name) fills ``messages`` directly."""

    SETTERS = {str: "setString", bool: "setBoolean", float: "setFloat64"}
    GET_FLOAT = "getFloat64"
    STATE_CALLS = ("getFMUState", "serializeFMUState", "deserializeFMUState", "setFMUState", "freeFMUState")

    def _open(self, logging_on: bool) -> FMU3Slave:
        slave = FMU3Slave(guid=self.description.guid, unzipDirectory=self.unzipped,
                          modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName="instance")
        slave.instantiate(loggingOn=logging_on, logMessage=self.log_message3)
        slave.enterInitializationMode(startTime=0.0)
        return slave

    def log_message3(self, _environment, status: int, category: bytes, message: bytes) -> None:
        self.log_message(status, category.decode(), message.decode())
