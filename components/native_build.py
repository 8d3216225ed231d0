"""Build the native flavour of a component: its C model behind an FMI wrapper, no Python.

One C core (``components/fmu_native/fmu_core.c``) does what every FMI version asks; a thin
wrapper over it is the API of FMI 2.0 (``fmi2_wrapper.c``) or of FMI 3.0 co-simulation
(``fmi3_wrapper.c``). The pythonfmu flavour's FMI 2.0 model description is the single source of
the interface:

- **FMI 2.0**: the native FMU takes it as it is (names, value references, causality,
  variability, units, ranges, start values, DefaultExperiment) and changes only what differs in
  truth: the model identifier's binary, a GUID of its own, no execution tool, serializable state
  and the ``SourceFiles`` list (:func:`native_description`).
- **FMI 3.0**: :func:`fmi3_description` writes the same variables (same value references) as
  Float64, Boolean and String, plus the independent variable ``time`` that fmpy's validation
  asks for (the standard lets it be implicit), the instantiation token, the co-simulation
  capabilities of the wrapper and ``sources/buildDescription.xml``.

From the description :func:`variable_sources` generates ``variables.h`` (``VR_<name>``,
``MODEL_GUID``) and ``variables.c`` (the table the core checks every call against), which
travel in ``sources/`` with the core, the wrapper and the model, so any tool can compile the
binary again (for instance with ``fmpy.build.build_platform_binary``, which needs only the FMI
headers).

Each FMU carries a binary for every platform of :data:`PLATFORMS` asked for (x86_64 Linux, x86_64
Windows, aarch64 Linux; those whose compiler is installed by default), all compiled with the one
set of :data:`CFLAGS`, so every platform computes the same IEEE operations.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from platform import machine
from xml.etree import ElementTree

from nacpg_cosim.fish.kernel import PORTABLE_FLAGS

NATIVE_DIR = Path(resources.files("nacpg_cosim.components") / "fmu_native")
CORE_SOURCES = tuple(NATIVE_DIR / name for name in ("fmu_core.c", "fmu_core.h", "model.h", "variable_table.h"))
"""What every native FMU shares, whatever its FMI version."""
WRAPPERS = {"2.0": NATIVE_DIR / "fmi2_wrapper.c", "3.0": NATIVE_DIR / "fmi3_wrapper.c"}
"""The API of each FMI version over the core."""
REALS_ONLY = NATIVE_DIR / "reals_only.c"
"""The Boolean and String functions of model.h for a model with Real variables only."""
CFLAGS = (*PORTABLE_FLAGS, "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror")
"""Every platform's: the project's portable flags (the fish kernel's too: no -ffast-math, no fused
multiply-add, no -march), so each binary matches the Python reference bit for bit and runs on any
machine of its platform, as a shared library that exports only the FMI functions."""
GENERATION_TOOL = "nacpg-cosim native FMU build"
NAMESPACE = uuid.UUID("6f1c8a3e-2d4b-4c5e-9a7f-1b2c3d4e5f60")
"""GUIDs are uuid5(NAMESPACE, source digest): the same sources give the same GUID."""

_FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
"""FMI 2.0's variable types and FMI 3.0's names for them."""
_TYPES = {fmi2: f"TYPE_{fmi3.upper()}" for fmi2, fmi3 in _FMI3_TYPES.items()}
TIME = "time"
"""The independent variable of the FMI 3.0 description."""
_CAUSALITIES = {"parameter": "CAUSALITY_PARAMETER", "calculatedParameter": "CAUSALITY_CALCULATED_PARAMETER",
                "input": "CAUSALITY_INPUT", "output": "CAUSALITY_OUTPUT", "local": "CAUSALITY_LOCAL",
                "independent": "CAUSALITY_INDEPENDENT"}
_VARIABILITIES = {"constant": "VARIABILITY_CONSTANT", "fixed": "VARIABILITY_FIXED", "tunable": "VARIABILITY_TUNABLE",
                  "discrete": "VARIABILITY_DISCRETE", "continuous": "VARIABILITY_CONTINUOUS"}


class NativeBuildError(RuntimeError):
    """The C compiler failed or is missing."""


def c_name(variable_name: str) -> str:
    """The C macro suffix of a variable: ``head.length`` -> ``head_length``."""
    return re.sub(r"\W", "_", variable_name)


def wrapper_sources(fmi_version: str) -> tuple[Path, ...]:
    """The C sources of the FMI ``fmi_version`` wrapper with the core under it."""
    return (WRAPPERS[fmi_version], *CORE_SOURCES)


def time_reference(description: ElementTree.Element) -> int:
    """The FMI 3.0 value reference of ``time``: the first after those of the FMI 2.0 ``description``."""
    return 1 + max(int(v.get("valueReference")) for v in description.find("ModelVariables"))


def _c_string(text: str) -> str:
    """``text`` as a C string literal."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _starts(kind: ElementTree.Element) -> tuple[str, str]:
    """The C ``start`` and ``start_string`` of a variable's type element: a Real's start (a
    Boolean's as 1.0 or 0.0), a String's text; 0.0 and NULL where the description has none."""
    start = kind.get("start")
    if start is None:
        return "0.0", "NULL"
    if kind.tag == "String":
        return "0.0", _c_string(start)
    if kind.tag == "Boolean":
        return ("1.0" if start in ("true", "1") else "0.0"), "NULL"
    return f"{float(start)!r}", "NULL"


