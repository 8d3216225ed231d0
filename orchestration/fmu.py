"""FMI 2.0 and 3.0 co-simulation FMUs through fmpy: the only module of the project that imports fmpy.

:class:`FmuModel` reads and extracts an FMU once; :class:`FmuInstance` is one running slave
made from that extracted folder, so restarting a simulation never unzips again. Every FMI
status above Warning becomes :class:`~nacpg_cosim.orchestration.errors.FmuCallError`. The FMU's log
messages go to Python logging (logger ``nacpg_cosim.orchestration.fmu.<instance>``) and the last few are
kept, so that an error can quote them.

An FMI 3.0 FMU runs as an FMI 2.0 one does: instantiated without event mode, early return or
intermediate update, which every co-simulation FMU must accept; what needs more (clocks) is
refused when the model description is read (:func:`unsupported_features`). Its arrays have the
shapes their Dimension elements give at instantiation (a structural parameter's start value,
which the master does not change): a port reads or writes whole arrays, row-major, and FMI 3's
get and set are told the number of values as well as the number of value references.

FMI's camelCase stays inside this module.
"""

from __future__ import annotations

import collections
import ctypes
import functools
import hashlib
import itertools
import logging
import math
import os
import shutil
import tempfile
import weakref
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Protocol

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy import platform as FMPY_FMI2_PLATFORM
from fmpy import platform_tuple as FMI3_PLATFORM
from fmpy import sharedLibraryExtension as LIBRARY_EXTENSION
from fmpy.fmi1 import FMICallException, printLogMessage
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2LastSuccessfulTime,
    fmi2Terminated,
    fmi2ValueReference,
)
from fmpy.fmi3 import (
    FMU3Slave,
    fmi3Boolean,
    fmi3Float64,
    fmi3InstanceEnvironment,
    fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback,
)
from fmpy.fmi3 import printLogMessage as print_fmi3_log_message
from fmpy.logging import addLoggerProxy

from nacpg_cosim.orchestration.errors import ConfigError, CosimError, Fmi2Status, FmuCallError, Problem
from nacpg_cosim.orchestration.pythonfmu_exit import RUNTIMES
from nacpg_cosim.orchestration.units import SI_EXPONENTS, UnitDefinitions

logger = logging.getLogger(__name__)

LOG_LEVELS = {Fmi2Status.OK: logging.INFO, Fmi2Status.Warning: logging.WARNING,
              Fmi2Status.Discard: logging.WARNING, Fmi2Status.Error: logging.ERROR,
              Fmi2Status.Fatal: logging.CRITICAL, Fmi2Status.Pending: logging.INFO}
"""Python logging level of an FMU log message by its status (the same in FMI 2 and 3)."""
FMI_VERSIONS = ("2.0", "3.0")
FMI2_PLATFORM = FMI3_PLATFORM if FMI3_PLATFORM.startswith("aarch64-") else FMPY_FMI2_PLATFORM
"""The binaries/ folder of an FMI 2.0 FMU for this host: the standard's ``linux64``, ``win64``,
...; FMI 2.0 names no ARM platform, so there FMI 3.0's tuple (``aarch64-linux``), as the Reference
FMUs do. fmpy 0.3.32 looks in ``linux64`` on ARM too, so an instance names its library itself."""
PYTHONFMU_MARKER = "resources/slavemodule.txt"
"""The file that makes an FMU a pythonfmu (or pythonfmu3) one."""
PYTHONFMU_RUNTIMES = RUNTIMES
"""The runtime packages pythonfmu and pythonfmu3 bundle in every FMU they build."""
INTEGER_RANGES = {f"{sign}Int{bits}": ((0, 2**bits - 1) if sign else (-2**(bits - 1), 2**(bits - 1) - 1))
                  for sign in ("", "U") for bits in (8, 16, 32, 64)}
INTEGER_RANGES["Integer"] = INTEGER_RANGES["Int32"]
"""The integer types (FMI 3's sized ones, FMI 2's 32-bit Integer) and the values each can hold."""
FLOAT32_MAX = float(np.finfo(np.float32).max)
"""The largest finite Float32: a value beyond becomes an infinity in the FMU."""
KINDS = {"Real": "Real", "Float64": "Real", "Float32": "Real", "Integer": "Integer",
         "Enumeration": "Integer", **dict.fromkeys(INTEGER_RANGES, "Integer"), "Boolean": "Boolean",
         "String": "String", "Binary": "Binary", "Clock": "Clock"}
"""The kind of value of each FMI 2 and FMI 3 variable type."""
SIGNAL_TYPES = ("Real", "Float64")
"""The types of the master's float64 signals, its hot path."""
VALUE_DTYPES: dict[tuple[str, str], np.dtype | None] = {
    **{("2.0", t): np.dtype(d) for t, d in (("Real", "float64"), ("Integer", "int32"),
                                             ("Boolean", "int32"))},
    **{("3.0", t): np.dtype(t.lower()) for t in ("Float64", "Float32", *(
        f"{sign}Int{bits}" for sign in ("", "U") for bits in (8, 16, 32, 64)))},
    ("3.0", "Boolean"): np.dtype(np.bool_), ("2.0", "String"): None, ("3.0", "String"): None,
}
"""The numpy type of a get/set accessor's values (fmi2Boolean is a C int), by FMI version;
None for String, read as Python text."""
HEX_PREFIX = "0x"
"""How Binary values are written, in the CSV and in scenarios: 0x then two hex digits a byte."""
LOG_KEPT = 20
"""How many recent log messages an instance keeps for error reports."""


