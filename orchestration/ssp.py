"""Export a resolved system as an SSP 1.0 package (System Structure and Parameterization).

The package holds ``SystemStructure.ssd``, the FMUs under ``resources/`` and the start values
twice, as the two readers want them:

* inline in each component's ParameterBinding, with the variables' own names: libcosim applies
  these;
* in ``resources/start.ssv``, bound to the system, with ``component.variable`` names: fmpy's
  ``read_ssd`` reads it into ``system.parameterBindings[0].parameterValues[0]``, the
  ``parameter_set`` that ``fmpy.ssp.simulate_ssp`` takes.

SSP 1.0 names no FMI version: an FMI 3.0 FMU is a component of the same type,
``application/x-fmu-sharedlibrary``, its Float64 connectors ``ssc:Real`` and its integer
start values ``ssv:Integer`` (SSP 1.0 has no sized types). libcosim reads FMI 2.0 FMUs only:
:func:`export_ssp` warns when the package holds an FMI 3.0 one.

Names are SSP identifiers (OMSimulator refuses others): the scenario's own name is kept in the
description. The start and stop times are the DefaultExperiment's; the master step goes there as
an OSP ``FixedStepAlgorithm`` annotation (libcosim reads it) and into the system as an OpenModelica
``FixedStepMaster`` annotation (OMSimulator reads it), and a decimated component gets an OSP
``StepSizeHint``. Connectors carry their FMU variable's unit, defined in the SSD's Units by its SI
exponents. SSP has no timed events: they are left out, and both :func:`export_ssp`'s warning and
the file's description say so. SSP 1.0 has no arrays either: a system that sets, connects or
records an FMI 3.0 array is refused.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.fmi import FmuModel, Variable
from nacpg_cosim.orchestration.system import System
from nacpg_cosim.orchestration.units import SI_EXPONENTS
from nacpg_cosim.orchestration.values import Assignment

NAMESPACES = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}
"""The SSP 1.0 namespaces and the tools' annotation namespaces, by the prefixes the export writes and
the import reads."""
OSP_ANNOTATION = "com.opensimulationplatform"
OMS_ANNOTATION = "org.openmodelica"
SSD = "SystemStructure.ssd"
"""The system structure of a package, at its root."""
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSV_TYPE = "application/x-ssp-parameter-set"
START_VALUES = "resources/start.ssv"
UnitDefinition = tuple[float, float, tuple[int, ...]]
"""``(factor, offset, SI exponents)``: ``SI = factor * value + offset``."""

for _prefix, _uri in NAMESPACES.items():
    ET.register_namespace(_prefix, _uri)


def _tag(qualified: str) -> str:
    prefix, name = qualified.split(":")
    return f"{{{NAMESPACES[prefix]}}}{name}"


def _sub(parent: ET.Element, qualified: str, **attributes: str) -> ET.Element:
    return ET.SubElement(parent, _tag(qualified), attributes)


def _value_element(parent: ET.Element, assignment: Assignment) -> None:
    kind = assignment.variable.kind
    value = assignment.value
    text = {"Real": lambda: repr(float(value)), "Integer": lambda: str(int(value)),
            "Boolean": lambda: str(bool(value)).lower(), "String": lambda: str(value)}[kind]()
    _sub(parent, f"ssv:{kind}", value=text)


def _parameter_set(parent: ET.Element, assignments: list[Assignment], prefixed: bool) -> None:
    parameters = _sub(parent, "ssv:Parameters")
    for assignment in assignments:
        name = assignment.variable.name
        parameter = _sub(parameters, "ssv:Parameter",
                         name=f"{assignment.component}.{name}" if prefixed else name)
        _value_element(parameter, assignment)


def _annotation(parent: ET.Element, kind: str = OSP_ANNOTATION) -> ET.Element:
    annotations = _sub(parent, "ssd:Annotations")
    return _sub(annotations, "ssc:Annotation", type=kind)


def identifier(name: str) -> str:
    """``name`` as an SSP identifier, ``[A-Za-z_][A-Za-z0-9_]*``: each other character an
    underscore (``paper-initial-gait`` -> ``paper_initial_gait``)."""
    text = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return text if re.match(r"^[A-Za-z_]", text) else f"_{text}"


def description(system: System) -> str:
    """The scenario's own name, and what of it the package leaves out."""
    text = f"the system of the scenario {system.scenario.name!r}, exported by orchestrate"
    if system.events:
        text += (f"; its {len(system.events)} timed event(s) are not in the package (SSP 1.0 has no "
                 "timed events)")
    return text


def _unit(model: FmuModel, unit: str | None) -> UnitDefinition | None:
    """The SI definition of one of ``model``'s units, (factor, offset, exponents), if it has one."""
    return None if unit is None else model.unit_definitions.to_si(unit)


def _units(parent: ET.Element, definitions: dict[str, UnitDefinition]) -> None:
    units = _sub(parent, "ssd:Units")
    for name, (factor, offset, exponents) in definitions.items():
        attributes = {key: str(power) for key, power in zip(SI_EXPONENTS, exponents) if power}
        if factor != 1.0:
            attributes["factor"] = repr(factor)
        if offset != 0.0:
            attributes["offset"] = repr(offset)
        _sub(_sub(units, "ssc:Unit", name=name), "ssc:BaseUnit", **attributes)


def _connector(connectors: ET.Element, variable: Variable, unit: str | None) -> None:
    connector = _sub(connectors, "ssd:Connector", name=variable.name,
                     kind=variable.causality if variable.causality in (
                         "input", "output", "parameter") else "output")
    # Real, Integer (Enumerations too), Boolean, String
    _sub(connector, f"ssc:{variable.kind}", **({"unit": unit} if unit else {}))