def variable_sources(description: ElementTree.Element, guid: str, fmi_version: str = "2.0") -> dict[str, str]:
    """``variables.h`` and ``variables.c`` for the model ``description`` (an FMI 2.0
    modelDescription root); for FMI 3.0 the table also has the independent variable ``time``.

    The table is every fact of a variable the C needs (type, causality, variability, declared
    range, unit, start value), and ``MODEL_VARIABLES[vr]`` is the row of value reference ``vr``,
    so that the C models read their start values and bounds there instead of keeping copies."""
    identifier = description.find("CoSimulation").get("modelIdentifier")
    rows, defines = [], []
    variables = description.find("ModelVariables").findall("ScalarVariable")
    for index, variable in enumerate(variables):
        name, reference = variable.get("name"), int(variable.get("valueReference"))
        if reference != index:
            raise ValueError(f"{identifier}: variable {name!r} has value reference {reference}, not {index}: "
                             "the variable table is indexed by value reference, counted from 0 in order")
        kind = next(child for child in variable if child.tag in _TYPES)
        bounds = [kind.get("min"), kind.get("max")]
        low, high = (f"{float(bound)!r}" if bound is not None else "0.0" for bound in bounds)
        has_low, has_high = (int(bound is not None) for bound in bounds)
        causality = _CAUSALITIES[variable.get("causality", "local")]
        variability = _VARIABILITIES[variable.get("variability", "continuous")]
        start, start_string = _starts(kind)
        rows.append(f'    {{{reference}u, {_c_string(name)}, {_TYPES[kind.tag]}, {causality}, {variability}, '
                    f'{has_low}, {has_high}, {low}, {high}, {_c_string(kind.get("unit", ""))}, {start}, '
                    f'{start_string}}},')
        defines.append(f"#define VR_{c_name(name)} {reference}u")
    if fmi_version == "3.0":  # last: the rows of the others stay at their value references' indices
        rows.append(f'    {{{time_reference(description)}u, "{TIME}", TYPE_FLOAT64, CAUSALITY_INDEPENDENT, '
                    'VARIABILITY_CONTINUOUS, 0, 0, 0.0, 0.0, "s", 0.0, NULL},')
    guard = f"NACPG_COSIM_{identifier.upper()}_VARIABLES_H"
    header = "\n".join([
        f"/* Generated from {identifier}'s model description by {GENERATION_TOOL}; do not edit. */",
        f"#ifndef {guard}", f"#define {guard}", "", '#include "variable_table.h"', "",
        f'#define MODEL_IDENTIFIER "{identifier}"', f'#define MODEL_GUID "{guid}"',
        f"#define VARIABLE_COUNT {len(rows)}u", "", *defines, "",
        "extern const variable_info MODEL_VARIABLES[VARIABLE_COUNT];", "", "#endif", ""])
    table = "\n".join([
        f"/* Generated from {identifier}'s model description by {GENERATION_TOOL}; do not edit. */",
        '#include "variables.h"', "", "const variable_info MODEL_VARIABLES[VARIABLE_COUNT] = {", *rows, "};", ""])
    return {"variables.h": header, "variables.c": table}


def native_description(python_description: bytes, guid: str, sources: list[str]) -> bytes:
    """The pythonfmu flavour's model description, made true for the native binary."""
    root = ElementTree.fromstring(python_description)
    root.set("guid", guid)
    root.set("generationTool", GENERATION_TOOL)
    cosim = root.find("CoSimulation")
    for key, value in (("needsExecutionTool", "false"), ("canSerializeFMUstate", "true"),
                       ("canGetAndSetFMUstate", "true"), ("canNotUseMemoryManagementFunctions", "false"),
                       ("canHandleVariableCommunicationStepSize", "true")):
        cosim.set(key, value)
    for old in cosim.findall("SourceFiles"):
        cosim.remove(old)
    listed = ElementTree.SubElement(cosim, "SourceFiles")
    for name in sources:
        if name.endswith(".c"):
            ElementTree.SubElement(listed, "File", name=name)
    return _xml(root)