_BUNDLED: dict[str, tuple[str, Path]] = {}
"""Each Python module that a pythonfmu FMU instantiated in this process bundles, with its digest
and that FMU (the first to bring it): see :meth:`FmuModel.claim_bundled_modules`."""
_TOKENS = itertools.count(1)
_SINKS: weakref.WeakValueDictionary[int, LogSink] = weakref.WeakValueDictionary()
"""Live instances by the componentEnvironment token their FMU passes back to the logger."""


def _deliver(sink: LogSink, status: int, category: bytes | None, message: bytes) -> None:
    sink.log_message(status, category.decode("utf-8", errors="replace") if category else "",
                     message.decode("utf-8", errors="replace"))


def _dispatch(environment: int | None, instance: bytes, status: int, category: bytes,
              message: bytes) -> None:
    """The one FMI 2 logger callback: fmpy's formatting proxy keeps a single global target.

    Messages of FMUs instantiated elsewhere in the process (with fmpy's default callbacks) go
    where fmpy would send them.
    """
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
_LOGGER_FMI3 = fmi3LogMessageCallback(_dispatch_fmi3)
_NO_INTERMEDIATE_UPDATE = fmi3IntermediateUpdateCallback()
"""A NULL intermediateUpdate: the FMU must not call it."""


class LogSink(Protocol):
    def log_message(self, status: int, category: str, text: str) -> None: ...


def logging_callbacks(sink: LogSink) -> fmi2CallbackFunctions:
    """fmi2 callbacks whose log messages reach ``sink.log_message(status, category, text)``.

    For any fmpy host in this process: fmpy's formatting proxy has one global target, so
    every instance shares :func:`_dispatch`, which routes by componentEnvironment. The sink is
    held weakly; keep the callbacks alive as long as the instance.
    """
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _LOGGER
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    callbacks.componentEnvironment = _register(sink)
    addLoggerProxy(ctypes.byref(callbacks))
    return callbacks


def _register(sink: LogSink) -> int:
    """A new environment token whose log messages reach ``sink`` (held weakly)."""
    token = next(_TOKENS)
    _SINKS[token] = sink
    return token


@dataclass(frozen=True)
class Variable:
    """One variable of an FMU's model description: a scalar, or an FMI 3.0 array."""

    name: str
    value_reference: int
    type: str
    """As the model description says: FMI 2's ``Real``, ``Integer``, ``Boolean``, ``String``,
    ``Enumeration``; FMI 3's ``Float64``, ``Float32``, ``Int8`` ... ``UInt64``, ``Boolean``,
    ``String``, ``Enumeration``, ``Binary``."""
    causality: str
    variability: str
    unit: str | None = None
    """The declared unit (the variable's or its declared type's), if any."""
    minimum: float | None = None
    maximum: float | None = None
    start: str | None = None
    initial: str | None = None
    """``exact``, ``approx``, ``calculated``, or None where the model description leaves the
    default."""
    line: int | None = None
    """Line of the variable in modelDescription.xml."""
    items: tuple[tuple[str, int], ...] = ()
    """An Enumeration's declared items, (name, value) in the order of its type."""
    shape: tuple[int, ...] = ()
    """An array's shape, from its Dimension elements (empty for a scalar)."""
    max_size: int | None = None
    """A Binary's declared maxSize (the variable's or its type's): the most bytes it holds."""

    @property
    def size(self) -> int:
        """How many values it holds: 1 for a scalar."""
        return math.prod(self.shape)

    def element_names(self, component: str) -> list[str]:
        """The recorded columns of ``component.name``: itself for a scalar; one per element
        of an array, row-major as FMI 3.0 serialises it, named with 0-based indices as fmpy
        names them (``c.y[0]``, ``c.A[1,2]``)."""
        name = f"{component}.{self.name}"
        if not self.shape:
            return [name]
        return [f"{name}[{','.join(map(str, index))}]" for index in np.ndindex(*self.shape)]

    @property
    def kind(self) -> str:
        """``Real``, ``Integer`` (Enumeration included), ``Boolean``, ``String`` or ``Binary``,
        whichever the FMI version."""
        return KINDS[self.type]

    @property
    def is_signal(self) -> bool:
        """The master connects and records it (Real, Float64)."""
        return self.type in SIGNAL_TYPES

    @property
    def settable_during_run(self) -> bool:
        """Inputs and tunable parameters may be set between steps."""
        return self.causality == "input" or (
            self.causality == "parameter" and self.variability == "tunable"
        )

    @property
    def settable_at_start(self) -> bool:
        """Inputs and parameters, and the outputs and locals with an exact or approximate
        start value (an initial state): FMI allows setting them before initialization."""
        if self.variability == "constant":
            return False
        return self.causality in ("input", "parameter") or (
            self.causality in ("output", "local") and self.initial in ("exact", "approx"))