def system_structure(system: System, sources: dict[str, str]) -> ET.Element:
    """The SSD document; ``sources`` maps each component to its FMU inside the package."""
    scenario = system.scenario
    name, text = identifier(scenario.name), description(system)
    root = ET.Element(_tag("ssd:SystemStructureDescription"), name=name, version="1.0",
                      description=text)
    top = _sub(root, "ssd:System", name=name, description=text)
    if any(spec.start for spec in system.components.values()):
        bindings = _sub(top, "ssd:ParameterBindings")
        _sub(bindings, "ssd:ParameterBinding", source=START_VALUES)
    elements = _sub(top, "ssd:Elements")
    exposed: dict[str, list] = {name: [] for name in system.components}
    for connection in system.connections:
        exposed[connection.source].append(connection.source_variable)
        exposed[connection.target].append(connection.target_variable)
    for component, variable in system.outputs:
        exposed[component].append(variable)
    units: dict[str, UnitDefinition] = {}
    for name, spec in system.components.items():
        element = _sub(elements, "ssd:Component", name=name, source=sources[name],
                       type=FMU_TYPE)
        connectors = _sub(element, "ssd:Connectors")
        for variable in dict.fromkeys(exposed[name]):
            definition = _unit(spec.model, variable.unit)
            if definition is not None and units.setdefault(variable.unit, definition) == definition:
                _connector(connectors, variable, variable.unit)
            else:  # a unit without SI definition, or defined otherwise by another FMU
                _connector(connectors, variable, None)
        if spec.start:
            binding = _sub(_sub(element, "ssd:ParameterBindings"), "ssd:ParameterBinding")
            values = _sub(_sub(binding, "ssd:ParameterValues"), "ssv:ParameterSet",
                          version="1.0", name="start")
            _parameter_set(values, list(spec.start), prefixed=False)
        if spec.decimation > 1:
            _sub(_annotation(element), "osp:StepSizeHint",
                 value=repr(spec.decimation * system.step_size))
    if system.connections:
        connections = _sub(top, "ssd:Connections")
        for connection in system.connections:
            _sub(connections, "ssd:Connection", startElement=connection.source,
                 startConnector=connection.source_variable.name, endElement=connection.target,
                 endConnector=connection.target_variable.name)
    oms = _sub(_sub(_annotation(top, OMS_ANNOTATION), "oms:Annotations"), "oms:SimulationInformation")
    _sub(oms, "oms:FixedStepMaster", description="oms-ma", stepSize=repr(system.step_size))
    if units:
        _units(root, units)
    experiment = _sub(root, "ssd:DefaultExperiment", startTime=repr(system.start_time),
                      stopTime=repr(system.stop_time))
    algorithm = _sub(_annotation(experiment), "osp:Algorithm")
    _sub(algorithm, "osp:FixedStepAlgorithm", baseStepSize=repr(system.step_size))
    return root


def start_values(system: System) -> ET.Element:
    """The system-level parameter set, names prefixed with their component."""
    root = ET.Element(_tag("ssv:ParameterSet"), version="1.0", name="start")
    _parameter_set(root, [a for spec in system.components.values() for a in spec.start],
                   prefixed=True)
    return root


def _xml(element: ET.Element) -> bytes:
    ET.indent(element)
    return ET.tostring(element, encoding="UTF-8", xml_declaration=True)


def array_uses(system: System) -> list[str]:
    """What of ``system`` is an FMI 3.0 array, which SSP 1.0 cannot express."""
    used = [f"start value {a}" for spec in system.components.values() for a in spec.start
            if a.variable.shape]
    used += [f"connection {c}" for c in system.connections
             if c.source_variable.shape or c.target_variable.shape]
    return used + [f"output {c}.{v.name}" for c, v in system.outputs if v.shape]


def export_ssp(system: System, out: Path) -> list[str]:
    """Write ``out`` (.ssp) and return warnings about what SSP cannot express; ConfigError if
    the system uses arrays (:func:`array_uses`)."""
    arrays = array_uses(system)
    if arrays:
        source = system.scenario.source
        raise ConfigError([Problem(f"SSP 1.0 has no arrays: {use} cannot go in the package")
                           for use in arrays], str(source) if source else None)
    warnings = []
    if system.events:
        warnings.append(f"SSP has no timed events: the {len(system.events)} event(s) of the "
                        "scenario are not in the package")
    if system.scenario.algorithm != "jacobi":
        warnings.append("the package does not carry the Gauss-Seidel order: SSP runners step "
                        "their own way (fmpy and libcosim: Jacobi)")
    fmi3 = [name for name, spec in system.components.items() if spec.model.fmi_version == "3.0"]
    if fmi3:
        warnings.append(f"{', '.join(fmi3)}: FMI 3.0 FMU(s), which libcosim (FMI 2.0 only) cannot "
                        "load from the package")
    sources: dict[str, str] = {}
    files: dict[Path, str] = {}
    for name, spec in system.components.items():
        path = spec.model.path.resolve()
        if path not in files:
            stem, index = path.stem, 1
            while f"resources/{stem}.fmu" in files.values():
                stem, index = f"{path.stem}_{index}", index + 1
            files[path] = f"resources/{stem}.fmu"
        sources[name] = files[path]
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(SSD, _xml(system_structure(system, sources)))
        if any(spec.start for spec in system.components.values()):
            archive.writestr(START_VALUES, _xml(start_values(system)))
        for path, member in files.items():
            archive.write(path, member)
    return warnings
