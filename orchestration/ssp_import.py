"""Read an SSP 1.0 system as a :class:`~nacpg_cosim.orchestration.scenario_file.Scenario`: an
``.ssp`` package (its FMUs inside, or beside it) or a ``SystemStructure.ssd`` with its files beside it.

What is read: the FMU components (``application/x-fmu-sharedlibrary``) and their connectors;
the connections between components; parameter bindings of the system and of each component,
inline or from ``.ssv`` files, their values converted through the SSD's Units (else the FMU's
own unit of that name) into each variable's unit; the DefaultExperiment's start and stop time;
the step from OSP's ``FixedStepAlgorithm`` or OpenModelica's ``FixedStepMaster``; an OSP
``StepSizeHint`` as a component's decimation.

What changes the meaning of a system and is not supported is refused, naming the element and
its line: parameter mappings, signal dictionaries, nested systems, the system's own connectors,
transformations on connections (the master converts no values, so a ``LinearTransformation`` or
a connector whose unit is not its FMU variable's is refused too), components of other types.

No XML is trusted: a document with a DOCTYPE (the carrier of entity expansion, "billion
laughs", and of external entities such as ``/etc/passwd``) is refused before anything of it is
used, and lxml's parser neither resolves entities nor reaches the network; documents and
package members are bounded in size, and a package with a member that would extract outside its
folder (``../x``, ``/x``) is refused whole, with nothing extracted.
"""

from __future__ import annotations

import atexit
import math
import re
import shutil
import tempfile
import zipfile
from pathlib import Path

from lxml import etree

from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.fmi import FmuModel, leaves_folder
from nacpg_cosim.orchestration.scenario_file import (
    ComponentConfig,
    ConnectionConfig,
    Scenario,
    Setting,
    VariableRef,
    parse_value,
    read_file,
    span_problem,
)
from nacpg_cosim.orchestration.ssp import FMU_TYPE, NAMESPACES, SSD, SSV_TYPE, UnitDefinition
from nacpg_cosim.orchestration.units import SI_EXPONENTS, Quantity, UnitError

MAX_XML_BYTES = 16 * 2**20
"""An SSD or SSV document is read up to this size (16 MiB), and refused beyond."""
MAX_MEMBER_BYTES = 2**30
"""An FMU in a package is extracted up to this size (1 GiB), and refused beyond."""
MAX_MEMBERS = 10_000
"""Members a package may have."""
_NO_CONVERSION = "transformations on connections", " (the master converts no values)"
REFUSED = {
    "ssd:ParameterMapping": ("parameter mappings", ""),
    "ssd:SignalDictionaries": ("signal dictionaries", ""),
    "ssd:SignalDictionaryReference": ("signal dictionaries", ""),
    "ssd:System": ("nested systems", ""),
    "ssc:LinearTransformation": _NO_CONVERSION,
    "ssc:BooleanMappingTransformation": _NO_CONVERSION,
    "ssc:IntegerMappingTransformation": _NO_CONVERSION,
    "ssc:EnumerationMappingTransformation": _NO_CONVERSION,
}
"""Elements whose meaning the importer would lose, refused wherever they are: what they are, and why."""
_XML = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False,
                       remove_comments=True, remove_pis=True)


def _prefixed(element: etree._Element) -> str:
    """``ssd:Connection``: the tag with the prefix of :data:`NAMESPACES`."""
    namespace, _, name = element.tag.rpartition("}")
    prefix = next((key for key, uri in NAMESPACES.items() if f"{{{uri}" == namespace), None)
    return f"{prefix}:{name}" if prefix else name


def parse_xml(data: bytes, what: str) -> etree._Element:
    """The root of the document ``data`` (``what`` names it); ConfigError if it is not
    well-formed or has a DOCTYPE, which SSP documents never need."""
    refusal = ConfigError([Problem(f"{what}: a DOCTYPE is not accepted (it declares entities, which could "
                                   "expand without bound or read local files); SSP needs none", 1)])
    root_start = re.search(rb"<[A-Za-z_]", data)
    if b"<!DOCTYPE" in data[:root_start.start() if root_start else len(data)]:  # before lxml sees it
        raise refusal
    try:  # and in an encoding that hides it from the search, lxml expands no entity either
        tree = etree.fromstring(data, _XML).getroottree()
    except etree.XMLSyntaxError as error:
        raise ConfigError([Problem(f"{what}: malformed XML: {error.msg}", error.lineno)]) from None
    if tree.docinfo.doctype or tree.docinfo.internalDTD is not None:
        raise refusal
    return tree.getroot()