def _bound(text: str | None, integer: bool) -> float | int | None:
    """A declared min or max: exactly, for an integer type."""
    if text is None:
        return None
    return int(text) if integer else float(text)


def _variable(model_variable, max_sizes: dict[str, int]) -> Variable:
    declared = model_variable.declaredType
    unit = model_variable.unit or (declared.unit if declared is not None else None)
    minimum = model_variable.min if model_variable.min is not None else getattr(declared, "min", None)
    maximum = model_variable.max if model_variable.max is not None else getattr(declared, "max", None)
    integer = model_variable.type in INTEGER_RANGES or model_variable.type == "Enumeration"
    bounded = KINDS.get(model_variable.type) == "Real" or integer
    lowest, highest = INTEGER_RANGES.get(model_variable.type, (None, None))
    return Variable(
        name=model_variable.name,
        value_reference=model_variable.valueReference,
        type=model_variable.type,
        causality=model_variable.causality,
        variability=model_variable.variability,
        unit=unit,
        minimum=_bound(minimum, integer) if bounded and minimum is not None else lowest,
        maximum=_bound(maximum, integer) if bounded and maximum is not None else highest,
        start=model_variable.start,
        initial=model_variable.initial,
        line=model_variable.sourceline,
        items=tuple((item.name, int(item.value)) for item in declared.items)
        if model_variable.type == "Enumeration" and declared is not None else (),
        shape=tuple(model_variable.shape or ()),
        max_size=max_sizes.get(model_variable.name),
    )


def binary_max_sizes(description_xml: bytes) -> dict[str, int]:
    """The maxSize of each Binary variable that declares one, on itself or its BinaryType (fmpy
    does not read it)."""
    root = ET.fromstring(description_xml)
    types = {element.get("name"): element.get("maxSize") for element in root.iter("BinaryType")}
    sizes = {}
    for element in root.iter("Binary"):
        size = element.get("maxSize") or types.get(element.get("declaredType"))
        if size is not None:
            sizes[element.get("name")] = int(size)
    return sizes


def hex_text(data: bytes) -> str:
    """A Binary value as the master writes it: ``0x`` then two hex digits a byte."""
    return HEX_PREFIX + data.hex()


def _base_unit(base) -> tuple[float, float, tuple[int, ...]] | None:
    if base is None:
        return None
    return (float(base.factor), float(base.offset),
            tuple(int(getattr(base, name) or 0) for name in SI_EXPONENTS))


def unsupported_features(description) -> list[str]:
    """What of an FMI 3.0 model description the master cannot run, one line per variable:
    clocks (and clocked variables) need event mode."""
    found = []
    for variable in description.modelVariables:
        where = f"variable '{variable.name}' (modelDescription.xml line {variable.sourceline})"
        if variable.type == "Clock":
            found.append(f"{where} is a Clock: clocks need event mode, which the master does not use")
        elif variable.clocks:
            found.append(f"{where} is clocked: clocks need event mode, which the master does not use")
    return found


MAX_NAMED_ENTRIES = 5
"""Illegal archive entries named at most, of one FMU."""


