"""FMI 2.0 co-simulation FMUs through fmpy: the only module of the project that imports fmpy.

:class:`FmuModel` reads and extracts an FMU once; :class:`FmuInstance` is one running slave
made from that extracted folder, so restarting a simulation never unzips again. Every FMI
status above fmi2Warning becomes :class:`~orchestration.errors.FmuCallError`. The FMU's log
messages go to Python logging (logger ``orchestration.fmu.<instance>``) and the last few are
kept, so that an error can quote them.

FMI's camelCase stays inside this module.
"""

from __future__ import annotations

import collections
import ctypes
import functools
import hashlib
import itertools
import logging
import os
import shutil
import sys
import tempfile
import weakref
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn, Protocol

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException, printLogMessage
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Real,
    fmi2ValueReference,
)
from fmpy.logging import addLoggerProxy

from orchestration.errors import ConfigError, FmuCallError, Problem

logger = logging.getLogger(__name__)

LOG_LEVELS = (logging.INFO, logging.WARNING, logging.WARNING, logging.ERROR, logging.CRITICAL,
              logging.INFO)
"""Python logging level of an FMU log message, indexed by its fmi2Status."""
STATUS_LABELS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
FMI2_WARNING, FMI2_ERROR = 1, 3
PYTHONFMU_MARKER = "resources/slavemodule.txt"
"""The file that makes an FMU a pythonfmu one."""
LOG_KEPT = 20
"""How many recent log messages an instance keeps for error reports."""


def _level(status: int) -> int:
    return LOG_LEVELS[status] if 0 <= status < len(LOG_LEVELS) else logging.ERROR


_EXTRACTED: set[Path] = set()
"""Every folder an FMU was extracted to in this process (modules loaded from them are FMUs')."""
_TOKENS = itertools.count(1)
_SINKS: weakref.WeakValueDictionary[int, LogSink] = weakref.WeakValueDictionary()
"""Live instances by the componentEnvironment token their FMU passes back to the logger."""


def _dispatch(environment: int | None, instance: bytes, status: int, category: bytes,
              message: bytes) -> None:
    """The one logger callback: fmpy's formatting proxy keeps a single global target.

    Messages of FMUs instantiated elsewhere in the process (with fmpy's default callbacks) go
    where fmpy would send them.
    """
    sink = _SINKS.get(environment or 0)
    if sink is None:
        printLogMessage(environment, instance, status, category, message)
        return
    sink.log_message(status, category.decode("utf-8", errors="replace") if category else "",
                     message.decode("utf-8", errors="replace"))


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)


def exit_without_teardown(status: int) -> NoReturn:
    """End the process with ``status`` now, skipping the interpreter's teardown.

    pythonfmu 0.7.0's FMUs read freed memory when a process that loaded them exits (valgrind
    shows it; seen here as "corrupted double-linked list" and an abort after every test had
    passed), which can turn a finished run's exit status into a crash. What was written is
    flushed first.
    """
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


def console_entry(main: Callable[[], int]) -> NoReturn:
    """Run a command-line ``main`` and end the process with its status (see above)."""
    try:
        status = main()
    except SystemExit as exit_request:  # argparse's errors and --help
        code = exit_request.code
        if isinstance(code, str):
            print(code, file=sys.stderr)
        status = code if isinstance(code, int) else (0 if code is None else 1)
    exit_without_teardown(status)


class LogSink(Protocol):
    def log_message(self, status: int, category: str, text: str) -> None: ...


def logging_callbacks(sink: LogSink) -> fmi2CallbackFunctions:
    """fmi2 callbacks whose log messages reach ``sink.log_message(status, category, text)``.

    For any fmpy host in this process: fmpy's formatting proxy has one global target, so
    every instance shares :func:`_dispatch`, which routes by componentEnvironment. The sink is
    held weakly; keep the callbacks alive as long as the instance.
    """
    token = next(_TOKENS)
    _SINKS[token] = sink
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _LOGGER
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    callbacks.componentEnvironment = token
    addLoggerProxy(ctypes.byref(callbacks))
    return callbacks