def _xml(root: ElementTree.Element) -> bytes:
    ElementTree.indent(root, "\t")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8")


_FMI3_COSIMULATION = (("needsExecutionTool", "false"), ("canBeInstantiatedOnlyOncePerProcess", "false"),
                      ("canGetAndSetFMUState", "true"), ("canSerializeFMUState", "true"),
                      ("providesDirectionalDerivatives", "false"), ("providesAdjointDerivatives", "false"),
                      ("canHandleVariableCommunicationStepSize", "true"), ("maxOutputDerivativeOrder", "0"),
                      ("providesIntermediateUpdate", "false"), ("mightReturnEarlyFromDoStep", "false"),
                      ("canReturnEarlyAfterIntermediateUpdate", "false"), ("hasEventMode", "false"),
                      ("providesEvaluateDiscreteStates", "false"))
"""What fmi3_wrapper.c provides: FMU state, any positive communication step, nothing else."""
_FMI3_ROOT = ("modelName", "description", "author", "version", "copyright", "license", "generationDateAndTime",
              "variableNamingConvention")
"""The attributes of the model description that FMI 3.0 keeps as they are."""


def fmi3_description(python_description: bytes, guid: str) -> bytes:
    """The FMI 3.0 co-simulation model description of the native binary, from the pythonfmu
    flavour's FMI 2.0 one: the same variables (names, value references, causality, variability,
    units, ranges, start values, descriptions) and the independent variable ``time``."""
    old = ElementTree.fromstring(python_description)
    root = ElementTree.Element("fmiModelDescription", fmiVersion="3.0",
                               **{key: old.get(key) for key in _FMI3_ROOT if old.get(key) is not None},
                               instantiationToken=guid, generationTool=GENERATION_TOOL)
    experiment = old.find("DefaultExperiment")
    identifier = old.find("CoSimulation").get("modelIdentifier")
    cosim = ElementTree.SubElement(root, "CoSimulation", modelIdentifier=identifier)
    for key, value in _FMI3_COSIMULATION:
        cosim.set(key, value)
    cosim.set("fixedInternalStepSize", experiment.get("stepSize"))  # the models' update: MODEL_BASE_STEP
    units = ElementTree.SubElement(root, "UnitDefinitions")
    old_units = old.find("UnitDefinitions")
    units.extend(list(old_units) if old_units is not None else [])
    if not any(unit.get("name") == "s" for unit in units):
        ElementTree.SubElement(ElementTree.SubElement(units, "Unit", name="s"), "BaseUnit", s="1")
    categories = ElementTree.SubElement(root, "LogCategories")
    for category in old.find("LogCategories"):
        ElementTree.SubElement(categories, "Category", name=category.get("name"),
                               description=category.get("description", "").replace("fmi2", "fmi3"))
    root.append(experiment)
    variables = ElementTree.SubElement(root, "ModelVariables")
    ElementTree.SubElement(variables, "Float64", name=TIME, valueReference=str(time_reference(old)),
                           causality="independent", variability="continuous", unit="s",
                           description="simulation time")
    references = []
    for scalar in old.find("ModelVariables"):
        kind = next(child for child in scalar if child.tag in _FMI3_TYPES)
        variable = ElementTree.SubElement(variables, _FMI3_TYPES[kind.tag], dict(scalar.attrib))
        for key, value in kind.attrib.items():
            if key != "start" or kind.tag != "String":
                variable.set(key, value)
        if kind.tag == "String" and kind.get("start") is not None:
            ElementTree.SubElement(variable, "Start", value=kind.get("start"))
        references.append(scalar.get("valueReference"))
    structure = ElementTree.SubElement(root, "ModelStructure")
    for group, tag in (("Outputs", "Output"), ("InitialUnknowns", "InitialUnknown")):
        for unknown in old.find("ModelStructure").findall(f"{group}/Unknown"):  # FMI 2.0's index counts from 1
            ElementTree.SubElement(structure, tag, valueReference=references[int(unknown.get("index")) - 1])
    return _xml(root)