class FmuModel:
    """An FMU file, read and extracted once; instantiate it as often as needed."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            description = read_model_description(str(self.path), validate=False)
        except Exception as error:  # fmpy raises plain exceptions for unreadable archives
            raise ConfigError([Problem(f"{self.path}: cannot read the FMU: {error}")]) from error
        illegal = [name for name in self._archive_names() if _leaves_folder(name)]
        if illegal:
            raise ConfigError([Problem(f"{self.path}: illegal path in the archive: {name!r} (absolute, or "
                                       "leaving the FMU's folder); the FMU is refused, nothing is extracted")
                               for name in illegal[:MAX_NAMED_ENTRIES]])
        if description.fmiVersion not in FMI_VERSIONS or description.coSimulation is None:
            raise ConfigError([Problem(
                f"{self.path}: not an FMI 2.0 or 3.0 co-simulation FMU (fmiVersion "
                f"{description.fmiVersion}, co-simulation {description.coSimulation is not None})"
            )])
        if description.fmiVersion == "3.0":
            unsupported = unsupported_features(description)
            if unsupported:
                raise ConfigError([Problem(f"{self.path}: {text}") for text in unsupported])
        self.fmi_version: str = description.fmiVersion
        """``2.0`` or ``3.0``."""
        self.model_name: str = description.modelName
        self.guid: str = description.guid
        self.model_identifier: str = description.coSimulation.modelIdentifier
        self.once_per_process: bool = bool(description.coSimulation.canBeInstantiatedOnlyOncePerProcess)
        """canBeInstantiatedOnlyOncePerProcess: its library keeps global state, so a second
        instance needs a copy of its own (another :class:`FmuModel` of the same file: another
        extraction, another library in memory)."""
        experiment = description.defaultExperiment
        self.default_experiment: dict[str, float] = {
            key: float(getattr(experiment, attribute)) for key, attribute in (
                ("start_time", "startTime"), ("stop_time", "stopTime"), ("step_size", "stepSize"))
            if experiment is not None and getattr(experiment, attribute) not in (None, "")}
        """The DefaultExperiment's startTime, stopTime and stepSize that the FMU gives, as
        ``start_time``, ``stop_time``, ``step_size``."""
        self.default_step: float | None = self.default_experiment.get("step_size")
        self.unit_definitions = UnitDefinitions(
            base={unit.name: _base_unit(unit.baseUnit) for unit in description.unitDefinitions},
            display={unit.name: {display.name: (float(display.factor), float(display.offset))
                                 for display in unit.displayUnits}
                     for unit in description.unitDefinitions})
        """Its UnitDefinitions, which start values may be given in."""
        self._binaries = sorted({name.split("/")[1] for name in self._archive_names()
                                 if name.startswith("binaries/") and name.count("/") == 2
                                 and not name.endswith("/")})
        max_sizes = binary_max_sizes(self._read("modelDescription.xml")) if any(
            v.type == "Binary" for v in description.modelVariables) else {}
        self.variables: dict[str, Variable] = {
            v.name: _variable(v, max_sizes) for v in description.modelVariables
        }
        self._unzip_dir: Path | None = None

    def _read(self, name: str) -> bytes:
        if self.path.is_dir():
            return (self.path / name).read_bytes()
        with zipfile.ZipFile(self.path) as archive:
            return archive.read(name)

    def _archive_names(self) -> list[str]:
        if self.path.is_dir():
            return [str(p.relative_to(self.path)) for p in self.path.rglob("*") if p.is_file()]
        with zipfile.ZipFile(self.path) as archive:
            return archive.namelist()

    def platform_problem(self) -> str | None:
        """Why this host cannot load the FMU's binary, if it cannot: no
        ``binaries/<platform>/<modelIdentifier>`` for this platform."""
        platform = INTERFACES[self.fmi_version].platform
        library = f"binaries/{platform}/{self.model_identifier}{LIBRARY_EXTENSION}"
        if library in self._archive_names():
            return None
        others = ", ".join(self._binaries) or "none"
        return (f"{self.path.name} has no binary for this platform, {platform} (no {library}); "
                f"it has binaries for: {others}; rebuild or export the FMU for {platform}")

    @property
    def unzip_dir(self) -> Path:
        """The extracted FMU, made on first use."""
        if self._unzip_dir is None:
            self._unzip_dir = Path(extract(str(self.path), tempfile.mkdtemp(prefix="orch_fmu_")))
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
                if top in (*PYTHONFMU_RUNTIMES, "binaries") or (len(parts) == 2 and
                                                        not parts[1].endswith(".py")):
                    continue
                digest = digests.setdefault(top, hashlib.sha256())
                digest.update(name.encode() + b"\0" + archive.read(name))
        return {top: digest.hexdigest() for top, digest in digests.items()}

    def outputs(self) -> list[Variable]:
        return [v for v in self.variables.values() if v.causality == "output"]

    def instantiate(self, instance_name: str, fmi_call_logger: Callable[[str], None] | None = None,
                    end_requests: list[tuple[str, float]] | None = None) -> FmuInstance:
        """A new instance; see :class:`FmuInstance` for ``end_requests``."""
        if self.python_modules:
            self.claim_bundled_modules()
        return FmuInstance(self, instance_name, fmi_call_logger, end_requests)

    def claim_bundled_modules(self) -> None:
        """Register the Python modules this pythonfmu FMU brings into the process, after
        :func:`bundled_conflict` found none that clashes; ConfigError if one does."""
        conflict = bundled_conflict(self)
        if conflict is not None:
            raise ConfigError([Problem(conflict)])
        for module, digest in self.python_modules.items():
            _BUNDLED.setdefault(module, (digest, self.path))

    def close(self) -> None:
        """Delete the extracted folder; instances must be freed first."""
        if self._unzip_dir is not None:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            self._unzip_dir = None


def _leaves_folder(name: str) -> bool:
    """Whether the archive entry ``name`` would be extracted outside the FMU's folder: an absolute
    path (``/x``, ``C:x``, ``\\x``) or one with a ``..`` part, with either slash."""
    path = PurePosixPath(name.replace("\\", "/"))
    return path.is_absolute() or ".." in path.parts or (len(name) > 1 and name[1] == ":")


def bundled_conflict(model: FmuModel, neighbours: Sequence[FmuModel] = ()) -> str | None:
    """Why the pythonfmu FMU ``model`` cannot run beside ``neighbours`` and the FMUs already
    instantiated in this process; None if it can.

    pythonfmu imports an FMU's modules by name (its slave script, its project packages) into
    the one interpreter of the process, so two FMUs that bundle a module of the same name share
    whichever copy was imported first. That is right only if both bundle the same files. (The
    host's own code is ``nacpg_cosim.*`` and never takes an FMU's place.)
    """
    seen = dict(_BUNDLED)
    for neighbour in neighbours:
        for module, digest in neighbour.python_modules.items():
            seen.setdefault(module, (digest, neighbour.path))
    for module, digest in model.python_modules.items():
        first_digest, first = seen.get(module, (digest, model.path))
        if first_digest != digest:
            return (f"{model.path} and {first} bundle different versions of the Python module '{module}': "
                    f"pythonfmu imports both into the one interpreter of a process, where {model.path.name} "
                    f"would run the copy of {first.name}; build both from the same sources")
    return None


PortCall = Callable[["Port"], None]
HotCalls = tuple[Callable[[float, float], None], Callable[[str], PortCall]]
"""doStep(time, step size), and what makes the get or set function (named) of a port; a status
above Warning raises FmuCallError."""


@dataclass(frozen=True)
class FmiInterface:
    """What differs between FMI 2.0 and 3.0 for this master: names and argument lists."""

    version: str
    prefix: str
    get_real: str
    set_real: str
    values_counted: bool
    """FMI 3's get and set take the number of values after the values."""
    enumeration_accessor: str
    """The get/set function suffix for Enumeration variables."""

    @property
    def do_step(self) -> str:
        return f"{self.prefix}DoStep"

    @property
    def real_accessor(self) -> str:
        return self.get_real.removeprefix(f"{self.prefix}Get")

    @property
    def platform(self) -> str:
        """The binaries/ folder this host loads: ``linux64`` (FMI 2), ``x86_64-linux`` (FMI 3)."""
        return FMI3_PLATFORM if self.prefix == "fmi3" else FMI2_PLATFORM

    def accessor(self, variable_type: str) -> str:
        """``Real``, ``Float64``, ... : the suffix of the get/set functions of a type."""
        return self.enumeration_accessor if variable_type == "Enumeration" else variable_type