@dataclass(frozen=True)
class Variable:
    """One scalar variable of an FMU's model description."""

    name: str
    value_reference: int
    type: str
    """``Real``, ``Integer``, ``Boolean``, ``String`` or ``Enumeration``."""
    causality: str
    variability: str
    unit: str | None = None
    """The declared unit (the variable's or its declared type's), if any."""
    minimum: float | None = None
    maximum: float | None = None
    start: str | None = None
    line: int | None = None
    """Line of the variable in modelDescription.xml."""

    @property
    def settable_during_run(self) -> bool:
        """Inputs and tunable parameters may be set between steps."""
        return self.causality == "input" or (
            self.causality == "parameter" and self.variability == "tunable"
        )

    @property
    def settable_at_start(self) -> bool:
        return self.causality in ("input", "parameter") and self.variability != "constant"


def _bound(text: str | None) -> float | None:
    return None if text is None else float(text)


def _variable(model_variable) -> Variable:
    declared = model_variable.declaredType
    unit = model_variable.unit or (declared.unit if declared is not None else None)
    minimum = model_variable.min if model_variable.min is not None else getattr(declared, "min", None)
    maximum = model_variable.max if model_variable.max is not None else getattr(declared, "max", None)
    return Variable(
        name=model_variable.name,
        value_reference=model_variable.valueReference,
        type=model_variable.type,
        causality=model_variable.causality,
        variability=model_variable.variability,
        unit=unit,
        minimum=_bound(minimum) if model_variable.type == "Real" else None,
        maximum=_bound(maximum) if model_variable.type == "Real" else None,
        start=model_variable.start,
        line=model_variable.sourceline,
    )


class FmuModel:
    """An FMU file, read and extracted once; instantiate it as often as needed."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            description = read_model_description(str(self.path), validate=False)
        except Exception as error:  # fmpy raises plain exceptions for unreadable archives
            raise ConfigError([Problem(f"{self.path}: cannot read the FMU: {error}")]) from error
        if description.fmiVersion != "2.0" or description.coSimulation is None:
            raise ConfigError([Problem(
                f"{self.path}: not an FMI 2.0 co-simulation FMU (fmiVersion "
                f"{description.fmiVersion}, co-simulation {description.coSimulation is not None})"
            )])
        self.model_name: str = description.modelName
        self.guid: str = description.guid
        self.model_identifier: str = description.coSimulation.modelIdentifier
        experiment = description.defaultExperiment
        self.default_step: float | None = (
            float(experiment.stepSize) if experiment is not None and experiment.stepSize else None
        )
        self.variables: dict[str, Variable] = {
            v.name: _variable(v) for v in description.modelVariables
        }
        self._unzip_dir: Path | None = None

    @property
    def unzip_dir(self) -> Path:
        """The extracted FMU, made on first use."""
        if self._unzip_dir is None:
            self._unzip_dir = Path(extract(str(self.path), tempfile.mkdtemp(prefix="orch_fmu_")))
            _EXTRACTED.add(self._unzip_dir)
        return self._unzip_dir

    @functools.cached_property
    def python_modules(self) -> dict[str, str]:
        """For a pythonfmu FMU, each top-level Python module it bundles in resources/ (its
        slave script, its project packages) with a digest of its files; empty otherwise.

        pythonfmu runs every FMU in the host's interpreter, so modules are shared by name.
        pythonfmu's own runtime, bundled in every such FMU, is left out.
        """
        with zipfile.ZipFile(self.path) as archive:
            names = archive.namelist()
            if PYTHONFMU_MARKER not in names:
                return {}
            digests: dict[str, hashlib._Hash] = {}
            for name in sorted(names):
                parts = name.split("/")
                if parts[0] != "resources" or len(parts) < 2 or "__pycache__" in parts:
                    continue
                top = parts[1].removesuffix(".py") if len(parts) == 2 else parts[1]
                if top in ("pythonfmu", "binaries") or (len(parts) == 2 and
                                                        not parts[1].endswith(".py")):
                    continue
                digest = digests.setdefault(top, hashlib.sha256())
                digest.update(name.encode() + b"\0" + archive.read(name))
        return {top: digest.hexdigest() for top, digest in digests.items()}

    def outputs(self) -> list[Variable]:
        return [v for v in self.variables.values() if v.causality == "output"]

    def instantiate(self, instance_name: str,
                    fmi_call_logger: Callable[[str], None] | None = None) -> FmuInstance:
        self._warn_shadowed()
        return FmuInstance(self, instance_name, fmi_call_logger)

    def _warn_shadowed(self) -> None:
        """Warn when the host already imported, from outside any FMU, a module this FMU bundles:
        pythonfmu shares the interpreter, so the FMU will run the host's copy, not its own."""
        for module in self.python_modules:
            loaded = sys.modules.get(module)
            origin = getattr(loaded, "__file__", None) if loaded is not None else None
            if origin and not any(Path(origin).is_relative_to(d) for d in _EXTRACTED):
                logger.warning("%s: the host has already imported '%s' from %s; the FMU will run "
                               "that copy instead of its own", self.path.name, module, origin)

    def close(self) -> None:
        """Delete the extracted folder; instances must be freed first."""
        if self._unzip_dir is not None:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            self._unzip_dir = None


