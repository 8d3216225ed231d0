"""A minimal fmpy host for the FMU tests: one instance, its log captured, values by name."""

from __future__ import annotations

from ctypes import byref
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException, calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

__all__ = ["FMICallException", "Instance"]

_LOGS: dict[str, list[tuple[int, str]]] = {}


def _log(_environment, instance_name: bytes, status: int, _category: bytes, message: bytes) -> None:
    _LOGS.setdefault(instance_name.decode(), []).append((status, message.decode()))


# fmpy's native logger proxy keeps one Python logger, so all instances share it, keyed by name.
_CALLBACKS = fmi2CallbackFunctions()
_CALLBACKS.logger = fmi2CallbackLoggerTYPE(_log)
_CALLBACKS.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
_CALLBACKS.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
addLoggerProxy(byref(_CALLBACKS))


class Instance:
    """An initialised co-simulation instance; ``messages`` holds (status, text) of its log."""

    def __init__(self, fmu: Path, start: dict[str, float | str] | None = None, logging_on: bool = True,
                 unzipped: str | None = None) -> None:
        self.description = read_model_description(str(fmu))
        self.refs = {v.name: v.valueReference for v in self.description.modelVariables}
        self.unzipped = unzipped or extract(str(fmu))
        name = f"instance{len(_LOGS)}"
        self.messages: list[tuple[int, str]] = _LOGS.setdefault(name, [])
        self.slave = FMU2Slave(guid=self.description.guid, unzipDirectory=self.unzipped,
                               modelIdentifier=self.description.coSimulation.modelIdentifier,
                               instanceName=name)
        self.slave.instantiate(callbacks=_CALLBACKS, loggingOn=logging_on)
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for name, value in (start or {}).items():
            self.set(name, value)
        self.slave.exitInitializationMode()
        self.time = 0.0

    def set(self, name: str, value: float | str) -> None:
        if isinstance(value, str):
            self.slave.setString([self.refs[name]], [value])
        else:
            self.slave.setReal([self.refs[name]], [value])

    def get(self, *names: str) -> list[float]:
        return self.slave.getReal([self.refs[name] for name in names])

    def step(self, size: float = 0.01) -> None:
        self.slave.doStep(self.time, size)
        self.time += size

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()