FMI2 = FmiInterface("2.0", "fmi2", "fmi2GetReal", "fmi2SetReal", False, "Integer")
FMI3 = FmiInterface("3.0", "fmi3", "fmi3GetFloat64", "fmi3SetFloat64", True, "Int64")
INTERFACES = {interface.version: interface for interface in (FMI2, FMI3)}


def _step_flags(interface: FmiInterface) -> tuple[tuple, ctypes.c_bool | None]:
    """doStep's arguments after the step size, and the flag an FMI 3 FMU sets to ask the master
    to end the simulation (None for FMI 2).

    Both say noSetFMUStatePriorToCurrentPoint; FMI 3 adds eventHandlingNeeded,
    terminateSimulation, earlyReturn and lastSuccessfulTime, which it writes.
    """
    if interface is FMI2:
        return (ctypes.c_int(1),), None
    event, terminate, early = fmi3Boolean(), fmi3Boolean(), fmi3Boolean()
    last_successful = fmi3Float64()
    return ((fmi3Boolean(True), ctypes.byref(event), ctypes.byref(terminate), ctypes.byref(early),
             ctypes.byref(last_successful)), terminate)


def _direct_calls(library: ctypes.CDLL, component: int, interface: FmiInterface,
                  step_flags: tuple, ended: Callable[[float, float], bool]) -> HotCalls:
    """The hot loop's calls, straight into the library with ready ctypes arguments.

    ``library[name]`` is a fresh function object without argtypes, so ctypes converts nothing:
    0.4 us a call here, against 0.9 us through the function fmpy declares and 2.4 us through its
    wrapper. Each is one Python frame around the C call: it runs every step.
    """
    do_step_c = library[interface.do_step]
    handle, double = ctypes.c_void_p(component), ctypes.c_double
    warning, discard = int(Fmi2Status.Warning), int(Fmi2Status.Discard)  # plain ints: compared every call

    def do_step(time: float, size: float) -> None:
        status = do_step_c(handle, double(time), double(size), *step_flags)
        if status > warning and not (status == discard and ended(time, size)):
            raise FmuCallError(interface.do_step, status)

    def port_call(function: str) -> PortCall:
        function_c = library[function]

        def call(port: Port) -> None:
            if port.size:
                status = function_c(handle, *port.arguments)
                if status > warning:
                    raise FmuCallError(function, status)
        return call

    return do_step, port_call


def _traced_calls(fmu: FMU2Slave | FMU3Slave, component: int, interface: FmiInterface,
                  step_flags: tuple, ended: Callable[[float, float], bool]) -> HotCalls:
    """The same through fmpy's wrappers, which trace every call (``--fmi-logging``)."""

    def checked(function: str, *args) -> None:
        try:
            getattr(fmu, function)(*args)
        except FMICallException as error:
            if not (function == interface.do_step and error.status == Fmi2Status.Discard and ended(*args[1:3])):
                raise FmuCallError(function, error.status) from error

    def port_call(function: str) -> PortCall:
        return lambda port: port.size and checked(function, component, *port.traced_arguments)

    return (lambda time, size: checked(interface.do_step, component, time, size, *step_flags),
            port_call)


def value_count(value_references: Sequence[int], sizes: Sequence[int] | None) -> int:
    """How many values a port of ``value_references`` holds: one per element of each (``sizes``,
    default one each)."""
    return len(value_references) if sizes is None else sum(sizes)