HotCalls = tuple[Callable[[float, float], None], Callable[["RealPort"], None], Callable[["RealPort"], None]]
"""doStep(time, step size), getReal(port) and setReal(port); a status above fmi2Warning raises
FmuCallError."""


def _direct_calls(library: ctypes.CDLL, component: int) -> HotCalls:
    """The hot loop's calls, straight into the library with ready ctypes arguments.

    ``library[name]`` is a fresh function object without argtypes, so ctypes converts nothing:
    0.4 us a call here, against 0.9 us through the function fmpy declares and 2.4 us through its
    wrapper. Each is one Python frame around the C call: it runs every step.
    """
    do_step_c, get_real_c, set_real_c = (library[name] for name in ("fmi2DoStep", "fmi2GetReal", "fmi2SetReal"))
    handle, no_set_state, double = ctypes.c_void_p(component), ctypes.c_int(1), ctypes.c_double

    def do_step(time: float, size: float) -> None:
        status = do_step_c(handle, double(time), double(size), no_set_state)
        if status > FMI2_WARNING:
            raise FmuCallError("fmi2DoStep", status)

    def get_real(port: RealPort) -> None:
        if port.size:
            status = get_real_c(handle, port.value_references, port.count, port.pointer)
            if status > FMI2_WARNING:
                raise FmuCallError("fmi2GetReal", status)

    def set_real(port: RealPort) -> None:
        if port.size:
            status = set_real_c(handle, port.value_references, port.count, port.pointer)
            if status > FMI2_WARNING:
                raise FmuCallError("fmi2SetReal", status)

    return do_step, get_real, set_real


def _traced_calls(fmu: FMU2Slave, component: int) -> HotCalls:
    """The same through fmpy's wrappers, which trace every call (``--fmi-logging``)."""

    def checked(function: str, *args) -> None:
        try:
            getattr(fmu, function)(*args)
        except FMICallException as error:
            raise FmuCallError(function, error.status) from error

    def port_call(function: str) -> Callable[[RealPort], None]:
        return lambda port: port.size and checked(function, component, port.value_references, port.size,
                                                  port.pointer)

    return (lambda time, size: checked("fmi2DoStep", component, time, size, 1),
            port_call("fmi2GetReal"), port_call("fmi2SetReal"))


class RealPort:
    """A fixed list of Real variables read or written together through a numpy buffer.

    ``values`` may be a view into a larger array, so that the master keeps all signals in one
    place; it must be contiguous float64.
    """

    def __init__(self, value_references: Sequence[int], values: np.ndarray) -> None:
        if values.dtype != np.float64 or not values.flags.c_contiguous or values.ndim != 1:
            raise ValueError("a port needs a contiguous 1-d float64 buffer")
        if len(values) != len(value_references):
            raise ValueError("a port needs one value per value reference")
        self.size = len(value_references)
        self.count = ctypes.c_size_t(self.size)
        self.value_references = (fmi2ValueReference * self.size)(*value_references)
        self.values = values
        self.pointer = values.ctypes.data_as(ctypes.POINTER(fmi2Real))


