"""An FMU's log messages, routed per instance to Python logging and kept for error reports.

fmpy's formatting proxy for FMI 2 keeps one global target, so every instance in the process
shares one logger callback, which finds the instance by the componentEnvironment token its FMU
passes back (FMI 3: by instanceEnvironment). Messages of FMUs instantiated elsewhere in the
process (with fmpy's default callbacks) go where fmpy would send them.
"""

from __future__ import annotations

import collections
import ctypes
import itertools
import logging
import weakref
from typing import Protocol

from fmpy import calloc, free
from fmpy.fmi1 import printLogMessage
from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import fmi3LogMessageCallback
from fmpy.fmi3 import printLogMessage as print_fmi3_log_message
from fmpy.logging import addLoggerProxy

from nacpg_cosim.orchestration.errors import FmiStatus

LOG_LEVELS = {FmiStatus.OK: logging.INFO, FmiStatus.Warning: logging.WARNING,
              FmiStatus.Discard: logging.WARNING, FmiStatus.Error: logging.ERROR,
              FmiStatus.Fatal: logging.CRITICAL, FmiStatus.Pending: logging.INFO}
"""Python logging level of an FMU log message by its status (the same in FMI 2 and 3)."""
LOG_KEPT = 20
"""How many recent log messages an instance keeps for error reports."""


class LogSink(Protocol):
    def log_message(self, status: int, category: str, text: str) -> None: ...


_TOKENS = itertools.count(1)
_SINKS: weakref.WeakValueDictionary[int, LogSink] = weakref.WeakValueDictionary()
"""Live sinks by the environment token their FMU passes back to the logger."""


def _deliver(sink: LogSink, status: int, category: bytes | None, message: bytes) -> None:
    sink.log_message(status, category.decode("utf-8", errors="replace") if category else "",
                     message.decode("utf-8", errors="replace"))


def _dispatch(environment: int | None, instance: bytes, status: int, category: bytes,
              message: bytes) -> None:
    """The one FMI 2 logger callback, routed by componentEnvironment."""
    sink = _SINKS.get(environment or 0)
    if sink is None:
        printLogMessage(environment, instance, status, category, message)
        return
    _deliver(sink, status, category, message)


def _dispatch_fmi3(environment: int | None, status: int, category: bytes, message: bytes) -> None:
    """The one FMI 3 logMessage callback, routed by instanceEnvironment as :func:`_dispatch`
    routes by componentEnvironment (FMI 3's messages come formatted and without the instance
    name)."""
    sink = _SINKS.get(environment or 0)
    if sink is None:
        print_fmi3_log_message(environment, status, category, message)
        return
    _deliver(sink, status, category, message)


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
FMI3_LOG_MESSAGE = fmi3LogMessageCallback(_dispatch_fmi3)
"""The logMessage callback to give fmi3InstantiateCoSimulation, with an environment token of
:func:`register`."""


def register(sink: LogSink) -> int:
    """A new environment token whose log messages reach ``sink`` (held weakly)."""
    token = next(_TOKENS)
    _SINKS[token] = sink
    return token


def unregister(token: int) -> None:
    """No more messages to the sink of ``token`` (its instance is freed)."""
    _SINKS.pop(token, None)


def logging_callbacks(sink: LogSink) -> fmi2CallbackFunctions:
    """fmi2 callbacks whose log messages reach ``sink.log_message(status, category, text)``.

    For any fmpy host in this process: every instance shares :func:`_dispatch`, which routes by
    componentEnvironment. The sink is held weakly; keep the callbacks alive as long as the
    instance.
    """
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _LOGGER
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    callbacks.componentEnvironment = register(sink)
    addLoggerProxy(ctypes.byref(callbacks))
    return callbacks


def instance_logger(instance_name: str) -> logging.Logger:
    """The Python logger an instance's FMU log messages go to (``nacpg_cosim.orchestration.fmi.logs.<name>``),
    the same for every instance of that name in the process."""
    return logging.getLogger(f"{__name__}.{instance_name}")


class InstanceLog:
    """What one instance keeps of its FMU's log: a :class:`LogSink` that passes each message to
    :func:`instance_logger` and keeps the last :data:`LOG_KEPT`, so that an error can quote them."""

    def __init__(self, instance_name: str) -> None:
        self.instance_name = instance_name
        self.messages: collections.deque[str] = collections.deque(maxlen=LOG_KEPT)
        """``[status] text`` of each recent message, most recent last."""
        self.errors = 0
        """How many messages the FMU has logged at Error or Fatal."""
        self.last_status: int = FmiStatus.OK
        self._logger = instance_logger(instance_name)

    def log_message(self, status: int, category: str, text: str) -> None:
        """Keep one FMU log message and pass it to Python logging."""
        known = FmiStatus.of(status)
        self.messages.append(f"[{known.name if isinstance(known, FmiStatus) else status}] {text}")
        self.last_status = status
        if status >= FmiStatus.Error:
            self.errors += 1
        self._logger.log(LOG_LEVELS.get(known, logging.ERROR), "%s [%s] %s", self.instance_name, category, text)

    def recent(self, count: int = 3) -> list[str]:
        """The last ``count`` log messages, most recent last."""
        return list(self.messages)[-count:]