class Port:
    """A fixed list of variables of one accessor type (Real, Integer, ... in FMI 2; Float64,
    Int8, ... in FMI 3) read or written together through a numpy buffer of that type; make it
    with :meth:`FmuInstance.port`.

    ``values`` may be a view into a larger array, so that the master keeps all its float64
    signals in one place; it must be contiguous and of the accessor's type. An FMI 3 array
    takes as many consecutive values as it has elements (``sizes``: per value reference,
    default 1).
    """

    def __init__(self, value_references: Sequence[int], values: np.ndarray,
                 interface: FmiInterface = FMI2, accessor: str | None = None,
                 sizes: Sequence[int] | None = None) -> None:
        self.accessor = accessor or interface.real_accessor
        dtype = VALUE_DTYPES[(interface.version, self.accessor)]
        if values.dtype != dtype or not values.flags.c_contiguous or values.ndim != 1:
            raise ValueError(f"a {self.accessor} port needs a contiguous 1-d {dtype} buffer")
        self._bind(value_references, values, interface,
                   values.ctypes.data_as(ctypes.POINTER(np.ctypeslib.as_ctypes_type(dtype))), sizes)

    def _bind(self, value_references: Sequence[int], values, interface: FmiInterface,
              pointer, sizes: Sequence[int] | None) -> None:
        if len(values) != value_count(value_references, sizes):
            raise ValueError("a port needs one value per element of each value reference")
        if len(values) != len(value_references) and not interface.values_counted:
            raise ValueError(f"FMI {interface.version} has no arrays: one value per value reference")
        self.size = len(value_references)
        """How many value references."""
        self.value_count = len(values)
        """How many values: one per element of each."""
        self.count = ctypes.c_size_t(self.size)
        self.value_references = (fmi2ValueReference * self.size)(*value_references)
        self.values = values
        self.pointer = pointer
        self.arguments = (self.value_references, self.count, self.pointer,
                          *((ctypes.c_size_t(self.value_count),) if interface.values_counted else ()))
        """The get/set function's arguments after the instance."""
        self.traced_arguments = (self.value_references, self.size, self.pointer,
                                 *((self.value_count,) if interface.values_counted else ()))
        """The same with the counts as ints, which fmpy's call tracing needs."""


class StringPort(Port):
    """A :class:`Port` of String variables: ``values`` is a list of str, copied from the FMU's
    buffers after each read (they are the FMU's until its next call) and encoded before each
    write."""

    def __init__(self, value_references: Sequence[int], interface: FmiInterface = FMI2,
                 sizes: Sequence[int] | None = None) -> None:
        self.accessor = "String"
        count = value_count(value_references, sizes)
        self._buffer = (ctypes.c_char_p * count)()
        self._bind(value_references, [""] * count, interface, self._buffer, sizes)

    def decode(self) -> None:
        """After a read: the FMU's strings into ``values``."""
        self.values[:] = [(text or b"").decode("utf-8", errors="replace") for text in self._buffer]

    def encode(self) -> None:
        """Before a write: ``values`` into the buffer (which keeps the bytes alive)."""
        for position, text in enumerate(self.values):
            self._buffer[position] = str(text).encode("utf-8")


class BinaryPort(StringPort):
    """A :class:`Port` of FMI 3 Binary variables: ``values`` is a list of hex text
    (:func:`hex_text`), copied from the FMU's buffers after each read and turned into bytes,
    which the port keeps alive, before each write. fmi3Get/SetBinary take the values' sizes
    before the values."""

    def __init__(self, value_references: Sequence[int], interface: FmiInterface = FMI3,
                 sizes: Sequence[int] | None = None) -> None:
        self.accessor = "Binary"
        count = value_count(value_references, sizes)
        self._buffer = (ctypes.POINTER(ctypes.c_uint8) * count)()
        self._sizes = (ctypes.c_size_t * count)()
        self._written: list[ctypes.Array | None] = [None] * count
        self._bind(value_references, [HEX_PREFIX] * count, interface, self._buffer, sizes)
        values_count = ctypes.c_size_t(self.value_count)
        self.arguments = (self.value_references, self.count, self._sizes, self._buffer, values_count)
        self.traced_arguments = (self.value_references, self.size, self._sizes, self._buffer,
                                 self.value_count)

    def decode(self) -> None:
        self.values[:] = [hex_text(ctypes.string_at(pointer, size) if pointer else b"")
                          for pointer, size in zip(self._buffer, self._sizes)]

    def encode(self) -> None:
        for position, text in enumerate(self.values):
            data = bytes.fromhex(text[len(HEX_PREFIX):])
            self._written[position] = kept = (ctypes.c_uint8 * max(len(data), 1)).from_buffer_copy(
                data.ljust(1, b"\0"))
            self._buffer[position] = ctypes.cast(kept, ctypes.POINTER(ctypes.c_uint8))
            self._sizes[position] = len(data)


def instance_logger(instance_name: str) -> logging.Logger:
    """The Python logger an instance's FMU log messages go to (``nacpg_cosim.orchestration.fmu.<name>``),
    the same for every instance of that name in the process."""
    return logging.getLogger(f"{__name__}.{instance_name}")