class FmuInstance:
    """One instantiated co-simulation slave, with logging on."""

    def __init__(self, model: FmuModel, instance_name: str,
                 fmi_call_logger: Callable[[str], None] | None = None) -> None:
        self.model = model
        self.name = instance_name
        self.log_messages: collections.deque[str] = collections.deque(maxlen=LOG_KEPT)
        self.errors_logged = 0
        """How many messages the FMU has logged at fmi2Error or fmi2Fatal."""
        self._logger = logging.getLogger(f"{__name__}.{instance_name}")
        self._fmu = FMU2Slave(
            guid=model.guid,
            unzipDirectory=str(model.unzip_dir),
            modelIdentifier=model.model_identifier,
            instanceName=instance_name,
            fmiCallLogger=fmi_call_logger,
        )
        self._callbacks = logging_callbacks(self)
        try:
            self._fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as error:  # fmpy raises a plain Exception when instantiation fails
            raise FmuCallError("fmi2Instantiate", FMI2_ERROR, instance_name,
                               log=self.recent_log()) from error
        self._component = self._fmu.component
        self._freed = False
        self.do_step, self.read, self.write = (
            _traced_calls(self._fmu, self._component) if fmi_call_logger is not None
            else _direct_calls(self._fmu.dll, self._component))

    # --- logging -------------------------------------------------------------------------
    def log_message(self, status: int, category: str, text: str) -> None:
        """Keep one FMU log message and pass it to Python logging."""
        label = STATUS_LABELS[status] if 0 <= status < len(STATUS_LABELS) else str(status)
        self.log_messages.append(f"[{label}] {text}")
        if status >= FMI2_ERROR:
            self.errors_logged += 1
        self._logger.log(_level(status), "%s [%s] %s", self.name, category, text)

    def recent_log(self, count: int = 3) -> list[str]:
        """The last ``count`` log messages, most recent last."""
        return list(self.log_messages)[-count:]

    # --- calls -----------------------------------------------------------------------------
    def _call(self, method: Callable, *args, **kwargs):
        try:
            return method(*args, **kwargs)
        except FMICallException as error:
            raise FmuCallError(error.function, error.status) from error

    def setup_experiment(self, start_time: float, stop_time: float | None = None) -> None:
        self._call(self._fmu.setupExperiment, startTime=start_time,
                   stopTime=stop_time)

    def enter_initialization_mode(self) -> None:
        self._call(self._fmu.enterInitializationMode)

    def exit_initialization_mode(self) -> None:
        self._call(self._fmu.exitInitializationMode)

    def set_value(self, variable: Variable, value: float | int | bool | str) -> None:
        """Set one variable of any type (start values and events; not the hot loop).

        A value the FMU refuses raises FmuCallError, whether it says so by its status or only
        by logging at fmi2Error during the call (as the project's slaves do: pythonfmu makes
        raising unsafe, so they log, keep their state and discard the next step).
        """
        errors = self.errors_logged
        setters = {"Real": (self._fmu.setReal, float), "Integer": (self._fmu.setInteger, int),
                   "Enumeration": (self._fmu.setInteger, int),
                   "Boolean": (self._fmu.setBoolean, bool), "String": (self._fmu.setString, str)}
        setter, convert = setters[variable.type]
        self._call(setter, [variable.value_reference], [convert(value)])
        if self.errors_logged > errors:
            raise FmuCallError(f"fmi2Set{variable.type}", FMI2_ERROR, self.name,
                               log=self.recent_log(self.errors_logged - errors))

    def get_value(self, variable: Variable) -> float | int | bool | str:
        getters = {"Real": self._fmu.getReal, "Integer": self._fmu.getInteger,
                   "Enumeration": self._fmu.getInteger, "Boolean": self._fmu.getBoolean,
                   "String": self._fmu.getString}
        return self._call(getters[variable.type], [variable.value_reference])[0]

    do_step: Callable[[float, float], None]
    """fmi2DoStep(time, step size); a status above fmi2Warning raises FmuCallError."""
    read: Callable[[RealPort], None]
    """fmi2GetReal into ``port.values``."""
    write: Callable[[RealPort], None]
    """fmi2SetReal from ``port.values``."""

    def reset(self) -> None:
        """fmi2Reset: back to the state just after instantiation."""
        self._call(self._fmu.reset)

    def terminate(self) -> None:
        self._call(self._fmu.terminate)

    def free(self) -> None:
        """fmi2FreeInstance and unload the library; safe to call twice."""
        if not self._freed:
            self._freed = True
            self._fmu.freeInstance()
            _SINKS.pop(self._callbacks.componentEnvironment, None)
