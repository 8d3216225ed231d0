"""An FMU's model description, read once: :class:`FmuModel` and its :class:`Variable` list.

:class:`FmuModel` reads an FMU, refuses what the master cannot run (another FMI version, model
exchange only, an archive entry that leaves its folder, FMI 3.0 clocks) and extracts it on first
use, so restarting a simulation never unzips again. An FMI 3.0 array has the shape its Dimension
elements give at instantiation (a structural parameter's start value, which the master does not
change).
"""

from __future__ import annotations

import functools
import math
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np
from fmpy import extract, read_model_description

from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.fmi.bundling import bundled_modules, claim_bundled_modules
from nacpg_cosim.orchestration.fmi.instance import FmuInstance
from nacpg_cosim.orchestration.fmi.interface import INTERFACES, LIBRARY_EXTENSION
from nacpg_cosim.orchestration.fmi.ports import SIGNAL_TYPES
from nacpg_cosim.orchestration.units import SI_EXPONENTS, UnitDefinitions

FMI_VERSIONS = ("2.0", "3.0")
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
MAX_NAMED_ENTRIES = 5
"""Illegal archive entries named at most, of one FMU."""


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
    description: str | None = None
    """What the model description says it is."""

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
        description=model_variable.description,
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


class FmuModel:
    """An FMU file, read and extracted once; instantiate it as often as needed."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            description = read_model_description(str(self.path), validate=False)
        except Exception as error:  # fmpy raises plain exceptions for unreadable archives
            raise ConfigError([Problem(f"{self.path}: cannot read the FMU: {error}")]) from error
        illegal = [name for name in self._archive_names() if leaves_folder(name)]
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
        """For a pythonfmu FMU, each Python module it bundles, with a digest of its files
        (:func:`~nacpg_cosim.orchestration.fmi.bundling.bundled_modules`); empty otherwise."""
        return bundled_modules(self.path)

    def outputs(self) -> list[Variable]:
        return [v for v in self.variables.values() if v.causality == "output"]

    def instantiate(self, instance_name: str, fmi_call_logger: Callable[[str], None] | None = None,
                    end_requests: list[tuple[str, float]] | None = None) -> FmuInstance:
        """A new instance; see :class:`FmuInstance` for ``end_requests``."""
        if self.python_modules:
            claim_bundled_modules(self)
        return FmuInstance(self, instance_name, fmi_call_logger, end_requests)

    def close(self) -> None:
        """Delete the extracted folder; instances must be freed first."""
        if self._unzip_dir is not None:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            self._unzip_dir = None


def leaves_folder(name: str) -> bool:
    """Whether the archive entry ``name`` would be extracted outside its folder (an FMU's, an SSP's): an absolute
    path (``/x``, ``C:x``, ``\\x``) or one with a ``..`` part, with either slash."""
    path = PurePosixPath(name.replace("\\", "/"))
    return path.is_absolute() or ".." in path.parts or (len(name) > 1 and name[1] == ":")