class FmuInstance:
    """One instantiated co-simulation slave (FMI 2.0 or 3.0), with logging on.

    An FMU may end the simulation, FMI 3 from doStep (terminateSimulation), FMI 2 by discarding
    a step and saying fmi2Terminated: that is no error; the instance appends ``(its name, the
    time it reached)`` to ``end_requests`` (a list the master shares between its instances, to
    look at after each step) and carries on.
    """

    def __init__(self, model: FmuModel, instance_name: str,
                 fmi_call_logger: Callable[[str], None] | None = None,
                 end_requests: list[tuple[str, float]] | None = None) -> None:
        self.model = model
        self.name = instance_name
        self.interface = INTERFACES[model.fmi_version]
        self.end_requests = [] if end_requests is None else end_requests
        self.log_messages: collections.deque[str] = collections.deque(maxlen=LOG_KEPT)
        self.errors_logged = 0
        """How many messages the FMU has logged at Error or Fatal."""
        self._last_log_status = Fmi2Status.OK
        self._logger = instance_logger(instance_name)
        self._start_time, self._stop_time = 0.0, None
        instantiate = self._instantiate_fmi3 if self.interface is FMI3 else self._instantiate_fmi2
        try:
            instantiate(fmi_call_logger)
        except Exception as error:  # fmpy raises a plain Exception when instantiation fails
            function = "fmi3InstantiateCoSimulation" if self.interface is FMI3 else "fmi2Instantiate"
            raise FmuCallError(function, Fmi2Status.Error, instance_name,
                               log=[*self.recent_log(), str(error)]) from error
        self._component = self._fmu.component
        self._freed = False
        step_flags, terminate = _step_flags(self.interface)
        self.do_step, self._port_call = (
            _traced_calls(self._fmu, self._component, self.interface, step_flags, self._ended_by_discard)
            if fmi_call_logger is not None
            else _direct_calls(self._fmu.dll, self._component, self.interface, step_flags, self._ended_by_discard))
        self.read = self._port_call(self.interface.get_real)
        self.write = self._port_call(self.interface.set_real)
        self._typed_calls: dict[str, tuple[PortCall, PortCall]] = {}
        if terminate is not None:
            self.do_step = self._reporting_end_requests(self.do_step, terminate)

    def _instantiate_fmi2(self, fmi_call_logger: Callable[[str], None] | None) -> None:
        library = self.model.unzip_dir / "binaries" / FMI2_PLATFORM / (self.model.model_identifier + LIBRARY_EXTENSION)
        self._fmu = FMU2Slave(guid=self.model.guid, unzipDirectory=str(self.model.unzip_dir),
                              modelIdentifier=self.model.model_identifier, instanceName=self.name,
                              fmiCallLogger=fmi_call_logger, libraryPath=str(library))
        self._callbacks = logging_callbacks(self)
        self._environment = self._callbacks.componentEnvironment
        self._fmu.instantiate(callbacks=self._callbacks, loggingOn=True)

    def _instantiate_fmi3(self, fmi_call_logger: Callable[[str], None] | None) -> None:
        """fmi3InstantiateCoSimulation without event mode, early return or intermediate
        update, with the log routed by instanceEnvironment (fmpy's instantiate passes none)."""
        fmu = FMU3Slave(guid=self.model.guid, unzipDirectory=str(self.model.unzip_dir),
                        modelIdentifier=self.model.model_identifier, instanceName=self.name,
                        fmiCallLogger=fmi_call_logger)
        self._fmu = fmu
        self._environment = _register(self)
        resources = os.path.join(fmu.unzipDirectory, "resources") + os.path.sep
        fmu.component = fmu.fmi3InstantiateCoSimulation(
            self.name.encode(), self.model.guid.encode(), resources.encode(), fmi3Boolean(False),
            fmi3Boolean(True), fmi3Boolean(False), fmi3Boolean(False), None, 0,
            fmi3InstanceEnvironment(self._environment), _LOGGER_FMI3, _NO_INTERMEDIATE_UPDATE)
        if not fmu.component:
            raise RuntimeError("fmi3InstantiateCoSimulation returned NULL")

    def _ended_by_discard(self, time: float, size: float) -> bool:
        """After a discarded FMI 2 doStep: whether the FMU asks to end the simulation
        (fmi2Terminated), as fmpy and fmusim ask; if so its request joins ``end_requests``, at
        fmi2LastSuccessfulTime. An FMU that cannot say is taken as failed, and so is one whose
        last log message is an error: pythonfmu says fmi2Terminated after every discarded step,
        also the steps its slaves refuse (they log why at fmi2Error)."""
        if self.interface is not FMI2 or self._last_log_status >= Fmi2Status.Error:
            return False
        try:
            if not self._fmu.getBooleanStatus(fmi2Terminated):
                return False
            reached = self._fmu.getRealStatus(fmi2LastSuccessfulTime)
        except FMICallException:
            return False
        end = time + size
        self.end_requests.append((self.name, end if abs(reached - end) <= 1e-9 * max(1.0, abs(end)) else reached))
        return True

    def _reporting_end_requests(self, do_step: Callable[[float, float], None],
                                terminate: ctypes.c_bool) -> Callable[[float, float], None]:
        requests, name = self.end_requests, self.name

        def do_step_reporting(time: float, size: float) -> None:
            do_step(time, size)
            if terminate.value:
                requests.append((name, time + size))
        return do_step_reporting

    def port(self, value_references: Sequence[int], values: np.ndarray | None = None,
             variable_type: str | None = None, sizes: Sequence[int] | None = None) -> Port:
        """A :class:`Port` for this instance's FMI version: of Real/Float64 variables over
        ``values``, or of another ``variable_type`` over a new buffer (a :class:`StringPort`
        for String); ``sizes`` gives each variable's element count (arrays)."""
        if variable_type is None or variable_type in SIGNAL_TYPES:
            return Port(value_references, values, self.interface, sizes=sizes)
        accessor = self.interface.accessor(variable_type)
        if accessor == "String":
            return StringPort(value_references, self.interface, sizes)
        if accessor == "Binary":
            return BinaryPort(value_references, self.interface, sizes)
        dtype = VALUE_DTYPES[(self.interface.version, accessor)]
        return Port(value_references, np.zeros(value_count(value_references, sizes), dtype), self.interface,
                    accessor, sizes)

    def _calls(self, accessor: str) -> tuple[PortCall, PortCall]:
        calls = self._typed_calls.get(accessor)
        if calls is None:
            prefix = self.interface.prefix
            calls = self._typed_calls[accessor] = (self._port_call(f"{prefix}Get{accessor}"),
                                                   self._port_call(f"{prefix}Set{accessor}"))
        return calls

    def read_port(self, port: Port) -> None:
        """Read a port of any type (:attr:`read` is the Real one's, for the hot loop)."""
        if self._freed:
            raise CosimError(f"component '{self.name}': its FMU instance is freed")
        self._calls(port.accessor)[0](port)
        if isinstance(port, StringPort):
            port.decode()

    def write_port(self, port: Port) -> None:
        """Write a port of any type."""
        if self._freed:
            raise CosimError(f"component '{self.name}': its FMU instance is freed")
        if isinstance(port, StringPort):
            port.encode()
        self._calls(port.accessor)[1](port)

    # --- logging -------------------------------------------------------------------------
    def log_message(self, status: int, category: str, text: str) -> None:
        """Keep one FMU log message and pass it to Python logging."""
        known = Fmi2Status.of(status)
        self.log_messages.append(f"[{known.name if isinstance(known, Fmi2Status) else status}] {text}")
        self._last_log_status = status
        if status >= Fmi2Status.Error:
            self.errors_logged += 1
        self._logger.log(LOG_LEVELS.get(known, logging.ERROR), "%s [%s] %s", self.name, category, text)

    def recent_log(self, count: int = 3) -> list[str]:
        """The last ``count`` log messages, most recent last."""
        return list(self.log_messages)[-count:]

    # --- calls -----------------------------------------------------------------------------
    def _call(self, method: Callable, *args, **kwargs):
        if self._freed:  # the library may be unloaded: a call would crash the process
            raise CosimError(f"component '{self.name}': its FMU instance is freed")
        try:
            return method(*args, **kwargs)
        except FMICallException as error:
            raise FmuCallError(error.function, error.status) from error

    def setup_experiment(self, start_time: float, stop_time: float | None = None) -> None:
        """fmi2SetupExperiment; FMI 3 takes the times in fmi3EnterInitializationMode."""
        if self.interface is FMI3:
            self._start_time, self._stop_time = start_time, stop_time
            return
        self._call(self._fmu.setupExperiment, startTime=start_time, stopTime=stop_time)

    def enter_initialization_mode(self) -> None:
        if self.interface is FMI3:
            self._call(self._fmu.enterInitializationMode, startTime=self._start_time,
                       stopTime=self._stop_time)
            return
        self._call(self._fmu.enterInitializationMode)

    def exit_initialization_mode(self) -> None:
        self._call(self._fmu.exitInitializationMode)

    def set_value(self, variable: Variable, value: float | int | bool | str | tuple) -> None:
        """Set one variable of any type (start values and events; not the hot loop); an array
        from a tuple of all its values, row-major.

        A value the FMU refuses raises FmuCallError, whether it says so by its status or only
        by logging at Error during the call (as the project's slaves do: pythonfmu makes
        raising unsafe, so they log, keep their state and discard the next step).
        """
        errors = self.errors_logged
        accessor = self.interface.accessor(variable.type)
        convert = {"Real": float, "Integer": int, "Boolean": bool, "String": str,
                   "Binary": bytes}[variable.kind]
        values = [convert(v) for v in value] if variable.shape else [convert(value)]
        self._call(getattr(self._fmu, f"set{accessor}"), [variable.value_reference], values)
        if self.errors_logged > errors:
            raise FmuCallError(f"{self.interface.prefix}Set{accessor}", Fmi2Status.Error, self.name,
                               log=self.recent_log(self.errors_logged - errors))

    def get_value(self, variable: Variable) -> float | int | bool | str | bytes | list:
        """The value of one variable; an array's as a list of all its values, row-major."""
        accessor = self.interface.accessor(variable.type)
        getter = getattr(self._fmu, f"get{accessor}")
        if variable.shape:
            return self._call(getter, [variable.value_reference], variable.size)
        return self._call(getter, [variable.value_reference])[0]

    do_step: Callable[[float, float], None]
    """doStep(time, step size); a status above Warning raises FmuCallError."""
    read: PortCall
    """fmi2GetReal / fmi3GetFloat64 into ``port.values``."""
    write: PortCall
    """fmi2SetReal / fmi3SetFloat64 from ``port.values``."""

    def reset(self) -> None:
        """Reset: back to the state just after instantiation."""
        self._call(self._fmu.reset)

    def terminate(self) -> None:
        self._call(self._fmu.terminate)

    def free(self) -> None:
        """Free the instance and unload the library; safe to call twice."""
        if not self._freed:
            self._freed = True
            self._fmu.freeInstance()
            _SINKS.pop(self._environment, None)