class _Files:
    """Where a system's documents and FMUs are: inside a package, else beside the file."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.folder = path.parent
        self.archive: zipfile.ZipFile | None = None
        self._extracted: Path | None = None
        if path.suffix.lower() == ".ssp":
            self.archive = _open_package(path)

    def __enter__(self) -> _Files:
        return self

    def __exit__(self, *exc) -> None:
        if self.archive is not None:
            self.archive.close()

    def has(self, name: str) -> bool:
        return self.archive is not None and name in self.archive.NameToInfo

    def read(self, name: str) -> bytes:
        """A document of the system, of at most :data:`MAX_XML_BYTES`; OSError if it is missing."""
        if self.has(name):
            info = self.archive.getinfo(name)
            with self.archive.open(info) as member:
                data = member.read(MAX_XML_BYTES + 1)
        else:
            data = read_file(self.folder / name, MAX_XML_BYTES)
        if len(data) > MAX_XML_BYTES:
            raise OSError(f"{name} is larger than {MAX_XML_BYTES // 2**20} MiB")
        return data

    def fmu(self, name: str) -> Path:
        """An FMU of the system: extracted from the package, else beside the file; OSError if
        it is neither."""
        if not self.has(name):
            beside = self.folder / name
            if not beside.is_file():
                raise OSError(f"not in {self.path.name} and not beside it ({beside})")
            return beside
        if self._extracted is None:
            self._extracted = Path(tempfile.mkdtemp(prefix="orchestrate-ssp-"))
            atexit.register(shutil.rmtree, self._extracted, True)
        target = self._extracted / name
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            partial = target.with_name(target.name + ".part")
            with self.archive.open(name) as member, open(partial, "xb") as out:
                copied = 0
                while chunk := member.read(2**20):
                    copied += len(chunk)
                    if copied > MAX_MEMBER_BYTES:
                        raise OSError(f"it is larger than {MAX_MEMBER_BYTES // 2**30} GiB")
                    out.write(chunk)
            partial.rename(target)  # whole, or not there: a member cut short is never used
        return target


def _open_package(path: Path) -> zipfile.ZipFile:
    """The package ``path``, every member name checked before anything is read from it."""
    try:
        archive = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as error:
        raise ConfigError([Problem(f"cannot read the package: {error}")], str(path)) from None
    names = archive.namelist()
    problems = [Problem(f"the member {name!r} would extract outside the package's folder (absolute, or "
                        "with '..'): the package is refused, nothing is extracted")
                for name in names if leaves_folder(name)]
    if len(names) > MAX_MEMBERS:
        problems.append(Problem(f"the package has {len(names)} members; at most {MAX_MEMBERS} are read"))
    if SSD not in names and not problems:
        problems.append(Problem(f"the package has no {SSD} at its root"))
    if problems:
        archive.close()
        raise ConfigError(problems, str(path))
    return archive


def load_ssp(path: str | Path) -> Scenario:
    """The system of an ``.ssp`` package or an ``.ssd`` file as a scenario; ConfigError lists
    every problem, with its line in the SSD (a parameter set's problems name their file)."""
    path = Path(path)
    with _Files(path) as files:
        reader = _SspReader(files)
        try:
            scenario = reader.scenario()
        except ConfigError as error:
            raise ConfigError(error.problems, str(path)) from None
        except OSError as error:
            raise ConfigError([Problem(f"cannot read {SSD if files.archive else path.name}: "
                                       f"{error.strerror or error}")], str(path)) from None
    if reader.problems:
        raise ConfigError(reader.problems, str(path))
    return scenario


class _SspReader:
    """Reads one system, collecting every problem."""

    def __init__(self, files: _Files) -> None:
        self.files = files
        self.problems: list[Problem] = []
        self.units: dict[str, UnitDefinition] = {}
        self.models: dict[str, FmuModel | None] = {}
        """Each component's FMU, read for its variables' units (None: it cannot be read, which
        the system's resolution reports)."""

    def problem(self, message: str, element: etree._Element | None = None) -> None:
        self.problems.append(Problem(message, element.sourceline if element is not None else None))

    def scenario(self) -> Scenario:
        name = SSD if self.files.archive else self.files.path.name
        root = parse_xml(self.files.read(name), name)
        if _prefixed(root) != "ssd:SystemStructureDescription":
            raise ConfigError([Problem(f"{name}: the root is {_prefixed(root)}, not ssd:SystemStructureDescription",
                                       root.sourceline)])
        system = root.find("ssd:System", NAMESPACES)
        if system is None:
            raise ConfigError([Problem(f"{name}: no ssd:System", root.sourceline)])
        for element in system.iter(etree.Element):
            refused = REFUSED.get(_prefixed(element))
            if refused and element is not system:
                self.problem(f"{_prefixed(element)}: {refused[0]} are not supported{refused[1]}", element)
        for connector in system.iterfind("ssd:Connectors/ssd:Connector", NAMESPACES):
            self.problem(f"ssd:Connector {connector.get('name')!r} of the system: the system's own connectors "
                         "are not supported; connect components to each other", connector)
        self.units = {unit.get("name"): self.unit_definition(unit)
                      for unit in root.iterfind("ssd:Units/ssc:Unit", NAMESPACES)}
        start, stop = self.experiment(root.find("ssd:DefaultExperiment", NAMESPACES))
        step = self.step(root, system)
        components = [config for element in system.iterfind("ssd:Elements/ssd:Component", NAMESPACES)
                      if (config := self.component(element, step))]
        names = {config.name for config in components}
        settings = self.bindings(system, None, names)
        components = [_with_start(config, settings) for config in components]
        connections = tuple(found for element in system.iterfind("ssd:Connections/ssd:Connection", NAMESPACES)
                            if (found := self.connection(element)))
        for model in self.models.values():
            if model is not None:
                model.close()
        if stop is not None:
            span = span_problem(start, stop, step)
            if span:
                self.problem(f"ssd:DefaultExperiment: {span}", root.find("ssd:DefaultExperiment", NAMESPACES))
        return Scenario(name=system.get("name") or root.get("name") or self.files.path.stem,
                        stop_time=stop, components=tuple(components), step_size=step, start_time=start,
                        connections=connections, source=self.files.path)

    def number(self, element: etree._Element, attribute: str, positive: bool = False) -> float | None:
        text = element.get(attribute)
        if text is None:
            return None
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or (positive and value <= 0):
            self.problem(f"{_prefixed(element)} {attribute}={text!r}: expected a finite number"
                         f"{' above zero' if positive else ''}", element)
            return None
        return value

    def unit_definition(self, unit: etree._Element) -> UnitDefinition:
        base = unit.find("ssc:BaseUnit", NAMESPACES)
        if base is None:
            self.problem(f"ssc:Unit {unit.get('name')!r} has no ssc:BaseUnit", unit)
            return (1.0, 0.0, (0,) * len(SI_EXPONENTS))
        exponents = []
        for name in SI_EXPONENTS:
            text = base.get(name, "0")
            try:
                exponents.append(int(text))
            except ValueError:
                self.problem(f"ssc:BaseUnit {name}={text!r}: expected a whole number", base)
                exponents.append(0)
        factor = self.number(base, "factor", positive=True)
        return (1.0 if factor is None else factor, self.number(base, "offset") or 0.0, tuple(exponents))

    def experiment(self, experiment: etree._Element | None) -> tuple[float | None, float | None]:
        if experiment is None:
            return None, None
        return self.number(experiment, "startTime"), self.number(experiment, "stopTime")

    def step(self, root: etree._Element, system: etree._Element) -> float | None:
        """The master step: OSP's and OpenModelica's annotations, which must agree."""
        found = {}
        for element, attribute in ((root.find(".//osp:FixedStepAlgorithm", NAMESPACES), "baseStepSize"),
                                   (system.find("ssd:Annotations//oms:FixedStepMaster", NAMESPACES), "stepSize")):
            if element is not None and (value := self.number(element, attribute, positive=True)):
                found[_prefixed(element)] = (value, element)
        values = {value for value, _ in found.values()}
        if len(values) > 1:
            self.problem("the step annotations disagree: " + ", ".join(
                f"{name} {value:g} s (line {element.sourceline})" for name, (value, element) in found.items()),
                system)
        return min(values) if values else None

    def component(self, element: etree._Element, step: float | None) -> ComponentConfig | None:
        name, source = element.get("name"), element.get("source")
        kind = element.get("type", FMU_TYPE)
        if kind != FMU_TYPE or element.get("implementation", "CoSimulation") != "CoSimulation":
            self.problem(f"ssd:Component {name!r}: a {kind} component "
                         f"({element.get('implementation', 'CoSimulation')}) is not supported; only "
                         f"co-simulation FMUs ({FMU_TYPE})", element)
            return None
        if not name or not source:
            self.problem("ssd:Component: needs a name and a source", element)
            return None
        try:
            path = self.files.fmu(source)
        except OSError as error:
            self.problem(f"ssd:Component {name!r}: its FMU {source}: {error.strerror or error}", element)
            return None
        try:
            self.models[name] = FmuModel(path)
        except ConfigError:
            self.models[name] = None  # its problem is the resolution's, with the rest
        config = ComponentConfig(name, str(path), self.bindings(element, name, {name}),
                                 self.decimation(element, step), element.sourceline)
        self.connector_units(element, name)
        return config

    def decimation(self, element: etree._Element, step: float | None) -> int:
        """An OSP StepSizeHint as a whole number of master steps."""
        hint = element.find("ssd:Annotations//osp:StepSizeHint", NAMESPACES)
        value = None if hint is None else self.number(hint, "value", positive=True)
        if value is None or step is None:
            return 1
        decimation = round(value / step)
        if decimation < 1 or not math.isclose(decimation * step, value, rel_tol=1e-9):
            self.problem(f"osp:StepSizeHint {value:g} s is not a whole number of master steps of {step:g} s",
                         hint)
            return 1
        return decimation

    def variable_unit(self, component: str, variable: str) -> tuple[str | None, UnitDefinition | None] | None:
        """The unit of ``component.variable`` in its FMU and the unit's SI definition; None if
        the FMU or the variable is not known (the resolution reports it)."""
        model = self.models.get(component)
        found = None if model is None else model.variables.get(variable)
        if found is None:
            return None
        return found.unit, None if found.unit is None else model.unit_definitions.to_si(found.unit)

    def ssp_unit(self, name: str, component: str) -> UnitDefinition | None:
        """An SSP unit: the SSD's definition, else the FMU's own unit of that name."""
        if name in self.units:
            return self.units[name]
        model = self.models.get(component)
        return None if model is None else model.unit_definitions.to_si(name)

    def connector_units(self, element: etree._Element, component: str) -> None:
        """Each connector's unit is its FMU variable's: the master converts no values."""
        for connector in element.iterfind("ssd:Connectors/ssd:Connector", NAMESPACES):
            typed = connector.find("ssc:Real", NAMESPACES)
            unit = None if typed is None else typed.get("unit")
            declared = self.variable_unit(component, connector.get("name", ""))
            if unit is None or declared is None or declared[0] in (None, unit):
                continue
            if not _same_unit(self.ssp_unit(unit, component), declared[1]):
                self.problem(f"connector {component}.{connector.get('name')} is in {unit} but its FMU variable "
                             f"in {declared[0]}: the master converts no values; declare {declared[0]}", connector)

    def bindings(self, element: etree._Element, component: str | None, names: set[str]) -> tuple[Setting, ...]:
        """The start values of ``element``'s parameter bindings: a component's (``component``),
        or the system's (None), whose parameters are named ``component.variable``."""
        found = []
        for binding in element.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NAMESPACES):
            if binding.get("type", SSV_TYPE) != SSV_TYPE or binding.get("prefix"):
                self.problem(f"ssd:ParameterBinding: only parameter sets ({SSV_TYPE}) without a prefix are "
                             "supported", binding)
                continue
            source = binding.get("source")
            inline = binding.find("ssd:ParameterValues/ssv:ParameterSet", NAMESPACES)
            if source is not None:
                try:
                    values, where = parse_xml(self.files.read(source), source), source
                except OSError as error:
                    self.problem(f"ssd:ParameterBinding: cannot read {source}: {error.strerror or error}", binding)
                    continue
                except ConfigError as error:
                    self.problems += [Problem(f"{p.message} (line {p.line} of {source})", binding.sourceline)
                                      for p in error.problems]
                    continue
            elif inline is not None:
                values, where = inline, None
            else:
                self.problem("ssd:ParameterBinding: neither a source nor inline ssd:ParameterValues", binding)
                continue
            found += [setting for parameter in values.iterfind("ssv:Parameters/ssv:Parameter", NAMESPACES)
                      if (setting := self.parameter(parameter, component, names, where, binding))]
        return tuple(found)

    def parameter(self, parameter: etree._Element, component: str | None, names: set[str], where: str | None,
                  binding: etree._Element) -> Setting | None:
        """One parameter as a start value, its value converted into its variable's unit."""
        name = parameter.get("name", "")
        line = binding.sourceline if where else parameter.sourceline
        at = f" ({where} line {parameter.sourceline})" if where else ""
        owner, variable = (component, name) if component else name.partition(".")[::2]
        if owner not in names or not variable:
            self.problems.append(Problem(f"parameter {name!r}{at}: no component of the system is "
                                         f"{'named so' if component else 'its prefix'} (components: "
                                         f"{', '.join(sorted(names))})", line))
            return None
        value = next(iter(parameter.iterchildren(etree.Element)), None)
        kind = "" if value is None else _prefixed(value)
        text = None if value is None else value.get("value")
        if kind not in ("ssv:Real", "ssv:Integer", "ssv:Boolean", "ssv:String", "ssv:Enumeration") or text is None:
            self.problems.append(Problem(f"parameter {name!r}{at}: {kind or 'no value'} is not a value the "
                                         "importer reads (ssv:Real, Integer, Boolean, String, Enumeration, "
                                         "with a value attribute)", line))
            return None
        target = VariableRef(owner, variable, line)
        try:
            if kind == "ssv:Real":
                return Setting(target, Quantity(self.converted(float(text), value.get("unit"), owner, variable)),
                               line)
            if kind == "ssv:Integer":
                return Setting(target, Quantity(int(text)), line)
            if kind == "ssv:Boolean" and text not in ("true", "false"):
                raise ValueError(f"{text!r} is not true or false")
            return Setting(target, text if kind == "ssv:Boolean" else parse_value(text), line, text)
        except (ValueError, UnitError) as error:
            self.problems.append(Problem(f"parameter {name!r}{at}: {error}", line))
            return None

    def converted(self, value: float, unit: str | None, component: str, variable: str) -> float:
        """``value`` in ``unit`` (SSP's), in the variable's own unit; UnitError if they differ in
        dimension or cannot be compared."""
        declared = self.variable_unit(component, variable)
        if unit is None or declared is None or declared[0] == unit:
            return value
        source, (target_name, target) = self.ssp_unit(unit, component), declared
        if source is None:
            raise UnitError(f"unit {unit!r} is neither in the SSD's ssd:Units nor one of the FMU's")
        if target is None or source[2] != target[2]:  # the same exponents: convert through SI
            raise UnitError(f"unit {unit!r} does not fit the variable's unit {target_name!r}")
        return (source[0] * value + source[1] - target[1]) / target[0]

    def connection(self, element: etree._Element) -> ConnectionConfig | None:
        ends = [element.get(key) for key in ("startElement", "startConnector", "endElement", "endConnector")]
        if not all(ends):
            self.problem("ssd:Connection: a connection to the system's own connector is not supported; connect "
                         "components to each other", element)
            return None
        line = element.sourceline
        return ConnectionConfig(VariableRef(ends[0], ends[1], line), VariableRef(ends[2], ends[3], line), line)


def _same_unit(a: UnitDefinition | None, b: UnitDefinition | None) -> bool:
    """Whether two unit definitions are one (factors within a part in 10^12, as written in decimal)."""
    return a is not None and b is not None and a[2] == b[2] and math.isclose(a[0], b[0], rel_tol=1e-12) \
        and math.isclose(a[1], b[1], rel_tol=1e-12, abs_tol=1e-12 * abs(a[0]))


def _with_start(config: ComponentConfig, settings: tuple[Setting, ...]) -> ComponentConfig:
    """The component with the system's start values for it before its own (which win)."""
    mine = tuple(setting for setting in settings if setting.target.component == config.name)
    return ComponentConfig(config.name, config.fmu, mine + config.start, config.decimation, config.line)