def build_description(identifier: str, sources: list[str]) -> bytes:
    """FMI 3.0's ``sources/buildDescription.xml``: the C files that make the binary."""
    root = ElementTree.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ElementTree.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    files = ElementTree.SubElement(configuration, "SourceFileSet", language="C99")
    for name in sources:
        if name.endswith(".c"):
            ElementTree.SubElement(files, "SourceFile", name=name)
    ElementTree.SubElement(configuration, "Library", name="m", external="true", description="the C math library")
    return _xml(root)


def model_files(python_description: bytes, guid: str, sources: list[str], fmi_version: str) -> dict[str, bytes]:
    """The description files of a native FMU of ``fmi_version`` by their path in the FMU."""
    if fmi_version == "2.0":
        return {"modelDescription.xml": native_description(python_description, guid, sources)}
    identifier = ElementTree.fromstring(python_description).find("CoSimulation").get("modelIdentifier")
    return {"modelDescription.xml": fmi3_description(python_description, guid),
            "sources/buildDescription.xml": build_description(identifier, sources)}


def fmi_include_dir() -> Path:
    """The FMI headers that fmpy ships (fmi2Functions.h, fmi3Functions.h, ...)."""
    import fmpy  # the headers only: nothing of fmpy runs here

    return Path(fmpy.__file__).parent / "c-code"


@dataclass(frozen=True)
class Platform:
    """A platform the native FMUs carry a binary for, and how to compile it."""

    name: str
    """FMI 3.0's platform tuple, also the name ``orchestrate build --platforms`` takes."""
    fmi2_folder: str
    """The binaries/ folder of an FMI 2.0 FMU: the standard's ``linux64``, ``win64``; FMI 2.0
    names no ARM platform, so there the FMI 3.0 tuple, as the Reference FMUs and fmpy do."""
    cross_compiler: str
    """The GCC cross-compiler (Debian's name) for a machine of another platform."""
    suffix: str
    """The shared library's file name suffix."""
    link_flags: tuple[str, ...]
    """What the platform's shared library needs beyond :data:`CFLAGS`."""

    def folder(self, fmi_version: str) -> str:
        """The binaries/ folder of the platform in an FMU of FMI ``fmi_version``."""
        return self.fmi2_folder if fmi_version == "2.0" else self.name

    def compiler(self) -> str | None:
        """The C compiler for this platform on this machine: $CC, cc or gcc for the machine's own
        platform, else the cross-compiler; None if it is not installed."""
        if self.name == host_platform():
            return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
        return shutil.which(self.cross_compiler)


PLATFORMS = {platform.name: platform for platform in (
    Platform("x86_64-linux", "linux64", "x86_64-linux-gnu-gcc", ".so", ("-fPIC",)),
    # statically linked libgcc: the DLL imports only KERNEL32 and msvcrt, which every Windows has
    Platform("x86_64-windows", "win64", "x86_64-w64-mingw32-gcc", ".dll", ("-static-libgcc",)),
    Platform("aarch64-linux", "aarch64-linux", "aarch64-linux-gnu-gcc", ".so", ("-fPIC",)),
)}
"""The platforms of the native FMUs by name."""


def host_platform() -> str:
    """The FMI 3.0 platform tuple of this machine (``x86_64-linux``, ...)."""
    architecture = machine().lower()
    architecture = {"amd64": "x86_64", "arm64": "aarch64"}.get(architecture, architecture)
    system = {"win32": "windows", "darwin": "darwin"}.get(sys.platform, "linux")
    return f"{architecture}-{system}"


def known_platforms() -> dict[str, Platform]:
    """:data:`PLATFORMS`, and this machine's own if it is none of them (macOS, say: its binary is
    built with cc, for this machine only)."""
    name = host_platform()
    if name in PLATFORMS:
        return PLATFORMS
    system = name.rpartition("-")[2]
    folder, suffix = {"darwin": ("darwin64", ".dylib"), "windows": ("win64", ".dll")}.get(system, ("linux64", ".so"))
    return {**PLATFORMS, name: Platform(name, folder, "cc", suffix, ("-fPIC",))}


def available_platforms() -> tuple[list[str], dict[str, str]]:
    """The platforms whose compiler this machine has, and why each other one is skipped."""
    available, skipped = [], {}
    for name, platform in known_platforms().items():
        if platform.compiler() is not None:
            available.append(name)
        else:
            wanted = "$CC, cc or gcc" if name == host_platform() else platform.cross_compiler
            skipped[name] = f"compiler not found ({wanted})"
    return available, skipped


def platform_folder(fmi_version: str = "2.0") -> str:
    """The binaries/ folder name for this machine: FMI 2.0's (linux64) or FMI 3.0's platform tuple."""
    return known_platforms()[host_platform()].folder(fmi_version)


def shared_library_suffix() -> str:
    """The file name suffix of a shared library on this machine."""
    return known_platforms()[host_platform()].suffix


def find_compiler() -> str:
    """This machine's C compiler."""
    compiler = known_platforms()[host_platform()].compiler()
    if compiler is None:
        raise NativeBuildError("no C compiler found ($CC, cc or gcc) to build the native FMUs")
    return compiler


def compile_binary(sources: Path, identifier: str, target: Path, platform: str | None = None) -> None:
    """Compile every .c file in ``sources`` into the shared library ``target`` for ``platform``
    (a name of :func:`known_platforms`; this machine's by default)."""
    chosen = known_platforms()[platform or host_platform()]
    compiler = chosen.compiler()
    if compiler is None:
        raise NativeBuildError(f"no compiler for {chosen.name} found ({chosen.cross_compiler})")
    files = sorted(str(path) for path in sources.glob("*.c"))
    command = [compiler, *CFLAGS, *chosen.link_flags, f"-I{sources}", f"-I{fmi_include_dir()}", "-o", str(target),
               *files, "-lm"]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise NativeBuildError(f"compiling {identifier}'s native binary for {chosen.name} failed:\n"
                               f"{' '.join(command)}\n{result.stderr}")


def build_native(python_fmu: Path, model_sources: tuple[Path, ...], digest: str, target: Path,
                 digest_entry: str, fmi_version: str = "2.0", platforms: tuple[str, ...] | None = None) -> Path:
    """The native FMU ``target`` of FMI ``fmi_version`` for the component whose pythonfmu build
    is ``python_fmu``, with a binary for each of ``platforms`` (names of :func:`known_platforms`; this
    machine's by default): packed into a temporary file beside ``target`` and moved into place, so a
    reader finds the old FMU, the new one or none, never half a zip."""
    with zipfile.ZipFile(python_fmu) as archive:
        python_description = archive.read("modelDescription.xml")
    identifier = ElementTree.fromstring(python_description).find("CoSimulation").get("modelIdentifier")
    guid = "{" + str(uuid.uuid5(NAMESPACE, digest)) + "}"
    with tempfile.TemporaryDirectory(prefix="nacpg_native_") as scratch:
        sources = Path(scratch) / "sources"
        sources.mkdir()
        for path in (*wrapper_sources(fmi_version), *model_sources):
            shutil.copy2(path, sources / path.name)
        description = ElementTree.fromstring(python_description)
        for name, text in variable_sources(description, guid, fmi_version).items():
            (sources / name).write_text(text)
        known = known_platforms()
        binaries = {name: f"binaries/{known[name].folder(fmi_version)}/{identifier}{known[name].suffix}"
                    for name in platforms or (host_platform(),)}
        for binary in binaries.values():
            (Path(scratch) / binary).parent.mkdir(parents=True)
        # the compilers at once: a build of every platform takes about as long as one on enough cores
        with ThreadPoolExecutor(max_workers=min(len(binaries), os.cpu_count() or 1)) as compilers:
            for done in [compilers.submit(compile_binary, sources, identifier, Path(scratch) / binary, name)
                         for name, binary in binaries.items()]:
                done.result()
        names = sorted(path.name for path in sources.iterdir())
        target.parent.mkdir(parents=True, exist_ok=True)
        # beside the target under a name of its own, with a new file's permissions (a temporary
        # file's are the owner's only, and the FMU is for other tools, maybe other users)
        packed = target.with_name(f".{target.stem}-{uuid.uuid4().hex[:12]}.fmu")
        try:
            with open(packed, "xb") as file, zipfile.ZipFile(file, "w", zipfile.ZIP_DEFLATED) as archive:
                for entry, text in model_files(python_description, guid, names, fmi_version).items():
                    archive.writestr(entry, text)
                for name in names:
                    archive.write(sources / name, f"sources/{name}")
                for binary in binaries.values():
                    archive.write(Path(scratch) / binary, binary)
                archive.writestr(digest_entry, digest + "\n")
            os.replace(packed, target)  # whole or not at all: a reader never sees half a zip
        except BaseException:
            packed.unlink(missing_ok=True)
            raise
    return target


def binary_platforms(fmu: Path, fmi_version: str) -> set[str]:
    """The names of the platforms the native FMU ``fmu`` of FMI ``fmi_version`` has a binary for."""
    with zipfile.ZipFile(fmu) as archive:
        entries = set(archive.namelist())
    return {name for name, platform in known_platforms().items()
            if any(entry.startswith(f"binaries/{platform.folder(fmi_version)}/") and entry.endswith(platform.suffix)
                   for entry in entries)}
